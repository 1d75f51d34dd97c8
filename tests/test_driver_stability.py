"""Where methods fail: overshoot is an UnstableError (never a silent NaN), implicit and adaptive
schemes pass the same path, stiffness is detected with advice, and an adaptive scheme whose
substeps shrink towards dt_min stops at its substep budget instead of crawling on."""

import numpy as np
import pytest
from _driver_laws import ToyLaw

from granfab.driver import DriveStatus, drive, paths
from granfab.errors import UnstableError

LAW = ToyLaw()
INITIAL = {"stress": [1.0e5, 1.0e5, 0.0], "Z": 4.0, "a_c": 0.0, "x": 0.5}
# alpha * (strain step) ~ 3: a forward Euler loss step removes 300 % of the contacts
OVERSHOOT = {"alpha": 5000.0, "beta": 60.0, "k": 100.0}
PATH = paths.drained_biaxial(1e-2, 10)


def test_forward_euler_overshoot_is_an_unstable_error_naming_Z():
    with pytest.raises(UnstableError, match=r"Z = -") as info:
        drive(LAW, PATH, "forward_euler", params=OVERSHOOT, initial=INITIAL, max_cutbacks=0)
    res = info.value.result
    assert res.status is DriveStatus.OUT_OF_BOUNDS
    assert info.value.step == 0 and np.all(np.isfinite(res.y))
    assert res.failed_state[6] == 4.0


@pytest.mark.parametrize("method", ["backward_euler", "adaptive"])
def test_implicit_and_adaptive_pass_the_same_path(method):
    r = drive(LAW, PATH, method, params=OVERSHOOT, initial=INITIAL, max_cutbacks=0)
    assert r.success and np.all(r.y[:, 6] > 0.0)
    exact_trend = np.diff(r.y[:, 6])
    assert np.all(exact_trend < 0.0)


def test_cutbacks_rescue_forward_euler_and_grow_back():
    r = drive(LAW, PATH, "forward_euler", params=OVERSHOOT, initial=INITIAL)
    assert r.success and r.counters["n_cutbacks"] > 0
    assert np.all(r.y[:, 6] >= 0.0)
    assert r.counters["n_substeps"] < 10 * 2 ** 4


@pytest.mark.parametrize("method", ["forward_euler", "rk4"])
def test_stiffness_is_detected_and_a_method_suggested(method):
    # dx/ds = -k (x - a_c) deq with k deq h ~ 2.5 (FE) / 3.2 (RK4): beyond the stability bound
    k = 16000.0 if method == "forward_euler" else 20500.0
    params = {"alpha": 1.0, "beta": 1.0, "k": k}
    with pytest.warns(RuntimeWarning, match="stiff.*backward_euler"):
        r = drive(LAW, paths.drained_biaxial(1e-2, 40), method, params=params,
                  initial=INITIAL)
    assert r.stiff and r.counters["max_stiff_run"] >= 15
    mild = drive(LAW, paths.drained_biaxial(1e-2, 40), method,
                 params={"alpha": 1.0, "beta": 1.0, "k": 100.0}, initial=INITIAL)
    assert not mild.stiff and mild.counters["n_stiff_steps"] == 0


def test_adaptive_tiny_substep_budget_stops_loudly():
    """Substeps shorter than 1000 dt_min count against max_tiny_substeps; with dt_min = 1e-3
    every substep short of a whole path step is tiny, so the stiff path spends a budget of 2 at
    once (with the defaults the same path is followed to its end:
    test_implicit_and_adaptive_pass_the_same_path)."""
    r = drive(LAW, PATH, "adaptive", params=OVERSHOOT, initial=INITIAL, check=False,
              dt_min=1e-3, max_tiny_substeps=2)
    assert r.status is DriveStatus.STEP_LIMIT
    assert "max_tiny_substeps = 2" in r.message and r.counters["n_substeps"] <= 2
    with pytest.raises(Exception, match="max_tiny_substeps"):
        drive(LAW, PATH, "adaptive", params=OVERSHOOT, initial=INITIAL, max_tiny_substeps=0)

