"""Model-precision charts: error against the DEM versus cost, for laws and integrator settings.

Where a work-precision diagram (:mod:`.work_precision`) measures an integrator against a tight
solution of the *same* law, this measures each (card, integrator setting) against the DEM runs
themselves, so the law's own error and the integrator's add up as a user meets them. Each card is
driven along each run's control (``"run"``: axial strain imposed, lateral stress held, the stress
is the law's; or ``"measured"``: every measured strain and stress imposed, the structure laws
alone: then only ΔZ and Δa_c are judged, the rest being imposed), each drive timed (median of
``repeats`` after a warm-up that compiles), and its error measured per strain range: the largest
absolute error of ΔZ, Δa_c, eta and eps_v over the DEM's outputs up to each range's end, in units
of the validation bound (:func:`granfab.compare.bounds.validation_bound`), so 1 is the edge of what
the validation accepts. A drive that stops early has an infinite error in every range it did not
finish.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from granfab.compare.bounds import QUANTITIES, validation_bound
from granfab.errors import InputError, UnstableError

RANGES = (2.0e-4, 1.0e-3, 1.0e-2)
DEFAULT_SETTINGS = (("rk4", "steps", 1), ("rk4", "steps", 4), ("adaptive", "rtol", 1e-4))


@dataclass
class ModelPrecision:
    """Measured points (one per card, setting and run) and the ranges they are judged on."""

    ranges: tuple[float, ...] = RANGES
    points: list[dict[str, Any]] = field(default_factory=list)

    def as_dict(self) -> dict[str, Any]:
        return {"ranges": list(self.ranges), "points": self.points}


def dem_changes(run_file: str | Path) -> dict[str, np.ndarray]:
    """The DEM's axial strain ``ea`` and changes from output 0 of a run file."""
    from granfab_dem.runfile import open_run

    with open_run(run_file) as run:
        s = {k: np.asarray(run.series(k), float) for k in ("strain", "stress", "Z", "a_c")}
    return changes_from_start(s)


def changes_from_start(s: Mapping[str, np.ndarray]) -> dict[str, np.ndarray]:
    """Axial strain ``ea`` and dZ, da_c, eta = q/p, eps_v (compression positive), each measured
    from the first row, of a series with ``strain``, ``stress`` and (if it has them) ``Z``,
    ``a_c``: a DEM run's or a drive's."""
    eps = s["strain"] - s["strain"][0]
    st = s["stress"]
    p = 0.5 * (st[:, 0] + st[:, 1])
    q = np.hypot(0.5 * (st[:, 0] - st[:, 1]), st[:, 2])
    out = {"ea": eps[:, 0], "eta": q / p, "eps_v": eps[:, 0] + eps[:, 1]}
    if "Z" in s:
        out["dZ"] = s["Z"] - s["Z"][0]
    if "a_c" in s:
        out["da_c"] = s["a_c"] - s["a_c"][0]
    return out


def range_errors(dem: Mapping[str, np.ndarray], model: Mapping[str, np.ndarray],
                 ranges: Sequence[float] = RANGES,
                 quantities: Sequence[str] = QUANTITIES) -> dict[str, dict[str, float]]:
    """Per range end E (as text) and quantity: max over DEM rows with 0 < ea <= E of
    |model - DEM| / bound, the model interpolated at the DEM's strains (inf past its end)."""
    order = np.argsort(model["ea"], kind="stable")
    top = float(np.max(model["ea"])) if len(model["ea"]) else 0.0
    out = {}
    for end in ranges:
        rows = (dem["ea"] > 0) & (dem["ea"] <= end * (1 + 1e-9))
        errs = {}
        for q in quantities:
            if q not in model or q not in dem:
                continue
            if top < min(end, float(dem["ea"].max())) * (1 - 1e-6):
                errs[q] = math.inf
                continue
            m = np.interp(dem["ea"][rows], model["ea"][order], model[q][order])
            ratio = np.abs(m - dem[q][rows]) / validation_bound(q, dem[q][rows])
            errs[q] = float(np.max(ratio)) if ratio.size else math.nan
        out[f"{end:g}"] = errs
    return out


