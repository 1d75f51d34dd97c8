"""Leave one scene out: calibrate ``loss_gain_cs`` on the reference family without a scene,
predict that scene strain-driven, and compare with the DEM mean of its seeds. One JSON line.

A scene is one (density, mu, kappa) of ``dem/reference/family`` (make_family.py); its seeds are
its independent packings. For each held-out scene:

* ``loss_gain_cs`` is calibrated (``fit_family``) on every other run, critical-state runs
  included, written as a card and driven by :func:`granfab.driver.drive` along each seed's own
  control (axial strain imposed, lateral stress as the DEM held it, no shear), from the seed's
  own state at output 0;
* ``loss_gain_2nd`` and, with ``--laws``, ``loss_gain_plastic_2nd``, calibrated on one training
  run of the same friction (the other density or stiffness: their own calibration,
  ``granfab.compare.calibrate``), and ``frozen`` (the seed's own measured initial moduli, a
  structure that never changes) are driven the same way; without ``loss_gain_cs`` in ``--laws``
  no fit is made (to add a law to an earlier line with ``validation_merge.py``);
* the model's change at eps_a = 2e-4, 1e-3, 2e-3, 1e-2 (ΔZ, Δa_c, eta = q/p, eps_v), averaged
  over the seeds, is compared with the DEM mean over the seeds, beside the seed-to-seed standard
  error of that mean and the bound of each quantity (|ΔZ error| <= max(0.15 |ΔZ|, 0.05),
  |Δa_c error| <= max(0.15 |Δa_c|, 0.02), |eta error| <= 0.03,
  |eps_v error| <= max(0.2 |eps_v|, 2e-4)). A drive that stops early counts as failed from
  the strain it stopped at.

Where each fit starts (``--start``): by default (``cross``) every held-out scene's fit starts
from a card fitted, from the generic starts, on the family without the half of the drained
scenes the scene belongs to (the scenes in sorted order, alternately in half 0 and half 1): no
start has seen the scene it is used for, and only two extra fits are made. ``--start CARD``
starts every fit from that card's parameters instead (quicker, but a card fitted on the whole
family has seen every scene: the fit is local, so some of the held-out scene leaks into it).

``--outside RUN.h5 ...`` drives ``--card`` (default ``models/cards/disks_family.toml``,
calibrated on the whole family) as it is along runs made outside the family (another N,
preparation or unit system); ``--scenes`` with no names leaves the family out.
``--cards-from DIR`` drives the held-out cards an earlier run kept with ``--cards DIR`` instead
of fitting them again (each was fitted without its scene, so the check stays out of sample):
a change of the law's integration or of a baseline is then re-measured in minutes.

Every law is driven with its own default integrator (:attr:`EvolutionLaw.default_integrator`:
``adaptive`` for ``loss_gain_cs``, ``rk4`` with one step a row for the baselines).

Usage (from the repository root; a fit takes about a minute, the first drives compile)::

    python benchmarks/model_validation.py [--scenes dense_mu0.5_k1e4 ...] [--family DIR]
        [--laws loss_gain_cs,loss_gain_2nd,frozen,loss_gain_plastic_2nd] [--no-baselines]
        [--max-nfev N] [--cards DIR | --cards-from DIR] [--curves FILE.npz]
        [--outside RUN.h5 ...] [--card CARD] [--start cross|CARD]
"""

from __future__ import annotations

import argparse
import json
import re
import sys
import tempfile
import time
import warnings
from collections import defaultdict
from pathlib import Path

import numpy as np

from granfab.compare.bounds import QUANTITIES

ROOT = Path(__file__).resolve().parents[1]
FAMILY = ROOT / "dem" / "reference" / "family"
STRAINS = (2.0e-4, 1.0e-3, 2.0e-3, 1.0e-2)
GRID = np.logspace(-6, -2, 81)  # axial strains of the curves kept for the figures
NAME = re.compile(r"^(dense|loose|critical)_mu([0-9.]+)_(k1e\d)_s(\d+)$")


