"""Work-precision of the DEM itself: cost against error for time step, loading rate and size.

Reads the rows of :func:`granfab_dem.resolution.resolution_sweep` (the engine runs the
simulations; this module only measures and draws). The error of a row is the largest of the
errors of ΔZ and Δa_c at the check strain (relative to the reference's changes) and of eta there
(relative to the reference's eta). The reference is the most resolved row (by convention the
first). Rows that change the particle count use their own packings, so their error includes
sample-to-sample scatter, not only resolution: they are drawn as their own curve.

The noise floor is the finest setting run on another seed (another packing): its "error" against
the reference is the seed-to-seed difference of the same metric, the size of an error that says
nothing about resolution. It is drawn as a band, as error bars on every point, and a setting is
recommended only when the tolerance lies above it (below it the sweep cannot tell a setting's
error from the scatter of the samples, and the pick would follow that scatter).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path
from typing import Any


def resolution_errors(rows: Sequence[dict[str, Any]], reference: int = 0,
                      noise: dict[str, Any] | None = None) -> list[dict]:
    """Copies of ``rows`` with ``error`` (and its parts) against ``rows[reference]``.

    ``noise``: the reference's setting run on another seed; it is appended last, marked
    ``noise_row``, with its error against the reference (the noise floor, :func:`noise_floor`).
    """
    rows = [*rows, {**noise, "noise_row": True}] if noise is not None else list(rows)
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


def _swept(rows: Sequence[dict[str, Any]]) -> list[dict[str, Any]]:
    """The rows of the sweep proper: neither the reference nor the noise row."""
    return [r for r in rows if not r["reference"] and not r.get("noise_row")]


def noise_floor(rows: Sequence[dict[str, Any]]) -> float | None:
    """The seed-to-seed noise floor: the error of the noise row (None without one)."""
    found = [r["error"] for r in rows if r.get("noise_row")]
    return found[0] if found else None


def cheapest_resolution(rows: Sequence[dict[str, Any]], tolerance: float) -> dict | None:
    """The cheapest swept row whose error is within ``tolerance``; None if none is, or if the
    noise floor (when measured) is not below the tolerance (see :func:`recommendation`)."""
    return recommendation(rows, tolerance)[0]


def recommendation(rows: Sequence[dict[str, Any]], tolerance: float) -> tuple[dict | None, str]:
    """``(row or None, why)``: the cheapest swept row within ``tolerance``, recommended only
    when the tolerance lies above the noise floor, i.e. when a setting's difference from the
    finest can be told from the scatter between samples."""
    noise = noise_floor(rows)
    if noise is not None and not noise < tolerance:
        return None, (f"none: the seed-to-seed noise floor {noise:.3g} is not below the "
                      f"tolerance {tolerance:g}, so the sweep cannot tell the settings apart")
    ok = [r for r in _swept(rows) if r["error"] <= tolerance]
    if not ok:
        return None, f"none: no setting is within {tolerance:g} of the finest"
    pick = min(ok, key=lambda r: r["seconds"])
    why = ", ".join(f"{k}={v:g}" for k, v in pick["setting"].items())
    if noise is not None:
        why += f" (error {pick['error']:.3g}; noise floor {noise:.3g})"
    return pick, why


def _knob(row: dict[str, Any]) -> str:
    return ", ".join(sorted(row["setting"])) or "base"


def plot_dem_resolution(rows: Sequence[dict[str, Any]], out: str | Path,
                        title: str | None = None, tolerance: float | None = None) -> Path:
    """Error against wall time of the loading, one curve per swept key, values annotated; the
    noise floor (if measured) as a band and as error bars, the tolerance as a line and the
    recommended setting (:func:`recommendation`) ringed."""
    from granfab.compare.figstyle import figure_legend, finish, panels

    fig, (ax,) = panels(1, width=6.4, height=4.4)
    noise = noise_floor(rows)
    swept = _swept(rows)
    knobs = list(dict.fromkeys(_knob(r) for r in swept))
    for i, knob in enumerate(knobs):
        pts = sorted((r for r in swept if _knob(r) == knob), key=lambda r: r["seconds"])
        xs = [r["seconds"] for r in pts]
        ys = [max(r["error"], 1e-6) for r in pts]
        bars = None
        if noise is not None:  # never below the axis' floor of 1e-6
            bars = [[min(noise, y - 1e-6 * 0.5) for y in ys], [noise] * len(ys)]
        ax.errorbar(xs, ys, yerr=bars, fmt="o-", ms=5, capsize=3, color=f"C{i % 10}",
                    label=knob)
        for r, x, y in zip(pts, xs, ys, strict=True):
            ax.annotate(", ".join(f"{v:g}" for v in r["setting"].values()), (x, y),
                        textcoords="offset points", xytext=(4, 4), fontsize=7)
    ref = next(r for r in rows if r["reference"])
    ax.axvline(ref["seconds"], color="0.5", ls=":", lw=1,
               label="finest (the reference): "
               + ", ".join(f"{k}={v:g}" for k, v in ref["setting"].items()))
    if noise is not None:
        ax.axhspan(1e-6, max(noise, 1e-6), color="0.85", alpha=0.6, lw=0, zorder=0,
                   label=f"seed-to-seed noise floor {noise:.2g} (finest on another seed); "
                   "bars: ± it")
    notes = []
    if tolerance is not None:
        ax.axhline(tolerance, color="C3", ls="--", lw=1, label=f"tolerance {tolerance:g}")
        pick, why = recommendation(rows, tolerance)
        if pick is not None:
            ax.plot(pick["seconds"], max(pick["error"], 1e-6), "o", ms=13, mfc="none", mec="k",
                    mew=1.5, label="recommended: cheapest within the tolerance")
        notes.append(f"recommended within {tolerance:g}: {why}")
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_xlabel("wall time of the loading [s]")
    ax.set_ylabel(f"error against the finest at ε_a = {ref['check_strain']:g}\n"
                  "(max of the relative errors\nof ΔZ, Δa_c and η)")
    ax.grid(alpha=0.3, which="both")
    figure_legend(fig, [ax], ncol=1, fontsize=7)
    return finish(fig, out, title, notes=notes)
