"""``granfab demo``: the main job on the bundled default scene, end to end.

prepare → drained biaxial DEM (``dem/scenes/demo.toml``) → picture of the lost and gained
contacts → calibrate a loss/gain card on the run → drive it along the run's measured path (the
measured stress driving the structure, and the run's own control with the calibrated stiffness),
with the frozen-structure baseline beside it → model-vs-DEM figure and errors → work-precision
chart of the calibrated law on that path. Everything lands in ``--out`` (default
``granfab-demo/``) with a ``summary.json``; each file is written atomically.
"""

from __future__ import annotations

import json
import sys
import time
from pathlib import Path

import numpy as np

from granfab.cli.outputs import claim_outputs
from granfab.errors import InputError

DEFAULT_OUT = "granfab-demo"
#: the files the demo writes into its folder (besides summary.json), with their kinds
RESULT_FILES = (("run.h5", "run"), ("contacts.png", "figure"), ("card.toml", "card"),
                ("card_plastic.toml", "card"), ("drive_measured.h5", "drive"),
                ("drive_plastic.h5", "drive"), ("drive_control.h5", "drive"),
                ("drive_frozen.h5", "drive"), ("compare.png", "figure"),
                ("work_precision.png", "figure"))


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


def bundled_scene(name: str) -> Path:
    """A scene shipped with the engine: in a checkout ``dem/scenes``, in a wheel its data."""
    import granfab_dem

    root = Path(granfab_dem.__file__).resolve().parent
    for folder in (root / "_data" / "scenes", root.parent / "scenes"):
        if (folder / name).is_file():
            return folder / name
    raise InputError("bundled scene not found", key="scene", value=name,
                     allowed=f"a file in {root.parent / 'scenes'}")


def _say(text: str) -> None:
    print(f"granfab demo: {text}", flush=True)


def _run_dem(scene, out: Path, progress) -> Path:
    from granfab_dem.runner import run_scene

    run_file = out / "run.h5"
    run_scene(scene, run_file, progress=progress)
    return run_file


#: The driver modules the demo needs as (law, integrator family), in the order the second core
#: compiles them while the first runs the DEM (granfab.driver.background); the first core then
#: takes what is left, from the other end.
COMPILE_JOBS = (("loss_gain_2nd", "explicit"), ("loss_gain_2nd", "other"), ("frozen", "explicit"),
                ("loss_gain_plastic_2nd", "explicit"))


def run(args) -> int:
    from granfab.driver.background import CompileJob, background

    with background(CompileJob(law, fam) for law, fam in COMPILE_JOBS):
        return _run(args)


