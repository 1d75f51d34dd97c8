"""Analytic Jacobian d(rate)/dy of ``loss_gain_2nd`` (quadrature integration, omega_n closure).

The rates are integrals over direction of smooth integrands on the loss arc (where the loss
bracket is positive) and the gain arc. Without scatter the integrands vanish at the arc ends, so
by Leibniz' rule the derivative of an integral is the integral of the derivative over the same
arc, evaluated with the same nodes and weights as the rate (:mod:`granfab_models._arcs`). With
scatter (``s_f > 0``) the whole circle is used and the spread's own dependence on the state
(``s = s_f rms(m)``) is included. Gains do not depend on the state. Checked against central
finite differences of the rate kernel in tests/test_laws_jacobian.py.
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
    I_OMEGA,
    I_P0SLOPE,
    I_SF,
    T_FLAGS,
    T_STIFF,
    all_finite,
    loss_bracket,
    rate_p0,
    stress_rate_dZ,
    stress_rate_values,
)
from granfab_models._second_order_parts import check_state, gain_moments

_OK = core._OK


@njit(cache=True, error_model="numpy")
def _node(c, s, p, d, sxy, w, dp, dd, dsxy, depsv, Z, hs):
    """m at a node and dm/d(sxx, syy, sxy, Z) (omega_n closure)."""
    g = p + 2.0 * w * (d * c + sxy * s)
    dg = dp + 2.0 * w * (dd * c + dsxy * s)
    a = -dg / (g * g)
    dmd = a * 2.0 * w * c
    mz = dg / g / Z if hs else 0.0
    return dg / g - depsv, 0.5 * (a + dmd), 0.5 * (a - dmd), a * 2.0 * w * s, mz


@njit(cache=True, error_model="numpy")
def _accumulate(params, p0, node, stress, w, rates, fabric, hs, spread, dspread, L, dL):
    """Add one node: L[0:3] += weight f {1, c, s}; dL[k, 0:4] (stress, Z), dL[k, 4:6] (ax, ay).

    Tuples of floats: ``node`` (c, s, weight: the direction cos phi, sin phi and the quadrature
    weight), ``stress`` (p, d, sxy), ``rates`` (dp, dd, dsxy, d eps_v), ``fabric`` (Z, ax, ay).
    """
    c, s, weight = node
    p, d, sxy = stress
    dp, dd, dsxy, depsv = rates
    Z, ax, ay = fabric
    m, m0, m1, m2, mz = _node(c, s, p, d, sxy, w, dp, dd, dsxy, depsv, Z, hs)
    br, br_m, br_s = loss_bracket(m, spread)
    slope = params[I_P0SLOPE]
    nsn = d * c + sxy * s
    q = 1.0 - slope * nsn / p
    P = p0 * max(q, 0.0)
    P0d = 0.0
    P1d = 0.0
    P2d = 0.0
    if slope != 0.0 and q > 0.0:
        dPp = p0 * slope * nsn / (p * p)
        dPd = -p0 * slope * c / p
        P0d = 0.5 * (dPp + dPd)
        P1d = 0.5 * (dPp - dPd)
        P2d = -p0 * slope * s / p
    wt = 1.0 + ax * c + ay * s
    f = P * wt * br
    g0 = wt * (P0d * br + P * (br_m * m0 + br_s * dspread[0]))
    g1 = wt * (P1d * br + P * (br_m * m1 + br_s * dspread[1]))
    g2 = wt * (P2d * br + P * (br_m * m2 + br_s * dspread[2]))
    gz = wt * P * (br_m * mz + br_s * dspread[3])
    for k in range(3):
        e = 1.0 if k == 0 else (c if k == 1 else s)
        e *= weight
        L[k] += f * e
        dL[k, 0] += g0 * e
        dL[k, 1] += g1 * e
        dL[k, 2] += g2 * e
        dL[k, 3] += gz * e
        dL[k, 4] += P * c * br * e
        dL[k, 5] += P * s * br * e


@njit(cache=True, error_model="numpy")
def second_order_jacobian(params, y, deps, dsig, stress_given, J):
    """J = d(rate)/dy (9 x 9) of loss_gain_2nd; returns a LawStatus code."""
    flags = int(params[T_FLAGS])
    for i in range(9):
        for j in range(9):
            J[i, j] = 0.0
    st = check_state(y)
    if st != _OK:
        return st
    Z = y[6]
    ax = y[7]
    ay = y[8]
    p = 0.5 * (y[3] + y[4])
    d = 0.5 * (y[3] - y[4])
    sxy = y[5]
    if p <= 0.0:
        return core._INVALID
    s0, s1, s2 = stress_rate_values(params, Z, ax, ay, deps, dsig, stress_given)
    hs = int(params[T_STIFF]) == 1 and not stress_given
    J[3, 6], J[4, 6], J[5, 6] = stress_rate_dZ(params, Z, deps, stress_given)
    dp = 0.5 * (s0 + s1)
    dd = 0.5 * (s0 - s1)
    dsxy = s2
    depsv = deps[0] + deps[1]
    G0 = 0.0
    Gc = 0.0
    Gs = 0.0
    if (flags & F_GAINS) != 0:
        G0, Gc, Gs = gain_moments(params, deps[0], deps[1], deps[2])
    L = np.zeros(3)
    dL = np.zeros((3, 6))
    if (flags & F_LOSSES) != 0:
        w = params[I_OMEGA]
        if p - 2.0 * w * math.hypot(d, sxy) <= 0.0:
            return core._NEG_T
        p0 = rate_p0(params)
        sf = params[I_SF]
        dspread = np.zeros(4)
        spread = 0.0
        if sf > 0.0:
            msq = 0.0
            acc = np.zeros(4)
            c = 1.0
            s = 0.0
            for _ in range(_TRAP):
                m, m0, m1, m2, mz = _node(c, s, p, d, sxy, w, dp, dd, dsxy, depsv, Z, hs)
                msq += m * m
                acc[0] += m * m0
                acc[1] += m * m1
                acc[2] += m * m2
                acc[3] += m * mz
                c, s = c * _TRAP_C - s * _TRAP_S, s * _TRAP_C + c * _TRAP_S
            spread = sf * math.sqrt(msq / _TRAP)
            if spread > 0.0:
                for k in range(4):
                    dspread[k] = sf * sf * acc[k] / (_TRAP * spread)
            kind = 2
        else:
            kind, ca, sa, cs, ss, _ = _arc(dp - depsv * p, 2.0 * w * (dd - depsv * d),
                                           2.0 * w * (dsxy - depsv * sxy))
        stress = (p, d, sxy)
        rates = (dp, dd, dsxy, depsv)
        fabric = (Z, ax, ay)
        if kind == 2:
            c = 1.0
            s = 0.0
            for _ in range(_TRAP):
                _accumulate(params, p0, (c, s, _TWO_PI / _TRAP), stress, w, rates, fabric, hs,
                            spread, dspread, L, dL)
                c, s = c * _TRAP_C - s * _TRAP_S, s * _TRAP_C + c * _TRAP_S
        elif kind == 1:
            hw = _N_ARC / 2 * math.atan2(ss, cs)
            c = ca
            s = sa
            for j in range(_N_ARC + 1):
                _accumulate(params, p0, (c, s, _ROMBERG[j] * hw), stress, w, rates, fabric, hs,
                            0.0, dspread, L, dL)
                c, s = c * cs - s * ss, s * cs + c * ss
    k2 = 1.0 / _TWO_PI
    dZ = (G0 - Z * L[0]) * k2
    dWx = 2.0 * (Gc - Z * L[1]) * k2
    dWy = 2.0 * (Gs - Z * L[2]) * k2
    # columns: y3, y4, y5 (stress), y6 (Z), y7 (ax), y8 (ay)
    for col in range(6):
        j = 3 + col
        dz_j = 1.0 if j == 6 else 0.0
        ddZ = -(dz_j * L[0] + Z * dL[0, col]) * k2
        ddWx = -2.0 * (dz_j * L[1] + Z * dL[1, col]) * k2
        ddWy = -2.0 * (dz_j * L[2] + Z * dL[2, col]) * k2
        dax_j = 1.0 if j == 7 else 0.0
        day_j = 1.0 if j == 8 else 0.0
        J[6, j] = ddZ
        J[7, j] = (ddWx - dax_j * dZ - ax * ddZ) / Z - (dWx - ax * dZ) * dz_j / (Z * Z)
        J[8, j] = (ddWy - day_j * dZ - ay * ddZ) / Z - (dWy - ay * dZ) * dz_j / (Z * Z)
    if not all_finite(J.ravel()):
        return core._NON_FINITE
    return core._OK
