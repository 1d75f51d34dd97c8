"""Compiled driver: mixed control, the integrators, stop events, cut-backs, the path loop.

This module is a **template**. It calls the law through four global names, ``law_rate``,
``law_tangent``, ``law_jacobian`` and ``law_outputs``, imported from :mod:`granfab.driver._stub`.
:mod:`granfab.driver.codegen` writes a copy of this file per law with that import line pointing
at the law's kernels, so every function here compiles with the law inlined and is cached by numba
(a dispatcher passed as an *argument* is never served from numba's cache: it is a dynamic global).
The copy also sets ``STAGE_NRT``: False for a law whose rate and tangent kernels are marked
allocation-free, and then the per-stage functions compile without reference counting.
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

from granfab.driver import butcher
from granfab.driver._stub import law_jacobian, law_outputs, law_rate, law_tangent  # LAW-BINDING
from granfab.driver.methods import Method
from granfab.driver.numerics import (
    check_finite,
    illinois_point,
    illinois_update,
    inv3,
    inv3_values,
    lu_factor,
    lu_solve,
    sloan_error,
    wnorm,
    wnorm2,
)
from granfab.driver.records import (
    Work,
    borrow_buffers,
    borrow_path,
    borrow_work,
    point_buffers,
)
from granfab.laws.borrow import borrowed

# numba's reference counting in the per-stage functions; codegen turns it off for a law whose
# rate and tangent kernels allocate nothing (EvolutionLaw.kernels_allocate, allocation_free)
STAGE_NRT = True  # LAW-NRT
# which integrators this copy compiles: the fixed-step explicit ones (forward Euler, Heun, RK4)
# and the others (adaptive, backward Euler: error control, dense output, Newton with the law's
# Jacobian). numba drops a branch on a False module constant before typing it, so a copy with
# one family compiles about half the code; codegen writes one copy per family in use.
EXPLICIT_METHODS, OTHER_METHODS = True, True  # LAW-METHODS

# methods (numba folds the enum members to integer constants)
FORWARD_EULER = Method.FORWARD_EULER
HEUN = Method.HEUN
RK4 = Method.RK4
ADAPTIVE = Method.ADAPTIVE
BACKWARD_EULER = Method.BACKWARD_EULER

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
STEP_LIMIT = 9  # the adaptive scheme took more than opt[O_MAX_TINY] tiny substeps a path step

# A literal argument (False, 0, 1, a Method member) makes numba compile the function it calls once
# more, for that Literal type beside the run-time one: the law's rate kernel (about 10 s a law)
# and the template's own stages. Such arguments are therefore passed as np.bool_(...) or
# np.int64(...), which numba types as bool and int64.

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
O_MAX_TINY = 12  # adaptive: most substeps shorter than TINY * dt_min a path step may take
TINY = 1.0e3
N_OPTIONS = 13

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
C_MIXED_ITER = 11  # records.N_COUNTERS slots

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
I_INDEX = 3  # records.N_INFO slots
F_VALUE = 0
F_COND = 1
F_HLAM = 2  # records.N_FINFO slots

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
W_PIV = 13  # backward Euler: the row swaps of the LU factors (as floats)
W_SEG_A = 14  # adaptive_segment: substep start, its slope, end, output row, event trial
W_SEG_F = 15
W_SEG_B = 16
W_SEG_O = 17
W_SEG_E = 18
N_WORK = 19

NOT_PROVIDED = -1

# rows of the control-and-scratch array X (N_X, 3) of one point: the segment's rows and their
# inverse, then 3-vector scratch (one array, so each stage call passes one argument, not ten)
X_E = 0  # 0..2: strain coefficients E of the control rows
X_S = 3  # 3..5: stress coefficients S
X_EINV = 6  # 6..8: E^-1 (segments without mixed rows)
X_R = 9  # the rows' whole change over the segment
X_RR = 10  # ... per path step (Rr = R / n)
X_GS = 11  # stress rate of a GIVEN segment per path step
X_D = 12  # 12..14: the law's tangent
X_DEPS = 15  # the strain rate that meets the rows
X_ZERO = 16  # zeros (the stress rate when the law computes it)
X_DIR = 17  # a trial strain rate (finite-difference tangent)
X_DSIG = 18  # the stress rate handed to the law's Jacobian
N_X = 19
N_OUTPUTS_MAX = 32  # outputs a law's output kernel may write

# the explicit schemes' Butcher tableaux as compile-time constants (granfab.driver.butcher)
TAB_FORWARD_EULER = butcher.constants(Method.FORWARD_EULER)
TAB_HEUN = butcher.constants(Method.HEUN)
TAB_RK4 = butcher.constants(Method.RK4)
TAB_ADAPTIVE = butcher.constants(Method.ADAPTIVE)

# stop-event quantity codes besides a state slot (>= 0): see quantity
Q_P = -1
Q_Q = -2
Q_ETA = -3
Q_OUTPUT0 = -100  # output k of the law's output kernel is Q_OUTPUT0 - k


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
            st = law_rate(params, y, d, zero, np.bool_(False), tmp2)
            cnt[C_RHS] += 1
            if st != 0:
                return st
            for i in range(3):
                D[i, j] = tmp2[3 + i]
        return 0
    for i in range(3):
        d[i] = deps[i]
    st = law_rate(params, y, d, zero, np.bool_(False), tmp)
    cnt[C_RHS] += 1
    if st != 0:
        return st
    dn = max(abs(d[0]), abs(d[1]), abs(d[2]), 1e-8)
    for j in range(3):
        h = 1e-7 * dn
        d[j] = deps[j] + h
        st = law_rate(params, y, d, zero, np.bool_(False), tmp2)
        cnt[C_RHS] += 1
        d[j] = deps[j]
        if st != 0:
            return st
        for i in range(3):
            D[i, j] = (tmp2[3 + i] - tmp[3 + i]) / h
    return 0


@njit(cache=True, inline="always")
def row_residual(E, S, Rr, out, i, d0, d1, d2, a0, a1, a2):
    """(residual of control row ``i`` at strain rate ``d`` and stress rate ``out[3:6]``, the size
    of its terms before they cancel: ``|Rr_i| + sum_j |A_ij d_j|``)."""
    a = E[i, 0] * d0 + E[i, 1] * d1 + E[i, 2] * d2
    b = S[i, 0] * out[3] + S[i, 1] * out[4] + S[i, 2] * out[5]
    return a + b - Rr[i], abs(Rr[i]) + abs(a0 * d0) + abs(a1 * d1) + abs(a2 * d2)


@njit(cache=True, inline="always")
def control_entry(E, S, D, i, j):
    """Entry (i, j) of the control rows' tangent ``A = E + S D``."""
    return E[i, j] + S[i, 0] * D[0, j] + S[i, 1] * D[1, j] + S[i, 2] * D[2, j]


