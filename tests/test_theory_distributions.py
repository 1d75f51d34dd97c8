"""Force-PDF families (docs/theory.md): normalisation, CDF/PDF/residual consistency, P(0), the
exact finite-step loss fraction and the empirical-table CDF."""

import math

import numpy as np
import pytest
from scipy import integrate, stats

from granfab.theory import kernels as k

FAMILIES = [
    (k.ForceFamily.EXPONENTIAL, 0.0),
    (k.ForceFamily.RADJAI, 0.0),
    (k.ForceFamily.RADJAI, 0.2),
    (k.ForceFamily.RADJAI, 0.45),
    (k.ForceFamily.GAMMA, 0.7),
    (k.ForceFamily.GAMMA, 1.0),
    (k.ForceFamily.GAMMA, 2.5),
]


def _quad(f, points=(1.0,)):
    a = integrate.quad(f, 0.0, 1.0, limit=200, epsabs=1e-13, epsrel=1e-12)[0]
    b = integrate.quad(f, 1.0, np.inf, limit=200, epsabs=1e-13, epsrel=1e-12)[0]
    return a + b


@pytest.mark.parametrize(("fam", "par"), FAMILIES)
def test_unit_area_and_unit_mean(fam, par):
    area = _quad(lambda x: k.force_pdf(fam, x, par))
    mean = _quad(lambda x: x * k.force_pdf(fam, x, par))
    assert area == pytest.approx(1.0, abs=1e-8)
    assert mean == pytest.approx(1.0, abs=1e-8)


@pytest.mark.parametrize(("fam", "par"), FAMILIES)
def test_cdf_is_the_integral_of_the_pdf_and_residual_the_mean_excess(fam, par):
    for x in (0.01, 0.3, 0.999, 1.0, 1.7, 4.0):
        pdf = lambda t: k.force_pdf(fam, t, par)  # noqa: E731
        c = integrate.quad(pdf, 0.0, min(x, 1.0), limit=200, epsabs=1e-13)[0]
        if x > 1.0:
            c += integrate.quad(pdf, 1.0, x, limit=200, epsabs=1e-13)[0]
        assert k.force_cdf(fam, x, par) == pytest.approx(c, abs=1e-9)
        excess = lambda t, x=x: (t - x) * k.force_pdf(fam, t, par)  # noqa: E731
        cuts = [x, 1.0, np.inf] if x < 1.0 else [x, np.inf]
        r = sum(integrate.quad(excess, a, b, limit=200)[0] for a, b in zip(cuts, cuts[1:]))
        assert k.force_residual(fam, x, par) == pytest.approx(r, abs=1e-9)


def test_radjai_constants_match_theory_table():
    # Radjai family: alpha = 0.1, 0.2, 0.3 -> beta = 1.308, 1.200, 1.091; k = 0.533, 0.480, 0.426
    for a, beta, kk in ((0.1, 1.308, 0.533), (0.2, 1.200, 0.480), (0.3, 1.091, 0.426)):
        b, kk2 = k.radjai_constants(a)
        assert b == pytest.approx(beta, abs=6e-4) and kk2 == pytest.approx(kk, abs=6e-4)
    assert k.radjai_p0(0.0) == pytest.approx(2.0 - math.sqrt(2.0), rel=1e-14)
    assert math.isinf(k.radjai_p0(0.2))
    # power branch C = k x^(1-a)/(1-a) for x <= 1
    b, kk = k.radjai_constants(0.3)
    assert k.radjai_cdf(0.4, 0.3) == pytest.approx(kk * 0.4**0.7 / 0.7, rel=1e-14)


def test_p0_values_and_gamma_against_scipy():
    assert k.force_p0(k.ForceFamily.EXPONENTIAL, 0.0) == 1.0
    assert k.force_p0(k.ForceFamily.GAMMA, 2.0) == 0.0
    assert k.force_p0(k.ForceFamily.GAMMA, 1.0) == 1.0
    assert k.force_p0(k.ForceFamily.DELTA, 0.0) == 0.0
    for shape in (0.5, 1.3, 4.0):
        for x in (0.05, 0.8, 2.0):
            ref = stats.gamma.cdf(x, shape, scale=1.0 / shape)
            assert k.gamma_cdf(x, shape) == pytest.approx(ref, rel=1e-12, abs=1e-15)


