"""The closed-form loss moments of loss_gain_2nd against adaptive quadrature.

Both regimes of :mod:`granfab_models._arc_moments` (the Fourier series below K_SERIES and the
recurrence above it), the whole circle, no losses, and the switch between the regimes, where the
two forms must agree to rounding.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from granfab_models._arc_moments import K_SERIES, loss_arc_moments
from scipy.integrate import quad


def _quadrature(p, g1, g2, h0, h1, h2, depsv, ax, ay):
    """The same moments by adaptive quadrature, split at the sector's ends."""
    H0, H1, H2 = h0 - depsv * p, h1 - depsv * g1, h2 - depsv * g2
    R = math.hypot(H1, H2)
    points = None
    if R > 0.0 and abs(H0) < R:
        centre = math.atan2(H2, H1) + math.pi
        hw = math.acos(H0 / R)
        points = sorted(((centre - hw) % (2 * math.pi), (centre + hw) % (2 * math.pi)))

    def f(phi, e):
        c, s = math.cos(phi), math.sin(phi)
        m = (h0 + h1 * c + h2 * s) / (p + g1 * c + g2 * s) - depsv
        return max(-m, 0.0) * (1.0 + ax * c + ay * s) * (1.0, c, s)[e]

    return [quad(f, 0.0, 2 * math.pi, args=(e,), points=points, epsabs=1e-14, epsrel=1e-13,
                 limit=400)[0] for e in range(3)]


def _case(rng, k):
    p = rng.uniform(0.5, 2.0)
    ang = rng.uniform(0.0, 2 * math.pi)
    h0, h1, h2 = rng.normal(size=3) * p
    a, b = rng.uniform(0.0, 0.9), rng.uniform(0.0, 2 * math.pi)
    depsv = rng.normal() if rng.random() < 0.5 else 0.0
    return (p, k * p * math.cos(ang), k * p * math.sin(ang), h0, h1, h2, depsv,
            a * math.cos(b), a * math.sin(b))


def _rel_error(got, exp, case):
    scale = max(abs(exp[0]), 1e-12 * (abs(case[3]) + math.hypot(case[4], case[5])))
    return max(abs(g - e) for g, e in zip(got, exp)) / scale


@pytest.mark.parametrize("k_range", [(1e-10, 1e-3), (1e-3, K_SERIES), (K_SERIES, 0.97)])
def test_closed_form_matches_quadrature(k_range):
    rng = np.random.default_rng(12)
    lo, hi = k_range
    for _ in range(120):
        case = _case(rng, math.exp(rng.uniform(math.log(lo), math.log(hi))))
        got = loss_arc_moments(*case)
        assert _rel_error(got, _quadrature(*case), case) < 1e-9, case


def test_isotropic_stress_and_whole_circle():
    # r = 0: the exact moments are those of a first-harmonic integrand, no series needed
    case = (1.0, 0.0, 0.0, 0.3, 0.5, -0.2, 0.0, 0.1, 0.2)
    assert _rel_error(loss_arc_moments(*case), _quadrature(*case), case) < 1e-12
    # losses in every direction (isotropic unloading): the whole circle
    case = (1.0, 0.4, 0.1, -1.0, 0.2, 0.1, 0.0, 0.3, -0.1)
    assert _rel_error(loss_arc_moments(*case), _quadrature(*case), case) < 1e-12
    # no direction loses
    assert loss_arc_moments(1.0, 0.4, 0.1, 1.0, 0.2, 0.1, 0.0, 0.3, -0.1) == (0.0, 0.0, 0.0)


def test_regimes_agree_at_the_switch():
    rng = np.random.default_rng(5)
    for _ in range(50):
        case = list(_case(rng, K_SERIES))
        below = list(case)
        scale = (1.0 - 1e-12)
        below[1] *= scale
        below[2] *= scale
        a = loss_arc_moments(*case)
        b = loss_arc_moments(*below)
        assert _rel_error(a, b, case) < 1e-11
