"""The scatter quadrature of loss_gain_2nd's loss moments (granfab_models._scatter_moments).

Its parts against brute force (the table of the loss bracket against exp and erfc, the
closed-form mean of m^2 against a fine trapezoidal rule), and the moments against a fine
reference and against the fixed 48-node rule the law used before, over random states with s_f
in [0.2, 1.5].
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from granfab_models._lossgain_core import I_SF, param_tuple
from granfab_models._scatter_moments import (
    BRACKET_RANGE,
    MAX_NODES,
    exact_bracket,
    mean_square_ratio,
    scatter_loss_moments,
    standard_bracket,
)
from granfab_models.loss_gain_2nd import _loss_moments, _loss_moments_quadrature
from scipy.special import ndtr

from granfab.laws import get_law


def _reference(p, g, h, depsv, w, sf, n=1536):
    """The moments by the trapezoidal rule on n nodes, spread from the same rule (numpy)."""
    phi = 2.0 * np.pi * np.arange(n) / n
    c, s = np.cos(phi), np.sin(phi)
    m = (h[0] + h[1] * c + h[2] * s) / (p + g[0] * c + g[1] * s) - depsv
    spread = sf * math.sqrt(np.mean(m * m))
    u = m / spread
    v = (spread * np.exp(-0.5 * u * u) / math.sqrt(2.0 * math.pi) - m * ndtr(-u)) * (
        1.0 + w[0] * c + w[1] * s)
    return 2.0 * np.pi * np.array([v.mean(), (v * c).mean(), (v * s).mean()]), spread


def _state(rng, k_max=0.9):
    """(p, g, h, depsv, w, sf): r/p up to k_max, rates of either sign, a fabric up to 0.5."""
    p = rng.uniform(0.5, 2.0)
    k, ang = rng.uniform(0.0, k_max), rng.uniform(0.0, 2.0 * math.pi)
    h = tuple(rng.normal(size=3) * p * rng.choice([0.1, 1.0, 3.0]))
    a, b = rng.uniform(0.0, 0.5), rng.uniform(0.0, 2.0 * math.pi)
    return (p, (k * p * math.cos(ang), k * p * math.sin(ang)), h, rng.normal(),
            (a * math.cos(b), a * math.sin(b)), rng.uniform(0.2, 1.5))


def _rel(got, ref, spread):
    """Largest moment error per loss rate (or per 1e-3 spread when the losses are smaller)."""
    return float(np.max(np.abs(np.asarray(got) - ref)) / (abs(ref[0]) + 1e-3 * spread))


def test_bracket_table_matches_exp_and_erfc():
    u = np.concatenate([np.linspace(-12.0, 12.0, 48001), [-BRACKET_RANGE, BRACKET_RANGE, 0.0]])
    exact = np.exp(-0.5 * u * u) / math.sqrt(2.0 * math.pi) - u * ndtr(-u)
    table = np.array([standard_bracket(v) for v in u])
    assert np.max(np.abs(table - exact)) <= 5e-14
    assert np.all(table >= 0.0)
    assert standard_bracket(0.0) == pytest.approx(1.0 / math.sqrt(2.0 * math.pi), rel=1e-13)
    assert exact_bracket(1.3) == pytest.approx(float(exact[np.argmin(np.abs(u - 1.3))]),
                                               rel=1e-12)
    assert math.isnan(standard_bracket(math.nan))


def test_mean_square_closed_form_matches_brute_force():
    rng = np.random.default_rng(4)
    phi = 2.0 * np.pi * np.arange(4096) / 4096
    c, s = np.cos(phi), np.sin(phi)
    for k in [0.0, 1e-9, 1e-4, *rng.uniform(0.0, 0.95, 200)]:
        p = rng.uniform(0.5, 2.0)
        ang = rng.uniform(0.0, 2.0 * math.pi)
        g1, g2 = k * p * math.cos(ang), k * p * math.sin(ang)
        H0, H1, H2 = rng.normal(size=3)
        brute = np.mean(((H0 + H1 * c + H2 * s) / (p + g1 * c + g2 * s)) ** 2)
        assert mean_square_ratio(p, g1, g2, H0, H1, H2) == pytest.approx(brute, rel=1e-12)


def test_moments_match_a_fine_reference_over_random_states():
    rng = np.random.default_rng(7)
    worst = 0.0
    for _ in range(400):
        p, g, h, depsv, w, sf = st = _state(rng)
        ref, spread = _reference(*st)
        worst = max(worst, _rel(scatter_loss_moments(p, g, h, depsv, w, sf), ref, spread))
    assert worst <= 1e-6


def test_moments_agree_with_the_former_48_node_rule_where_it_has_converged():
    """The law's former rule (still used with a direction-dependent P(0)), called with a
    uniform P(0): on every random state where it is itself within 1e-8 of the fine reference,
    the nested rule agrees with it to 1e-6."""
    law = get_law("loss_gain_2nd")
    params = law.pack_parameters({"s_f": 0.5})
    rng = np.random.default_rng(8)
    compared = 0
    for _ in range(400):
        p, g, h, depsv, w, sf = st = _state(rng)
        params[I_SF] = sf
        ref, spread = _reference(*st)
        stress = (p, 0.0, 0.0, 0.5 * g[0], 0.5 * g[1])
        rate = (h[0], 0.5 * h[1], 0.5 * h[2], depsv)
        former = np.asarray(_loss_moments_quadrature(params, 1.0, stress, rate, w))
        new = _loss_moments(param_tuple(params), 1.0, stress, rate, w)
        assert new == pytest.approx(scatter_loss_moments(p, g, h, depsv, w, sf), rel=1e-15)
        if _rel(former, ref, spread) <= 1e-8:
            compared += 1
            assert _rel(new, former, spread) <= 1e-6
    assert compared > 300


def test_hard_states_are_refined_beyond_the_former_rule():
    """Small s_f and r/p near 1 (m changes sign over a few degrees, 1/g nearly singular): the
    48-node rule is off by more than 1e-6 there, the nested rule (up to MAX_NODES) is not."""
    rng = np.random.default_rng(9)
    phi = 2.0 * np.pi * np.arange(48) / 48
    c, s = np.cos(phi), np.sin(phi)
    assert MAX_NODES > 48
    for _ in range(50):
        p, g, h, depsv, w, _ = _state(rng)
        g = (0.85 * p, 0.0)
        st = (p, g, h, depsv, w, 0.2)
        ref, spread = _reference(*st)
        m = (h[0] + h[1] * c + h[2] * s) / (p + g[0] * c + g[1] * s) - depsv
        u = m / spread
        v = (spread * np.exp(-0.5 * u * u) / math.sqrt(2.0 * math.pi) - m * ndtr(-u)) * (
            1.0 + w[0] * c + w[1] * s)
        coarse = 2.0 * np.pi * np.array([v.mean(), (v * c).mean(), (v * s).mean()])
        if _rel(coarse, ref, spread) > 1e-6:
            assert _rel(scatter_loss_moments(*st), ref, spread) <= 1e-6
            return
    pytest.fail("no random state where 48 nodes fall short")
