"""A card's ``[tables]``: parameters tabulated over one or more other parameters.

One abscissa (a material's functions of friction)::

    [tables]
    over = "mu"
    mu = [0.1, 0.3, 0.5, 0.8]          # strictly increasing
    M = [0.27, 0.36, 0.39, 0.40]
    M_sd = [0.01, 0.02, 0.01, 0.01]    # "<name>_sd": the column's uncertainty (kept, not used)

Several abscissae (functions of friction and stiffness), one row per point of a full grid::

    [tables]
    over = ["mu", "kappa"]
    log = ["kappa"]                    # optional: abscissae interpolated in their logarithm
    mu = [0.1, 0.1, 0.3, 0.3]
    kappa = [1.0e3, 1.0e4, 1.0e3, 1.0e4]
    Z_cs = [3.6, 3.4, 3.3, 3.0]

Interpolation is linear between grid points along each abscissa (multilinear on the grid), in
``log(x)`` for an abscissa named in ``log``. A point outside the grid is an error naming the
abscissa and its range, unless extrapolation is asked for: then the end segments are continued.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any

import numpy as np

from granfab.errors import InputError

KEYS = ("over", "log")


def abscissae(tables: Mapping[str, Any]) -> tuple[str, ...]:
    """The names the table's columns are functions of (``over``, one name or a list)."""
    over = tables["over"]
    return (over,) if isinstance(over, str) else tuple(over)


def check_tables(raw: Mapping[str, Any], parameters: Mapping[str, Any],
                 source: str) -> dict[str, Any]:
    """Validate a ``[tables]`` table (module docstring); columns become tuples of floats. That
    the column names are parameters of the law is checked when the card is built."""
    if not raw:
        return {}
    over = raw.get("over")
    names = [over] if isinstance(over, str) else over
    if (not isinstance(names, list) or not names or len(set(names)) != len(names)
            or any(not isinstance(n, str) or n not in raw or n in KEYS for n in names)):
        raise InputError("[tables] needs 'over', the name (or list of names) of the columns the "
                         "others are functions of", key="tables.over", value=over,
                         allowed="parameter names that are also columns", source=source)
    log = raw.get("log", [])
    if not isinstance(log, list) or any(n not in names for n in log):
        raise InputError("'log' lists abscissae interpolated in their logarithm",
                         key="tables.log", value=log, allowed=f"a list of names among {names}",
                         source=source)
    out: dict[str, Any] = {"over": over if isinstance(over, str) else tuple(over)}
    if log:
        out["log"] = tuple(log)
    n = None
    for key, col in raw.items():
        if key in KEYS:
            continue
        if (not isinstance(col, list) or not col
                or any(isinstance(v, bool) or not isinstance(v, int | float) or not finite_number(v)
                       for v in col)):
            raise InputError("a table column is a list of finite numbers", key=f"tables.{key}",
                             value=col, allowed="[x1, x2, ...]", source=source)
        if n is not None and len(col) != n:
            raise InputError("every table column has as many rows as the others",
                             key=f"tables.{key}", value=len(col), allowed=f"{n} rows",
                             source=source)
        n = len(col)
        if key in parameters and key not in names:
            raise InputError("given both in [parameters] and in [tables]",
                             key=f"tables.{key}", value=col, allowed="one of the two",
                             source=source)
        out[key] = tuple(float(v) for v in col)
    for key in out:
        if key.endswith("_sd") and key[:-3] not in out:
            raise InputError("an uncertainty column without its column", key=f"tables.{key}",
                             value=out[key], allowed=f"a column {key[:-3]!r} beside it",
                             source=source)
    for name in log:
        if min(out[name]) <= 0.0:
            raise InputError("an abscissa interpolated in its logarithm must be positive",
                             key=f"tables.{name}", value=list(out[name]),
                             allowed="numbers > 0", source=source)
    if len(names) == 1:
        xs = np.asarray(out[names[0]])
        if np.any(np.diff(xs) <= 0.0):
            raise InputError("the table's abscissa must increase strictly",
                             key=f"tables.{names[0]}", value=list(xs),
                             allowed="increasing numbers", source=source)
        return out
    points = list(zip(*(out[m] for m in names)))
    grid = [sorted(set(out[m])) for m in names]
    if len(set(points)) != len(points) or len(points) != math.prod(len(g) for g in grid):
        raise InputError("the rows of a table over several abscissae are the points of a full "
                         "grid, each once", key=f"tables.{names[0]}", value=len(points),
                         allowed=f"{math.prod(len(g) for g in grid)} distinct rows "
                                 f"({' x '.join(str(len(g)) for g in grid)})", source=source)
    return out