@njit(cache=True, _nrt=STAGE_NRT)
def mixed_rate(params, y, X, mode, out, W, aux, cnt, opt, finfo):
    """dy/dT at ``y`` under the rows ``E ε' + S σ' = Rr`` held in ``X`` (see the module docstring).

    Mixed rows are solved by Newton on the law's tangent ``A = E + S D``; ``A`` with its stress
    rows scaled to unit size must stay well conditioned and keep the sign of its determinant
    along the segment (the sign flips where the controlled second-order work vanishes: a peak
    under stress control, loss of controllability), else UNCONTROLLABLE. ``A`` and its inverse
    live in scalars, not arrays, so the solve stays in registers.
    """
    deps = X[X_DEPS]
    Rr = X[X_RR]
    gs = X[X_GS]
    if mode != MIXED:
        Einv = X[X_EINV:X_EINV + 3]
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
    E = X[X_E:X_E + 3]
    S = X[X_S:X_S + 3]
    D = X[X_D:X_D + 3]
    d0 = aux[A_DEPS]
    d1 = aux[A_DEPS + 1]
    d2 = aux[A_DEPS + 2]
    r0 = 0.0
    r1 = 0.0
    r2 = 0.0
    tol = opt[O_MIXED_TOL]
    maxit = int(opt[O_MIXED_MAXIT])
    for it in range(maxit):
        cnt[C_MIXED_ITER] += 1
        deps[0] = d0
        deps[1] = d1
        deps[2] = d2
        st = tangent(params, y, deps, D, W[W_TMP], W[W_TMP2], X[X_ZERO], X[X_DIR], cnt, it == 0)
        if st != 0:
            aux[A_LAW_STATUS] = st
            return LAW_FAILURE
        a00 = control_entry(E, S, D, 0, 0)
        a01 = control_entry(E, S, D, 0, 1)
        a02 = control_entry(E, S, D, 0, 2)
        a10 = control_entry(E, S, D, 1, 0)
        a11 = control_entry(E, S, D, 1, 1)
        a12 = control_entry(E, S, D, 1, 2)
        a20 = control_entry(E, S, D, 2, 0)
        a21 = control_entry(E, S, D, 2, 1)
        a22 = control_entry(E, S, D, 2, 2)
        det, b00, b01, b02, b10, b11, b12, b20, b21, b22 = inv3_values(
            a00, a01, a02, a10, a11, a12, a20, a21, a22)
        # conditioning with every row scaled to unit max-norm (strain rows are O(1) already)
        s0 = max(abs(a00), abs(a01), abs(a02))
        s1 = max(abs(a10), abs(a11), abs(a12))
        s2 = max(abs(a20), abs(a21), abs(a22))
        if det == 0.0 or s0 * s1 * s2 == 0.0:
            finfo[F_COND] = np.inf
            return UNCONTROLLABLE
        ni = max(abs(b00) * s0 + abs(b01) * s1 + abs(b02) * s2,
                 abs(b10) * s0 + abs(b11) * s1 + abs(b12) * s2,
                 abs(b20) * s0 + abs(b21) * s1 + abs(b22) * s2)
        t0 = 1.0 / s0
        t1 = 1.0 / s1
        t2 = 1.0 / s2
        n1 = max(abs(a00) * t0 + abs(a10) * t1 + abs(a20) * t2,
                 abs(a01) * t0 + abs(a11) * t1 + abs(a21) * t2,
                 abs(a02) * t0 + abs(a12) * t1 + abs(a22) * t2)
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
            d0 = b00 * Rr[0] + b01 * Rr[1] + b02 * Rr[2]
            d1 = b10 * Rr[0] + b11 * Rr[1] + b12 * Rr[2]
            d2 = b20 * Rr[0] + b21 * Rr[1] + b22 * Rr[2]
        else:
            d0 -= b00 * r0 + b01 * r1 + b02 * r2
            d1 -= b10 * r0 + b11 * r1 + b12 * r2
            d2 -= b20 * r0 + b21 * r1 + b22 * r2
        deps[0] = d0
        deps[1] = d1
        deps[2] = d2
        st = law_rate(params, y, deps, gs, np.bool_(False), out)
        cnt[C_RHS] += 1
        if st != 0:
            aux[A_LAW_STATUS] = st
            return LAW_FAILURE
        if not check_finite(out):
            return NON_FINITE
        r0, z0 = row_residual(E, S, Rr, out, 0, d0, d1, d2, a00, a01, a02)
        r1, z1 = row_residual(E, S, Rr, out, 1, d0, d1, d2, a10, a11, a12)
        r2, z2 = row_residual(E, S, Rr, out, 2, d0, d1, d2, a20, a21, a22)
        if abs(r0) <= tol * z0 and abs(r1) <= tol * z1 and abs(r2) <= tol * z2:
            aux[A_DEPS] = d0
            aux[A_DEPS + 1] = d1
            aux[A_DEPS + 2] = d2
            return OK
    return MIXED_NOT_CONVERGED


