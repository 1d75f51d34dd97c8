"""Force and gap distributions: normalised PDFs, P(0) from the CDF, gap density at contact.

* Forces: ``xi = f_n / <f_n>`` with the elastic (spring) part of the normal force, without the
  dashpot. ``P(0)`` is estimated from the empirical CDF, not from the first histogram bin
  (docs/theory.md, "Loss law", "Which P(0)"): a least-squares fit through the origin,
  ``C(x) = P(0) x + c x^2`` (the quadratic term absorbs the PDF's slope; see
  :func:`linear_cdf_fit`), to the empirical CDF at ``n_grid`` evenly spaced points of
  ``(0, x_max]``. Its variance is exact for the empirical CDF at fixed points,
  ``Cov[C_n(a), C_n(b)] = (C(min(a, b)) - C(a) C(b)) / n``,
  evaluated with the fitted line, and the interval is ``P(0) +- z sd`` (normal approximation).
* Gaps: ``z_g(h)`` = mean number of near neighbours per particle with gap in ``(0, h]``
  (docs/theory.md, "Gain law"); its slope at ``h -> 0`` per mean diameter is
  ``gap_rho0 = d_mean rho_g(0+)``, fitted the same way on ``h / d_mean in (0, h_max]``.
"""

from __future__ import annotations

import functools
from typing import NamedTuple

import numpy as np

#: Default histogram edges (fixed for a run so histograms stack over output points).
FORCE_EDGES = np.linspace(0.0, 6.0, 61)
#: Gap edges in units of the mean diameter, up to the default g_max = 0.5 d_mean.
GAP_EDGES = np.linspace(0.0, 0.5, 51)


class LinearFit(NamedTuple):
    """Slope of a CDF through the origin and its confidence interval."""

    value: float
    lo: float
    hi: float
    n_below: int  # samples at or below the fit range's end


@functools.lru_cache(maxsize=16)
def _cdf_design(x_max: float, n_grid: int, order: int):
    """The fit's grid ``x``, design matrix ``X``, ``(X^T X)^-1`` and ``a`` with ``b = a . y``.

    They depend on the grid only, and the recorder fits on the same few grids at every output
    point, so they are made once per grid (read-only arrays).
    """
    x = x_max * np.arange(1, n_grid + 1) / n_grid
    X = np.stack([x**k for k in range(1, order + 1)], axis=1)
    XtX_inv = np.linalg.inv(X.T @ X)
    a = X @ XtX_inv[:, 0]  # b = a . y
    for arr in (x, X, XtX_inv, a):
        arr.flags.writeable = False
    return x, X, XtX_inv, a


def _cdf_coefficients(samples, scale: float, x_max: float, n_grid: int, order: int):
    """The least-squares coefficients of the CDF fit (:func:`linear_cdf_fit`), with its design
    ``X``, the row ``a`` (slope = ``a . y``) and the counts on the grid."""
    x, X, XtX_inv, a = _cdf_design(float(x_max), int(n_grid), int(order))
    counts = np.searchsorted(np.sort(samples), x, side="right").astype(float)
    y = counts / scale
    return X, a, XtX_inv @ (X.T @ y), counts


def linear_cdf_fit(
    samples, scale: float, x_max: float, *, n_grid: int = 50, z: float = 1.96,
    poisson: bool = False, order: int = 2,
):
    """Slope at the origin of ``C(x) = (1/scale) * #(samples <= x)`` fitted on ``(0, x_max]``.

    ``order=1`` fits ``C = b x`` (the plain straight line); ``order=2`` fits ``C = b x + c x^2``
    and reports ``b``, which removes the curvature bias of a non-flat PDF (for ``e^{-x}`` on
    ``[0, 0.1]`` the line alone gives 0.96 instead of 1, about one standard error at 8000
    contacts) at the price of a wider interval. ``scale`` is the normalising count: the number of
    samples for a PDF (``b = P(0)``, multinomial counts), or ``N_p / 2`` for pair gaps counted per
    particle (``b = rho_0``; ``poisson=True``: counts not bounded by ``scale``,
    ``Cov = C(min(a, b)) / scale``). Returns a :class:`LinearFit` (all zero without samples).
    """
    samples = np.asarray(samples, dtype=float)
    if scale <= 0.0 or samples.size == 0:
        return LinearFit(0.0, 0.0, 0.0, 0)
    X, a, coef, counts = _cdf_coefficients(samples, scale, x_max, n_grid, order)
    b = float(coef[0])
    # exact covariance of an empirical CDF at fixed points, evaluated at the fitted curve
    c = np.clip(X @ coef, 0.0, None)
    if not poisson:
        c = np.minimum(c, 1.0)
    cov = np.minimum.outer(c, c) if poisson else np.minimum.outer(c, c) - np.outer(c, c)
    var = float(a @ cov @ a) / scale
    sd = float(np.sqrt(max(var, 0.0)))
    return LinearFit(b, b - z * sd, b + z * sd, int(counts[-1]))


