"""``granfab ensemble SCENE --samples K [--seed S] [--scheduler ADDRESS] [--resume] -o OUT.h5
[--figure FIG.png]``.

Runs K seeds of a scene (:mod:`granfab.ensemble`), one after the other here or on a dask
cluster, and writes the ensemble file; each sample's run file goes to ``OUT.samples/``. A line
per finished sample on standard output, then the final Z and a_c as the mean with the samples'
standard deviation and the standard error of the mean; ``--figure`` draws the samples, the mean
and its band; ``--json`` ends with one JSON object.
"""

from __future__ import annotations

import json
import shlex
from pathlib import Path

import numpy as np

from granfab.cli.outputs import claim_output


def register(sub) -> None:
    p = sub.add_parser("ensemble", help="K DEM samples of one scene (seeds S .. S+K-1)")
    p.add_argument("scene")
    p.add_argument("--samples", type=int, required=True, help="number of samples K >= 1")
    p.add_argument("--seed", type=int, default=None, help="first seed (default: the scene's)")
    p.add_argument("--scheduler", default=None,
                   help="address of a dask.distributed scheduler (needs granfab[dask])")
    p.add_argument("-o", "--out", required=True, help="ensemble file (.h5)")
    p.add_argument("--resume", action="store_true",
                   help="keep samples whose run files are already complete (same scene, seed)")
    p.add_argument("--figure", default=None, metavar="FIG.png",
                   help="draw the samples, their mean and its standard-error band")
    p.add_argument("--json", action="store_true")
    p.add_argument("--no-progress", action="store_true")
    p.set_defaults(func=run)


def _final(ens, name: str) -> tuple[float, float]:
    """(mean, std) of a scalar series at the last row every sample reached."""
    full = np.flatnonzero(ens.count == len(ens.seeds))
    if name not in ens.mean or full.size == 0:
        return float("nan"), float("nan")
    k = int(full[-1])
    return float(ens.mean[name][k]), float(ens.std[name][k])


def run(args) -> int:
    from granfab_dem.interrupts import Interrupted
    from granfab_dem.scene import load_scene

    from granfab.compiling import engine_notice
    from granfab.ensemble import run_ensemble, spread_text

    def say(text: str) -> None:
        if not args.no_progress:
            print(f"granfab ensemble: {text}", flush=True)

    claim_output(args.out, "ensemble", inputs=(args.scene,))
    engine_notice(load_scene(args.scene).contact.law)
    if args.figure:
        claim_output(args.figure, "figure", inputs=(args.scene, args.out), key="--figure")
    try:
        ens = run_ensemble(args.scene, args.samples, args.out, seed=args.seed,
                           scheduler=args.scheduler, resume=args.resume, progress=say)
    except Interrupted as exc:  # finished samples are kept; a checkpointed one continues
        words = ["granfab", "ensemble", args.scene, "--samples", str(args.samples)]
        for flag, value in (("--seed", args.seed), ("--scheduler", args.scheduler)):
            if value is not None:
                words += [flag, str(value)]
        hint = (("resume with: " if exc.resumable else "keep the finished samples with: ")
                + shlex.join([*words, "-o", args.out, "--resume"]))
        raise Interrupted(exc.where, exc.checkpoint, exc.signum, hint=hint) from None
    z, dz = _final(ens, "Z")
    a, da = _final(ens, "a_c")
    statuses = ens.statuses
    n = len(ens.seeds)
    print(f"{args.out}: {len(statuses)} samples (seeds {ens.seeds[0]}..{ens.seeds[-1]}), "
          f"{statuses.count('complete')} complete; at the last common output "
          f"Z = {spread_text(z, dz, n)}, a_c = {spread_text(a, da, n)}")
    if args.figure:
        from granfab.compare.plots import plot_ensemble

        plot_ensemble(ens, args.figure, title=f"ensemble of {Path(args.scene).stem}: {n} seeds")
        print(f"wrote {args.figure}")
    if args.json:  # NaN (one sample has no spread) as null: the line stays strict JSON
        se = {k: v / np.sqrt(n) for k, v in (("Z_se", dz), ("a_c_se", da))}
        num = {k: (v if np.isfinite(v) else None)
               for k, v in (("Z_mean", z), ("Z_std", dz), ("a_c_mean", a), ("a_c_std", da),
                            *se.items())}
        print(json.dumps({"out": str(args.out), "seeds": ens.seeds, "statuses": statuses,
                          **num}))
    return 0 if all(s == "complete" for s in statuses) else 3
