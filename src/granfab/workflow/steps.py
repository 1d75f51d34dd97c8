"""One function per step of the main job, shared by the commands and the demo.

Series are keyed by the names of :mod:`granfab.glossary`; strains are measured from the first
row of the DEM run, compression positive.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any, NamedTuple

import numpy as np

from granfab.errors import UnstableError

#: axial strains at which the change errors of a drive are reported
CHECK_STRAINS = (1e-4, 2e-4, 5e-4, 1e-3, 2e-3)
#: what the comparisons read of a DEM run
DEM_QUANTITIES = ("strain", "stress", "Z", "a_c")


class DemTruth(NamedTuple):
    """The DEM curve models are held against."""

    series: dict[str, np.ndarray]  # strain (from the first row), stress, Z, a_c
    band: dict[str, np.ndarray] | None  # standard errors of an ensemble's mean, else None
    label: str  # how the figure names it


class ModelCurve(NamedTuple):
    """One drive as the comparison sees it."""

    series: Mapping[str, np.ndarray]
    imposed: tuple[str, ...]  # quantities the path imposed (drawn as given, not predicted)
    stopped: str | None  # why the drive ended before the path's end; None if it reached it


def read_dem(run_file: str | Path) -> DemTruth:
    """A run file's series, or an ensemble file's mean with its standard-error band."""
    from granfab_dem.runfile import open_run

    from granfab.ensemble import dem_band, is_ensemble_file, read_ensemble

    if is_ensemble_file(run_file):
        ens = read_ensemble(run_file)
        mean, se = dem_band(ens)
        return DemTruth({k: mean[k] for k in DEM_QUANTITIES}, se,
                        f"DEM mean of {len(ens.seeds)} seeds")
    with open_run(run_file) as run:
        dem = {k: np.asarray(run.series(k)) for k in DEM_QUANTITIES}
    dem["strain"] = dem["strain"] - dem["strain"][0]
    return DemTruth(dem, None, "DEM")


def drive_metrics(dem: Mapping[str, np.ndarray], series: Mapping[str, np.ndarray],
                  strains: Sequence[float] = CHECK_STRAINS) -> dict[str, Any]:
    """The errors of one model curve against the DEM: of the changes since the start at
    ``strains`` (relative, absolute, and over the DEM's range, :mod:`granfab.compare.metrics`)
    and the rms error along the whole path."""
    from granfab.compare.metrics import change_error_measures, path_errors

    measures = change_error_measures(dem, series, strains)
    return {
        "change_error": {q: m["relative"] for q, m in measures.items()},
        "change_error_absolute": {q: m["absolute"] for q, m in measures.items()},
        "change_error_of_range": {q: m["of_range"] for q, m in measures.items()},
        "path_error": path_errors(dem, series),
    }


def curve_of_drive_file(file: str | Path) -> tuple[str, ModelCurve]:
    """A drive file as ``(label, curve)``; the label names the law and the file."""
    from granfab.io import read_drive

    d = read_drive(file)
    imposed = tuple(q for q in str(d.attrs.get("imposed", "")).split(",") if q)
    stopped = str(d.attrs.get("message", "")) if int(d.attrs.get("status", 0)) != 0 else None
    return f"{d.law} ({Path(file).stem})", ModelCurve(d.series, imposed, stopped)


def compare_curves(dem: DemTruth, curves: Mapping[str, ModelCurve], out: str | Path, *,
                   title: str, strains: Sequence[float] = CHECK_STRAINS) -> dict[str, dict]:
    """The model-against-DEM figure ``out`` and the errors of every curve (its
    :func:`drive_metrics`, and ``stopped`` = message and axial strain reached for a drive that
    ended early), by label."""
    from granfab.compare.plots import plot_model_vs_dem

    metrics = {}
    for label, c in curves.items():
        metrics[label] = drive_metrics(dem.series, c.series, strains)
        if c.stopped is not None:
            metrics[label]["stopped"] = {
                "message": c.stopped,
                "axial_strain": float(np.asarray(c.series["strain"])[-1, 0])}
    plot_model_vs_dem(dem.series, {k: c.series for k, c in curves.items()}, out, title=title,
                      stopped={k: c.stopped for k, c in curves.items() if c.stopped is not None},
                      dem_band=dem.band, dem_label=dem.label,
                      imposed={k: c.imposed for k, c in curves.items()},
                      errors={k: m["change_error"] for k, m in metrics.items()})
    return metrics


def calibrate_to_file(runs, out: str | Path, law: str = "loss_gain_2nd", **options):
    """Calibrate ``law`` on one run file (or jointly on a list) and write the card ``out``
    atomically; returns the :class:`granfab.compare.calibrate.Calibration`."""
    from granfab.compare.calibrate import calibrate

    cal = calibrate(runs, law=law, **options)
    cal.write(out)
    return cal


def card_of(cal):
    """The drive card of a calibration: its law with its options, parameters, initial state."""
    from granfab.driver.card import bind
    from granfab.laws import get_law

    return bind(get_law(cal.law, **dict(cal.options)), dict(cal.parameters), dict(cal.initial))


def drive_to_file(card, path, out: str | Path, integrator: str | None = None, *, card_text: str,
                  path_text: str, **options) -> tuple[Any, UnstableError | None]:
    """Drive ``card`` along ``path`` and write the drive file ``out`` (also when the drive
    stops early: up to the failed step). Returns ``(result, failure)``, ``failure`` the
    :class:`UnstableError` of a drive that stopped early (None if it reached the end)."""
    from granfab.driver import drive
    from granfab.io import write_drive

    failure = None
    try:
        res = drive(card, path, integrator, **options)
    except UnstableError as exc:
        if getattr(exc, "result", None) is None:
            raise
        failure, res = exc, exc.result
    write_drive(out, res, card_text=card_text, path_text=path_text)
    return res, failure


def work_precision_chart(card, path, out: str | Path, *, title: str, tolerance: float,
                         repeats: int = 3, steps: Sequence[int] | None = None):
    """Cost against error of every integrator on ``path``, drawn to ``out``; returns
    ``(work_precision, cheapest setting within tolerance or None)``."""
    from granfab.compare.work_precision import cheapest, plot_work_precision, work_precision

    kwargs = {} if steps is None else {"steps": tuple(steps)}
    wp = work_precision(card, path, repeats=repeats, **kwargs)
    plot_work_precision(wp, out, title=title, tolerance=tolerance)
    return wp, cheapest(wp, tolerance)
