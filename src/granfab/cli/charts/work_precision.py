"""``granfab chart work-precision CARD PATH -o FIG.png``: cost against error of every
integrator along a path, the failures listed, the cheapest setting within ``--tolerance``;
``--until`` cuts the path short at an axial strain.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

from granfab.cli.outputs import claim_output
from granfab.errors import InputError
from granfab.workflow import json_safe, work_precision_chart

NAME = "work-precision"
HELP = "cost against error for every integrator"


def add_arguments(p) -> None:
    p.add_argument("card", help="model card TOML")
    p.add_argument("path", help="load path TOML, CSV or DEM run file")
    p.add_argument("-o", "--out", required=True, help="figure to write (PNG)")
    p.add_argument("--tolerance", type=float, default=1e-4,
                   help="report the cheapest setting with an end error below this (1e-4)")
    p.add_argument("--repeats", type=int, default=3, help="timed repeats per setting (3)")
    p.add_argument("--until", type=float, default=None, metavar="STRAIN",
                   help="cut the path short where the axial strain reaches STRAIN")
    p.add_argument("--json", action="store_true", help="one-line JSON summary last on stdout")


def run(args) -> int:
    from granfab.config import load_card
    from granfab.driver.card import bind
    from granfab.driver.paths import resolve_path, until_axial_strain

    claim_output(args.out, "figure", inputs=(args.card, args.path))
    if not (args.tolerance > 0 and math.isfinite(args.tolerance)):
        raise InputError("must be a positive number", key="--tolerance", value=args.tolerance,
                         allowed="> 0")
    mc = load_card(args.card)
    law, params, y0 = mc.build()
    path = resolve_path(args.path)
    if args.until is not None:
        path = until_axial_strain(path, args.until)
    wp, pick = work_precision_chart(bind(law, params, y0), path, args.out,
                                    title=f"{mc.law} on {Path(args.path).name}",
                                    tolerance=args.tolerance, repeats=args.repeats)
    if args.json:
        print(json.dumps(json_safe({"figure": args.out, "tolerance": args.tolerance,
                                    "cheapest": pick, **wp.as_dict()})))
    else:
        from granfab.cli.tables import cell, table

        print(table(["method", "steps", "rtol", "seconds", "n_rhs", "n_rejected", "error",
                     "stiff"],
                    [[p["method"], p.get("steps"), p.get("rtol"), p["seconds"], p["n_rhs"],
                      p["n_rejected"], p["error"], p["stiff"]] for p in wp.points]))
        for o in wp.omissions:
            print(f"omitted: {o['method']}: {o['reason']}")
        print(f"cheapest within {args.tolerance:g}: {cell(pick) if pick else 'none'}")
        print(f"wrote {args.out}")
    return 0
