"""Model-vs-DEM figures: eta, Z and a_c against axial strain, DEM as markers, models as lines.

Drawn in the project's figure style (:mod:`granfab.compare.figstyle`: a title, one legend for
all panels outside them, PNG and PDF side by side, each written atomically).
"""

from __future__ import annotations

import textwrap
from collections.abc import Mapping, Sequence
from pathlib import Path

import numpy as np

from granfab.compare.figstyle import figure_legend, finish, label_axes, panels
from granfab.compare.metrics import derived_series
from granfab.glossary import quantity


def plot_model_vs_dem(
    dem: Mapping[str, np.ndarray] | None,
    models: Mapping[str, Mapping[str, np.ndarray]],
    out: str | Path,
    quantities: Sequence[str] = ("eta", "Z", "a_c"),
    x: str = "axial_strain",
    title: str | None = None,
    log_x: bool = False,
    stopped: Mapping[str, str] | None = None,
    dem_band: Mapping[str, np.ndarray] | None = None,
    dem_label: str = "DEM",
    imposed: Mapping[str, Sequence[str]] | None = None,
    errors: Mapping[str, Mapping[str, Mapping[str, float]]] | None = None,
) -> Path:
    """One panel per quantity against ``x``; the DEM curve (if any) as points, each model a line
    (one colour per model in every panel), one legend for all panels under them.

    ``stopped`` maps a model's label to why its drive stopped before the path's end: its curve
    ends in a cross, the legend says "stopped early" and the reasons are noted under the figure.
    ``imposed`` maps a model's label to the quantities its drive was given, not predicted (a
    measured-stress drive imposes the DEM's stress, hence eta): they are drawn grey and dashed
    and the legend says "imposed". ``errors`` (``{label: {quantity: {strain: relative error of
    the change}}}``, as :func:`granfab.compare.metrics.change_errors` gives) are written under
    the figure. With a DEM curve the y range of each panel is the DEM's range (and band) plus a
    margin, so that a far-off model (the frozen baseline) does not squash the DEM.
    ``dem_band`` (standard errors of the DEM series, e.g. an ensemble's) is drawn as a shaded
    band of ± one standard error around the DEM points.
    """
    stopped = dict(stopped or {})
    imposed = {k: set(v) for k, v in (imposed or {}).items()}
    fig, axes = panels(len(quantities))
    dem_d = derived_series(dem) if dem is not None else None
    colours = {label: f"C{i % 10}" for i, label in enumerate(models)}
    for ax, name in zip(axes, quantities, strict=True):
        y_range = None
        if dem_d is not None and name in dem_d:
            ax.plot(dem_d[x], dem_d[name], "o", ms=3, color="0.25", label=dem_label, zorder=3)
            se = _band(dem_band, name, dem_d[name]) if dem_band is not None else None
            lo, hi = dem_d[name], dem_d[name]
            if se is not None:
                ax.fill_between(dem_d[x], dem_d[name] - se, dem_d[name] + se, color="0.6",
                                alpha=0.35, lw=0, label=f"{dem_label} ± standard error")
                lo, hi = dem_d[name] - se, dem_d[name] + se
            y_range = _padded_range(lo, hi)
        for label, series in models.items():
            s = derived_series(series)
            if name not in s:
                continue
            early = label in stopped
            if name in imposed.get(label, ()):
                ax.plot(s[x], s[name], "--", lw=1.2, color="0.55", zorder=2,
                        label=f"{quantity(name).label} imposed from the DEM (measured stress), "
                        "not a prediction")
                continue
            ax.plot(s[x], s[name], "-", lw=1.8, color=colours[label],
                    label=f"{label}, stopped early (x)" if early else label)
            if early and len(s[x]):
                ax.plot(s[x][-1], s[name][-1], "x", ms=9, mew=2, color=colours[label],
                        zorder=4)
        label_axes(ax, x, name)
        if y_range is not None:
            ax.set_ylim(*y_range)
        if log_x:
            ax.set_xscale("log")
        ax.grid(alpha=0.3)
        ax.ticklabel_format(axis="x", style="sci", scilimits=(-3, 3))
    figure_legend(fig, axes, ncol=2)
    lines = error_notes(errors, imposed) if errors else []
    if stopped:
        lines += stopped_notes(models, stopped, x)
    if dem_d is not None:
        lines.append("y ranges: the DEM's plus a margin; a model leaving it runs off the panel")
    return finish(fig, out, title, notes=lines)


