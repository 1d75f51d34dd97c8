"""Neighbour search: cell lists plus a Verlet skin, allocate and update (STYLE pattern 5).

Pairs closer than ``r_i + r_j + skin`` (centre distance, through the periodic images) go into
a half list (``i < j``) sorted by their stable contact key, so that the contact table can carry
history across rebuilds by a sorted merge (:mod:`granfab_dem.table`).

The bins are made in reduced coordinates; each reduced direction gets ``floor(width / cutoff)``
bins, ``width`` the perpendicular width of the cell (:func:`granfab_dem.cell.widths`). The 3x3
stencil then finds every pair exactly once provided there are at least 3 bins a direction;
otherwise the search falls back to an all-pairs minimum-image loop (tiny systems in tests).

Compiled code never raises: :func:`count_pairs` and :func:`fill_pairs` return an error bitmask
(:class:`NeighbourError`) and the Python driver (:func:`build_pairs`) reallocates and redoes.
"""

from __future__ import annotations

from enum import IntFlag
from typing import NamedTuple

import numpy as np
from numba import njit, prange

from granfab_dem.cell import widths
from granfab_dem.contactset import IMAGE_RANGE


class Bins(NamedTuple):
    """The particles sorted into ``nbx * nby`` bins of the reduced cell (:func:`bin_particles`):
    each particle's bin, and the particles of bin b as ``order[start[b]:start[b + 1]]``."""

    nbx: int
    nby: int
    bin_of: np.ndarray  # (N,) int64
    start: np.ndarray  # (nbx * nby + 1,) int64
    order: np.ndarray  # (N,) int64


class PairArrays(NamedTuple):
    """Where :func:`fill_pairs` writes the near pairs: particle indices ``pi < pj``, the image
    ``kx, ky`` of j relative to the wrapped positions, and the contact key."""

    pi: np.ndarray  # int32
    pj: np.ndarray  # int32
    kx: np.ndarray  # int32
    ky: np.ndarray  # int32
    key: np.ndarray  # int64


class NeighbourError(IntFlag):
    """Bit flags returned by the compiled neighbour kernels."""

    NONE = 0
    PAIR_OVERFLOW = 1  # more pairs than the buffers hold: reallocate and redo
    IMAGE_RANGE = 2  # a periodic image beyond what a contact key can encode


@njit(cache=True)
def bin_particles(s, nbx, nby):
    """Counting sort of particles into ``nbx * nby`` bins (reduced coordinates in [0, 1))."""
    n = s.shape[0]
    nb = nbx * nby
    bin_of = np.empty(n, dtype=np.int64)
    start = np.zeros(nb + 1, dtype=np.int64)
    for k in range(n):
        bx = min(int(s[k, 0] * nbx), nbx - 1)
        by = min(int(s[k, 1] * nby), nby - 1)
        b = by * nbx + bx
        bin_of[k] = b
        start[b + 1] += 1
    for b in range(nb):
        start[b + 1] += start[b]
    fill = start[:-1].copy()
    order = np.empty(n, dtype=np.int64)
    for k in range(n):
        b = bin_of[k]
        order[fill[b]] = k
        fill[b] += 1
    return bin_of, start, order


@njit(cache=True, inline="always")
def _is_near(s, r, H, skin, i, j, kx, ky):
    dx = s[j, 0] + kx - s[i, 0]
    dy = s[j, 1] + ky - s[i, 1]
    lx = H[0, 0] * dx + H[0, 1] * dy
    ly = H[1, 0] * dx + H[1, 1] * dy
    c = r[i] + r[j] + skin
    return lx * lx + ly * ly < c * c


@njit(cache=True, inline="always")
def _wrap_bin(c, nb):
    """A neighbouring bin index brought back into [0, nb), and the periodic image it came from."""
    if c < 0:
        return c + nb, -1
    if c >= nb:
        return c - nb, 1
    return c, 0


