"""What the second-order rate, its Jacobian and its finite step share: the state check and the
gain moments.

``loss_gain_2nd`` (the rate), ``_second_order_jacobian`` and ``_second_order_step`` all call these
two; they live here, below all three, so that each of those modules leans only on modules below
it. The state is the nine values (exx, eyy, exy, sxx, syy, sxy, Z, a_c_x, a_c_y) of
``loss_gain_2nd``.
"""

from __future__ import annotations

import math

from numba import njit

from granfab.theory.second_order import pos_part_integrals_cs, positive_half_width
from granfab_models import _lossgain_core as core
from granfab_models._arcs import _TRAP, _TRAP_C, _TRAP_S, _TWO_PI
from granfab_models._lossgain_core import I_CHIG, I_SG, gain_bracket, gain_weights

_OK = core._OK


@njit(cache=True, error_model="numpy", inline="always")
def gain_moments(params, de0, de1, de2):
    """Integrals over phi of the gain-rate density times 1, cos phi, sin phi, for the strain
    rate (de0, de1, de2) = (xx, yy, xy)."""
    amp, wc, ws = gain_weights(params)
    chi = params[I_CHIG]
    depsv = de0 + de1
    ded = 0.5 * (de0 - de1)
    dexy = de2
    I0 = 0.0
    Ic = 0.0
    Is = 0.0
    spread = params[I_SG] * chi * math.sqrt(de0 * de0 + de1 * de1 + 2.0 * de2 * de2)
    if spread <= 0.0:
        # d eps_nn = A + B cos(phi - phi_e) and the weight is a first harmonic: the closed forms
        # I, J, K (docs/theory.md §6; theory's pos_part_integrals_cs), rotated to the strain frame
        A = 0.5 * depsv
        B = math.sqrt(ded * ded + dexy * dexy)
        iB = 1.0 / B if B > 0.0 else 0.0
        ce, se = (ded * iB, dexy * iB) if B > 0.0 else (1.0, 0.0)
        a1 = wc * ce + ws * se  # the gap-fabric weight in the strain frame
        a2 = ws * ce - wc * se
        ps = positive_half_width(A, B)
        if ps <= 0.0 or ps >= math.pi:
            cps, sps = (1.0 if ps <= 0.0 else -1.0), 0.0
        else:
            cps = -A * iB
            sps = math.sqrt((1.0 - cps) * (1.0 + cps))
        I, J, K = pos_part_integrals_cs(A, B, a1, ps, cps, sps)
        Ms = a2 * K
        f = amp * chi
        return f * I, f * (ce * J - se * Ms), f * (se * J + ce * Ms)
    # with scatter the integrand is smooth and periodic: the trapezoidal rule
    c = 1.0
    s = 0.0
    for _ in range(_TRAP):
        gm, _, _ = gain_bracket(chi * (0.5 * depsv + ded * c + dexy * s), spread)
        v = amp * (1.0 + wc * c + ws * s) * gm
        I0 += v
        Ic += v * c
        Is += v * s
        c, s = c * _TRAP_C - s * _TRAP_S, s * _TRAP_C + c * _TRAP_S
    w = _TWO_PI / _TRAP
    return I0 * w, Ic * w, Is * w


@njit(cache=True, error_model="numpy")
def check_state(y):
    """Status of a second-order state: finite, Z > 0, |a_c| < 1."""
    return state_status(y[0], y[1], y[2], y[3], y[4], y[5], y[6], y[7], y[8])


@njit(cache=True, error_model="numpy", inline="always")
def state_status(exx, eyy, exy, sxx, syy, sxy, Z, ax, ay):
    """:func:`check_state` on the nine state values as scalars (for the scalar rate core)."""
    if not (math.isfinite(exx) and math.isfinite(eyy) and math.isfinite(exy)
            and math.isfinite(sxx) and math.isfinite(syy) and math.isfinite(sxy)
            and math.isfinite(Z) and math.isfinite(ax) and math.isfinite(ay)):
        return core._NON_FINITE
    if Z <= 0.0:
        return core._NEG_Z
    if ax * ax + ay * ay >= 1.0:
        return core._ANISO
    return _OK