def scene_of(path: Path) -> str | None:
    """'dense_mu0.5_k1e4' for 'dense_mu0.5_k1e4_s2.h5'; None for a file of another name."""
    m = NAME.match(path.stem)
    return None if m is None else f"{m[1]}_mu{m[2]}_{m[3]}"


def _at(eps: np.ndarray, values: np.ndarray, target: float, reached: float) -> float:
    """The value at the row nearest ``target``; NaN beyond what a drive reached."""
    if target > reached * (1 + 1e-6) or target > eps.max() * (1 + 1e-6):
        return float("nan")
    return float(values[int(np.argmin(np.abs(eps - target)))])


def dem_values(run, grid: np.ndarray) -> tuple[dict, dict]:
    """(the DEM's values at STRAINS, its curves on ``grid``)."""
    from granfab_models.cs_runs import dem_changes

    ea = run.series["strain"][:, 0] - run.series["strain"][0, 0]
    top = float(ea.max())
    out = dem_changes(run, np.arange(len(ea)))
    curves = {q: np.where(grid <= top * (1 + 1e-9), np.interp(grid, ea, out[q]), np.nan)
              for q in QUANTITIES}
    return {q: [_at(ea, out[q], t, top) for t in STRAINS] for q in QUANTITIES}, curves


def drive_values(card, run_file: str, grid: np.ndarray) -> tuple[dict, str, dict]:
    """(values at STRAINS, message, curves on the axial strains ``grid``) of a card driven along
    a run's own control (NaN beyond where a drive stopped)."""
    from granfab.driver import drive

    res = drive(card, run_file, check=False)
    d = res.law.derived(res.params, res.y)
    ea = res.y[:, 0] - res.y[0, 0]
    reached = float(ea.max()) if res.success else float(ea[-1]) if len(ea) else 0.0
    y = res.y
    p = 0.5 * (y[:, 3] + y[:, 4])
    zero = np.zeros(len(y))
    Z = d.get("Z", zero)
    a_c = d.get("a_c", zero)
    out = {"dZ": Z - Z[0], "da_c": a_c - a_c[0],
           "eta": np.hypot(0.5 * (y[:, 3] - y[:, 4]), y[:, 5]) / p,
           "eps_v": (y[:, 0] - y[0, 0]) + (y[:, 1] - y[0, 1])}
    msg = "" if res.success else str(res.message)
    order = np.argsort(ea)
    curves = {q: np.where(grid <= reached * (1 + 1e-9),
                          np.interp(grid, ea[order], out[q][order]), np.nan) for q in QUANTITIES}
    return ({q: [_at(ea, out[q], t, reached) for t in STRAINS] for q in QUANTITIES}, msg,
            curves)


def score(errors: dict, bnd: dict) -> float:
    """Sum of |error| / bound over quantities and strains (10 for a strain not reached)."""
    return float(sum(10.0 if not np.isfinite(e) else abs(e) / b for q in QUANTITIES
                     for e, b in zip(errors[q], bnd[q])))


def bounds(dem_mean: dict) -> dict:
    from granfab_models.cs_runs import tolerance

    return {q: tolerance(q, np.asarray(dem_mean[q])).tolist() for q in QUANTITIES}


def cross_start(train: list, half: int, card_dir: Path, max_nfev: int) -> tuple[dict, str]:
    """(parameters, card file name) of the start for the held-out scenes of ``half``: a fit
    from the generic starts on ``train`` (the family without that half), kept in ``card_dir``
    and read back from there when an earlier run left it."""
    from granfab_models.cs_calibration import card_toml, fit_family

    from granfab.config import load_card

    path = card_dir / f"start_without_half{half}.toml"
    if not path.is_file():
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", RuntimeWarning)
            fc = fit_family(train, max_nfev=max_nfev, start=None)
        path.write_text(card_toml(fc, f"loss_gain_cs start: the family without half {half}"))
    return dict(load_card(path).parameters), path.name


