"""``granfab ensemble SCENE --samples K [--seed S] [--scheduler ADDRESS] [--resume] -o OUT.h5``.

Runs K seeds of a scene (:mod:`granfab.ensemble`), one after the other here or on a dask
cluster, and writes the ensemble file; each sample's run file goes to ``OUT.samples/``. A line
per finished sample on standard output; ``--json`` ends with one JSON object.
"""

from __future__ import annotations

import json
import shlex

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

    from granfab.compiling import engine_notice
    from granfab.ensemble import run_ensemble

    def say(text: str) -> None:
        if not args.no_progress:
            print(f"granfab ensemble: {text}", flush=True)

    engine_notice()
    claim_output(args.out, "ensemble", inputs=(args.scene,))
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
    print(f"{args.out}: {len(statuses)} samples (seeds {ens.seeds[0]}..{ens.seeds[-1]}), "
          f"{statuses.count('complete')} complete; at the last common output Z = {z:.4g} "
          f"+- {dz:.2g}, a_c = {a:.4g} +- {da:.2g}")
    if args.json:  # NaN (one sample has no spread) as null: the line stays strict JSON
        num = {k: (v if np.isfinite(v) else None)
               for k, v in (("Z_mean", z), ("Z_std", dz), ("a_c_mean", a), ("a_c_std", da))}
        print(json.dumps({"out": str(args.out), "seeds": ens.seeds, "statuses": statuses,
                          **num}))
    return 0 if all(s == "complete" for s in statuses) else 3
