"""The demo: the main job on the bundled default scene, end to end (``granfab demo``).

prepare → drained biaxial DEM (``dem/scenes/demo.toml``) → picture of the lost and gained
contacts → calibrate a loss/gain card on the run → drive it along the run's measured path (the
measured stress driving the structure, and the run's own control with the calibrated stiffness),
with the frozen-structure baseline beside it → model-vs-DEM figure and errors → work-precision
chart of the calibrated law on that path. Every file lands in ``out`` with a ``summary.json``,
each written atomically; the steps are those of :mod:`granfab.workflow.steps`, the ones the
commands run.
"""

from __future__ import annotations

import json
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np

from granfab.errors import InputError
from granfab.workflow.reporting import ProgressBar, json_safe
from granfab.workflow.steps import (
    ModelCurve,
    calibrate_to_file,
    card_of,
    compare_curves,
    drive_to_file,
    read_dem,
    work_precision_chart,
)

#: the files the demo writes into its folder (besides summary.json), with their kinds
RESULT_FILES = (("run.h5", "run"), ("contacts.png", "figure"), ("card.toml", "card"),
                ("card_plastic.toml", "card"), ("drive_measured.h5", "drive"),
                ("drive_plastic.h5", "drive"), ("drive_control.h5", "drive"),
                ("drive_frozen.h5", "drive"), ("compare.png", "figure"),
                ("work_precision.png", "figure"))
#: axial strains at which the demo reports the errors of the changes
DEMO_STRAINS = (2e-4, 1e-3)
#: The driver modules the demo needs as (law, integrator family), in the order the second core
#: compiles them while the first runs the DEM (granfab.driver.background); the first core then
#: takes what is left, from the other end.
COMPILE_JOBS = (("loss_gain_2nd", "explicit"), ("loss_gain_2nd", "other"), ("frozen", "explicit"),
                ("loss_gain_plastic_2nd", "explicit"))


def bundled_scene(name: str) -> Path:
    """A scene shipped with the engine: in a checkout ``dem/scenes``, in a wheel its data."""
    import granfab_dem

    root = Path(granfab_dem.__file__).resolve().parent
    for folder in (root / "_data" / "scenes", root.parent / "scenes"):
        if (folder / name).is_file():
            return folder / name
    raise InputError("bundled scene not found", key="scene", value=name,
                     allowed=f"a file in {root.parent / 'scenes'}")


def run_demo(scene_file: Path, out: Path, *, quick: bool = False, seed: int | None = None,
             progress: bool = False, say: Callable[[str], None] = print) -> dict:
    """Run the demo on ``scene_file`` into the folder ``out`` (made if missing); ``say`` gets
    one line per step; ``progress``: a progress bar of the DEM run on a terminal's standard
    error. Returns the summary it wrote to ``out/summary.json``.

    On a cold cache the driver modules it needs are compiled on a second core meanwhile
    (:func:`granfab.driver.background.background`)."""
    from granfab.driver.background import CompileJob, background

    with background(CompileJob(law, fam) for law, fam in COMPILE_JOBS):
        return _run_demo(scene_file, out, quick=quick, seed=seed, progress=progress, say=say)


