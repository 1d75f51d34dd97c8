"""The linear contact law: spring-dashpot normal force, tangential spring with a Coulomb limit.

:func:`linear_coulomb` sees one contact at a time and returns tuples of scalars; it never
allocates. :func:`linear_force` is the same law behind the seam every contact law shares
(:mod:`granfab_dem.contactlaw`): it reads the pair's dashpot coefficient from ``pair[p, 0]`` and
the tangential spring elongation ``xi`` from ``hist[p, 0]``, and writes the new ``xi`` back.
The engine (:mod:`granfab_dem.table`) owns those arrays and calls the law from its pair loop
(:mod:`granfab_dem.step`); :class:`LinearLaw` declares the rest (parameters, mixing, energy).

Geometry and sign conventions (docs/theory.md, "Conventions"): the normal ``n`` points from ``i``
to ``j``; the tangent is ``t = (-n_y, n_x)``; ``v_n`` and ``v_t`` are the normal and tangential
components of the velocity of ``j`` relative to ``i`` at the contact point (so the overlap rate is
``-v_n``);
``f_n > 0`` pushes ``j`` away from ``i`` and ``f_t`` is the force on ``j`` along ``t``.

Parameter mixing happens once, before the run (:func:`mix_damping`): the normal dashpot
coefficient ``c_n`` [kg/s per unit thickness] of each pair is stored in the table, so the law
receives it directly.
"""

from __future__ import annotations

from enum import IntEnum
from typing import NamedTuple

import numpy as np
from numba import njit


class DampingMode(IntEnum):
    """How the normal dashpot coefficient is given."""

    CRITICAL_FRACTION = 0  # c_n = 2 zeta sqrt(m_eff k_n), zeta = fraction of critical
    MASS_RATE = 1  # c_n = m_eff gamma_n, gamma_n a rate [1/s]


class FrictionCap(IntEnum):
    """The Coulomb bound ``|f_t| <= f_max`` for a total normal force ``f_n``."""

    POSITIVE = 0  # f_max = mu max(f_n, 0): no friction while the dashpot pulls
    ABSOLUTE = 1  # f_max = mu |f_n| (LAMMPS gran/hooke/history)


class LinearParams(NamedTuple):
    """Parameters of the linear spring-dashpot law with Coulomb friction (constant for a run).

    Attributes:
        kn: normal stiffness [N/m per unit thickness, i.e. Pa].
        kt: tangential stiffness [Pa].
        inv_kt: 1 / kt (0 when kt = 0: no tangential spring), mixed once, not per contact.
        mu: Coulomb friction coefficient [-].
        limit_damping: if 1, the total normal force is clipped at 0 (no dashpot attraction).
        friction_cap: :class:`FrictionCap` value: the Coulomb bound when the total normal force
            is negative (a dashpot pulling the disks together).
    """

    kn: float
    kt: float
    inv_kt: float
    mu: float
    limit_damping: int
    friction_cap: int

    @classmethod
    def make(cls, kn: float, kt: float, mu: float, limit_damping: bool,
             friction_cap: FrictionCap | None = None) -> LinearParams:
        cap = FrictionCap.POSITIVE if friction_cap is None else FrictionCap(friction_cap)
        return cls(float(kn), float(kt), 1.0 / kt if kt > 0 else 0.0, float(mu),
                   1 if limit_damping else 0, int(cap))


@njit(cache=True, inline="always")
def coulomb_limit(fn, mu, friction_cap):
    """The largest tangential force [N/m] Coulomb allows at the total normal force ``fn``:
    ``mu fn`` in compression; in tension ``mu |fn|`` with the "absolute" cap
    (``friction_cap != 0``, LAMMPS's convention), else 0. Every contact law caps with it."""
    if fn > 0.0:
        return mu * fn
    if friction_cap != 0:
        return -mu * fn
    return 0.0


@njit(cache=True, inline="always")
def linear_coulomb(params, overlap, v_n, v_t, xi, dt, c_n):
    """Linear spring-dashpot normal force, linear tangential spring with a Coulomb limit.

    Args:
        params: :class:`LinearParams` as a plain tuple
            ``(kn, kt, inv_kt, mu, limit_damping, friction_cap)``.
        overlap: ``r_i + r_j - |branch|`` > 0 [m].
        v_n, v_t: relative velocity of j with respect to i at the contact, along n and t [m/s].
        xi: tangential spring elongation at the start of the step [m] (history).
        dt: time step [s].
        c_n: normal dashpot coefficient of this pair [kg/s].

    Returns:
        ``(fn_elastic, fn, ft, xi_new, sliding, slip)``: spring part and total normal force,
        tangential force (on j along t), new history, whether the contact slid, and the
        plastic slip increment |xi_trial - xi_new| [m]. Friction dissipates ``|ft| * slip``.
    """
    kn, kt, inv_kt, mu, limit_damping, friction_cap = params
    fn_el = kn * overlap
    fn = fn_el - c_n * v_n
    if limit_damping != 0 and fn < 0.0:
        fn = 0.0
    xi_trial = xi + v_t * dt
    ft = -kt * xi_trial
    f_max = coulomb_limit(fn, mu, friction_cap)
    if abs(ft) > f_max:  # rare in quasi-static loading: a predictable branch
        ft = f_max if ft > 0.0 else -f_max
        xi_new = -ft * inv_kt
        return fn_el, fn, ft, xi_new, True, abs(xi_trial - xi_new)
    return fn_el, fn, ft, xi_trial, False, 0.0