@njit(cache=True, _nrt=STAGE_NRT)
def check_state(y, lo, hi, info, finfo):
    """OK, or NON_FINITE / OUT_OF_BOUNDS with the first bad slot in ``info`` and ``finfo``."""
    ok = True
    for i in range(y.shape[0]):  # branch-free pass first: a NaN fails every comparison
        v = y[i]
        ok &= (v - v == 0.0) & (v >= lo[i]) & (v <= hi[i])
    if ok:
        return OK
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


@njit(cache=True, inline="always")
def rk_combine(y0, h, W, num, den, m, out):
    """``out = y0 + h (Σ_j num[j] k_j) / den`` over the first ``m`` slopes ``k_j = W[W_K1 + j]``
    (a Butcher row as numerators over one denominator); zero coefficients are skipped, so a
    row rounds exactly as its hand-written sum."""
    for i in range(y0.shape[0]):
        acc = 0.0
        first = True
        for j in range(m):
            if num[j] != 0.0:
                term = num[j] * W[W_K1 + j, i]
                acc = term if first else acc + term
                first = False
        out[i] = y0[i] + h * acc / den


@njit(cache=True, inline="always")
def explicit_rk(tab, params, y0, h, mode, y1, w):
    """(status, h|λ|): one explicit Runge–Kutta step of the tableau ``tab``
    (:func:`granfab.driver.butcher.constants`) from ``y0`` into ``y1``, its first slope already
    in ``W[W_K1]``. h|λ| from the first two slopes, or for one stage from the slopes of this
    step and the step before."""
    a_num, a_den, b_num, b_den, c2 = tab
    W, aux = w.W, w.aux
    n = y0.shape[0]
    k1 = W[W_K1]
    k2 = W[W_K2]
    ya = W[W_YA]
    ns = len(b_num)
    for j in range(1, ns):  # stage j from the stages before it, then its slope
        rk_combine(y0, h, W, a_num[j], a_den[j], j, ya)
        st = mixed_rate(params, ya, w.X, mode, W[W_K1 + j], W, aux, w.cnt, w.opt, w.finfo)
        if st != OK:
            return st, 0.0
    rk_combine(y0, h, W, b_num, b_den, ns, y1)
    hlam = 0.0
    if ns > 1:
        for i in range(n):
            ya[i] = k2[i] - k1[i]
        nk, nd = wnorm2(k1, ya, y0, w.floor)
        if nk > 0.0:
            hlam = nd / nk / c2
    else:
        prev_k = W[W_PREV_K]
        prev_y = W[W_PREV_Y]
        if aux[A_HAS_PREV] > 0.0:
            for i in range(n):
                ya[i] = y0[i] - prev_y[i]
                k2[i] = k1[i] - prev_k[i]
            dy, dk = wnorm2(ya, k2, y0, w.floor)
            if dy > 0.0:
                hlam = h * dk / dy
        for i in range(n):
            prev_k[i] = k1[i]
            prev_y[i] = y0[i]
        aux[A_HAS_PREV] = 1.0
    return OK, hlam


