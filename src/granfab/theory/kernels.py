"""Stable public names of the theory kernels (docs/theory.md).

Everything here is an ``@njit(cache=True)`` function usable inside other numba code. The
generated kernels (``_generated/*``, derived in ``derive_*.py``) are re-exported under their own
names; hand-written helpers add what has branches or iterations:

* :class:`ForceFamily` and the dispatchers :func:`force_pdf`, :func:`force_cdf`,
  :func:`force_residual`, :func:`force_p0`, :func:`force_x_limit`;
* :func:`loss_fraction_first_order` (λ = C_P(⟨x⟩₊)) and :func:`loss_fraction_exact` (the
  finite-step loss fraction under H3: the uniform shift u solves R(u) = T'/T, λ = C_P(u));
* the empirical CDF of a table (:func:`empirical_cdf`, :func:`empirical_pdf`,
  :func:`empirical_p0`), e.g. built by :func:`empirical_table_from_histogram` from the
  ``force_pdf`` histogram of a run file.

Argument order and units of every generated kernel are in its docstring; docs/theory.md lists
them all. The second-order (closed-form) rates live in :mod:`granfab.theory.second_order`.
"""

from __future__ import annotations

import math
from enum import IntEnum

import numpy as np
from numba import njit

from granfab.theory._generated.distributions import (
    delta_cdf,
    delta_p0,
    delta_pdf,
    delta_residual,
    exponential_cdf,
    exponential_p0,
    exponential_pdf,
    exponential_residual,
    gamma_cdf,
    gamma_p0,
    gamma_pdf,
    gamma_residual,
    radjai_cdf,
    radjai_constants,
    radjai_p0,
    radjai_pdf,
    radjai_residual,
)
from granfab.theory._generated.gain import (
    eps_nn,
    gain_bin,
    gain_bin_capped,
    gain_bin_cs,
    gain_bin_sharp,
    gain_bin_sharp_cs,
)
from granfab.theory._generated.loss import (
    T_density,
    dlnT_rate,
    dlnT_rate_cs,
    dT_over_T,
    loss_fraction_fluct,
    loss_rate_bin,
    loss_rate_bin_cs,
    loss_rate_bin_cs_jac,
    loss_rate_bin_fluct,
    loss_rate_bin_fluct_cs,
    loss_rate_bin_fluct_cs_jac,
    loss_rate_bin_fluct_jac,
    loss_rate_bin_jac,
    p0_directional,
    smoothed_positive_part,
)
from granfab.theory._generated.moduli import (
    hs_moduli,
    hs_stress_rate_jac_xy,
    hs_stress_rate_xy,
    hs_tangent,
    hs_tangent_xy,
)
from granfab.theory._generated.sff import (
    normal_deviator_best_fit_jac,
    normal_deviator_kappa_jac,
    normal_deviator_omega_jac,
    omega_from_kappa,
    sff_coaxial_best_fit,
    sff_coaxial_kappa,
    sff_coaxial_omega,
    sff_invert_best_fit,
    sff_invert_kappa,
    sff_invert_omega,
)

__all__ = [
    "ForceFamily", "force_pdf", "force_cdf", "force_residual", "force_p0", "force_x_limit",
    "loss_fraction_first_order", "loss_fraction_exact", "empirical_cdf", "empirical_pdf",
    "empirical_p0", "empirical_table_from_histogram",
    "delta_cdf", "delta_p0", "delta_pdf", "delta_residual", "exponential_cdf", "exponential_p0",
    "exponential_pdf", "exponential_residual", "gamma_cdf", "gamma_p0", "gamma_pdf",
    "gamma_residual", "radjai_cdf", "radjai_constants", "radjai_p0", "radjai_pdf",
    "radjai_residual",
    "eps_nn", "gain_bin", "gain_bin_capped", "gain_bin_sharp", "gain_bin_cs", "gain_bin_sharp_cs",
    "dlnT_rate_cs", "loss_rate_bin_cs", "loss_rate_bin_cs_jac", "loss_rate_bin_fluct_cs",
    "loss_rate_bin_fluct_cs_jac",
    "T_density", "dlnT_rate", "dT_over_T", "loss_fraction_fluct", "loss_rate_bin",
    "loss_rate_bin_fluct", "loss_rate_bin_fluct_jac", "loss_rate_bin_jac", "p0_directional",
    "smoothed_positive_part",
    "hs_moduli", "hs_tangent", "hs_tangent_xy", "hs_stress_rate_xy", "hs_stress_rate_jac_xy",
    "normal_deviator_best_fit_jac", "normal_deviator_kappa_jac", "normal_deviator_omega_jac",
    "sff_coaxial_best_fit", "sff_coaxial_kappa", "sff_coaxial_omega", "sff_invert_best_fit",
    "sff_invert_kappa", "sff_invert_omega", "omega_from_kappa",
]


