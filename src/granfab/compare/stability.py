"""Stability maps: where each integrator of the material-point driver succeeds, and why it fails.

For one law (a card) the map runs every integrator on every path at every strain step ``h``
(the largest change of a strain row per step, :func:`granfab.driver.paths.with_strain_step`)
with the step cut-backs off, so that a cell is the method at that step and nothing else, and
sorts each run into one outcome:

* ``success``: followed to the end, end values of ``quantities`` within ``tolerance`` of the
  reference solution (their error relative to the reference's change from the start, as in the
  work-precision chart);
* ``overshoot``: followed to the end, but the end error is above the tolerance;
* ``unstable``: the end error is above the tolerance and the driver estimated h|λ| beyond the
  method's real-axis stability bound on some step (2 for forward Euler and Heun, 2.785 for
  RK4), or the state became non-finite;
* ``bound``: the law refused a state (its status code) or a state left the law's declared
  bounds (Z < 0, a_c outside [0, 1] ...);
* ``uncontrollable``: a stress-controlled row could no longer be held (the mixed-control matrix
  became singular or changed the sign of its determinant: a peak under stress control);
* ``failed``: the method itself gave up (Newton did not converge, the adaptive substep fell
  below ``dt_min``, scipy's step underflowed).

Every cell that is not a success carries the reason, in the driver's words. The reference is
scipy Radau at rtol 1e-10 on the path as given; a path whose reference fails (it meets the
law's limit, say) is mapped without errors, and ``references`` says why.
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from granfab.compare.metrics import derived_series
from granfab.compare.work_precision import QUANTITIES, _end_values, _error, _start_values
from granfab.errors import InputError

INTEGRATORS = ("forward_euler", "heun", "rk4", "adaptive", "backward_euler", "reference")
OUTCOMES = ("success", "overshoot", "unstable", "bound", "uncontrollable", "failed")
DEFAULT_STEPS = (1e-6, 3e-6, 1e-5, 3e-5, 1e-4, 3e-4)
DEFAULT_TOLERANCE = 1e-2
REFERENCE_RTOL = 1e-10


@dataclass
class StabilityMap:
    """The cells (one per integrator, path and step), the reference of each path, the grid."""

    integrators: list[str]
    paths: list[str]
    steps: list[float]
    tolerance: float
    quantities: list[str]
    cells: list[dict[str, Any]] = field(default_factory=list)
    references: dict[str, dict[str, Any]] = field(default_factory=dict)

    def cell(self, integrator: str, path: str, step: float) -> dict[str, Any]:
        """The cell of ``integrator`` on ``path`` at ``step`` (KeyError if not mapped)."""
        for c in self.cells:
            if c["integrator"] == integrator and c["path"] == path and c["step"] == step:
                return c
        raise KeyError((integrator, path, step))

    def boundaries(self) -> list[dict[str, Any]]:
        """Per integrator and path, the largest step below which every step succeeds and the
        smallest step that fails (None when none does), with that failure's outcome."""
        out = []
        for integ in self.integrators:
            for path in self.paths:
                row = sorted((c for c in self.cells
                              if c["integrator"] == integ and c["path"] == path),
                             key=lambda c: c["step"])
                first_bad = next((c for c in row if c["outcome"] != "success"), None)
                ok = [c["step"] for c in row
                      if c["outcome"] == "success"
                      and (first_bad is None or c["step"] < first_bad["step"])]
                out.append({"integrator": integ, "path": path,
                            "last_success": max(ok) if ok else None,
                            "first_failure": first_bad["step"] if first_bad else None,
                            "outcome": first_bad["outcome"] if first_bad else None})
        return out

    def as_dict(self) -> dict[str, Any]:
        return {"integrators": self.integrators, "paths": self.paths, "steps": self.steps,
                "tolerance": self.tolerance, "quantities": self.quantities,
                "references": self.references, "boundaries": self.boundaries(),
                "cells": self.cells}