@njit(cache=True, _nrt=STAGE_NRT)
def substep(method, params, y0, h, mode, y1, w):
    """One step of size ``h`` (fraction of the nominal step) from ``y0`` into ``y1``."""
    W, aux = w.W, w.aux
    st = mixed_rate(params, y0, w.X, mode, W[W_K1], W, aux, w.cnt, w.opt, w.finfo)
    if st != OK:
        return st
    hlam = 0.0
    if EXPLICIT_METHODS and method == FORWARD_EULER:
        st, hlam = explicit_rk(TAB_FORWARD_EULER, params, y0, h, mode, y1, w)
    elif EXPLICIT_METHODS and method == HEUN:
        st, hlam = explicit_rk(TAB_HEUN, params, y0, h, mode, y1, w)
    elif EXPLICIT_METHODS and method == RK4:
        st, hlam = explicit_rk(TAB_RK4, params, y0, h, mode, y1, w)
    elif OTHER_METHODS and method == ADAPTIVE:
        st, hlam = explicit_rk(TAB_ADAPTIVE, params, y0, h, mode, y1, w)
        if st == OK:
            aux[A_ERR] = sloan_error(W[W_K1], W[W_K2], h, y1, w.floor)
    elif OTHER_METHODS:  # BACKWARD_EULER: y1 = y0 + h f(y1), Newton with the law's Jacobian
        st = backward_euler(params, y0, h, mode, y1, w)
    if st != OK:
        return st
    aux[A_HLAM] = hlam
    return OK


@njit(cache=True, _nrt=STAGE_NRT)
def backward_euler(params, y0, h, mode, y1, w):
    """Solve ``G(y1) = y1 − y0 − h f(y1) = 0`` by Newton (Euler predictor).

    The iteration matrix is ``I − h J`` with ``J`` the law's Jacobian at fixed strain and stress
    rates (exact for strain control; a modified Newton under mixed control), or forward
    differences of the whole controlled rate ``f`` when the law has none. It is formed once per
    step, at the predictor.
    """
    X, W, aux, cnt, opt, finfo, floor, Jm = w.X, w.W, w.aux, w.cnt, w.opt, w.finfo, w.floor, w.Jm
    n = y0.shape[0]
    k1 = W[W_K1]
    fy = W[W_K2]
    tmp = W[W_K3]
    G = W[W_K4]
    for i in range(n):
        y1[i] = y0[i] + h * k1[i]
    st = mixed_rate(params, y1, X, mode, fy, W, aux, cnt, opt, finfo)
    if st != OK:
        return st
    deps = X[X_DEPS]
    dsig = X[X_DSIG]
    for i in range(3):
        dsig[i] = fy[3 + i] if mode != GIVEN else X[X_GS, i]
    st = jacobian_at(params, y1, deps, dsig, mode == GIVEN, Jm[0])
    cnt[C_JAC] += 1
    if st == NOT_PROVIDED:
        ys = W[W_YA]
        for j in range(n):
            for i in range(n):
                ys[i] = y1[i]
            dj = 1e-7 * max(abs(y1[j]), floor[j] * 1e3)
            ys[j] = y1[j] + dj
            st = mixed_rate(params, ys, X, mode, tmp, W, aux, cnt, opt, finfo)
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
    piv = W[W_PIV]
    if not lu_factor(M, piv):
        return NEWTON_FAILED
    tol = opt[O_NEWTON_TOL]
    for _it in range(int(opt[O_NEWTON_MAXIT])):
        cnt[C_NEWTON] += 1
        for i in range(n):
            G[i] = y1[i] - y0[i] - h * fy[i]
        lu_solve(M, piv, G)  # G becomes the Newton update
        for i in range(n):
            y1[i] -= G[i]
        st = mixed_rate(params, y1, X, mode, fy, W, aux, cnt, opt, finfo)
        if st != OK:
            return st
        if wnorm(G, y1, floor) <= tol:
            return OK
    return NEWTON_FAILED


