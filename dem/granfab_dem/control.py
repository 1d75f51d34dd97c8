"""Loading programs: per Voigt component [xx, yy, xy], a strain rate or a stress target.

A :class:`ControlProgram` is one segment of loading: each component is either strain-controlled
(a compression-positive strain rate [1/s], tensor shear for xy) or stress-controlled (a
compression-positive target stress [Pa]); the segment ends when a strain component reaches a
value, after a number of steps, or never (``until`` empty, e.g. relaxation driven from Python).
A load path of :mod:`granfab_dem.loadpath` maps onto a list of programs directly
(:func:`programs_from_loadpath`); the named tests (drained and isochoric biaxial, cyclic axial,
isotropic) are just such lists.

Stress-controlled components are driven by a proportional-integral servo on the cell rate
(compiled into :func:`granfab_dem.step.advance`)::

    e = (sigma_target - sigma) / K          # stress error as an affine strain
    D = (g_p e + g_i sum(e)) / dt           # next strain rate, clipped to +-rate_max

with ``K`` the affine (Voigt) stiffness of the current contact network (:func:`affine_stiffness`),
re-estimated at each neighbour rebuild and output. In the affine limit ``g_p`` is the fraction of
the error removed per step, so ``0 < g_p < 2`` is stable and the non-affine relaxation of a real
packing only lowers the loop gain; the integral term removes the steady lag of a pure P servo
under a steady drift of the stress (drained biaxial loading), which keeps the error of the held
stress within a fraction of a percent in the quasi-static regime.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from enum import IntEnum

import numpy as np

from granfab_dem.errors import InputError

COMPONENTS = ("xx", "yy", "xy")


class Mode(IntEnum):
    """Control of one Voigt component."""

    STRAIN_RATE = 0
    STRESS = 1


@dataclass(frozen=True)
class Until:
    """End of a segment: the first of (a strain component reaching a value, a step count).

    Attributes:
        component: 0, 1, 2 (xx, yy, xy) or -1 (no strain condition).
        strain: the strain value (compression positive, measured from the start of loading).
        direction: +1 ends when strain >= value, -1 when strain <= value.
        steps: maximum number of steps of the segment (None: unlimited).
        events: load-path stop events ``(quantity, direction, value)``, checked at every output
            point (so a DEM segment ends at the first output point past the event, not exactly
            at it): ``direction`` +1 ends when the quantity is >= value, -1 when <= value.
        end_path: a stop event ends the whole path, not only the segment (``on_stop = "end"``).
    """

    component: int = -1
    strain: float = 0.0
    direction: int = 1
    steps: int | None = None
    events: tuple[tuple[str, int, float], ...] = ()
    end_path: bool = False


STOP_QUANTITIES = ("eta", "p", "q", "Z", "Z_m", "a_c", "strain_xx", "strain_yy", "strain_xy",
                   "stress_xx", "stress_yy", "stress_xy")


def stop_value(quantity: str, row) -> float:
    """The value of a stop quantity in an output row (series names of the run file)."""
    if quantity == "eta":
        return float(row["q"]) / float(row["p"]) if row["p"] else 0.0
    if quantity.startswith(("strain_", "stress_")):
        name, _, comp = quantity.partition("_")
        return float(row[name][("xx", "yy", "xy").index(comp)])
    return float(row[quantity])


def stop_reached(until: Until, row) -> bool:
    """Whether any stop event of ``until`` is reached in the output row ``row``."""
    return any((stop_value(q, row) - v) * d >= 0.0 for q, d, v in until.events)


@dataclass(frozen=True)
class ControlProgram:
    """One loading segment (see the module docstring).

    Attributes:
        mode: (3,) Mode per component [xx, yy, xy].
        value: (3,) strain rate [1/s] or target stress [Pa] per component.
        until: when the segment ends.
        name: a label for messages.
        relative: per component, the stress value is an increment on the stress measured at
            the start of the segment (load-path "hold" = increment 0).
    """

    mode: tuple[Mode, Mode, Mode]
    value: tuple[float, float, float]
    until: Until = Until()
    name: str = ""
    relative: tuple[bool, bool, bool] = (False, False, False)

    def resolved(self, stress_now) -> ControlProgram:
        """Stress targets given as increments (``relative``) made absolute from the stress now."""
        if not any(self.relative):
            return self
        value = tuple(float(stress_now[c]) + self.value[c]
                      if self.relative[c] and self.mode[c] == Mode.STRESS else self.value[c]
                      for c in range(3))
        return ControlProgram(self.mode, value, self.until, self.name)

    def arrays(self) -> tuple[np.ndarray, np.ndarray]:
        return (np.array([int(m) for m in self.mode], dtype=np.int64),
                np.array(self.value, dtype=np.float64))

    def strain_rate_scale(self) -> float:
        """Largest prescribed strain rate magnitude (0 if none)."""
        rates = [abs(v) for m, v in zip(self.mode, self.value) if m == Mode.STRAIN_RATE]
        return max(rates, default=0.0)


def isotropic_stress(pressure: float, name: str = "isotropic", steps: int | None = None):
    """Hold (or reach) an isotropic stress ``pressure`` with zero shear stress."""
    return ControlProgram((Mode.STRESS, Mode.STRESS, Mode.STRESS), (pressure, pressure, 0.0),
                          Until(steps=steps), name)


def isotropic_strain(rate: float, strain: float) -> list[ControlProgram]:
    """Isotropic compression at axial and lateral strain rate ``rate`` until eps_xx = ``strain``."""
    d = 1 if rate > 0 else -1
    return [ControlProgram((Mode.STRAIN_RATE,) * 3, (rate, rate, 0.0),
                           Until(0, strain, d), "isotropic compression")]


def drained_biaxial(rate: float, lateral_stress: float, axial_strain: float):
    """Axial (x) strain rate, lateral (y) stress held, no shear strain, until eps_xx reached."""
    d = 1 if rate > 0 else -1
    return [ControlProgram((Mode.STRAIN_RATE, Mode.STRESS, Mode.STRAIN_RATE),
                           (rate, lateral_stress, 0.0), Until(0, axial_strain, d),
                           "drained biaxial")]


def isochoric_biaxial(rate: float, axial_strain: float):
    """Axial strain rate, lateral rate -rate (constant area), until eps_xx reached."""
    d = 1 if rate > 0 else -1
    return [ControlProgram((Mode.STRAIN_RATE,) * 3, (rate, -rate, 0.0),
                           Until(0, axial_strain, d), "isochoric biaxial")]


def cyclic_axial(rate: float, amplitude: float, cycles: int, lateral_stress: float):
    """Drained cycles of axial strain between +amplitude and -amplitude, starting in compression."""
    rate = abs(rate)
    progs = []
    for c in range(cycles):
        progs += [
            ControlProgram((Mode.STRAIN_RATE, Mode.STRESS, Mode.STRAIN_RATE),
                           (rate, lateral_stress, 0.0), Until(0, amplitude, 1),
                           f"cycle {c + 1} loading"),
            ControlProgram((Mode.STRAIN_RATE, Mode.STRESS, Mode.STRAIN_RATE),
                           (-rate, lateral_stress, 0.0), Until(0, -amplitude, -1),
                           f"cycle {c + 1} unloading"),
        ]
    progs.append(ControlProgram((Mode.STRAIN_RATE, Mode.STRESS, Mode.STRAIN_RATE),
                                (rate, lateral_stress, 0.0), Until(0, 0.0, 1), "back to zero"))
    return progs


def affine_stiffness(normal: np.ndarray, branch: np.ndarray, kn: float, kt: float,
                     area: float) -> np.ndarray:
    """Affine (Voigt) stiffness dsigma_c/deps_c of the contact network, Voigt (3,) [Pa].

    Normal springs give ``(1/A) sum kn l^2 n_a^2 n_b^2`` and tangential springs
    ``(1/A) sum kt l^2 n_a^2 t_b^2``; tensor shear counts the xy pair twice.
    """
    if normal.shape[0] == 0:
        return np.zeros(3)
    l2 = np.einsum("ij,ij->i", branch, branch)
    nx, ny = normal[:, 0], normal[:, 1]
    kxx = np.sum(l2 * (kn * nx**4 + kt * nx**2 * ny**2))
    kyy = np.sum(l2 * (kn * ny**4 + kt * nx**2 * ny**2))
    kxy = np.sum(l2 * (4.0 * kn * nx**2 * ny**2 + kt * (nx**2 - ny**2) ** 2))
    return np.array([kxx, kyy, kxy]) / area


def programs_from_loadpath(path, *, default_rate: float, strain0=None, stress0=None,
                           source: str = "load path") -> list[ControlProgram]:
    """Map the segments of a :class:`granfab_dem.loadpath.LoadPath` onto control programs.

    Only per-component segments (rows xx, yy, xy) can be run by the DEM. A strain row becomes a
    strain rate ``change / T`` with ``T`` the segment duration, or ``max|change| / rate`` (the
    segment's rate or ``default_rate``); a stress row becomes a stress target (its absolute
    target, or an increment on the stress measured when the segment starts: ``relative``).
    The segment ends when its largest strain change is reached (steps are not known in
    advance). Strains are measured from the start of the path, as in the load-path format.
    """
    strain = np.zeros(3) if strain0 is None else np.asarray(strain0, dtype=float).copy()
    stress = np.zeros(3) if stress0 is None else np.asarray(stress0, dtype=float).copy()
    programs = []
    for seg in path.segments:
        if not getattr(seg, "per_component", False):
            raise InputError("segment is not per component (xx, yy, xy): not supported by the DEM",
                             key=f"segment {seg.name!r}", value="p-q or linear rows",
                             allowed="rows xx, yy, xy", source=source)
        changes = np.zeros(3)
        modes = []
        relative = []
        for c, name in enumerate(COMPONENTS):
            ctl = seg.control(name)
            ch = float(ctl.change(strain, stress))
            changes[c] = ch
            modes.append(Mode.STRAIN_RATE if ctl.kind.name == "STRAIN" else Mode.STRESS)
            relative.append(modes[-1] == Mode.STRESS and ctl.target is None)
        strain_moves = [abs(changes[c]) for c in range(3) if modes[c] == Mode.STRAIN_RATE]
        big = max(strain_moves, default=0.0)
        if seg.duration is not None:
            T = float(seg.duration)
        elif big > 0.0:
            T = big / float(seg.rate if seg.rate is not None else default_rate)
        else:
            raise InputError("segment moves no strain and has no duration: the DEM cannot time it",
                             key=f"segment {seg.name!r}", value=None,
                             allowed="a strain row with a change, or duration", source=source)
        values = []
        for c in range(3):
            if modes[c] == Mode.STRAIN_RATE:
                values.append(changes[c] / T)
            elif relative[c]:
                values.append(changes[c])
            else:
                values.append(stress[c] + changes[c])
        lead = int(np.argmax([abs(changes[c]) if modes[c] == Mode.STRAIN_RATE else -1.0
                              for c in range(3)]))
        events = []
        for ev in seg.stop:
            if ev.quantity not in STOP_QUANTITIES:
                raise InputError("this stop quantity is not measured by the DEM",
                                 key=f"segment {seg.name!r}: stop.{ev.key}", value=ev.value,
                                 allowed=", ".join(f"{q}_above/_below" for q in STOP_QUANTITIES),
                                 source=source)
            events.append((ev.quantity, int(ev.direction), float(ev.value)))
        stops = {"events": tuple(events), "end_path": seg.on_stop == "end"}
        if big > 0.0:
            end = strain[lead] + changes[lead]
            until = Until(lead, end, 1 if changes[lead] > 0 else -1, **stops)
        else:
            until = Until(steps=None, **stops)
        programs.append(ControlProgram(tuple(modes), tuple(values), until, seg.name,
                                       tuple(relative)))
        for c in range(3):
            if modes[c] == Mode.STRAIN_RATE:
                strain[c] += changes[c]
            else:
                stress[c] += changes[c]
    return programs


def check_reachable(programs: Sequence[ControlProgram], source: str) -> None:
    """A cohesionless packing cannot carry tension: stress targets must be > 0 on xx and yy.

    A shear stress target must satisfy |sigma_xy| < (sigma_xx + sigma_yy)/2 for the held normal
    stresses (a Coulomb-like bound for any friction below 1).
    """
    for k, prog in enumerate(programs):
        for c in range(2):
            if prog.relative[c]:
                continue  # checked when the segment starts (the stress is known then)
            if prog.mode[c] == Mode.STRESS and not prog.value[c] > 0.0:
                raise InputError("a stress target of a cohesionless packing must be > 0",
                                 key=f"loading segment {k} ({prog.name}) stress {COMPONENTS[c]}",
                                 value=prog.value[c], allowed="> 0 (compression positive)",
                                 source=source)
        if (prog.mode[2] == Mode.STRESS and prog.mode[0] == Mode.STRESS
                and prog.mode[1] == Mode.STRESS
                and abs(prog.value[2]) >= 0.5 * (prog.value[0] + prog.value[1])):
            raise InputError("shear stress target beyond what a frictional packing can carry",
                             key=f"loading segment {k} ({prog.name}) stress xy",
                             value=prog.value[2], allowed="|xy| < (xx + yy)/2", source=source)
