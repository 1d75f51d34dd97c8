"""Helpers for the laws tests: independent oracles (I, J, the benchmark) and a fixed-step RK4."""

from __future__ import annotations

import numpy as np


def pos_part_integrals(A: float, B: float, a: float) -> tuple[float, float]:
    """I, J (docs/theory.md §6): integrals over phi in [0, 2pi) of <A + B cos phi>_+ (1 + a cos phi)
    (times cos phi for J), in the closed form of the appendix (an oracle independent of the law
    code)."""
    if B == 0.0:
        return (2 * np.pi * A, np.pi * a * A) if A > 0 else (0.0, 0.0)
    if B < 0.0:
        i, j = pos_part_integrals(A, -B, -a)
        return i, -j
    c = -A / B
    if c >= 1.0:
        return 0.0, 0.0
    ps = np.pi if c <= -1.0 else np.arccos(c)
    s, s2 = np.sin(ps), np.sin(2 * ps)
    i = 2 * (A * ps + (B + a * A) * s + a * B * (ps / 2 + s2 / 4))
    j = 2 * (A * s + (B + a * A) * (ps / 2 + s2 / 4) + a * B * (s - s**3 / 3))
    return i, j


def benchmark_exponential(eta: float, omega: float) -> tuple[float, float]:
    """(Z/Z0, a_c) of the docs/theory.md benchmark (exponential PDF, no gains, isotropic start)."""
    ps = np.arccos(-1.0 / (2.0 * omega))
    r = eta / (1.0 - eta)
    z = 1.0 - r * (2.0 * omega * np.sin(ps) - (np.pi - ps)) / np.pi
    a = r * (2.0 * omega * ((np.pi - ps) - 0.5 * np.sin(2.0 * ps)) - 2.0 * np.sin(ps)) / np.pi / z
    return z, a


def drained_stress_rate(y: np.ndarray) -> np.ndarray:
    """d sigma/d eta on the drained biaxial path sigma_yy = const from an isotropic start."""
    syy = y[4]
    eta = (y[3] - syy) / (y[3] + syy)
    return np.array([2.0 * syy / (1.0 - eta) ** 2, 0.0, 0.0])


def rk4(law, params, y, deps_of, dsig_of, stress_given: bool, s_end: float, n: int):
    """Integrate the rate kernel with n fixed RK4 steps; deps_of/dsig_of map a state to rates."""
    out = np.empty_like(y)

    def f(state):
        deps = np.asarray(deps_of(state), dtype=float)
        st = law.rate_kernel(params, state, deps, np.asarray(dsig_of(state), dtype=float),
                             stress_given, out)
        assert st == 0, law.explain(st, params, state, deps)
        return out.copy()

    h = s_end / n
    for _ in range(n):
        k1 = f(y)
        k2 = f(y + 0.5 * h * k1)
        k3 = f(y + 0.5 * h * k2)
        k4 = f(y + h * k3)
        y = y + h / 6.0 * (k1 + 2 * k2 + 2 * k3 + k4)
    return y


def rk4_stress_path(law, params, y, rate_of_stress, s_end: float, n: int) -> np.ndarray:
    """RK4 along a stress-driven path (deps = 0, stress rate from ``rate_of_stress(y)``)."""
    return rk4(law, params, y, lambda _: np.zeros(3), rate_of_stress, True, s_end, n)
