"""The figure style of every granfab picture, at the engine floor (it imports nothing of the core).

Three rules, the same for the engine's pictures (``granfab dem show``) and the core's charts
(:mod:`granfab.compare.figstyle` builds on this module):

* a title naming the run or scene (:func:`finish`, the figure's ``suptitle``);
* one legend for the whole figure, outside every axes' data area, serving every panel
  (:func:`figure_legend`: the entries of all panels, each label once, below the panels);
* the figure written as PNG and PDF side by side (:func:`save_side_by_side`: ``FIG.png`` also
  gives ``FIG.pdf`` and the other way round), each file atomically
  (:func:`granfab_dem.atomic.save_figure`).

matplotlib is imported lazily with the Agg backend, so importing granfab never needs a display.
"""

from __future__ import annotations

import os
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from granfab_dem import atomic

#: the suffix written beside each of these (PNG for the screen, PDF for a paper)
TWIN = {".png": ".pdf", ".pdf": ".png"}


def pyplot():
    """matplotlib.pyplot on the Agg backend (no display needed)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def panels(n: int, width: float = 4.2, height: float = 3.6, **subplots: Any):
    """``(fig, axes)``: ``n`` panels in a row on a constrained layout (room is kept for a
    figure legend outside the panels); ``axes`` is always a 1-D array."""
    import numpy as np

    fig, axes = pyplot().subplots(1, n, figsize=(width * n, height), layout="constrained",
                                  squeeze=False, **subplots)
    return fig, np.asarray(axes)[0]


def twin_path(out: str | os.PathLike[str]) -> Path | None:
    """The file written beside ``out`` (``x.png`` -> ``x.pdf``, ``x.pdf`` -> ``x.png``; other
    formats have none)."""
    out = Path(out)
    twin = TWIN.get(out.suffix.lower())
    return out.with_suffix(twin) if twin else None


def save_side_by_side(fig, out: str | os.PathLike[str], dpi: int = 130,
                      **savefig: Any) -> list[Path]:
    """Write ``fig`` to ``out`` and to its :func:`twin_path` (PNG and PDF), each atomically;
    return the paths written. An unsupported suffix is an InputError naming --out."""
    savefig.setdefault("bbox_inches", "tight")
    written = [atomic.save_figure(fig, out, dpi=dpi, **savefig)]
    twin = twin_path(out)
    if twin is not None:
        written.append(atomic.save_figure(fig, twin, dpi=dpi, **savefig))
    return written


def figure_legend(fig, axes: Sequence[Any], ncol: int | None = None, fontsize: float = 8,
                  extra: Sequence[tuple[Any, str]] = ()):
    """One legend for the whole figure, below the panels (outside every axes' data area): the
    entries of every panel of ``axes``, each label once, in order of first appearance, then
    ``extra`` ``(handle, label)`` pairs. None when there is nothing to list.

    On a constrained layout (:func:`panels`) the panels make room for it; otherwise it is
    anchored under the figure and a tight bounding box at saving keeps it in the file.
    """
    seen: dict[str, Any] = {}
    for ax in axes:
        for handle, label in zip(*ax.get_legend_handles_labels(), strict=True):
            if label and not label.startswith("_"):
                seen.setdefault(label, handle)
    for handle, label in extra:
        seen.setdefault(label, handle)
    if not seen:
        return None
    ncol = ncol or min(len(seen), 3)
    kwargs = {"ncol": ncol, "frameon": False, "fontsize": fontsize}
    if fig.get_layout_engine() is not None and "Constrained" in type(
            fig.get_layout_engine()).__name__:
        return fig.legend(list(seen.values()), list(seen), loc="outside lower center", **kwargs)
    return fig.legend(list(seen.values()), list(seen), loc="upper center",
                      bbox_to_anchor=(0.5, 0.0), **kwargs)


def readable_log_ticks(ax) -> None:
    """On a logarithmic axis spanning less than a decade, four plain ticks (``3.2e-03``)
    instead of matplotlib's labelled minor ticks, which overlap there."""
    from matplotlib.ticker import FuncFormatter, MaxNLocator, NullFormatter, NullLocator

    for axis, scale, lim in ((ax.xaxis, ax.get_xscale(), ax.get_xlim()),
                             (ax.yaxis, ax.get_yscale(), ax.get_ylim())):
        lo, hi = sorted(lim)
        if scale == "log" and lo > 0 and hi / lo < 10.0:
            axis.set_major_locator(MaxNLocator(4))
            axis.set_major_formatter(FuncFormatter(lambda v, _pos: f"{v:.2g}"))
            axis.set_minor_locator(NullLocator())
            axis.set_minor_formatter(NullFormatter())


def _place_notes(fig, lines: Sequence[str], fontsize: float = 7) -> None:
    """Lines of text under the figure (below the legend), left-aligned in a fixed-width font:
    what a figure must say in words (why a curve stops, the errors) without covering data.

    The layout is run and then frozen first, and each figure legend pinned where it is, so
    that the notes go below it (a legend placed "outside" is anchored to the figure's edge,
    which the tight crop at saving moves down onto the notes)."""
    fig.canvas.draw()
    if fig.get_layout_engine() is not None:
        fig.set_layout_engine("none")
    to_figure = fig.transFigure.inverted()
    bottom = 0.0
    for leg in fig.legends:
        box = leg.get_window_extent().transformed(to_figure)
        leg.set_bbox_to_anchor(box, transform=fig.transFigure)
        leg.set_loc("lower left")
        bottom = min(bottom, box.y0)
    fig.text(0.01, bottom - 0.01, "\n".join(lines), fontsize=fontsize,
             va="top", ha="left", family="monospace")


def finish(fig, out: str | os.PathLike[str], title: str | None = None, ax=None,
           notes: Sequence[str] = (), dpi: int = 130) -> Path:
    """Title (on ``ax`` if given, else the figure), readable log ticks
    (:func:`readable_log_ticks`), layout, ``notes`` (lines of words) under
    the figure and its legend, both files saved (:func:`save_side_by_side`), figure closed;
    returns ``out``."""
    if title:
        (ax.set_title if ax is not None else fig.suptitle)(title)
    for each in fig.axes:
        if each.name == "rectilinear":
            readable_log_ticks(each)
    if fig.get_layout_engine() is None:
        fig.tight_layout()
    if notes:
        _place_notes(fig, notes)
    try:
        return save_side_by_side(fig, out, dpi=dpi)[0]
    finally:
        pyplot().close(fig)
