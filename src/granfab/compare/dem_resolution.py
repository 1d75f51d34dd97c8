"""Work-precision of the DEM itself: cost against error for time step, loading rate and size.

Reads the rows of :func:`granfab_dem.resolution.resolution_sweep` (the engine runs the
simulations; this module only measures and draws). The error of a row is the largest of the
errors of ΔZ and Δa_c at the check strain (relative to the reference's changes) and of eta there
(relative to the reference's eta). The reference is the most resolved row (by convention the
first). Rows that change the particle count use their own packings, so their error includes
sample-to-sample scatter, not only resolution: they are drawn as their own curve.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path
from typing import Any


def resolution_errors(rows: Sequence[dict[str, Any]], reference: int = 0) -> list[dict]:
    """Copies of ``rows`` with ``error`` (and its parts) against ``rows[reference]``."""
    ref = rows[reference]
    dZ_ref = ref["Z"] - ref["Z0"]
    da_ref = ref["a_c"] - ref["a_c0"]
    out = []
    for k, row in enumerate(rows):
        parts = {
            "error_Z": abs((row["Z"] - row["Z0"]) - dZ_ref) / max(abs(dZ_ref), 1e-12),
            "error_a_c": abs((row["a_c"] - row["a_c0"]) - da_ref) / max(abs(da_ref), 1e-12),
            "error_eta": abs(row["eta"] - ref["eta"]) / max(abs(ref["eta"]), 1e-12),
        }
        err = max(parts.values())
        out.append({**row, **parts, "error": err if math.isfinite(err) else math.nan,
                    "reference": k == reference})
    return out


def cheapest_resolution(rows: Sequence[dict[str, Any]], tolerance: float) -> dict | None:
    """The cheapest non-reference row whose error is within ``tolerance`` (None if none)."""
    ok = [r for r in rows if not r["reference"] and r["error"] <= tolerance]
    return min(ok, key=lambda r: r["seconds"]) if ok else None


def _knob(row: dict[str, Any]) -> str:
    return ", ".join(sorted(row["setting"])) or "base"


def plot_dem_resolution(rows: Sequence[dict[str, Any]], out: str | Path,
                        title: str | None = None) -> Path:
    """Error against wall time of the loading, one curve per swept key, values annotated."""
    from granfab.compare.figstyle import figure_legend, finish, panels

    fig, (ax,) = panels(1, width=6.4, height=4.4)
    knobs = list(dict.fromkeys(_knob(r) for r in rows if not r["reference"]))
    for knob in knobs:
        pts = sorted((r for r in rows if not r["reference"] and _knob(r) == knob),
                     key=lambda r: r["seconds"])
        xs = [r["seconds"] for r in pts]
        ys = [max(r["error"], 1e-6) for r in pts]
        ax.loglog(xs, ys, "o-", ms=5, label=knob)
        for r, x, y in zip(pts, xs, ys, strict=True):
            ax.annotate(", ".join(f"{v:g}" for v in r["setting"].values()), (x, y),
                        textcoords="offset points", xytext=(4, 4), fontsize=7)
    ref = next(r for r in rows if r["reference"])
    ax.axvline(ref["seconds"], color="0.5", ls=":", lw=1,
               label="reference: " + ", ".join(f"{k}={v:g}" for k, v in ref["setting"].items()))
    ax.set_xlabel("wall time of the loading [s]")
    ax.set_ylabel(f"error of ΔZ, Δa_c, η at ε_a = {ref['check_strain']:g}")
    ax.grid(alpha=0.3, which="both")
    figure_legend(fig, [ax], ncol=2, fontsize=7)
    return finish(fig, out, title)
