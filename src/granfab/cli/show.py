"""``granfab dem show RUN.h5 --from A --to B -o FIG.png``: the engine's picture of a run.

Force chains at the snapshot nearest axial strain B and the contacts lost and gained since the
one nearest A (:func:`granfab_dem.show.show_run`); the output is checked like every command's.
"""

from __future__ import annotations

import json
import sys

from granfab.cli.outputs import claim_output


def register_show(dem_sub) -> None:
    """Add the ``show`` subcommand to the ``dem`` subparsers."""
    p = dem_sub.add_parser(
        "show",
        help="draw force chains and the contacts lost and gained between two strains",
        description="Draw the packing at the snapshot nearest axial strain B with force chains "
        "(width ~ f_n), the contacts lost and gained since the snapshot nearest A, and polar "
        "histograms of contacts, losses and gains.",
    )
    p.add_argument("run", metavar="RUN.h5", help="run file written by `granfab dem run`")
    p.add_argument("--from", dest="strain_from", type=float, required=True, metavar="A",
                   help="axial strain of the first snapshot (nearest is used)")
    p.add_argument("--to", dest="strain_to", type=float, required=True, metavar="B",
                   help="axial strain of the second snapshot (nearest is used)")
    p.add_argument("-o", "--out", required=True, metavar="FIG.png", help="figure to write")
    p.add_argument("--dpi", type=int, default=150, help="resolution (default 150)")
    p.add_argument("--json", action="store_true", help="print a JSON summary as the last line")
    p.set_defaults(func=run_show)


def run_show(args) -> int:
    """Draw the picture; warnings on standard error, a summary line (or JSON) on stdout."""
    from granfab_dem.show import show_run

    claim_output(args.out, "figure", inputs=(args.run,))
    info = show_run(args.run, args.strain_from, args.strain_to, args.out, dpi=args.dpi)
    for text in info["warnings"]:
        print(f"granfab dem show: warning: {text}", file=sys.stderr)
    summary = {"figure": str(args.out), "from_output": info["from"], "to_output": info["to"],
               "n_lost": info["n_lost"], "n_gained": info["n_gained"]}
    if args.json:
        print(json.dumps(summary))
    else:
        print(f"wrote {args.out}: outputs {info['from']} -> {info['to']}, "
              f"{info['n_lost']} lost, {info['n_gained']} gained")
    return 0