def frozen_card(run):
    """The frozen-structure baseline: the seed's own measured initial moduli, forever."""
    from granfab.driver.card import bind

    kn = run.kappa * 0.5 * (run.initial["stress"][0] + run.initial["stress"][1])
    return bind("frozen", {"K": run.measured["K0"] * kn, "G": run.measured["G0"] * kn},
                {"stress": run.initial["stress"], "Z": run.initial["Z"],
                 "a_c": run.initial["a_c"], "theta_c": run.initial["theta_c"]})


def run_calibrated_card(law: str, train_file: str, run, cache: dict, tables: dict | None):
    """``law`` (``loss_gain_2nd``, ``loss_gain``, ``loss_gain_plastic_2nd``: laws calibrated on
    one run by ``granfab.compare.calibrate``; ``loss_only``: ``loss_gain``'s calibration with the
    gains dropped) calibrated on ``train_file`` (cached), from the seed's initial state;
    ``tables``: the family's measured tables over friction (the plastic law's Z_cs)."""
    from granfab.driver.card import bind
    from granfab.laws import get_law

    cal = _calibration("loss_gain" if law == "loss_only" else law, train_file, run, cache,
                       tables)
    target = get_law(law if law == "loss_only" else cal.law, **dict(cal.options))
    used = getattr(target, "used_parameters", None)  # a configured law may take fewer
    names = set(used()) if used is not None else {prm.name for prm in target.parameters}
    initial = {"stress": run.initial["stress"], "Z": run.initial["Z"], "a_c": run.initial["a_c"],
               "theta_c": run.initial["theta_c"]}
    return bind(target, {k: v for k, v in cal.parameters.items() if k in names}, initial)


