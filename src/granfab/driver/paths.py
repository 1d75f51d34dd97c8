"""Where a driver path comes from: files (TOML, CSV, DEM run files) and laboratory presets.

Presets build :class:`~granfab_dem.loadpath.LoadPath` objects for the usual tests, in the
conventions of docs/theory.md, "Conventions" (x axial, compression positive, tensor shear). The
p–q variables are
``p = (σxx + σyy)/2``, ``q = (σxx − σyy)/2``, ``ε_v = εxx + εyy``, ``ε_q = (εxx − εyy)/2``.
"""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path
from typing import Any

import numpy as np
from granfab_dem.loadpath import (
    Control,
    ControlKind,
    LoadPath,
    Segment,
    StopEvent,
    from_series,
    load_path,
)

from granfab.errors import InputError

_E = {"xx": (1.0, 0.0, 0.0), "yy": (0.0, 1.0, 0.0), "xy": (0.0, 0.0, 1.0),
      "ev": (1.0, 1.0, 0.0), "eq": (0.5, -0.5, 0.0)}
_S = {"xx": (1.0, 0.0, 0.0), "yy": (0.0, 1.0, 0.0), "xy": (0.0, 0.0, 1.0),
      "p": (0.5, 0.5, 0.0), "q": (0.5, -0.5, 0.0)}


def strain(var: str, increment: float | None = None, target: float | None = None) -> Control:
    """A strain row (``xx``, ``yy``, ``xy``, ``ev``, ``eq``): an increment or a target."""
    return Control(var, ControlKind.STRAIN, target=target,
                   increment=None if target is not None else float(increment or 0.0),
                   row=_E[var])


def stress(var: str, increment: float | None = None, target: float | None = None) -> Control:
    """A stress row (``xx``, ``yy``, ``xy``, ``p``, ``q``); no value: held."""
    return Control(var, ControlKind.STRESS, target=target,
                   increment=None if target is not None else float(increment or 0.0),
                   row=_S[var])


def _stops(stop: dict[str, float] | None) -> tuple[StopEvent, ...]:
    out = []
    for k, v in (stop or {}).items():
        qty, _, side = k.rpartition("_")
        if side not in ("above", "below"):
            raise InputError("unknown stop event", key=f"stop.{k}", value=v,
                             allowed="<quantity>_above or <quantity>_below")
        out.append(StopEvent(qty, 1 if side == "above" else -1, float(v)))
    return tuple(out)


def _path(name: str, *segments: Segment) -> LoadPath:
    return LoadPath(name=name, segments=tuple(segments), source=f"<preset {name}>")


def drained_biaxial(axial_strain: float = 2e-3, steps: int = 200,
                    stop: dict[str, float] | None = None) -> LoadPath:
    """σ_yy held, no shear strain, ε_xx increased (compression): the drained biaxial test, with
    the same rows as the engine's ``drained_biaxial`` control program."""
    return _path("drained biaxial", Segment(
        "shear", (strain("xx", axial_strain), stress("yy"), strain("xy")), steps=steps,
        stop=_stops(stop)))


def isochoric_biaxial(axial_strain: float = 2e-3, steps: int = 200,
                      stop: dict[str, float] | None = None) -> LoadPath:
    """ε_v = 0 (undrained in a dry granular sense): ε_q increased at constant volume."""
    return _path("isochoric biaxial", Segment(
        "shear", (strain("ev", 0.0), strain("eq", axial_strain / 2.0), strain("xy")),
        steps=steps, stop=_stops(stop)))


def constant_p_biaxial(axial_strain: float = 2e-3, steps: int = 200,
                       stop: dict[str, float] | None = None) -> LoadPath:
    """p held, ε_q increased (a p–q path)."""
    return _path("constant-p biaxial", Segment(
        "shear", (strain("eq", axial_strain / 2.0), stress("p"), strain("xy")), steps=steps,
        stop=_stops(stop)))


def isotropic(p_target: float, steps: int = 100) -> LoadPath:
    """σ_xx = σ_yy ramped to ``p_target`` (both stress controlled), σ_xy held."""
    return _path("isotropic compression", Segment(
        "compress", (stress("xx", target=p_target), stress("yy", target=p_target),
                     stress("xy")), steps=steps))


def oedometric(axial_strain: float = 1e-3, steps: int = 100) -> LoadPath:
    """ε_yy = 0 (lateral confinement), ε_xx increased, σ_xy held."""
    return _path("oedometric", Segment(
        "compress", (strain("xx", axial_strain), strain("yy"), stress("xy")), steps=steps))


def simple_shear(shear_strain: float = 1e-3, steps: int = 100) -> LoadPath:
    """ε_xy increased (tensor shear), ε_xx = 0, σ_yy held (constant normal stress)."""
    return _path("simple shear", Segment(
        "shear", (strain("xx"), stress("yy"), strain("xy", shear_strain)), steps=steps))


def cyclic_axial(amplitude: float = 1e-4, cycles: int = 3, steps: int = 50,
                 drained: bool = True) -> LoadPath:
    """ε_xx cycled 0 → +A → −A → +A ... (targets), σ_yy held (or ε_v = 0 if not drained)."""
    def seg(name: str, target: float) -> Segment:
        lateral = stress("yy") if drained else strain("ev", 0.0)
        return Segment(name, (strain("xx", target=target), lateral, strain("xy")), steps=steps)

    segs = [seg("load", amplitude)]
    for c in range(cycles):
        segs.append(seg(f"unload {c + 1}", -amplitude))
        segs.append(seg(f"reload {c + 1}", amplitude))
    return _path(f"cyclic axial strain {amplitude:g}", *segs)


