"""``granfab calibrate``, ``granfab compare`` and the ``granfab chart`` family.

* ``calibrate RUN.h5 [RUN2.h5 ...] [--law NAME] [--window W] [--z-cs Z] -o CARD.toml``: a model
  card from a DEM run (or fitted jointly to several), its fit quality and warnings.
* ``compare RUN.h5 DRIVE.h5 [DRIVE2.h5 ...] -o FIG.png [--json]``: model against DEM, with the
  errors of the changes of Z, a_c and eta at a few strains.
* ``chart work-precision CARD.toml PATH -o FIG.png [--json] [--tolerance T] [--until STRAIN]``:
  cost against error for each integrator, the failures listed, and the cheapest setting
  meeting ``T``; ``--until`` cuts the path short at an axial strain.
* ``chart model-precision RUN.h5 [RUN2.h5 ...] --cards CARD ... -o FIG.png [--settings ...]``:
  error against the DEM (in validation bounds, per strain range) against the cost of a drive,
  for each card and integrator setting.
* ``chart dem-resolution SCENE -o FIG.png [--safety ...] [--inertial ...] [--n ...]``: the same
  for the DEM (time-step safety, inertial number, particle count) against the finest setting.
* ``chart stability CARD.toml --paths P1 P2 ... -o FIG.png [--integrators ...] [--steps ...]``:
  where each integrator succeeds, overshoots, goes unstable, breaks a bound of the law or loses
  controllability, over strain step x path, with the reason of every failed cell (PNG and PDF).
* ``chart dem-stability SCENE -o FIG.png [--safety ...] [--damping ...]``: where the DEM's
  energy balance closes and its loading stays quasi-static, over time-step safety x damping.
With ``--json`` the last line of standard output is one JSON object.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import textwrap
from pathlib import Path

import numpy as np

from granfab.cli.outputs import claim_output, claim_outputs
from granfab.errors import InputError

CHECK_STRAINS = (1e-4, 2e-4, 5e-4, 1e-3, 2e-3)
LAW_LIST = "<the laws calibrate accepts>"


class _LawListHelp(argparse.RawDescriptionHelpFormatter):
    """Help whose epilog lists the laws calibrate accepts, from the law registry, when help is
    shown (loading the plugins for their descriptions takes a second, so not at start-up)."""

    def add_text(self, text):
        if text == LAW_LIST:
            text = _calibration_law_list()
        super().add_text(text)


def _calibration_law_list() -> str:
    from granfab.compare.calibrate import calibration_laws, law_plan
    from granfab.laws import available_laws

    loaded = available_laws()
    names = calibration_laws()
    lines = ["laws (from the law registry), with their default --window:"]
    for n in names:
        desc = loaded[n].description if n in loaded else "(its plugin fails to load)"
        plan = law_plan(n)
        window = (f"--window {plan.window:g}" if plan is not None
                  else "its own calibration: several runs, no --window")
        lines.append(f"  {n} ({window})")
        lines += textwrap.wrap(desc, 76, initial_indent="      ", subsequent_indent="      ")
    return "\n".join(lines)


def register(sub) -> None:
    p = sub.add_parser("calibrate", help="a model card from DEM run files",
                       description="A model card from one DEM run file, or fitted jointly to\n"
                       "several (one set of fitted parameters, each run driven from its own\n"
                       "initial state; the card carries the first run's). Fit quality per\n"
                       "quantity is printed; warnings (a parameter at its bound, a fit that did\n"
                       "not converge, a window-end miss above 20 %) go to stderr.",
                       epilog=LAW_LIST, formatter_class=_LawListHelp)
    p.add_argument("runs", nargs="+", metavar="RUN", help="DEM run file(s) (granfab.run/1) of "
                   "complete biaxial tests")
    p.add_argument("--law", default="loss_gain_2nd",
                   help="law to calibrate, one of those listed below (loss_gain_2nd)")
    p.add_argument("--window", type=float, default=None,
                   help="axial strain fitted (default: the law's, listed below)")
    p.add_argument("--bins", type=int, default=None,
                   help="angular bins of loss_gain and loss_gain_plastic (72)")
    p.add_argument("--z-cs", type=float, default=None, metavar="VALUE",
                   help="critical-state Z of a plastic law (default: from the scene's friction)")
    p.add_argument("-o", "--out", required=True, help="model card to write (TOML)")
    p.add_argument("--json", action="store_true", help="one-line JSON summary last on stdout")
    p.set_defaults(func=run_calibrate)

    p = sub.add_parser("compare", help="model against DEM: figure and error metrics")
    p.add_argument("run", help="DEM run file")
    p.add_argument("drives", nargs="+", help="one or more drive files")
    p.add_argument("-o", "--out", required=True, help="figure to write (PNG)")
    p.add_argument("--json", action="store_true", help="one-line JSON summary last on stdout")
    p.set_defaults(func=run_compare)

    p = sub.add_parser("chart", help="speed-against-accuracy charts")
    chart = p.add_subparsers(dest="chart", metavar="CHART", parser_class=sub._parser_class)
    w = chart.add_parser("work-precision", help="cost against error for every integrator")
    w.add_argument("card", help="model card TOML")
    w.add_argument("path", help="load path TOML, CSV or DEM run file")
    w.add_argument("-o", "--out", required=True, help="figure to write (PNG)")
    w.add_argument("--tolerance", type=float, default=1e-4,
                   help="report the cheapest setting with an end error below this (1e-4)")
    w.add_argument("--repeats", type=int, default=3, help="timed repeats per setting (3)")
    w.add_argument("--until", type=float, default=None, metavar="STRAIN",
                   help="cut the path short where the axial strain reaches STRAIN")
    w.add_argument("--json", action="store_true", help="one-line JSON summary last on stdout")
    w.set_defaults(func=run_work_precision)
    m = chart.add_parser("model-precision",
                         help="error against the DEM versus cost, for cards and integrators")
    m.add_argument("runs", nargs="+", metavar="RUN",
                   help="DEM run or ensemble file(s): the truth (an ensemble's samples' mean)")
    m.add_argument("--cards", nargs="+", required=True, help="model card TOML(s) to compare")
    m.add_argument("-o", "--out", required=True, help="figure to write (PNG)")
    m.add_argument("--settings", default="rk4:1,4;adaptive:1e-4",
                   help="integrator settings, 'method:values;...' (steps of forward_euler, "
                        "heun, rk4, backward_euler; rtol of adaptive) (rk4:1,4;adaptive:1e-4)")
    m.add_argument("--ranges", default="2e-4,1e-3,1e-2",
                   help="ends of the axial-strain ranges judged (2e-4,1e-3,1e-2)")
    m.add_argument("--control", choices=("run", "measured"), default="run",
                   help="run: the stress is the law's (lateral stress held); measured: every "
                        "measured strain and stress imposed (run)")
    m.add_argument("--repeats", type=int, default=3, help="timed repeats per drive (3)")
    m.add_argument("--extrapolate", action="store_true",
                   help="let cards leave their measured friction or stiffness range")
    m.add_argument("--json", action="store_true", help="one-line JSON summary last on stdout")
    m.set_defaults(func=run_model_precision)

    d = chart.add_parser("dem-resolution",
                         help="cost against error of the DEM for time step, rate and size")
    d.add_argument("scene", help="scene TOML")
    d.add_argument("-o", "--out", required=True, help="figure to write (PNG)")
    d.add_argument("--safety", default="0.4,0.2,0.1",
                   help="time-step safety factors, comma separated (0.4,0.2,0.1)")
    d.add_argument("--inertial", default="1e-3,3e-4",
                   help="inertial numbers, comma separated, besides the scene's (1e-3,3e-4)")
    d.add_argument("--n", default="", help="particle counts, comma separated (none)")
    d.add_argument("--check-strain", type=float, default=1e-3,
                   help="axial strain at which Z, a_c and eta are compared (1e-3)")
    d.add_argument("--tolerance", type=float, default=0.05,
                   help="report the cheapest setting with an error below this (0.05)")
    d.add_argument("--json", action="store_true", help="one-line JSON summary last on stdout")
    d.set_defaults(func=run_dem_resolution)
    _register_stability(chart)
    _register_dem_stability(chart)
    p.set_defaults(func=lambda args: _missing_chart())


def _register_stability(chart) -> None:
    from granfab.compare.stability import DEFAULT_STEPS, DEFAULT_TOLERANCE, INTEGRATORS

    s = chart.add_parser("stability",
                         help="where each integrator fails, over strain step x load path")
    s.add_argument("card", help="model card TOML")
    s.add_argument("--paths", nargs="+", required=True, metavar="PATH",
                   help="load path files (TOML or CSV), one row of cells each")
    s.add_argument("--integrators", nargs="+", default=[",".join(INTEGRATORS)], metavar="NAME",
                   help=f"integrators, spaces or commas between them ({','.join(INTEGRATORS)})")
    s.add_argument("--steps", nargs="+", default=[",".join(f"{h:g}" for h in DEFAULT_STEPS)],
                   metavar="H", help="strain steps: the largest change of a strain row per "
                   f"step ({','.join(f'{h:g}' for h in DEFAULT_STEPS)})")
    s.add_argument("--tolerance", type=float, default=DEFAULT_TOLERANCE,
                   help="end error (of the quantities, relative to their change) above which "
                   f"a finished drive overshoots ({DEFAULT_TOLERANCE:g})")
    s.add_argument("--quantities", default=None,
                   help="quantities whose end values are compared, comma separated (those of "
                   "Z,a_c,eta the law has)")
    s.add_argument("--cutbacks", type=int, default=0,
                   help="times a failed step may be halved (0: each cell is its step)")
    s.add_argument("-o", "--out", required=True,
                   help="figure to write (PNG or PDF; the other format is written beside it)")
    s.add_argument("--json", action="store_true", help="one-line JSON summary last on stdout")
    s.set_defaults(func=run_stability)


def _register_dem_stability(chart) -> None:
    from granfab.compare.dem_stability import DEFAULT_DAMPINGS, DEFAULT_SAFETIES, KINETIC_RATIO

    s = chart.add_parser("dem-stability",
                         help="where the DEM's energy stays bounded, over time-step safety x "
                         "damping")
    s.add_argument("scene", help="scene TOML")
    s.add_argument("--safety", nargs="+", default=[",".join(f"{v:g}" for v in DEFAULT_SAFETIES)],
                   metavar="S", help="time-step safety factors, in (0, 1] "
                   f"({','.join(f'{v:g}' for v in DEFAULT_SAFETIES)})")
    s.add_argument("--damping", nargs="+", default=[",".join(f"{v:g}" for v in DEFAULT_DAMPINGS)],
                   metavar="D", help="contact damping, fractions of critical in [0, 1) "
                   f"({','.join(f'{v:g}' for v in DEFAULT_DAMPINGS)})")
    s.add_argument("--energy-tolerance", type=float, default=0.02,
                   help="largest energy residual / energy scale of a bounded run (0.02)")
    s.add_argument("--kinetic-ratio", type=float, default=KINETIC_RATIO,
                   help="largest mean kinetic / elastic energy of a quasi-static loading "
                   f"({KINETIC_RATIO:g})")
    s.add_argument("-o", "--out", required=True,
                   help="figure to write (PNG or PDF; the other format is written beside it)")
    s.add_argument("--json", action="store_true", help="one-line JSON summary last on stdout")
    s.set_defaults(func=run_dem_stability)


def _missing_chart() -> int:
    raise InputError("say which chart", key="chart", value=None,
                     allowed="work-precision, dem-resolution, stability, dem-stability")


def _finite(obj):
    """JSON-safe copy: NaN and infinities become None."""
    if isinstance(obj, dict):
        return {k: _finite(v) for k, v in obj.items()}
    if isinstance(obj, list | tuple):
        return [_finite(v) for v in obj]
    if isinstance(obj, float | np.floating):
        return float(obj) if math.isfinite(obj) else None
    if isinstance(obj, np.integer):
        return int(obj)
    return obj


def run_calibrate(args) -> int:
    from granfab.compare.calibrate import calibrate, calibration_laws, law_calibration
    from granfab.ensemble import complete_samples, is_ensemble_file

    claim_output(args.out, "card", inputs=tuple(args.runs))
    # an ensemble file stands for all its complete samples, fitted jointly
    args.runs = [str(f) for r in args.runs
                 for f in (complete_samples(r) if is_ensemble_file(r) else [r])]
    accepted = calibration_laws()
    if args.law not in accepted:
        raise InputError("calibration is not defined for this law", key="--law",
                         value=args.law, allowed=", ".join(accepted) or "no such law installed")
    own = law_calibration(args.law)
    if own is not None:
        return _run_own_calibration(args, own)
    runs = args.runs[0] if len(args.runs) == 1 else args.runs
    cal = calibrate(runs, law=args.law, window=args.window, bins=args.bins, z_cs=args.z_cs)
    cal.write(args.out)
    for line in cal.warnings:
        print(f"granfab calibrate: warning: {line}", file=sys.stderr)
    summary = {"card": args.out, "law": cal.law, **cal.diagnostics}
    if args.json:
        print(json.dumps(_finite(summary)))
    else:
        per_run = cal.diagnostics.get("runs") or [{"run": args.runs[0], **cal.diagnostics}]
        for r in per_run:
            print(_quality_table(r))
        print(f"wrote {args.out}: "
              + ", ".join(f"{n} = {cal.parameters[n]:.4g}" for n in cal.summary))
    return 0


def _run_own_calibration(args, calibrate_runs) -> int:
    """``calibrate`` for a law with its own calibration (a material card from several runs)."""
    from granfab_dem.atomic import atomic_write_text

    from granfab.config import loads_card

    for flag, value in (("--window", args.window), ("--z-cs", args.z_cs)):
        if value is not None:
            raise InputError(f"law {args.law!r} calibrates itself and takes no {flag}",
                             key=flag, value=value, allowed="leave it out")
    text, report = calibrate_runs(list(args.runs))
    loads_card(text, source=args.out)
    atomic_write_text(args.out, text)
    for line in report.get("warnings", ()):
        print(f"granfab calibrate: warning: {line}", file=sys.stderr)
    if args.json:
        print(json.dumps(_finite({"card": args.out, "law": args.law, **report})))
        return 0
    quality = report.get("quality", {})
    width = max([len(n) for n in quality] + [3])
    print(f"{'run':<{width}}  quantity  error / tolerance at eps_a = 2e-4, 1e-3, 2e-3, 1e-2")
    for name, rows in quality.items():
        for q, row in zip(("dZ", "da_c", "eta", "eps_v"), rows):
            print(f"{name:<{width}}  {q:<8}  " + "  ".join(f"{x:+6.2f}" for x in row))
    print(f"wrote {args.out}")
    return 0


def _quality_table(r: dict) -> str:
    """The fit quality of one run as an aligned table."""
    lines = [f"fit on {Path(r['run']).name} up to eps_a = {r['window']:g} "
             f"({r['outputs_in_window']} outputs):",
             f"  {'quantity':<8}  {'DEM change':>11}  {'model change':>12}  "
             f"{'end error':>9}  {'rms error':>9}  {'rms / max DEM change':>20}"]
    for q, m in r["quality"].items():
        rel = m["end_relative_error"]
        end = f"{rel:+.1%}" if math.isfinite(rel) else "-"
        lines.append(f"  {q:<8}  {m['dem_change']:>11.4g}  {m['model_change']:>12.4g}  "
                     f"{end:>9}  {m['rms_error']:>9.3g}  {m['rms_relative_error']:>20.3g}")
    return "\n".join(lines)


def run_compare(args) -> int:
    from granfab_dem.runfile import open_run

    from granfab.compare.metrics import change_error_measures, path_errors
    from granfab.compare.plots import plot_model_vs_dem
    from granfab.io import read_drive

    claim_output(args.out, "figure", inputs=(args.run, *args.drives))
    from granfab.ensemble import dem_band, is_ensemble_file, read_ensemble

    band, dem_label = None, "DEM"
    if is_ensemble_file(args.run):  # the ensemble's mean, with its standard-error band
        ens = read_ensemble(args.run)
        mean, se = dem_band(ens)
        dem = {k: mean[k] for k in ("strain", "stress", "Z", "a_c")}
        band, dem_label = se, f"DEM mean of {len(ens.seeds)} seeds"
    else:
        with open_run(args.run) as run:
            dem = {k: np.asarray(run.series(k)) for k in ("strain", "stress", "Z", "a_c")}
        dem["strain"] = dem["strain"] - dem["strain"][0]
    models, metrics, stopped, imposed = {}, {}, {}, {}
    for file in args.drives:
        d = read_drive(file)
        label = f"{d.law} ({Path(file).stem})"
        models[label] = d.series
        imposed[label] = tuple(q for q in str(d.attrs.get("imposed", "")).split(",") if q)
        measures = change_error_measures(dem, d.series, CHECK_STRAINS)
        metrics[label] = {
            "change_error": {q: m["relative"] for q, m in measures.items()},
            "change_error_absolute": {q: m["absolute"] for q, m in measures.items()},
            "change_error_of_range": {q: m["of_range"] for q, m in measures.items()},
            "path_error": path_errors(dem, d.series),
        }
        if int(d.attrs.get("status", 0)) != 0:  # the drive stopped before the path's end
            stopped[label] = str(d.attrs.get("message", ""))
            metrics[label]["stopped"] = {
                "message": stopped[label],
                "axial_strain": float(np.asarray(d.series["strain"])[-1, 0])}
    plot_model_vs_dem(dem, models, args.out, title=f"{Path(args.run).name}: model against DEM",
                      stopped=stopped, dem_band=band, dem_label=dem_label, imposed=imposed,
                      errors={k: m["change_error"] for k, m in metrics.items()})
    if args.json:
        print(json.dumps(_finite({"figure": args.out, "metrics": metrics})))
    else:
        print(compare_table(metrics))
        for label, m in metrics.items():
            if "stopped" in m:
                print(f"{label}: stopped early at axial strain "
                      f"{m['stopped']['axial_strain']:.3g}: {m['stopped']['message']}")
        print(f"wrote {args.out}")
    return 0


def compare_table(metrics: dict) -> str:
    """The errors of every drive as one aligned table: a row per quantity and check strain."""
    from granfab.cli.tables import table

    rows = []
    for label, m in metrics.items():
        for q, rel in m["change_error"].items():
            for at, value in rel.items():
                rows.append([label, q, float(at), value, m["change_error_absolute"][q][at],
                             m["change_error_of_range"][q][at], m["path_error"][q]])
    return table(["drive", "quantity", "eps_a", "rel. error", "abs. error", "error / range",
                  "path error"], rows)


def run_work_precision(args) -> int:
    from granfab.compare.work_precision import cheapest, plot_work_precision, work_precision
    from granfab.config import load_card
    from granfab.driver.card import bind
    from granfab.driver.paths import resolve_path, until_axial_strain

    claim_output(args.out, "figure", inputs=(args.card, args.path))
    if not (args.tolerance > 0 and math.isfinite(args.tolerance)):
        raise InputError("must be a positive number", key="--tolerance", value=args.tolerance,
                         allowed="> 0")
    mc = load_card(args.card)
    law, params, y0 = mc.build()
    path = resolve_path(args.path)
    if args.until is not None:
        path = until_axial_strain(path, args.until)
    wp = work_precision(bind(law, params, y0), path, repeats=args.repeats)
    plot_work_precision(wp, args.out, title=f"{mc.law} on {Path(args.path).name}",
                        tolerance=args.tolerance)
    pick = cheapest(wp, args.tolerance)
    if args.json:
        print(json.dumps(_finite({"figure": args.out, "tolerance": args.tolerance,
                                  "cheapest": pick, **wp.as_dict()})))
    else:
        from granfab.cli.tables import cell, table

        print(table(["method", "steps", "rtol", "seconds", "n_rhs", "n_rejected", "error",
                     "stiff"],
                    [[p["method"], p.get("steps"), p.get("rtol"), p["seconds"], p["n_rhs"],
                      p["n_rejected"], p["error"], p["stiff"]] for p in wp.points]))
        for o in wp.omissions:
            print(f"omitted: {o['method']}: {o['reason']}")
        print(f"cheapest within {args.tolerance:g}: {cell(pick) if pick else 'none'}")
        print(f"wrote {args.out}")
    return 0


def _settings(text: str) -> list[tuple[str, str, float]]:
    """``"rk4:1,4;adaptive:1e-4"`` -> [("rk4", "steps", 1), ..., ("adaptive", "rtol", 1e-4)]."""
    from granfab.compare.work_precision import FIXED_METHODS

    out = []
    for part in (p.strip() for p in text.split(";") if p.strip()):
        method, _, values = part.partition(":")
        method = method.strip()
        if method not in (*FIXED_METHODS, "adaptive"):
            raise InputError("unknown integrator", key="--settings", value=method,
                             allowed=", ".join((*FIXED_METHODS, "adaptive")))
        if method == "adaptive":
            out += [(method, "rtol", v) for v in _numbers(values, "--settings")]
        else:
            out += [(method, "steps", n) for n in _numbers(values, "--settings", int)]
    if not out or any(v <= 0 for _, _, v in out):
        raise InputError("give positive steps or tolerances", key="--settings", value=text,
                         allowed="e.g. rk4:1,4;adaptive:1e-4")
    return out


def run_model_precision(args) -> int:
    from granfab.compare.model_precision import model_precision, plot_model_precision, summary
    from granfab.driver.card import load_card

    claim_output(args.out, "figure", inputs=(*args.runs, *args.cards))
    settings = _settings(args.settings)
    ranges = sorted(_numbers(args.ranges, "--ranges"))
    if not ranges or ranges[0] <= 0:
        raise InputError("give positive axial strains", key="--ranges", value=args.ranges,
                         allowed="e.g. 2e-4,1e-3,1e-2")
    cards = {Path(c).stem: load_card(c) for c in args.cards}
    mp = model_precision(cards, args.runs, settings, ranges, control=args.control,
                         repeats=args.repeats, extrapolate=args.extrapolate)
    plot_model_precision(mp, args.out, title="model precision on "
                         + ", ".join(Path(r).stem for r in args.runs[:3])
                         + (" ..." if len(args.runs) > 3 else ""))
    rows = summary(mp)
    if args.json:
        print(json.dumps(_finite({"figure": args.out, "summary": rows, **mp.as_dict()})))
    else:
        from granfab.cli.tables import cell, table

        print(table(["card", "method", "setting", "seconds", "n_rhs",
                     *[f"to {e:g}" for e in mp.ranges]],
                    [[r["card"], r["method"], r.get("steps", r.get("rtol")), r["seconds"],
                      r["n_rhs"], *[r["score"][f"{e:g}"] for e in mp.ranges]] for r in rows]))
        for p in mp.points:
            if p["status"] != "ok":
                print(f"{p['card']} {p['method']} on {p['run']}: {p['status']}: "
                      f"{cell(p['message'])}")
        print(f"wrote {args.out}")
    return 0


def _numbers(text: str, key: str, kind=float) -> list:
    try:
        values = [kind(v) for v in text.split(",") if v.strip()]
    except ValueError:
        raise InputError("not a comma-separated list of numbers", key=key, value=text,
                         allowed="e.g. 0.4,0.2,0.1") from None
    if any(not (math.isfinite(v) and v > 0) for v in values):
        raise InputError("values must be positive and finite", key=key, value=text,
                         allowed="positive numbers")
    return values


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


def run_dem_resolution(args) -> int:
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
    safeties = sorted(_numbers(args.safety, "--safety"))
    inertial = sorted(_numbers(args.inertial, "--inertial"))
    sizes = _numbers(args.n, "--n", int)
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
        print(json.dumps(_finite({"figure": args.out, "tolerance": args.tolerance,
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


def _words(items: list[str]) -> list[str]:
    """Items given with spaces, commas or both between them."""
    return [w.strip() for item in items for w in item.split(",") if w.strip()]


def _floats(items: list[str], key: str, example: str) -> list[float]:
    out = []
    for w in _words(items):
        try:
            out.append(float(w))
        except ValueError:
            raise InputError("not a number", key=key, value=w,
                             allowed=f"numbers, e.g. {example}") from None
    return out


def _figure_pair(out: Path) -> Path:
    """The PDF beside a PNG output or the PNG beside a PDF one (InputError for others)."""
    if out.suffix.lower() not in (".png", ".pdf"):
        raise InputError("not a name for this figure", key="--out", value=str(out),
                         allowed=".png or .pdf (the other format is written beside it)")
    return out.with_suffix(".pdf" if out.suffix.lower() == ".png" else ".png")


def run_stability(args) -> int:
    from granfab.compare.stability import (
        check_integrators,
        check_quantities,
        check_steps,
        plot_stability_map,
        stability_map,
    )
    from granfab.driver.card import load_card

    out = Path(args.out)
    twin = _figure_pair(out)
    claim_outputs([(out, "figure"), (twin, "figure")], inputs=(args.card, *args.paths))
    integrators = check_integrators(_words(args.integrators), key="--integrators")
    steps = check_steps(_floats(args.steps, "--steps", "1e-5,3e-5,1e-4"), key="--steps")
    if not (args.tolerance > 0 and math.isfinite(args.tolerance)):
        raise InputError("must be a positive number", key="--tolerance", value=args.tolerance,
                         allowed="> 0")
    if args.cutbacks < 0:
        raise InputError("must be a whole number", key="--cutbacks", value=args.cutbacks,
                         allowed="an integer >= 0")
    quantities = _words([args.quantities]) if args.quantities is not None else None
    paths = {}
    for given in args.paths:
        file = Path(given)
        if not file.is_file():
            raise InputError("no such load path file", key="--paths", value=given,
                             allowed="path TOML or CSV files")
        label = file.stem if file.stem not in paths else given
        if label in paths:
            raise InputError("the same path twice", key="--paths", value=given,
                             allowed="each path once")
        paths[label] = file
    card = load_card(args.card)
    quantities = check_quantities(card, quantities, key="--quantities")
    smap = stability_map(card, paths, integrators, steps, args.tolerance, quantities,
                         args.cutbacks)
    files = plot_stability_map(smap, out, title=f"{card.law.name} ({Path(args.card).name}): "
                               "where the integrators fail")
    if args.json:
        print(json.dumps(_finite({"figure": [str(f) for f in files], "card": args.card,
                                  **smap.as_dict()})))
        return 0
    from granfab.cli.tables import table

    print(table(["integrator", "path", "last success", "first failure", "outcome"],
                [[b["integrator"], b["path"], b["last_success"], b["first_failure"],
                  b["outcome"]] for b in smap.boundaries()]))
    for c in smap.cells:
        if c["outcome"] != "success":
            print(f"{c['integrator']} on {c['path']} at h = {c['step']:g}: {c['outcome']}: "
                  f"{c['reason']}")
    print("wrote " + ", ".join(str(f) for f in files))
    return 0


def run_dem_stability(args) -> int:
    from granfab_dem.scene import load_scene

    from granfab.compare.dem_stability import check_grid, dem_stability, plot_dem_stability

    out = Path(args.out)
    twin = _figure_pair(out)
    claim_outputs([(out, "figure"), (twin, "figure")], inputs=(args.scene,))
    safeties = check_grid(_floats(args.safety, "--safety", "0.15,0.4"), "--safety", 1.0, True,
                          zero=False)
    dampings = check_grid(_floats(args.damping, "--damping", "0,0.1"), "--damping", 1.0, False)
    for key, v in (("--energy-tolerance", args.energy_tolerance),
                   ("--kinetic-ratio", args.kinetic_ratio)):
        if not (v > 0 and math.isfinite(v)):
            raise InputError("must be a positive number", key=key, value=v, allowed="> 0")
    scene = load_scene(args.scene)
    smap = dem_stability(scene, safeties, dampings, args.energy_tolerance, args.kinetic_ratio)
    files = plot_dem_stability(smap, out, title=f"DEM stability: {Path(args.scene).name}")
    if args.json:
        print(json.dumps(_finite({"figure": [str(f) for f in files], **smap})))
        return 0
    from granfab.cli.tables import table

    print(table(["safety", "damping", "outcome", "energy drift", "kinetic ratio", "steps"],
                [[c["safety"], c["damping"], c["outcome"], c["energy_drift"],
                  c["kinetic_ratio"], c["steps"]] for c in smap["cells"]]))
    for c in smap["cells"]:
        if c["outcome"] != "bounded":
            print(f"safety {c['safety']:g}, damping {c['damping']:g}: {c['outcome']}: "
                  f"{c['reason']}")
    print("wrote " + ", ".join(str(f) for f in files))
    return 0
