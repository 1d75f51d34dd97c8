"""``granfab dem prepare|run|bench``: the bundled disk DEM from the command line.

``prepare SCENE -o PACKING.h5`` places and compresses a packing to the scene's p0 and writes it
(``granfab.packing/1``, with the tangential history). ``run SCENE [--packing P] [--path PATH]
-o RUN.h5`` runs the scene's loading program (or a load-path file) and writes the run file;
a blow-up leaves a valid file (status "unstable") and exits 3. ``bench`` prints one JSON line
of throughput figures. ``show`` is added by the microstatistics module if it is installed.
"""

from __future__ import annotations

import json
import sys
import time

from granfab.compiling import engine_notice


def register(sub) -> None:
    p = sub.add_parser("dem", help="the bundled 2D disk DEM")
    dsub = p.add_subparsers(dest="dem_command", metavar="DEM_COMMAND",
                            parser_class=type(p))
    pp = dsub.add_parser("prepare", help="prepare a packing at the scene's pressure")
    pp.add_argument("scene")
    pp.add_argument("-o", "--out", required=True, help="output packing (.h5, .txt or LAMMPS)")
    pp.add_argument("--seed", type=int, default=None)
    pp.add_argument("--no-progress", action="store_true")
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
    pr.set_defaults(func=run_run)
    pb = dsub.add_parser("bench", help="throughput benchmark (one JSON line)")
    pb.add_argument("--n", type=int, default=4000)
    pb.add_argument("--steps", type=int, default=10000)
    pb.add_argument("--json", action="store_true")
    pb.set_defaults(func=run_bench)
    try:
        from granfab_dem import show
    except ImportError:
        show = None
    if show is not None and hasattr(show, "register_show"):
        show.register_show(dsub)
    p.set_defaults(func=lambda args: (p.print_help(), 2)[1])


class _Progress:
    """A one-line progress bar on standard error when it is a terminal."""

    def __init__(self, enabled: bool) -> None:
        self.enabled = enabled and sys.stderr.isatty()
        self.last = 0.0

    def __call__(self, done, total, what: str) -> None:
        if not self.enabled:
            return
        now = time.monotonic()
        if now - self.last < 0.2:
            return
        self.last = now
        frac = min(1.0, done / total) if total else 0.0
        bar = "#" * int(30 * frac)
        sys.stderr.write(f"\r{what[:30]:<30} [{bar:<30}] {100 * frac:5.1f}%")
        sys.stderr.flush()

    def close(self) -> None:
        if self.enabled:
            sys.stderr.write("\n")


def run_prepare(args) -> int:
    from granfab_dem.packings import write_packing
    from granfab_dem.runner import initial_simulation
    from granfab_dem.scene import load_scene

    scene = load_scene(args.scene, seed=args.seed)
    engine_notice()
    bar = _Progress(not args.no_progress)
    try:
        sim, info = initial_simulation(scene, progress=bar)
    finally:
        bar.close()
    kwargs = {}
    if str(args.out).lower().endswith((".h5", ".hdf5")):
        kwargs = {"scene_text": scene.text,
                  "attrs": {"prepared": 1, "seed": scene.seed,
                            **{k: v for k, v in info.items() if k != "prepared"}}}
    write_packing(args.out, sim.packing(), **kwargs)
    print(f"{args.out}: {sim.n} disks, p = {info.get('preparation_pressure', float('nan')):.6g} "
          f"Pa, Z = {info.get('preparation_Z', float('nan')):.3f}")
    return 0


def run_run(args) -> int:
    from granfab_dem.runfile import RunWriter
    from granfab_dem.runner import (
        loading_programs,
        loading_rate,
        programs_from_path_file,
        run_programs,
        run_scene,
    )
    from granfab_dem.scene import load_scene

    scene = load_scene(args.scene, seed=args.seed)
    if args.path:
        programs = programs_from_path_file(args.path, loading_rate(scene), scene)
    else:
        programs = loading_programs(scene)
    engine_notice()
    bar = _Progress(not args.no_progress)
    try:
        if args.resume:
            from granfab_dem.simulation import Simulation

            w = RunWriter.resume(args.out, scene_text=scene.text, seed=scene.seed)
            before = w.attrs.get("load_path", "")
            if before != (args.path or ""):
                from granfab_dem.errors import InputError

                w.abandon()  # the sidecar stays for a resume with the right --path
                raise InputError("give the same --path as the interrupted run", key="--path",
                                 value=args.path, allowed=repr(before))
            arrays, attrs = w.resumed_checkpoint
            with w:
                sim = Simulation.from_checkpoint(scene, arrays, attrs)
                rec = run_programs(sim, scene, programs, writer=w, progress=bar,
                                   resume=(arrays, attrs))
        else:
            sim, rec = run_scene(scene, args.out, programs=programs, packing_file=args.packing,
                                 load_path=args.path or "", progress=bar)
    finally:
        bar.close()
    last = rec.last
    print(f"{args.out}: {rec.index} outputs, {sim.step_count} steps, eps_xx = "
          f"{last['strain'][0]:.4g}, Z = {last['Z']:.3f}, a_c = {last['a_c']:.3f}")
    return 0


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
        for k, v in result.items():
            print(f"{k}: {v}")
    return 0