@njit(cache=True, parallel=True)
def count_pairs(s, r, H, skin, bins, counts):
    """Number of near pairs (i < j) per particle i, written into ``counts`` (stencil search)."""
    nbx, nby, bin_of, start, order = bins  # unpacked before prange (see steprecords)
    n = s.shape[0]
    for i in prange(n):
        b = bin_of[i]
        bx = b % nbx
        by = b // nbx
        c = 0
        for ddy in range(-1, 2):
            cy, ky = _wrap_bin(by + ddy, nby)
            for ddx in range(-1, 2):
                cx, kx = _wrap_bin(bx + ddx, nbx)
                nb = cy * nbx + cx
                for q in range(start[nb], start[nb + 1]):
                    j = order[q]
                    if j > i and _is_near(s, r, H, skin, i, j, kx, ky):
                        c += 1
        counts[i] = c


@njit(cache=True, parallel=True)
def fill_pairs(s, r, H, skin, bins, offsets, w, n_total, out, err):
    """Write the pairs of every i into its segment of ``out`` (a :class:`PairArrays`), sorted
    by contact key.

    ``err[i]`` receives the NeighbourError bits of particle i's pairs.
    """
    nbx, nby, bin_of, start, order = bins  # unpacked before prange (see steprecords)
    pi, pj, kx_out, ky_out, key = out
    n = s.shape[0]
    half = IMAGE_RANGE // 2
    for i in prange(n):
        e = 0
        b = bin_of[i]
        bx = b % nbx
        by = b // nbx
        p = offsets[i]
        for ddy in range(-1, 2):
            cy, ky = _wrap_bin(by + ddy, nby)
            for ddx in range(-1, 2):
                cx, kx = _wrap_bin(bx + ddx, nbx)
                nb = cy * nbx + cx
                for q in range(start[nb], start[nb + 1]):
                    j = order[q]
                    if j > i and _is_near(s, r, H, skin, i, j, kx, ky):
                        ix = kx - (w[j, 0] - w[i, 0])
                        iy = ky - (w[j, 1] - w[i, 1])
                        if abs(ix) >= half or abs(iy) >= half:
                            e = 2
                        pi[p] = i
                        pj[p] = j
                        kx_out[p] = kx
                        ky_out[p] = ky
                        key[p] = ((i * n + j) * IMAGE_RANGE + ix + half) * IMAGE_RANGE + iy + half
                        p += 1
        err[i] = e
        _sort_segment(offsets[i], p, pi, pj, kx_out, ky_out, key)


@njit(cache=True)
def all_pairs(s, r, H, skin, w):
    """All-pairs minimum-image search for cells too small for the stencil (few particles)."""
    n = s.shape[0]
    half = IMAGE_RANGE // 2
    cap = 16
    pi = np.empty(cap, dtype=np.int32)
    pj = np.empty(cap, dtype=np.int32)
    kxo = np.empty(cap, dtype=np.int32)
    kyo = np.empty(cap, dtype=np.int32)
    key = np.empty(cap, dtype=np.int64)
    m = 0
    for i in range(n):
        for j in range(i + 1, n):
            for kx in range(-1, 2):
                for ky in range(-1, 2):
                    if _is_near(s, r, H, skin, i, j, kx, ky):
                        if m == cap:
                            cap *= 2
                            pi = _grow_i32(pi, cap)
                            pj = _grow_i32(pj, cap)
                            kxo = _grow_i32(kxo, cap)
                            kyo = _grow_i32(kyo, cap)
                            key2 = np.empty(cap, dtype=np.int64)
                            key2[:m] = key[:m]
                            key = key2
                        ix = kx - (w[j, 0] - w[i, 0])
                        iy = ky - (w[j, 1] - w[i, 1])
                        pi[m] = i
                        pj[m] = j
                        kxo[m] = kx
                        kyo[m] = ky
                        key[m] = ((i * n + j) * IMAGE_RANGE + ix + half) * IMAGE_RANGE + iy + half
                        m += 1
    order = np.argsort(key[:m])
    return pi[:m][order], pj[:m][order], kxo[:m][order], kyo[:m][order], key[:m][order]


