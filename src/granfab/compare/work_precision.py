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
    result = run()  # warm-up: compiles or loads the cached kernels
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        result = run()
        times.append(time.perf_counter() - t0)
    return result, statistics.median(times)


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
                res, seconds = _timed(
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
                "method": method, knob: value, "seconds": seconds,
                "n_rhs": int(np.sum(res.counters.get("n_rhs", 0))),
                "n_rejected": int(np.sum(res.counters.get("n_rejected", 0))),
                "error": err, "stiff": bool(res.stiff),
            })
    return wp


def cheapest(wp: WorkPrecision, tolerance: float) -> dict[str, Any] | None:
    """The fastest measured setting whose error is within ``tolerance`` (None if none is)."""
    ok = [p for p in wp.points if p["error"] <= tolerance]
    return min(ok, key=lambda p: (p["seconds"], p["n_rhs"])) if ok else None


def plot_work_precision(wp: WorkPrecision, out: str | Path, title: str | None = None) -> Path:
    """Error against wall time and against law evaluations, one curve per method; the
    omissions are listed under the axes."""
    from granfab.compare.plots import _pyplot, finish_figure

    plt = _pyplot()
    fig, axes = plt.subplots(1, 2, figsize=(10, 4.2))
    methods = list(dict.fromkeys(p["method"] for p in wp.points))
    for m in methods:
        pts = [p for p in wp.points if p["method"] == m]
        err = np.maximum([p["error"] for p in pts], 1e-16)
        axes[0].loglog([p["seconds"] for p in pts], err, "o-", ms=4, label=m)
        axes[1].loglog([p["n_rhs"] for p in pts], err, "o-", ms=4, label=m)
    axes[0].set_xlabel("wall time per path [s] (median)")
    axes[1].set_xlabel("law evaluations per path")
    floor = wp.reference.get("adaptive_difference") or wp.reference.get("reference_difference")
    for ax in axes:
        ax.set_ylabel("end error of Z, a_c, eta / their change")
        ax.grid(alpha=0.3, which="both")
        if floor:
            ax.axhline(floor, color="0.5", ls=":", lw=1, label="reference uncertainty")
    axes[0].legend(frameon=False, fontsize=8)
    if wp.omissions:
        lines = [f"omitted: {o['method']} at "
                 + ", ".join(f"{k}={v}" for k, v in o.items() if k not in ("method", "reason"))
                 + f" — {o['reason'][:90]}" for o in wp.omissions[:6]]
        if len(wp.omissions) > 6:
            lines.append(f"... and {len(wp.omissions) - 6} more")
        fig.text(0.01, -0.02, "\n".join(lines), fontsize=7, va="top", family="monospace")
    return finish_figure(fig, out, title)
