"""Contact events between two output points and the e / p / delta split of the fabric change.

Two contact sets ``prev`` (output k) and ``cur`` (output k+1) are diffed on their stable keys
(:func:`~granfab_dem.contactset.contact_key`: pair and periodic image; docs/theory.md,
"Mechanisms"):

* ``L`` (lost) = keys of ``prev`` not in ``cur``; ``G`` (gained) = keys of ``cur`` not in ``prev``;
  ``P`` (persisting) = keys in both.
* ``P`` splits into ``P_p`` (sliding or rolling) and ``P_e`` (the rest):
  *sliding* when the contact accumulated plastic slip in the interval (``cur.slip > 0``: the
  engine resets it at every output); *rolling* when its normal turned by more than a non-sliding
  contact can turn elastically, ``|dtheta| > c_r mu f_n / (k_t l)`` with ``f_n`` the larger
  elastic normal force of the two instants and ``l`` the current branch length.
* The change of ``Phi = (1/N_p) sum n (x) n`` (Voigt) is then exactly

  ``dPhi = dPhi_gain + dPhi_loss + dPhi_p + dPhi_e`` with
  ``dPhi_gain = sum_G n'n' / N_p``, ``dPhi_loss = -sum_L nn / N_p``,
  ``dPhi_{e,p} = sum_{P_{e,p}} (n'n' - nn) / N_p``,

  and ``dZ = 2 tr dPhi = 2 (|G| - |L|) / N_p``; e and p are traceless (unit normals), so they
  never change ``Z``.

Two bookkeepings are offered (docs/theory.md, "Mechanisms"). :class:`NetTracker` diffs every
output against output 0 (net, independent of the output interval). :func:`interval_events`
diffs consecutive outputs; summed along the path these *path* counts approach the gross event
counts as the interval shrinks (every break and re-formation seen at an output counts). Both
give the same ``Phi(k) - Phi(0)`` and ``N_c(k) - N_c(0)`` exactly.

Chatter (contacts flickering at zero overlap) in the path counts is handled by the stateful
:class:`ChatterFilter`: a lost contact whose gap at the output where it is first missing is
below ``h_tol`` is *pending*; if the same key is back at a later output while every gap seen in
between stayed below ``h_tol``, the loss is taken back (its ``-nn`` returns from the loss part)
and the contact counts as persisting from its normal at the loss to its normal now. The
cumulative path parts still sum exactly to the change of ``Phi`` and ``n_gained - n_lost`` to
the change of ``N_c`` at every output.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from granfab_dem.contactset import ContactSet
from granfab_dem.table import merge_keys


class ContactDiff(NamedTuple):
    """Index sets of a key diff: rows of ``prev`` lost, rows of ``cur`` gained, persisting pairs."""

    lost: np.ndarray  # (L,) rows of prev
    gained: np.ndarray  # (G,) rows of cur
    persist_prev: np.ndarray  # (P,) rows of prev
    persist_cur: np.ndarray  # (P,) rows of cur, same contacts as persist_prev


class MechanismSplit(NamedTuple):
    """One interval's fabric change by mechanism (Voigt (3,), per particle) and its counts."""

    dphi_e: np.ndarray
    dphi_p: np.ndarray
    dphi_gain: np.ndarray
    dphi_loss: np.ndarray
    n_gained: int
    n_lost: int
    n_sliding: int
    n_rolling: int
    diff: ContactDiff
    plastic: np.ndarray  # (P,) bool over the persisting pairs: sliding or rolling


def diff_keys(prev_key: np.ndarray, cur_key: np.ndarray) -> ContactDiff:
    """Diff two strictly increasing key arrays by one sorted merge (O(M)).

    Persisting pairs come in increasing key order (so both index arrays increase).
    """
    src = merge_keys(np.asarray(prev_key, dtype=np.int64), np.asarray(cur_key, dtype=np.int64))
    hit = src >= 0
    ic = np.flatnonzero(hit)
    ip = src[ic]
    lost_mask = np.ones(prev_key.shape[0], dtype=bool)
    lost_mask[ip] = False
    return ContactDiff(np.flatnonzero(lost_mask), np.flatnonzero(~hit), ip, ic)


def nn_voigt(normal: np.ndarray) -> np.ndarray:
    """(M, 3) rows ``[nx nx, ny ny, nx ny]`` of (M, 2) normals."""
    nx, ny = normal[:, 0], normal[:, 1]
    return np.stack([nx * nx, ny * ny, nx * ny], axis=1)


