"""The explicit Runge–Kutta schemes of the driver as Butcher tableaux, packed for numba.

A tableau (``a`` strictly lower triangular, weights ``b``, nodes ``c``) is written in exact
fractions; :func:`packed` turns each row into integer numerators over one denominator, so the
compiled stage sum ``y0 + h (Σ_j num_j k_j) / den`` rounds exactly as the hand-written schemes
did (``y0 + h (k1 + 2 k2 + 2 k3 + k4) / 6`` for RK4; halving is exact in binary). The adaptive
scheme (Sloan's modified Euler) takes its stages from Heun's tableau.

The node ``c_2`` of the second stage also scales the stiffness estimate: ``k2 − k1 ≈ c_2 h J k1``,
so ``h |λ| ≈ |k2 − k1| / (c_2 |k1|)``.
"""

from __future__ import annotations

from dataclasses import dataclass
from fractions import Fraction
from math import lcm

import numpy as np

from granfab.driver.methods import Method


@dataclass(frozen=True)
class Tableau:
    """An explicit Runge–Kutta scheme: ``a[i][j]`` for j < i, weights ``b``, nodes ``c``."""

    a: tuple[tuple[Fraction, ...], ...]
    b: tuple[Fraction, ...]
    c: tuple[Fraction, ...]

    @property
    def stages(self) -> int:
        return len(self.b)


def _q(*values: str) -> tuple[Fraction, ...]:
    return tuple(Fraction(v) for v in values)


_HEUN = Tableau(a=((), _q("1")), b=_q("1/2", "1/2"), c=_q("0", "1"))
TABLEAUX: dict[Method, Tableau] = {
    Method.FORWARD_EULER: Tableau(a=((),), b=_q("1"), c=_q("0")),
    Method.HEUN: _HEUN,
    Method.RK4: Tableau(a=((), _q("1/2"), _q("0", "1/2"), _q("0", "0", "1")),
                        b=_q("1/6", "1/3", "1/3", "1/6"), c=_q("0", "1/2", "1/2", "1")),
    Method.ADAPTIVE: _HEUN,
}
MAX_STAGES = max(t.stages for t in TABLEAUX.values())


def _row(values: tuple[Fraction, ...]) -> tuple[list[float], float]:
    den = lcm(*(v.denominator for v in values)) if values else 1
    return [float(v * den) for v in values], float(den)


def packed() -> tuple[np.ndarray, ...]:
    """(stages (M,), a_num (M, S, S), a_den (M, S), b_num (M, S), b_den (M,), c (M, S)) with M
    the largest tableau method code + 1 and S = :data:`MAX_STAGES`; rows of methods without a
    tableau are zero."""
    m = max(TABLEAUX) + 1
    s = MAX_STAGES
    stages = np.zeros(m, np.int64)
    a_num = np.zeros((m, s, s))
    a_den = np.ones((m, s))
    b_num = np.zeros((m, s))
    b_den = np.ones(m)
    c = np.zeros((m, s))
    for method, tab in TABLEAUX.items():
        stages[method] = tab.stages
        for i, row in enumerate(tab.a):
            num, a_den[method, i] = _row(row)
            a_num[method, i, :len(num)] = num
        num, b_den[method] = _row(tab.b)
        b_num[method, :len(num)] = num
        c[method, :tab.stages] = [float(v) for v in tab.c]
    return stages, a_num, a_den, b_num, b_den, c


RK_STAGES, RK_A_NUM, RK_A_DEN, RK_B_NUM, RK_B_DEN, RK_C = packed()
