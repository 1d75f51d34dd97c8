"""Scalar and tensor microstatistics of one contact set: coordination, fabric, stress, forces.

Pure functions of a :class:`~granfab_dem.contactset.ContactSet` (and the particle count or the
cell area), cheap enough for the engine to call at every output point. Conventions
(docs/theory.md, "Conventions"; docs/theory.md, "Contacts, fabric and forces"):

* compression positive; Voigt order ``[xx, yy, xy]`` with tensor shear;
* angles from +x counter-clockwise, folded to ``[0, pi)``;
* ``Z = 2 N_c / N_p`` over all particles. ``Z_m`` is the *backbone* coordination (Agnolin & Roux
  2007): particles with fewer than 2 force-bearing contacts are removed, their contacts with them,
  and the removal is repeated until no such particle is left; ``Z_m = 2 N_c' / N_p'`` over what
  remains. A contact is force-bearing when its elastic normal force is positive.
* fabric ``F = (1/N_c) sum n (x) n``, ``a_c = 2 (F_1 - F_2)``, ``theta_c`` the major eigenvector;
* force anisotropies by the tensorial estimators (same page) with fabric weights
  ``w = 1 / (1 + a_c cos 2(theta - theta_c))``: ``f0 = tr H^n``,
  ``a_n e(theta_n) = 4 dev H^n / f0``, ``a_t e(theta_t) = 4 H^t / f0``; amplitudes are reported
  non-negative with their own angles in ``[0, pi)``.

References:
    Rothenburg, L., Bathurst, R.J. (1989). Géotechnique 39(4), 601-614 (Fourier forms, SFF).
    Agnolin, I., Roux, J.-N. (2007). Phys. Rev. E 76, 061302 (backbone coordination).
"""

from __future__ import annotations

import numpy as np
from numba import njit

from granfab_dem.contactset import ContactSet

#: Rattler rule recorded in run files next to ``Z_m``.
RATTLER_DEFINITION = "iterative removal of particles with fewer than 2 force-bearing contacts"
RATTLER_MIN_CONTACTS = 2


# --- small tensor helpers (Voigt [xx, yy, xy], tensor shear) -------------------------------------


def voigt_amplitude_angle(X) -> tuple[float, float]:
    """Amplitude ``x >= 0`` and angle in ``[0, pi)`` of the deviator of a Voigt tensor.

    For ``dev X = x e(alpha)`` with ``e(alpha) = [[cos 2a, sin 2a], [sin 2a, -cos 2a]]``:
    ``x = sqrt(((X_xx - X_yy)/2)^2 + X_xy^2)``, ``alpha = atan2(2 X_xy, X_xx - X_yy) / 2``.
    """
    d = 0.5 * (X[0] - X[1])
    x = float(np.hypot(d, X[2]))
    alpha = 0.5 * float(np.arctan2(X[2], d)) if x > 0.0 else 0.0
    return x, float(np.mod(alpha, np.pi))


def p_q(stress) -> tuple[float, float]:
    """Mean stress ``p = (s1 + s2)/2`` and deviator ``q = (s1 - s2)/2 >= 0`` of a Voigt stress."""
    stress = np.asarray(stress, dtype=float)
    p = 0.5 * float(stress[0] + stress[1])
    q = float(np.hypot(0.5 * (stress[0] - stress[1]), stress[2]))
    return p, q


def p_q_series(stress) -> tuple[np.ndarray, np.ndarray]:
    """Vectorised :func:`p_q` over (K, 3) stresses."""
    stress = np.asarray(stress, dtype=float)
    p = 0.5 * (stress[..., 0] + stress[..., 1])
    q = np.hypot(0.5 * (stress[..., 0] - stress[..., 1]), stress[..., 2])
    return p, q


def fold_angle(normal) -> np.ndarray:
    """Angle of each (M, 2) normal from +x, counter-clockwise, folded to ``[0, pi)``."""
    theta = np.mod(np.arctan2(normal[:, 1], normal[:, 0]), np.pi)
    # round-off may give exactly pi after the fold
    theta[theta >= np.pi] = 0.0
    return theta


# --- coordination -------------------------------------------------------------------------------


