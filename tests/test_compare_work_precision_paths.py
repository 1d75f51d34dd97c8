"""``granfab chart work-precision`` on the bundled benchmark and on a run's path, cut short with
``--until``; the Radau reference survives trial states the law refuses."""

import json
from pathlib import Path

import numpy as np
import pytest
from granfab_dem.atomic import atomic_write_text
from granfab_dem.runfile import RunWriter

from granfab.cli.main import main
from granfab.compare.work_precision import work_precision
from granfab.driver import drive, paths
from granfab.driver.card import load_card
from granfab.errors import InputError

MODELS = Path(__file__).resolve().parents[1] / "models"


def test_until_cuts_a_path_at_the_axial_strain():
    lp = paths.until_axial_strain(paths.drained_biaxial(2e-3, 20), 5e-4)
    r = drive("frozen", lp, "rk4", params={"K": 1e7, "G": 5e6},
              initial={"stress": [1e5, 1e5, 0.0]})
    assert r.y[-1, 0] == pytest.approx(5e-4, rel=1e-12) and len(r.y) == 6
    with pytest.raises(InputError, match="until"):
        paths.until_axial_strain(lp, 0.0)


def test_work_precision_on_the_bundled_benchmark():
    card = load_card(MODELS / "cards" / "benchmark_exponential_w08.toml")
    wp = work_precision(card, MODELS / "paths" / "benchmark_drained_eta045.toml",
                        methods=("rk4",), steps=(1000,), rtols=(), repeats=1)
    # the closed form of the benchmark: Z/Z0 = 0.90798, a_c = 0.18714 at eta = 0.45
    assert wp.reference["end"]["Z"] / 4.0 == pytest.approx(0.90798, abs=2e-5)
    assert wp.reference["end"]["a_c"] == pytest.approx(0.18714, abs=2e-5)
    assert wp.reference["adaptive_difference"] < 1e-6
    assert [p["method"] for p in wp.points] == ["rk4"] and wp.points[0]["error"] < 1e-6


def test_the_chart_on_a_run_path_cut_short(tmp_path, capsys):
    n = 30
    exx = np.linspace(0.0, 3e-3, n)
    with RunWriter(tmp_path / "run.h5", scene_text="# synthetic", seed=1) as w:
        for k in range(n):
            w.append({"strain": [exx[k], -0.3 * exx[k], 0.0],
                      "stress": [1e5 + 1e7 * exx[k], 1e5, 0.0], "time": float(k)})
    atomic_write_text(tmp_path / "card.toml", 'law = "frozen"\n[parameters]\nK = 1.0e7\n'
                      'G = 5.0e6\n[initial]\nstress = [1.0e5, 1.0e5, 0.0]\n')
    args = ["chart", "work-precision", str(tmp_path / "card.toml"), str(tmp_path / "run.h5"),
            "-o", str(tmp_path / "wp.png"), "--repeats", "1", "--json"]
    assert main([*args, "--until", "1e-3"]) == 0
    out = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    assert (tmp_path / "wp.png").exists() and out["points"]
    assert main([*args, "--until", "nan"]) == 2
    assert "until" in capsys.readouterr().err
