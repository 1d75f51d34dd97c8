"""``granfab calibrate`` and ``granfab compare``.

* ``calibrate RUN.h5 [RUN2.h5 ...] [--law NAME] [--window W] [--z-cs Z] [--start CARD]
  -o CARD.toml``: a model card from a DEM run (or fitted jointly to several), its fit quality
  and warnings.
* ``compare RUN.h5 DRIVE.h5 [DRIVE2.h5 ...] -o FIG.png [--json]``: model against DEM, with the
  errors of the changes of Z, a_c and eta at a few strains.
The ``chart`` family is :mod:`granfab.cli.charts`; the steps are :mod:`granfab.workflow`'s.
With ``--json`` the last line of standard output is one JSON object.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import textwrap
from pathlib import Path

from granfab.cli.outputs import claim_output
from granfab.errors import InputError
from granfab.workflow import calibrate_to_file, json_safe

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
    p.add_argument("--start", default=None, metavar="CARD",
                   help="a card of the same law whose fitted parameters start the fit (laws "
                        "with their own calibration, e.g. loss_gain_cs)")
    p.add_argument("-o", "--out", required=True, help="model card to write (TOML)")
    p.add_argument("--json", action="store_true", help="one-line JSON summary last on stdout")
    p.set_defaults(func=run_calibrate)

    p = sub.add_parser("compare", help="model against DEM: figure and error metrics")
    p.add_argument("run", help="DEM run file")
    p.add_argument("drives", nargs="+", help="one or more drive files")
    p.add_argument("-o", "--out", required=True, help="figure to write (PNG)")
    p.add_argument("--json", action="store_true", help="one-line JSON summary last on stdout")
    p.set_defaults(func=run_compare)


def run_calibrate(args) -> int:
    from granfab.compare.calibrate import calibration_laws, law_calibration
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
    if args.start is not None:
        raise InputError(f"law {args.law!r} is calibrated by the core, which takes no --start",
                         key="--start", value=args.start, allowed="leave it out")
    runs = args.runs[0] if len(args.runs) == 1 else args.runs
    cal = calibrate_to_file(runs, args.out, law=args.law, window=args.window, bins=args.bins,
                            z_cs=args.z_cs)
    for line in cal.warnings:
        print(f"granfab calibrate: warning: {line}", file=sys.stderr)
    summary = {"card": args.out, "law": cal.law, **cal.diagnostics}
    if args.json:
        print(json.dumps(json_safe(summary)))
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

    from granfab.config import load_card, loads_card

    for flag, value in (("--window", args.window), ("--z-cs", args.z_cs)):
        if value is not None:
            raise InputError(f"law {args.law!r} calibrates itself and takes no {flag}",
                             key=flag, value=value, allowed="leave it out")
    options = {}
    if args.start is not None:
        start = load_card(args.start)
        if start.law != args.law:
            raise InputError("the starting card is of another law", key="--start",
                             value=f"{args.start} ({start.law})", allowed=f"a {args.law} card")
        options["start"] = dict(start.parameters)
    text, report = calibrate_runs(list(args.runs), **options)
    loads_card(text, source=args.out)
    atomic_write_text(args.out, text)
    for line in report.get("warnings", ()):
        print(f"granfab calibrate: warning: {line}", file=sys.stderr)
    if args.json:
        print(json.dumps(json_safe({"card": args.out, "law": args.law, **report})))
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
    from granfab.workflow import compare_curves, curve_of_drive_file, read_dem

    claim_output(args.out, "figure", inputs=(args.run, *args.drives))
    truth = read_dem(args.run)  # an ensemble file: its mean, with its standard-error band
    curves = dict(curve_of_drive_file(file) for file in args.drives)
    metrics = compare_curves(truth, curves, args.out,
                             title=f"{Path(args.run).name}: model against DEM")
    if args.json:
        print(json.dumps(json_safe({"figure": args.out, "metrics": metrics})))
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


