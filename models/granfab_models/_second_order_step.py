"""Finite step (docs/theory.md) of ``loss_gain_2nd``: the grid's increment, projected on (Z, a_c).

Over a step ``ds`` the directional driver goes from ``g0(phi)`` to ``g1(phi)`` (``g = p + 2
n.s^n.n`` from the closure; the end value uses the end fabric, which the closure feeds back, so
the end fabric is found by the family's 2x2 Newton step). A direction loses the fraction
``lambda = C_P(R^-1(T'/T))`` of its contacts, ``T'/T = (g1/g0) exp(-d eps_v)`` (exact under
H3, theory's ``loss_fraction_exact``); the loss sector ``T'/T < 1`` is the arc where the first
harmonic ``g1 exp(-d eps_v) - g0`` is negative, integrated with the same Romberg rule as the
rate. Gains over the step are the rate's closed forms applied to the strain increment (they
are homogeneous of degree one). The new state is the second-order projection of the result;
it fails loudly with INCREMENT_BEYOND_PDF_VALIDITY when the largest drop x = 1 - T'/T exceeds
``x_max``, and with ANISOTROPY_OUT_OF_RANGE when |a_c| reaches 1.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from granfab_models import _lossgain_core as core
from granfab_models._arcs import _N_ARC, _ROMBERG, _TRAP, _TRAP_C, _TRAP_S, _TWO_PI, _arc
from granfab_models._lossgain_core import (
    F_GAINS,
    F_LOSSES,
    FIXED_POINT_ITERATIONS,
    I_XMAX,
    T_FLAGS,
    closure_kappa,
    finite_step_loss,
    first_finite,
    kinematics,
    newton2,
    normal_deviator,
    p0_direction,
)
from granfab_models._second_order_parts import check_state, gain_moments

_OK = core._OK


@njit(cache=True, error_model="numpy")
def _lost_moments(params, y, p1, d1, sxy1, ax1, ay1, ratio_area):
    """(status, L0, Lc, Ls, xmax): integrals of lambda (1 + a.e) {1, cos, sin} over phi."""
    p = 0.5 * (y[3] + y[4])
    d = 0.5 * (y[3] - y[4])
    sxy = y[5]
    ax = y[7]
    ay = y[8]
    dn0, sxyn0, _ = normal_deviator(params, p, d, sxy, ax, ay)
    dn1, sxyn1, _ = normal_deviator(params, p1, d1, sxy1, ax1, ay1)
    if p - 2.0 * math.hypot(dn0, sxyn0) <= 0.0 or p1 - 2.0 * math.hypot(dn1, sxyn1) <= 0.0:
        return core._NEG_T, 0.0, 0.0, 0.0, 0.0
    kind, ca, sa, cs, ss, _ = _arc(p1 * ratio_area - p, 2.0 * (dn1 * ratio_area - dn0),
                                   2.0 * (sxyn1 * ratio_area - sxyn0))
    if kind == 0:
        return _OK, 0.0, 0.0, 0.0, 0.0
    if kind == 2:
        c, s, cs, ss, n, hw = 1.0, 0.0, _TRAP_C, _TRAP_S, _TRAP, math.pi
    else:
        c, s, n = ca, sa, _N_ARC + 1
        hw = _N_ARC / 2 * math.atan2(ss, cs)
    L0 = 0.0
    Lc = 0.0
    Ls = 0.0
    xmax = 0.0
    for j in range(n):
        g0 = p + 2.0 * (dn0 * c + sxyn0 * s)
        g1 = p1 + 2.0 * (dn1 * c + sxyn1 * s)
        x, lam, ok = finite_step_loss(params, g1 / g0 * ratio_area)
        if not ok:
            return core._NOT_CONVERGED, 0.0, 0.0, 0.0, x
        lam *= p0_direction(params, 1.0, p, d, sxy, c, s)
        if lam > 1.0 + 1e-12:
            return core._LAMBDA, 0.0, 0.0, 0.0, x
        xmax = max(xmax, x)
        w = (_ROMBERG[j] * hw if kind == 1 else _TWO_PI / _TRAP) * lam * (1.0 + ax * c + ay * s)
        L0 += w
        Lc += w * c
        Ls += w * s
        c, s = c * cs - s * ss, s * cs + c * ss
    return _OK, L0, Lc, Ls, xmax


@njit(cache=True, error_model="numpy")
def _end_fabric(params, y, p1, d1, sxy1, ax1, ay1, ratio_area, G0, Gc, Gs, do_loss):
    """(status, Z', ax', ay', xmax) of the step for an end-fabric guess (ax1, ay1)."""
    Z = y[6]
    L0 = 0.0
    Lc = 0.0
    Ls = 0.0
    xmax = 0.0
    if do_loss:
        st, L0, Lc, Ls, xmax = _lost_moments(params, y, p1, d1, sxy1, ax1, ay1, ratio_area)
        if st != _OK:
            return st, 0.0, 0.0, 0.0, xmax
    Z1 = Z + (G0 - Z * L0) / _TWO_PI
    if Z1 <= 0.0:
        return core._NEG_Z, Z1, 0.0, 0.0, xmax
    Wx = Z * y[7] + 2.0 * (Gc - Z * Lc) / _TWO_PI
    Wy = Z * y[8] + 2.0 * (Gs - Z * Ls) / _TWO_PI
    return _OK, Z1, Wx / Z1, Wy / Z1, xmax


@njit(cache=True, error_model="numpy")
def second_order_increment(params, y, deps, dsig, stress_given, ds, y_out):
    """One finite step of size ds of loss_gain_2nd; returns a LawStatus code."""
    flags = int(params[T_FLAGS])
    st = check_state(y)
    if st != _OK:
        return st
    rate = np.empty(9)
    st, _, _, _, _, _, _ = kinematics(params, y, y[6], y[7], y[8], deps, dsig, stress_given,
                                      rate)
    if st != _OK:
        return st
    for k in range(6):
        y_out[k] = y[k] + ds * rate[k]
    de = np.empty(3)
    for k in range(3):
        de[k] = ds * deps[k]
    p1 = 0.5 * (y_out[3] + y_out[4])
    if p1 <= 0.0:
        return core._INVALID
    d1 = 0.5 * (y_out[3] - y_out[4])
    sxy1 = y_out[5]
    G0 = 0.0
    Gc = 0.0
    Gs = 0.0
    if (flags & F_GAINS) != 0:
        G0, Gc, Gs = gain_moments(params, de[0], de[1], de[2])
    ratio_area = math.exp(-(de[0] + de[1]))
    do_loss = (flags & F_LOSSES) != 0
    ax1 = y[7]
    ay1 = y[8]
    converged = False
    Z1 = y[6]
    xmax = 0.0
    for _ in range(FIXED_POINT_ITERATIONS):
        st, Z1, nax, nay, xmax = _end_fabric(params, y, p1, d1, sxy1, ax1, ay1, ratio_area, G0,
                                             Gc, Gs, do_loss)
        if st != _OK:
            return st
        change = abs(nax - y[7]) + abs(nay - y[8])
        if closure_kappa(params) < 0.0 or abs(nax - ax1) + abs(nay - ay1) <= (
                1e-12 * change + 4e-16 * (1.0 + abs(ax1) + abs(ay1))):
            ax1 = nax
            ay1 = nay
            converged = True
            break
        hh = max(1e-6 * change, 1e-13)
        st, _, gxx, gyx, _ = _end_fabric(params, y, p1, d1, sxy1, ax1 + hh, ay1, ratio_area, G0,
                                         Gc, Gs, do_loss)
        st2, _, gxy, gyy, _ = _end_fabric(params, y, p1, d1, sxy1, ax1, ay1 + hh, ratio_area,
                                          G0, Gc, Gs, do_loss)
        if st != _OK or st2 != _OK:
            return st if st != _OK else st2
        ax1, ay1 = newton2(ax1, ay1, nax, nay, gxx, gyx, gxy, gyy, hh)
    if not converged:
        return core._NOT_CONVERGED
    if xmax > params[I_XMAX]:
        return core._BEYOND
    if ax1 * ax1 + ay1 * ay1 >= 1.0:
        return core._ANISO
    y_out[6] = Z1
    y_out[7] = ax1
    y_out[8] = ay1
    return _OK if first_finite(y_out, 9) else core._NON_FINITE
