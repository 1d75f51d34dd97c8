"""The driver's stage loop compiled without numba's reference counting (a law whose rate and
tangent kernels are marked allocation-free) gives the same bits as the counted one, on every
method, the plastic second-order law's included; the mark is the kernels', so a subclass with
kernels of its own does not inherit it;
and the in-place LU of backward Euler solves like LAPACK and reports a singular matrix."""

import numpy as np
import pytest
from _driver_laws import ToyLaw
from granfab_models.loss_gain_plastic_2nd import LossGainPlastic2ndLaw

from granfab.driver import _kernels as kn
from granfab.driver import drive, paths
from granfab.driver.codegen import kernels_for
from granfab.laws import get_law

INITIAL = {"stress": [1.0e5, 1.0e5, 0.0], "Z": 4.0, "a_c": 0.0, "x": 0.5}


class _UncountedToy(ToyLaw):
    """The toy law's kernels (which allocate nothing) with the uncounted stage loop, claimed
    for the law as a whole (a class attribute overrides the kernels' marks)."""

    name = "toy_uncounted"
    kernels_allocate = False


class _CountedPlastic2nd(LossGainPlastic2ndLaw):
    """The plastic second-order law driven with the counted stage loop (the class attribute
    overrides its kernels' marks)."""

    name = "plastic_2nd_counted"
    kernels_allocate = True


def test_the_mark_is_the_kernels_not_the_laws():
    assert get_law("frozen").kernels_allocate is False
    assert get_law("loss_gain_2nd").kernels_allocate is False
    # the plastic variant composes loss_gain_2nd by appending its parameters, so its rate
    # hands its vector to the family's kernel without a copy: marked too
    assert get_law("loss_gain_plastic_2nd").kernels_allocate is False
    assert ToyLaw().kernels_allocate is True


@pytest.mark.parametrize("method", ["rk4", "adaptive"])
def test_the_plastic_law_uncounted_gives_the_same_bits(method):
    params = {"P0": 0.6, "rho_g": 2.0, "beta": 2000.0, "Z_cs": 3.0, "G0": 1.0e8}
    initial = {"stress": [1.0e5, 1.0e5, 0.0], "Z": 4.0}
    path = paths.drained_biaxial(2e-3, 30)
    law = get_law("loss_gain_plastic_2nd", pdf="linear")
    a = drive(law, path, method, params=params, initial=initial)
    b = drive(_CountedPlastic2nd(pdf="linear"), path, method, params=params, initial=initial)
    off = drive(law, path, method, params=dict(params, beta=0.0), initial=initial)
    assert a.success and b.success
    assert a.y[-1, 6] < off.y[-1, 6] - 0.1  # the plastic term did take contacts away
    assert np.array_equal(a.y, b.y) and a.counters == b.counters


def test_the_flag_reaches_the_generated_module():
    counted = kernels_for(ToyLaw())
    uncounted = kernels_for(_UncountedToy())
    assert counted.STAGE_NRT is True and uncounted.STAGE_NRT is False
    assert counted.__file__ != uncounted.__file__


@pytest.mark.parametrize("method", ["rk4", "adaptive", "adaptive_dense", "backward_euler"])
def test_uncounted_stage_loop_gives_the_same_bits(method):
    opts = {"dense_output": True} if method == "adaptive_dense" else {}
    method = method.replace("_dense", "")
    path = paths.drained_biaxial(5e-3, 40, stop={"eta_above": 0.08})
    a = drive(ToyLaw(), path, method, initial=INITIAL, **opts)
    b = drive(_UncountedToy(), path, method, initial=INITIAL, **opts)
    assert a.success and b.success
    assert len(a.y) > 2 and np.array_equal(a.y, b.y)
    assert a.counters == b.counters


def test_lu_solve_matches_lapack_with_pivoting():
    rng = np.random.default_rng(7)
    for n in (2, 3, 9):
        M = rng.normal(size=(n, n))
        M[0, 0] = 0.0  # the first pivot must come from another row
        b = rng.normal(size=n)
        F = M.copy()
        piv = np.zeros(n)
        assert kn.lu_factor(F, piv)
        x = b.copy()
        kn.lu_solve(F, piv, x)
        assert np.allclose(x, np.linalg.solve(M, b), rtol=1e-12, atol=1e-12)


def test_lu_factor_reports_a_singular_matrix():
    M = np.array([[1.0, 2.0, 3.0], [2.0, 4.0, 6.0], [0.0, 1.0, 1.0]])
    assert not kn.lu_factor(M.copy(), np.zeros(3))
    M[1, 1] = np.nan
    assert not kn.lu_factor(M.copy(), np.zeros(3))
