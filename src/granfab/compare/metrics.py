"""Errors of a model curve against a DEM curve along the same loading path.

Both curves are series keyed by the names of :mod:`granfab.glossary` (``strain`` (K, 3), ``stress``
(K, 3), ``Z``, ``a_c`` ...). They are joined on a monotonic abscissa, by default the axial strain
``strain[:, 0]`` (compression positive). The errors that matter for the loss/gain theory are on
the *changes* from the start (ΔZ, Δa_c), since the initial state is copied from the DEM.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import numpy as np

from granfab.errors import InputError

DEFAULT_QUANTITIES = ("Z", "a_c", "eta")


def derived_series(series: Mapping[str, np.ndarray]) -> dict[str, np.ndarray]:
    """Add the quantities metrics and plots use that can be derived from the stored ones."""
    out = {k: np.asarray(v) for k, v in series.items()}
    if "strain" in out:
        out.setdefault("axial_strain", out["strain"][:, 0])
        out.setdefault("volumetric_strain", out["strain"][:, 0] + out["strain"][:, 1])
    if "stress" in out:
        s = out["stress"]
        p = 0.5 * (s[:, 0] + s[:, 1])
        q = np.hypot(0.5 * (s[:, 0] - s[:, 1]), s[:, 2])
        out.setdefault("p", p)
        out.setdefault("q", q)
    if "p" in out and "q" in out:
        with np.errstate(divide="ignore", invalid="ignore"):
            out.setdefault("eta", np.where(out["p"] != 0, out["q"] / out["p"], np.nan))
    return out


def _curve(series: Mapping[str, np.ndarray], x: str, y: str, who: str):
    if x not in series or y not in series:
        missing = x if x not in series else y
        raise InputError(
            f"the {who} series has no {missing!r}", key="quantity", value=missing,
            allowed=", ".join(sorted(series)),
        )
    xs = np.asarray(series[x], dtype=float)
    ys = np.asarray(series[y], dtype=float)
    order = np.argsort(xs, kind="stable")
    return xs[order], ys[order]


def change_errors(
    dem: Mapping[str, np.ndarray],
    model: Mapping[str, np.ndarray],
    at: Sequence[float],
    quantities: Sequence[str] = DEFAULT_QUANTITIES,
    x: str = "axial_strain",
) -> dict[str, dict[str, float]]:
    """Relative error of the model's change from the start against the DEM's, at strains ``at``.

    ``err = (Δy_model - Δy_dem) / Δy_dem`` with ``Δy = y(x) - y(x_0)``: +0.2 means the model
    predicts a change 20 % larger than the DEM's. NaN where the point is outside either curve or
    the DEM change is zero.
    """
    measures = change_error_measures(dem, model, at, quantities, x)
    return {name: m["relative"] for name, m in measures.items()}


def change_error_measures(
    dem: Mapping[str, np.ndarray],
    model: Mapping[str, np.ndarray],
    at: Sequence[float],
    quantities: Sequence[str] = DEFAULT_QUANTITIES,
    x: str = "axial_strain",
) -> dict[str, dict[str, dict[str, float]]]:
    """Three errors of the model's change against the DEM's at strains ``at``, per quantity.

    With ``e = Δy_model - Δy_dem`` (``Δy = y(x) - y(x_0)``):

    * ``relative``: ``e / Δy_dem`` (as :func:`change_errors`; NaN where the DEM change is 0);
    * ``absolute``: ``e`` in the quantity's own unit;
    * ``of_range``: ``e / (max Δy_dem - min Δy_dem)``, the DEM's change range over its whole
      path -- meaningful where the DEM's change passes through zero (a Z that falls and comes
      back, an eta at a reversal), where the relative error blows up.

    Returns ``{quantity: {"relative"|"absolute"|"of_range": {f"{a:.3g}": value}}}``; NaN where
    the point is outside either curve (and ``of_range`` where the DEM never changes).
    """
    dem = derived_series(dem)
    model = derived_series(model)
    out: dict[str, dict[str, dict[str, float]]] = {}
    for name in quantities:
        xd, yd = _curve(dem, x, name, "DEM")
        xm, ym = _curve(model, x, name, "model")
        span = float(np.max(yd) - np.min(yd)) if yd.size else 0.0
        rows: dict[str, dict[str, float]] = {"relative": {}, "absolute": {}, "of_range": {}}
        for a in at:
            key = f"{a:.3g}"
            nan = float("nan")
            if not (xd[0] <= a <= xd[-1] and xm[0] <= a <= xm[-1]):
                rows["relative"][key] = rows["absolute"][key] = rows["of_range"][key] = nan
                continue
            d_dem = float(np.interp(a, xd, yd) - yd[0])
            err = float(np.interp(a, xm, ym) - ym[0]) - d_dem
            rows["relative"][key] = err / d_dem if d_dem != 0 else nan
            rows["absolute"][key] = err
            rows["of_range"][key] = err / span if span > 0 else nan
        out[name] = rows
    return out


def path_errors(
    dem: Mapping[str, np.ndarray],
    model: Mapping[str, np.ndarray],
    quantities: Sequence[str] = DEFAULT_QUANTITIES,
    x: str = "axial_strain",
) -> dict[str, float]:
    """Root-mean-square difference of the changes over the common range, divided by the largest
    DEM change (a path-L2 error, 0 = perfect, 1 = as large as the DEM's own change)."""
    dem = derived_series(dem)
    model = derived_series(model)
    out = {}
    for name in quantities:
        xd, yd = _curve(dem, x, name, "DEM")
        xm, ym = _curve(model, x, name, "model")
        lo, hi = max(xd[0], xm[0]), min(xd[-1], xm[-1])
        sel = (xd >= lo) & (xd <= hi)
        if sel.sum() < 2:
            out[name] = float("nan")
            continue
        d_dem = yd[sel] - yd[0]
        d_mod = np.interp(xd[sel], xm, ym) - ym[0]
        scale = np.max(np.abs(d_dem))
        out[name] = float(np.sqrt(np.mean((d_mod - d_dem) ** 2)) / scale) if scale > 0 else 0.0
    return out