@njit(cache=True, _nrt=True)  # the law's Jacobian kernel may allocate
def jacobian_at(params, y, deps, dsig, stress_given, J):
    """The law's Jacobian kernel, compiled with numba's runtime whatever the stage loop's."""
    return law_jacobian(params, y, deps, dsig, stress_given, J)


@njit(cache=True, inline="always")
def attempt(method, params, y, T, h, tau, mode, y1, w):
    """(status, h): one substep from ``y`` at fraction ``T`` of ``tau`` into ``y1``, its size
    ``h`` stretched to end exactly at ``tau`` when it falls short by round-off only, the result
    checked against the state bounds."""
    if tau - T - h <= 1e-14 * tau:
        h = tau - T
    ystart = w.W[W_YSTART]
    for i in range(y.shape[0]):
        ystart[i] = y[i]
    st = substep(method, params, ystart, h, mode, y1, w)
    if st == OK:
        st = check_state(y1, w.lo, w.hi, w.info, w.finfo)
    return st, h


@njit(cache=True, _nrt=STAGE_NRT)
def advance(method, params, y0, tau, mode, y, w):
    """Integrate the fraction ``tau`` of the nominal step from ``y0`` into ``y``.

    Fixed-step methods take the whole fraction at once; a failed attempt is halved (up to
    ``opt[O_MAX_CUT]`` times) and the size doubles back after each success. The adaptive scheme
    (Sloan 1987, modified Euler with its Euler error estimate) keeps its own ΔT across steps.
    """
    aux, cnt, opt, errmax = w.aux, w.cnt, w.opt, w.errmax
    n = y0.shape[0]
    for i in range(n):
        y[i] = y0[i]
    y1 = w.W[W_Y1]
    errmax[0] = 0.0
    T = 0.0
    if OTHER_METHODS and method == ADAPTIVE:
        rtol = opt[O_RTOL]
        dT = min(aux[A_DT], 1.0)
        last_fail = False
        tiny = 0
        while T < tau:
            st, h = attempt(method, params, y, T, min(dT, tau - T), tau, mode, y1, w)
            if h < TINY * opt[O_DT_MIN] and h < tau - T:
                tiny += 1
                if tiny > opt[O_MAX_TINY]:
                    return STEP_LIMIT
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
        st, h = attempt(method, params, y, T, min(tau / 2.0**level, tau - T), tau, mode, y1, w)
        if st == OK:
            for i in range(n):
                y[i] = y1[i]
            T = T + h if T + h < tau else tau
            cnt[C_STEPS] += 1
            if not (OTHER_METHODS and method == BACKWARD_EULER):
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