def interpolate_tables(tables: Mapping[str, Any], at: Mapping[str, float] | float,
                       extrapolate: bool = False, source: str | None = None
                       ) -> dict[str, float]:
    """The columns of a ``[tables]`` mapping at the point ``at`` (abscissa name -> value; a
    bare number for a table over one abscissa): multilinear on the grid, the end segments
    continued with ``extrapolate``, else an InputError outside (module docstring)."""
    names = abscissae(tables)
    if not isinstance(at, Mapping):
        if len(names) != 1:
            raise TypeError(f"a table over {names} is read at a mapping of values")
        at = {names[0]: at}
    log = set(tables.get("log", ()))
    axes = []
    for name in names:
        grid = np.asarray(sorted(set(tables[name])), float)
        x = float(at[name])
        if not extrapolate and not (grid[0] - 1e-12 * abs(grid[0]) <= x
                                    <= grid[-1] + 1e-12 * abs(grid[-1])):
            raise InputError(f"{name} lies outside the range the card's tables were measured "
                             "over", key=f"parameters.{name}", value=x,
                             allowed=f"[{grid[0]:g}, {grid[-1]:g}] (or extrapolate)",
                             source=source)
        if name in log and not x > 0.0:
            raise InputError(f"{name} must be positive: the card's tables are interpolated in "
                             "its logarithm", key=f"parameters.{name}", value=x,
                             allowed="numbers > 0", source=source)
        axes.append(_bracket(grid, x, name in log))
    rows = {p: k for k, p in enumerate(zip(*(tables[m] for m in names)))}
    out = {}
    for column, values in tables.items():
        if column in KEYS or column in names or column.endswith("_sd"):
            continue
        out[column] = float(_along(axes, values, rows, ()))
    return out


def _bracket(grid: np.ndarray, x: float, logarithmic: bool) -> tuple[float, float, float, float]:
    """(low, high, num, den): ``x`` lies the fraction num / den of the way from the grid value
    ``low`` to its neighbour ``high`` (on the end segment beyond the grid)."""
    if len(grid) == 1:
        return float(grid[0]), float(grid[0]), 0.0, 1.0
    i = int(np.clip(np.searchsorted(grid, x) - 1, 0, len(grid) - 2))
    lo, hi = float(grid[i]), float(grid[i + 1])
    if logarithmic:
        return lo, hi, math.log(x / lo), math.log(hi / lo)
    return lo, hi, x - lo, hi - lo


def _along(axes: list, values: tuple, rows: dict, point: tuple) -> float:
    """The column ``values`` interpolated along the remaining ``axes`` at ``point``'s corner
    (one axis at a time: low + (high - low) num / den)."""
    if len(point) == len(axes):
        return values[rows[point]]
    lo, hi, num, den = axes[len(point)]
    low = _along(axes, values, rows, point + (lo,))
    if num == 0.0:
        return low
    high = _along(axes, values, rows, point + (hi,))
    return low + (high - low) * num / den


def finite_number(v: int | float) -> bool:
    """Whether a parsed TOML number is finite (a huge integer is not)."""
    try:
        return math.isfinite(float(v))
    except OverflowError:  # a TOML integer with hundreds of digits
        return False