@njit(cache=True)
def _rattler_mask_kernel(i, j, bearing, n_particles, min_contacts):
    """Iteratively mark particles with fewer than ``min_contacts`` bearing contacts as rattlers."""
    deg = np.zeros(n_particles, dtype=np.int64)
    m = i.shape[0]
    for c in range(m):
        if bearing[c]:
            deg[i[c]] += 1
            deg[j[c]] += 1
    # adjacency in CSR form, bearing contacts only
    start = np.zeros(n_particles + 1, dtype=np.int64)
    for p in range(n_particles):
        start[p + 1] = start[p] + deg[p]
    fill = start[:-1].copy()
    adj = np.empty(start[n_particles], dtype=np.int64)
    for c in range(m):
        if bearing[c]:
            adj[fill[i[c]]] = j[c]
            fill[i[c]] += 1
            adj[fill[j[c]]] = i[c]
            fill[j[c]] += 1
    rattler = np.zeros(n_particles, dtype=np.bool_)
    stack = np.empty(n_particles, dtype=np.int64)
    top = 0
    for p in range(n_particles):
        if deg[p] < min_contacts:
            rattler[p] = True
            stack[top] = p
            top += 1
    while top > 0:
        top -= 1
        p = stack[top]
        for k in range(start[p], start[p + 1]):
            q = adj[k]
            if not rattler[q]:
                deg[q] -= 1
                if deg[q] < min_contacts:
                    rattler[q] = True
                    stack[top] = q
                    top += 1
    return rattler


def rattlers(cs: ContactSet, n_particles: int) -> np.ndarray:
    """(N,) bool mask of rattlers (module docstring rule)."""
    bearing = cs.fn_elastic > 0.0
    return _rattler_mask_kernel(cs.i, cs.j, bearing, int(n_particles), RATTLER_MIN_CONTACTS)


def coordination(cs: ContactSet, n_particles: int):
    """Coordination numbers of a contact set.

    Returns:
        ``(Z, Z_m, n_rattlers, rattler_mask)``: ``Z = 2 N_c / N_p`` over all particles;
        ``Z_m`` over non-rattlers (0 when every particle is a rattler); the number of rattlers and
        the (N,) bool mask.
    """
    n_particles = int(n_particles)
    mask = rattlers(cs, n_particles)
    Z = 2.0 * cs.n / n_particles if n_particles > 0 else 0.0
    n_r = int(mask.sum())
    keep = ~(mask[cs.i] | mask[cs.j]) & (cs.fn_elastic > 0.0)
    n_live = n_particles - n_r
    Z_m = 2.0 * int(keep.sum()) / n_live if n_live > 0 else 0.0
    return Z, Z_m, n_r, mask


# --- fabric -------------------------------------------------------------------------------------


def nn_sum(normal) -> np.ndarray:
    """Voigt ``sum_c n (x) n`` over (M, 2) normals."""
    nx, ny = normal[:, 0], normal[:, 1]
    return np.array([np.sum(nx * nx), np.sum(ny * ny), np.sum(nx * ny)])


def fabric(cs: ContactSet):
    """Fabric tensor and its anisotropy.

    Returns:
        ``(F_voigt (3,), a_c, theta_c)`` with ``F = (1/N_c) sum n (x) n`` (trace 1),
        ``a_c = 2 (F_1 - F_2) >= 0`` and ``theta_c`` in ``[0, pi)``. An empty set gives
        ``F = I/2``, ``a_c = 0``, ``theta_c = 0``.
    """
    if cs.n == 0:
        return np.array([0.5, 0.5, 0.0]), 0.0, 0.0
    F = nn_sum(cs.normal) / cs.n
    x, theta_c = voigt_amplitude_angle(F)
    return F, 4.0 * x, theta_c


def extensive_fabric(cs: ContactSet, n_particles: int) -> np.ndarray:
    """Voigt ``Phi = (1/N_p) sum n (x) n`` (docs/theory.md): trace ``Z/2``, additive in contacts."""
    return nn_sum(cs.normal) / float(n_particles)


# --- stress -------------------------------------------------------------------------------------


def love_weber_stress(cs: ContactSet, area: float):
    """Love-Weber stress ``(1/A) sum_c branch (x) f_c`` and its normal and tangential parts.

    ``f_c`` is the force of ``i`` on ``j`` (``fn n + ft t``), ``branch`` goes from ``i`` to
    ``j``, so compression is positive. Tensors are symmetrised (the antisymmetric part vanishes at
    equilibrium) and returned as Voigt ``[xx, yy, xy]`` [Pa·m = N/m in 2D].

    Returns:
        ``(stress, stress_n, stress_t)``, each (3,), ``stress = stress_n + stress_t``.
    """
    area = float(area)
    b = cs.branch
    n = cs.normal
    t0, t1 = -n[:, 1], n[:, 0]
    fn, ft = cs.fn, cs.ft
    sn = np.array(
        [
            np.sum(b[:, 0] * fn * n[:, 0]),
            np.sum(b[:, 1] * fn * n[:, 1]),
            0.5 * np.sum(fn * (b[:, 0] * n[:, 1] + b[:, 1] * n[:, 0])),
        ]
    ) / area
    st = np.array(
        [
            np.sum(b[:, 0] * ft * t0),
            np.sum(b[:, 1] * ft * t1),
            0.5 * np.sum(ft * (b[:, 0] * t1 + b[:, 1] * t0)),
        ]
    ) / area
    return sn + st, sn, st


