"""Accuracy of the plastic loss laws against DEM runs: calibrate on one run, check on others.

    python benchmarks/plastic_accuracy.py TRAIN.h5 CHECK.h5 [CHECK2.h5 ...] [--laws a,b]
        [--z-cs Z] [--hold chi_g=1.9] [--plastic plastic_form=linear,plastic_weight=uniform]

For each law: ``granfab.compare.calibrate.calibrate(TRAIN, law)`` with its default window (2e-4
for the stress-driven laws, 1e-3 for the plastic ones), then the calibrated card, with each
run's own initial state, is driven along that run's measured path (stress given) and the
relative errors of dZ and da_c are taken at eps_a = 2e-4 ... 1e-2 (NaN past a run's end;
``granfab.compare.metrics.change_errors``: +0.2 = a change 20 % larger than the DEM's).
Prints ONE JSON line: {law: {"parameters": {...}, "errors": {run: {"Z": {...}, "a_c": {...}}}}}.
The runs are inputs (e.g. ``granfab dem run dem/scenes/demo.toml -o s1.h5 --seed 1``).
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np
from granfab_dem.loadpath import from_series
from granfab_dem.runfile import open_run

from granfab.compare.calibrate import calibrate
from granfab.compare.metrics import change_errors
from granfab.driver import drive
from granfab.laws import get_law

AT = (2e-4, 5e-4, 1e-3, 2e-3, 5e-3, 1e-2)
DEFAULT_LAWS = ("loss_gain_2nd", "loss_gain_plastic_2nd", "loss_gain_plastic")


def dem_series(run_file: str | Path) -> tuple[dict[str, np.ndarray], dict]:
    """The run's series (strain from its start) and its initial state for a card."""
    with open_run(run_file) as r:
        d = {k: np.asarray(r.series(k)) for k in ("strain", "stress", "Z", "a_c", "theta_c")}
    d["strain"] = d["strain"] - d["strain"][0]
    initial = {"stress": [float(v) for v in d["stress"][0]], "Z": float(d["Z"][0]),
               "a_c": float(d["a_c"][0]), "theta_c": float(d["theta_c"][0])}
    return d, initial


def check(cal, run_file: str | Path) -> dict:
    """Errors of the calibrated law along ``run_file``'s measured path, from its own start."""
    d, initial = dem_series(run_file)
    path = from_series(d["strain"], d["stress"], "measured", name="measured")
    law = get_law(cal.law, **dict(cal.options))
    res = drive(law, path, integrator="rk4", params=dict(cal.parameters), initial=initial,
                check=False)
    err = change_errors(d, res.series(), AT, quantities=("Z", "a_c"))
    err["reached_eps_a"] = float(res.series()["strain"][-1, 0])
    return err


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("train")
    ap.add_argument("checks", nargs="+")
    ap.add_argument("--laws", default=",".join(DEFAULT_LAWS))
    ap.add_argument("--z-cs", type=float, default=None)
    ap.add_argument("--hold", default="", help="fitted parameters held, e.g. chi_g=1.9")
    ap.add_argument("--plastic", default="", help="plastic options, e.g. plastic_form=linear")
    args = ap.parse_args()
    hold = {k: float(v) for k, v in _pairs(args.hold)}
    plastic = dict(_pairs(args.plastic))
    out = {}
    for name in args.laws.split(","):
        kw = {"z_cs": args.z_cs, "plastic_options": plastic} if "plastic" in name else {}
        kw["hold"] = hold
        cal = calibrate(args.train, law=name, **kw)
        keys = ("P0", "chi_g", "omega_n", "beta", "Z_cs", "G0")
        out[name] = {
            "window": cal.diagnostics["window"],
            "parameters": {k: cal.parameters[k] for k in keys if k in cal.parameters},
            "errors": {Path(f).name: check(cal, f) for f in [args.train, *args.checks]},
        }
    print(json.dumps({"train": Path(args.train).name, "at": AT, "hold": hold,
                      "plastic_options": plastic, "laws": out}))


def _pairs(text: str) -> list[tuple[str, str]]:
    """'a=1,b=x' -> [('a', '1'), ('b', 'x')]."""
    return [tuple(item.split("=", 1)) for item in text.split(",") if item]


if __name__ == "__main__":
    main()