def check_integrators(names: Sequence[str], key: str = "integrators") -> list[str]:
    """The canonical names of ``names`` (aliases resolved, duplicates dropped), or an
    InputError naming the first unknown one."""
    from granfab.driver.integrators import ALIASES

    out = []
    for name in names:
        canon = ALIASES.get(str(name).lower(), str(name).lower())
        if canon not in INTEGRATORS:
            raise InputError("unknown integrator", key=key, value=name,
                             allowed=", ".join(INTEGRATORS))
        if canon not in out:
            out.append(canon)
    if not out:
        raise InputError("name at least one integrator", key=key, value=list(names),
                         allowed=", ".join(INTEGRATORS))
    return out


def check_steps(steps: Sequence[float], key: str = "steps") -> list[float]:
    """The steps sorted, or an InputError naming the first one that is not a positive finite
    strain."""
    out = []
    for h in steps:
        if isinstance(h, bool) or not (isinstance(h, int | float) and math.isfinite(h)
                                       and h > 0.0):
            raise InputError("must be a positive strain step", key=key, value=h,
                             allowed="finite numbers > 0, e.g. 1e-5,3e-5,1e-4")
        out.append(float(h))
    if not out:
        raise InputError("name at least one step", key=key, value=list(steps),
                         allowed="finite numbers > 0, e.g. 1e-5,3e-5,1e-4")
    return sorted(set(out))


def _quiet_drive(card, path, integrator: str, **options):
    """A drive that returns its result whatever happens (the stiffness warning is recorded in
    the cell instead), or, when scipy's Radau stops on a non-finite Jacobian (a ValueError
    from its LU factorisation, not a drive status), the text of that error."""
    from granfab.driver import drive

    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        try:
            return drive(card, path, integrator=integrator, check=False, **options)
        except ValueError as exc:
            if integrator != "reference" or isinstance(exc, InputError):
                raise
            return f"scipy's solver stopped: {exc}"


def _reference(card, path, quantities: Sequence[str]) -> dict[str, Any]:
    """The yardstick of one path: end and start values of ``quantities``, or why none."""
    res = _quiet_drive(card, path, "reference", rtol=REFERENCE_RTOL)
    if isinstance(res, str) or not res.success:
        return {"method": None, "reason": res if isinstance(res, str) else res.message}
    return {"method": f"reference at rtol {REFERENCE_RTOL:g}",
            "end": _end_values(res, quantities), "start": _start_values(res, quantities)}


def check_quantities(card, quantities: Sequence[str] | None, key: str = "quantities"
                     ) -> list[str]:
    """The quantities compared at a path's end: those of Z, a_c and eta the law has when None,
    else ``quantities``, each one a series of the law (InputError naming one that is not)."""
    y0 = np.asarray(card.y0, float)[None, :]
    have = set(derived_series({"strain": y0[:, 0:3], "stress": y0[:, 3:6],
                               **card.law.derived(card.params, y0)}))
    have |= {v.name for v in card.law.state_variables}
    if quantities is None:
        return [q for q in QUANTITIES if q in have]
    out = list(dict.fromkeys(quantities))
    for q in out:
        if q not in have:
            raise InputError(f"law {card.law.name!r} has no such quantity", key=key, value=q,
                             allowed=", ".join(sorted(have)))
    if not out:
        raise InputError("name at least one quantity", key=key, value=[],
                         allowed=", ".join(sorted(have)))
    return out


def _stiff_note(integ, res) -> str:
    n = int(np.sum(res.counters.get("n_stiff_steps", 0)))
    if not n or not math.isfinite(integ.stability_bound):
        return ""
    return (f"h|lambda| above {integ.name}'s stability bound {integ.stability_bound:g} on {n} "
            "step(s)")