@pytest.mark.parametrize(("fam", "par"), FAMILIES)
def test_exact_loss_fraction_matches_a_monte_carlo_shift(fam, par):
    """Draw forces from the PDF, shift them all by u, compare λ and T'/T with the kernel."""
    rng = np.random.Generator(np.random.PCG64(11))
    n = 400_000
    if fam == k.ForceFamily.EXPONENTIAL:
        xi = rng.exponential(1.0, n)
    elif fam == k.ForceFamily.GAMMA:
        xi = rng.gamma(par, 1.0 / par, n)
    else:  # Radjai by inversion of the CDF on a fine table
        grid = np.concatenate([np.linspace(0, 1, 20001), np.linspace(1, 40, 40001)[1:]])
        cdf = np.array([k.radjai_cdf(g, par) for g in grid])
        xi = np.interp(rng.uniform(0, cdf[-1], n), cdf, grid)
    for u in (0.02, 0.1):
        kept = xi[xi > u] - u
        ratio = kept.sum() / xi.sum()
        lam_mc = 1.0 - kept.size / n
        lam = k.loss_fraction_exact(fam, ratio - 1.0, par)
        assert lam == pytest.approx(lam_mc, abs=4e-3)
        assert k.force_cdf(fam, u, par) == pytest.approx(lam_mc, abs=4e-3)


def test_exponential_is_memoryless_and_delta_is_a_cut_off():
    for d in (-0.01, -0.3, -0.9):
        assert k.loss_fraction_exact(k.ForceFamily.EXPONENTIAL, d, 0.0) == pytest.approx(-d)
        assert k.loss_fraction_exact(k.ForceFamily.DELTA, d, 0.0) == 0.0
    assert k.loss_fraction_exact(k.ForceFamily.DELTA, -1.0, 0.0) == 1.0
    assert k.loss_fraction_exact(k.ForceFamily.EXPONENTIAL, 0.2, 0.0) == 0.0
    # first order agrees with the exact form up to a relative O(x^(1-alpha))
    for fam, par in FAMILIES[:4]:
        x = 1e-4
        lo = k.loss_fraction_first_order(fam, x, par)
        ex = k.loss_fraction_exact(fam, -x, par)
        assert abs(lo - ex) <= 3 * x ** (1 - par) * lo


def test_empirical_cdf_reproduces_a_sampled_family():
    xs = np.linspace(0.0, 6.0, 601)
    cs = np.array([k.exponential_cdf(x) for x in xs])
    for x in (0.013, 0.5, 2.2):
        assert k.empirical_cdf(x, xs, cs) == pytest.approx(k.exponential_cdf(x), abs=2e-5)
        assert k.empirical_pdf(x, xs, cs) == pytest.approx(k.exponential_pdf(x), abs=1e-2)
    assert k.empirical_p0(xs, cs, 0.1) == pytest.approx(1.0, abs=0.04)
    assert k.empirical_cdf(10.0, xs, cs) == cs[-1]
    assert math.isnan(k.empirical_p0(xs[50:], cs[50:], 0.1))


def test_table_from_a_histogram_of_sampled_forces():
    rng = np.random.Generator(np.random.PCG64(12))
    xi = rng.exponential(1.0, 200_000)
    edges = np.linspace(0.0, 6.0, 61)
    counts, _ = np.histogram(xi, edges)
    xs, cs = k.empirical_table_from_histogram(edges, counts.astype(np.float64))
    assert cs[0] == 0.0 and cs[-1] == pytest.approx(1.0)
    for x in (0.05, 0.5, 2.0):
        assert k.empirical_cdf(x, xs, cs) == pytest.approx(k.exponential_cdf(x), abs=5e-3)
    pts = xs[(xs > 0) & (xs <= 0.3)]
    lsq = (pts * (1 - np.exp(-pts))).sum() / (pts**2).sum()  # the fit's own O(x) bias
    assert k.empirical_p0(xs, cs, 0.3) == pytest.approx(lsq, abs=0.01)
    _, empty = k.empirical_table_from_histogram(edges, np.zeros(60))
    assert np.all(np.isnan(empty))
