"""DEM resolution sweeps: the same scene at several time steps, loading rates or sizes.

A quasi-static DEM result should not depend on the time-step safety factor, the inertial number or
(beyond sampling noise) the particle count; each costs CPU time. :func:`resolution_sweep` runs the
scene once per setting and returns, for each, the wall time of the loading, the steps, and Z, a_c,
eta and the volumetric strain at a check strain, so that a work-precision chart can be drawn
against the finest setting and the cheapest setting meeting a tolerance picked (``granfab chart
dem-resolution``). Settings are dotted scene keys (``engine.dt_safety``,
``loading.inertial_number``, ``particles.n``...); each variant scene is re-parsed from modified
TOML text, so its run description stays exact. Settings that leave the particles and the
preparation alone reuse one prepared packing (tangential history included), so only the loading
differs between them.

Cost estimate (docs/dem.md §1, "Integration"): steps to reach a strain eps ≈ eps sqrt(kappa) /
(alpha' I) with alpha' = safety sqrt(pi/4) for disks: halving the safety or the inertial number
doubles the cost.
"""

from __future__ import annotations

import math
import time
import tomllib
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from granfab_dem.errors import InputError
from granfab_dem.scene import Scene, parse_scene
from granfab_dem.textfiles import dumps_toml

PREPARATION_TABLES = ("particles", "prepare", "packing", "contact")


def scene_with(scene: Scene, settings: Mapping[str, Any]) -> Scene:
    """A copy of ``scene`` with dotted keys (``table.key``) replaced, re-validated."""
    data = tomllib.loads(scene.text)
    for dotted, value in settings.items():
        table, _, key = dotted.partition(".")
        if not key:
            raise InputError("a setting is a dotted scene key", key=dotted, value=value,
                             allowed="table.key, e.g. engine.dt_safety")
        data.setdefault(table, {})[key] = value
    header = f"# {scene.name} with " + ", ".join(f"{k} = {v!r}" for k, v in settings.items())
    text = header + "\n" + dumps_toml(data, "a scene", finite=False)
    return parse_scene(text, source=f"{scene.source} (variant)", seed=scene.seed)


class SeriesCollector:
    """The part of the run-file writer interface a sweep needs: keeps the series in memory."""

    def __init__(self) -> None:
        self.rows: list[dict[str, Any]] = []

    def set_units(self, **units: str) -> None:
        pass

    def set_hist_edges(self, **edges: np.ndarray) -> None:
        pass

    def append(self, series: Mapping[str, Any], hist: Mapping[str, Any] | None = None) -> int:
        self.rows.append(dict(series))
        return len(self.rows) - 1

    def write_snapshot(self, *args: Any, **kwargs: Any) -> None:
        pass

    def write_checkpoint(self, *args: Any, **kwargs: Any) -> None:
        pass

    def series(self, name: str) -> np.ndarray:
        return np.asarray([row[name] for row in self.rows])


def _at(eps: np.ndarray, y: np.ndarray, x: float) -> float:
    return float(np.interp(x, eps, y)) if eps[0] <= x <= eps[-1] else math.nan


def resolution_sweep(
    scene: Scene,
    settings: Sequence[Mapping[str, Any]],
    check_strain: float = 1e-3,
    progress=None,
    packing=None,
) -> list[dict[str, Any]]:
    """Run ``scene`` once per setting; one result row per setting, in the given order.

    ``packing`` (a :class:`~granfab_dem.packings.Packing` of ``scene``, prepared) is the one
    the settings that leave the preparation alone start from; by default it is prepared here.
    """
    from granfab_dem.runner import initial_simulation, loading_programs, run_programs
    from granfab_dem.simulation import Simulation

    if not settings:
        raise InputError("no settings to sweep", key="settings", value=[],
                         allowed="one or more mappings of dotted scene keys")
    if not (0.0 < check_strain <= scene.loading.axial_strain):
        raise InputError("the check strain must lie on the loading path", key="check_strain",
                         value=check_strain, allowed=f"(0, {scene.loading.axial_strain:g}]")
    shared = packing
    rows = []
    for k, setting in enumerate(settings):
        variant = scene_with(scene, setting)
        reuses = not any(key.split(".")[0] in PREPARATION_TABLES for key in setting)
        if reuses:
            if shared is None:
                shared = initial_simulation(scene)[0].packing()
            sim = Simulation.from_packing(variant, shared, mu=variant.contact.mu,
                                          rng=np.random.Generator(np.random.PCG64(scene.seed)))
        else:
            sim = initial_simulation(variant)[0]
        sink = SeriesCollector()
        t0 = time.perf_counter()
        steps0 = sim.step_count
        run_programs(sim, variant, loading_programs(variant), writer=sink)
        seconds = time.perf_counter() - t0
        eps = sink.series("strain")[:, 0]
        eps = eps - eps[0]
        stress = sink.series("stress")
        p = 0.5 * (stress[:, 0] + stress[:, 1])
        q = np.hypot(0.5 * (stress[:, 0] - stress[:, 1]), stress[:, 2])
        Z, a_c = sink.series("Z"), sink.series("a_c")
        strain = sink.series("strain")
        eps_v = (strain[:, 0] + strain[:, 1]) - (strain[0, 0] + strain[0, 1])
        rows.append({
            "setting": dict(setting), "n": int(sim.n), "dt": float(sim.dt),
            "steps": int(sim.step_count - steps0), "seconds": seconds,
            "particle_steps": int(sim.n * (sim.step_count - steps0)),
            "Z0": float(Z[0]), "a_c0": float(a_c[0]), "shared_packing": reuses,
            "Z": _at(eps, Z, check_strain), "a_c": _at(eps, a_c, check_strain),
            "eta": _at(eps, q / p, check_strain), "eps_v": _at(eps, eps_v, check_strain),
            "check_strain": check_strain,
        })
        if progress is not None:
            progress(k + 1, len(settings), "resolution sweep")
    return rows
