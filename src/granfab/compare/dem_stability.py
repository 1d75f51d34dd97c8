"""The engine's stability map: time-step safety x contact damping, where the energy stays
bounded and the loading stays quasi-static.

For each pair the scene's loading is run from one shared prepared packing (so only the two
settings differ) and sorted into one outcome:

* ``bounded``: the run ended, the energy balance closed (the largest |residual| of
  ``(E_el + E_kin) - (E_el + E_kin)_0 - W + D_f + D_d`` at an output point, over the run's energy
  scale ``max(|W|, E_el + E_kin, D_f + D_d)``, within ``energy_tolerance``) and the
  kinetic/elastic energy ratio, averaged over the loading's output points, stayed within
  ``kinetic_ratio`` (the average, since single rearrangements make bursts at any setting);
* ``energy drift``: the energy balance did not close;
* ``not quasi-static``: the kinetic energy grew beyond ``kinetic_ratio`` of the elastic one;
* ``unstable``: the engine stopped the run (a non-finite force or an overlap beyond its limit,
  an :class:`~granfab.errors.UnstableError`), with its message as the reason.

Defaults: the engine's own health tolerance for the energy balance (0.02,
:class:`granfab_dem.health.HealthLimits`) and a kinetic ratio of 1e-3.
"""

from __future__ import annotations

import math
import time
import warnings
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from granfab.errors import InputError, UnstableError

OUTCOMES = ("bounded", "energy drift", "not quasi-static", "unstable")
DEFAULT_SAFETIES = (0.05, 0.15, 0.4, 0.7, 1.0)
DEFAULT_DAMPINGS = (0.0, 0.05, 0.2, 0.5)
KINETIC_RATIO = 1e-3


def check_grid(values: Sequence[float], key: str, upper: float, closed: bool,
               zero: bool = True) -> list[float]:
    """``values`` sorted, or an InputError naming the first one outside [0, upper] (or
    [0, upper) if not ``closed``; 0 itself refused unless ``zero``)."""
    out = []
    for v in values:
        ok = isinstance(v, int | float) and not isinstance(v, bool) and math.isfinite(v)
        if (not ok or v < 0.0 or v > upper or (v == upper and not closed)
                or (v == 0.0 and not zero)):
            bound = f"<= {upper:g}" if closed else f"< {upper:g}"
            low = ">= 0" if zero else "> 0"
            raise InputError("out of range", key=key, value=v, allowed=f"numbers {low} and {bound}")
        out.append(float(v))
    if not out:
        raise InputError("name at least one value", key=key, value=list(values),
                         allowed="comma-separated numbers")
    return sorted(set(out))


def _judge(rows: list[dict[str, Any]], energy_tolerance: float,
           kinetic_ratio: float) -> tuple[str, str, float, float, float]:
    """(outcome, reason, energy drift, mean and largest kinetic ratio) from a run's series
    rows (the first row, the prepared state, left out)."""
    drift, ratios = 0.0, []
    for row in rows[1:]:
        scale = max(abs(row["work_boundary"]), row["energy_elastic"] + row["energy_kinetic"],
                    row["dissipated_friction"] + row["dissipated_damping"], 1e-300)
        drift = max(drift, abs(row["energy_residual"]) / scale)
        ratios.append(row["energy_kinetic"] / max(row["energy_elastic"], 1e-300))
    mean, top = (float(np.mean(ratios)), float(np.max(ratios))) if ratios else (0.0, 0.0)
    if drift > energy_tolerance:
        return ("energy drift", f"energy residual {drift:.3g} of the energy scale (tolerance "
                f"{energy_tolerance:g})", drift, mean, top)
    if mean > kinetic_ratio:
        return ("not quasi-static", f"kinetic / elastic energy {mean:.3g} on average over the "
                f"loading (limit {kinetic_ratio:g}; largest {top:.3g})", drift, mean, top)
    return "bounded", "", drift, mean, top