def _timed_drive(card, path, method: str, knob: str, value: float, repeats: int):
    from granfab.compare.work_precision import _timed
    from granfab.driver import drive

    return _timed(lambda: drive(card, path, integrator=method, check=False, **{knob: value}),
                  repeats)


def _truth(run_file: str | Path) -> tuple[dict[str, np.ndarray], list[Path], str]:
    """(the DEM's changes, the run files to drive, a label): a run file is its own truth; an
    ensemble file's truth is the mean of its samples over the rows every sample reached, and
    each complete sample is driven along its own control."""
    from granfab.ensemble import complete_samples, dem_band, is_ensemble_file, read_ensemble

    if is_ensemble_file(run_file):
        ens = read_ensemble(run_file)
        mean, _ = dem_band(ens)
        samples = complete_samples(run_file)
        return changes_from_start(mean), samples, f"{Path(run_file).name} (mean of {len(samples)})"
    return dem_changes(run_file), [Path(run_file)], Path(run_file).name


def _mean_model(models: Sequence[dict[str, np.ndarray]], ea: np.ndarray) -> dict:
    """The mean of the samples' model curves at the DEM's strains ``ea``, up to where every
    drive reached (a drive that stopped ends the mean there)."""
    reach = min(float(np.max(m["ea"])) for m in models)
    rows = ea <= reach * (1 + 1e-9)
    out = {"ea": ea[rows]}
    for q in QUANTITIES:
        if all(q in m for m in models):
            order = [np.argsort(m["ea"], kind="stable") for m in models]
            out[q] = np.mean([np.interp(ea[rows], m["ea"][o], m[q][o])
                              for m, o in zip(models, order, strict=True)], axis=0)
    return out


def model_precision(cards: Mapping[str, Any], runs: Sequence[str | Path],
                    settings: Sequence[tuple[str, str, float]] = DEFAULT_SETTINGS,
                    ranges: Sequence[float] = RANGES, control: str = "run",
                    repeats: int = 3, extrapolate: bool = False,
                    progress=None) -> ModelPrecision:
    """Drive every card (a label -> :class:`~granfab.driver.card.DriveCard` mapping) along
    every run with every integrator setting; one point per (card, setting, run). A run may be
    an ensemble file: the truth is then its samples' mean, and the model's curve the mean of
    its drives along each sample (the time and law evaluations are per drive, averaged).
    ``extrapolate`` lets a card's tabulated parameters leave their measured range."""
    from granfab.driver.card import for_run
    from granfab.driver.paths import resolve_path

    if repeats < 1:
        raise InputError("repeats must be at least 1", key="repeats", value=repeats,
                         allowed="an integer >= 1")
    if not cards or not runs:
        raise InputError("name at least one card and one run", key="cards/runs",
                         value=f"{len(cards)} cards, {len(runs)} runs", allowed=">= 1 of each")
    # imposed quantities are not predictions: with every measured stress and strain imposed,
    # only the structure (dZ, da_c) is judged
    judged = ("dZ", "da_c") if control == "measured" else QUANTITIES
    mp = ModelPrecision(tuple(ranges))
    total = len(cards) * len(runs) * len(settings)
    for run_file in runs:
        dem, samples, name = _truth(run_file)
        paths = [resolve_path(f, control=control) for f in samples]
        for label, card in cards.items():
            bound = [for_run(card, f, extrapolate) for f in samples]
            for method, knob, value in settings:
                point = {"card": label, "law": bound[0].law.name, "run": name,
                         "control": control, "method": method, knob: value}
                try:
                    drives = [_timed_drive(c, pth, method, knob, value, repeats)
                              for c, pth in zip(bound, paths, strict=True)]
                except UnstableError as exc:
                    point.update(status="failed", message=str(exc), seconds=math.nan,
                                 n_rhs=0, errors={f"{e:g}": {} for e in ranges},
                                 score={f"{e:g}": math.inf for e in ranges})
                    mp.points.append(point)
                    continue
                models = [changes_from_start(r.series()) for r, _ in drives]
                model = models[0] if len(models) == 1 else _mean_model(models, dem["ea"])
                errors = range_errors(dem, model, ranges, judged)
                stopped = [r for r, _ in drives if not r.success]
                point.update(
                    status="stopped" if stopped else "ok",
                    message=str(stopped[0].message) if stopped else "",
                    seconds=float(np.mean([t for _, t in drives])),
                    n_rhs=int(np.mean([np.sum(r.counters.get("n_rhs", 0)) for r, _ in drives])),
                    errors=errors,
                    score={e: (max(v.values()) if v else math.nan) for e, v in errors.items()})
                mp.points.append(point)
                if progress is not None:
                    progress(len(mp.points), total, "model precision")
    return mp