def _calibration(law: str, train_file: str, run, cache: dict, tables: dict | None):
    """``granfab.compare.calibrate`` of ``law`` on ``train_file``, cached."""
    from granfab.compare.calibrate import calibrate
    from granfab.paramtables import interpolate_tables

    if (law, train_file) not in cache:
        z_cs = None
        if "plastic" in law:  # its Z_cs: the family's critical-state runs at this friction
            z_cs = interpolate_tables(tables, {"mu": run.mu, "kappa": run.kappa},
                                      extrapolate=True)["Z_cs"]
        cache[(law, train_file)] = calibrate(train_file, law=law, z_cs=z_cs)
    return cache[(law, train_file)]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--family", default=str(FAMILY), help="folder of the family's run files")
    ap.add_argument("--scenes", nargs="*", help="held-out scenes (default: every drained one)")
    ap.add_argument("--no-baselines", action="store_true", help="only loss_gain_cs")
    ap.add_argument("--laws", default="loss_gain_cs,loss_gain_2nd,frozen",
                    help="laws to drive, comma separated: loss_gain_cs (fitted without the "
                         "scene), loss_gain_2nd, loss_gain (binned), loss_only (its losses "
                         "alone) and loss_gain_plastic_2nd (calibrated on one training run of "
                         "the nearest friction), frozen")
    ap.add_argument("--max-nfev", type=int, default=60, help="least-squares evaluations a fit")
    ap.add_argument("--cards", default=None, help="keep the held-out cards in this folder")
    ap.add_argument("--cards-from", default=None,
                    help="drive the held-out cards an earlier --cards run kept in this folder "
                         "(without_SCENE.toml) instead of fitting them again")
    ap.add_argument("--curves", default=None, help="write every curve to this .npz file")
    ap.add_argument("--outside", nargs="*", help="run files outside the family: driven with the "
                    "--card card as it is (no fit)")
    ap.add_argument("--card", default=str(ROOT / "models" / "cards" / "disks_family.toml"),
                    help="the card --outside drives")
    ap.add_argument("--start-nfev", type=int, default=150,
                    help="least-squares evaluations of each cross-fit start (per stage)")
    ap.add_argument("--start", default="cross",
                    help="'cross' (a card fitted without the held-out scene's half starts its "
                         "fit) or a card whose fitted parameters start every fit")
    args = ap.parse_args()

    from granfab_models.cs_calibration import card_toml, fit_family
    from granfab_models.cs_runs import read_run

    from granfab.errors import InputError, UnstableError

    files = sorted(Path(args.family).glob("*.h5"))
    runs = {f: read_run(f) for f in files if scene_of(f)}
    by_scene = defaultdict(list)
    for f in runs:
        by_scene[scene_of(f)].append(f)
    held = [s for s in sorted(by_scene) if not s.startswith("critical")]
    if args.scenes is not None:
        unknown = sorted(set(args.scenes) - set(held))
        if unknown:
            sys.exit(f"model_validation: unknown scene(s) {unknown}; the family has {held}")
        held = args.scenes
    card_dir = Path(args.cards or tempfile.mkdtemp(prefix="granfab_validation_"))
    card_dir.mkdir(parents=True, exist_ok=True)
    every = [s for s in sorted(by_scene) if not s.startswith("critical")]
    if args.start == "cross":
        cache: dict = {}

        def start_for(name):
            half = every.index(name) % 2
            if half not in cache:
                out = set(every[half::2])
                cache[half] = cross_start(
                    [runs[f] for f in runs if scene_of(f) not in out], half, card_dir,
                    args.start_nfev)
            return cache[half]
    elif Path(args.start).is_file():
        from granfab.config import load_card

        fixed = dict(load_card(args.start).parameters)

        def start_for(name):
            return fixed, Path(args.start).name
    else:
        sys.exit(f"model_validation: --start must be 'cross' or a card file, not {args.start!r}")
    t0 = time.time()
    lg2_cache: dict = {}
    scenes = []
    all_curves: dict = {}
    tasks = [(name, by_scene[name], None) for name in held]
    for f in args.outside or ():
        r = read_run(f)
        runs[Path(f)] = r
        tasks.append((f"outside:{r.name}", [Path(f)], Path(args.card)))
    wanted = [w.strip() for w in args.laws.split(",") if w.strip()]
    if args.no_baselines:
        wanted = ["loss_gain_cs"]
    known = ("loss_gain_cs", "loss_gain_2nd", "loss_gain", "loss_only", "loss_gain_plastic_2nd",
             "frozen")
    if not wanted or set(wanted) - set(known):
        sys.exit(f"model_validation: --laws must name some of {', '.join(known)}")
    tables = None
    if "loss_gain_plastic_2nd" in wanted:  # measured once: the critical-state tables over mu
        from granfab_models.cs_calibration import measured_material

        tables = measured_material([runs[f] for f in runs if scene_of(f)])[0]
    for name, test, given_card in tasks:
        train = [runs[f] for f in runs if f not in test and scene_of(f)]
        t_fit = time.time()
        fit_warnings: list = []
        card_path = None
        n_train = None
        start_name = None
        if "loss_gain_cs" not in wanted:
            pass
        elif given_card is None and args.cards_from:
            card_path = Path(args.cards_from) / f"without_{name}.toml"
            if not card_path.is_file():
                sys.exit(f"model_validation: no held-out card {card_path}")
            seen = re.search(r"on (\d+) runs", card_path.read_text().splitlines()[0])
            n_train = int(seen[1]) if seen else None
        elif given_card is None:
            start, start_name = start_for(name)
            with warnings.catch_warnings():
                warnings.simplefilter("ignore", RuntimeWarning)
                fc = fit_family(train, max_nfev=args.max_nfev, start=start)
            card_path = card_dir / f"without_{name}.toml"
            card_path.write_text(card_toml(fc, f"loss_gain_cs without {name}"))
            fit_warnings = fc.warnings
        else:
            card_path = given_card
        t_fit = time.time() - t_fit
        dem_all = [dem_values(runs[f], GRID) for f in test]
        dem = [d[0] for d in dem_all]
        curves = {f"dem_{q}": np.array([d[1][q] for d in dem_all]) for q in QUANTITIES}
        dem_mean = {q: np.nanmean([d[q] for d in dem], axis=0).tolist() for q in QUANTITIES}
        dem_se = {q: (np.nanstd([d[q] for d in dem], axis=0, ddof=1) / np.sqrt(len(dem))
                      ).tolist() if len(dem) > 1 else [float("nan")] * len(STRAINS)
                  for q in QUANTITIES}
        bnd = bounds(dem_mean)
        laws = {}
        if "loss_gain_cs" in wanted:
            laws["loss_gain_cs"] = lambda f, c=card_path: str(c)
        mu = runs[test[0]].mu
        near = min({r.mu for r in train}, key=lambda m: abs(m - mu))
        train_same_mu = [f for f in runs if f not in test and scene_of(f)
                         and runs[f].mu == near and runs[f].kind != "critical"]
        for law in ("loss_gain_2nd", "loss_gain", "loss_only", "loss_gain_plastic_2nd"):
            if law in wanted:
                laws[law] = lambda f, t=train_same_mu, law=law: run_calibrated_card(
                    law, str(t[0]), runs[f], lg2_cache, tables)
        if "frozen" in wanted:
            laws["frozen"] = lambda f: frozen_card(runs[f])
        errors, messages, costs = {}, {}, {}
        for law, make in laws.items():
            vals, msgs = [], []
            tl = time.time()
            model_curves = []
            for f in test:
                try:
                    v, msg, c = drive_values(make(f), str(f), GRID)
                except (InputError, UnstableError) as exc:  # refused, or its calibration failed
                    nan = [float("nan")] * len(STRAINS)
                    v, msg = {q: nan for q in QUANTITIES}, f"refused: {exc}"
                    c = {q: np.full(len(GRID), np.nan) for q in QUANTITIES}
                vals.append(v)
                msgs.append(msg)
                model_curves.append(c)
            for q in QUANTITIES:
                curves[f"{law}_{q}"] = np.array([c[q] for c in model_curves])
            costs[law] = (time.time() - tl) / len(test)
            mean = {q: np.mean([v[q] for v in vals], axis=0) for q in QUANTITIES}
            errors[law] = {q: (mean[q] - np.asarray(dem_mean[q])).tolist() for q in QUANTITIES}
            messages[law] = [m for m in msgs if m]
        ok = "loss_gain_cs" in errors and all(
            abs(e) <= b for q in QUANTITIES for e, b in zip(errors["loss_gain_cs"][q], bnd[q]))
        beats = None
        if {"loss_gain_cs", "loss_gain_2nd", "frozen"} <= set(errors):
            s_new = score(errors["loss_gain_cs"], bnd)
            beats = all(s_new < score(errors[b], bnd) for b in ("loss_gain_2nd", "frozen"))
        scenes.append({"name": name, "ok": bool(ok), "beats_baselines": beats,
                       "seeds": [runs[f].name for f in test], "errors": errors,
                       "dem_mean": dem_mean, "dem_se": dem_se, "bounds": bnd,
                       "messages": messages, "fit_seconds": round(t_fit, 1),
                       "drive_seconds": {k: round(v, 3) for k, v in costs.items()},
                       "fit_warnings": fit_warnings,
                       **({"fit_start": start_name} if start_name else {}),
                       **({"n_train_runs": n_train} if n_train is not None else {})})
        all_curves[name] = curves
        print(f"{name}: ok={ok}", file=sys.stderr, flush=True)
    if args.curves:
        np.savez_compressed(args.curves, grid=GRID, **{f"{n}/{k}": v for n, c in
                                                      all_curves.items() for k, v in c.items()})
    line = {"benchmark": "model_validation", "law": "loss_gain_cs", "strains": list(STRAINS),
            "quantities": list(QUANTITIES), "n_runs": len(runs), "scenes": scenes,
            "n_ok": sum(s["ok"] for s in scenes), "n_scenes": len(scenes),
            "seconds": round(time.time() - t0, 1),
            "cards": str(args.cards_from or card_dir), "refitted": not args.cards_from}
    print(json.dumps(line, allow_nan=True))


if __name__ == "__main__":
    main()
