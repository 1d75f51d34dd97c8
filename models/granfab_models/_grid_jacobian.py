"""Analytic Jacobian d(rate)/dy of the grid law ``loss_gain`` (omega_n closure) and tangents.

The rate of bin k is ``-z_k P0(theta_k) B(m_k, s) + gains_k (+ reservoir)`` with
``m_k = dg_k/g_k - d eps_v`` and ``g_k = p + 2 omega_n (d cos 2theta_k + sxy sin 2theta_k)``
(the loss driver of ``granfab.theory.kernels.dlnT_rate``; its derivatives are the ones of
``loss_rate_bin_jac`` / ``loss_rate_bin_fluct_jac``, checked against central finite differences
of the rate kernel in tests/test_laws_jacobian.py). The state enters through the stress (g_k,
P0(theta)), the bin counts (linearly, and through Z in the HS stiffness) and the reservoir
(linearly). The brackets B are piecewise linear without scatter: at m_k = 0 exactly the
one-sided derivative of the loss side is used.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from granfab.laws import allocation_free
from granfab_models import _lossgain_core as core
from granfab_models._lossgain_core import (
    F_LOSSES,
    F_PROJECT,
    F_RESERVOIR,
    I_CHIG,
    I_OMEGA,
    I_P0SLOPE,
    I_RESGAP,
    I_SF,
    T_BINS,
    T_FLAGS,
    T_STIFF,
    all_finite,
    bin_moments,
    bin_rotation,
    loss_bracket,
    project_bins,
    rate_p0,
    stress_rate_dZ,
    stress_rate_values,
    tangent,
)


@njit(cache=True, error_model="numpy")
def _bin_sum(y, K):
    Z = 0.0
    for k in range(K):
        Z += y[6 + k]
    return Z


@njit(cache=True, error_model="numpy")
def grid_tangent(params, y, deps, D):
    """Tangent of the grid law's stiffness at its current Z and fabric."""
    Z, Wx, Wy = bin_moments(y, int(params[T_BINS]))
    if Z <= 0.0:
        return core._NEG_Z
    return tangent(params, Z, 2.0 * Wx / Z, 2.0 * Wy / Z, D)


@allocation_free
@njit(cache=True, error_model="numpy")
def second_order_tangent(params, y, deps, D):
    """Tangent of the second-order law's stiffness at its current (Z, a_c_x, a_c_y)."""
    return tangent(params, y[6], y[7], y[8], D)


@njit(cache=True, error_model="numpy")
def grid_jacobian(params, y, deps, dsig, stress_given, J):
    """J = d(rate)/dy of the grid law with the omega_n closure; returns a LawStatus code."""
    K = int(params[T_BINS])
    flags = int(params[T_FLAGS])
    n = y.shape[0]
    for i in range(n):
        if not math.isfinite(y[i]):
            return core._NON_FINITE
        for j in range(n):
            J[i, j] = 0.0
    Z = _bin_sum(y, K)
    if Z <= 0.0:
        return core._NEG_Z
    p = 0.5 * (y[3] + y[4])
    d = 0.5 * (y[3] - y[4])
    sxy = y[5]
    if p <= 0.0:
        return core._INVALID
    hs = int(params[T_STIFF]) == 1 and not stress_given
    ds0, ds1, ds2 = stress_rate_values(params, Z, 0.0, 0.0, deps, dsig, stress_given)
    if hs:  # stress rate proportional to Z = sum of the bins
        r0, r1, r2 = stress_rate_dZ(params, Z, deps, stress_given)
        for j in range(K):
            J[3, 6 + j] = r0
            J[4, 6 + j] = r1
            J[5, 6 + j] = r2
    dp = 0.5 * (ds0 + ds1)
    dd = 0.5 * (ds0 - ds1)
    dsxy = ds2
    depsv = deps[0] + deps[1]
    ded = 0.5 * (deps[0] - deps[1])
    reservoir = (flags & F_RESERVOIR) != 0
    if reservoir:
        rate_r = params[I_CHIG] / params[I_RESGAP]
        c, s, cr, sr = bin_rotation(K)
        for k in range(K):
            enn = 0.5 * depsv + ded * c + deps[2] * s
            J[6 + k, 6 + K + k] = rate_r * max(enn, 0.0)
            J[6 + K + k, 6 + K + k] = -rate_r * abs(enn)
            c, s = c * cr - s * sr, s * cr + c * sr
    if (flags & F_LOSSES) != 0:
        w = params[I_OMEGA]
        p0 = rate_p0(params)
        slope = params[I_P0SLOPE]
        m = np.empty(K)
        dm = np.zeros((K, 4))  # d m_k / d(y3, y4, y5, Z)
        ok = np.zeros(K, dtype=np.bool_)
        c, s, cr, sr = bin_rotation(K)
        m2 = 0.0
        for k in range(K):
            g = p + 2.0 * w * (d * c + sxy * s)
            if g > 0.0:
                ok[k] = True
                dg = dp + 2.0 * w * (dd * c + dsxy * s)
                m[k] = dg / g - depsv
                m2 += m[k] * m[k]
                a = -dg / (g * g)
                dmp = a
                dmd = a * 2.0 * w * c
                dm[k, 0] = 0.5 * (dmp + dmd)
                dm[k, 1] = 0.5 * (dmp - dmd)
                dm[k, 2] = a * 2.0 * w * s
                if hs:
                    dm[k, 3] = dg / g / Z
            elif y[6 + k] > 0.0:
                return core._NEG_T
            c, s = c * cr - s * sr, s * cr + c * sr
        spread = params[I_SF] * math.sqrt(m2 / K)
        dspread = np.zeros(4)
        if spread > 0.0:
            f = params[I_SF] ** 2 / (K * spread)
            for k in range(K):
                if ok[k]:
                    for i in range(4):
                        dspread[i] += f * m[k] * dm[k, i]
        c, s, cr, sr = bin_rotation(K)
        for k in range(K):
            z = y[6 + k]
            if ok[k]:
                br, br_m, br_s = loss_bracket(m[k], spread)
                nsn = d * c + sxy * s
                q = 1.0 - slope * nsn / p
                P = p0 * max(q, 0.0)
                dP = np.zeros(4)
                if slope != 0.0 and q > 0.0:
                    dPp = p0 * slope * nsn / (p * p)
                    dPd = -p0 * slope * c / p
                    dP[0] = 0.5 * (dPp + dPd)
                    dP[1] = 0.5 * (dPp - dPd)
                    dP[2] = -p0 * slope * s / p
                for i in range(4):
                    dl = z * (dP[i] * br + P * (br_m * dm[k, i] + br_s * dspread[i]))
                    if i < 3:
                        J[6 + k, 3 + i] -= dl
                        if reservoir:
                            J[6 + K + k, 3 + i] += dl
                    elif dl != 0.0:
                        for j in range(K):
                            J[6 + k, 6 + j] -= dl
                            if reservoir:
                                J[6 + K + k, 6 + j] += dl
                J[6 + k, 6 + k] -= P * br
                if reservoir:
                    J[6 + K + k, 6 + k] += P * br
            c, s = c * cr - s * sr, s * cr + c * sr
    if (flags & F_PROJECT) != 0:
        col = np.empty(n)
        for j in range(n):
            for i in range(n):
                col[i] = J[i, j]
            project_bins(col, K)
            for i in range(K):
                J[6 + i, j] = col[6 + i]
    if not all_finite(J.ravel()):
        return core._NON_FINITE
    return core._OK