def _run_demo(scene_file: Path, out: Path, *, quick: bool, seed: int | None, progress: bool,
              say: Callable[[str], None]) -> dict:
    from granfab_dem import prepcache
    from granfab_dem.loadpath import from_series
    from granfab_dem.runner import run_scene
    from granfab_dem.scene import load_scene
    from granfab_dem.show import show_run

    from granfab.compiling import engine_notice
    from granfab.driver.background import CompileJob, compile_jobs
    from granfab.driver.card import bind
    from granfab.io import imposed_quantities
    from granfab.laws import get_law

    out.mkdir(parents=True, exist_ok=True)
    scene = load_scene(scene_file, seed=seed)
    t0 = time.perf_counter()
    summary: dict = {"scene": str(scene_file), "quick": bool(quick), "seed": scene.seed}

    kept = prepcache.default_folder()
    reuse = prepcache.has_entry(kept, scene)
    say(f"1/6 DEM: {scene.particles.n} disks, drained biaxial to eps_a = "
        f"{scene.loading.axial_strain:g} ({scene_file.name})"
        + ("; the packing as an earlier run prepared it (the same bits)" if reuse else ""))
    engine_notice(scene.contact.law)
    run_file = out / "run.h5"
    bar = ProgressBar(progress)
    try:
        run_scene(scene, run_file, progress=bar, prepared_cache=kept)
    finally:
        bar.close()
    compile_jobs(CompileJob(law, fam) for law, fam in COMPILE_JOBS[::-1])
    truth = read_dem(run_file)
    dem = truth.series
    eps, Z, a_c = dem["strain"][:, 0], dem["Z"], dem["a_c"]
    k3 = int(np.argmin(np.abs(eps - 1e-3)))
    summary["dem"] = {"run_file": str(run_file), "outputs": int(eps.size),
                      "Z0": float(Z[0]), "a_c0": float(a_c[0]), "eps_a_check": float(eps[k3]),
                      "Z_at_check": float(Z[k3]), "a_c_at_check": float(a_c[k3]),
                      "seconds": time.perf_counter() - t0}
    say(f"   Z {Z[0]:.3f} -> {Z[k3]:.3f}, a_c {a_c[0]:.3f} -> {a_c[k3]:.3f} at eps_a = "
        f"{eps[k3]:.2g}")

    say("2/6 picture of the contacts lost and gained up to eps_a = 1e-3")
    summary["picture"] = str(out / "contacts.png")
    show_run(run_file, 0.0, float(eps[k3]), out / "contacts.png")

    say("3/6 calibrating loss_gain_2nd on the run (P0 and chi_g fitted up to 2e-4) and "
        "loss_gain_plastic_2nd (beta too, up to 1e-3)")
    cal = calibrate_to_file(run_file, out / "card.toml", law="loss_gain_2nd")
    summary["calibration"] = dict(cal.diagnostics)
    # the plastic candidate of docs/plastic.md: plus a plastic relaxation of Z (beta fitted up to
    # 1e-3, Z_cs from the scene's friction)
    cal_p = calibrate_to_file(run_file, out / "card_plastic.toml", law="loss_gain_plastic_2nd")
    summary["calibration_plastic"] = dict(cal_p.diagnostics)
    for c in (cal, cal_p):
        for line in c.warnings:
            say(f"   {c.law}: warning: {line}")

    say("4/6 driving the card along the measured path")
    card = card_of(cal)
    frozen = bind(get_law("frozen"), {"K": cal.parameters["K"], "G": cal.parameters["G"]},
                  dict(cal.initial))
    measured = from_series(dem["strain"], dem["stress"], "measured", name="measured")
    control = from_series(dem["strain"], dem["stress"], name="axial strain, lateral stress")
    drives = {
        "loss_gain_2nd, measured stress": (card, cal, measured, "drive_measured.h5"),
        "loss_gain_plastic_2nd, measured stress": (card_of(cal_p), cal_p, measured,
                                                   "drive_plastic.h5"),
        "loss_gain_2nd, strain + lateral stress": (card, cal, control, "drive_control.h5"),
        "frozen baseline": (frozen, cal, control, "drive_frozen.h5"),
    }
    curves, results = {}, {}
    for label, (c, source, path, file) in drives.items():
        # A stress-driven loss law has a validity limit (eta = 1/(2 omega_n), docs/theory.md,
        # "Benchmark": the lateral contacts can no longer carry the minor stress); past it the drive
        # stops loudly, and the demo keeps what was computed up to there and says so.
        res, _ = drive_to_file(c, path, out / file, "rk4", card_text=source.text,
                               path_text=path.text)
        results[label] = res
        curves[label] = ModelCurve(res.series(), imposed_quantities(path),
                                   None if res.success else res.message)
        if not res.success:
            say(f"   {label}: stopped at eps_a = "
                f"{float(curves[label].series['strain'][-1, 0]):.3g}: {res.message}")

    say("5/6 model against DEM")
    metrics = compare_curves(truth, curves, out / "compare.png",
                             title=f"{scene_file.name}: model vs DEM", strains=DEMO_STRAINS)
    for label, res in results.items():
        metrics[label].update(reached_eps_a=float(curves[label].series["strain"][-1, 0]),
                              status=res.message, success=bool(res.success))
    summary["metrics"] = metrics
    summary["compare_figure"] = str(out / "compare.png")

    eps_wp = min(5e-4, metrics["loss_gain_2nd, strain + lateral stress"]["reached_eps_a"])
    say(f"6/6 work-precision chart of the calibrated law on the run's path up to {eps_wp:.2g}")
    sel = dem["strain"][:, 0] <= eps_wp
    wp_path = from_series(dem["strain"][sel], dem["stress"][sel], name="DEM path (start)")
    wp, pick = work_precision_chart(card, wp_path, out / "work_precision.png",
                                    title="loss_gain_2nd, DEM path", tolerance=1e-4,
                                    repeats=1 if quick else 3,
                                    steps=(1, 2, 4, 8) if quick else (1, 2, 4, 8, 16, 32))
    summary["work_precision"] = {"figure": str(out / "work_precision.png"), "eps_a_end": eps_wp,
                                 "cheapest_1e-4": pick, "omissions": wp.omissions}
    summary["seconds"] = time.perf_counter() - t0

    from granfab_dem.atomic import atomic_write_text

    atomic_write_text(out / "summary.json", json.dumps(json_safe(summary), indent=2) + "\n")
    return summary
