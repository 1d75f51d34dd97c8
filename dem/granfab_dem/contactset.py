"""The contact set: the engine's view of its contacts at one instant, as plain arrays.

This is the one structure the engine hands to the microstatistics (:mod:`granfab_dem.micro`,
:mod:`granfab_dem.events`) and writes into snapshots. Struct of arrays, ``float64``/``int64``,
one row per contact, sorted by key so that two sets can be diffed with ``searchsorted``.

Conventions (docs/theory.md, "Conventions"): the normal points from particle ``i`` to particle
``j`` (``i < j``);
``branch`` is the centre-to-centre vector from ``i`` to ``j`` through the periodic image
``image``; forces are those exerted by ``i`` on ``j``, ``fn > 0`` in compression, so the force
vector on ``j`` is ``fn*n + ft*t`` (:func:`force_vectors`) with the tangent ``t = (-n_y, n_x)``,
and the Love-Weber stress ``(1/A) sum branch (x) f`` is compression positive. ``image`` is
relative to the particles' *unwrapped* positions (the engine keeps per-particle wrap counters),
so a persisting contact keeps its key when a particle crosses the periodic boundary.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np


class ContactSet(NamedTuple):
    """Contacts at one instant (M rows).

    Attributes:
        key: (M,) int64 stable contact key, strictly increasing (see :func:`contact_key`).
        i, j: (M,) int64 particle indices, ``i < j``.
        image: (M, 2) int64 periodic image of ``j`` relative to ``i`` (unwrapped positions).
        branch: (M, 2) centre-to-centre vector from i to j [m].
        normal: (M, 2) unit normal from i to j.
        overlap: (M,) overlap > 0 [m].
        fn: (M,) total normal force, spring + dashpot, compression positive [N/m].
        fn_elastic: (M,) spring part of the normal force, used for force PDFs and losses [N/m].
        ft: (M,) tangential force component along t [N/m].
        sliding: (M,) bool, at the Coulomb limit at this instant.
        slip: (M,) accumulated |plastic slip| since the last output [m].
    """

    key: np.ndarray
    i: np.ndarray
    j: np.ndarray
    image: np.ndarray
    branch: np.ndarray
    normal: np.ndarray
    overlap: np.ndarray
    fn: np.ndarray
    fn_elastic: np.ndarray
    ft: np.ndarray
    sliding: np.ndarray
    slip: np.ndarray

    @property
    def n(self) -> int:
        return int(self.key.shape[0])


IMAGE_RANGE = 64  # |image component| < IMAGE_RANGE / 2 for every stored contact


def contact_key(i, j, image, n_particles: int):
    """Stable int64 key of a contact from its pair and periodic image (vectorised).

    ``key = ((i * N + j) * R + ix + R/2) * R + iy + R/2`` with ``R = IMAGE_RANGE``; unique while
    ``N**2 * R**2 < 2**63`` (N up to about 4.7e7).
    """
    i = np.asarray(i, dtype=np.int64)
    j = np.asarray(j, dtype=np.int64)
    image = np.asarray(image, dtype=np.int64)
    half = IMAGE_RANGE // 2
    return ((i * n_particles + j) * IMAGE_RANGE + image[..., 0] + half) * IMAGE_RANGE + (
        image[..., 1] + half
    )


def empty_contact_set() -> ContactSet:
    z2 = np.zeros((0, 2))
    zi = np.zeros(0, dtype=np.int64)
    z = np.zeros(0)
    return ContactSet(
        zi, zi, zi, np.zeros((0, 2), dtype=np.int64), z2, z2, z, z, z, z,
        np.zeros(0, dtype=bool), z,
    )


def force_vectors(cs: ContactSet) -> np.ndarray:
    """(M, 2) force exerted by i on j: compression pushes j along +n, so f = fn*n + ft*t."""
    t = np.stack([-cs.normal[:, 1], cs.normal[:, 0]], axis=1)
    return cs.fn[:, None] * cs.normal + cs.ft[:, None] * t
