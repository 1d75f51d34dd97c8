"""Argument values the commands share: comma lists of numbers or words, figure pairs.

Each parser raises :class:`granfab.errors.InputError` naming the option and what it allows.
"""

from __future__ import annotations

import math
from pathlib import Path

from granfab.errors import InputError


def numbers(text: str, key: str, kind=float) -> list:
    """Comma-separated positive finite numbers of ``kind``, e.g. ``"0.4,0.2,0.1"``."""
    try:
        values = [kind(v) for v in text.split(",") if v.strip()]
    except ValueError:
        raise InputError("not a comma-separated list of numbers", key=key, value=text,
                         allowed="e.g. 0.4,0.2,0.1") from None
    if any(not (math.isfinite(v) and v > 0) for v in values):
        raise InputError("values must be positive and finite", key=key, value=text,
                         allowed="positive numbers")
    return values


def words(items: list[str]) -> list[str]:
    """Items given with spaces, commas or both between them."""
    return [w.strip() for item in items for w in item.split(",") if w.strip()]


def floats(items: list[str], key: str, example: str) -> list[float]:
    """Numbers given with spaces, commas or both between them."""
    out = []
    for w in words(items):
        try:
            out.append(float(w))
        except ValueError:
            raise InputError("not a number", key=key, value=w,
                             allowed=f"numbers, e.g. {example}") from None
    return out


def figure_pair(out: Path) -> Path:
    """The PDF beside a PNG output or the PNG beside a PDF one (InputError for others)."""
    if out.suffix.lower() not in (".png", ".pdf"):
        raise InputError("not a name for this figure", key="--out", value=str(out),
                         allowed=".png or .pdf (the other format is written beside it)")
    return out.with_suffix(".pdf" if out.suffix.lower() == ".png" else ".png")
