"""``granfab chart stability CARD.toml --paths P1 P2 ... -o FIG.png``: where each integrator
succeeds, overshoots, goes unstable, breaks a bound of the law or loses controllability, over
strain step x path, with the reason of every failed cell (PNG and PDF).
"""

from __future__ import annotations

import json
import math
from pathlib import Path

from granfab.cli.arguments import figure_pair, floats, words
from granfab.cli.outputs import claim_outputs
from granfab.errors import InputError
from granfab.workflow import json_safe

NAME = "stability"
HELP = "where each integrator fails, over strain step x load path"


def add_arguments(p) -> None:
    from granfab.compare.stability import DEFAULT_STEPS, DEFAULT_TOLERANCE, INTEGRATORS

    p.add_argument("card", help="model card TOML")
    p.add_argument("--paths", nargs="+", required=True, metavar="PATH",
                   help="load path files (TOML or CSV), one row of cells each")
    p.add_argument("--integrators", nargs="+", default=[",".join(INTEGRATORS)], metavar="NAME",
                   help=f"integrators, spaces or commas between them ({','.join(INTEGRATORS)})")
    p.add_argument("--steps", nargs="+", default=[",".join(f"{h:g}" for h in DEFAULT_STEPS)],
                   metavar="H", help="strain steps: the largest change of a strain row per "
                   f"step ({','.join(f'{h:g}' for h in DEFAULT_STEPS)})")
    p.add_argument("--tolerance", type=float, default=DEFAULT_TOLERANCE,
                   help="end error (of the quantities, relative to their change) above which "
                   f"a finished drive overshoots ({DEFAULT_TOLERANCE:g})")
    p.add_argument("--quantities", default=None,
                   help="quantities whose end values are compared, comma separated (those of "
                   "Z,a_c,eta the law has)")
    p.add_argument("--cutbacks", type=int, default=0,
                   help="times a failed step may be halved (0: each cell is its step)")
    p.add_argument("-o", "--out", required=True,
                   help="figure to write (PNG or PDF; the other format is written beside it)")
    p.add_argument("--json", action="store_true", help="one-line JSON summary last on stdout")


def run(args) -> int:
    from granfab.compare.stability import (
        check_integrators,
        check_quantities,
        check_steps,
        plot_stability_map,
        stability_map,
    )
    from granfab.driver.card import load_card

    out = Path(args.out)
    twin = figure_pair(out)
    claim_outputs([(out, "figure"), (twin, "figure")], inputs=(args.card, *args.paths))
    integrators = check_integrators(words(args.integrators), key="--integrators")
    steps = check_steps(floats(args.steps, "--steps", "1e-5,3e-5,1e-4"), key="--steps")
    if not (args.tolerance > 0 and math.isfinite(args.tolerance)):
        raise InputError("must be a positive number", key="--tolerance", value=args.tolerance,
                         allowed="> 0")
    if args.cutbacks < 0:
        raise InputError("must be a whole number", key="--cutbacks", value=args.cutbacks,
                         allowed="an integer >= 0")
    quantities = words([args.quantities]) if args.quantities is not None else None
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
        print(json.dumps(json_safe({"figure": [str(f) for f in files], "card": args.card,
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
