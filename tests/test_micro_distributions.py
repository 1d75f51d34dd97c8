"""P(0) from the CDF, gap density at contact, PDFs, directional histograms, near-pair search."""

from __future__ import annotations

import numpy as np
import pytest
from granfab_dem import directional as dirn
from granfab_dem import distributions as dist
from granfab_dem import micro
from granfab_dem.errors import InputError


def _radjai_alpha0(rng, n):
    """Samples of P = k (xi < 1), k exp(beta (1 - xi)) (xi >= 1), alpha = 0: P(0) = 2 - sqrt 2."""
    k, beta = 2.0 - np.sqrt(2.0), np.sqrt(2.0)
    low = rng.uniform(size=n) < k
    return np.where(low, rng.uniform(0.0, 1.0, n), 1.0 + rng.exponential(1.0 / beta, n))


@pytest.mark.parametrize(
    "sampler, p0",
    [(lambda rng, n: rng.exponential(1.0, n), 1.0), (_radjai_alpha0, 2.0 - np.sqrt(2.0))],
    ids=["exponential", "radjai_alpha0"],
)
def test_p0_recovered_within_reported_interval(sampler, p0):
    rng = np.random.Generator(np.random.PCG64(7))
    n, reps = 8000, 150
    fits = [dist.force_p0(sampler(rng, n)) for _ in range(reps)]
    vals = np.array([f.value for f in fits])
    half = np.array([0.5 * (f.hi - f.lo) for f in fits])
    coverage = np.mean([f.lo <= p0 <= f.hi for f in fits])
    assert coverage > 0.88  # nominal 0.95
    assert abs(vals.mean() - p0) < 3.0 * vals.std() / np.sqrt(reps)  # unbiased
    # the reported interval matches the real scatter (half width = 1.96 sd)
    assert half.mean() / 1.96 == pytest.approx(vals.std(), rel=0.2)


def test_linear_only_fit_is_biased_for_a_sloped_pdf():
    # the documented reason for the quadratic term: C = x fits 1 - exp(-x) with slope ~0.96
    rng = np.random.Generator(np.random.PCG64(8))
    vals = [dist.force_p0(rng.exponential(1.0, 20000), order=1).value for _ in range(60)]
    assert np.mean(vals) == pytest.approx(0.962, abs=0.01)


def test_gap_density_at_contact():
    rng = np.random.Generator(np.random.PCG64(9))
    n_p, m = 4000, 6000  # pair gaps uniform on [0, 0.5] d: z_g(h) = 2 m h / (0.5 n_p)
    rho0_true = 4.0 * m / n_p
    fits = [dist.gap_rho0(rng.uniform(0.0, 0.5, m), n_p) for _ in range(100)]
    coverage = np.mean([f.lo <= rho0_true <= f.hi for f in fits])
    assert coverage > 0.88
    g = rng.uniform(0.0, 0.5, m)
    pdf = dist.gap_pdf(g, n_p, dist.GAP_EDGES)
    assert np.sum(pdf * np.diff(dist.GAP_EDGES)) == pytest.approx(2.0 * m / n_p)
    assert np.mean(pdf) == pytest.approx(rho0_true, rel=0.05)


def test_force_pdf_normalised():
    rng = np.random.Generator(np.random.PCG64(10))
    f = 3.0 * rng.exponential(1.0, 50000)
    pdf = dist.force_pdf(f)
    w = np.diff(dist.FORCE_EDGES)
    assert np.sum(pdf * w) == pytest.approx(1.0 - np.exp(-6.0), abs=0.01)
    assert pdf[0] == pytest.approx(np.exp(-0.05), rel=0.05)


def test_direction_histograms_are_pi_periodic_and_bin_correctly():
    rng = np.random.Generator(np.random.PCG64(12))
    th = rng.uniform(0, 2 * np.pi, 5000)
    n = np.stack([np.cos(th), np.sin(th)], axis=1)
    a = dirn.direction_counts(micro.fold_angle(n), 18)
    b = dirn.direction_counts(micro.fold_angle(-n), 18)
    assert np.array_equal(a, b) and a.sum() == 5000
    one = dirn.direction_counts(np.array([0.0, np.pi / 2, np.pi - 1e-12]), 4)
    assert one.tolist() == [1.0, 0.0, 1.0, 1.0]
    mean, std = dirn.direction_mean_std(np.array([0.1, 0.1, 2.5]), np.array([1.0, 3.0, 5.0]), 3)
    assert mean.tolist() == [2.0, 0.0, 5.0] and std.tolist() == [1.0, 0.0, 0.0]