def dem_stability(scene: Any, safeties: Sequence[float] = DEFAULT_SAFETIES,
                  dampings: Sequence[float] = DEFAULT_DAMPINGS, energy_tolerance: float = 0.02,
                  kinetic_ratio: float = KINETIC_RATIO) -> dict[str, Any]:
    """Run the scene's loading at every ``engine.dt_safety`` x ``contact.damping_value`` (a
    fraction of critical damping) from one prepared packing; the cells and the grid."""
    from granfab_dem.health import HealthWarning
    from granfab_dem.resolution import SeriesCollector, scene_with
    from granfab_dem.runner import initial_simulation, loading_programs, run_programs
    from granfab_dem.scene import load_scene
    from granfab_dem.simulation import Simulation

    scene = load_scene(scene) if isinstance(scene, str | Path) else scene
    if scene.contact.damping != "critical_fraction":
        raise InputError("the map's damping axis is a fraction of critical damping",
                         key="contact.damping", value=scene.contact.damping,
                         allowed="critical_fraction", source=scene.source)
    grid_s = check_grid(safeties, "safety", 1.0, True, zero=False)
    grid_d = check_grid(dampings, "damping", 1.0, False)
    for key, v in (("energy_tolerance", energy_tolerance), ("kinetic_ratio", kinetic_ratio)):
        if not (isinstance(v, int | float) and math.isfinite(v) and v > 0):
            raise InputError("must be a positive number", key=key, value=v, allowed="> 0")
    shared = initial_simulation(scene)[0].packing()
    cells = []
    for s in grid_s:
        for d in grid_d:
            variant = scene_with(scene, {"engine.dt_safety": s, "contact.damping_value": d})
            sim = Simulation.from_packing(variant, shared, mu=variant.contact.mu,
                                          rng=np.random.Generator(np.random.PCG64(scene.seed)))
            sink = SeriesCollector()
            t0 = time.perf_counter()
            cell = {"safety": s, "damping": d, "dt": float(sim.dt)}
            try:
                with warnings.catch_warnings():
                    warnings.simplefilter("ignore", HealthWarning)
                    run_programs(sim, variant, loading_programs(variant), writer=sink)
            except UnstableError as exc:
                cell.update(outcome="unstable", reason=str(exc), energy_drift=None,
                            kinetic_ratio=None, kinetic_ratio_max=None)
            else:
                outcome, reason, drift, mean, top = _judge(sink.rows, energy_tolerance,
                                                           kinetic_ratio)
                cell.update(outcome=outcome, reason=reason, energy_drift=drift,
                            kinetic_ratio=mean, kinetic_ratio_max=top)
            cell.update(steps=int(sim.step_count), seconds=time.perf_counter() - t0)
            cells.append(cell)
    return {"scene": scene.name, "safeties": grid_s, "dampings": grid_d,
            "energy_tolerance": energy_tolerance, "kinetic_ratio": kinetic_ratio,
            "cells": cells}


COLOURS = {"bounded": "#4daf4a", "energy drift": "#ff7f00", "not quasi-static": "#377eb8",
           "unstable": "#e41a1c"}
LETTERS = {"bounded": "", "energy drift": "E", "not quasi-static": "Q", "unstable": "U"}


def plot_dem_stability(smap: dict[str, Any], out: str | Path,
                       title: str | None = None) -> list[Path]:
    """Safety across, damping up, cells coloured by outcome (legend under the axes)."""
    from matplotlib.colors import BoundaryNorm, ListedColormap
    from matplotlib.patches import Patch

    from granfab.compare.figstyle import pyplot, save_side_by_side

    plt = pyplot()
    S, D = smap["safeties"], smap["dampings"]
    fig, ax = plt.subplots(figsize=(1.0 * len(S) + 2.5, 0.6 * len(D) + 2.0))
    codes = np.zeros((len(D), len(S)))
    for c in smap["cells"]:
        i, j = D.index(c["damping"]), S.index(c["safety"])
        codes[i, j] = OUTCOMES.index(c["outcome"])
        ax.text(j, i, LETTERS[c["outcome"]], ha="center", va="center", fontsize=9,
                color="white", fontweight="bold")
    cmap = ListedColormap([COLOURS[o] for o in OUTCOMES])
    norm = BoundaryNorm(np.arange(len(OUTCOMES) + 1) - 0.5, cmap.N)
    ax.pcolormesh(np.arange(len(S) + 1) - 0.5, np.arange(len(D) + 1) - 0.5, codes, cmap=cmap,
                  norm=norm, edgecolors="white", linewidth=1.0)
    ax.set_xticks(range(len(S)), [f"{s:g}" for s in S])
    ax.set_yticks(range(len(D)), [f"{d:g}" for d in D])
    ax.set_xlabel("time-step safety (dt / sqrt(m_min / k_n))")
    ax.set_ylabel("contact damping (fraction of critical)")
    if title:
        ax.set_title(title, fontsize=10)
    fig.tight_layout()
    present = [o for o in OUTCOMES if any(c["outcome"] == o for c in smap["cells"])]
    fig.legend(handles=[Patch(facecolor=COLOURS[o],
                              label=f"{o} ({LETTERS[o]})" if LETTERS[o] else o)
                        for o in present],
               loc="upper center", bbox_to_anchor=(0.5, 0.0), ncol=len(present),
               frameon=False, fontsize=8)
    written = save_side_by_side(fig, out)  # PNG and PDF
    plt.close(fig)
    return written