def _padded_range(lo: np.ndarray, hi: np.ndarray, margin: float = 0.25) -> tuple | None:
    """``(min, max)`` of the finite values, widened by ``margin`` of their span on both sides
    (None when nothing is finite; a flat curve gets a span of 10 % of its value, or 1)."""
    lo, hi = np.asarray(lo, float), np.asarray(hi, float)
    lo, hi = lo[np.isfinite(lo)], hi[np.isfinite(hi)]
    if not lo.size or not hi.size:
        return None
    a, b = float(lo.min()), float(hi.max())
    span = b - a if b > a else (0.1 * abs(a) or 1.0)
    return a - margin * span, b + margin * span


def error_notes(errors: Mapping[str, Mapping[str, Mapping[str, float]]],
                imposed: Mapping[str, set] | None = None) -> list[str]:
    """Lines of the relative errors of the changes, ``(Δ model - Δ DEM) / Δ DEM``, a line per
    model: each quantity at each check strain (an imposed quantity is marked "imposed")."""
    imposed = imposed or {}
    strains = list(dict.fromkeys(a for e in errors.values() for q in e.values() for a in q))
    lines = ["error of the change from the start, (Δ model − Δ DEM) / Δ DEM, at ε_a = "
             + ", ".join(strains) + ":"]
    for label, per_q in errors.items():
        parts = []
        for q, at in per_q.items():
            if q in imposed.get(label, ()):
                parts.append(f"{q} imposed")
                continue
            vals = ["  -  " if not np.isfinite(at.get(a, np.nan)) else f"{at[a]:+.0%}"
                    for a in strains]
            parts.append(f"Δ{q} " + " ".join(vals))
        lines.append(f"  {label}: " + "; ".join(parts))
    return lines


def _band(band: Mapping[str, np.ndarray], name: str, values: np.ndarray) -> np.ndarray | None:
    """The standard error of ``name`` from a band of stored series (eta from p and q is not
    stored: its band is left out rather than guessed)."""
    if name in band and np.shape(band[name]) == np.shape(values):
        return np.asarray(band[name])
    return None


def plot_ensemble(ens, out: str | Path, title: str | None = None,
                  quantities: Sequence[str] = ("eta", "Z", "a_c")) -> Path:
    """The samples of an ensemble (thin lines), their mean and its ± standard-error band,
    one panel per quantity against the axial strain."""
    fig, axes = panels(len(quantities))
    n = len(ens.seeds)
    samples = [derived_series({k: np.asarray(v)[i] for k, v in ens.series.items()})
               for i in range(n)]
    means = [np.nanmean([s[name] for s in samples], axis=0) for name in quantities]
    x = np.nanmean([s["axial_strain"] - s["axial_strain"][0] for s in samples], axis=0)
    for ax, name, mean in zip(axes, quantities, means, strict=True):
        stack = np.array([s[name] for s in samples])
        for k, s in enumerate(samples):
            ax.plot(s["axial_strain"] - s["axial_strain"][0], s[name], "-", lw=0.6,
                    color="0.6", label="samples (one per seed)" if k == 0 else None)
        if n > 1:
            se = np.nanstd(stack, axis=0, ddof=1) / np.sqrt(np.sum(np.isfinite(stack), 0))
            ax.fill_between(x, mean - se, mean + se, color="C0", alpha=0.3, lw=0,
                            label="mean ± standard error")
        ax.plot(x, mean, "-", lw=1.8, color="C0", label=f"mean of {n}")
        label_axes(ax, "axial_strain", name)
        ax.grid(alpha=0.3)
        ax.ticklabel_format(axis="x", style="sci", scilimits=(-3, 3))
    figure_legend(fig, axes)
    return finish(fig, out, title)


def stopped_notes(models: Mapping[str, Mapping[str, np.ndarray]], stopped: Mapping[str, str],
                  x: str = "axial_strain", width: int = 150) -> list[str]:
    """Lines for each drive that stopped early: where (its last ``x``) and why (its message; a
    long one keeps the clause naming the law's limit, wrapped to ``width`` on two lines)."""
    lines = []
    for label, reason in stopped.items():
        s = derived_series(models[label]) if label in models else {}
        where = f" at {x} = {float(s[x][-1]):.3g}" if x in s and len(s[x]) else ""
        key = reason.find("the path reached the law's limit")
        if key > 0 and len(reason) > width:
            reason = "... " + reason[key:]
        text = textwrap.wrap(f"x {label}: stopped{where}: {reason}", width,
                             subsequent_indent="    ", max_lines=2, placeholder=" ...")
        lines.extend(text)
    return lines
