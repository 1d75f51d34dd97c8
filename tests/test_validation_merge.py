"""benchmarks/validation_merge.py: a later line's laws replace the same laws of a scene, the
baselines it lacks are kept, and the scene's verdicts follow the merged errors."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
Q = ("dZ", "da_c", "eta", "eps_v")


def _scene(errors: dict[str, float], n_train=None) -> dict:
    s = {"name": "dense_mu0.5_k1e4", "ok": False, "beats_baselines": False,
         "seeds": ["a", "b"], "bounds": {q: [1.0] * 4 for q in Q},
         "errors": {law: {q: [e] * 4 for q in Q} for law, e in errors.items()},
         "messages": {law: [] for law in errors}, "drive_seconds": {law: 0.1 for law in errors}}
    if n_train is not None:
        s["n_train_runs"] = n_train
    return s


def _line(scenes, n_runs) -> dict:
    return {"benchmark": "model_validation", "strains": [2e-4, 1e-3, 2e-3, 1e-2],
            "quantities": list(Q), "n_runs": n_runs, "scenes": scenes, "seconds": 1.0}


def test_a_line_of_one_law_updates_it_and_keeps_the_baselines(tmp_path):
    first = _line([_scene({"loss_gain_cs": 3.0, "loss_gain_2nd": 2.0, "frozen": 4.0})], 44)
    later = _line([_scene({"loss_gain_cs": 0.5}, n_train=40)], 52)
    a, b = tmp_path / "a.json", tmp_path / "b.json"
    a.write_text(json.dumps(first))
    b.write_text(json.dumps(later))
    out = subprocess.run([sys.executable, str(ROOT / "benchmarks" / "validation_merge.py"),
                          str(a), str(b)], capture_output=True, text=True, check=True).stdout
    merged = json.loads(out)
    (s,) = merged["scenes"]
    assert s["errors"]["loss_gain_cs"]["dZ"] == [0.5] * 4
    assert s["errors"]["loss_gain_2nd"]["dZ"] == [2.0] * 4 and "frozen" in s["errors"]
    assert s["ok"] and s["beats_baselines"]  # 0.5 of every bound, below both baselines
    assert s["n_train_runs"] == 40  # named by the later line, not 52 minus the seeds
    assert merged["n_ok"] == 1