@njit(cache=True)
def _grow_i32(a, cap):
    b = np.empty(cap, dtype=np.int32)
    b[: a.shape[0]] = a
    return b


@njit(cache=True)
def _sort_segment(lo, hi, pi, pj, kx, ky, key):
    """Insertion sort of one particle's few pairs by key (segments hold ~2-6 entries)."""
    for a in range(lo + 1, hi):
        k0 = key[a]
        i0, j0, x0, y0 = pi[a], pj[a], kx[a], ky[a]
        b = a - 1
        while b >= lo and key[b] > k0:
            key[b + 1] = key[b]
            pi[b + 1] = pi[b]
            pj[b + 1] = pj[b]
            kx[b + 1] = kx[b]
            ky[b + 1] = ky[b]
            b -= 1
        key[b + 1] = k0
        pi[b + 1] = i0
        pj[b + 1] = j0
        kx[b + 1] = x0
        ky[b + 1] = y0


def n_bins(H: np.ndarray, cutoff: float) -> tuple[int, int]:
    """Bins per reduced direction, each at least ``cutoff`` wide."""
    w0, w1 = widths(H)
    return max(1, int(w0 // cutoff)), max(1, int(w1 // cutoff))


class PairBuffers:
    """Reusable buffers of the near-pair list (allocate once, grow on overflow)."""

    def __init__(self, capacity: int) -> None:
        self.allocate(capacity)

    def allocate(self, capacity: int) -> None:
        self.capacity = int(capacity)
        self.pi = np.empty(self.capacity, dtype=np.int32)
        self.pj = np.empty(self.capacity, dtype=np.int32)
        self.kx = np.empty(self.capacity, dtype=np.int32)
        self.ky = np.empty(self.capacity, dtype=np.int32)
        self.key = np.empty(self.capacity, dtype=np.int64)

    def nbytes(self) -> int:
        return sum(a.nbytes for a in (self.pi, self.pj, self.kx, self.ky, self.key))


def build_pairs(s, r, H, skin, w, buffers: PairBuffers, growth: float = 1.25):
    """Near pairs of wrapped reduced positions ``s`` (in [0, 1)): ``(pi, pj, kx, ky, key)`` views.

    ``kx, ky`` is the image of ``j`` relative to the wrapped positions (used by the force loop);
    the key encodes the image relative to the unwrapped positions ``s + w``.
    Raises OverflowError if a periodic image cannot be encoded in a key (a pathological cell).
    """
    cutoff = 2.0 * float(r.max()) + skin
    nbx, nby = n_bins(H, cutoff)
    if nbx < 3 or nby < 3:
        pi, pj, kx, ky, key = all_pairs(s, r, H, skin, w)
        return pi, pj, kx, ky, key
    bins = Bins(nbx, nby, *bin_particles(s, nbx, nby))
    n = s.shape[0]
    counts = np.empty(n, dtype=np.int64)
    count_pairs(s, r, H, skin, bins, counts)
    offsets = np.zeros(n + 1, dtype=np.int64)
    np.cumsum(counts, out=offsets[1:])
    total = int(offsets[-1])
    if total > buffers.capacity:  # NeighbourError.PAIR_OVERFLOW handled here, before the fill
        buffers.allocate(int(total * growth) + 16)
    b = buffers
    err = np.zeros(n, dtype=np.int64)
    fill_pairs(s, r, H, skin, bins, offsets, w, total, PairArrays(b.pi, b.pj, b.kx, b.ky, b.key),
               err)
    if np.bitwise_or.reduce(err) & NeighbourError.IMAGE_RANGE:
        raise OverflowError("periodic image beyond the contact-key range")
    return b.pi[:total], b.pj[:total], b.kx[:total], b.ky[:total], b.key[:total]
