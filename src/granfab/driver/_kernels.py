"""Compiled driver: mixed control, the integrators, stop events, cut-backs, the path loop.

This module is a **template**. It calls the law through three global names, ``law_rate``,
``law_tangent`` and ``law_jacobian``, imported from :mod:`granfab.driver._stub`.
:mod:`granfab.driver.codegen` writes a copy of this file per law with that import line pointing
at the law's kernels, so every function here compiles with the law inlined and is cached by numba
(a dispatcher passed as an *argument* is never served from numba's cache: it is a dynamic global).
The single-point driver and the vectorised one both call :func:`drive_point`, so a point gives the
same bits either way.

Conventions: state ``y`` as in :mod:`granfab.laws.protocol`. A path step ("nominal step") of a
segment with ``n`` steps imposes ``E Δε + S Δσ = R/n``; it is integrated over a pseudo-time
``T`` in [0, 1] along which the rows move at the rates ``Rr = R/n`` (the law is rate independent,
so only the pseudo-time fraction matters). Each stage solves the control rows for the strain rate
(``mixed_rate``), so every explicit Runge–Kutta scheme meets the imposed rows exactly (they are
linear) and keeps its order.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit, prange

from granfab.driver._stub import law_jacobian, law_outputs, law_rate, law_tangent  # LAW-BINDING
from granfab.laws.borrow import borrowed

# methods
FORWARD_EULER = 0
HEUN = 1
RK4 = 2
ADAPTIVE = 3
BACKWARD_EULER = 4

# statuses (mirrored by granfab.driver.result.DriveStatus)
OK = 0
LAW_FAILURE = 1
OUT_OF_BOUNDS = 2
NON_FINITE = 3
NEWTON_FAILED = 4
UNCONTROLLABLE = 5
STEP_TOO_SMALL = 6
BUFFER_FULL = 7
MIXED_NOT_CONVERGED = 8

# control modes of a segment
MIXED = 0
GIVEN = 1  # strain and stress both imposed (the law's stress_given mode)
STRAIN_ONLY = 2

# options vector
O_RTOL = 0
O_DT_MIN = 1
O_MAX_CUT = 2
O_NEWTON_TOL = 3
O_NEWTON_MAXIT = 4
O_COND_MAX = 5
O_STIFF_BOUND = 6
O_STIFF_RUN = 7
O_EVENT_TOL = 8
O_MIXED_TOL = 9
O_MIXED_MAXIT = 10
O_DENSE = 11  # adaptive: substeps may span path steps; rows from the dense output
N_OPTIONS = 12

# counters
C_STEPS = 0
C_RHS = 1
C_REJECTED = 2
C_NEWTON = 3
C_JAC = 4
C_CUTBACKS = 5
C_TANGENT = 6
C_STIFF_STEPS = 7
C_MAX_STIFF_RUN = 8
C_EVENT_ITER = 9
C_ROWS = 10
C_MIXED_ITER = 11
N_COUNTERS = 12

# auxiliary scalars of one point
A_DEPS = 0  # 0..2: last strain rate (guess for direction-dependent tangents)
A_DET_SIGN = 3
A_DT = 4
A_HAS_PREV = 5
A_STIFF_RUN = 6
A_LAST_FAIL = 7
A_COND = 8
A_HLAM = 9
A_ERR = 10
A_LAW_STATUS = 11
N_AUX = 12

# info (integers / floats) about a failure
I_STEP = 0
I_SEGMENT = 1
I_LAW_STATUS = 2
I_INDEX = 3
N_INFO = 4
F_VALUE = 0
F_COND = 1
F_HLAM = 2
N_FINFO = 3

# workspace rows (each of length n_state)
W_K1 = 0
W_K2 = 1
W_K3 = 2
W_K4 = 3
W_YA = 4
W_PREV_K = 5
W_PREV_Y = 6
W_YSAVE = 7
W_Y1 = 8
W_YBEST = 9
W_TMP = 10
W_TMP2 = 11
W_YSTART = 12
N_WORK = 13

NOT_PROVIDED = -1
N_SCRATCH = 15  # 3-vectors: D (3), A (3), Ainv (3), deps, r, scale, zero, d, dsig
N_OUTPUTS_MAX = 32  # outputs a law's output kernel may write
N_CTL = 25  # packed control of a failed step: E (9), S (9), Rr (3), gs (3), mode


@njit(cache=True, inline="always")
def inv3(A, Ainv):
    """Inverse of a 3x3 matrix by cofactors; returns the determinant (0: singular)."""
    c00 = A[1, 1] * A[2, 2] - A[1, 2] * A[2, 1]
    c01 = A[1, 2] * A[2, 0] - A[1, 0] * A[2, 2]
    c02 = A[1, 0] * A[2, 1] - A[1, 1] * A[2, 0]
    det = A[0, 0] * c00 + A[0, 1] * c01 + A[0, 2] * c02
    if det == 0.0 or not math.isfinite(det):
        return 0.0
    r = 1.0 / det
    Ainv[0, 0] = c00 * r
    Ainv[1, 0] = c01 * r
    Ainv[2, 0] = c02 * r
    Ainv[0, 1] = (A[0, 2] * A[2, 1] - A[0, 1] * A[2, 2]) * r
    Ainv[1, 1] = (A[0, 0] * A[2, 2] - A[0, 2] * A[2, 0]) * r
    Ainv[2, 1] = (A[0, 1] * A[2, 0] - A[0, 0] * A[2, 1]) * r
    Ainv[0, 2] = (A[0, 1] * A[1, 2] - A[0, 2] * A[1, 1]) * r
    Ainv[1, 2] = (A[0, 2] * A[1, 0] - A[0, 0] * A[1, 2]) * r
    Ainv[2, 2] = (A[0, 0] * A[1, 1] - A[0, 1] * A[1, 0]) * r
    return det


@njit(cache=True, inline="always")
def check_finite(v):
    for i in range(v.shape[0]):
        if not math.isfinite(v[i]):
            return False
    return True


@njit(cache=True, inline="always")
def tangent(params, y, deps, D, tmp, tmp2, zero, d, cnt, first):
    """The law's tangent at (y, deps), or one built from its stress rate.

    Without a tangent kernel: on the first mixed-control iteration the columns are the stress
    rates of the unit strain rates (exact, with no differencing error, for a stress rate linear
    in the strain rate, which is the common case; rate independence makes the scale free);
    later iterations use forward differences about ``deps`` (the directional tangent of laws
    whose stiffness depends on the loading direction).
    """
    st = law_tangent(params, y, deps, D)
    cnt[C_TANGENT] += 1
    if st != NOT_PROVIDED:
        return st
    for i in range(3):
        zero[i] = 0.0  # the stress rate is unused with stress_given False
    if first:
        for j in range(3):
            for i in range(3):
                d[i] = 0.0
            d[j] = 1.0
            st = law_rate(params, y, d, zero, False, tmp2)
            cnt[C_RHS] += 1
            if st != 0:
                return st
            for i in range(3):
                D[i, j] = tmp2[3 + i]
        return 0
    for i in range(3):
        d[i] = deps[i]
    st = law_rate(params, y, d, zero, False, tmp)
    cnt[C_RHS] += 1
    if st != 0:
        return st
    dn = max(abs(d[0]), abs(d[1]), abs(d[2]), 1e-8)
    for j in range(3):
        h = 1e-7 * dn
        d[j] = deps[j] + h
        st = law_rate(params, y, d, zero, False, tmp2)
        cnt[C_RHS] += 1
        d[j] = deps[j]
        if st != 0:
            return st
        for i in range(3):
            D[i, j] = (tmp2[3 + i] - tmp[3 + i]) / h
    return 0


@njit(cache=True)
def mixed_rate(params, y, E, S, Rr, mode, Einv, gs, out, aux, cnt, opt, finfo, M3, work):
    """dy/dT at ``y`` under the rows ``E ε' + S σ' = Rr`` (see the module docstring).

    Mixed rows are solved by Newton on the law's tangent ``A = E + S D``; ``A`` with its stress
    rows scaled to unit size must stay well conditioned and keep the sign of its determinant
    along the segment (the sign flips where the controlled second-order work vanishes: a peak
    under stress control, loss of controllability), else UNCONTROLLABLE.
    """
    deps = M3[9]
    if mode != MIXED:
        for i in range(3):
            deps[i] = Einv[i, 0] * Rr[0] + Einv[i, 1] * Rr[1] + Einv[i, 2] * Rr[2]
        st = law_rate(params, y, deps, gs, mode == GIVEN, out)
        cnt[C_RHS] += 1
        if st != 0:
            aux[A_LAW_STATUS] = st
            return LAW_FAILURE
        if not check_finite(out):
            return NON_FINITE
        return OK
    D = M3[0:3]  # views into the scratch rows (no allocation per stage)
    A = M3[3:6]
    Ainv = M3[6:9]
    r = M3[10]
    scale = M3[11]
    for i in range(3):
        deps[i] = aux[A_DEPS + i]
    tol = opt[O_MIXED_TOL]
    maxit = int(opt[O_MIXED_MAXIT])
    for it in range(maxit):
        cnt[C_MIXED_ITER] += 1
        st = tangent(params, y, deps, D, work[0], work[1], M3[12], M3[13], cnt, it == 0)
        if st != 0:
            aux[A_LAW_STATUS] = st
            return LAW_FAILURE
        for i in range(3):
            for j in range(3):
                A[i, j] = E[i, j] + S[i, 0] * D[0, j] + S[i, 1] * D[1, j] + S[i, 2] * D[2, j]
        det = inv3(A, Ainv)
        # conditioning with every row scaled to unit max-norm (strain rows are O(1) already)
        for i in range(3):
            scale[i] = max(abs(A[i, 0]), abs(A[i, 1]), abs(A[i, 2]))
        if det == 0.0 or scale[0] * scale[1] * scale[2] == 0.0:
            finfo[F_COND] = np.inf
            return UNCONTROLLABLE
        n1 = 0.0
        ni = 0.0
        for j in range(3):
            cs = 0.0
            ci = 0.0
            for i in range(3):
                cs += abs(A[i, j]) / scale[i]
                ci += abs(Ainv[j, i]) * scale[i]
            n1 = max(n1, cs)
            ni = max(ni, ci)
        cond = n1 * ni
        aux[A_COND] = cond
        sign = 1.0 if det > 0.0 else -1.0
        if cond > opt[O_COND_MAX]:
            finfo[F_COND] = cond
            return UNCONTROLLABLE
        if aux[A_DET_SIGN] == 0.0:
            aux[A_DET_SIGN] = sign
        elif sign != aux[A_DET_SIGN]:
            finfo[F_COND] = cond
            return UNCONTROLLABLE
        if it == 0:
            for i in range(3):
                deps[i] = Ainv[i, 0] * Rr[0] + Ainv[i, 1] * Rr[1] + Ainv[i, 2] * Rr[2]
        else:
            for i in range(3):
                deps[i] -= Ainv[i, 0] * r[0] + Ainv[i, 1] * r[1] + Ainv[i, 2] * r[2]
        st = law_rate(params, y, deps, gs, False, out)
        cnt[C_RHS] += 1
        if st != 0:
            aux[A_LAW_STATUS] = st
            return LAW_FAILURE
        if not check_finite(out):
            return NON_FINITE
        done = True
        for i in range(3):
            a = E[i, 0] * deps[0] + E[i, 1] * deps[1] + E[i, 2] * deps[2]
            b = S[i, 0] * out[3] + S[i, 1] * out[4] + S[i, 2] * out[5]
            r[i] = a + b - Rr[i]
            size = abs(Rr[i])  # the size of the row's terms before they cancel
            for j in range(3):
                size += abs(A[i, j] * deps[j])
            if abs(r[i]) > tol * size:
                done = False
        if done:
            for i in range(3):
                aux[A_DEPS + i] = deps[i]
            return OK
    return MIXED_NOT_CONVERGED


@njit(cache=True, inline="always")
def wnorm(v, y0, floor):
    """Largest component of ``v`` relative to ``max(|y0|, floor)`` (a scale-free size)."""
    m = 0.0
    for i in range(v.shape[0]):
        s = max(abs(y0[i]), floor[i])
        m = max(m, abs(v[i]) / s)
    return m


@njit(cache=True)
def sloan_error(k1, k2, h, y1, floor):
    """Sloan's relative local error of the Euler solution: strain, stress (vector norms) and each
    internal variable, ``|Δ2 − Δ1| / (2 |ỹ|)`` with floors."""
    de = 0.0
    ne = 0.0
    ds = 0.0
    ns = 0.0
    for i in range(3):
        de += (h * (k2[i] - k1[i])) ** 2
        ne += y1[i] ** 2
        ds += (h * (k2[3 + i] - k1[3 + i])) ** 2
        ns += y1[3 + i] ** 2
    err = max(math.sqrt(de) / (2.0 * max(math.sqrt(ne), floor[0])),
              math.sqrt(ds) / (2.0 * max(math.sqrt(ns), floor[3])))
    for i in range(6, y1.shape[0]):
        err = max(err, abs(h * (k2[i] - k1[i])) / (2.0 * max(abs(y1[i]), floor[i])))
    return err


@njit(cache=True)
def check_state(y, lo, hi, info, finfo):
    for i in range(y.shape[0]):
        if not math.isfinite(y[i]):
            info[I_INDEX] = i
            finfo[F_VALUE] = y[i]
            return NON_FINITE
        if y[i] < lo[i] or y[i] > hi[i]:
            info[I_INDEX] = i
            finfo[F_VALUE] = y[i]
            return OUT_OF_BOUNDS
    return OK


@njit(cache=True)
def substep(method, params, y0, h, E, S, Rr, mode, Einv, gs, y1, W, aux, cnt, opt, info,
            finfo, M3, floor, Jm):
    """One step of size ``h`` (fraction of the nominal step) from ``y0`` into ``y1``."""
    n = y0.shape[0]
    k1 = W[W_K1]
    k2 = W[W_K2]
    k3 = W[W_K3]
    k4 = W[W_K4]
    ya = W[W_YA]
    work = W[W_TMP:W_YSTART]
    st = mixed_rate(params, y0, E, S, Rr, mode, Einv, gs, k1, aux, cnt, opt, finfo, M3, work)
    if st != OK:
        return st
    hlam = 0.0
    if method == FORWARD_EULER:
        for i in range(n):
            y1[i] = y0[i] + h * k1[i]
        prev_k = W[W_PREV_K]
        prev_y = W[W_PREV_Y]
        if aux[A_HAS_PREV] > 0.0:
            for i in range(n):
                ya[i] = y0[i] - prev_y[i]
                k2[i] = k1[i] - prev_k[i]
            dy = wnorm(ya, y0, floor)
            if dy > 0.0:
                hlam = h * wnorm(k2, y0, floor) / dy
        for i in range(n):
            prev_k[i] = k1[i]
            prev_y[i] = y0[i]
        aux[A_HAS_PREV] = 1.0
    elif method == HEUN or method == ADAPTIVE:
        for i in range(n):
            ya[i] = y0[i] + h * k1[i]
        st = mixed_rate(params, ya, E, S, Rr, mode, Einv, gs, k2, aux, cnt, opt, finfo, M3,
                        work)
        if st != OK:
            return st
        for i in range(n):
            y1[i] = y0[i] + 0.5 * h * (k1[i] + k2[i])
            ya[i] = k2[i] - k1[i]
        nk = wnorm(k1, y0, floor)
        if nk > 0.0:
            hlam = wnorm(ya, y0, floor) / nk
        if method == ADAPTIVE:
            aux[A_ERR] = sloan_error(k1, k2, h, y1, floor)
    elif method == RK4:
        for i in range(n):
            ya[i] = y0[i] + 0.5 * h * k1[i]
        st = mixed_rate(params, ya, E, S, Rr, mode, Einv, gs, k2, aux, cnt, opt, finfo, M3,
                        work)
        if st != OK:
            return st
        for i in range(n):
            ya[i] = y0[i] + 0.5 * h * k2[i]
        st = mixed_rate(params, ya, E, S, Rr, mode, Einv, gs, k3, aux, cnt, opt, finfo, M3,
                        work)
        if st != OK:
            return st
        for i in range(n):
            ya[i] = y0[i] + h * k3[i]
        st = mixed_rate(params, ya, E, S, Rr, mode, Einv, gs, k4, aux, cnt, opt, finfo, M3,
                        work)
        if st != OK:
            return st
        for i in range(n):
            y1[i] = y0[i] + h * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]) / 6.0
            ya[i] = k2[i] - k1[i]
        nk = wnorm(k1, y0, floor)
        if nk > 0.0:
            hlam = 2.0 * wnorm(ya, y0, floor) / nk
    else:  # BACKWARD_EULER: y1 = y0 + h f(y1), Newton with the law's Jacobian or differences
        st = backward_euler(params, y0, h, E, S, Rr, mode, Einv, gs, y1, W, aux, cnt, opt,
                            finfo, M3, floor, Jm)
        if st != OK:
            return st
    aux[A_HLAM] = hlam
    return OK


@njit(cache=True)
def backward_euler(params, y0, h, E, S, Rr, mode, Einv, gs, y1, W, aux, cnt, opt, finfo, M3,
                   floor, Jm):
    """Solve ``G(y1) = y1 − y0 − h f(y1) = 0`` by Newton (Euler predictor).

    The iteration matrix is ``I − h J`` with ``J`` the law's Jacobian at fixed strain and stress
    rates (exact for strain control; a modified Newton under mixed control), or forward
    differences of the whole controlled rate ``f`` when the law has none. It is formed once per
    step, at the predictor.
    """
    n = y0.shape[0]
    k1 = W[W_K1]
    fy = W[W_K2]
    tmp = W[W_K3]
    G = W[W_K4]
    work = W[W_TMP:W_YSTART]
    for i in range(n):
        y1[i] = y0[i] + h * k1[i]
    st = mixed_rate(params, y1, E, S, Rr, mode, Einv, gs, fy, aux, cnt, opt, finfo, M3, work)
    if st != OK:
        return st
    deps = M3[9]
    dsig = M3[14]
    for i in range(3):
        dsig[i] = fy[3 + i] if mode != GIVEN else gs[i]
    st = law_jacobian(params, y1, deps, dsig, mode == GIVEN, Jm[0])
    cnt[C_JAC] += 1
    if st == NOT_PROVIDED:
        ys = W[W_YA]
        for j in range(n):
            for i in range(n):
                ys[i] = y1[i]
            dj = 1e-7 * max(abs(y1[j]), floor[j] * 1e3)
            ys[j] = y1[j] + dj
            st = mixed_rate(params, ys, E, S, Rr, mode, Einv, gs, tmp, aux, cnt, opt, finfo,
                            M3, work)
            if st != OK:
                return st
            for i in range(n):
                Jm[0, i, j] = (tmp[i] - fy[i]) / dj
    elif st != 0:
        aux[A_LAW_STATUS] = st
        return LAW_FAILURE
    M = Jm[1]
    for i in range(n):
        for j in range(n):
            M[i, j] = -h * Jm[0, i, j]
        M[i, i] += 1.0
    tol = opt[O_NEWTON_TOL]
    for _it in range(int(opt[O_NEWTON_MAXIT])):
        cnt[C_NEWTON] += 1
        for i in range(n):
            G[i] = y1[i] - y0[i] - h * fy[i]
        dy = np.linalg.solve(M, G)
        for i in range(n):
            y1[i] -= dy[i]
        st = mixed_rate(params, y1, E, S, Rr, mode, Einv, gs, fy, aux, cnt, opt, finfo, M3,
                        work)
        if st != OK:
            return st
        if wnorm(dy, y1, floor) <= tol:
            return OK
    return NEWTON_FAILED


@njit(cache=True)
def advance(method, params, y0, tau, E, S, Rr, mode, Einv, gs, y, W, aux, cnt, opt, info,
            finfo, M3, floor, lo, hi, Jm, errmax):
    """Integrate the fraction ``tau`` of the nominal step from ``y0`` into ``y``.

    Fixed-step methods take the whole fraction at once; a failed attempt is halved (up to
    ``opt[O_MAX_CUT]`` times) and the size doubles back after each success. The adaptive scheme
    (Sloan 1987, modified Euler with its Euler error estimate) keeps its own ΔT across steps.
    """
    n = y0.shape[0]
    for i in range(n):
        y[i] = y0[i]
    y1 = W[W_Y1]
    ystart = W[W_YSTART]
    errmax[0] = 0.0
    T = 0.0
    if method == ADAPTIVE:
        rtol = opt[O_RTOL]
        dT = min(aux[A_DT], 1.0)
        last_fail = False
        while T < tau:
            h = min(dT, tau - T)
            if tau - T - h <= 1e-14 * tau:
                h = tau - T
            for i in range(n):
                ystart[i] = y[i]
            st = substep(method, params, ystart, h, E, S, Rr, mode, Einv, gs, y1, W, aux, cnt,
                         opt, info, finfo, M3, floor, Jm)
            if st == OK:
                st = check_state(y1, lo, hi, info, finfo)
            err = aux[A_ERR] if st == OK else np.inf
            if st == OK and err <= rtol:
                for i in range(n):
                    y[i] = y1[i]
                T = T + h if T + h < tau else tau
                cnt[C_STEPS] += 1
                errmax[0] = max(errmax[0], err)
                stiff_bookkeeping(aux, cnt, opt)
                q = 1.1 if err == 0.0 else min(0.9 * math.sqrt(rtol / err), 1.1)
                if last_fail:
                    q = min(q, 1.0)
                dT = max(h * q, opt[O_DT_MIN]) if h >= dT * (1.0 - 1e-12) else max(dT, h)
                last_fail = False
            else:
                cnt[C_REJECTED] += 1
                q = 0.5 if st != OK else max(0.9 * math.sqrt(rtol / err), 0.1)
                dT = h * q
                last_fail = True
                if dT < opt[O_DT_MIN]:
                    return st if st != OK else STEP_TOO_SMALL
        aux[A_DT] = dT
        return OK
    level = 0
    maxcut = int(opt[O_MAX_CUT])
    while T < tau:
        h = min(tau / 2.0**level, tau - T)
        if tau - T - h <= 1e-14 * tau:
            h = tau - T
        for i in range(n):
            ystart[i] = y[i]
        st = substep(method, params, ystart, h, E, S, Rr, mode, Einv, gs, y1, W, aux, cnt, opt,
                     info, finfo, M3, floor, Jm)
        if st == OK:
            st = check_state(y1, lo, hi, info, finfo)
        if st == OK:
            for i in range(n):
                y[i] = y1[i]
            T = T + h if T + h < tau else tau
            cnt[C_STEPS] += 1
            if method != BACKWARD_EULER:
                stiff_bookkeeping(aux, cnt, opt)
            if level > 0:
                level -= 1
        else:
            level += 1
            cnt[C_CUTBACKS] += 1
            aux[A_HAS_PREV] = 0.0
            if level > maxcut:
                return st
    return OK


@njit(cache=True)
def illinois_point(a, ga, b, gb):
    """Next trial fraction of a bracketed event (false position; bisection if it falls out)."""
    c = (a * gb - b * ga) / (gb - ga)
    if not (a < c < b):
        c = 0.5 * (a + b)
    return c


@njit(cache=True)
def illinois_update(a, ga, b, gb, side, c, gc):
    """Shrink the bracket [a, b] of an event to the side of c where the gap gc lies; the end
    kept twice in a row has its gap halved (the Illinois modification of false position)."""
    if gc >= 0.0:
        if side == 1:
            ga *= 0.5
        return a, ga, c, gc, 1
    if side == -1:
        gb *= 0.5
    return c, gc, b, gb, -1


@njit(cache=True)
def stiff_bookkeeping(aux, cnt, opt):
    """Count accepted steps whose h|λ| exceeds the method's stability bound (NUMERICS §1.4)."""
    if aux[A_HLAM] > opt[O_STIFF_BOUND]:
        cnt[C_STIFF_STEPS] += 1
        aux[A_STIFF_RUN] += 1.0
        cnt[C_MAX_STIFF_RUN] = max(cnt[C_MAX_STIFF_RUN], int(aux[A_STIFF_RUN]))
    else:
        aux[A_STIFF_RUN] = 0.0


