"""Synthetic contact sets for the microstatistics tests (not a test module itself).

Contacts are sampled from the second-order Fourier forms of docs/theory.md, "Contacts, fabric and
forces": normals from E(theta) = [1 + a_c cos 2(theta - theta_c)] / 2pi by rejection, normal forces
from f0 [1 + a_n cos 2(theta - theta_n)] times a unit-mean random factor, tangential forces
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


def geometric_contact_set(positions, radii, H, k_n=1.0e3, *, ft=None, slip=None):
    """Contacts of overlapping disks in cell H (minimum image), linear springs ``fn = k_n overlap``.

    ``positions`` are taken as unwrapped; the image is the minimum-image shift, so keys persist
    while pairs move little. ``ft``/``slip`` are callables ``f(m) -> (m,)`` or None (zeros).
    """
    from granfab_dem.directional import near_pairs

    i, j, g, n = near_pairs(positions, radii, H, 0.0, g_min=-np.inf)
    H = np.asarray(H, dtype=float)
    s = (positions[j] - positions[i]) @ np.linalg.inv(H).T
    image = -np.round(s).astype(np.int64)
    branch = (s + image) @ H.T
    key = contact_key(i, j, image, positions.shape[0])
    order = np.argsort(key, kind="stable")
    m = i.size
    overlap = -g
    fn = k_n * overlap
    ftv = np.zeros(m) if ft is None else ft(m)
    slv = np.zeros(m) if slip is None else slip(m)
    return ContactSet(
        key=key[order], i=i[order], j=j[order], image=image[order], branch=branch[order],
        normal=n[order], overlap=overlap[order], fn=fn[order], fn_elastic=fn[order],
        ft=ftv[order], sliding=np.zeros(m, dtype=bool), slip=slv[order],
    )


def random_packing(rng, n, phi=0.88, r=(0.5, 1.0)):
    """Random (overlapping) disks at solid fraction phi in a square cell: (positions, radii, H)."""
    radii = rng.uniform(r[0], r[1], n)
    L = np.sqrt(np.pi * np.sum(radii**2) / phi)
    H = np.array([[L, 0.0], [0.0, L]])
    return rng.uniform(0.0, L, (n, 2)), radii, H


def write_synthetic_run(path, seed=0, n=500, steps=8, snapshot_every=4, eps=(2e-3, -2e-3, 0.0)):
    """A run file from a jittered affine biaxial trajectory, recorded by MicroRecorder."""
    from granfab_dem.recorder import MicroRecorder
    from granfab_dem.runfile import RunWriter

    rng = np.random.Generator(np.random.PCG64(seed))
    x, r, H = random_packing(rng, n)
    rec = MicroRecorder(n, r, mu=0.5, k_t=500.0)
    strain = np.zeros(3)
    with RunWriter(path, scene_text="# synthetic", seed=seed) as w:
        w.set_hist_edges(**rec.edges())
        for k in range(steps):
            cs = geometric_contact_set(
                x, r, H, ft=lambda m: rng.normal(0, 0.2, m),
                slip=lambda m: np.where(rng.uniform(size=m) < 0.1, 1e-6, 0.0),
            )
            series, hist = rec.record(cs, x, H)
            w.append({"time": float(k), "step": k, "strain": strain.copy(), **series}, hist)
            if k % snapshot_every == 0 or k == steps - 1:
                w.write_snapshot(k, positions=x, radii=r, cell=H,
                                 contacts=np.stack([cs.i, cs.j], axis=1),
                                 contact_forces=np.stack([cs.fn_elastic, cs.ft], axis=1),
                                 extra={"contact_keys": cs.key})
            Fm = np.eye(2) - np.array([[eps[0], eps[2]], [eps[2], eps[1]]])
            x, H = x @ Fm.T, Fm @ H
            x = x + 0.01 * rng.normal(size=x.shape)
            strain = strain + np.asarray(eps)
    return path
