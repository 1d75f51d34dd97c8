"""Closed forms I, J of docs/theory.md §6 (all sign cases) against adaptive quadrature, and their
Jacobian against central differences."""

import math

import numpy as np
import pytest
from scipy import integrate

from granfab.theory import second_order as so


def _quad_ij(A, B, a):
    """Reference by adaptive quadrature with the kinks of the positive part as breakpoints."""
    pts = []
    if B != 0.0 and abs(A / B) < 1.0:
        ps = math.acos(-A / B)
        pts = sorted([ps, 2 * math.pi - ps])
    f = lambda t: max(A + B * math.cos(t), 0.0) * (1 + a * math.cos(t))  # noqa: E731
    g = lambda t: f(t) * math.cos(t)  # noqa: E731
    kw = dict(points=pts or None, limit=400, epsabs=1e-13, epsrel=1e-12)
    return integrate.quad(f, 0, 2 * math.pi, **kw)[0], integrate.quad(g, 0, 2 * math.pi, **kw)[0]


def _check(A, B, a):
    I, J = so.pos_part_integrals(A, B, a)
    Iq, Jq = _quad_ij(A, B, a)
    scale = 2 * math.pi * (abs(A) + abs(B)) * (1 + abs(a))
    assert abs(I - Iq) <= 1e-9 * max(abs(Iq), 1e-3 * scale)
    assert abs(J - Jq) <= 1e-9 * max(abs(Jq), 1e-3 * scale)


def test_random_cases_against_quadrature():
    rng = np.random.Generator(np.random.PCG64(5))
    for _ in range(300):
        A, B = rng.normal(size=2) * rng.choice([0.01, 1.0, 100.0])
        a = rng.uniform(-1, 1)
        _check(A, B, a)


@pytest.mark.parametrize(("A", "B", "a"), [
    (1.0, 0.0, 0.3), (-1.0, 0.0, 0.3), (0.0, 0.0, 0.5),  # B = 0
    (2.0, 1.0, -0.4), (2.0, -1.0, 0.4),  # c <= -1: whole circle positive
    (-2.0, 1.0, 0.2), (-2.0, -1.0, 0.2),  # c >= 1: nothing positive
    (1.0, 1.0, 0.7), (-1.0, 1.0, 0.7), (1.0, -1.0, -0.7),  # c = -1 and c = +1 exactly
    (-1.0, -2.0, 0.0), (0.3, -0.9, 0.9), (0.0, 1.0, -1.0),
])
def test_sign_cases(A, B, a):
    _check(A, B, a)


def test_whole_circle_and_empty_values():
    I, J = so.pos_part_integrals(2.0, 1.0, 0.5)  # A + B cos > 0 everywhere: plain integrals
    assert I == pytest.approx(2 * math.pi * 2.0 + math.pi * 0.5 * 1.0, rel=1e-14)
    assert J == pytest.approx(math.pi * 1.0 + math.pi * 0.5 * 2.0, rel=1e-14)
    assert so.pos_part_integrals(-2.0, 1.0, 0.5) == (0.0, 0.0)


def test_core_jacobian_equals_central_differences_of_the_full_closed_form():
    """The Jacobian holds φ* fixed; central differences of the full I, J (φ* moving) must agree."""
    rng = np.random.Generator(np.random.PCG64(6))
    out = np.zeros((3, 3))
    for _ in range(40):
        A, B = rng.normal(size=2)
        B = abs(B) + 0.1
        a = rng.uniform(-0.9, 0.9)
        ps = so.positive_half_width(A, B)
        so.pos_part_integrals_core_jac(A, B, a, ps, out)
        x0 = np.array([A, B, a])
        for j in range(3):
            h = 1e-6
            xp, xm = x0.copy(), x0.copy()
            xp[j] += h
            xm[j] -= h
            fp = so.pos_part_integrals_core(*xp, so.positive_half_width(xp[0], xp[1]))
            fm = so.pos_part_integrals_core(*xm, so.positive_half_width(xm[0], xm[1]))
            fd = (np.array(fp) - np.array(fm)) / (2 * h)
            np.testing.assert_allclose(out[:, j], fd, rtol=1e-6, atol=1e-7)
