"""Contact laws: small stateless numba kernels with a params/state split.

A law sees one contact at a time and returns tuples of scalars; it never allocates and never
touches the contact table. The engine (:mod:`granfab_dem.table`) owns the per-contact history
``xi`` and calls the law from its pair loop (:mod:`granfab_dem.step`).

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
    if fn > 0.0:
        f_max = mu * fn
    elif friction_cap != 0:
        f_max = -mu * fn
    else:
        f_max = 0.0
    if abs(ft) > f_max:  # rare in quasi-static loading: a predictable branch
        ft = f_max if ft > 0.0 else -f_max
        xi_new = -ft * inv_kt
        return fn_el, fn, ft, xi_new, True, abs(xi_trial - xi_new)
    return fn_el, fn, ft, xi_trial, False, 0.0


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
