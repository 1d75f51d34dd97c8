"""Directional histograms on ``[0, pi)`` and the near-neighbour search they need.

* :func:`theta_edges` / :func:`direction_counts` / :func:`direction_mean_std`: contact (or pair)
  directions folded into ``[0, pi)`` (docs/theory.md, "Conventions"), counted or averaged in
  ``B`` equal bins.
* :func:`near_pairs`: all non-touching pairs with gap ``0 < g < g_max`` in a periodic,
  deformable cell ``H`` (columns = cell vectors), by a cell list in fractional coordinates
  (numba). It runs at output points only, so it keeps no state between calls.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from granfab_dem.errors import InputError


def theta_edges(n_bins: int) -> np.ndarray:
    """``n_bins + 1`` equal bin edges on ``[0, pi]``."""
    if int(n_bins) < 2:
        raise InputError("need at least 2 direction bins", key="n_bins", value=n_bins,
                         allowed="integer >= 2")
    return np.linspace(0.0, np.pi, int(n_bins) + 1)


def _bin_index(theta, n_bins: int) -> np.ndarray:
    k = np.floor(np.asarray(theta) * (n_bins / np.pi)).astype(np.int64)
    return np.clip(k, 0, n_bins - 1)


def direction_counts(theta, n_bins: int, weights=None) -> np.ndarray:
    """(B,) counts (or weight sums) of folded angles in ``n_bins`` bins of ``[0, pi)``."""
    k = _bin_index(theta, n_bins)
    return np.bincount(k, weights=weights, minlength=n_bins).astype(float)


def direction_mean_std(theta, values, n_bins: int):
    """Per-bin mean and (population) standard deviation of ``values``; 0 in empty bins."""
    k = _bin_index(theta, n_bins)
    v = np.asarray(values, dtype=float)
    cnt = np.bincount(k, minlength=n_bins).astype(float)
    s1 = np.bincount(k, weights=v, minlength=n_bins)
    safe = np.where(cnt > 0, cnt, 1.0)
    mean = s1 / safe
    s2 = np.bincount(k, weights=(v - mean[k]) ** 2, minlength=n_bins)
    std = np.sqrt(s2 / safe)
    return np.where(cnt > 0, mean, 0.0), np.where(cnt > 0, std, 0.0)


@njit(cache=True)
def _cell_members(frac, nb0, nb1):
    """Particles by cell of an ``nb0 x nb1`` grid in fractional coordinates: cell ``c`` holds
    ``members[start[c]:start[c + 1]]``, in decreasing particle index."""
    n = frac.shape[0]
    ncell = nb0 * nb1
    cell = np.empty(n, dtype=np.int64)
    start = np.zeros(ncell + 1, dtype=np.int64)
    for p in range(n):
        c0 = int(np.floor(frac[p, 0] * nb0)) % nb0
        c1 = int(np.floor(frac[p, 1] * nb1)) % nb1
        cell[p] = c0 * nb1 + c1
        start[cell[p] + 1] += 1
    for c in range(ncell):
        start[c + 1] += start[c]
    fill = start[:-1].copy()
    members = np.empty(n, dtype=np.int64)
    for p in range(n - 1, -1, -1):
        members[fill[cell[p]]] = p
        fill[cell[p]] += 1
    return start, members


@njit(cache=True, inline="always", error_model="numpy")
def _near_pair(lo, hi, frac, radii, H, g_min, g_max, m, out_i, out_j, out_g, out_n):
    """Test the pair ``lo < hi`` and append it when its gap is in the window; the new count.

    The pair is written at ``m`` whether it is kept or not (the next one overwrites it): no
    branch to mispredict. The caller leaves room for it.
    """
    s0 = frac[hi, 0] - frac[lo, 0]
    s1 = frac[hi, 1] - frac[lo, 1]
    s0 -= np.floor(s0 + 0.5)
    s1 -= np.floor(s1 + 0.5)
    dx = H[0, 0] * s0 + H[0, 1] * s1
    dy = H[1, 0] * s0 + H[1, 1] * s1
    dist = np.sqrt(dx * dx + dy * dy)
    g = dist - radii[lo] - radii[hi]
    out_i[m] = lo
    out_j[m] = hi
    out_g[m] = g
    out_n[m, 0] = dx / dist
    out_n[m, 1] = dy / dist
    return m + ((g > g_min) & (g < g_max))


@njit(cache=True, error_model="numpy")
def _near_pairs_kernel(frac, radii, H, g_min, g_max, nb0, nb1, out_i, out_j, out_g, out_n):
    """Cell-list search; returns the number of pairs found (or -1 when the buffers overflow).

    Each pair of neighbouring cells is visited once (from the lower cell number; a cell with
    itself too), each pair of disks in it once, measured from the lower index to the higher.
    """
    start, members = _cell_members(frac, nb0, nb1)
    cap = out_i.shape[0]
    m = 0
    r0 = 3 if nb0 >= 3 else nb0
    r1 = 3 if nb1 >= 3 else nb1
    later = np.empty(9, dtype=np.int64)
    for c0 in range(nb0):
        for c1 in range(nb1):
            c = c0 * nb1 + c1
            na = 0
            for a in range(r0):
                d0 = (c0 + a - 1) % nb0 if r0 == 3 else a
                for b in range(r1):
                    d1 = (c1 + b - 1) % nb1 if r1 == 3 else b
                    d = d0 * nb1 + d1
                    if d > c:
                        later[na] = d
                        na += 1
            for u in range(start[c], start[c + 1]):
                p = members[u]
                if m + (start[c + 1] - u) > cap:
                    return -1
                for w in range(u + 1, start[c + 1]):
                    q = members[w]
                    m = _near_pair(min(p, q), max(p, q), frac, radii, H, g_min, g_max, m,
                                   out_i, out_j, out_g, out_n)
                for e in range(na):
                    d = later[e]
                    if m + (start[d + 1] - start[d]) > cap:
                        return -1
                    for w in range(start[d], start[d + 1]):
                        q = members[w]
                        m = _near_pair(min(p, q), max(p, q), frac, radii, H, g_min, g_max, m,
                                       out_i, out_j, out_g, out_n)
    return m


def near_pairs(positions, radii, H, g_max: float, g_min: float = 0.0):
    """Near-neighbour pairs ``i < j`` with gap ``g_min < g < g_max`` (minimum image).

    The default ``g_min = 0`` keeps non-touching pairs; ``g_min = -inf, g_max = 0`` gives the
    overlapping (contact) pairs.

    Args:
        positions: (N, 2) centres [m], wrapped or not.
        radii: (N,) radii [m].
        H: (2, 2) cell matrix, columns are the cell vectors [m].
        g_max, g_min: gap window (exclusive) [m].

    Returns:
        ``(i, j, gap, normal)``: (P,) int64, (P,) int64, (P,) gaps [m], (P, 2) unit vectors i -> j.
    """
    positions = np.ascontiguousarray(positions, dtype=float)
    radii = np.ascontiguousarray(radii, dtype=float)
    H = np.ascontiguousarray(H, dtype=float)
    n = positions.shape[0]
    frac = positions @ np.linalg.inv(H).T
    frac -= np.floor(frac)
    cutoff = 2.0 * float(radii.max()) + max(float(g_max), 0.0) if n else 1.0
    area = abs(float(np.linalg.det(H)))
    # widths of the cell perpendicular to each pair of faces
    w0 = area / np.hypot(H[0, 1], H[1, 1])
    w1 = area / np.hypot(H[0, 0], H[1, 0])
    nb0 = max(1, int(w0 // cutoff))
    nb1 = max(1, int(w1 // cutoff))
    cap = max(64, 8 * n)
    while True:
        out_i = np.empty(cap, dtype=np.int64)
        out_j = np.empty(cap, dtype=np.int64)
        out_g = np.empty(cap)
        out_n = np.empty((cap, 2))
        m = _near_pairs_kernel(frac, radii, H, float(g_min), float(g_max), nb0, nb1, out_i, out_j,
                               out_g, out_n)
        if m >= 0:
            normal = out_n[:m]
            if not np.isfinite(normal).all():  # 0 / 0: two centres in the same place
                raise InputError("near pairs: two disks have the same centre, so their pair "
                                 "has no normal", allowed="distinct centres")
            return out_i[:m], out_j[:m], out_g[:m], normal
        cap *= 2
