"""Mixed control: imposed stress rows are held to round-off, loss of controllability past a
peak is reported as UnstableError with the step and the state."""

import numpy as np
import pytest
from _driver_laws import ToyLaw
from granfab_dem.loadpath import loads_path

from granfab.driver import DriveStatus, drive, paths
from granfab.errors import UnstableError

LAW = ToyLaw()
INITIAL = {"stress": [1.2e5, 1.0e5, 0.0], "Z": 4.0, "a_c": 0.0, "x": 0.5}


@pytest.mark.parametrize("method", ["forward_euler", "rk4", "adaptive", "backward_euler"])
def test_lateral_stress_is_held_along_a_drained_biaxial_path(method):
    r = drive(LAW, paths.drained_biaxial(5e-3, 50), method, initial=INITIAL)
    assert np.max(np.abs(r.y[:, 4] / 1.0e5 - 1.0)) < 1e-10
    assert np.max(np.abs(r.y[:, 5])) < 1e-10 * 1.0e5
    assert r.y[-1, 3] > 1.2e5 * 1.05  # the axial stress did grow (nonlinear law)


def test_constant_p_rows_are_held():
    r = drive(LAW, paths.constant_p_biaxial(4e-3, 40), "rk4", initial=INITIAL)
    p = 0.5 * (r.y[:, 3] + r.y[:, 4])
    assert np.max(np.abs(p / p[0] - 1.0)) < 1e-10
    assert abs(r.y[-1, 0] - r.y[-1, 1] - 4e-3) < 1e-15


def test_stress_control_past_the_peak_raises_with_the_step():
    # stiffness ~ (1 - eps_xx/eps_peak): the axial stress peaks at eps_xx = eps_peak
    path = loads_path("""
        [[segment]]
        name = "push"
        xx = { stress = 1.6e5 }
        yy = "hold"
        xy = "hold"
        steps = 100
    """)
    params = {"eps_peak": 2e-3, "alpha": 0.0, "beta": 0.0, "k": 0.0}
    with pytest.raises(UnstableError, match="controllability") as info:
        drive(LAW, path, "rk4", params=params, initial=INITIAL)
    err = info.value
    res = err.result
    assert res.status is DriveStatus.UNCONTROLLABLE
    assert err.step == res.failed_step and 0 < err.step < 100
    assert "step" in str(err) and "push" in str(err)
    # it stopped close to the peak, with the stress below the unreachable target
    assert 0.8 * 2e-3 < res.failed_state[0] < 2e-3
    assert res.y[-1, 3] < 1.6e5
    # under pure strain control (no stress row to lose) the point goes through the peak
    strain_path = paths.isochoric_biaxial(6e-3, 60)
    ok = drive(LAW, strain_path, "rk4", params=params, initial=INITIAL)
    assert ok.success and np.argmax(ok.y[:, 3]) < len(ok.y) - 1


def test_stop_event_on_a_law_output_is_located_inside_the_step():
    path = paths.drained_biaxial(1e-2, 10, stop={"Z_weighted_above": 4.05})
    r = drive(LAW, path, "rk4", initial=INITIAL)
    zw = r.y[:, 6] * (1.0 + r.y[:, 7])
    assert zw[-1] == pytest.approx(4.05, rel=1e-11) and zw[-2] < 4.05
    assert len(r.y) < 11
