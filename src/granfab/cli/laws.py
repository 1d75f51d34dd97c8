"""``granfab laws``: list the installed evolution-law plugins and their parameters."""

from __future__ import annotations

import json

from granfab.laws import available_laws


def register(sub) -> None:
    p = sub.add_parser("laws", help="list installed evolution-law plugins")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.set_defaults(func=run)


def run(args) -> int:
    laws = available_laws()
    if args.json:
        payload = {
            name: {
                "description": cls.description,
                "parameters": {
                    p.name: {"default": p.default, "unit": p.unit, "lower": p.lower,
                             "upper": p.upper, "doc": p.doc}
                    for p in cls.parameters
                },
            }
            for name, cls in laws.items()
        }
        print(json.dumps(payload, allow_nan=False, default=str))
        return 0
    for name, cls in laws.items():
        print(f"{name}: {cls.description}")
        for p in cls.parameters:
            print(f"    {p.name:<12} = {p.default:<12g} [{p.unit}]  in [{p.lower:g}, {p.upper:g}]"
                  f"  {p.doc}")
    return 0
