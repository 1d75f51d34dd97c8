"""The engine against LAMMPS on the full validation case (to eps_a = 1e-2); prints ONE JSON line.

Usage::

    NUMBA_NUM_THREADS=1 python benchmarks/lammps_validation.py [--relative-velocity peculiar]
        [--friction-cap absolute] [--out RUN.h5]

Runs ``dem/validation/lammps_biaxial_n4000/scene.toml`` (LAMMPS's conventions unless the
options change them) and holds the run against LAMMPS's rows (engineering strain, axes
swapped on import): row by row up to 1e-3 (criteria |dZ| <= 0.03, |d(q/p)| <= 0.01) and by the
rms over the rows past 1e-3 (Z <= 0.035, q/p <= 0.015), where two codes' trajectories have
decorrelated into different realisations of the same material. The JSON line has the largest
row differences below the split, the rms (and largest) above it, ``passed`` (the four criteria;
meaningful for the LAMMPS conventions), the energy residual at the end relative to the boundary
work, the wall time of the run (numba compilation included when the cache is cold) and the
date, git revision and machine. ``--out`` keeps the run file (else a temporary one).
"""

from __future__ import annotations

import argparse
import datetime
import json
import platform
import sys
import tempfile
import time
from dataclasses import replace
from pathlib import Path

from _provenance import git_rev  # benchmarks/_provenance.py, beside this script

ROOT = Path(__file__).resolve().parents[1]
CASE = ROOT / "dem" / "validation" / "lammps_biaxial_n4000"
SPLIT = 1e-3
ROW_LIMITS = {"Z": 0.03, "q_over_p": 0.01}  # every row up to SPLIT
RMS_LIMITS = {"Z": 0.035, "q_over_p": 0.015}  # rms over the rows past SPLIT


def measure(relative_velocity: str, friction_cap: str, out: Path) -> dict:
    from granfab_dem.runfile import open_run
    from granfab_dem.runner import run_scene
    from granfab_dem.scene import load_scene

    from granfab.compare.peer import compare_curves, read_peer_curve, run_curve

    scene = load_scene(CASE / "scene.toml")
    scene = replace(scene, contact=replace(scene.contact, relative_velocity=relative_velocity,
                                           friction_cap=friction_cap))
    t0 = time.perf_counter()
    sim, _ = run_scene(scene, out)
    wall = time.perf_counter() - t0
    cmp = compare_curves(run_curve(out, "engineering"),
                         read_peer_curve(CASE / "lammps_biaxial.csv"), ["Z", "q_over_p"],
                         split=SPLIT)
    s = cmp.summary()
    with open_run(out) as r:
        W = float(r.series("work_boundary")[-1])
        resid = float(r.series("energy_residual")[-1])
    passed = (all(s["below"][q]["max_abs"] <= lim for q, lim in ROW_LIMITS.items())
              and all(s["above"][q]["rms"] <= lim for q, lim in RMS_LIMITS.items()))
    return {
        "relative_velocity": relative_velocity, "friction_cap": friction_cap,
        "strain_max": s["strain_max"], "rows_below": s["below"]["Z"]["rows"],
        "rows_above": s["above"]["Z"]["rows"],
        "max_abs_dZ_below": s["below"]["Z"]["max_abs"],
        "max_abs_dqp_below": s["below"]["q_over_p"]["max_abs"],
        "rms_dZ_above": s["above"]["Z"]["rms"], "rms_dqp_above": s["above"]["q_over_p"]["rms"],
        "max_abs_dZ_above": s["above"]["Z"]["max_abs"],
        "max_abs_dqp_above": s["above"]["q_over_p"]["max_abs"],
        "passed": bool(passed), "energy_residual_over_work": resid / W, "steps": sim.step_count,
        "wall_s": wall,
    }


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n", 1)[0])
    ap.add_argument("--relative-velocity", choices=("peculiar", "total"), default="peculiar")
    ap.add_argument("--friction-cap", choices=("absolute", "positive"), default="absolute")
    ap.add_argument("--out", type=Path, default=None, help="keep the run file here")
    args = ap.parse_args(argv)
    with tempfile.TemporaryDirectory() as tmp:
        out = args.out or Path(tmp) / "run.h5"
        result = measure(args.relative_velocity, args.friction_cap, out)
    result.update(date=datetime.datetime.now(datetime.UTC).isoformat(timespec="seconds"),
                  git=git_rev(), machine=platform.node(), python=platform.python_version())
    print(json.dumps(result, allow_nan=False))
    return 0


if __name__ == "__main__":
    sys.exit(main())
