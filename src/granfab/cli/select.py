"""``granfab select``: the least model (or DEM setting) a scene needs for a tolerance.

* ``select SCENE_OR_RUN --strain E --tolerance T [--quantities Z,a_c,eta,eps_v]``: the cheapest
  law whose leave-one-scene-out error to ``E`` is within ``T`` for every named quantity, from a
  model-validation result (``--evidence``, default the bundled family's), with every
  candidate's error, the DEM's seed-to-seed noise and the cost; then the cheapest integrator
  setting for the chosen card along a run (``--card``; the run given, or a family run of the
  nearest scene).
* ``select SCENE --dem --strain E --tolerance T``: the cheapest time-step safety, inertial number
  (and, with ``--n``, particle count) whose changes to ``E`` are within ``T`` of the finest
  setting, judged beside the seed-to-seed noise (runs the DEM).

With ``--json`` the last line of standard output is one JSON object.
"""

from __future__ import annotations

import json
from pathlib import Path

from granfab.errors import InputError

LAW_CARDS = {"loss_gain_cs": "disks_family.toml"}  # bundled cards of the validated laws


def _checkout() -> Path:
    import granfab

    return Path(granfab.__file__).resolve().parents[2]


def register(sub) -> None:
    p = sub.add_parser("select", help="the cheapest law, integrator or DEM setting for a "
                                      "tolerance")
    p.add_argument("target", help="a scene TOML or a DEM run file")
    p.add_argument("--strain", type=float, required=True, help="axial strain to reach")
    p.add_argument("--tolerance", type=float, required=True,
                   help="largest absolute error of each quantity")
    p.add_argument("--quantities", default="Z,a_c,eta,eps_v",
                   help="quantities judged, comma separated (Z,a_c,eta,eps_v)")
    p.add_argument("--evidence", default=None,
                   help="model-validation JSON (default: the bundled family's)")
    p.add_argument("--card", default=None,
                   help="card of the chosen law for the integrator choice (default: the "
                        "bundled card of that law)")
    p.add_argument("--no-integrator", action="store_true", help="choose the law only")
    p.add_argument("--dem", action="store_true",
                   help="choose the DEM's time step, inertial number and size instead")
    p.add_argument("--safety", default="0.4,0.3,0.2,0.1",
                   help="--dem: time-step safety factors tried (0.4,0.3,0.2,0.1)")
    p.add_argument("--inertial", default="1e-3,3e-4,1e-4",
                   help="--dem: inertial numbers tried (1e-3,3e-4,1e-4)")
    p.add_argument("--n", default="", help="--dem: particle counts tried (none)")
    p.add_argument("--json", action="store_true", help="print one JSON line")
    p.set_defaults(func=run)


def _scene(target: str):
    from granfab_dem.scene import parse_scene

    from granfab.compare.select import scene_text

    return parse_scene(scene_text(target), source=target, base=Path(target).parent)


def _run_for_integrator(args, pick) -> str | None:
    from granfab.driver.paths import is_hdf5

    if is_hdf5(Path(args.target)):
        return args.target
    family = _checkout() / "dem" / "reference" / "family"
    seeds = pick.get("evidence_seeds") or []
    for name in seeds:
        if (family / f"{name}.h5").is_file():
            return str(family / f"{name}.h5")
    return None


