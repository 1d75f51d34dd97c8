"""The figure style of the core's charts: the engine's style (:mod:`granfab_dem.figstyle`: a title,
one figure legend outside the panels, PNG and PDF side by side, atomic) plus axis labels that
name each quantity and say what it is, from :mod:`granfab.glossary`.

Every chart of the core (compare, work-precision, model-precision, dem-resolution, ensemble,
peer) is drawn with these helpers.
"""

from __future__ import annotations

import textwrap

from granfab_dem.figstyle import (
    figure_legend,
    finish,
    panels,
    pyplot,
    save_side_by_side,
    twin_path,
)

from granfab.glossary import quantity

__all__ = ["axis_label", "figure_legend", "finish", "label_axes", "panels",
           "pyplot", "save_side_by_side", "twin_path"]


def axis_label(name: str, width: int = 44) -> str:
    """The glossary's symbol and unit of ``name`` followed by its definition, e.g.
    ``"$Z$: coordination number 2 N_c / N_p"``, wrapped to ``width`` characters."""
    q = quantity(name)
    return "\n".join(textwrap.wrap(f"{q.axis_label}: {q.description}", width))


def label_axes(ax, x: str, y: str) -> None:
    """Both axis labels of ``ax`` from the glossary (:func:`axis_label`; the y label wrapped
    narrower, it runs along the panel's height)."""
    ax.set_xlabel(axis_label(x))
    ax.set_ylabel(axis_label(y, width=36))