class ForceFamily(IntEnum):
    """Force-PDF family of H2 (docs/theory.md); ``par`` is α (RADJAI) or the shape k (GAMMA)."""

    EXPONENTIAL = 0
    RADJAI = 1
    GAMMA = 2
    DELTA = 3


@njit(cache=True, error_model="numpy")
def force_pdf(family, x, par):
    """P(x) of ``family`` (int code of :class:`ForceFamily`) [-]; NaN for an unknown code."""
    if family == 0:
        return exponential_pdf(x)
    if family == 1:
        return radjai_pdf(x, par)
    if family == 2:
        return gamma_pdf(x, par)
    if family == 3:
        return delta_pdf(x)
    return math.nan


@njit(cache=True, error_model="numpy")
def force_cdf(family, x, par):
    """C_P(x) = ∫_0^x P of ``family`` [-]; NaN for an unknown code."""
    if family == 0:
        return exponential_cdf(x)
    if family == 1:
        return radjai_cdf(x, par)
    if family == 2:
        return gamma_cdf(x, par)
    if family == 3:
        return delta_cdf(x)
    return math.nan


@njit(cache=True, error_model="numpy")
def force_residual(family, u, par):
    """Mean residual R(u) = ∫_u^∞ (ξ−u) P dξ of ``family`` [-]; NaN for an unknown code."""
    if family == 0:
        return exponential_residual(u)
    if family == 1:
        return radjai_residual(u, par)
    if family == 2:
        return gamma_residual(u, par)
    if family == 3:
        return delta_residual(u)
    return math.nan


@njit(cache=True, error_model="numpy")
def force_p0(family, par):
    """P(0) of ``family`` [-] (inf for Radjai α > 0 and gamma k < 1, 0 for gamma k > 1)."""
    if family == 0:
        return exponential_p0()
    if family == 1:
        return radjai_p0(par)
    if family == 2:
        return gamma_p0(par)
    if family == 3:
        return delta_p0()
    return math.nan


@njit(cache=True, error_model="numpy")
def force_x_limit(family, par):
    """Largest relative force drop x = −ΔT/T the loss law accepts [-].

    x ≤ 1 for every family: T' = T(1 − x) cannot be negative (beyond it the direction cannot
    carry its share of the stress by normal forces). All CDFs are implemented on the whole
    half-line (Radjai's C_P = k x^{1−α}/(1−α) holds only for x ≤ 1; the generated kernel
    switches to the exponential branch beyond). The first-order law λ = C_P(x) is accurate only
    for x ≪ 1 (sub-step, or use :func:`loss_fraction_exact`).
    """
    if family < 0 or family > 3:
        return math.nan
    return 1.0


@njit(cache=True, error_model="numpy")
def loss_fraction_first_order(family, x, par):
    """First-order loss fraction λ = C_P(⟨x⟩₊), x = −ΔT/T (docs/theory.md) [-]."""
    return force_cdf(family, max(x, 0.0), par)


