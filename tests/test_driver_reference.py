"""The scipy reference integrator: the compiled schemes' stop rule, recovery from trial states
the law refuses, and a failure that leaves a drive file and a replayable case file."""

import json

import numpy as np
import pytest
from _driver_laws import ToyLaw
from granfab_dem.loadpath import loads_path

from granfab.driver import DriveStatus, drive, paths
from granfab.driver.cases import read_case
from granfab.driver.replay import replay_case
from granfab.io import read_drive, write_drive

LAW = ToyLaw()
INITIAL = {"stress": [1.0e5, 1.0e5, 0.0], "Z": 4.0, "a_c": 0.0, "x": 0.5}

# p ramped from 1e5 Pa to -1e5 Pa under stress control: the toy law refuses p <= 0
UNLOAD = """
[[segment]]
name = "unload"
xx = { stress = -1.0e5 }
yy = { stress = -1.0e5 }
xy = "hold"
steps = 10
"""


def test_reference_stops_on_a_law_output_where_rk4_does():
    path = paths.drained_biaxial(1e-2, 10, stop={"Z_weighted_above": 4.05})
    rk4 = drive(LAW, path, "rk4", initial=INITIAL, steps=400)
    ref = drive(LAW, path, "reference", initial=INITIAL)
    zw = ref.y[:, 6] * (1.0 + ref.y[:, 7])
    assert len(ref.y) > 2 and zw[-1] == pytest.approx(4.05, rel=1e-9)
    assert ref.y[-1, 0] == pytest.approx(rk4.y[-1, 0], rel=1e-6)


def test_reference_recovers_from_trial_states_the_law_refuses():
    # linear elasticity and no evolution: the rate is constant, scipy's steps grow tenfold and
    # its trials pass p = 0 (at eps = -5e-3), where the toy law refuses; they are rejected and
    # the drive stops at p = 1e3 Pa, in step 49 of 100
    lp = loads_path("""
        [[segment]]
        name = "extend"
        xx = { strain_increment = -1.0e-2 }
        yy = { strain_increment = -1.0e-2 }
        xy = "fix"
        steps = 100
        stop = { p_below = 1.0e3 }
    """)
    params = {"n": 0.0, "alpha": 0.0, "beta": 0.0, "k": 0.0}
    ref = drive(LAW, lp, "reference", params=params, initial=INITIAL)
    assert ref.success
    p = 0.5 * (ref.y[:, 3] + ref.y[:, 4])
    assert p[-1] == pytest.approx(1.0e3, rel=1e-9) and np.all(p[:-1] > 1.0e3)
    assert len(ref.y) == 51 and ref.y[-1, 0] == pytest.approx(-4.95e-3, rel=1e-6)


def test_a_failed_reference_drive_writes_its_drive_file_and_case_file(tmp_path):
    case = tmp_path / "d.h5.case.json"
    res = drive(LAW, loads_path(UNLOAD), "reference", initial=INITIAL, check=False,
                case_file=str(case))
    assert not res.success and res.status is not DriveStatus.SUCCESS
    assert "scipy Radau" in res.message and "last refusal" in res.message
    p = 0.5 * (res.y[:, 3] + res.y[:, 4])
    assert np.all(p > 0.0) and len(res.y) == res.failed_step + 1
    data = read_case(case)
    assert data["state"] == res.failed_state.tolist() and data["control"]["mode"] >= 0
    np.testing.assert_array_equal(np.array(data["control"]["S"]), np.eye(3))
    write_drive(tmp_path / "d.h5", res, card_text="", path_text=UNLOAD)
    d = read_drive(tmp_path / "d.h5")
    assert int(d.attrs["status"]) != 0 and len(d.y) == len(res.y)
    again = replay_case(case, integrator="reference")
    np.testing.assert_array_equal(again.y[0], res.failed_state)
    assert json.loads(case.read_text())["integrator"]["name"] == "reference"


def test_a_non_finite_jacobian_in_radau_is_a_numerical_failure_not_a_crash():
    """scipy's Radau raises ValueError on a non-finite Jacobian (dem_like_2nd on the drained
    path at 7 steps a segment): the drive reports a failed step, with the method named."""
    from pathlib import Path

    root = Path(__file__).resolve().parents[1]
    res = drive(str(root / "models" / "cards" / "dem_like_2nd.toml"),
                str(root / "models" / "paths" / "drained_biaxial.toml"),
                integrator="reference", steps=7, check=False)
    assert not res.success and res.status is DriveStatus.NON_FINITE
    assert "scipy Radau" in res.message and "non-finite" in res.message
