"""``granfab laws``: list the installed evolution-law plugins, their options and parameters."""

from __future__ import annotations

import json
import math

from granfab.laws import available_laws


def register(sub) -> None:
    p = sub.add_parser("laws", help="list installed evolution-law plugins")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.set_defaults(func=run)


def _bound(x: float) -> float | str:
    """JSON has no infinity: unbounded limits are written as the strings "inf" / "-inf"."""
    return x if math.isfinite(x) else ("inf" if x > 0 else "-inf")


def _used_by_default(cls) -> set[str] | None:
    """Parameters a law uses with its default options, if it says (None: all of them)."""
    try:
        law = cls()
    except Exception:  # a law that needs options: list everything
        return None
    used = getattr(law, "used_parameters", None)
    return set(used()) if callable(used) else None


def run(args) -> int:
    laws = available_laws()
    if args.json:
        payload = {
            name: {
                "description": cls.description,
                "options": dict(getattr(cls, "option_doc", {})),
                "used_with_default_options": sorted(_used_by_default(cls) or
                                                    (p.name for p in cls.parameters)),
                "parameters": {
                    p.name: {"default": _bound(p.default), "unit": p.unit,
                             "lower": _bound(p.lower), "upper": _bound(p.upper), "doc": p.doc}
                    for p in cls.parameters
                },
            }
            for name, cls in laws.items()
        }
        print(json.dumps(payload, allow_nan=False))
        return 0
    for name, cls in laws.items():
        print(f"{name}: {cls.description}")
        for key, doc in getattr(cls, "option_doc", {}).items():
            print(f"    option {key:<21} {doc}")
        used = _used_by_default(cls)
        for p in cls.parameters:
            note = "" if used is None or p.name in used else "  (with other options only)"
            print(f"    {p.name:<14} = {p.default:<10g} [{p.unit}]  in [{p.lower:g}, {p.upper:g}]"
                  f"  {p.doc}{note}")
    return 0
