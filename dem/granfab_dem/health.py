"""Numerical health of a long DEM run, checked at every output point.

The step kernel already stops on a NaN force or an excessive overlap (``UnstableError`` from
:class:`granfab_dem.simulation.Simulation`). This module watches the slower failure modes that
only show in the output series, so a run never ends with silently wrong numbers:

* **non-finite outputs** -- any NaN or infinity in a series value the engine records (stress,
  strain, energies, Z, ...) stops the run: :class:`UnstableError` naming the quantity, the output
  index and the step. Series that may legitimately be NaN (an undefined direction such as
  ``theta_c`` of an isotropic fabric, a fit without data) are listed in ``may_be_nan``.
* **energy-balance drift** -- the residual ``energy_residual = (E_el + E_kin) - (E_el + E_kin)_0 -
  W + D_f + D_d`` should stay at round-off and time-discretisation level. A
  :class:`HealthWarning` is issued (once, then again each time the drift doubles) when
  ``|residual| > energy_tolerance * scale`` with ``scale = max(|W|, E_el + E_kin, D_f + D_d)``.
  Not checked when the run's kinematics cannot close it (``energy_balance = False``: contacts
  that do not see the affine motion, ``contact.relative_velocity = "peculiar"``).
* **servo not converging** -- ``servo_error`` (relative error of the stress-controlled
  components) above ``servo_tolerance`` for ``servo_patience`` consecutive output points gives a
  :class:`HealthWarning` naming the step; the data are still written, but a "drained" test whose
  lateral stress is off by more than the tolerance is not what the scene asked for.

Usage (inside the run loop, on each series row before it is written)::

    monitor = HealthMonitor()
    monitor.check(series, output_index=k)   # raises UnstableError / warns HealthWarning

:attr:`HealthMonitor.messages` keeps every warning text (for the run file's ``message``).
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from granfab_dem.errors import UnstableError

ENERGY_KEYS = ("energy_elastic", "energy_kinetic", "work_boundary", "dissipated_friction",
               "dissipated_damping")  # fmt: skip


class HealthWarning(RuntimeWarning):
    """A run goes on but one of its numerical health checks failed (message names the step)."""


@dataclass(frozen=True)
class HealthLimits:
    """Thresholds of :class:`HealthMonitor` (dimensionless).

    Attributes:
        energy_tolerance: allowed |energy residual| relative to the energy scale of the run.
        energy_floor: absolute floor of the energy scale [J/m], so a run at rest does not warn
            on round-off.
        servo_tolerance: allowed relative error of stress-controlled components.
        servo_patience: consecutive output points over ``servo_tolerance`` before warning.
        may_be_nan: series names allowed to be NaN (undefined directions, empty fits).
        energy_balance: check the energy balance (False when the contact kinematics leaves
            part of the boundary power out of the accounting, docs/dem.md §1).
    """

    energy_tolerance: float = 0.02
    energy_floor: float = 1e-300
    servo_tolerance: float = 0.02
    servo_patience: int = 3
    may_be_nan: frozenset[str] = field(default_factory=lambda: frozenset({
        "theta_c", "theta_n", "theta_t", "force_p0", "force_p0_lo", "force_p0_hi",
        "gap_rho0", "gap_rho0_lo", "gap_rho0_hi", "a_n", "a_t", "omega_n", "f0",
    }))  # fmt: skip
    energy_balance: bool = True


class HealthMonitor:
    """Checks each output row (module docstring); keeps its own small state between rows."""

    def __init__(self, limits: HealthLimits | None = None) -> None:
        self.limits = limits or HealthLimits()
        self.messages: list[str] = []
        self._energy_warned_at = 0.0
        self._servo_bad = 0
        self._servo_warned = False

    def _warn(self, text: str) -> None:
        self.messages.append(text)
        warnings.warn(text, HealthWarning, stacklevel=4)  # the caller of check()

    def check(self, series: Mapping[str, Any], output_index: int | None = None) -> None:
        """Check one output row. Raises UnstableError on non-finite values; may warn."""
        step = series.get("step")
        step = int(step) if step is not None else None
        where = f"output {output_index}" if output_index is not None else "an output point"
        lim = self.limits
        for name, value in series.items():
            arr = np.asarray(value)
            if arr.dtype.kind != "f" or name in lim.may_be_nan:
                continue
            if not np.all(np.isfinite(arr)):
                raise UnstableError(
                    f"non-finite {name} at {where}: the run blew up (time step too large for "
                    "the stiffness, or a servo instability)",
                    step=step, method="DEM output check", quantity=name,
                    value=float(arr.flat[int(np.argmin(np.isfinite(arr).ravel()))]),
                )  # fmt: skip
        self._check_energy(series, step, where)
        self._check_servo(series, step, where)

    def _check_energy(self, series: Mapping[str, Any], step: int | None, where: str) -> None:
        if not self.limits.energy_balance or "energy_residual" not in series or not all(
                k in series for k in ENERGY_KEYS):
            return
        e = {k: float(series[k]) for k in ENERGY_KEYS}
        scale = max(
            abs(e["work_boundary"]),
            e["energy_elastic"] + e["energy_kinetic"],
            e["dissipated_friction"] + e["dissipated_damping"],
            self.limits.energy_floor,
        )
        drift = abs(float(series["energy_residual"])) / scale
        if drift > self.limits.energy_tolerance and drift > 2.0 * self._energy_warned_at:
            self._energy_warned_at = drift
            self._warn(
                f"energy balance drifts at step {step} ({where}): |residual| = {drift:.3g} of the "
                f"energy scale {scale:.4g} J/m (tolerance {self.limits.energy_tolerance:g}); "
                "reduce engine.dt_safety or the loading rate"
            )

    def _check_servo(self, series: Mapping[str, Any], step: int | None, where: str) -> None:
        if "servo_error" not in series:
            return
        err = float(series["servo_error"])
        if not math.isfinite(err) or err > self.limits.servo_tolerance:
            self._servo_bad += 1
        else:
            self._servo_bad = 0
            self._servo_warned = False
        if self._servo_bad >= self.limits.servo_patience and not self._servo_warned:
            self._servo_warned = True
            self._warn(
                f"stress servo not converging at step {step} ({where}): relative stress error "
                f"{err:.3g} > {self.limits.servo_tolerance:g} for {self._servo_bad} output "
                "points; raise engine.servo_gain / servo_integral or lower the loading rate"
            )
