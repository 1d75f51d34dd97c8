"""The contact table: near pairs and their per-contact history, owned by the engine (pattern 2).

Every near pair of the Verlet list has one row; a row is a *contact* while its overlap is > 0.
Rows are sorted by the stable contact key of :mod:`granfab_dem.contactset` (pair + periodic image
relative to unwrapped positions), so on a neighbour rebuild the history of persisting pairs is
carried over by a sorted merge (:func:`transfer_history`), and contact events can be derived by
diffing two contact sets.

History carried across rebuilds: ``hist``, the contact law's ``(M, n_hist)`` per-contact
history (the linear law's one column is the tangential spring elongation ``xi`` [m]; every
column is copied alike, :mod:`granfab_dem.contactlaw` names them), ``slip`` (|plastic slip| since
the last output [m]) and ``sliding``. ``pair`` holds the law's ``(M, n_pair)`` parameters mixed
per pair when the row is made.

Two particle -> row maps let the force gather run in parallel without races, each particle
summing its own rows: rows are sorted by ``i``, so the rows where particle k is ``i`` are the
contiguous range ``[i_start[k], i_start[k+1])``; the rows where it is ``j`` are listed in the
CSR ``j_start``, ``j_row``. The pair loop writes each row's forces a second time, at the row's
place in that CSR (``j_pos``, ``fj``), so the gather reads both kinds of rows in order, none at
random (a checkpoint leaves these two out: they follow from the rest).
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from numba import njit

from granfab_dem.contactset import IMAGE_RANGE


class ContactTable(NamedTuple):
    """Struct of arrays, M rows (M near pairs), plus the particle -> row CSR."""

    key: np.ndarray  # (M,) int64 stable contact key, increasing
    pi: np.ndarray  # (M,) int32, pi < pj
    pj: np.ndarray  # (M,) int32
    kx: np.ndarray  # (M,) int32 image of j relative to the wrapped positions at the last rebuild
    ky: np.ndarray  # (M,) int32
    pair: np.ndarray  # (M, n_pair) the contact law's per-pair parameters (linear: c_n [kg/s])
    hist: np.ndarray  # (M, n_hist) the contact law's history (linear: xi [m])
    fn: np.ndarray  # (M,) total normal force [N/m]
    fn_el: np.ndarray  # (M,) spring part of the normal force [N/m]; > 0 iff in contact
    ft: np.ndarray  # (M,) tangential force on j along t [N/m]
    fx: np.ndarray  # (M,) force on j, x [N/m]
    fy: np.ndarray  # (M,) force on j, y [N/m]
    slip: np.ndarray  # (M,) |plastic slip| since the last output [m]
    sliding: np.ndarray  # (M,) uint8, 1 while at the Coulomb limit
    i_start: np.ndarray  # (N+1,) int64: rows of particle k as i are i_start[k]:i_start[k+1]
    j_start: np.ndarray  # (N+1,) int64: CSR offsets of the rows where particle k is j
    j_row: np.ndarray  # (M,) int32
    j_pos: np.ndarray  # (M,) int64: where row p sits in the CSR, j_row[j_pos[p]] == p
    fj: np.ndarray  # (M, 4): fx, fy, ft of row j_row[a] at a, 0 (written with fx, fy, ft)

    @property
    def n_rows(self) -> int:
        return int(self.key.shape[0])

    def nbytes(self) -> int:
        return sum(a.nbytes for a in self)


def new_table(pi, pj, kx, ky, key, pair, n_hist: int, n_particles: int) -> ContactTable:
    """A table for the given pairs, their (M, n_pair) mixed parameters and empty history."""
    m = key.shape[0]
    i_start, j_start, j_row = particle_rows(pi, pj, n_particles)
    z = np.zeros
    pair = np.ascontiguousarray(pair, dtype=np.float64)
    return ContactTable(
        key.copy(), pi.copy(), pj.copy(), kx.copy(), ky.copy(), pair, z((m, n_hist)), z(m), z(m),
        z(m), z(m), z(m), z(m), np.zeros(m, dtype=np.uint8), i_start,
        j_start, j_row, *forces_by_j(j_row, z(m), z(m), z(m)),
    )


#: fields derived from the others (:func:`forces_by_j`): a checkpoint leaves them out
DERIVED_FIELDS = ("j_pos", "fj")


def forces_by_j(j_row, fx, fy, ft) -> tuple[np.ndarray, np.ndarray]:
    """``(j_pos, fj)`` of a table: each row's place in the CSR by j, and the rows' forces in
    that order. The step writes a row's forces to both places, so the gather reads the rows
    where a particle is j one after the other instead of at random; the sums are the same,
    term for term and in the same order."""
    m = j_row.shape[0]
    j_pos = np.empty(m, dtype=np.int64)
    j_pos[j_row] = np.arange(m)
    fj = np.zeros((m, 4))
    fj[:, 0] = fx[j_row]
    fj[:, 1] = fy[j_row]
    fj[:, 2] = ft[j_row]
    return j_pos, fj


@njit(cache=True)
def particle_rows(pi, pj, n):
    """Row ranges by i (rows sorted by i) and the CSR of rows by j (increasing per particle)."""
    m = pi.shape[0]
    i_start = np.zeros(n + 1, dtype=np.int64)
    j_start = np.zeros(n + 1, dtype=np.int64)
    for p in range(m):
        i_start[pi[p] + 1] += 1
        j_start[pj[p] + 1] += 1
    for k in range(n):
        i_start[k + 1] += i_start[k]
        j_start[k + 1] += j_start[k]
    fill = j_start[:-1].copy()
    row = np.empty(m, dtype=np.int32)
    for p in range(m):
        b = pj[p]
        row[fill[b]] = p
        fill[b] += 1
    return i_start, j_start, row


@njit(cache=True)
def merge_keys(old_key, new_key):
    """For each new row, the old row with the same key, or -1 (both strictly increasing)."""
    src = np.full(new_key.shape[0], -1, dtype=np.int64)
    a = 0
    for b in range(new_key.shape[0]):
        k = new_key[b]
        while a < old_key.shape[0] and old_key[a] < k:
            a += 1
        if a < old_key.shape[0] and old_key[a] == k:
            src[b] = a
    return src


def transfer_history(old: ContactTable, new: ContactTable) -> int:
    """Copy the history (every ``hist`` column, slip, sliding, forces) of persisting pairs from
    ``old`` into ``new``.

    Returns the number of *contacts* (rows with fn_el > 0) of ``old`` that found no row in
    ``new``; it must be 0 (a contact cannot leave the near list between two force evaluations).
    """
    src = merge_keys(old.key, new.key)
    hit = src >= 0
    s = src[hit]
    for name in ("hist", "slip", "sliding", "fn", "fn_el", "ft", "fx", "fy"):
        getattr(new, name)[hit] = getattr(old, name)[s]
    new.fj[:] = forces_by_j(new.j_row, new.fx, new.fy, new.ft)[1]
    kept = np.zeros(old.n_rows, dtype=bool)
    kept[s] = True
    return int(np.count_nonzero((old.fn_el > 0) & ~kept))


def unwrapped_image(table: ContactTable, rows=None) -> np.ndarray:
    """(M, 2) int64 image of j relative to the unwrapped positions, decoded from the key (of
    the given ``rows`` only, when given)."""
    key = table.key if rows is None else table.key[rows]
    half = IMAGE_RANGE // 2
    iy = key % IMAGE_RANGE - half
    ix = (key // IMAGE_RANGE) % IMAGE_RANGE - half
    return np.stack([ix, iy], axis=1).astype(np.int64)


def history_arrays(table: ContactTable) -> dict[str, np.ndarray]:
    """The per-contact history of the rows in contact, for checkpoints and prepared packings."""
    on = table.fn_el > 0
    return {"contact_keys": table.key[on].copy(), "contact_xi": table.hist[on].copy()}


def restore_history(table: ContactTable, keys: np.ndarray, xi: np.ndarray) -> int:
    """Put the history rows ``xi`` (M, n_hist) back by key; returns how many keys found no row."""
    order = np.argsort(keys, kind="stable")
    keys = np.asarray(keys, dtype=np.int64)[order]
    xi = np.asarray(xi, dtype=np.float64)[order]
    src = merge_keys(keys, table.key)
    hit = src >= 0
    table.hist[hit] = xi[src[hit]]
    return int(keys.shape[0] - np.count_nonzero(hit))