@njit(cache=True, inline="always")
def linear_force(params, pair, hist, p, overlap, v_n, v_t, dt):
    """:func:`linear_coulomb` for row ``p`` of the contact table: ``c_n = pair[p, 0]``, the
    history ``xi = hist[p, 0]`` updated in place; returns ``(fn_elastic, fn, ft, sliding, slip,
    friction energy)``, the last ``|ft| * slip`` [J/m]."""
    fn_el, fn, ft, xi_new, sliding, slip = linear_coulomb(params, overlap, v_n, v_t, hist[p, 0],
                                                          dt, pair[p, 0])
    hist[p, 0] = xi_new
    return fn_el, fn, ft, sliding, slip, abs(ft) * slip


class LinearLaw:
    """The linear law's declarations for the engine (see :mod:`granfab_dem.contactlaw`)."""

    name = "linear"
    kernel = ("granfab_dem.contact", "linear_force")
    history = ("xi",)  # tangential spring elongation [m]
    pair_columns = ("c_n",)  # normal dashpot coefficient [kg/s]

    def params(self, sim) -> tuple:
        c = sim.scene.contact
        cap = FrictionCap.ABSOLUTE if c.friction_cap == "absolute" else FrictionCap.POSITIVE
        return tuple(LinearParams.make(sim.kn, sim.kt, sim.mu, c.limit_damping, cap))

    def reference_stiffness(self, scene, radii) -> tuple[float, float]:
        """``(kn, kt)`` [Pa]: the law's own constant stiffnesses."""
        c = scene.contact
        return c.kn, c.kt_ratio * c.kn

    def mix(self, sim, pi, pj) -> np.ndarray:
        """(M, 1): the dashpot coefficient of each pair (:func:`mix_damping`)."""
        c_n = mix_damping(sim.damping_mode, sim.damping_value, sim.kn, sim.m[pi], sim.m[pj])
        return c_n.reshape(-1, 1)

    def contact_stiffness(self, sim, on):
        """Normal and tangential stiffness of the contacts ``on`` (rows of the table)."""
        return sim.kn, sim.kt

    def elastic_energy(self, sim) -> float:
        """``sum fn_el^2 / (2 kn) + kt xi^2 / 2`` over the contacts [J/m]."""
        t = sim.table
        on = t.fn_el > 0
        elastic = float(np.sum(0.5 * t.fn_el[on] ** 2) / sim.kn)
        if sim.kt > 0:
            elastic += float(0.5 * sim.kt * np.sum(t.hist[on, 0] ** 2))
        return elastic


def mix_damping(mode: DampingMode, value: float, kn: float, m_i, m_j) -> np.ndarray:
    """Normal dashpot coefficient ``c_n`` [kg/s] of pairs from their masses (vectorised).

    ``m_eff = m_i m_j / (m_i + m_j)``; CRITICAL_FRACTION: ``2 zeta sqrt(m_eff k_n)``;
    MASS_RATE: ``m_eff gamma_n``.
    """
    m_eff = m_i * m_j / (m_i + m_j)
    if mode == DampingMode.CRITICAL_FRACTION:
        return 2.0 * value * np.sqrt(m_eff * kn)
    return m_eff * value


def restitution_coefficient(mode: DampingMode, value: float, kn: float, m_eff: float) -> float:
    """Analytic normal restitution of a linear spring-dashpot (no clipping), for tests and docs."""
    c = float(mix_damping(mode, value, kn, 2.0 * m_eff, 2.0 * m_eff))
    w0 = np.sqrt(kn / m_eff)
    zeta = c / (2.0 * np.sqrt(m_eff * kn))
    if zeta >= 1.0:
        return 0.0
    wd = w0 * np.sqrt(1.0 - zeta**2)
    return float(np.exp(-zeta * w0 * np.pi / wd))


def contact_duration(mode: DampingMode, value: float, kn: float, m_eff: float) -> float:
    """Analytic duration pi/omega_d of a linear spring-dashpot collision (no clipping) [s]."""
    c = float(mix_damping(mode, value, kn, 2.0 * m_eff, 2.0 * m_eff))
    w0 = np.sqrt(kn / m_eff)
    zeta = c / (2.0 * np.sqrt(m_eff * kn))
    return float(np.pi / (w0 * np.sqrt(1.0 - zeta**2)))