def classify(res, error: float | None, tolerance: float) -> tuple[str, str]:
    """(outcome, reason) of one drive (module docstring); the reason is empty on success."""
    from granfab.driver.result import DriveStatus

    integ = res.integrator
    stiff = _stiff_note(integ, res)
    status = DriveStatus(int(res.status))
    if status is DriveStatus.SUCCESS:
        if error is None:
            return "success", "followed to the end; no reference to measure its error"
        if not math.isfinite(error):
            return "unstable", "non-finite end values" + (f"; {stiff}" if stiff else "")
        if error <= tolerance:
            return "success", ""
        miss = f"end error {error:.3g} above the tolerance {tolerance:g}"
        if stiff:
            return "unstable", f"{miss}; {stiff}"
        return "overshoot", miss
    if status in (DriveStatus.LAW_FAILURE, DriveStatus.OUT_OF_BOUNDS):
        outcome = "bound"
    elif status is DriveStatus.NON_FINITE:
        outcome = "unstable"
    elif status in (DriveStatus.UNCONTROLLABLE, DriveStatus.MIXED_NOT_CONVERGED):
        outcome = "uncontrollable"
    else:
        outcome = "failed"
    return outcome, res.message + (f"; {stiff}" if stiff and stiff not in res.message else "")


def stability_map(
    card: Any,
    paths: Mapping[str, Any],
    integrators: Sequence[str] = INTEGRATORS,
    steps: Sequence[float] = DEFAULT_STEPS,
    tolerance: float = DEFAULT_TOLERANCE,
    quantities: Sequence[str] | None = None,
    cutbacks: int = 0,
) -> StabilityMap:
    """Map every integrator over ``steps`` x ``paths`` (a mapping of labels to load paths or
    path files) with the law of ``card`` (a model card file or a bound
    :class:`~granfab.driver.card.DriveCard`).

    Each cell holds ``integrator``, ``path``, ``step``, ``outcome``, ``reason`` (empty on
    success), ``error`` (None when not measured), ``n_steps`` (path steps followed, to the
    failure for a failed cell), ``n_rhs`` and ``stiff_steps`` (steps whose estimated h|λ|
    exceeded the method's bound). ``cutbacks`` is the number of times a failed step may be
    halved (0: the step is the step); ``quantities`` are compared at the path's end
    (default: those of Z, a_c and eta the law has; a named one the law lacks is an
    InputError).
    """
    from granfab.driver.card import load_card
    from granfab.driver.paths import resolve_path, with_strain_step

    names = check_integrators(integrators)
    grid = check_steps(steps)
    if not (isinstance(tolerance, int | float) and math.isfinite(tolerance) and tolerance > 0):
        raise InputError("must be a positive number", key="tolerance", value=tolerance,
                         allowed="> 0")
    if not paths:
        raise InputError("name at least one path", key="paths", value=[],
                         allowed="load path files or LoadPath objects")
    card = load_card(card)
    resolved = {label: resolve_path(p) for label, p in paths.items()}
    stepped = {(label, h): with_strain_step(lp, h) for label, lp in resolved.items()
               for h in grid}
    quantities = check_quantities(card, quantities)
    smap = StabilityMap(names, list(resolved), grid, float(tolerance), quantities)
    for label, lp in resolved.items():
        smap.references[label] = _reference(card, lp, quantities)
    for integ in names:
        for label in resolved:
            ref = smap.references[label]
            for h in grid:
                lp = stepped[label, h]
                res = _quiet_drive(card, lp, integ, max_cutbacks=int(cutbacks))
                cell: dict[str, Any] = {"integrator": integ, "path": label, "step": h}
                if isinstance(res, str):
                    cell.update(outcome="failed", reason=res, error=None, n_steps=None,
                                n_rhs=None, stiff_steps=None)
                    smap.cells.append(cell)
                    continue
                error = None
                if res.success and ref["method"] is not None:
                    error = _error(_end_values(res, quantities), ref["end"], ref["start"])
                outcome, reason = classify(res, error, tolerance)
                cell.update(outcome=outcome, reason=reason, error=error,
                            n_steps=len(res.y) - 1,
                            n_rhs=int(np.sum(res.counters.get("n_rhs", 0))),
                            stiff_steps=int(np.sum(res.counters.get("n_stiff_steps", 0))))
                smap.cells.append(cell)
    return smap