def normal_rotation(n_old: np.ndarray, n_new: np.ndarray) -> np.ndarray:
    """Signed angle (rad, CCW) from each old unit normal to the new one, in (-pi, pi]."""
    cross = n_old[:, 0] * n_new[:, 1] - n_old[:, 1] * n_new[:, 0]
    dot = n_old[:, 0] * n_new[:, 0] + n_old[:, 1] * n_new[:, 1]
    return np.arctan2(cross, dot)


def rolling_mask(n_old, n_new, fn_old, fn_new, branch_len, *, mu, k_t, c_r):
    """Persisting contacts whose normal turned beyond the elastic bound ``c_r mu f_n / (k_t l)``.

    Returns all False when ``k_t`` is None or not positive (no bound can be set).
    """
    if k_t is None or k_t <= 0.0:
        return np.zeros(n_old.shape[0], dtype=bool)
    bound = c_r * mu * np.maximum(fn_old, fn_new) / (k_t * branch_len)
    return np.abs(normal_rotation(n_old, n_new)) > bound


def mechanism_split(
    prev: ContactSet,
    cur: ContactSet,
    n_particles: int,
    *,
    mu: float = 0.5,
    k_t: float | None = None,
    c_r: float = 5.0,
) -> MechanismSplit:
    """Snapshot (net) split of the change of ``Phi`` between two contact sets (module docstring)."""
    d = diff_keys(prev.key, cur.key)
    inv = 1.0 / float(n_particles)
    po, pc = d.persist_prev, d.persist_cur
    # np.take / np.compress pick the same rows as fancy indexing, several times faster on (M, 2)
    # and (M, 3) arrays
    n_old, n_new = np.take(prev.normal, po, axis=0), np.take(cur.normal, pc, axis=0)
    sliding = cur.slip[pc] > 0.0
    blen = np.hypot(cur.branch[:, 0][pc], cur.branch[:, 1][pc])
    rolling = (
        rolling_mask(
            n_old, n_new, prev.fn_elastic[po], cur.fn_elastic[pc], blen, mu=mu, k_t=k_t, c_r=c_r
        )
        & ~sliding
    )
    plastic = sliding | rolling
    change = nn_voigt(n_new) - nn_voigt(n_old)
    dphi_p = np.compress(plastic, change, axis=0).sum(axis=0) * inv
    dphi_e = np.compress(~plastic, change, axis=0).sum(axis=0) * inv
    dphi_gain = nn_voigt(cur.normal[d.gained]).sum(axis=0) * inv
    dphi_loss = -nn_voigt(prev.normal[d.lost]).sum(axis=0) * inv
    return MechanismSplit(
        dphi_e,
        dphi_p,
        dphi_gain,
        dphi_loss,
        int(d.gained.size),
        int(d.lost.size),
        int(sliding.sum()),
        int(rolling.sum()),
        d,
        plastic,
    )


def min_image_gaps(i, j, positions, radii, H) -> tuple[np.ndarray, np.ndarray]:
    """Gaps ``|x_j - x_i| - r_i - r_j`` [m] and unit normals i -> j by the minimum image of cell H.

    Works with wrapped or unwrapped positions (fractional separations are rounded to the nearest
    image), valid while the pair distance is below half the cell's smallest width.
    """
    H = np.asarray(H, dtype=float)
    Hinv = np.linalg.inv(H)
    dx = np.take(positions, j, axis=0) - np.take(positions, i, axis=0)  # rows, as [j] - [i]
    s = dx @ Hinv.T
    s -= np.round(s)
    dx = s @ H.T
    dist = np.hypot(dx[:, 0], dx[:, 1])
    safe = np.where(dist > 0.0, dist, 1.0)
    return dist - radii[i] - radii[j], dx / safe[:, None]