def summary(mp: ModelPrecision) -> list[dict[str, Any]]:
    """One row per (card, setting): the worst score over the runs per range, the median time
    per run and the law evaluations per run."""
    groups: dict[tuple, list[dict]] = {}
    for p in mp.points:
        knob = "steps" if "steps" in p else "rtol"
        groups.setdefault((p["card"], p["method"], knob, p[knob]), []).append(p)
    rows = []
    for (card, method, knob, value), pts in groups.items():
        secs = [p["seconds"] for p in pts if math.isfinite(p["seconds"])]
        rows.append({"card": card, "law": pts[0]["law"], "method": method, knob: value,
                     "seconds": float(np.median(secs)) if secs else math.nan,
                     "n_rhs": float(np.mean([p["n_rhs"] for p in pts])),
                     "score": {f"{e:g}": max(p["score"][f"{e:g}"] for p in pts)
                               for e in mp.ranges},
                     "runs": len(pts)})
    return rows


def plot_model_precision(mp: ModelPrecision, out: str | Path, title: str | None = None) -> Path:
    """One column per strain range: worst error over the runs (in bounds) against the median
    time of a drive (top row) and against the law evaluations of a drive (bottom row); one
    marker per card, one line per (card, method); failures at the top of each panel."""
    from granfab.compare.figstyle import figure_legend, finish, pyplot

    rows = summary(mp)
    n = len(mp.ranges)
    fig, grid = pyplot().subplots(2, n, figsize=(4.2 * n, 7.0), sharey=True, squeeze=False,
                                  layout="constrained")
    cards = list(dict.fromkeys(r["card"] for r in rows))
    markers = "osD^vP*X"
    finite = [s for r in rows for s in r["score"].values() if math.isfinite(s) and s > 0]
    cap = 10 ** math.ceil(math.log10(max(finite))) * 3 if finite else 10.0
    for row, (cost, xlabel) in enumerate((("seconds", "wall time of one drive [s] (median)"),
                                          ("n_rhs", "law evaluations of one drive"))):
        for ax, end in zip(grid[row], mp.ranges, strict=True):
            key = f"{end:g}"
            for ci, card in enumerate(cards):
                for method in dict.fromkeys(r["method"] for r in rows if r["card"] == card):
                    pts = sorted((r for r in rows if r["card"] == card and r["method"] == method),
                                 key=lambda r: r[cost] if math.isfinite(r[cost]) else 0)
                    xs = [r[cost] for r in pts]
                    ys = [min(r["score"][key], cap) if r["score"][key] > 0 else 1e-3
                          for r in pts]
                    ax.loglog(xs, ys, "-", marker=markers[ci % len(markers)], ms=5,
                              label=f"{card}: {method}")
                    for r, x, y in zip(pts, xs, ys, strict=True):
                        knob = "steps" if "steps" in r else "rtol"
                        ax.annotate(f"{r[knob]:g}", (x, y), textcoords="offset points",
                                    xytext=(3, 3), fontsize=6)
            ax.axhline(1.0, color="0.4", ls="--", lw=1)
            ax.set_title(f"to ε_a = {end:g}", fontsize=9)
            ax.set_xlabel(xlabel)
            ax.grid(alpha=0.3, which="both")
        grid[row][0].set_ylabel("worst |model − DEM| / validation bound\n(ΔZ, Δa_c, η, ε_v; runs)")
    from matplotlib.ticker import NullFormatter

    for ax in grid[1]:  # law evaluations span decades: the minor labels would overlap
        ax.xaxis.set_minor_formatter(NullFormatter())
    figure_legend(fig, list(grid.ravel()), ncol=4, fontsize=7)
    return finish(fig, out, title, notes=[
        f"dashed: the validation bound; points at {cap:g}: the drive stopped before the "
        "range's end; numbers by the points: steps or rtol"])
