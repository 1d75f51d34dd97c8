"""``granfab chart model-precision RUN.h5 [RUN2.h5 ...] --cards CARD ... -o FIG.png``: error
against the DEM (in validation bounds, per strain range) against the cost of a drive, for each
card and integrator setting.
"""

from __future__ import annotations

import json
from pathlib import Path

from granfab.cli.arguments import numbers
from granfab.cli.outputs import claim_output
from granfab.errors import InputError
from granfab.workflow import json_safe

NAME = "model-precision"
HELP = "error against the DEM versus cost, for cards and integrators"


def add_arguments(p) -> None:
    p.add_argument("runs", nargs="+", metavar="RUN",
                   help="DEM run or ensemble file(s): the truth (an ensemble's samples' mean)")
    p.add_argument("--cards", nargs="+", required=True, help="model card TOML(s) to compare")
    p.add_argument("-o", "--out", required=True, help="figure to write (PNG)")
    p.add_argument("--settings", default="rk4:1,4;adaptive:1e-4",
                   help="integrator settings, 'method:values;...' (steps of forward_euler, "
                        "heun, rk4, backward_euler; rtol of adaptive) (rk4:1,4;adaptive:1e-4)")
    p.add_argument("--ranges", default="2e-4,1e-3,1e-2",
                   help="ends of the axial-strain ranges judged (2e-4,1e-3,1e-2)")
    p.add_argument("--control", choices=("run", "measured"), default="run",
                   help="run: the stress is the law's (lateral stress held); measured: every "
                        "measured strain and stress imposed (run)")
    p.add_argument("--repeats", type=int, default=3, help="timed repeats per drive (3)")
    p.add_argument("--extrapolate", action="store_true",
                   help="let cards leave their measured friction or stiffness range")
    p.add_argument("--json", action="store_true", help="one-line JSON summary last on stdout")


def integrator_settings(text: str) -> list[tuple[str, str, float]]:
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
            out += [(method, "rtol", v) for v in numbers(values, "--settings")]
        else:
            out += [(method, "steps", n) for n in numbers(values, "--settings", int)]
    if not out or any(v <= 0 for _, _, v in out):
        raise InputError("give positive steps or tolerances", key="--settings", value=text,
                         allowed="e.g. rk4:1,4;adaptive:1e-4")
    return out


def run(args) -> int:
    from granfab.compare.model_precision import model_precision, plot_model_precision, summary
    from granfab.driver.card import load_card

    claim_output(args.out, "figure", inputs=(*args.runs, *args.cards))
    settings = integrator_settings(args.settings)
    ranges = sorted(numbers(args.ranges, "--ranges"))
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
        print(json.dumps(json_safe({"figure": args.out, "summary": rows, **mp.as_dict()})))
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
