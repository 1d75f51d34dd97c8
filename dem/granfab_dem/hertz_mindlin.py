"""The Hertz–Mindlin contact law: Hertz normal force, no-slip Mindlin tangential spring.

Convention (as LAMMPS's ``hertz/material`` in 2D): the 3D Hertz force of two spheres of the
disks' radii, read per unit thickness. True 2D (cylinder) contact is not Hertzian; this is the
usual stand-in. With ``R* = r_i r_j / (r_i + r_j)`` and the overlap ``delta``:

* normal: ``fn_el = (4/3) E* sqrt(R*) delta^(3/2)``; ``E* = contact.kn`` (or ``kappa *
  prepare.pressure``) [Pa; the force is N per metre of thickness];
* tangential: an incremental spring ``xi += v_t dt`` (the history), ``ft = -k_t xi`` with the
  no-slip Mindlin stiffness ``k_t = 8 G* sqrt(R* delta)``; ``G* = kt_ratio E* / 4``, so
  ``kt_ratio`` is ``k_t`` over the tangent normal stiffness ``dfn_el/ddelta = 2 E* sqrt(R*
  delta)`` at the same overlap, as it is ``kt / kn`` for the linear law (like materials give
  ``(2 - 2 nu) / (2 - nu)``, 2/3 to 1);
* Coulomb cap ``|ft| <= mu fn`` (``contact.friction_cap`` as for the linear law); when the
  contact slides the spring is rescaled to the cap, ``xi = -ft / k_t``;
* normal damping ``fn = fn_el - c_n v_n``: ``critical_fraction`` takes ``c_n = 2 zeta sqrt(m*
  k)`` with the tangent stiffness ``k = 2 E* sqrt(R* delta)``, i.e. ``c_n`` grows as
  ``delta^(1/4)`` and the restitution depends on ``zeta`` only, not on the impact velocity;
  ``mass_rate`` takes ``c_n = m* gamma_n``. ``damping_value = 0`` is an elastic contact.

Since ``k_t`` changes with the overlap while ``xi`` is held, the tangential spring is not exactly
conservative (neither is LAMMPS's ``mindlin``); :meth:`HertzMindlinLaw.elastic_energy` counts
``k_t xi^2 / 2``. Parameters are mixed per pair (:meth:`HertzMindlinLaw.mix`) into
``(k_hertz, k_mindlin, c0)`` = ``((4/3) E* sqrt(R*), 8 G* sqrt(R*), c_n at unit overlap)``.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
from numba import njit

from granfab_dem.contact import DampingMode, FrictionCap, coulomb_limit


class HertzMindlinParams(NamedTuple):
    """Run-wide parameters of the law (per-pair ones are in ``ContactTable.pair``).

    Attributes:
        mu: Coulomb friction coefficient [-].
        limit_damping: if 1, the total normal force is clipped at 0.
        friction_cap: :class:`granfab_dem.contact.FrictionCap` value.
        tangent_damping: 1 when ``c_n = c0 delta^(1/4)`` (critical_fraction), 0 when ``c_n = c0``.
    """

    mu: float
    limit_damping: int
    friction_cap: int
    tangent_damping: int


@njit(cache=True, inline="always")
def hertz_mindlin_force(params, pair, hist, p, overlap, v_n, v_t, dt):
    """Hertz normal force, Mindlin tangential spring and Coulomb cap for row ``p`` (module doc).

    ``pair[p]`` = ``(k_hertz, k_mindlin, c0)``, ``hist[p, 0]`` = ``xi`` [m], updated in place.
    Returns ``(fn_elastic, fn, ft, sliding, slip, friction energy)`` as
    :func:`granfab_dem.contact.linear_force`; the friction energy of a slide is the exact drop
    ``k_t (xi_trial^2 - xi^2) / 2`` of the spring (with ``k_t`` varying, ``|ft| * slip`` would
    miss a quarter of the change of ``xi`` at the cap, which grows as the overlap).
    """
    mu, limit_damping, friction_cap, tangent_damping = params
    root = np.sqrt(overlap)
    fn_el = pair[p, 0] * overlap * root
    c_n = pair[p, 2] * np.sqrt(root) if tangent_damping != 0 else pair[p, 2]
    fn = fn_el - c_n * v_n
    if limit_damping != 0 and fn < 0.0:
        fn = 0.0
    kt = pair[p, 1] * root
    xi_trial = hist[p, 0] + v_t * dt
    ft = -kt * xi_trial
    f_max = coulomb_limit(fn, mu, friction_cap)
    if abs(ft) > f_max:  # |ft| > 0 needs kt > 0
        ft = f_max if ft > 0.0 else -f_max
        xi_new = -ft / kt
        hist[p, 0] = xi_new
        slip = abs(xi_trial - xi_new)
        return fn_el, fn, ft, True, slip, abs(ft) * slip
    hist[p, 0] = xi_trial
    return fn_el, fn, ft, False, 0.0, 0.0


def overlap_from_force(fn_el: np.ndarray, k_hertz: np.ndarray) -> np.ndarray:
    """The overlap [m] at which the Hertz spring carries ``fn_el``: ``(fn_el / k_hertz)^(2/3)``."""
    return (fn_el / k_hertz) ** (2.0 / 3.0)


class HertzMindlinLaw:
    """The Hertz–Mindlin law's declarations for the engine (see :mod:`granfab_dem.contactlaw`)."""

    name = "hertz_mindlin"
    kernel = ("granfab_dem.hertz_mindlin", "hertz_mindlin_force")
    history = ("xi",)  # tangential spring elongation [m]
    pair_columns = ("k_hertz", "k_mindlin", "c0")

    def params(self, sim) -> tuple:
        c = sim.scene.contact
        cap = FrictionCap.ABSOLUTE if c.friction_cap == "absolute" else FrictionCap.POSITIVE
        tangent = 1 if sim.damping_mode == DampingMode.CRITICAL_FRACTION else 0
        return tuple(HertzMindlinParams(float(sim.mu), 1 if c.limit_damping else 0, int(cap),
                                        tangent))

    def reference_stiffness(self, scene, radii) -> tuple[float, float]:
        """Tangent stiffnesses ``(2 E* sqrt(R* delta), kt_ratio times that)`` [Pa] of a pair of
        mean-radius disks carrying ``p0 * 2 r_mean`` (a contact of a packing at the preparation
        pressure): the stiffness scale of the time step, the drag and the servo."""
        c = scene.contact
        r = float(np.mean(radii))
        r_star = 0.5 * r
        delta = (scene.prepare.pressure * 2.0 * r / (4.0 / 3.0 * c.kn * math.sqrt(r_star))) ** (
            2.0 / 3.0)
        kn = 2.0 * c.kn * math.sqrt(r_star * delta)
        return kn, c.kt_ratio * kn

    def mix(self, sim, pi, pj) -> np.ndarray:
        """(M, 3): ``(4/3) E* sqrt(R*)``, ``8 G* sqrt(R*)`` and ``c0`` of each pair."""
        c = sim.scene.contact
        e_star = c.kn
        r_i, r_j = sim.r[pi], sim.r[pj]
        root = np.sqrt(r_i * r_j / (r_i + r_j))
        m_i, m_j = sim.m[pi], sim.m[pj]
        m_star = m_i * m_j / (m_i + m_j)
        out = np.empty((pi.shape[0], 3))
        out[:, 0] = 4.0 / 3.0 * e_star * root
        out[:, 1] = 2.0 * c.kt_ratio * e_star * root
        if sim.damping_mode == DampingMode.CRITICAL_FRACTION:
            out[:, 2] = 2.0 * sim.damping_value * np.sqrt(m_star * 2.0 * e_star * root)
        else:
            out[:, 2] = m_star * sim.damping_value
        return out

    def _overlaps(self, sim, on):
        t = sim.table
        return overlap_from_force(t.fn_el[on], t.pair[on, 0])

    def contact_stiffness(self, sim, on):
        """Tangent normal and Mindlin tangential stiffness of the contacts ``on``."""
        t = sim.table
        root = np.sqrt(self._overlaps(sim, on))
        return 1.5 * t.pair[on, 0] * root, t.pair[on, 1] * root

    def elastic_energy(self, sim) -> float:
        """``sum (2/5) fn_el delta + k_t xi^2 / 2`` over the contacts [J/m]."""
        t = sim.table
        on = np.flatnonzero(t.fn_el > 0)
        delta = self._overlaps(sim, on)
        normal = 0.4 * np.sum(t.fn_el[on] * delta)
        tangential = 0.5 * np.sum(t.pair[on, 1] * np.sqrt(delta) * t.hist[on, 0] ** 2)
        return float(normal + tangential)