class ChatterFilter:
    """Pending losses that may be taken back when the same contact returns (module docstring).

    State: sorted ``keys`` of pending contacts, their pairs and their normals at the last output
    where they were in contact.
    """

    STATE = ("keys", "i", "j", "normal", "fn")

    def __init__(self) -> None:
        self.keys = np.zeros(0, dtype=np.int64)
        self.i = np.zeros(0, dtype=np.int64)
        self.j = np.zeros(0, dtype=np.int64)
        self.normal = np.zeros((0, 2))
        self.fn = np.zeros(0)

    def __len__(self) -> int:
        return int(self.keys.size)

    def take_back(self, cur: ContactSet, gained: np.ndarray):
        """Split the gained rows of ``cur`` into genuine gains and returns of pending contacts.

        Returns:
            ``(genuine_rows, returned_rows, returned_old_normals, returned_old_fn)``; returned
            contacts are removed from the pending set.
        """
        if self.keys.size == 0 or gained.size == 0:
            return gained, gained[:0], np.zeros((0, 2)), np.zeros(0)
        gkeys = cur.key[gained]
        pos = np.searchsorted(self.keys, gkeys)
        pos_c = np.minimum(pos, self.keys.size - 1)
        hit = self.keys[pos_c] == gkeys
        slots = pos_c[hit]
        old_n, old_fn = self.normal[slots], self.fn[slots]
        keep = np.ones(self.keys.size, dtype=bool)
        keep[slots] = False
        self._select(keep)
        return gained[~hit], gained[hit], old_n, old_fn

    def update(self, prev: ContactSet, lost: np.ndarray, positions, radii, H, h_tol: float):
        """Drop pending pairs that separated beyond ``h_tol``; add the new losses within it."""
        if self.keys.size:
            g, _ = min_image_gaps(self.i, self.j, positions, radii, H)
            self._select(g < h_tol)
        if lost.size:
            g, _ = min_image_gaps(prev.i[lost], prev.j[lost], positions, radii, H)
            near = lost[g < h_tol]
            keys = np.concatenate([self.keys, prev.key[near]])
            order = np.argsort(keys, kind="stable")
            self.keys = keys[order]
            self.i = np.concatenate([self.i, prev.i[near]])[order]
            self.j = np.concatenate([self.j, prev.j[near]])[order]
            self.normal = np.concatenate([self.normal, prev.normal[near]])[order]
            self.fn = np.concatenate([self.fn, prev.fn_elastic[near]])[order]

    def _select(self, keep: np.ndarray) -> None:
        self.keys, self.i, self.j = self.keys[keep], self.i[keep], self.j[keep]
        self.normal, self.fn = self.normal[keep], self.fn[keep]

    def state_dict(self) -> dict[str, np.ndarray]:
        """The pending contacts, for an exact restart (copies, by attribute name)."""
        return {name: np.array(getattr(self, name)) for name in self.STATE}

    def load_state(self, arrays) -> None:
        """Restore what :meth:`state_dict` saved."""
        for name in self.STATE:
            setattr(self, name, np.array(arrays[name]))


class IntervalEvents(NamedTuple):
    """An interval's split after chatter correction, ready to accumulate (Voigt (3,) parts)."""

    dphi_e: np.ndarray
    dphi_p: np.ndarray
    dphi_gain: np.ndarray
    dphi_loss: np.ndarray
    d_gained: int  # change of the cumulative gained count (genuine gains)
    d_lost: int  # change of the cumulative lost count (losses minus taken-back losses)
    n_chatter: int  # losses taken back in this interval
    lost: np.ndarray  # rows of prev lost at this output (before any take-back)
    gained: np.ndarray  # rows of cur genuinely gained
    split: MechanismSplit


def interval_events(
    prev: ContactSet,
    cur: ContactSet,
    n_particles: int,
    chatter: ChatterFilter,
    positions,
    radii,
    H,
    *,
    h_tol: float,
    mu: float = 0.5,
    k_t: float | None = None,
    c_r: float = 5.0,
) -> IntervalEvents:
    """Net split of one interval with the chatter hysteresis applied (updates ``chatter``)."""
    split = mechanism_split(prev, cur, n_particles, mu=mu, k_t=k_t, c_r=c_r)
    inv = 1.0 / float(n_particles)
    genuine, back, old_n, old_fn = chatter.take_back(cur, split.diff.gained)
    dphi_e, dphi_p = split.dphi_e.copy(), split.dphi_p.copy()
    dphi_gain = nn_voigt(cur.normal[genuine]).sum(axis=0) * inv
    dphi_loss = split.dphi_loss.copy()
    if back.size:
        # the earlier loss is taken back, the contact persisted from old_n to its normal now
        dphi_loss += nn_voigt(old_n).sum(axis=0) * inv
        new_n = cur.normal[back]
        blen = np.hypot(cur.branch[back, 0], cur.branch[back, 1])
        plastic = (cur.slip[back] > 0.0) | rolling_mask(
            old_n, new_n, old_fn, cur.fn_elastic[back], blen, mu=mu, k_t=k_t, c_r=c_r
        )
        change = nn_voigt(new_n) - nn_voigt(old_n)
        dphi_p += change[plastic].sum(axis=0) * inv
        dphi_e += change[~plastic].sum(axis=0) * inv
    chatter.update(prev, split.diff.lost, positions, radii, H, h_tol)
    return IntervalEvents(
        dphi_e,
        dphi_p,
        dphi_gain,
        dphi_loss,
        int(genuine.size),
        int(split.diff.lost.size) - int(back.size),
        int(back.size),
        split.diff.lost,
        genuine,
        split,
    )