def test_near_pairs_match_brute_force_in_a_sheared_cell():
    rng = np.random.Generator(np.random.PCG64(13))
    n = 700
    H = np.array([[40.0, 6.0], [0.0, 36.0]])
    x = rng.uniform(0, 1, (n, 2)) @ H.T + np.array([40.0, 0.0]) * rng.integers(-1, 2, (n, 1))
    r = rng.uniform(0.5, 1.0, n)
    i, j, g, nv = dirn.near_pairs(x, r, H, 0.5)
    s = (x[None, :, :] - x[:, None, :]) @ np.linalg.inv(H).T
    s -= np.round(s)
    d = s @ H.T
    G = np.hypot(d[..., 0], d[..., 1]) - r[:, None] - r[None, :]
    iu = np.triu_indices(n, 1)
    keep = (G[iu] > 0) & (G[iu] < 0.5)
    assert set(zip(iu[0][keep], iu[1][keep])) == set(zip(i.tolist(), j.tolist()))
    assert np.allclose(np.sort(g), np.sort(G[iu][keep]))
    assert np.allclose(np.hypot(nv[:, 0], nv[:, 1]), 1.0)


@pytest.mark.parametrize("cell, n", [([[5.0, 0.0], [0.0, 30.0]], 60),  # 2 x 15 bins
                                     ([[3.5, 0.5], [0.0, 3.5]], 6),  # a single bin
                                     ([[7.0, 0.0], [0.0, 7.0]], 20)])  # 3 x 3 bins
def test_near_pairs_match_brute_force_in_small_cells(cell, n):
    # few bins across the cell: the periodic neighbours of a bin repeat, each pair counts once
    rng = np.random.Generator(np.random.PCG64(21))
    H = np.array(cell)
    x = rng.uniform(0, 1, (n, 2)) @ H.T
    r = rng.uniform(0.3, 0.6, n)
    i, j, g, nv = dirn.near_pairs(x, r, H, 0.8)
    s = (x[None, :, :] - x[:, None, :]) @ np.linalg.inv(H).T
    s -= np.round(s)
    d = s @ H.T
    G = np.hypot(d[..., 0], d[..., 1]) - r[:, None] - r[None, :]
    iu = np.triu_indices(n, 1)
    keep = (G[iu] > 0) & (G[iu] < 0.8)
    found = list(zip(i.tolist(), j.tolist()))
    assert len(found) == len(set(found))
    assert set(zip(iu[0][keep], iu[1][keep])) == set(found)
    assert np.allclose(np.sort(g), np.sort(G[iu][keep]))


def test_near_pairs_refuses_two_disks_at_one_centre():
    x = np.array([[1.0, 1.0], [1.0, 1.0], [3.0, 3.0]])
    r = np.full(3, 0.5)
    with pytest.raises(InputError, match="same centre"):
        dirn.near_pairs(x, r, np.eye(2) * 10.0, 0.0, g_min=-np.inf)
    i, j, g, nv = dirn.near_pairs(x, r, np.eye(2) * 10.0, 2.0)  # the pair at one centre: g < 0
    assert sorted(zip(i.tolist(), j.tolist())) == [(0, 2), (1, 2)] and np.all(np.isfinite(nv))


def test_p0_by_direction_sees_a_direction_dependent_weak_share():
    # exponential forces along x (P(0) = 1), Radjai alpha = 0 along y (P(0) = 2 - sqrt 2)
    rng = np.random.Generator(np.random.PCG64(14))
    n = 40000
    theta = rng.uniform(0, np.pi, n)
    along_x = np.abs(np.cos(theta)) > np.sqrt(0.5)
    f = np.where(along_x, rng.exponential(1.0, n), _radjai_alpha0(rng, n))
    p0 = dist.force_p0_by_direction(theta, 2.5 * f, 4)
    assert p0[0] == pytest.approx(1.0, abs=0.15) and p0[3] == pytest.approx(1.0, abs=0.15)
    assert p0[1] == pytest.approx(2 - np.sqrt(2), abs=0.1)
    assert p0[2] == pytest.approx(2 - np.sqrt(2), abs=0.1)