@njit(cache=True)
def quantity(code, y, params, qbuf):
    """A stop-event quantity: a state slot (code >= 0), p (-1), q (-2), eta = q/p (-3), or
    output ``-100 - code`` of the law's output kernel (Z, a_c ... of laws whose state holds them
    only implicitly, e.g. per-direction densities)."""
    if code >= 0:
        return y[code]
    if code <= -100:
        st = law_outputs(params, y, qbuf)
        return qbuf[-100 - code] if st == 0 else np.nan
    p = 0.5 * (y[3] + y[4])
    q = math.hypot(0.5 * (y[3] - y[4]), y[5])
    if code == -1:
        return p
    if code == -2:
        return q
    return q / p if p != 0.0 else np.inf


@njit(cache=True)
def _record(out_y, out_seg, out_sub, out_rhs, out_err, row, y, s, n_sub, n_rhs, err, cnt):
    """Write one output row (every row, or only row 1 when there are two rows); returns the
    next row, or -1 when the buffer is full."""
    K = out_y.shape[0]
    record_all = K > 2
    r_out = row if record_all else 1
    if r_out >= K:
        return -1
    for i in range(y.shape[0]):
        out_y[r_out, i] = y[i]
    out_seg[r_out] = s
    if record_all:
        out_sub[r_out] = n_sub
        out_rhs[r_out] = n_rhs
        out_err[r_out] = err
    else:
        out_sub[r_out] = cnt[C_STEPS]
        out_rhs[r_out] = cnt[C_RHS]
        out_err[r_out] = max(out_err[r_out], err)
    return r_out + 1