def normalised_forces(fn_elastic) -> np.ndarray:
    """``xi = f_n / <f_n>`` of the force-bearing contacts (elastic part, ``f_n > 0``)."""
    f = np.asarray(fn_elastic, dtype=float)
    f = f[f > 0.0]
    if f.size == 0:
        return f
    return f / f.mean()


def force_p0(fn_elastic, *, x_max: float = 0.1, n_grid: int = 50, order: int = 2) -> LinearFit:
    """``P(0)`` of the normalised force PDF from a linear fit of its CDF on ``[0, x_max]``."""
    xi = normalised_forces(fn_elastic)
    return linear_cdf_fit(xi, float(xi.size), x_max, n_grid=n_grid, order=order)


def pdf(samples, edges, scale: float | None = None) -> np.ndarray:
    """Histogram density on ``edges``: counts / (scale * bin width); ``scale`` = sample count.

    Samples outside the edges are not counted but still enter ``scale``, so the density integrates
    to the in-range fraction.
    """
    samples = np.asarray(samples, dtype=float)
    counts, _ = np.histogram(samples, bins=edges)
    scale = float(samples.size) if scale is None else float(scale)
    if scale <= 0.0:
        return np.zeros(len(edges) - 1)
    return counts / (scale * np.diff(edges))


def force_pdf(fn_elastic, edges=FORCE_EDGES) -> np.ndarray:
    """PDF of ``f_n / <f_n>`` (elastic part) on ``edges``."""
    return pdf(normalised_forces(fn_elastic), edges)


def gap_pdf(gaps_over_d, n_particles: int, edges=GAP_EDGES) -> np.ndarray:
    """Density of near-neighbour gaps ``h / d_mean`` per particle (``d z_g / d(h/d_mean)``).

    Each pair is a neighbour of both its particles, hence the scale ``N_p / 2``.
    """
    return pdf(gaps_over_d, edges, scale=0.5 * float(n_particles))


def gap_rho0(
    gaps_over_d, n_particles: int, *, h_max: float = 0.05, n_grid: int = 50, order: int = 2
):
    """Gap density at contact per particle and per mean diameter (:class:`LinearFit`)."""
    return linear_cdf_fit(
        gaps_over_d, 0.5 * float(n_particles), h_max, n_grid=n_grid, poisson=True, order=order
    )


def force_p0_by_direction(theta, fn_elastic, n_bins: int, *, x_max: float = 0.1) -> np.ndarray:
    """``P(0 | theta)``: the CDF fit per direction bin of ``f_n / f_n(theta)`` (bin mean).

    H2 relaxed (docs/theory.md, "Loss law"): the weak-force share, hence ``P(0)``, depends on
    direction.
    Empty bins give 0. The per-bin interval is not stored (about ``1 / sqrt(N_bin x_max)``).
    """
    theta = np.asarray(theta, dtype=float)
    f = np.asarray(fn_elastic, dtype=float)
    k = np.clip(np.floor(theta * (n_bins / np.pi)).astype(np.int64), 0, n_bins - 1)
    # one stable sort by bin instead of a mask per bin: each bin's forces in their own order
    order = np.argsort(k, kind="stable")
    fs = f[order]
    bounds = np.searchsorted(k[order], np.arange(n_bins + 1))
    out = np.zeros(n_bins)
    for b in range(n_bins):
        fb = fs[bounds[b]:bounds[b + 1]]
        xi = normalised_forces(fb)
        if xi.size:  # force_p0(fb).value, without the interval that is not stored
            out[b] = float(_cdf_coefficients(xi, float(xi.size), x_max, 50, 2)[2][0])
    return out
