"""The explicit Runge–Kutta schemes of the driver as Butcher tableaux, packed for numba.

A tableau (``a`` strictly lower triangular, weights ``b``, nodes ``c``) is written in exact
fractions; :func:`constants` turns each row into integer numerators over one denominator, as
nested tuples that numba folds into the compiled code (each scheme compiles to straight-line
stage sums). The compiled sum ``y0 + h (Σ_j num_j k_j) / den`` rounds exactly as the
hand-written schemes did (``y0 + h (k1 + 2 k2 + 2 k3 + k4) / 6`` for RK4; halving is exact in
binary). The adaptive scheme (Sloan's modified Euler) takes its stages from Heun's tableau.

The node ``c_2`` of the second stage also scales the stiffness estimate: ``k2 − k1 ≈ c_2 h J k1``,
so ``h |λ| ≈ |k2 − k1| / (c_2 |k1|)``.
"""

from __future__ import annotations

from dataclasses import dataclass
from fractions import Fraction
from math import lcm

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
def _row(values: tuple[Fraction, ...]) -> tuple[list[float], float]:
    den = lcm(*(v.denominator for v in values)) if values else 1
    return [float(v * den) for v in values], float(den)


def constants(method: Method) -> tuple:
    """The tableau of ``method`` as nested tuples of floats, which numba folds into the compiled
    code as constants (so each scheme's stage sums compile to straight-line code): (a numerators
    (s rows of s), a denominators (s), b numerators (s), b denominator, c_2)."""
    tab = TABLEAUX[method]
    s = tab.stages
    rows = [_row(tab.a[i]) for i in range(s)]
    a_num = tuple(tuple(num + [0.0] * (s - len(num))) for num, _ in rows)
    a_den = tuple(den for _, den in rows)
    b_num, b_den = _row(tab.b)
    c2 = float(tab.c[1]) if s > 1 else 0.0
    return a_num, a_den, tuple(b_num), b_den, c2
