"""Model-precision chart: errors per strain range in validation bounds, stopped drives, the CLI."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest

from granfab.cli.main import main
from granfab.compare.bounds import validation_bound
from granfab.compare.model_precision import range_errors

ROOT = Path(__file__).resolve().parents[1]
RUN = ROOT / "dem" / "reference" / "family" / "dense_mu0.5_k1e4_s1.h5"


def _curves(ea, offset=0.0):
    return {"ea": ea, "dZ": -20.0 * ea + offset, "da_c": 30.0 * ea, "eta": 0.1 + 50 * ea,
            "eps_v": 0.1 * ea}


def test_range_error_is_the_worst_row_in_bounds():
    ea = np.linspace(0.0, 1e-2, 101)
    dem = _curves(ea)
    model = _curves(np.linspace(0.0, 1e-2, 37), offset=0.01)  # another grid: interpolated
    err = range_errors(dem, model, (1e-3, 1e-2))
    # dZ is off by 0.01 everywhere: the worst row has the smallest bound (0.05 below |dZ| = 1/3)
    assert err["0.001"]["dZ"] == pytest.approx(0.01 / 0.05, rel=1e-9)
    rows = ea > 0
    expect = np.max(0.01 / validation_bound("dZ", dem["dZ"][rows]))
    assert err["0.01"]["dZ"] == pytest.approx(expect, rel=1e-9)
    assert err["0.01"]["da_c"] == pytest.approx(0.0, abs=1e-9)  # linear: exact interpolation


def test_a_stopped_drive_fails_the_ranges_it_did_not_finish():
    ea = np.linspace(0.0, 1e-2, 101)
    model = _curves(np.linspace(0.0, 2e-3, 21))
    err = range_errors(_curves(ea), model, (1e-3, 1e-2))
    assert math.isfinite(err["0.001"]["eta"])
    assert all(math.isinf(v) for v in err["0.01"].values())


def test_chart_on_a_family_run(tmp_path, capsys):
    out = tmp_path / "mp.png"
    card = ROOT / "models" / "cards" / "disks_family.toml"
    assert main(["chart", "model-precision", str(RUN), "--cards", str(card), "--settings",
                 "rk4:1,2", "--ranges", "2e-4,1e-3", "--repeats", "1", "-o", str(out),
                 "--json"]) == 0
    line = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    assert out.is_file() and len(line["points"]) == 2
    assert line["ranges"] == [2e-4, 1e-3]
    for p in line["points"]:
        assert p["status"] == "ok" and p["n_rhs"] > 0
        assert set(p["errors"]["0.001"]) == {"dZ", "da_c", "eta", "eps_v"}
    # two steps per segment evaluate the law about twice as often as one
    n1, n2 = (p["n_rhs"] for p in line["points"])
    assert 1.8 < n2 / n1 < 2.2


@pytest.mark.parametrize("settings", ["euler:2", "rk4:0", ""])
def test_bad_settings_exit_2(tmp_path, capsys, settings):
    card = ROOT / "models" / "cards" / "disks_family.toml"
    assert main(["chart", "model-precision", str(RUN), "--cards", str(card), "--settings",
                 settings, "-o", str(tmp_path / "x.png")]) == 2
    assert "--settings" in capsys.readouterr().err
    assert not (tmp_path / "x.png").exists()
