"""Each fixed-step integrator shows its theoretical order on a smooth mixed-control path, and the
adaptive scheme meets its tolerance against the scipy reference."""

import numpy as np
import pytest
from _driver_laws import ToyLaw

from granfab.driver import drive, paths

LAW = ToyLaw()
PARAMS = {"alpha": 40.0, "beta": 60.0, "k": 100.0}
INITIAL = {"stress": [1.0e5, 1.0e5, 0.0], "Z": 4.0, "a_c": 0.0, "x": 0.5}
PATH = paths.drained_biaxial(1.0e-2, 1)  # lateral stress held: mixed control


def scaled(y):
    """State relative to its own size (strain, stress, Z, a_c, x)."""
    return np.concatenate([y[0:3] / 1e-2, y[3:6] / 1e5, y[6:]])


@pytest.fixture(scope="module")
def reference():
    r = drive(LAW, PATH, "reference", params=PARAMS, initial=INITIAL, steps=1, rtol=1e-12,
              atol=1e-16)
    return scaled(r.final)


@pytest.mark.parametrize(("method", "order", "steps"), [
    ("forward_euler", 1, (32, 64, 128, 256)),
    ("backward_euler", 1, (32, 64, 128, 256)),
    ("heun", 2, (16, 32, 64, 128)),
    ("rk4", 4, (8, 16, 32, 64)),
])
def test_fixed_step_order(reference, method, order, steps):
    errs = []
    for n in steps:
        r = drive(LAW, PATH, method, params=PARAMS, initial=INITIAL, steps=n)
        errs.append(np.max(np.abs(scaled(r.final) - reference)))
    slope = -np.polyfit(np.log(steps), np.log(errs), 1)[0]
    assert abs(slope - order) < 0.2, (method, slope, errs)


def test_reference_agrees_with_a_fine_rk4():
    r = drive(LAW, PATH, "reference", params=PARAMS, initial=INITIAL, steps=1, rtol=1e-12,
              atol=1e-16)
    fine = drive(LAW, PATH, "rk4", params=PARAMS, initial=INITIAL, steps=400)
    np.testing.assert_allclose(scaled(r.final), scaled(fine.final), atol=1e-9)


@pytest.mark.parametrize("rtol", [1e-4, 1e-6, 1e-8])
def test_adaptive_meets_its_tolerance(reference, rtol):
    r = drive(LAW, PATH, "adaptive", rtol=rtol, params=PARAMS, initial=INITIAL, steps=1)
    err = np.max(np.abs(scaled(r.final) - reference))
    assert err < 10 * rtol
    assert r.counters["n_substeps"] > 1 and r.err_est.max() <= rtol
    assert r.counters["n_substeps"] >= 2 * (np.log10(1e-4 / rtol) + 1)


@pytest.mark.parametrize("rtol", [1e-4, 1e-6])
def test_dense_output_rows_meet_the_tolerance_at_a_fraction_of_the_cost(rtol):
    path = paths.drained_biaxial(1.0e-2, 2000)
    fine = drive(LAW, path, "rk4", params=PARAMS, initial=INITIAL)
    plain = drive(LAW, path, "adaptive", rtol=rtol, params=PARAMS, initial=INITIAL)
    dense = drive(LAW, path, "adaptive", rtol=rtol, dense_output=True, params=PARAMS,
                  initial=INITIAL)
    assert dense.y.shape == fine.y.shape
    err = max(np.max(np.abs(scaled(a) - scaled(b))) for a, b in zip(dense.y, fine.y))
    assert err < 10 * rtol
    # a plain adaptive run needs at least one substep per row, the dense one only what the
    # tolerance asks for
    assert dense.counters["n_rhs"] < plain.counters["n_rhs"] / (4 if rtol >= 1e-4 else 1)
    # the held lateral stress is exact on the interpolated rows too
    np.testing.assert_allclose(dense.y[:, 4], 1.0e5, rtol=1e-12)


def test_dense_output_locates_a_stop_event_inside_a_long_substep():
    path = paths.drained_biaxial(1.0e-2, 400, stop={"eta_above": 0.15})
    dense = drive(LAW, path, "adaptive", rtol=1e-6, dense_output=True, params=PARAMS,
                  initial=INITIAL)
    eta = dense.series()["eta"]
    assert eta[-1] == pytest.approx(0.15, rel=1e-11) and eta[-2] < 0.15
    fine = drive(LAW, path, "rk4", params=PARAMS, initial=INITIAL)
    assert len(fine.y) == len(dense.y)
    assert np.max(np.abs(scaled(dense.final) - scaled(fine.final))) < 1e-5