@njit(cache=True, _nrt=STAGE_NRT)
def earliest_event(within_substep, method, params, y0, y1, h, ytrial, s, mode, w, path):
    """(status, tau): the earliest stop event of segment ``s`` crossed between ``y0`` and
    ``y1`` (fractions 0 and 1 of a step), located on the fraction by false position (Illinois);
    tau = 2 if none crosses. Each trial fraction c is integrated afresh from ``y0`` into
    ``ytrial``: one adaptive substep of size c h when ``within_substep`` (the dense-output
    segment), else ``advance`` over the fraction c of the path step (``h`` unused)."""
    stop_code, stop_dir, stop_val = path.stop_code, path.stop_dir, path.stop_val
    cnt, opt, qbuf = w.cnt, w.opt, w.qbuf
    tau_best = 2.0
    for e in range(stop_code.shape[1]):
        d = stop_dir[s, e]
        if d == 0:
            continue
        g1 = d * (quantity(stop_code[s, e], y1, params, qbuf) - stop_val[s, e])
        if g1 < 0.0:
            continue
        g0 = d * (quantity(stop_code[s, e], y0, params, qbuf) - stop_val[s, e])
        a, ga, b, gb = 0.0, g0, 1.0, g1
        side = np.int64(0)
        tol = opt[O_EVENT_TOL] * max(abs(stop_val[s, e]), 1e-300)
        for _it in range(200):
            if b - a <= 1e-15 or gb <= tol:
                break
            c = illinois_point(a, ga, b, gb)
            cnt[C_EVENT_ITER] += 1
            if OTHER_METHODS and within_substep:
                st = substep(np.int64(ADAPTIVE), params, y0, c * h, mode, ytrial, w)
            else:
                st = advance(method, params, y0, c, mode, ytrial, w)
            if st != OK:
                return st, tau_best
            gc = d * (quantity(stop_code[s, e], ytrial, params, qbuf) - stop_val[s, e])
            a, ga, b, gb, side = illinois_update(a, ga, b, gb, side, c, gc)
        tau_best = min(tau_best, b)
    return OK, tau_best


@njit(cache=True, _nrt=STAGE_NRT)
def stiff_bookkeeping(aux, cnt, opt):
    """Count accepted steps whose h|λ| exceeds the method's stability bound (Shampine 1977)."""
    if aux[A_HLAM] > opt[O_STIFF_BOUND]:
        cnt[C_STIFF_STEPS] += 1
        aux[A_STIFF_RUN] += 1.0
        cnt[C_MAX_STIFF_RUN] = max(cnt[C_MAX_STIFF_RUN], int(aux[A_STIFF_RUN]))
    else:
        aux[A_STIFF_RUN] = 0.0


@njit(cache=True, _nrt=True)  # the law's output kernel may allocate
def quantity(code, y, params, qbuf):
    """A stop-event quantity: a state slot (code >= 0), p (Q_P), q (Q_Q), eta = q/p (Q_ETA),
    or output ``Q_OUTPUT0 - code`` of the law's output kernel (Z, a_c ... of laws whose state
    holds them only implicitly, e.g. per-direction densities). The one definition every
    integrator uses, the scipy reference included."""
    if code >= 0:
        return y[code]
    if code <= Q_OUTPUT0:
        st = law_outputs(params, y, qbuf)
        return qbuf[Q_OUTPUT0 - code] if st == 0 else np.nan
    p = 0.5 * (y[3] + y[4])
    q = math.hypot(0.5 * (y[3] - y[4]), y[5])
    if code == Q_P:
        return p
    if code == Q_Q:
        return q
    return q / p if p != 0.0 else np.inf


@njit(cache=True, _nrt=STAGE_NRT)
def _record(out, row, y, s, n_sub, n_rhs, err):
    """Write one output row into ``out``, a point's
    :class:`~granfab.driver.records.DriveBuffers` (every row, or only row 1 when there are two
    rows); returns the next row, or -1 when the buffer is full."""
    out_y, out_seg, out_sub, out_rhs, out_err, cnt = (out.out_y, out.out_seg, out.out_sub,
                                                      out.out_rhs, out.out_err, out.cnt)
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