PRESETS = {
    "drained_biaxial": drained_biaxial,
    "isochoric_biaxial": isochoric_biaxial,
    "constant_p_biaxial": constant_p_biaxial,
    "isotropic": isotropic,
    "oedometric": oedometric,
    "simple_shear": simple_shear,
    "cyclic_axial": cyclic_axial,
}


RUN_CONTROLS = ("run", "measured")


def path_from_run(file: str | Path, controls: dict[str, str] | str | None = None,
                  steps_per_row: int = 1, every: int = 1) -> LoadPath:
    """The measured path of a DEM run file.

    ``controls``: ``"run"``, the run's own control (the measured axial strain imposed, the
    lateral stress held at its value at the start and the shear strain as measured: what the
    DEM's servo did); ``"measured"``, every measured strain *and* stress imposed (the law's
    ``stress_given`` mode, as calibration drives it); None or a mapping, as in
    :func:`granfab_dem.loadpath.from_series` (default: the lateral stress imposed as measured,
    with its fluctuations).
    """
    from granfab_dem.runfile import open_run

    if isinstance(controls, str) and controls not in RUN_CONTROLS:
        raise InputError("unknown control of a run's path", key="control", value=controls,
                         allowed=", ".join(RUN_CONTROLS))
    with open_run(file) as run:
        eps = np.asarray(run.series("strain"), float)[::every]
        sig = np.asarray(run.series("stress"), float)[::every]
    # the driver measures strain from the start of the path
    eps = eps - eps[0]
    label = "measured"
    if controls == "run":
        sig = sig.copy()
        sig[:, 1] = sig[0, 1]
        controls, label = None, "run control"
    path = from_series(eps, sig, controls, steps_per_row, name=f"{label}: {Path(file).name}",
                       source=str(file))
    return path


def until_axial_strain(path: LoadPath, strain: float) -> LoadPath:
    """``path`` cut short where the axial strain ``strain_xx`` (from the path's start) first
    reaches ``strain``: a stop event that ends the path, added to every segment. A segment's own
    stop events then end the path too, so a path that goes on after them is refused."""
    if isinstance(strain, bool) or not (isinstance(strain, int | float) and math.isfinite(strain)
                                        and strain != 0.0):
        raise InputError("must be a finite non-zero axial strain", key="until", value=strain,
                         allowed="e.g. 2e-4 (compression positive)")
    for k, seg in enumerate(path.segments):
        if seg.stop and seg.on_stop != "end":
            raise InputError("a path that goes on after a stop event cannot be cut short",
                             key=f"segment[{k + 1}] ({seg.name}).on_stop", value=seg.on_stop,
                             allowed="paths without on_stop = 'next' stop events",
                             source=path.source)
    event = StopEvent("strain_xx", 1 if strain > 0 else -1, float(strain))
    segments = tuple(dataclasses.replace(seg, stop=(*seg.stop, event), on_stop="end")
                     for seg in path.segments)
    return dataclasses.replace(path, name=f"{path.name} (until strain_xx = {strain:g})",
                               segments=segments)


def with_strain_step(path: LoadPath, step: float) -> LoadPath:
    """``path`` with every segment that has a strain row stepped by ``step``: its ``increment``
    (the largest change of a strain row per step, so ``ceil(change / step)`` steps) replaces
    its own steps. Segments with stress rows only keep theirs; a path without any strain row is
    refused (its step is not a strain)."""
    if isinstance(step, bool) or not (isinstance(step, int | float) and math.isfinite(step)
                                      and step > 0.0):
        raise InputError("must be a positive strain step", key="step", value=step,
                         allowed="a finite number > 0, e.g. 1e-5")
    segments = []
    for seg in path.segments:
        if any(c.kind is ControlKind.STRAIN for c in seg.controls):
            seg = dataclasses.replace(seg, steps=None, increment=float(step))
        segments.append(seg)
    if all(s.increment is None for s in segments):
        raise InputError("has no strain-controlled segment, so its step cannot be a strain step",
                         key="path", value=path.name, allowed="a path with a strain row",
                         source=path.source)
    return dataclasses.replace(path, segments=tuple(segments))


def is_hdf5(p: Path) -> bool:
    """Whether ``p`` starts with the HDF5 signature (a run file is read as a path by it)."""
    try:
        with open(p, "rb") as fh:
            return fh.read(8) == b"\x89HDF\r\n\x1a\n"
    except OSError:
        return False


def is_run_file(path: str | Path) -> bool:
    """True for an existing HDF5 file (a DEM run file, when given as a load path)."""
    p = Path(path)
    return p.is_file() and is_hdf5(p)


def resolve_path(path: Any, control: str | None = None) -> LoadPath:
    """A LoadPath from an object or a file (TOML, CSV, or HDF5 run file by signature; for a run
    file ``control`` is passed to :func:`path_from_run`)."""
    if isinstance(path, LoadPath):
        return path
    if isinstance(path, str | Path):
        p = Path(path)
        if not p.exists():
            raise InputError("no such load path file", key="path", value=str(p),
                             allowed="a path TOML, a CSV table or a DEM run file")
        if is_hdf5(p):
            return path_from_run(p, controls=control)
        return load_path(p)
    raise InputError("not a load path", key="path", value=type(path).__name__,
                     allowed="a LoadPath, or a TOML / CSV / run file")
