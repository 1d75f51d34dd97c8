"""``granfab dem compare-peer``: run files held against another code's curve.

``compare-peer RUN.h5 [RUN2.h5 ...] PEER.csv [--columns Q=COL,...] [--swap-axes]
[--strain engineering|log] [--compare Z,q_over_p] [--split STRAIN] [-o FIG.png]
[--peer-label NAME] [--log-strain] [--json]``
interpolates each run at the peer's strains and prints the row-wise differences (run - peer)
and their largest magnitude and rms, below and above ``--split`` when given
(:mod:`granfab.compare.peer`). ``-o`` draws one panel a compared quantity, the runs as lines and
the peer as markers. With ``--json`` standard output is one JSON line.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

from granfab.cli.outputs import claim_output
from granfab.errors import InputError


def register_compare_peer(dsub):
    """Add ``compare-peer`` to the ``granfab dem`` subcommands."""
    from granfab.compare.peer import QUANTITIES, STRAIN_MEASURES

    p = dsub.add_parser("compare-peer", help="hold run files against another code's curve")
    p.add_argument("files", nargs="+", metavar="FILE",
                   help="RUN.h5 [RUN2.h5 ...] then PEER.csv (a header of column names, then "
                        "rows of numbers)")
    p.add_argument("--columns", default=None,
                   help="QUANTITY=COLUMN pairs mapping the peer's columns (quantities: "
                        f"{', '.join(QUANTITIES)}; default strain=eps_axial,Z=Z,"
                        "q_over_p=q_over_p where present)")
    p.add_argument("--swap-axes", action="store_true",
                   help="the peer loads along y: its sigma_xx is the run's sigma_yy")
    p.add_argument("--strain", choices=STRAIN_MEASURES, default="engineering",
                   help="the measure of the peer's strains (default engineering, 1 - L/L0)")
    p.add_argument("--compare", default=None,
                   help="quantities to compare, comma-separated (default: every one both have)")
    p.add_argument("--split", type=float, default=None,
                   help="also report rows up to this strain and past it separately")
    p.add_argument("-o", "--out", default=None, help="figure (.png, .pdf, .svg)")
    p.add_argument("--peer-label", default=None,
                   help="the peer's name in the figure (default: its file name)")
    p.add_argument("--log-strain", action="store_true",
                   help="the figure's strain axis logarithmic (zero-strain rows left out)")
    p.add_argument("--json", action="store_true", help="one JSON line on standard output")
    p.set_defaults(func=run_compare_peer)


def run_compare_peer(args) -> int:
    from granfab.compare.peer import (
        compare_curves,
        parse_columns,
        plot_peer,
        read_peer_curve,
        run_curve,
    )

    if len(args.files) < 2:
        raise InputError("give at least one run file and then the peer curve", key="FILE",
                         value=" ".join(args.files), allowed="RUN.h5 [RUN2.h5 ...] PEER.csv")
    *run_paths, peer_path = args.files
    if args.split is not None and not math.isfinite(args.split):
        raise InputError("not a finite strain", key="--split", value=args.split,
                         allowed="a finite number")
    if args.out is not None:
        claim_output(args.out, "figure", inputs=tuple(args.files))
    quantities = None
    if args.compare:
        quantities = [q.strip() for q in args.compare.split(",") if q.strip()]
    peer = read_peer_curve(peer_path, parse_columns(args.columns), swap_axes=args.swap_axes)
    results = []
    curves = []
    for path in run_paths:
        curve = run_curve(path, args.strain)
        cmp = compare_curves(curve, peer, quantities, split=args.split)
        quantities = list(cmp.quantities)  # every run compared on the same quantities
        results.append((path, cmp))
        curves.append((_label(path), curve))
    if args.out is not None:
        plot_peer(curves, peer, quantities, args.out,
                  peer_label=args.peer_label or Path(peer_path).stem,
                  strain_label=f"axial strain ({args.strain})", log_strain=args.log_strain,
                  title=", ".join(label for label, _ in curves) + " against "
                  + (args.peer_label or Path(peer_path).stem))
    if args.json:
        print(json.dumps({"peer": str(peer_path), "strain": args.strain,
                          "swap_axes": bool(args.swap_axes), "figure": args.out,
                          "runs": [{"run": str(p), **c.summary(), "row_diffs": c.rows()}
                                   for p, c in results]}, allow_nan=False))
        return 0
    for path, cmp in results:
        _print_table(path, cmp)
    if args.out is not None:
        print(f"figure: {args.out}")
    return 0


def _label(path) -> str:
    """A run's legend: its file name and, when recorded, its contact kinematics."""
    from granfab_dem.runreader import open_run

    with open_run(path) as r:
        kin = r.attrs.get("contact_relative_velocity")
    stem = Path(path).stem
    return f"{stem} ({kin})" if kin and kin not in stem else stem


def _print_table(path, cmp) -> None:
    from granfab.cli.tables import table

    names = list(cmp.quantities)
    head = ["strain"] + [f"{q} {w}" for q in names for w in ("run", "peer", "diff")]
    rows = [[f"{e:.4e}"] + [f"{v:.5g}" for q in names for v in
                            (cmp.run[q][k], cmp.peer[q][k], cmp.difference(q)[k])]
            for k, e in enumerate(cmp.strain)]
    print(f"{path}: {len(rows)} rows")
    print(table(head, rows))
    s = cmp.summary()
    parts = [("all", s["all"])]
    if "below" in s:
        parts += [(f"<= {s['split']:g}", s["below"]), (f"> {s['split']:g}", s["above"])]
    summary_rows = []
    for label, stats in parts:
        for q in names:
            st = stats[q]
            summary_rows.append([label, q, st["rows"],
                                 "-" if st["max_abs"] is None else f"{st['max_abs']:.4g}",
                                 "-" if st["rms"] is None else f"{st['rms']:.4g}"])
    print(table(["rows", "quantity", "n", "max |diff|", "rms"], summary_rows))
