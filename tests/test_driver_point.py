"""The one-step API and failure cases: init/step give the same states as a whole-path drive,
a written case reproduces its failure, and a full output buffer is regrown."""

import numpy as np
import pytest
from _driver_laws import ToyLaw

from granfab.driver import DriveStatus, drive, paths
from granfab.driver.cases import read_case
from granfab.driver.point import init, step, tangent
from granfab.driver.replay import replay_case
from granfab.errors import InputError, UnstableError

LAW = ToyLaw()
INITIAL = {"stress": [1.0e5, 1.0e5, 0.0], "Z": 4.0, "a_c": 0.0, "x": 0.5}


def test_stepping_one_increment_at_a_time_equals_the_whole_path():
    whole = drive(LAW, paths.drained_biaxial(2e-3, 10), "rk4", initial=INITIAL)
    s = init(LAW, initial=INITIAL, integrator="rk4")
    for k in range(10):
        s = step(s, {"xx": ("strain", 2e-4), "yy": ("stress", 0.0), "xy": ("strain", 0.0)})
        np.testing.assert_allclose(s.y, whole.y[k + 1], rtol=1e-13, atol=1e-18)
    assert s.previous is not None and s.n_rhs > 0
    E = np.eye(3)
    S = np.zeros((3, 3))
    s2 = step(s, (E, S, np.array([1e-5, 0.0, 0.0])))
    assert s2.strain[0] == pytest.approx(s.strain[0] + 1e-5, rel=1e-12)
    with pytest.raises(InputError, match="control.zz"):
        step(s, {"zz": ("strain", 1.0), "yy": ("stress", 0.0), "xy": ("strain", 0.0)})


def test_algorithmic_tangent_of_the_frozen_law_is_its_stiffness():
    s = init("frozen", params={"K": 1e6, "G": 4e5}, initial={"stress": [1e5, 1e5, 0]})
    C = tangent(s, np.array([1e-4, -2e-5, 1e-5]))
    D = np.array([[1.4e6, 6e5, 0], [6e5, 1.4e6, 0], [0, 0, 8e5]])
    np.testing.assert_allclose(C, D, rtol=1e-6, atol=1e-3)


def test_a_failed_step_is_written_as_a_case_that_reproduces_it(tmp_path):
    case = tmp_path / "fail.case.json"
    params = {"alpha": 5000.0}
    with pytest.raises(UnstableError) as info:
        drive(LAW, paths.drained_biaxial(1e-2, 10), "forward_euler", params=params,
              initial=INITIAL, max_cutbacks=0, case_file=str(case))
    original = info.value.result
    data = read_case(case)
    assert data["step"] == original.failed_step and data["law"] == "toy"
    assert data["state"] == original.failed_state.tolist()
    again = replay_case(case)
    assert again.status is DriveStatus.OUT_OF_BOUNDS
    assert again.message.split(": ", 1)[1] == original.message.split(": ", 1)[1]
    assert np.array_equal(again.failed_state, original.failed_state)
    # the same step passes with backward Euler: the case is a ready-made regression test
    assert replay_case(case, integrator="backward_euler").success


def test_a_full_output_buffer_is_regrown_with_the_same_rows():
    """The path loop reports BUFFER_FULL when its rows run out (the row writer it shares with
    the dense-output segment); the driver then reruns with twice the rows, so a buffer that
    starts far too small ends with the rows a large enough one gives."""
    from granfab.driver.integrators import get_integrator
    from granfab.driver.run import _drive_single, _resolve

    card = _resolve(LAW, None, INITIAL)
    path = paths.drained_biaxial(5e-3, 40)
    big = drive(card, path, "rk4")
    small = _drive_single(card, path, get_integrator("rk4"), None, True, rows=3)
    assert big.success and small.success and len(big.y) == 41
    assert np.array_equal(small.y, big.y) and np.array_equal(small.n_rhs, big.n_rhs)
