"""The named records the compiled driver takes instead of long argument lists.

Each is a ``NamedTuple`` of arrays (numba passes it as a tuple, its fields by name), built on the
Python side by one constructor, so the entry points of :mod:`granfab.driver._kernels` take a few
records, not thirty arrays, and a caller cannot pass them in the wrong order:

* :class:`PackedPath`: a load path packed for one law (:func:`granfab.driver.packing.pack_path`);
* :class:`DriveBuffers`: what a drive writes back (rows, counters, failure report), with a
  leading axis of P points; :meth:`DriveBuffers.point` is one point's view of it.

The compiled helpers here (``borrow_*``, ``point_buffers``) only take records apart and put them
together again; they never call the law, so they are compiled once for every law.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from numba import njit

from granfab.laws.borrow import borrowed

N_COUNTERS = 12  # counters of one point (the C_* slots of the kernel template)
N_INFO = 4  # integer facts about a failure (I_*)
N_FINFO = 3  # float facts about a failure (F_*)
N_CTL = 25  # packed control of a failed step: E (9), S (9), Rr (3), gs (3), mode


class PackedPath(NamedTuple):
    """A load path as arrays (n_seg segments, 3 control rows each, m stop events a segment).

    ``seg_row`` (n_seg,3,3) row vectors, ``seg_kind`` (n_seg,3) 0 strain / 1 stress row,
    ``seg_value`` (n_seg,3) target or increment, ``seg_abs`` (n_seg,3) 1 when the value is an
    absolute target, ``seg_gsig`` (n_seg,3) absolute stress targets of GIVEN segments,
    ``seg_mode`` (n_seg,), ``seg_steps`` (n_seg,) step counts used unless ``seg_inc`` > 0
    (largest strain-row change per step), stop events (n_seg, m) as codes of the kernels'
    ``quantity``, directions (+1 above, -1 below, 0 none) and values; ``seg_end`` 1 when a stop
    event ends the path; ``n_rows`` the output rows the path needs (an estimate).
    """

    seg_row: np.ndarray
    seg_kind: np.ndarray
    seg_value: np.ndarray
    seg_abs: np.ndarray
    seg_gsig: np.ndarray
    seg_mode: np.ndarray
    seg_steps: np.ndarray
    seg_inc: np.ndarray
    stop_code: np.ndarray
    stop_dir: np.ndarray
    stop_val: np.ndarray
    seg_end: np.ndarray
    n_rows: int

    @classmethod
    def empty(cls, n: int, n_stop: int = 1) -> PackedPath:
        """``n`` segments of zeros with ``n_stop`` (unset) stop events each, two rows."""
        return cls(np.zeros((n, 3, 3)), np.zeros((n, 3), np.int64), np.zeros((n, 3)),
                   np.zeros((n, 3), np.int64), np.zeros((n, 3)), np.zeros(n, np.int64),
                   np.zeros(n, np.int64), np.zeros(n), np.zeros((n, n_stop), np.int64),
                   np.zeros((n, n_stop), np.int64), np.zeros((n, n_stop)),
                   np.zeros(n, np.int64), 2)


class DriveBuffers(NamedTuple):
    """What a drive writes: K output rows of the state (``out_y``), their segment, substeps,
    rate evaluations and error estimate; the counters; a failure's integer and float facts,
    start state and packed control. Every field has a leading axis of P points, except in the
    one-point view :meth:`point`."""

    out_y: np.ndarray
    out_seg: np.ndarray
    out_sub: np.ndarray
    out_rhs: np.ndarray
    out_err: np.ndarray
    cnt: np.ndarray
    info: np.ndarray
    finfo: np.ndarray
    fail_y: np.ndarray
    fail_ctl: np.ndarray

    @classmethod
    def allocate(cls, P: int, K: int, n: int) -> DriveBuffers:
        """Zeroed buffers for P points, K rows, n state slots."""
        return cls(np.zeros((P, K, n)), np.zeros((P, K), np.int64), np.zeros((P, K), np.int64),
                   np.zeros((P, K), np.int64), np.zeros((P, K)),
                   np.zeros((P, N_COUNTERS), np.int64), np.zeros((P, N_INFO), np.int64),
                   np.zeros((P, N_FINFO)), np.zeros((P, n)), np.zeros((P, N_CTL)))

    def point(self, p: int) -> DriveBuffers:
        """Point ``p``'s buffers (views: what the drive writes lands in these arrays)."""
        return DriveBuffers(*(a[p] for a in self))

    def rows(self, k: int) -> tuple[np.ndarray, ...]:
        """The first ``k`` output rows: (y, segment, substeps, rate evaluations, error), cut
        along the row axis (the first of a point's view, the second with P points)."""
        cut = (slice(None),) * (self.out_seg.ndim - 1) + (slice(0, k),)
        return tuple(a[cut] for a in self[0:5])


