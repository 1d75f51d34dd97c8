"""Work-precision diagrams: what each integrator costs for the accuracy it reaches.

The recipe of the ODE benchmark literature (Hairer & Wanner 1996; Rackauckas & Nie 2017), applied
to a material point: a reference solution far tighter than any tested setting (scipy
``solve_ivp`` Radau at rtol 1e-10, cross-checked against the adaptive scheme at rtol 1e-10); for
each method a sweep of its accuracy knob (fixed steps per segment, or the relative tolerance);
each run timed (median of ``repeats`` after a warm-up that compiles) and its error measured on
the end values of Z, a_c and eta, relative to the reference's change from the start. Methods
that fail at some setting are listed as omissions with the reason — where methods fail is part
of the answer. :func:`cheapest` then picks the cheapest setting that meets a tolerance.
"""

from __future__ import annotations

import math
import statistics
import time
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from granfab.compare.metrics import derived_series
from granfab.errors import InputError, UnstableError

FIXED_METHODS = ("forward_euler", "heun", "rk4", "backward_euler")
DEFAULT_STEPS = (2, 4, 8, 16, 32, 64, 128)
DEFAULT_RTOLS = (1e-2, 1e-3, 1e-4, 1e-5, 1e-6, 1e-7, 1e-8)
QUANTITIES = ("Z", "a_c", "eta")


@dataclass
class WorkPrecision:
    """Measured points (one per method and setting), omissions, and the reference used."""

    points: list[dict[str, Any]] = field(default_factory=list)
    omissions: list[dict[str, Any]] = field(default_factory=list)
    reference: dict[str, Any] = field(default_factory=dict)

    def as_dict(self) -> dict[str, Any]:
        return {"points": self.points, "omissions": self.omissions, "reference": self.reference}


def _end_values(result, quantities: Sequence[str] = QUANTITIES) -> dict[str, float]:
    s = derived_series(result.series())
    return {q: float(s[q][-1]) for q in quantities if q in s}


def _start_values(result, quantities: Sequence[str] = QUANTITIES) -> dict[str, float]:
    s = derived_series(result.series())
    return {q: float(s[q][0]) for q in quantities if q in s}


def _error(end: Mapping[str, float], ref_end: Mapping[str, float],
           ref_start: Mapping[str, float]) -> float:
    """Largest error of the end values, relative to the reference change (floored at 1e-12)."""
    errs = []
    for q, v in ref_end.items():
        change = max(abs(v - ref_start[q]), 1e-12)
        errs.append(abs(end[q] - v) / change)
    return max(errs)


def _timed(run, repeats: int) -> tuple[Any, float]:
    """The result of ``run`` after a warm-up, and the median time of ``repeats`` runs."""
    result, timing = _timings(run, repeats)
    return result, timing["seconds"]


def _timings(run, repeats: int) -> tuple[Any, dict[str, float]]:
    """The result of ``run`` after a warm-up, and its timings: the median of ``repeats`` runs
    (``seconds``) with their spread (``seconds_min``, ``seconds_max``)."""
    result = run()  # warm-up: compiles or loads the cached kernels
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        result = run()
        times.append(time.perf_counter() - t0)
    return result, {"seconds": statistics.median(times), "seconds_min": min(times),
                    "seconds_max": max(times)}


def work_precision(
    card: Any,
    path: Any,
    methods: Sequence[str] = ("forward_euler", "heun", "rk4", "adaptive", "backward_euler"),
    steps: Sequence[int] = DEFAULT_STEPS,
    rtols: Sequence[float] = DEFAULT_RTOLS,
    repeats: int = 3,
    reference: str = "reference",
) -> WorkPrecision:
    """Sweep every method's accuracy knob along ``path`` with the law of ``card``.

    ``reference`` is the yardstick: ``"reference"`` (solve_ivp Radau at rtol 1e-10) or
    ``"adaptive"`` (the Sloan scheme at rtol 1e-10); the other one is run too and their
    difference is reported as the reference's own uncertainty.
    """
    from granfab.driver import drive

    if repeats < 1:
        raise InputError("repeats must be at least 1", key="repeats", value=repeats,
                         allowed="an integer >= 1")
    wp = WorkPrecision()
    if reference not in ("reference", "adaptive"):
        raise InputError("unknown reference", key="reference", value=reference,
                         allowed="reference, adaptive")
    other = "adaptive" if reference == "reference" else "reference"
    ref, ref_s = _timed(lambda: drive(card, path, integrator=reference, rtol=1e-10), 1)
    ref_end, ref_start = _end_values(ref), _start_values(ref)
    wp.reference = {"method": f"{reference} at rtol 1e-10", "seconds": ref_s, "end": ref_end}
    try:
        check, _ = _timed(lambda: drive(card, path, integrator=other, rtol=1e-10), 1)
        wp.reference[f"{other}_difference"] = _error(_end_values(check), ref_end, ref_start)
    except UnstableError as exc:
        wp.reference[f"{other}_difference"] = None
        wp.omissions.append({"method": other, "rtol": 1e-10, "reason": str(exc)})
    for method in methods:
        knobs = [("rtol", r) for r in rtols] if method == "adaptive" else [
            ("steps", n) for n in steps]
        for knob, value in knobs:
            kwargs = {"rtol": value} if knob == "rtol" else {"steps": int(value)}
            try:
                res, timing = _timings(
                    lambda kw=kwargs, m=method: drive(card, path, integrator=m, **kw), repeats)
            except UnstableError as exc:
                wp.omissions.append({"method": method, knob: value, "reason": str(exc)})
                continue
            err = _error(_end_values(res), ref_end, ref_start)
            if not math.isfinite(err):
                wp.omissions.append({"method": method, knob: value,
                                     "reason": "non-finite end values"})
                continue
            wp.points.append({
                "method": method, knob: value, **timing,
                "n_rhs": int(np.sum(res.counters.get("n_rhs", 0))),
                "n_rejected": int(np.sum(res.counters.get("n_rejected", 0))),
                "error": err, "stiff": bool(res.stiff),
            })
    return wp