def _run(args) -> int:
    from granfab_dem.loadpath import from_series
    from granfab_dem.runfile import open_run
    from granfab_dem.scene import load_scene
    from granfab_dem.show import show_run

    from granfab.cli.dem import _Progress
    from granfab.compare.calibrate import calibrate
    from granfab.compare.metrics import change_errors, path_errors
    from granfab.compare.plots import plot_model_vs_dem
    from granfab.compare.work_precision import cheapest, plot_work_precision, work_precision
    from granfab.compiling import engine_notice
    from granfab.driver import drive
    from granfab.driver.background import CompileJob, compile_jobs
    from granfab.driver.card import bind
    from granfab.io import imposed_quantities, write_drive
    from granfab.laws import get_law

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
    out.mkdir(parents=True, exist_ok=True)
    scene = load_scene(scene_file, seed=args.seed)
    t0 = time.perf_counter()
    summary: dict = {"scene": str(scene_file), "quick": bool(args.quick), "seed": scene.seed}

    _say(f"1/6 DEM: {scene.particles.n} disks, drained biaxial to eps_a = "
         f"{scene.loading.axial_strain:g} ({scene_file.name})")
    engine_notice()
    bar = _Progress(not args.no_progress and sys.stderr.isatty())
    try:
        run_file = _run_dem(scene, out, bar)
    finally:
        bar.close()
    compile_jobs(CompileJob(law, fam) for law, fam in COMPILE_JOBS[::-1])
    with open_run(run_file) as r:
        eps = np.asarray(r.series("strain"))[:, 0]
        Z = np.asarray(r.series("Z"))
        a_c = np.asarray(r.series("a_c"))
    k3 = int(np.argmin(np.abs(eps - 1e-3)))
    summary["dem"] = {"run_file": str(run_file), "outputs": int(eps.size),
                      "Z0": float(Z[0]), "a_c0": float(a_c[0]), "eps_a_check": float(eps[k3]),
                      "Z_at_check": float(Z[k3]), "a_c_at_check": float(a_c[k3]),
                      "seconds": time.perf_counter() - t0}
    _say(f"   Z {Z[0]:.3f} -> {Z[k3]:.3f}, a_c {a_c[0]:.3f} -> {a_c[k3]:.3f} at eps_a = "
         f"{eps[k3]:.2g}")

    _say("2/6 picture of the contacts lost and gained up to eps_a = 1e-3")
    summary["picture"] = str(out / "contacts.png")
    show_run(run_file, 0.0, float(eps[k3]), out / "contacts.png")

    _say("3/6 calibrating loss_gain_2nd on the run (P0 and chi_g fitted up to 2e-4) and "
         "loss_gain_plastic_2nd (beta too, up to 1e-3)")
    cal = calibrate(run_file, law="loss_gain_2nd")
    cal.write(out / "card.toml")
    summary["calibration"] = dict(cal.diagnostics)
    # the plastic candidate of docs/plastic.md: plus a plastic relaxation of Z (beta fitted up to
    # 1e-3, Z_cs from the friction table of granfab.compare.calibrate, docs/plastic.md)
    cal_p = calibrate(run_file, law="loss_gain_plastic_2nd")
    cal_p.write(out / "card_plastic.toml")
    summary["calibration_plastic"] = dict(cal_p.diagnostics)
    for c in (cal, cal_p):
        for line in c.warnings:
            _say(f"   {c.law}: warning: {line}")

    _say("4/6 driving the card along the measured path")
    law = get_law(cal.law, **dict(cal.options))
    card = bind(law, dict(cal.parameters), dict(cal.initial))
    with open_run(run_file) as r:
        dem = {k: np.asarray(r.series(k)) for k in ("strain", "stress", "Z", "a_c")}
    dem["strain"] = dem["strain"] - dem["strain"][0]
    frozen = bind(get_law("frozen"), {"K": cal.parameters["K"], "G": cal.parameters["G"]},
                  dict(cal.initial))
    measured = from_series(dem["strain"], dem["stress"], "measured", name="measured")
    control = from_series(dem["strain"], dem["stress"], name="axial strain, lateral stress")
    drives = {
        "loss_gain_2nd, measured stress": (card, measured, out / "drive_measured.h5"),
        "loss_gain_plastic_2nd, measured stress": (
            bind(get_law(cal_p.law, **dict(cal_p.options)), dict(cal_p.parameters),
                 dict(cal_p.initial)), measured, out / "drive_plastic.h5"),
        "loss_gain_2nd, strain + lateral stress": (card, control, out / "drive_control.h5"),
        "frozen baseline": (frozen, control, out / "drive_frozen.h5"),
    }
    models, metrics, reach = {}, {}, {}
    for label, (c, path, file) in drives.items():
        # A stress-driven loss law has a validity limit (eta = 1/(2 omega_n), docs/theory.md,
        # "Benchmark": the lateral contacts can no longer carry the minor stress); past it the drive
        # stops loudly, and the demo keeps what was computed up to there and says so.
        res = drive(c, path, integrator="rk4", check=False)
        write_drive(file, res, card_text=(cal_p if "plastic" in label else cal).text,
                    path_text=path.text)
        models[label] = res.series()
        reach[label] = float(models[label]["strain"][-1, 0])
        metrics[label] = {"change_error": change_errors(dem, models[label], (2e-4, 1e-3)),
                          "path_error": path_errors(dem, models[label]),
                          "reached_eps_a": reach[label], "status": res.message,
                          "success": bool(res.success)}
        if not res.success:
            _say(f"   {label}: stopped at eps_a = {reach[label]:.3g}: {res.message}")
    summary["metrics"] = metrics

    _say("5/6 model against DEM")
    plot_model_vs_dem(dem, models, out / "compare.png", title=f"{scene_file.name}: model vs DEM",
                      stopped={k: m["status"] for k, m in metrics.items() if not m["success"]},
                      imposed={k: imposed_quantities(p) for k, (_, p, _) in drives.items()},
                      errors={k: m["change_error"] for k, m in metrics.items()})
    summary["compare_figure"] = str(out / "compare.png")

    eps_wp = min(5e-4, reach["loss_gain_2nd, strain + lateral stress"])
    _say(f"6/6 work-precision chart of the calibrated law on the run's path up to {eps_wp:.2g}")
    sel = dem["strain"][:, 0] <= eps_wp
    wp_path = from_series(dem["strain"][sel], dem["stress"][sel], name="DEM path (start)")
    wp = work_precision(card, wp_path, repeats=1 if args.quick else 3,
                        steps=(1, 2, 4, 8) if args.quick else (1, 2, 4, 8, 16, 32))
    plot_work_precision(wp, out / "work_precision.png", title="loss_gain_2nd, DEM path",
                        tolerance=1e-4)
    summary["work_precision"] = {"figure": str(out / "work_precision.png"), "eps_a_end": eps_wp,
                                 "cheapest_1e-4": cheapest(wp, 1e-4),
                                 "omissions": wp.omissions}
    summary["seconds"] = time.perf_counter() - t0

    from granfab_dem.atomic import atomic_write_text

    from granfab.cli.compare import _finite
    from granfab.cli.tables import cell

    atomic_write_text(out / "summary.json", json.dumps(_finite(summary), indent=2) + "\n")
    for label, m in metrics.items():
        dz = m["change_error"]["Z"].get("0.001")
        da = m["change_error"]["a_c"].get("0.001")
        _say(f"   {label}: error of dZ {dz:+.0%}, of da_c {da:+.0%} at eps_a = 1e-3"
             if dz == dz and da == da else f"   {label}: path errors {cell(m['path_error'])}")
    _say(f"done in {summary['seconds']:.0f} s; results in {out}/ (summary.json, compare.png, "
         "contacts.png, work_precision.png, card.toml, run.h5, drive_*.h5)")
    return 0
