"""Synthetic contact sets for the microstatistics tests (not a test module itself).

Contacts are sampled from the second-order Fourier forms of THEORY.md §1.2-1.3: normals from
E(theta) = [1 + a_c cos 2(theta - theta_c)] / 2pi by rejection, normal forces from
f0 [1 + a_n cos 2(theta - theta_n)] times a unit-mean random factor, tangential forces
-f0 a_t sin 2(theta - theta_t) times an independent unit-mean factor, branch vectors of random
length along the normal. Pairs (i < j) are distinct, images zero, rows sorted by key.
"""

from __future__ import annotations

import numpy as np
from granfab_dem.contactset import ContactSet, contact_key


def sample_angles(rng, m, a_c, theta_c):
    """m angles on [0, 2 pi) from E(theta) by rejection."""
    out = np.empty(0)
    while out.size < m:
        th = rng.uniform(0.0, 2.0 * np.pi, 2 * m)
        keep = rng.uniform(0.0, 1.0 + abs(a_c), th.size) < 1.0 + a_c * np.cos(2 * (th - theta_c))
        out = np.concatenate([out, th[keep]])
    return out[:m]


def make_contact_set(
    rng,
    n_particles,
    n_contacts,
    *,
    a_c=0.0,
    theta_c=0.0,
    a_n=0.0,
    theta_n=0.0,
    a_t=0.0,
    theta_t=0.0,
    f0=1.0,
    force_factor="exponential",
    branch=(1.0, 2.0),
    theta=None,
):
    """A ContactSet with the given Fourier parameters (see module docstring)."""
    # distinct pairs i < j
    keys = set()
    pairs = []
    while len(pairs) < n_contacts:
        i, j = rng.integers(0, n_particles, 2)
        if i == j:
            continue
        i, j = min(i, j), max(i, j)
        if (i, j) in keys:
            continue
        keys.add((i, j))
        pairs.append((i, j))
    pairs = np.array(pairs, dtype=np.int64)
    m = n_contacts
    if theta is None:
        theta = sample_angles(rng, m, a_c, theta_c)
    theta = np.asarray(theta, dtype=float)
    normal = np.stack([np.cos(theta), np.sin(theta)], axis=1)
    if force_factor == "exponential":
        xi_n = rng.exponential(1.0, m)
        xi_t = rng.exponential(1.0, m)
    elif force_factor == "none":
        xi_n = np.ones(m)
        xi_t = np.ones(m)
    else:
        raise ValueError(force_factor)
    fn = f0 * (1.0 + a_n * np.cos(2 * (theta - theta_n))) * xi_n
    ft = -f0 * a_t * np.sin(2 * (theta - theta_t)) * xi_t
    length = rng.uniform(branch[0], branch[1], m)
    image = np.zeros((m, 2), dtype=np.int64)
    key = contact_key(pairs[:, 0], pairs[:, 1], image, n_particles)
    order = np.argsort(key, kind="stable")
    return ContactSet(
        key=key[order],
        i=pairs[order, 0],
        j=pairs[order, 1],
        image=image[order],
        branch=(length[:, None] * normal)[order],
        normal=normal[order],
        overlap=(1e-3 * fn)[order],
        fn=fn[order],
        fn_elastic=fn[order],
        ft=ft[order],
        sliding=np.zeros(m, dtype=bool),
        slip=np.zeros(m),
    )