@njit(cache=True, error_model="numpy")
def loss_fraction_exact(family, dToT, par):
    """Finite-step loss fraction under H2–H3 for a relative change ΔT/T of a direction [-].

    A uniform shift u of the normalised forces removes the contacts with ξ < u and keeps
    T'/T = R(u) of the directional normal force, so λ = C_P(u) with R(u) = 1 + ΔT/T. R is
    decreasing and convex (R' = C_P − 1, R'' = P), R(u) ≥ 1 − u, so Newton from u = −ΔT/T
    converges monotonically. Exponential: λ = −ΔT/T exactly (N'/N = T'/T). Returns 0 for
    ΔT/T ≥ 0, 1 for ΔT/T ≤ −1, NaN if Newton fails (60 iterations).
    """
    if dToT >= 0.0:
        return 0.0
    if dToT <= -1.0:
        return 1.0
    target = 1.0 + dToT
    if family == 0:
        return -dToT
    if family == 3:
        return 0.0
    u = -dToT
    for _ in range(60):
        f = force_residual(family, u, par) - target
        slope = force_cdf(family, u, par) - 1.0
        if slope >= 0.0:
            return 1.0
        step = f / slope
        u -= step
        if abs(step) <= 1e-15 * max(1.0, u):
            return force_cdf(family, u, par)
    return math.nan


@njit(cache=True, error_model="numpy")
def _segment(x, xs):
    """Index i with xs[i] ≤ x < xs[i+1] (clamped to the table)."""
    lo, hi = 0, xs.size - 1
    while hi - lo > 1:
        mid = (lo + hi) // 2
        if xs[mid] <= x:
            lo = mid
        else:
            hi = mid
    return lo


@njit(cache=True, error_model="numpy")
def empirical_cdf(x, xs, cs):
    """Piecewise-linear CDF through the table (xs increasing from 0, cs from 0 to ≤ 1) [-].

    Below xs[0] the first segment is extended through the origin, above xs[-1] the last value
    is kept.
    """
    if x <= xs[0]:
        return cs[0] * x / xs[0] if xs[0] > 0.0 else cs[0]
    if x >= xs[-1]:
        return cs[-1]
    i = _segment(x, xs)
    w = (x - xs[i]) / (xs[i + 1] - xs[i])
    return cs[i] + w * (cs[i + 1] - cs[i])


@njit(cache=True, error_model="numpy")
def empirical_pdf(x, xs, cs):
    """Slope of :func:`empirical_cdf` at x (the PDF of the table) [-]."""
    if x < 0.0 or x >= xs[-1]:
        return 0.0
    if x < xs[0]:
        return cs[0] / xs[0] if xs[0] > 0.0 else 0.0
    i = _segment(x, xs)
    return (cs[i + 1] - cs[i]) / (xs[i + 1] - xs[i])


@njit(cache=True, error_model="numpy")
def empirical_table_from_histogram(edges, counts):
    """CDF table (xs, cs) from a histogram of normalised forces (e.g. a run file's ``force_pdf``
    row with ``force_edges``): xs = the bin edges, cs = cumulative share at each edge [-].

    ``counts`` are numbers of contacts per bin (multiply a density by the bin widths first).
    If the first edge is not 0 the table starts there with share 0.
    Returns (xs, cs) of shape (len(edges),); cs is all NaN if the histogram is empty.
    """
    xs = edges.astype(np.float64).copy()
    cs = np.empty(xs.size)
    total = 0.0
    for i in range(counts.size):
        total += counts[i]
    cs[0] = 0.0
    acc = 0.0
    for i in range(counts.size):
        acc += counts[i]
        cs[i + 1] = acc / total if total > 0.0 else math.nan
    if total <= 0.0:
        cs[0] = math.nan
    return xs, cs


@njit(cache=True, error_model="numpy")
def empirical_p0(xs, cs, x_fit):
    """P(0) as the least-squares slope through the origin of C(x) on (0, x_fit] (docs/theory.md).

    Returns NaN if the table has no point in (0, x_fit].
    """
    num = 0.0
    den = 0.0
    for i in range(xs.size):
        if 0.0 < xs[i] <= x_fit:
            num += xs[i] * cs[i]
            den += xs[i] * xs[i]
    if den == 0.0:
        return math.nan
    return num / den