def run(args) -> int:
    from granfab.cli.arguments import numbers
    from granfab.compare import select
    from granfab.workflow import json_safe

    quantities = select.quantities_from(args.quantities)
    if args.dem:
        scene = _scene(args.target)
        out = select.select_dem(scene, args.strain, args.tolerance, quantities,
                                sorted(numbers(args.safety, "--safety")),
                                sorted(numbers(args.inertial, "--inertial")),
                                numbers(args.n, "--n", int))
        _report_dem(out, args.json)
        return 0
    evidence_path = args.evidence or str(_checkout() / "models" / "cards"
                                         / "disks_family.validation.json")
    evidence = select.load_evidence(evidence_path)
    key = select.key_of(args.target)
    out = select.select_model(evidence, key, args.strain, args.tolerance, quantities)
    out["evidence"] = evidence_path
    scene = next(s for s in evidence["scenes"] if s["name"] == out["evidence_scene"])
    out["evidence_seeds"] = scene.get("seeds", [])
    out["integrator"] = None
    if out["choice"] is not None and not args.no_integrator:
        card = args.card
        if card is None and out["choice"] in LAW_CARDS:
            card = str(_checkout() / "models" / "cards" / LAW_CARDS[out["choice"]])
        run_file = _run_for_integrator(args, out)
        if out["choice"] == "frozen":
            out["integrator"] = {"note": "the frozen law's moduli are constant: any integrator "
                                         "with one step per segment is exact"}
        elif card is None or run_file is None:
            out["integrator"] = {"note": "no card or run to drive: give --card and a run file"}
        else:
            from granfab.config import load_card
            from granfab.driver.card import bind

            law, params, y0 = load_card(card).build()
            try:
                out["integrator"] = select.cheapest_integrator(
                    bind(law, params, y0), run_file, args.strain, args.tolerance, quantities)
                out["integrator"].update(card=card, run=run_file)
            except InputError as exc:  # the card refuses the run (outside its measured range)
                out["integrator"] = {"note": f"the card {Path(card).name} refuses the run: "
                                             f"{exc}", "card": card, "run": run_file}
    if args.json:
        print(json.dumps(json_safe(out)))
        return 0
    _report_model(out)
    return 0


def _report_model(out) -> None:
    from granfab.cli.tables import table

    print(f"scene: {out['scene']}; evidence: {out['evidence_scene']} (left out of the "
          f"calibration), strains {', '.join(f'{s:g}' for s in out['checked_strains'])}")
    rows = []
    for c in out["candidates"]:
        for q, v in c["quantities"].items():
            rows.append([c["law"], c["seconds"], q, v["error"], v["noise"],
                         "yes" if v["within"] else "no"])
    print(table(["law", "drive seconds", "quantity", "error", "DEM noise (se)", "within"],
                rows))
    if out["below_noise"]:
        print(f"note: the tolerance is below twice the DEM's own noise for "
              f"{', '.join(out['below_noise'])}")
    if out["choice"] is None:
        print(f"no law in the hierarchy meets {out['tolerance']:g} to eps_a = "
              f"{out['strain']:g}")
        return
    print(f"choice: {out['choice']}")
    integ = out.get("integrator") or {}
    if "note" in integ:
        print(f"integrator: {integ['note']}")
    elif integ:
        pick = integ["choice"]
        if pick is None:
            print(f"integrator: none of those tried is within {integ['bound']:g} of the "
                  "reference")
        else:
            knob = "steps" if "steps" in pick else "rtol"
            print(f"integrator: {pick['method']} {knob} = {pick[knob]:g} "
                  f"({pick['seconds']:.3g} s, {pick['n_rhs']} law evaluations; within "
                  f"{integ['bound']:g} of the reference)")


def _report_dem(out, as_json: bool) -> None:
    from granfab.workflow import json_safe

    if as_json:
        print(json.dumps(json_safe(out)))
        return
    from granfab.cli.tables import cell, table

    print(table(["setting", "seconds", "particle steps", "errors", "within"],
                [[cell(t["setting"]), t["seconds"], t["particle_steps"], cell(t["errors"]),
                  "yes" if t["ok"] else "no"] for t in out["tried"]]))
    print(f"finest: {cell(out['finest']['setting'])} ({out['finest']['seconds']:.3g} s); "
          f"seed-to-seed noise {cell(out['noise'])}")
    if out["below_noise"]:
        print(f"note: the tolerance is below twice the seed-to-seed noise for "
              f"{', '.join(out['below_noise'])}")
    pick = out["choice"]
    print("choice: " + (cell(pick["setting"]) if pick else
                        f"none coarser than the finest meets {out['tolerance']:g}"))
