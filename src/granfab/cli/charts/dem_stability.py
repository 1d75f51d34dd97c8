"""``granfab chart dem-stability SCENE -o FIG.png``: where the DEM's energy balance closes and its
loading stays quasi-static, over time-step safety x damping (PNG and PDF).
"""

from __future__ import annotations

import json
import math
from pathlib import Path

from granfab.cli.arguments import figure_pair, floats
from granfab.cli.outputs import claim_outputs
from granfab.errors import InputError
from granfab.workflow import json_safe

NAME = "dem-stability"
HELP = "where the DEM's energy stays bounded, over time-step safety x damping"


def add_arguments(p) -> None:
    from granfab.compare.dem_stability import DEFAULT_DAMPINGS, DEFAULT_SAFETIES, KINETIC_RATIO

    p.add_argument("scene", help="scene TOML")
    p.add_argument("--safety", nargs="+", default=[",".join(f"{v:g}" for v in DEFAULT_SAFETIES)],
                   metavar="S", help="time-step safety factors, in (0, 1] "
                   f"({','.join(f'{v:g}' for v in DEFAULT_SAFETIES)})")
    p.add_argument("--damping", nargs="+", default=[",".join(f"{v:g}" for v in DEFAULT_DAMPINGS)],
                   metavar="D", help="contact damping, fractions of critical in [0, 1) "
                   f"({','.join(f'{v:g}' for v in DEFAULT_DAMPINGS)})")
    p.add_argument("--energy-tolerance", type=float, default=0.02,
                   help="largest energy residual / energy scale of a bounded run (0.02)")
    p.add_argument("--kinetic-ratio", type=float, default=KINETIC_RATIO,
                   help="largest mean kinetic / elastic energy of a quasi-static loading "
                   f"({KINETIC_RATIO:g})")
    p.add_argument("-o", "--out", required=True,
                   help="figure to write (PNG or PDF; the other format is written beside it)")
    p.add_argument("--json", action="store_true", help="one-line JSON summary last on stdout")


def run(args) -> int:
    from granfab_dem.scene import load_scene

    from granfab.compare.dem_stability import check_grid, dem_stability, plot_dem_stability

    out = Path(args.out)
    twin = figure_pair(out)
    claim_outputs([(out, "figure"), (twin, "figure")], inputs=(args.scene,))
    safeties = check_grid(floats(args.safety, "--safety", "0.15,0.4"), "--safety", 1.0, True,
                          zero=False)
    dampings = check_grid(floats(args.damping, "--damping", "0,0.1"), "--damping", 1.0, False)
    for key, v in (("--energy-tolerance", args.energy_tolerance),
                   ("--kinetic-ratio", args.kinetic_ratio)):
        if not (v > 0 and math.isfinite(v)):
            raise InputError("must be a positive number", key=key, value=v, allowed="> 0")
    scene = load_scene(args.scene)
    smap = dem_stability(scene, safeties, dampings, args.energy_tolerance, args.kinetic_ratio)
    files = plot_dem_stability(smap, out, title=f"DEM stability: {Path(args.scene).name}")
    if args.json:
        print(json.dumps(json_safe({"figure": [str(f) for f in files], **smap})))
        return 0
    from granfab.cli.tables import table

    print(table(["safety", "damping", "outcome", "energy drift", "kinetic ratio", "steps"],
                [[c["safety"], c["damping"], c["outcome"], c["energy_drift"],
                  c["kinetic_ratio"], c["steps"]] for c in smap["cells"]]))
    for c in smap["cells"]:
        if c["outcome"] != "bounded":
            print(f"safety {c['safety']:g}, damping {c['damping']:g}: {c['outcome']}: "
                  f"{c['reason']}")
    print("wrote " + ", ".join(str(f) for f in files))
    return 0
