"""Results on standard output as aligned text tables (never a raw Python dict or list).

:func:`table` lines up columns (numbers right-aligned, text left-aligned); :func:`cell` formats
one value (floats with 4 significant figures, NaN/None as "-", a mapping as ``k=v`` pairs).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import Any


def cell(value: Any) -> str:
    """One value as table text."""
    if value is None:
        return "-"
    if isinstance(value, bool):
        return "yes" if value else "no"
    if isinstance(value, float):
        return "-" if not math.isfinite(value) else f"{value:.4g}"
    if isinstance(value, Mapping):
        return ", ".join(f"{k}={cell(v)}" for k, v in value.items())
    if isinstance(value, list | tuple):
        return ", ".join(cell(v) for v in value)
    if hasattr(value, "item") and callable(value.item):  # numpy scalars
        return cell(value.item())
    return str(value)


def _numeric(value: Any) -> bool:
    return isinstance(value, int | float) and not isinstance(value, bool) or (
        hasattr(value, "dtype") and getattr(value.dtype, "kind", "") in "iuf")


def table(headers: Sequence[str], rows: Sequence[Sequence[Any]]) -> str:
    """The rows under the headers, columns padded to a common width (two spaces apart)."""
    text = [[cell(v) for v in row] for row in rows]
    widths = [max([len(h), *(len(r[k]) for r in text)]) for k, h in enumerate(headers)]
    right = [bool(rows) and all(_numeric(r[k]) or r[k] is None for r in rows)
             for k in range(len(headers))]

    def line(items: Sequence[str]) -> str:
        return "  ".join(s.rjust(w) if r else s.ljust(w)
                         for s, w, r in zip(items, widths, right, strict=True)).rstrip()

    return "\n".join([line(list(headers)), line(["-" * w for w in widths]),
                      *(line(r) for r in text)])
