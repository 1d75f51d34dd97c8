"""Work-precision sweeps: errors fall at each method's order, failures become omissions."""

import numpy as np
import pytest

from granfab.compare.work_precision import cheapest, plot_work_precision, work_precision
from granfab.driver.card import bind
from granfab.driver.paths import drained_biaxial
from granfab.laws import get_law

PARAMS = {"P0": 0.8, "omega_n": 0.9, "rho_g": 3.0, "chi_g": 1.5, "phi": 0.84, "lbar": 1.5,
          "R_mean": 0.75, "R2_mean": 0.5833, "K": 2.0e7, "G": 1.5e7}
INITIAL = {"stress": [1.0e5, 1.0e5, 0.0], "Z": 4.0, "a_c": 0.0, "theta_c": 0.0}


@pytest.fixture(scope="module")
def sweep():
    law = get_law("loss_gain_2nd", pdf="linear", closure="omega_n", stiffness="direct")
    card = bind(law, PARAMS, INITIAL)
    path = drained_biaxial(axial_strain=1e-3, steps=4)
    return work_precision(card, path, methods=("forward_euler", "heun", "rk4", "adaptive"),
                          steps=(4, 8, 16, 32), rtols=(1e-4, 1e-6), repeats=1)


def _slope(wp, method):
    pts = [p for p in wp.points if p["method"] == method]
    n = np.array([p["steps"] for p in pts], float)
    e = np.array([p["error"] for p in pts])
    return -np.polyfit(np.log(n), np.log(e), 1)[0]


def test_reference_is_far_tighter_than_the_tested_settings(sweep):
    assert sweep.reference["adaptive_difference"] < 1e-8


def test_fixed_step_errors_fall_at_the_method_order(sweep):
    assert _slope(sweep, "forward_euler") == pytest.approx(1.0, abs=0.2)
    assert _slope(sweep, "heun") == pytest.approx(2.0, abs=0.2)
    rk4 = [p["error"] for p in sweep.points if p["method"] == "rk4"]
    assert rk4[0] / rk4[1] > 8.0  # fourth order until the reference floor is hit


def test_cheapest_meets_the_tolerance_and_none_when_impossible(sweep, tmp_path):
    pick = cheapest(sweep, 1e-5)
    assert pick is not None and pick["error"] <= 1e-5
    assert cheapest(sweep, 0.0) is None
    out = plot_work_precision(sweep, tmp_path / "wp.png", title="loss_gain_2nd")
    assert out.stat().st_size > 10_000


def test_a_failing_setting_is_an_omission_not_a_crash():
    law = get_law("loss_gain_2nd", pdf="linear", closure="omega_n", stiffness="direct")
    card = bind(law, dict(PARAMS, P0=10.0, G=4.0e7), INITIAL)
    wp = work_precision(card, drained_biaxial(axial_strain=2e-3, steps=1),
                        methods=("forward_euler",), steps=(1,), repeats=1)
    assert wp.points == []
    assert wp.omissions and "forward_euler" == wp.omissions[0]["method"]
    assert wp.omissions[0]["reason"]