@njit(cache=True)
def adaptive_segment(params, y, nst, s, E, S, Rr, mode, Einv, gs, W, aux, cnt, opt, info,
                     finfo, M3, floor, lo, hi, Jm, stop_code, stop_dir, stop_val, qbuf, out_y,
                     out_seg, out_sub, out_rhs, out_err, row, gstep):
    """The adaptive scheme over a whole segment with dense output (``opt[O_DENSE]``).

    The control rates are the same in every path step of a segment, so a substep may span
    several of them; the rows at whole path steps come from the quadratic interpolant through
    the substep's start (value and slope) and end, whose error is of the order of the scheme's
    local error. A stop event is located inside the substep where it happens by regula falsi on
    the fraction of that substep, re-integrated from its start. Returns (status, row, stopped,
    path steps done).
    """
    n = y.shape[0]
    rtol = opt[O_RTOL]
    ya = np.empty(n)
    fa = np.empty(n)
    yb = np.empty(n)
    yo = np.empty(n)
    ye = np.empty(n)
    y1 = W[W_Y1]
    T = 0.0
    dT = aux[A_DT]
    next_out = 1
    last_fail = False
    stopped = False
    c_steps0 = cnt[C_STEPS]
    c_rhs0 = cnt[C_RHS]
    errrow = 0.0
    n_stop = stop_code.shape[1]
    while next_out <= nst and not stopped:
        h = min(dT, nst - T)
        last = h >= nst - T
        for i in range(n):
            ya[i] = y[i]
        st = substep(ADAPTIVE, params, ya, h, E, S, Rr, mode, Einv, gs, y1, W, aux, cnt, opt,
                     info, finfo, M3, floor, Jm)
        if st == OK:
            st = check_state(y1, lo, hi, info, finfo)
        err = aux[A_ERR] if st == OK else np.inf
        if not (st == OK and err <= rtol):
            cnt[C_REJECTED] += 1
            q = 0.5 if st != OK else max(0.9 * math.sqrt(rtol / err), 0.1)
            dT = h * q
            last_fail = True
            if dT < opt[O_DT_MIN]:
                return (st if st != OK else STEP_TOO_SMALL), row, stopped, gstep
            continue
        cnt[C_STEPS] += 1
        stiff_bookkeeping(aux, cnt, opt)
        errrow = max(errrow, err)
        for i in range(n):
            fa[i] = W[W_K1, i]
            yb[i] = y1[i]
        hb = h
        Tb = float(nst) if last else T + h
        # stop events inside this substep
        tau_best = 2.0
        for e in range(n_stop):
            d = stop_dir[s, e]
            if d == 0:
                continue
            g1 = d * (quantity(stop_code[s, e], yb, params, qbuf) - stop_val[s, e])
            if g1 < 0.0:
                continue
            g0 = d * (quantity(stop_code[s, e], ya, params, qbuf) - stop_val[s, e])
            a, ga, b, gb = 0.0, g0, 1.0, g1
            side = 0
            tol = opt[O_EVENT_TOL] * max(abs(stop_val[s, e]), 1e-300)
            for _it in range(200):
                if b - a <= 1e-15 or gb <= tol:
                    break
                c = illinois_point(a, ga, b, gb)
                cnt[C_EVENT_ITER] += 1
                st = substep(ADAPTIVE, params, ya, c * h, E, S, Rr, mode, Einv, gs, ye, W, aux,
                             cnt, opt, info, finfo, M3, floor, Jm)
                if st != OK:
                    return st, row, stopped, gstep
                gc = d * (quantity(stop_code[s, e], ye, params, qbuf) - stop_val[s, e])
                a, ga, b, gb, side = illinois_update(a, ga, b, gb, side, c, gc)
            tau_best = min(tau_best, b)
        if tau_best < 2.0:
            stopped = True
            if tau_best < 1.0:
                st = substep(ADAPTIVE, params, ya, tau_best * h, E, S, Rr, mode, Einv, gs, yb,
                             W, aux, cnt, opt, info, finfo, M3, floor, Jm)
                if st != OK:
                    return st, row, stopped, gstep
                hb = tau_best * h
                Tb = T + hb
        # rows at the whole path steps inside (T, Tb]
        while next_out <= nst and (next_out < Tb or (next_out <= Tb and not stopped)):
            th = (next_out - T) / hb
            if th >= 1.0 - 1e-12:
                for i in range(n):
                    yo[i] = yb[i]
            else:
                for i in range(n):
                    yo[i] = ya[i] + th * hb * fa[i] + th * th * (yb[i] - ya[i] - hb * fa[i])
            row = _record(out_y, out_seg, out_sub, out_rhs, out_err, row, yo, s,
                          cnt[C_STEPS] - c_steps0, cnt[C_RHS] - c_rhs0, errrow, cnt)
            if row < 0:
                return BUFFER_FULL, 0, stopped, gstep
            c_steps0 = cnt[C_STEPS]
            c_rhs0 = cnt[C_RHS]
            errrow = 0.0
            next_out += 1
            gstep += 1
        if stopped:
            row = _record(out_y, out_seg, out_sub, out_rhs, out_err, row, yb, s,
                          cnt[C_STEPS] - c_steps0, cnt[C_RHS] - c_rhs0, errrow, cnt)
            if row < 0:
                return BUFFER_FULL, 0, stopped, gstep
            gstep += 1
        for i in range(n):
            y[i] = yb[i]
        T = Tb
        q = 1.1 if err == 0.0 else min(0.9 * math.sqrt(rtol / err), 1.1)
        if last_fail:
            q = min(q, 1.0)
        if not last:
            dT = max(h * q, opt[O_DT_MIN])
        last_fail = False
    aux[A_DT] = dT
    return OK, row, stopped, gstep


