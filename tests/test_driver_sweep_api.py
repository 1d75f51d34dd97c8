"""The sweep API as ``solve_ivp`` has it: per-point statuses, failed points NaN from their
failure on (never their last good state), ``check=True`` to raise; law options by name;
``DriveResult.write``."""

import numpy as np
import pytest
from _driver_laws import ToyLaw

from granfab.driver import DriveStatus, drive, paths
from granfab.errors import InputError, UnstableError
from granfab.io import read_drive

LAW = ToyLaw()
INITIAL = {"stress": [1.0e5, 1.0e5, 0.0], "Z": 4.0, "a_c": 0.0, "x": 0.5}
# alpha = 5000 makes Z' = -alpha Z deq overshoot below zero in one forward Euler step
SWEEP = {"alpha": np.array([10.0, 5000.0, 20.0])}
PATH = paths.drained_biaxial(1e-2, 10)


@pytest.mark.parametrize("record", ["all", "final"])
def test_a_sweep_returns_statuses_and_nan_after_a_failure(record):
    res = drive(LAW, PATH, "forward_euler", points=SWEEP, initial=INITIAL, max_cutbacks=0,
                record=record)
    assert res.statuses == [DriveStatus.SUCCESS, DriveStatus.OUT_OF_BOUNDS,
                            DriveStatus.SUCCESS]
    np.testing.assert_array_equal(res.failed, [False, True, False])
    assert not res.success and "1 of 3 points failed" in res.message
    assert np.all(np.isnan(res.final[1])) and np.all(np.isfinite(res.final[[0, 2]]))
    assert np.all(np.isfinite(res.y[1, 0]))  # the start is a state
    if record == "all":
        rows = res.extra["n_rows"]
        assert rows[1] < rows[0] == rows[2] == 11
        assert np.all(np.isfinite(res.y[1, :rows[1]])) and np.all(np.isnan(res.y[1, rows[1]:]))
    s = res.series()
    assert np.isnan(s["Z"][1, -1]) and np.isfinite(s["Z"][0, -1])


def test_check_true_raises_for_a_sweep_with_a_failed_point():
    with pytest.raises(UnstableError, match="1 of 3 points failed") as info:
        drive(LAW, PATH, "forward_euler", points=SWEEP, initial=INITIAL, max_cutbacks=0,
              check=True)
    assert list(info.value.result.failed) == [False, True, False]


def test_a_single_point_still_raises_by_default():
    with pytest.raises(UnstableError):
        drive(LAW, PATH, "forward_euler", params={"alpha": 5000.0}, initial=INITIAL,
              max_cutbacks=0)


def test_law_options_reach_the_named_law():
    from granfab.driver.run import _resolve

    initial = {"stress": [1.0e5, 1.0e5, 0.0], "Z": 4.0}
    card = _resolve("loss_gain_2nd", {}, initial, {"pdf": "exponential"})
    assert card.law.options["pdf"] == "exponential"
    other = _resolve("loss_gain_2nd", {}, initial, {"pdf": "linear"})
    assert other.law.options["pdf"] == "linear"
    with pytest.raises(InputError, match="law_options"):
        drive("models/cards/dem_like_2nd.toml", PATH, law_options={"pdf": "linear"})
    with pytest.raises(InputError, match="pdf"):
        _resolve("loss_gain_2nd", {}, initial, {"pdf": "nope"})


def test_a_result_writes_itself_as_a_drive_file(tmp_path):
    res = drive(LAW, PATH, "rk4", points=SWEEP, initial=INITIAL, record="all")
    out = res.write(tmp_path / "sweep.h5", path_text="drained")
    d = read_drive(out)
    assert d.law == "toy" and int(d.attrs["n_points"]) == 3 and d.attrs["path"] == "drained"
    np.testing.assert_array_equal(d.y, res.y)
