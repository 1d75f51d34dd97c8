"""Health checks of long runs: non-finite outputs stop, energy drift and a stuck servo warn,
each message naming the step."""

from __future__ import annotations

import math
import warnings

import numpy as np
import pytest
from _tiny_scene import tiny_scene
from granfab_dem.errors import UnstableError
from granfab_dem.health import HealthLimits, HealthMonitor, HealthWarning


def row(step, resid=0.0, servo=0.0, **extra):
    base = dict(step=step, time=1e-3 * step, stress=np.array([1e5, 1e5, 0.0]), Z=4.0,
                theta_c=math.nan, energy_elastic=1.0, energy_kinetic=0.01, work_boundary=2.0,
                dissipated_friction=0.5, dissipated_damping=0.49, energy_residual=resid,
                servo_error=servo)  # fmt: skip
    base.update(extra)
    return base


def test_healthy_rows_are_silent():
    mon = HealthMonitor()
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        for k in range(10):
            mon.check(row(100 * k, resid=1e-9, servo=1e-3), output_index=k)
    assert mon.messages == []


@pytest.mark.parametrize(("name", "value"), [("Z", math.nan), ("stress", [1e5, math.inf, 0.0])])
def test_non_finite_output_stops_naming_step_and_quantity(name, value):
    mon = HealthMonitor()
    mon.check(row(100), output_index=0)
    with pytest.raises(UnstableError) as info:
        mon.check(row(4200, **{name: np.asarray(value)}), output_index=1)
    assert info.value.step == 4200 and info.value.quantity == name
    assert "step 4200" in str(info.value) and "output 1" in str(info.value)


def test_energy_drift_warns_once_then_when_it_doubles():
    mon = HealthMonitor(HealthLimits(energy_tolerance=0.02))
    with pytest.warns(HealthWarning, match="energy balance drifts at step 300"):
        mon.check(row(300, resid=0.05 * 2.0), output_index=3)  # 5 % of the work scale
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        mon.check(row(400, resid=0.06 * 2.0), output_index=4)  # not twice as bad: silent
    with pytest.warns(HealthWarning, match="step 500"):
        mon.check(row(500, resid=0.2 * 2.0), output_index=5)
    assert len(mon.messages) == 2
    mon2 = HealthMonitor(HealthLimits(energy_tolerance=0.02))
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        mon2.check(row(300, resid=0.01 * 2.0))  # 1 % < 2 %: silent


def test_energy_balance_check_is_off_where_the_kinematics_cannot_close_it():
    """energy_balance = False (peculiar contact kinematics): a residual of 20 % is silent, a
    NaN still stops the run."""
    mon = HealthMonitor(HealthLimits(energy_balance=False))
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        mon.check(row(300, resid=0.2 * 2.0), output_index=3)
    assert mon.messages == []
    with pytest.raises(UnstableError):
        mon.check(row(400, resid=math.nan), output_index=4)


def test_servo_warns_after_patience_and_rearms():
    mon = HealthMonitor(HealthLimits(servo_tolerance=0.02, servo_patience=3))
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        mon.check(row(1, servo=0.5))
        mon.check(row(2, servo=0.5))
        mon.check(row(3, servo=0.001))  # recovered: the count restarts
        mon.check(row(4, servo=0.5))
        mon.check(row(5, servo=0.5))
    with pytest.warns(HealthWarning, match="servo not converging at step 6"):
        mon.check(row(6, servo=0.5))
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        mon.check(row(7, servo=0.5))  # warned already
    assert len(mon.messages) == 1


def test_run_with_a_stuck_servo_warns_naming_the_step():
    """In a real (tiny) biaxial run whose lateral-stress servo is crippled after preparation,
    the run goes on but warns, naming the step."""
    from granfab_dem.runner import initial_simulation, loading_programs, run_programs
    from granfab_dem.scene import parse_scene

    scene = parse_scene(
        tiny_scene("[loading]\naxial_strain = 0.002\n[output]\nfirst = 1e-4\nper_decade = 4\n"
                   "linear_above = 1e-3\nlinear_step = 5e-4\n")
    )
    sim, _ = initial_simulation(scene)
    sim.ctrl_gain[:] = (1e-9, 0.0)  # the servo can no longer hold the lateral stress
    with pytest.warns(HealthWarning, match=r"servo not converging at step \d+") as record:
        rec = run_programs(sim, scene, loading_programs(scene))
    assert rec.health.messages and len(record) >= 1
    assert rec.last["servo_error"] > 0.02
