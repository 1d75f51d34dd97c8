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
