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
) -> Path:
    """One panel per quantity against ``x``; the DEM curve (if any) as points, each model a line.

    ``stopped`` maps a model's label to why its drive stopped before the path's end: its curve
    ends in a cross, the legend says "stopped early" and the reasons are noted under the axes.
    """
    stopped = dict(stopped or {})
    plt = _pyplot()
    fig, axes = plt.subplots(1, len(quantities), figsize=(4.2 * len(quantities), 3.6))
    axes = np.atleast_1d(axes)
    dem_d = derived_series(dem) if dem is not None else None
    for ax, name in zip(axes, quantities, strict=True):
        if dem_d is not None and name in dem_d:
            ax.plot(dem_d[x], dem_d[name], "o", ms=3, color="0.25", label="DEM", zorder=3)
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
