"""``granfab drive CARD PATH -o DRIVE.h5``: follow a load path with a model card.

PATH is a path TOML, a CSV table or a DEM run file; a run's path is followed with ``--control
run`` (default: the run's own control, measured axial strain imposed and the lateral stress held,
as the DEM did) or ``--control measured`` (every measured strain and stress imposed, as
calibration drives the law). On a numerical failure the drive file is
still written up to the failed step, a replayable case file ``DRIVE.case.json`` is written
beside it, and the exit status is 3. ``--replay CASE`` reruns the failed step of a case file.
With ``--json`` the last line of standard output is one JSON object.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

from granfab.cli.outputs import claim_output
from granfab.errors import InputError, UnstableError


def register(sub) -> None:
    p = sub.add_parser("drive", help="follow a load path with a model card (material point)")
    p.add_argument("card", nargs="?", help="model card TOML")
    p.add_argument("path", nargs="?", help="load path TOML, CSV table or DEM run file")
    p.add_argument("-o", "--out", help="drive file to write (HDF5)")
    p.add_argument("--integrator", default=None,
                   help="forward_euler, heun, rk4, adaptive, backward_euler, reference "
                        "(default: the law's own, rk4 but for loss_gain_cs: adaptive with rtol "
                        "1e-4; with --replay: the case's)")
    p.add_argument("--rtol", type=float, default=None, help="tolerance (adaptive, reference)")
    p.add_argument("--steps", type=int, default=None, help="steps per segment (overrides)")
    p.add_argument("--dense", action="store_true",
                   help="adaptive: substeps may span path steps (rows from the dense output)")
    p.add_argument("--control", choices=("run", "measured"), default=None,
                   help="for a DEM run file as PATH: run (default; axial strain imposed, lateral "
                        "stress held) or measured (all measured strains and stresses imposed)")
    p.add_argument("--extrapolate", action="store_true",
                   help="let a card's tabulated parameters leave their measured range (a run's "
                        "friction outside the card's tables): a warning, not an error")
    p.add_argument("--json", action="store_true", help="one-line JSON summary last on stdout")
    p.add_argument("--replay", metavar="CASE", help="rerun the failed step of a case file")
    p.add_argument("--no-progress", action="store_true", help="no progress lines on stderr")
    p.set_defaults(func=run)


def _say(args, text: str) -> None:
    if not args.no_progress and sys.stderr.isatty():
        print(f"granfab drive: {text}", file=sys.stderr, flush=True)


def _summary(res, out: str | None) -> dict:
    series = res.series()
    final = {k: float(series[k][-1]) for k in ("p", "q", "eta", "Z", "a_c") if k in series}
    return {
        "status": res.status.name.lower() if hasattr(res.status, "name") else int(res.status),
        "message": res.message,
        "law": res.law.name,
        "integrator": res.integrator.name,
        "rows": int(len(res.y)),
        "final": final,
        "strain": [float(v) for v in res.y[-1, 0:3]],
        "stress": [float(v) for v in res.y[-1, 3:6]],
        "counters": {k: int(v) for k, v in res.counters.items()},
        "stiff": bool(res.stiff),
        "compile_seconds": round(res.compile_seconds, 4),
        "run_seconds": res.run_seconds,
        "out": out,
        "case_file": res.extra.get("case_file"),
    }


def _replay(args) -> int:
    from granfab.driver.replay import replay_case

    res = replay_case(args.replay, integrator=args.integrator)
    summary = _summary(res, None)
    if args.json:
        print(json.dumps(summary, allow_nan=True))
    else:
        print(f"replay of {args.replay}: {res.status.name.lower()}: {res.message}")
    if not res.success:
        raise UnstableError(res.message, step=res.failed_step, method=res.integrator.name)
    return 0


def _for_run(card, run_file, extrapolate, for_run):
    """``for_run``, with a warning on stderr when extrapolating outside the card's tables."""
    try:
        return for_run(card, run_file)
    except InputError as exc:
        if not extrapolate or "outside the range" not in str(exc):
            raise
        print(f"granfab drive: warning: extrapolating: {exc}", file=sys.stderr)
        return for_run(card, run_file, extrapolate=True)


def run(args) -> int:
    if args.replay:
        return _replay(args)
    if not args.card or not args.path:
        raise InputError("needs CARD and PATH (or --replay CASE)", key="arguments",
                         value=[args.card, args.path], allowed="granfab drive CARD PATH -o OUT")
    if not args.out:
        raise InputError("needs an output file", key="-o", value=None, allowed="-o DRIVE.h5")
    from granfab.driver.card import for_run, load_card
    from granfab.driver.paths import is_hdf5, resolve_path
    from granfab.workflow import drive_to_file

    if args.steps is not None and args.steps < 1:
        raise InputError("must be a whole number of steps", key="--steps", value=args.steps,
                         allowed="an integer >= 1")
    claim_output(args.out, "drive", inputs=(args.card, args.path))
    card = load_card(args.card)
    is_run = is_hdf5(Path(args.path))
    if args.control is not None and not is_run:
        raise InputError("only for a DEM run file as PATH", key="--control", value=args.control,
                         allowed="a run file (.h5), or no --control")
    path = resolve_path(args.path, control=(args.control or "run") if is_run else None)
    if is_run:  # a law that describes a material takes the run's scene and initial state
        card = _for_run(card, args.path, args.extrapolate, for_run)
    out = Path(args.out)
    case = out.with_name(out.name + ".case.json")
    shown = args.integrator or card.law.default_integrator
    _say(args, f"{card.law.name} along {path.name!r} with {shown} (compiling on first use)")
    extra = {"dense_output": True} if args.dense else {}
    res, failure = drive_to_file(card, path, out, args.integrator,
                                 card_text=card.text, path_text=path.text or Path(args.path).name,
                                 rtol=args.rtol, steps=args.steps, case_file=str(case), **extra)
    _say(args, f"{len(res.y)} rows, {res.counters['n_rhs']} rate evaluations, "
               f"{res.run_seconds:.3g} s (+{res.compile_seconds:.3g} s compile/load) -> {out}")
    summary = _summary(res, str(out))
    if args.json:
        print(json.dumps(summary, allow_nan=True))
    elif failure is None:
        print(f"{out}: {res.message}")
    if failure is not None:
        raise failure
    return 0