@njit(cache=True)
def record_failure(info, gstep, s, aux, fail_y, y, fail_ctl, E, S, Rr, gs, mode):
    """Write a failed step's place (step, segment, law status), its start state and its packed
    control (E, S, Rr, gs, mode: the layout of N_CTL) for the case file."""
    info[I_STEP] = gstep
    info[I_SEGMENT] = s
    info[I_LAW_STATUS] = int(aux[A_LAW_STATUS])
    for i in range(y.shape[0]):
        fail_y[i] = y[i]
    for i in range(3):
        for j in range(3):
            fail_ctl[3 * i + j] = E[i, j]
            fail_ctl[9 + 3 * i + j] = S[i, j]
        fail_ctl[18 + i] = Rr[i]
        fail_ctl[21 + i] = gs[i]
    fail_ctl[24] = mode


@njit(cache=True)
def drive_point(method, params, y0, seg_row, seg_kind, seg_value, seg_abs, seg_gsig, seg_mode,
                seg_steps, seg_inc, stop_code, stop_dir, stop_val, seg_end, opt, floor, lo, hi,
                out_y, out_seg, out_sub, out_rhs, out_err, cnt, info, finfo, fail_y, fail_ctl):
    """Follow the whole path from ``y0``; returns (status, rows written).

    Path arrays (n_seg segments, 3 rows each): ``seg_row`` (n_seg,3,3) row vectors, ``seg_kind``
    (n_seg,3) 0 strain / 1 stress row, ``seg_value`` (n_seg,3) target or increment, ``seg_abs``
    (n_seg,3) 1 when the value is an absolute target, ``seg_gsig`` (n_seg,3) absolute stress
    targets for GIVEN segments, ``seg_mode`` (n_seg,), ``seg_steps`` (n_seg,) step counts used
    unless ``seg_inc`` > 0 (largest strain-row change per step), stop events (n_seg, m) as codes
    of :func:`quantity`, directions (+1 above, -1 below, 0 none) and values; ``seg_end`` 1 when a
    stop event ends the path. Output rows: every nominal step when ``out_y`` has more than two
    rows, else row 0 = start and row 1 = the latest state.
    """
    n = y0.shape[0]
    W = np.zeros((N_WORK, n))
    aux = np.zeros(N_AUX)
    aux[A_DT] = 1.0
    Jm = np.zeros((2, n, n)) if method == BACKWARD_EULER else np.zeros((2, 1, 1))
    return _follow_path(
        method, params, y0, seg_row, seg_kind, seg_value, seg_abs, seg_gsig, seg_mode,
        seg_steps, seg_inc, stop_code, stop_dir, stop_val, seg_end, opt, floor, lo, hi, out_y,
        out_seg, out_sub, out_rhs, out_err, cnt, info, finfo, fail_y, fail_ctl, np.empty(n), W,
        aux, np.zeros((N_SCRATCH, 3)), Jm, np.zeros((3, 3)), np.zeros((3, 3)), np.zeros((3, 3)),
        np.zeros(3), np.zeros(3), np.zeros(3), np.empty(n), np.empty(n), np.empty(n),
        np.zeros(1), np.zeros(N_OUTPUTS_MAX))