#: Below this stress ratio q/p the normal share of the deviator is not resolvable.
OMEGA_N_MIN_ETA = 1e-3


def normal_share(stress, stress_n) -> float:
    """Normal share of the deviator ``omega_n = (s^n : s) / (s : s)`` (``q_n / q`` when coaxial).

    Ill-conditioned as ``q -> 0`` (a near-isotropic state, where ``s^n`` and ``s^t`` nearly
    cancel, gives any value): below ``q/p = OMEGA_N_MIN_ETA`` it is reported as 1.0, the value
    of a state without tangential forces.
    """
    s = np.array([0.5 * (stress[0] - stress[1]), stress[2]])
    sn = np.array([0.5 * (stress_n[0] - stress_n[1]), stress_n[2]])
    ss = float(s @ s)
    p = 0.5 * abs(float(stress[0] + stress[1]))
    if ss <= (OMEGA_N_MIN_ETA * p) ** 2 or ss <= 0.0:
        return 1.0
    return float(s @ sn) / ss


# --- force anisotropies -------------------------------------------------------------------------


def force_anisotropy(cs: ContactSet, a_c: float, theta_c: float, *, elastic: bool = False):
    """Tensorial force-anisotropy estimators with fabric weights (docs/theory.md).

    Args:
        cs: contact set.
        a_c, theta_c: fabric anisotropy and direction used for the weights (the set's own).
        elastic: use the elastic (spring) normal force instead of the total one.

    Returns:
        ``(f0, a_n, theta_n, a_t, theta_t)``: the direction-averaged normal force [N/m] and the
        normal and tangential force anisotropies (>= 0) with their angles in ``[0, pi)``.
        All zero for an empty or force-free set.
    """
    if cs.n == 0:
        return 0.0, 0.0, 0.0, 0.0, 0.0
    n = cs.normal
    nx, ny = n[:, 0], n[:, 1]
    c2 = nx * nx - ny * ny
    s2 = 2.0 * nx * ny
    w = 1.0 / (1.0 + a_c * (c2 * np.cos(2.0 * theta_c) + s2 * np.sin(2.0 * theta_c)))
    fn = cs.fn_elastic if elastic else cs.fn
    m = float(cs.n)
    wf = w * fn
    Hn = np.array([np.sum(wf * nx * nx), np.sum(wf * ny * ny), np.sum(wf * nx * ny)]) / m
    wt = w * cs.ft
    # sym(t (x) n) with t = (-ny, nx): [-nx ny, nx ny, (nx^2 - ny^2)/2]
    Ht = np.array([np.sum(-wt * nx * ny), np.sum(wt * nx * ny), 0.5 * np.sum(wt * c2)]) / m
    f0 = float(Hn[0] + Hn[1])
    if f0 <= 0.0:
        return f0, 0.0, 0.0, 0.0, 0.0
    xn, theta_n = voigt_amplitude_angle(Hn)
    xt, theta_t = voigt_amplitude_angle(Ht)
    return f0, 4.0 * xn / f0, theta_n, 4.0 * xt / f0, theta_t


# --- geometry -----------------------------------------------------------------------------------


def mean_branch(cs: ContactSet) -> float:
    """Contact-weighted mean branch length [m] (0 for an empty set)."""
    if cs.n == 0:
        return 0.0
    return float(np.mean(np.hypot(cs.branch[:, 0], cs.branch[:, 1])))


def solid_fraction(radii, area: float) -> float:
    """Area fraction of disks ``pi sum r^2 / A``."""
    radii = np.asarray(radii, dtype=float)
    return float(np.pi * np.sum(radii * radii) / float(area))


def sliding_fraction(cs: ContactSet) -> float:
    """Fraction of contacts at the Coulomb limit at this instant (0 for an empty set)."""
    if cs.n == 0:
        return 0.0
    return float(np.count_nonzero(cs.sliding)) / cs.n