def cheapest(wp: WorkPrecision, tolerance: float) -> dict[str, Any] | None:
    """The fastest measured setting whose error is within ``tolerance`` (None if none is)."""
    ok = [p for p in wp.points if p["error"] <= tolerance]
    return min(ok, key=lambda p: (p["seconds"], p["n_rhs"])) if ok else None


def _setting(p: dict[str, Any]) -> str:
    """A point's accuracy knob in words: ``"8 steps"`` or ``"rtol 1e-4"``."""
    return f"{p['steps']} steps" if "steps" in p else f"rtol {p['rtol']:g}"


#: the y label of both panels: what the error of a point is
ERROR_LABEL = ("max over Z, a_c, η of |end value − reference's|\n"
               "/ |reference's change from the start|")


def plot_work_precision(wp: WorkPrecision, out: str | Path, title: str | None = None,
                        tolerance: float | None = None) -> Path:
    """Error against wall time (median of the repeats, bars from the fastest to the slowest)
    and against law evaluations, one curve per method, each point labelled with its steps or
    rtol; the reference's own uncertainty as a floor, the ``tolerance`` as a line and the
    cheapest setting within it (:func:`cheapest`) ringed; omissions listed under the figure."""
    from granfab.compare.figstyle import figure_legend, finish, panels

    fig, axes = panels(2, width=5.4, height=4.4)
    methods = list(dict.fromkeys(p["method"] for p in wp.points))
    for i, m in enumerate(methods):
        pts = [p for p in wp.points if p["method"] == m]
        err = np.maximum([p["error"] for p in pts], 1e-16)
        secs = np.array([p["seconds"] for p in pts])
        spread = np.array([[p["seconds"] - p.get("seconds_min", p["seconds"]) for p in pts],
                           [p.get("seconds_max", p["seconds"]) - p["seconds"] for p in pts]])
        colour = f"C{i % 10}"
        axes[0].errorbar(secs, err, xerr=spread, fmt="o-", ms=4, color=colour, capsize=2,
                         lw=1.2, label=m)
        axes[1].plot([p["n_rhs"] for p in pts], err, "o-", ms=4, color=colour, label=m)
        for ax, xs in ((axes[0], secs), (axes[1], [p["n_rhs"] for p in pts])):
            for p, xv, yv in zip(pts, xs, err, strict=True):
                ax.annotate(_setting(p).replace(" steps", "").replace("rtol ", ""), (xv, yv),
                            textcoords="offset points", xytext=(3, 3), fontsize=6,
                            color=colour)
    axes[0].set_xlabel("wall time per path [s] (median of the repeats; bar: min to max)")
    axes[1].set_xlabel("law evaluations per path")
    floor = wp.reference.get("adaptive_difference") or wp.reference.get("reference_difference")
    pick = cheapest(wp, tolerance) if tolerance else None
    shown = [max(p["error"], 1e-16) for p in wp.points] + ([floor] if floor else [])
    bottom = min(shown) / 3 if shown else 1e-16
    for ax in axes:
        ax.set_xscale("log")
        ax.set_yscale("log")
        ax.set_ylabel(ERROR_LABEL)
        ax.grid(alpha=0.3, which="both")
        if floor:
            ax.axhspan(bottom, floor, color="0.85", alpha=0.5, lw=0, zorder=0,
                       label=f"below the reference's own uncertainty ({floor:.1g}): "
                       "not resolved")
        if tolerance:
            ax.axhline(tolerance, color="C3", ls="--", lw=1, label=f"tolerance {tolerance:g}")
        ax.set_ylim(bottom=bottom)
    if pick is not None:
        axes[0].plot(pick["seconds"], max(pick["error"], 1e-16), "o", ms=12, mfc="none",
                     mec="k", mew=1.5, label=f"cheapest within the tolerance: {pick['method']}, "
                     f"{_setting(pick)}")
        axes[1].plot(pick["n_rhs"], max(pick["error"], 1e-16), "o", ms=12, mfc="none", mec="k",
                     mew=1.5)
    figure_legend(fig, axes, ncol=3)
    lines = ["numbers by the points: fixed steps per segment, or the adaptive scheme's rtol"]
    if tolerance and pick is None:
        lines.append(f"no setting reaches the tolerance {tolerance:g}")
    lines += [f"omitted: {o['method']} at "
              + ", ".join(f"{k}={v}" for k, v in o.items() if k not in ("method", "reason"))
              + f" — {o['reason'][:90]}" for o in wp.omissions[:6]]
    if len(wp.omissions) > 6:
        lines.append(f"... and {len(wp.omissions) - 6} more")
    return finish(fig, out, title, notes=lines)