COLOURS = {"success": "#4daf4a", "overshoot": "#ff7f00", "unstable": "#e41a1c",
           "bound": "#984ea3", "uncontrollable": "#377eb8", "failed": "#999999"}
LETTERS = {"success": "", "overshoot": "O", "unstable": "U", "bound": "B",
           "uncontrollable": "C", "failed": "F"}


def _edges(steps: Sequence[float]) -> np.ndarray:
    """Cell edges on a log axis: geometric midpoints, the ends mirrored."""
    s = np.log10(np.asarray(steps, float))
    if len(s) == 1:
        return 10.0 ** np.array([s[0] - 0.25, s[0] + 0.25])
    mid = 0.5 * (s[1:] + s[:-1])
    return 10.0 ** np.concatenate([[s[0] - (mid[0] - s[0])], mid, [s[-1] + (s[-1] - mid[-1])]])


def plot_stability_map(smap: StabilityMap, out: str | Path,
                       title: str | None = None) -> list[Path]:
    """One panel per integrator: steps across, paths down, cells coloured by outcome with the
    outcome's letter; the legend under the panels. Written to ``out`` and its PNG/PDF twin;
    returns the files written."""
    from matplotlib.colors import BoundaryNorm, ListedColormap
    from matplotlib.patches import Patch

    from granfab.compare.figstyle import pyplot, save_side_by_side

    plt = pyplot()
    n = len(smap.integrators)
    ncols = min(3, n)
    nrows = math.ceil(n / ncols)
    height = 0.45 * len(smap.paths) + 1.4
    fig, axes = plt.subplots(nrows, ncols, figsize=(4.3 * ncols, height * nrows + 0.6),
                             squeeze=False, sharey=True)
    cmap = ListedColormap([COLOURS[o] for o in OUTCOMES])
    norm = BoundaryNorm(np.arange(len(OUTCOMES) + 1) - 0.5, cmap.N)
    x = _edges(smap.steps)
    y = np.arange(len(smap.paths) + 1) - 0.5
    for k, ax in enumerate(axes.flat):
        if k >= n:
            ax.set_visible(False)
            continue
        integ = smap.integrators[k]
        codes = np.zeros((len(smap.paths), len(smap.steps)))
        for i, path in enumerate(smap.paths):
            for j, h in enumerate(smap.steps):
                outcome = smap.cell(integ, path, h)["outcome"]
                codes[i, j] = OUTCOMES.index(outcome)
                xc = math.sqrt(x[j] * x[j + 1])
                ax.text(xc, i, LETTERS[outcome], ha="center", va="center", fontsize=8,
                        color="white", fontweight="bold")
        ax.pcolormesh(x, y, codes, cmap=cmap, norm=norm, edgecolors="white", linewidth=1.0)
        ax.set_xscale("log")
        ax.set_xlim(x[0], x[-1])
        ax.set_ylim(y[-1], y[0])
        ax.set_yticks(range(len(smap.paths)), smap.paths)
        ax.set_title(integ, fontsize=10)
        if k // ncols == nrows - 1 or k + ncols >= n:
            ax.set_xlabel("strain step h (largest change of a strain row per step)",
                          fontsize=8)
    present = [o for o in OUTCOMES if any(c["outcome"] == o for c in smap.cells)]
    handles = [Patch(facecolor=COLOURS[o], label=f"{o} ({LETTERS[o]})" if LETTERS[o] else o)
               for o in present]
    if title:
        fig.suptitle(title, fontsize=11)
    fig.tight_layout()
    fig.legend(handles=handles, loc="upper center", bbox_to_anchor=(0.5, 0.0),
               ncol=len(handles), frameon=False, fontsize=8,
               title=f"end error tolerance {smap.tolerance:g}; step cut-backs off",
               title_fontsize=8)
    written = save_side_by_side(fig, out)  # PNG and PDF
    plt.close(fig)
    return written
