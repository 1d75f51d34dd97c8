"""Compiled numerical helpers of the driver that never call the law: 3x3 inverse, LU, norms,
Sloan's error measure, the Illinois steps of event location.

They live here, not in the per-law kernel template (:mod:`granfab.driver._kernels`), so they
are compiled and cached once for every law. None of them allocates, so they are compiled
without numba's reference counting (``_nrt=False``) whatever the calling stage's setting; the
small ones are inlined into their callers (``inline="always"``) so that their scalars stay in
registers. The generated driver modules' digest covers this file
(:func:`granfab.driver.codegen._granfab_kernel_sources`): numba's own cache would not notice a
change in a function that a cached function calls.
"""

from __future__ import annotations

import math

from numba import njit


@njit(cache=True, inline="always")
def inv3_values(a00, a01, a02, a10, a11, a12, a20, a21, a22):
    """(det, the inverse's nine entries row by row) of a 3x3 matrix by cofactors; det = 0 and
    zeros when it is singular or not finite. Scalars in and out: they stay in registers."""
    c00 = a11 * a22 - a12 * a21
    c01 = a12 * a20 - a10 * a22
    c02 = a10 * a21 - a11 * a20
    det = a00 * c00 + a01 * c01 + a02 * c02
    if det == 0.0 or not math.isfinite(det):
        return 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0
    r = 1.0 / det
    return (det, c00 * r, (a02 * a21 - a01 * a22) * r, (a01 * a12 - a02 * a11) * r,
            c01 * r, (a00 * a22 - a02 * a20) * r, (a02 * a10 - a00 * a12) * r,
            c02 * r, (a01 * a20 - a00 * a21) * r, (a00 * a11 - a01 * a10) * r)


@njit(cache=True, inline="always")
def inv3(A, Ainv):
    """Inverse of a 3x3 matrix into ``Ainv``; returns the determinant (0: singular)."""
    det, b00, b01, b02, b10, b11, b12, b20, b21, b22 = inv3_values(
        A[0, 0], A[0, 1], A[0, 2], A[1, 0], A[1, 1], A[1, 2], A[2, 0], A[2, 1], A[2, 2])
    Ainv[0, 0] = b00
    Ainv[0, 1] = b01
    Ainv[0, 2] = b02
    Ainv[1, 0] = b10
    Ainv[1, 1] = b11
    Ainv[1, 2] = b12
    Ainv[2, 0] = b20
    Ainv[2, 1] = b21
    Ainv[2, 2] = b22
    return det


@njit(cache=True, inline="always")
def check_finite(v):
    """True if every entry of ``v`` is finite; branch-free (``x - x`` is NaN for inf and NaN),
    with a chain of boolean ands rather than of float additions (one cycle a link, not four)."""
    ok = True
    for i in range(v.shape[0]):
        ok &= v[i] - v[i] == 0.0
    return ok


@njit(cache=True, inline="always")
def wnorm(v, y0, floor):
    """Largest component of ``v`` relative to ``max(|y0|, floor)`` (a scale-free size)."""
    m = 0.0
    for i in range(v.shape[0]):
        s = max(abs(y0[i]), floor[i])
        m = max(m, abs(v[i]) / s)
    return m


@njit(cache=True, inline="always")
def wnorm2(u, v, y0, floor):
    """(:func:`wnorm` of ``u``, of ``v``) at one division per component."""
    mu = 0.0
    mv = 0.0
    for i in range(u.shape[0]):
        inv = 1.0 / max(abs(y0[i]), floor[i])
        mu = max(mu, abs(u[i]) * inv)
        mv = max(mv, abs(v[i]) * inv)
    return mu, mv


@njit(cache=True, _nrt=False)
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


@njit(cache=True, _nrt=False)
def lu_factor(M, piv):
    """LU factors of the square ``M`` in place, partial pivoting (row ``k`` swapped with row
    ``piv[k]``); False if a pivot is zero or not finite (a singular iteration matrix)."""
    n = M.shape[0]
    for k in range(n):
        p = k
        big = abs(M[k, k])
        for i in range(k + 1, n):
            if abs(M[i, k]) > big:
                big = abs(M[i, k])
                p = i
        if big == 0.0 or not math.isfinite(big):
            return False
        piv[k] = p
        if p != k:
            for j in range(n):
                M[k, j], M[p, j] = M[p, j], M[k, j]
        inv = 1.0 / M[k, k]
        for i in range(k + 1, n):
            f = M[i, k] * inv
            M[i, k] = f
            for j in range(k + 1, n):
                M[i, j] -= f * M[k, j]
    return True


@njit(cache=True, _nrt=False)
def lu_solve(M, piv, b):
    """Solve with the factors of :func:`lu_factor`; ``b`` is overwritten by the solution."""
    n = M.shape[0]
    for k in range(n):
        p = int(piv[k])
        if p != k:
            b[k], b[p] = b[p], b[k]
    for i in range(n):
        for j in range(i):
            b[i] -= M[i, j] * b[j]
    for i in range(n - 1, -1, -1):
        for j in range(i + 1, n):
            b[i] -= M[i, j] * b[j]
        b[i] /= M[i, i]


@njit(cache=True, _nrt=False)
def illinois_point(a, ga, b, gb):
    """Next trial fraction of a bracketed event (false position; bisection if it falls out)."""
    c = (a * gb - b * ga) / (gb - ga)
    if not (a < c < b):
        c = 0.5 * (a + b)
    return c


@njit(cache=True, _nrt=False)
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
