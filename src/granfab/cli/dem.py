"""``granfab dem prepare|run|bench``: the bundled disk DEM from the command line.

``prepare SCENE -o PACKING.h5`` places and compresses a packing to the scene's p0 and writes it
(``granfab.packing/1``, with the tangential history). ``run SCENE [--packing P] [--path PATH]
-o RUN.h5`` runs the scene's loading program (or a load-path file) and writes the run file;
a blow-up leaves a valid file (status "unstable") and exits 3; Ctrl-C or SIGTERM writes a
checkpoint first and the message gives the ``--resume`` command (``--resume`` on a complete run
says so and exits 0). ``bench`` prints one JSON line of throughput figures. ``compare-peer``
holds run files against another code's curve (:mod:`granfab.cli.peer`), ``show`` draws a run
(:mod:`granfab.cli.show`). Starting or resuming is the runner's
(:func:`granfab_dem.runner.run_or_resume`). Every output is checked by
:mod:`granfab.cli.outputs` before anything runs.
"""

from __future__ import annotations

import json

from granfab.cli.outputs import check_output, claim_output
from granfab.cli.peer import register_compare_peer
from granfab.cli.show import register_show
from granfab.compiling import engine_notice
from granfab.workflow import ProgressBar


def register(sub) -> None:
    p = sub.add_parser("dem", help="the bundled 2D disk DEM")
    dsub = p.add_subparsers(dest="dem_command", metavar="DEM_COMMAND",
                            parser_class=type(p))
    pp = dsub.add_parser("prepare", help="prepare a packing at the scene's pressure")
    pp.add_argument("scene")
    pp.add_argument("-o", "--out", required=True, help="output packing (.h5, .txt or LAMMPS)")
    pp.add_argument("--seed", type=int, default=None)
    pp.add_argument("--no-progress", action="store_true")
    pp.add_argument("--json", action="store_true", help="one-line JSON summary on stdout")
    pp.set_defaults(func=run_prepare)
    pr = dsub.add_parser("run", help="run a scene and write the run file")
    pr.add_argument("scene")
    pr.add_argument("--packing", default=None, help="start from this packing")
    pr.add_argument("--path", default=None, help="follow this load-path file (granfab.path/1)")
    pr.add_argument("-o", "--out", required=True)
    pr.add_argument("--seed", type=int, default=None)
    pr.add_argument("--no-progress", action="store_true")
    pr.add_argument("--resume", action="store_true",
                    help="continue an interrupted run from its checkpoint OUT.ckpt")
    pr.add_argument("--json", action="store_true", help="one-line JSON summary on stdout")
    pr.set_defaults(func=run_run)
    pb = dsub.add_parser("bench", help="throughput benchmark (one JSON line)")
    pb.add_argument("--n", type=int, default=4000)
    pb.add_argument("--steps", type=int, default=10000)
    pb.add_argument("--json", action="store_true")
    pb.set_defaults(func=run_bench)
    register_compare_peer(dsub)
    register_show(dsub)
    p.set_defaults(func=lambda args: (p.print_help(), 2)[1])


def run_prepare(args) -> int:
    from granfab_dem.packings import write_packing
    from granfab_dem.runner import initial_simulation
    from granfab_dem.scene import load_scene

    scene = load_scene(args.scene, seed=args.seed)
    claim_output(args.out, "packing", inputs=(args.scene, scene.packing.file))
    engine_notice(scene.contact.law)
    bar = ProgressBar(not args.no_progress)
    try:
        sim, info = initial_simulation(scene, progress=bar, force_prepare=True)
    finally:
        bar.close()
    kwargs = {}
    if str(args.out).lower().endswith((".h5", ".hdf5")):
        kwargs = {"scene_text": scene.text,
                  "attrs": {"prepared": 1, "seed": scene.seed,
                            **{k: v for k, v in info.items() if k != "prepared"}}}
    write_packing(args.out, sim.packing(), **kwargs)
    summary = {"out": str(args.out), "n": sim.n, "p": info.get("preparation_pressure"),
               "Z": info.get("preparation_Z"), "steps": info.get("preparation_steps")}
    if args.json:
        print(json.dumps(summary))
    else:
        print(f"{args.out}: {sim.n} disks, p = "
              f"{info.get('preparation_pressure', float('nan')):.6g} Pa, Z = "
              f"{info.get('preparation_Z', float('nan')):.3f}")
    return 0


def run_run(args) -> int:
    from granfab_dem.interrupts import Interrupted, StopRequest
    from granfab_dem.runner import run_or_resume
    from granfab_dem.scene import load_scene

    scene = load_scene(args.scene, seed=args.seed)
    inputs = (args.scene, args.packing, args.path, scene.packing.file)
    if args.resume:
        check_output(args.out, "run", inputs=inputs)  # the interrupted run it continues
    else:
        claim_output(args.out, "run", inputs=inputs)
    bar = ProgressBar(not args.no_progress)
    try:
        with StopRequest() as stop:
            done = run_or_resume(scene, args.out, resume=args.resume, packing_file=args.packing,
                                 path_file=args.path, load_path=args.path or "", progress=bar,
                                 stop=stop,
                                 on_start=lambda: engine_notice(scene.contact.law))
    except Interrupted as exc:
        raise Interrupted(exc.where, exc.checkpoint, exc.signum,
                          hint=_how_to_continue(args, exc.resumable)) from None
    finally:
        bar.close()
    if done is None:
        print(json.dumps({"out": str(args.out), "status": "already complete"}) if args.json
              else f"{args.out}: already complete, nothing to resume")
        return 0
    sim, rec = done
    last = rec.last
    if args.json:
        print(json.dumps({"out": str(args.out), "status": "complete", "outputs": rec.index,
                          "steps": sim.step_count, "strain": [float(v) for v in last["strain"]],
                          "Z": float(last["Z"]), "a_c": float(last["a_c"])}))
    else:
        print(f"{args.out}: {rec.index} outputs, {sim.step_count} steps, eps_xx = "
              f"{last['strain'][0]:.4g}, Z = {last['Z']:.3f}, a_c = {last['a_c']:.3f}")
    return 0


def _how_to_continue(args, resumable: bool) -> str:
    """The command that continues (or restarts) this ``dem run``, ready to paste."""
    import shlex

    words = ["granfab", "dem", "run", args.scene]
    for flag, value in (("--packing", args.packing), ("--path", args.path),
                        ("--seed", args.seed)):
        if value is not None:
            words += [flag, str(value)]
    words += ["-o", args.out]
    if resumable:
        return "resume with: " + shlex.join([*words, "--resume"])
    return "start again with: " + shlex.join(words)


def run_bench(args) -> int:
    from granfab_dem.bench import run_benchmark
    from granfab_dem.errors import InputError

    if args.steps < 1:
        raise InputError("must be a whole number of steps", key="--steps", value=args.steps,
                         allowed="an integer >= 1")
    engine_notice()
    result = run_benchmark(n=args.n, steps=args.steps)
    if args.json:
        print(json.dumps(result, allow_nan=False))
    else:
        from granfab.cli.tables import table

        print(table(["quantity", "value"], [[k, v] for k, v in result.items()]))
    return 0
