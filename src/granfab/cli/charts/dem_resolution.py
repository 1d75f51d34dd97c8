"""``granfab chart dem-resolution SCENE -o FIG.png``: cost against error of the DEM for time-step
safety, inertial number and particle count, against the finest setting and a second seed's
noise floor.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

from granfab.cli.arguments import numbers
from granfab.cli.outputs import claim_output
from granfab.workflow import json_safe

NAME = "dem-resolution"
HELP = "cost against error of the DEM for time step, rate and size"


def add_arguments(p) -> None:
    p.add_argument("scene", help="scene TOML")
    p.add_argument("-o", "--out", required=True, help="figure to write (PNG)")
    p.add_argument("--safety", default="0.4,0.2,0.1",
                   help="time-step safety factors, comma separated (0.4,0.2,0.1)")
    p.add_argument("--inertial", default="1e-3,3e-4",
                   help="inertial numbers, comma separated, besides the scene's (1e-3,3e-4)")
    p.add_argument("--n", default="", help="particle counts, comma separated (none)")
    p.add_argument("--check-strain", type=float, default=1e-3,
                   help="axial strain at which Z, a_c and eta are compared (1e-3)")
    p.add_argument("--tolerance", type=float, default=0.05,
                   help="report the cheapest setting with an error below this (0.05)")
    p.add_argument("--json", action="store_true", help="one-line JSON summary last on stdout")


def _sweep_progress(total: int, what: str):
    """A callback printing one line on stderr per finished run of a sweep (a sweep of large
    scenes runs for many minutes): runs done, elapsed time, and an estimate of the rest."""
    import time

    t0 = time.perf_counter()
    print(f"granfab chart dem-resolution: {total} runs of {what}", file=sys.stderr, flush=True)

    def say(done: int, _n, label: str) -> None:
        spent = time.perf_counter() - t0
        left = spent / done * (total - done)
        print(f"granfab chart dem-resolution: {done}/{total} runs done ({label}), {spent:.0f} s"
              f" so far, about {left:.0f} s to go", file=sys.stderr, flush=True)

    return say


def run(args) -> int:
    from granfab_dem.resolution import resolution_sweep
    from granfab_dem.scene import load_scene, parse_scene

    from granfab.compare.dem_resolution import (
        noise_floor,
        plot_dem_resolution,
        recommendation,
        resolution_errors,
    )

    claim_output(args.out, "figure", inputs=(args.scene,))
    scene = load_scene(args.scene)
    safeties = sorted(numbers(args.safety, "--safety"))
    inertial = sorted(numbers(args.inertial, "--inertial"))
    sizes = numbers(args.n, "--n", int)
    base_i = scene.loading.inertial_number
    finest_i = min([base_i, *inertial])
    settings = [{"engine.dt_safety": safeties[0], "loading.inertial_number": finest_i}]
    settings += [{"engine.dt_safety": s} for s in safeties[1:]]
    settings += [{"loading.inertial_number": i} for i in inertial if i != finest_i]
    settings += [{"particles.n": n} for n in sizes]
    other = parse_scene(scene.text, source=scene.source, seed=scene.seed + 1)
    n_runs = len(settings) + 1
    say = _sweep_progress(n_runs, f"{scene.particles.n} disks to eps_a = "
                          f"{scene.loading.axial_strain:g}")
    swept = resolution_sweep(scene, settings, check_strain=args.check_strain, progress=say)
    noise = resolution_sweep(other, settings[:1], check_strain=args.check_strain,
                             progress=lambda k, n, what: say(len(settings) + k, n_runs,
                                                             f"noise floor, seed {other.seed}"))
    rows = resolution_errors(swept, noise={**noise[0], "seed": other.seed})
    plot_dem_resolution(rows, args.out, title=f"DEM resolution: {Path(args.scene).name}",
                        tolerance=args.tolerance)
    pick, why = recommendation(rows, args.tolerance)
    if args.json:
        print(json.dumps(json_safe({"figure": args.out, "tolerance": args.tolerance,
                                  "noise_floor": noise_floor(rows), "cheapest": pick,
                                  "recommendation": why, "rows": rows})))
    else:
        from granfab.cli.tables import cell, table

        print(table(["setting", "seconds", "steps", "error", "reference"],
                    [[cell(r["setting"]) + (f" (seed {r['seed']})" if r.get("noise_row") else ""),
                      r["seconds"], r["steps"], r["error"], r["reference"]] for r in rows]))
        print(f"noise floor (the finest on seed {other.seed}): {noise_floor(rows):.3g}")
        print(f"cheapest within {args.tolerance:g}: {why}")
        print(f"wrote {args.out}")
    return 0