class NetSplit(NamedTuple):
    """Split of ``Phi(k) - Phi(0)`` against the contact set of output 0 (Voigt (3,) parts)."""

    dphi_e: np.ndarray
    dphi_p: np.ndarray
    dphi_gain: np.ndarray
    dphi_loss: np.ndarray
    lost: np.ndarray  # rows of the output-0 set absent now
    gained: np.ndarray  # rows of the current set absent at output 0


class NetTracker:
    """Net (snapshot-to-output-0) bookkeeping: ``L = C_0 \\ C_k``, ``G = C_k \\ C_0``.

    Unlike a sum of interval diffs, this does not depend on the output interval: a contact that
    breaks and re-forms between two outputs, or flickers at an output point, leaves no trace. A
    persisting contact (in ``C_0`` and ``C_k``) is class p when it has slid in any interval
    since output 0 at which it was present at both ends (sticky flag) or when its normal now is
    turned from its normal at output 0 by more than the rolling bound; class e otherwise.
    """

    def __init__(self, first: ContactSet, n_particles: int) -> None:
        self.first = first
        self.inv = 1.0 / float(n_particles)
        self.slid = np.zeros(first.n, dtype=bool)
        self.nn0 = nn_voigt(first.normal)

    def state_dict(self) -> dict[str, np.ndarray]:
        """Output 0's contacts (``first_<field>``) and the sticky slip flags (``slid``)."""
        from granfab_dem.checkpoint import prefixed, record_arrays

        return {**prefixed("first_", record_arrays(self.first)), "slid": np.array(self.slid)}

    @classmethod
    def from_state(cls, arrays, n_particles: int) -> NetTracker:
        """The tracker :meth:`state_dict` saved (bitwise)."""
        from granfab_dem.checkpoint import record_from, unprefixed

        tracker = cls(record_from(ContactSet, unprefixed("first_", arrays)), n_particles)
        tracker.slid = np.array(arrays["slid"])
        return tracker

    def update(self, cur: ContactSet, *, mu: float, k_t: float | None, c_r: float) -> NetSplit:
        """Mark slips seen in ``cur`` and return the net split of ``cur`` against output 0.

        ``cur.slip`` is the slip since the previous output; at output 0 itself (``cur`` is the
        first set) it is the slip of whatever came before (the preparation) and is not counted.
        """
        d = diff_keys(self.first.key, cur.key)
        po, pc = d.persist_prev, d.persist_cur
        if cur is not self.first:
            self.slid[po] |= cur.slip[pc] > 0.0
        f = self.first
        blen = np.hypot(cur.branch[:, 0][pc], cur.branch[:, 1][pc])
        n_new = np.take(cur.normal, pc, axis=0)  # the rows, faster than fancy indexing
        rolled = rolling_mask(np.take(f.normal, po, axis=0), n_new, f.fn_elastic[po],
                              cur.fn_elastic[pc], blen, mu=mu, k_t=k_t, c_r=c_r)
        plastic = self.slid[po] | rolled
        change = nn_voigt(n_new) - np.take(self.nn0, po, axis=0)
        return NetSplit(
            np.compress(~plastic, change, axis=0).sum(axis=0) * self.inv,
            np.compress(plastic, change, axis=0).sum(axis=0) * self.inv,
            nn_voigt(np.take(cur.normal, d.gained, axis=0)).sum(axis=0) * self.inv,
            -np.take(self.nn0, d.lost, axis=0).sum(axis=0) * self.inv, d.lost, d.gained,
        )