@njit(cache=True)
def _follow_path(method, params, y0, seg_row, seg_kind, seg_value, seg_abs, seg_gsig, seg_mode,
                 seg_steps, seg_inc, stop_code, stop_dir, stop_val, seg_end, opt, floor, lo, hi,
                 out_y, out_seg, out_sub, out_rhs, out_err, cnt, info, finfo, fail_y, fail_ctl,
                 y, W, aux, M3, Jm, E, S, Einv, R, Rr, gs, ysave, ytry, ybest, errmax, qbuf):
    """:func:`drive_point`'s body, with its workspace given (so that it can be borrowed)."""
    params = borrowed(params)
    y0 = borrowed(y0)
    seg_row = borrowed(seg_row)
    seg_kind = borrowed(seg_kind)
    seg_value = borrowed(seg_value)
    seg_abs = borrowed(seg_abs)
    seg_gsig = borrowed(seg_gsig)
    seg_mode = borrowed(seg_mode)
    seg_steps = borrowed(seg_steps)
    seg_inc = borrowed(seg_inc)
    stop_code = borrowed(stop_code)
    stop_dir = borrowed(stop_dir)
    stop_val = borrowed(stop_val)
    seg_end = borrowed(seg_end)
    opt = borrowed(opt)
    floor = borrowed(floor)
    lo = borrowed(lo)
    hi = borrowed(hi)
    out_y = borrowed(out_y)
    out_seg = borrowed(out_seg)
    out_sub = borrowed(out_sub)
    out_rhs = borrowed(out_rhs)
    out_err = borrowed(out_err)
    cnt = borrowed(cnt)
    info = borrowed(info)
    finfo = borrowed(finfo)
    fail_y = borrowed(fail_y)
    fail_ctl = borrowed(fail_ctl)
    y = borrowed(y)
    W = borrowed(W)
    aux = borrowed(aux)
    M3 = borrowed(M3)
    Jm = borrowed(Jm)
    E = borrowed(E)
    S = borrowed(S)
    Einv = borrowed(Einv)
    R = borrowed(R)
    Rr = borrowed(Rr)
    gs = borrowed(gs)
    ysave = borrowed(ysave)
    ytry = borrowed(ytry)
    ybest = borrowed(ybest)
    errmax = borrowed(errmax)
    qbuf = borrowed(qbuf)
    n = y0.shape[0]
    n_seg = seg_row.shape[0]
    K = out_y.shape[0]
    record_all = K > 2
    for i in range(n):
        y[i] = y0[i]
        out_y[0, i] = y0[i]
    out_seg[0] = 0
    out_sub[0] = 0
    out_rhs[0] = 0
    out_err[0] = 0.0
    row = 1
    gstep = 0
    for s in range(n_seg):
        for i in range(3):
            for j in range(3):
                E[i, j] = 0.0
                S[i, j] = 0.0
            start = 0.0
            for j in range(3):
                v = seg_row[s, i, j]
                if seg_kind[s, i] == 0:
                    E[i, j] = v
                    start += v * y[j]
                else:
                    S[i, j] = v
                    start += v * y[3 + j]
            R[i] = seg_value[s, i] - start if seg_abs[s, i] else seg_value[s, i]
        nst = seg_steps[s]
        if seg_inc[s] > 0.0:
            big = 0.0
            for i in range(3):
                if seg_kind[s, i] == 0:
                    big = max(big, abs(R[i]))
            if big > 0.0:
                nst = max(1, int(math.ceil(big / seg_inc[s] * (1.0 - 1e-12))))
        mode = seg_mode[s]
        for i in range(3):
            Rr[i] = R[i] / nst
            gs[i] = (seg_gsig[s, i] - y[3 + i]) / nst if mode == GIVEN else 0.0
        if mode != MIXED:
            inv3(E, Einv)
        aux[A_DET_SIGN] = 0.0
        aux[A_HAS_PREV] = 0.0
        aux[A_STIFF_RUN] = 0.0
        n_stop = stop_code.shape[1]
        stopped = False
        for e in range(n_stop):
            if stop_dir[s, e] != 0:
                g = quantity(stop_code[s, e], y, params, qbuf) - stop_val[s, e]
                if stop_dir[s, e] * g >= 0.0:
                    stopped = True
        if method == ADAPTIVE and opt[O_DENSE] > 0.0 and not stopped:
            st, row, stopped, gstep = adaptive_segment(
                params, y, nst, s, E, S, Rr, mode, Einv, gs, W, aux, cnt, opt, info, finfo, M3,
                floor, lo, hi, Jm, stop_code, stop_dir, stop_val, qbuf, out_y, out_seg,
                out_sub, out_rhs, out_err, row, gstep)
            if st != OK:
                record_failure(info, gstep, s, aux, fail_y, y, fail_ctl, E, S, Rr, gs, mode)
                cnt[C_ROWS] = row
                return st, row
            nst = 0  # the segment is done
        for _k in range(nst):
            if stopped:
                break
            for i in range(n):
                ysave[i] = y[i]
            c_rhs0 = cnt[C_RHS]
            c_steps0 = cnt[C_STEPS]
            st = advance(method, params, ysave, 1.0, E, S, Rr, mode, Einv, gs, ytry, W, aux,
                         cnt, opt, info, finfo, M3, floor, lo, hi, Jm, errmax)
            if st != OK:
                finfo[F_HLAM] = aux[A_HLAM]
                record_failure(info, gstep, s, aux, fail_y, ysave, fail_ctl, E, S, Rr, gs, mode)
                cnt[C_ROWS] = row
                return st, row
            # stop events: the earliest crossing inside the step, located on the fraction tau
            tau_best = 2.0
            for e in range(n_stop):
                d = stop_dir[s, e]
                if d == 0:
                    continue
                g1 = d * (quantity(stop_code[s, e], ytry, params, qbuf) - stop_val[s, e])
                if g1 < 0.0:
                    continue
                g0 = d * (quantity(stop_code[s, e], ysave, params, qbuf) - stop_val[s, e])
                a, ga, b, gb = 0.0, g0, 1.0, g1
                side = 0
                tol = opt[O_EVENT_TOL] * max(abs(stop_val[s, e]), 1e-300)
                for _it in range(200):
                    if b - a <= 1e-15 or gb <= tol:
                        break
                    c = illinois_point(a, ga, b, gb)
                    cnt[C_EVENT_ITER] += 1
                    st = advance(method, params, ysave, c, E, S, Rr, mode, Einv, gs, W[W_YBEST],
                                 W, aux, cnt, opt, info, finfo, M3, floor, lo, hi, Jm, errmax)
                    if st != OK:
                        info[I_STEP] = gstep
                        info[I_SEGMENT] = s
                        cnt[C_ROWS] = row
                        return st, row
                    gc = d * (quantity(stop_code[s, e], W[W_YBEST], params, qbuf) - stop_val[s, e])
                    a, ga, b, gb, side = illinois_update(a, ga, b, gb, side, c, gc)
                if b < tau_best:
                    tau_best = b
            if tau_best < 2.0:
                if tau_best < 1.0:
                    st = advance(method, params, ysave, tau_best, E, S, Rr, mode, Einv, gs,
                                 ybest, W, aux, cnt, opt, info, finfo, M3, floor, lo, hi, Jm,
                                 errmax)
                    if st != OK:
                        info[I_STEP] = gstep
                        info[I_SEGMENT] = s
                        cnt[C_ROWS] = row
                        return st, row
                    for i in range(n):
                        ytry[i] = ybest[i]
                stopped = True
            for i in range(n):
                y[i] = ytry[i]
            gstep += 1
            r_out = row if record_all else 1
            if r_out >= K:
                cnt[C_ROWS] = row
                info[I_STEP] = gstep
                return BUFFER_FULL, row
            for i in range(n):
                out_y[r_out, i] = y[i]
            out_seg[r_out] = s
            if record_all:
                out_sub[r_out] = cnt[C_STEPS] - c_steps0
                out_rhs[r_out] = cnt[C_RHS] - c_rhs0
                out_err[r_out] = errmax[0]
            else:
                out_sub[r_out] = cnt[C_STEPS]
                out_rhs[r_out] = cnt[C_RHS]
                out_err[r_out] = max(out_err[r_out], errmax[0])
            row = r_out + 1
        if stopped and seg_end[s]:
            break
    cnt[C_ROWS] = row
    return OK, row