@njit(cache=True, _nrt=STAGE_NRT)
def adaptive_segment(params, y, nst, s, mode, w, path, out, row, gstep):
    """The adaptive scheme over a whole segment with dense output (``opt[O_DENSE]``).

    The control rates are the same in every path step of a segment, so a substep may span
    several of them; the rows at whole path steps come from the quadratic interpolant through
    the substep's start (value and slope) and end, whose error is of the order of the scheme's
    local error. A stop event is located inside the substep where it happens by regula falsi on
    the fraction of that substep, re-integrated from its start. Returns (status, row, stopped,
    path steps done).
    """
    W, aux, cnt, opt, info, finfo, lo, hi = w.W, w.aux, w.cnt, w.opt, w.info, w.finfo, w.lo, w.hi
    n = y.shape[0]
    rtol = opt[O_RTOL]
    ya = W[W_SEG_A]
    fa = W[W_SEG_F]
    yb = W[W_SEG_B]
    yo = W[W_SEG_O]
    ye = W[W_SEG_E]
    y1 = W[W_Y1]
    T = 0.0
    dT = aux[A_DT]
    next_out = 1
    last_fail = False
    stopped = False
    c_steps0 = cnt[C_STEPS]
    c_rhs0 = cnt[C_RHS]
    errrow = 0.0
    tiny = 0
    while next_out <= nst and not stopped:
        h = min(dT, nst - T)
        if h < TINY * opt[O_DT_MIN] and h < nst - T:
            tiny += 1
            if tiny > opt[O_MAX_TINY] * nst:
                return STEP_LIMIT, row, stopped, gstep
        last = h >= nst - T
        for i in range(n):
            ya[i] = y[i]
        st = substep(np.int64(ADAPTIVE), params, ya, h, mode, y1, w)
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
        # stop events inside this substep (errmax, the W[W_SEG_E] slot, is advance's only)
        st, tau_best = earliest_event(np.bool_(True), np.int64(ADAPTIVE), params, ya, yb, h, ye,
                                      s, mode, w, path)
        if st != OK:
            return st, row, stopped, gstep
        if tau_best < 2.0:
            stopped = True
            if tau_best < 1.0:
                st = substep(np.int64(ADAPTIVE), params, ya, tau_best * h, mode, yb, w)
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
            row = _record(out, row, yo, s, cnt[C_STEPS] - c_steps0, cnt[C_RHS] - c_rhs0, errrow)
            if row < 0:
                return BUFFER_FULL, 0, stopped, gstep
            c_steps0 = cnt[C_STEPS]
            c_rhs0 = cnt[C_RHS]
            errrow = 0.0
            next_out += 1
            gstep += 1
        if stopped:
            row = _record(out, row, yb, s, cnt[C_STEPS] - c_steps0, cnt[C_RHS] - c_rhs0, errrow)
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


@njit(cache=True, _nrt=STAGE_NRT)
def record_failure(out, gstep, s, w, y, mode):
    """Write a failed step's place (step, segment, law status), its start state and its packed
    control (E, S, Rr, gs, mode: the layout of records.N_CTL) into ``out`` for the case file."""
    info, fail_y, fail_ctl, aux, X = out.info, out.fail_y, out.fail_ctl, w.aux, w.X
    info[I_STEP] = gstep
    info[I_SEGMENT] = s
    info[I_LAW_STATUS] = int(aux[A_LAW_STATUS])
    for i in range(y.shape[0]):
        fail_y[i] = y[i]
    for i in range(3):
        for j in range(3):
            fail_ctl[3 * i + j] = X[X_E + i, j]
            fail_ctl[9 + 3 * i + j] = X[X_S + i, j]
        fail_ctl[18 + i] = X[X_RR, i]
        fail_ctl[21 + i] = X[X_GS, i]
    fail_ctl[24] = mode


@njit(cache=True)
def drive_point(method, params, y0, path, opt, floor, lo, hi, out):
    """Follow the whole path (a :class:`~granfab.driver.records.PackedPath`) from ``y0`` with
    the options vector ``opt``, error floors and state bounds ``lo``/``hi``, writing into
    ``out`` (one point's :class:`~granfab.driver.records.DriveBuffers`); returns (status, rows
    written). Output rows: every nominal step when ``out.out_y`` has more than two rows, else
    row 0 = start and row 1 = the latest state.
    """
    n = y0.shape[0]
    aux = np.zeros(N_AUX)
    aux[A_DT] = 1.0
    Jm = np.zeros((2, n, n)) if method == BACKWARD_EULER else np.zeros((2, 1, 1))
    w = Work(np.zeros((N_X, 3)), np.zeros((N_WORK, n)), aux, Jm, out.cnt, out.info, out.finfo,
             opt, floor, lo, hi, np.zeros(1), np.zeros(N_OUTPUTS_MAX))
    return _follow_path(method, params, y0, path, out, w, np.empty(n), np.empty(n), np.empty(n),
                        np.empty(n))