@njit(cache=True, inline="always")
def point_buffers(b, p):
    """Compiled :meth:`DriveBuffers.point`."""
    return DriveBuffers(b.out_y[p], b.out_seg[p], b.out_sub[p], b.out_rhs[p], b.out_err[p],
                        b.cnt[p], b.info[p], b.finfo[p], b.fail_y[p], b.fail_ctl[p])


@njit(cache=True, inline="always")
def borrow_path(a):
    """``a`` with every array borrowed (:func:`granfab.laws.borrow.borrowed`: no reference
    counts in the path loop)."""
    return PackedPath(borrowed(a.seg_row), borrowed(a.seg_kind), borrowed(a.seg_value),
                      borrowed(a.seg_abs), borrowed(a.seg_gsig), borrowed(a.seg_mode),
                      borrowed(a.seg_steps), borrowed(a.seg_inc), borrowed(a.stop_code),
                      borrowed(a.stop_dir), borrowed(a.stop_val), borrowed(a.seg_end), a.n_rows)


@njit(cache=True, inline="always")
def borrow_buffers(b):
    """``b`` with every array borrowed."""
    return DriveBuffers(borrowed(b.out_y), borrowed(b.out_seg), borrowed(b.out_sub),
                        borrowed(b.out_rhs), borrowed(b.out_err), borrowed(b.cnt),
                        borrowed(b.info), borrowed(b.finfo), borrowed(b.fail_y),
                        borrowed(b.fail_ctl))


class Work(NamedTuple):
    """One point's scratch, counters and limits, as every stage of a step sees them: the
    control-and-scratch rows ``X`` (N_X, 3), the workspace rows ``W`` (N_WORK, n), the
    auxiliary scalars ``aux``, the backward-Euler matrices ``Jm`` (2, n, n), the counters and
    failure facts (the point's :class:`DriveBuffers` ``cnt``, ``info``, ``finfo``), the options
    vector, error floors, state bounds ``lo``/``hi``, the step's largest error estimate
    ``errmax`` (1,) and the law-output buffer ``qbuf``. Built by the template's
    ``drive_point``."""

    X: np.ndarray
    W: np.ndarray
    aux: np.ndarray
    Jm: np.ndarray
    cnt: np.ndarray
    info: np.ndarray
    finfo: np.ndarray
    opt: np.ndarray
    floor: np.ndarray
    lo: np.ndarray
    hi: np.ndarray
    errmax: np.ndarray
    qbuf: np.ndarray


@njit(cache=True, inline="always")
def borrow_work(w):
    """``w`` with every array borrowed."""
    return Work(borrowed(w.X), borrowed(w.W), borrowed(w.aux), borrowed(w.Jm), borrowed(w.cnt),
                borrowed(w.info), borrowed(w.finfo), borrowed(w.opt), borrowed(w.floor),
                borrowed(w.lo), borrowed(w.hi), borrowed(w.errmax), borrowed(w.qbuf))