@njit(cache=True)
def controlled_rate(params, y, E, S, Rr, mode, Einv, gs, out, aux, cnt, opt, finfo):
    """The controlled rate dy/dT alone (for the scipy reference integrator)."""
    M3 = np.zeros((N_SCRATCH, 3))
    work = np.zeros((2, y.shape[0]))
    return mixed_rate(params, y, E, S, Rr, mode, Einv, gs, out, aux, cnt, opt, finfo, M3, work)


@njit(cache=True)
def law_rate_only(params, y, deps, dsig, stress_given, out):
    """The bare law kernel (for benchmarks of the kernel throughput)."""
    return law_rate(params, y, deps, dsig, stress_given, out)


@njit(cache=True, parallel=True)
def drive_points(method, params, y0, seg_row, seg_kind, seg_value, seg_abs, seg_gsig, seg_mode,
                 seg_steps, seg_inc, stop_code, stop_dir, stop_val, seg_end, opt, floor, lo, hi,
                 out_y, out_seg, out_sub, out_rhs, out_err, cnt, info, finfo, fail_y, fail_ctl,
                 status, rows):
    """:func:`drive_point` over P points in parallel (``prange``); every per-point array has a
    leading axis P. Memory is O(P x (rows x n_state)); with two rows, O(P x n_state)."""
    for p in prange(params.shape[0]):
        st, r = drive_point(method, params[p], y0[p], seg_row, seg_kind, seg_value, seg_abs,
                            seg_gsig, seg_mode, seg_steps, seg_inc, stop_code, stop_dir,
                            stop_val, seg_end, opt, floor[p], lo, hi, out_y[p], out_seg[p],
                            out_sub[p], out_rhs[p], out_err[p], cnt[p], info[p], finfo[p],
                            fail_y[p], fail_ctl[p])
        status[p] = st
        rows[p] = r


@njit(cache=True)
def kernel_loop(params, y, deps, n):
    """Time the bare law kernel: ``n`` rate evaluations at ``y`` (the strain rate is nudged each
    call so the compiler cannot hoist the call out of the loop). Returns a checksum."""
    out = np.empty(y.shape[0])
    zero = np.zeros(3)
    d = np.empty(3)
    acc = 0.0
    for k in range(n):
        nudge = 1.0 + 1e-12 * (k & 1)
        for i in range(3):
            d[i] = deps[i] * nudge
        st = law_rate(params, y, d, zero, False, out)
        acc += out[y.shape[0] - 1] + st
    return acc


@njit(cache=True, parallel=True)
def kernel_points(params, y, deps, n):
    """:func:`kernel_loop` at each of P points (rows of ``params`` and ``y``) in parallel."""
    acc = np.zeros(params.shape[0])
    for p in prange(params.shape[0]):
        acc[p] = kernel_loop(params[p], y[p], deps, n)
    return acc