@njit(cache=True, _nrt=STAGE_NRT)
def _follow_path(method, params, y0, path, out, w, y, ysave, ytry, ybest):
    """:func:`drive_point`'s body, with its workspace ``w`` and state rows given (so that they
    can be borrowed)."""
    params = borrowed(params)
    y0 = borrowed(y0)
    path = borrow_path(path)
    out = borrow_buffers(out)
    w = borrow_work(w)
    y = borrowed(y)
    ysave = borrowed(ysave)
    ytry = borrowed(ytry)
    ybest = borrowed(ybest)
    (seg_row, seg_kind, seg_value, seg_abs, seg_gsig, seg_mode, seg_steps, seg_inc, stop_code,
     stop_dir, stop_val, seg_end, _) = path
    out_y, out_seg, out_sub, out_rhs, out_err = out[0:5]
    X, W, aux, cnt, info, finfo = w.X, w.W, w.aux, w.cnt, w.info, w.finfo
    opt, errmax, qbuf = w.opt, w.errmax, w.qbuf
    E = X[X_E:X_E + 3]
    S = X[X_S:X_S + 3]
    Einv = X[X_EINV:X_EINV + 3]
    R = X[X_R]
    Rr = X[X_RR]
    gs = X[X_GS]
    n = y0.shape[0]
    n_seg = seg_row.shape[0]
    for i in range(n):
        y[i] = y0[i]
        out_y[0, i] = y0[i]
    out_seg[0] = 0
    out_sub[0] = 0
    out_rhs[0] = 0
    out_err[0] = 0.0
    row = np.int64(1)
    gstep = np.int64(0)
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
        if OTHER_METHODS and method == ADAPTIVE and opt[O_DENSE] > 0.0 and not stopped:
            st, row, stopped, gstep = adaptive_segment(params, y, nst, s, mode, w, path, out,
                                                       row, gstep)
            if st != OK:
                record_failure(out, gstep, s, w, y, mode)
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
            st = advance(method, params, ysave, 1.0, mode, ytry, w)
            if st != OK:
                finfo[F_HLAM] = aux[A_HLAM]
                record_failure(out, gstep, s, w, ysave, mode)
                cnt[C_ROWS] = row
                return st, row
            # stop events: the earliest crossing inside the step, located on the fraction tau
            st, tau_best = earliest_event(np.bool_(False), method, params, ysave, ytry, 1.0,
                                          W[W_YBEST], s, mode, w, path)
            if st != OK:
                info[I_STEP] = gstep
                info[I_SEGMENT] = s
                cnt[C_ROWS] = row
                return st, row
            if tau_best < 2.0:
                if tau_best < 1.0:
                    st = advance(method, params, ysave, tau_best, mode, ybest, w)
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
            new_row = _record(out, row, y, s, cnt[C_STEPS] - c_steps0, cnt[C_RHS] - c_rhs0,
                              errmax[0])
            if new_row < 0:
                cnt[C_ROWS] = row
                info[I_STEP] = gstep
                return BUFFER_FULL, row
            row = new_row
        if stopped and seg_end[s]:
            break
    cnt[C_ROWS] = row
    return OK, row


@njit(cache=True)
def controlled_rate(params, y, X, mode, out, W, aux, cnt, opt, finfo):
    """The controlled rate dy/dT alone (for the scipy reference integrator), with the control
    rows in ``X`` (layout X_*) and the workspace ``W`` (N_WORK, n_state) built once per segment."""
    return mixed_rate(params, y, X, mode, out, W, aux, cnt, opt, finfo)


@njit(cache=True)
def law_rate_only(params, y, deps, dsig, stress_given, out):
    """The bare law kernel (for benchmarks of the kernel throughput)."""
    return law_rate(params, y, deps, dsig, stress_given, out)


@njit(cache=True, parallel=True)
def drive_points(method, params, y0, path, opt, floor, lo, hi, out, status, rows):
    """:func:`drive_point` over P points in parallel (``prange``): ``params``, ``y0``,
    ``floor`` and every field of ``out`` have a leading axis P, and each point's status and
    rows written land in ``status`` and ``rows``. Memory is O(P x (rows x n_state)); with two
    rows, O(P x n_state)."""
    for p in prange(params.shape[0]):
        st, r = drive_point(method, params[p], y0[p], path, opt, floor[p], lo, hi,
                            point_buffers(out, p))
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
        st = law_rate(params, y, d, zero, np.bool_(False), out)
        acc += out[y.shape[0] - 1] + st
    return acc


@njit(cache=True, parallel=True)
def kernel_points(params, y, deps, n):
    """:func:`kernel_loop` at each of P points (rows of ``params`` and ``y``) in parallel."""
    acc = np.zeros(params.shape[0])
    for p in prange(params.shape[0]):
        acc[p] = kernel_loop(params[p], y[p], deps, n)
    return acc
