"""Join model_validation lines run on parts of the family into one line (and their curves).

    python benchmarks/validation_merge.py A.json B.json [--curves A.npz B.npz OUT.npz] > OUT.json

A later line's laws replace the same laws of the same scene in an earlier one and add the laws
it lacks; the scene's verdicts (``ok``: every bound met by ``loss_gain_cs``; ``beats_baselines``)
are taken again from the merged errors. So a line of ``loss_gain_cs`` alone (re-driven with
``model_validation.py --cards-from``) updates that law and keeps the baselines measured before.
Each scene keeps the number of runs its ``loss_gain_cs`` calibration saw (``n_train_runs``, from
its line's ``n_runs`` minus its seeds, unless the line names it), so a scene validated before the
family was complete says so. The strains and quantities of all lines must agree.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))


def _last_line(path: str) -> dict:
    with open(path) as fh:
        lines = [ln for ln in fh.read().splitlines() if ln.strip()]
    return json.loads(lines[-1])


def verdicts(scene: dict) -> None:
    """Set ``ok`` and ``beats_baselines`` of ``scene`` from its errors and bounds (as
    model_validation.py does)."""
    from model_validation import score

    err, bnd = scene["errors"], scene["bounds"]
    if "loss_gain_cs" not in err:
        return
    scene["ok"] = all(abs(e) <= b for q in bnd for e, b in zip(err["loss_gain_cs"][q], bnd[q]))
    if {"loss_gain_2nd", "frozen"} <= set(err):
        s_new = score(err["loss_gain_cs"], bnd)
        scene["beats_baselines"] = all(s_new < score(err[b], bnd)
                                       for b in ("loss_gain_2nd", "frozen"))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("lines", nargs="+", help="model_validation JSON outputs, in order")
    ap.add_argument("--curves", nargs="+", default=None,
                    help="their .npz curve files, then the output .npz")
    args = ap.parse_args()
    parts = [_last_line(p) for p in args.lines]
    first = parts[0]
    for p in parts[1:]:
        if p["strains"] != first["strains"] or p["quantities"] != first["quantities"]:
            sys.exit("validation_merge: the lines differ in their strains or quantities")
    scenes: dict[str, dict] = {}
    for p in parts:
        for s in p["scenes"]:
            s = dict(s, n_train_runs=s.get("n_train_runs", p["n_runs"] - len(s["seeds"])))
            old = scenes.get(s["name"])
            if old is None:
                scenes[s["name"]] = s
                continue
            merged = dict(old) if "loss_gain_cs" not in s["errors"] else dict(s)
            for key in ("errors", "messages", "drive_seconds"):
                merged[key] = {**old.get(key, {}), **s.get(key, {})}
            scenes[s["name"]] = merged
    for s in scenes.values():
        verdicts(s)
    merged = dict(first, scenes=list(scenes.values()), n_scenes=len(scenes),
                  n_ok=sum(s["ok"] for s in scenes.values()),
                  n_runs=max(p["n_runs"] for p in parts),
                  seconds=round(sum(p["seconds"] for p in parts), 1),
                  merged_from=[{"n_runs": p["n_runs"], "scenes": [s["name"] for s in p["scenes"]]}
                               for p in parts])
    print(json.dumps(merged, allow_nan=True))
    if args.curves:
        *inputs, out = args.curves
        if len(inputs) != len(parts):
            sys.exit("validation_merge: give one .npz per line, then the output")
        arrays: dict[str, np.ndarray] = {}
        for path in inputs:
            with np.load(path) as z:
                arrays.update({k: z[k] for k in z.files})
        np.savez_compressed(out, **arrays)


if __name__ == "__main__":
    main()
