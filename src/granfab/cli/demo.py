"""``granfab demo``: the main job on the bundled default scene, end to end.

The steps are :func:`granfab.workflow.run_demo`'s (docs/tutorial.md goes through them one
command at a time); this module checks the output folder, runs them and prints the closing
lines. Everything lands in ``--out`` (default ``granfab-demo/``) with a ``summary.json``.
"""

from __future__ import annotations

import sys
from pathlib import Path

from granfab.cli.outputs import claim_outputs
from granfab.errors import InputError

DEFAULT_OUT = "granfab-demo"


def register(sub) -> None:
    p = sub.add_parser("demo", help="prepare, run the DEM, calibrate, drive, compare")
    p.add_argument("--out", default=DEFAULT_OUT, help=f"output folder (default {DEFAULT_OUT}/)")
    p.add_argument("--quick", action="store_true",
                   help="the bundled demo_quick.toml: 150 disks to 1.2e-3 (a smoke test; "
                   "the physics is noisier)")
    p.add_argument("--scene", default=None, help="another scene instead of the bundled demo")
    p.add_argument("--seed", type=int, default=None, help="override the scene's seed")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.set_defaults(func=run)


def _say(text: str) -> None:
    print(f"granfab demo: {text}", flush=True)


def run(args) -> int:
    from granfab.cli.tables import cell
    from granfab.workflow import bundled_scene, run_demo
    from granfab.workflow.demo import RESULT_FILES

    out = Path(args.out)
    if out.exists() and not out.is_dir():
        raise InputError("not a folder", key="--out", value=str(out), allowed="a folder path")
    if args.scene:
        scene_file = Path(args.scene)
    else:
        scene_file = bundled_scene("demo_quick.toml" if args.quick else "demo.toml")
    if out.is_dir():
        claim_outputs([(out / name, kind) for name, kind in RESULT_FILES],
                      inputs=(scene_file,))
    summary = run_demo(scene_file, out, quick=args.quick, seed=args.seed,
                       progress=not args.no_progress and sys.stderr.isatty(), say=_say)
    for label, m in summary["metrics"].items():
        dz = m["change_error"]["Z"].get("0.001")
        da = m["change_error"]["a_c"].get("0.001")
        _say(f"   {label}: error of dZ {dz:+.0%}, of da_c {da:+.0%} at eps_a = 1e-3"
             if dz == dz and da == da else f"   {label}: path errors {cell(m['path_error'])}")
    _say(f"done in {summary['seconds']:.0f} s; results in {out}/ (summary.json, compare.png, "
         "contacts.png, work_precision.png, card.toml, run.h5, drive_*.h5)")
    return 0
