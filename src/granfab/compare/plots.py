"""Model-vs-DEM figures: eta, Z and a_c against axial strain, DEM as markers, models as lines.

matplotlib is imported lazily with the Agg backend, so importing granfab never needs a display;
figures are written atomically (a killed command leaves no half-written PNG).
"""

from __future__ import annotations

import textwrap
from collections.abc import Mapping, Sequence
from pathlib import Path

import numpy as np
from granfab_dem import atomic

from granfab.compare.metrics import derived_series
from granfab.glossary import quantity


def _pyplot():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def save_figure(fig, path: str | Path, dpi: int = 130) -> Path:
    """Write ``fig`` to ``path`` atomically; the format comes from the final suffix
    (an unsupported suffix is an InputError naming --out)."""
    return atomic.save_figure(fig, path, dpi=dpi, bbox_inches="tight")


def finish_figure(fig, out: str | Path, title: str | None = None, ax=None) -> Path:
    """Title (on ``ax`` if given, else the figure), tight layout, atomic save, close."""
    if title:
        (ax.set_title if ax is not None else fig.suptitle)(title)
    fig.tight_layout()
    path = save_figure(fig, out)
    _pyplot().close(fig)
    return path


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
) -> Path:
    """One panel per quantity against ``x``; the DEM curve (if any) as points, each model a line.

    ``stopped`` maps a model's label to why its drive stopped before the path's end: its curve
    ends in a cross, the legend says "stopped early" and the reasons are noted under the axes.
    ``dem_band`` (standard errors of the DEM series, e.g. an ensemble's) is drawn as a shaded
    band of ± one standard error around the DEM points.
    """
    stopped = dict(stopped or {})
    plt = _pyplot()
    fig, axes = plt.subplots(1, len(quantities), figsize=(4.2 * len(quantities), 3.6))
    axes = np.atleast_1d(axes)
    dem_d = derived_series(dem) if dem is not None else None
    for ax, name in zip(axes, quantities, strict=True):
        if dem_d is not None and name in dem_d:
            ax.plot(dem_d[x], dem_d[name], "o", ms=3, color="0.25", label=dem_label, zorder=3)
            se = _band(dem_band, name, dem_d[name]) if dem_band is not None else None
            if se is not None:
                ax.fill_between(dem_d[x], dem_d[name] - se, dem_d[name] + se, color="0.6",
                                alpha=0.35, lw=0, label=f"{dem_label} ± standard error")
        for label, series in models.items():
            s = derived_series(series)
            if name in s:
                early = label in stopped
                (line,) = ax.plot(s[x], s[name], "-", lw=1.8,
                                  label=f"{label}, stopped early (x)" if early else label)
                if early and len(s[x]):
                    ax.plot(s[x][-1], s[name][-1], "x", ms=9, mew=2, color=line.get_color())
        ax.set_xlabel(quantity(x).axis_label)
        ax.set_ylabel(quantity(name).axis_label)
        if log_x:
            ax.set_xscale("log")
        ax.grid(alpha=0.3)
        ax.ticklabel_format(axis="x", style="sci", scilimits=(-3, 3))
    axes[0].legend(frameon=False, fontsize=8)
    if stopped:
        fig.text(0.01, -0.02, "\n".join(stopped_notes(models, stopped, x)), fontsize=7,
                 va="top", family="monospace")
    return finish_figure(fig, out, title)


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
    plt = _pyplot()
    fig, axes = plt.subplots(1, len(quantities), figsize=(4.2 * len(quantities), 3.6))
    axes = np.atleast_1d(axes)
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
        ax.set_xlabel(quantity("axial_strain").axis_label)
        ax.set_ylabel(quantity(name).axis_label)
        ax.grid(alpha=0.3)
        ax.ticklabel_format(axis="x", style="sci", scilimits=(-3, 3))
    handles, labels = axes[0].get_legend_handles_labels()
    fig.legend(handles, labels, loc="lower center", ncol=len(labels), frameon=False,
               fontsize=8, bbox_to_anchor=(0.5, -0.06))
    return finish_figure(fig, out, title)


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
