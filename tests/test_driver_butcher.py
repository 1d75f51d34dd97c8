"""The explicit Runge–Kutta schemes come from Butcher tableaux: the tableaux meet their order
conditions exactly, and one compiled step of each equals the hand-written scheme it replaced
(forward Euler, Heun, RK4, the adaptive scheme's Heun pair) bit for bit."""

from __future__ import annotations

from fractions import Fraction

import numpy as np
import pytest
from _driver_laws import ToyLaw

from granfab.driver import _kernels as kn
from granfab.driver.bounds import error_floors, state_bounds
from granfab.driver.butcher import TABLEAUX
from granfab.driver.card import bind
from granfab.driver.codegen import kernels_for
from granfab.driver.methods import Method
from granfab.driver.records import N_COUNTERS, N_FINFO, N_INFO, Work

ORDER = {Method.FORWARD_EULER: 1, Method.HEUN: 2, Method.RK4: 4, Method.ADAPTIVE: 2}


@pytest.mark.parametrize("method", list(TABLEAUX))
def test_tableaux_meet_their_order_conditions(method):
    tab = TABLEAUX[method]
    s = tab.stages
    a = [[tab.a[i][j] if j < len(tab.a[i]) else Fraction(0) for j in range(s)] for i in range(s)]
    b, c = tab.b, tab.c
    assert all(sum(a[i]) == c[i] for i in range(s))  # row sums are the nodes
    conditions = [(sum(b), 1)]
    if ORDER[method] >= 2:
        conditions.append((sum(b[i] * c[i] for i in range(s)), Fraction(1, 2)))
    if ORDER[method] >= 4:
        ac = [sum(a[i][j] * c[j] for j in range(s)) for i in range(s)]
        aac = [sum(a[i][j] * ac[j] for j in range(s)) for i in range(s)]
        conditions += [
            (sum(b[i] * c[i] ** 2 for i in range(s)), Fraction(1, 3)),
            (sum(b[i] * ac[i] for i in range(s)), Fraction(1, 6)),
            (sum(b[i] * c[i] ** 3 for i in range(s)), Fraction(1, 4)),
            (sum(b[i] * c[i] * ac[i] for i in range(s)), Fraction(1, 8)),
            (sum(b[i] * sum(a[i][j] * c[j] ** 2 for j in range(s)) for i in range(s)),
             Fraction(1, 12)),
            (sum(b[i] * aac[i] for i in range(s)), Fraction(1, 24)),
        ]
    for got, want in conditions:
        assert got == want


def _hand_written(method, rate, y0, h):
    """The schemes as they were written out before the tableaux (same operations, same order)."""
    k1 = rate(y0)
    if method == Method.FORWARD_EULER:
        return y0 + h * k1
    if method in (Method.HEUN, Method.ADAPTIVE):
        k2 = rate(y0 + h * k1)
        return y0 + 0.5 * h * (k1 + k2)
    k2 = rate(y0 + 0.5 * h * k1)
    k3 = rate(y0 + 0.5 * h * k2)
    k4 = rate(y0 + h * k3)
    return y0 + h * (k1 + 2.0 * k2 + 2.0 * k3 + k4) / 6.0


@pytest.mark.parametrize("method", [Method.FORWARD_EULER, Method.HEUN, Method.RK4,
                                    Method.ADAPTIVE])
@pytest.mark.parametrize("h", [1.0, 0.3, 1.0 / 7.0])
def test_one_compiled_step_equals_the_hand_written_scheme(method, h):
    card = bind(ToyLaw(), {}, {"stress": [1.2e5, 0.9e5, 4e3], "Z": 4.1, "a_c": 0.2, "x": 0.4})
    mod = kernels_for(card.law, "all")
    n = card.law.n_state
    # a mixed segment: strain_xx and strain_xy steps, sigma_yy held (the drained biaxial rows)
    X = np.zeros((kn.N_X, 3))
    X[kn.X_E + 0, 0] = 1.0
    X[kn.X_S + 1, 1] = 1.0
    X[kn.X_E + 2, 2] = 1.0
    X[kn.X_RR] = [2e-3, 0.0, 5e-4]
    opt = np.zeros(kn.N_OPTIONS)
    opt[kn.O_COND_MAX], opt[kn.O_MIXED_TOL], opt[kn.O_MIXED_MAXIT] = 1e12, 1e-13, 25
    lo, hi = state_bounds(card.law)
    floor = error_floors(card.law, card.y0)

    def work():
        return Work(X.copy(), np.zeros((kn.N_WORK, n)), np.zeros(kn.N_AUX), np.zeros((2, 1, 1)),
                    np.zeros(N_COUNTERS, np.int64), np.zeros(N_INFO, np.int64),
                    np.zeros(N_FINFO), opt, floor, lo, hi, np.zeros(1),
                    np.zeros(kn.N_OUTPUTS_MAX))

    w = work()
    y1 = np.empty(n)
    assert mod.substep(int(method), card.params, card.y0, h, kn.MIXED, y1, w) == kn.OK

    ref = work()  # the same rate, called in the same order from a fresh workspace

    def rate(y):
        out = np.empty(n)
        st = mod.controlled_rate(card.params, np.ascontiguousarray(y), ref.X, kn.MIXED, out,
                                 ref.W, ref.aux, ref.cnt, opt, ref.finfo)
        assert st == kn.OK
        return out

    expected = _hand_written(method, rate, card.y0, h)
    np.testing.assert_array_equal(y1, expected)
    assert not np.array_equal(y1, card.y0)  # the step moved the state
    assert w.cnt[kn.C_RHS] == ref.cnt[kn.C_RHS]  # and cost the same rate evaluations
