"""granfab select: the cheapest validated law for a tolerance, its integrator, and bad input."""

from __future__ import annotations

import json
import math
from pathlib import Path

import pytest

from granfab.cli.main import main
from granfab.compare import select
from granfab.errors import InputError

ROOT = Path(__file__).resolve().parents[1]
FAMILY = ROOT / "dem" / "reference" / "family"
NAN = float("nan")


def _errors(dz, da, eta, ev):
    return {"dZ": dz, "da_c": da, "eta": eta, "eps_v": ev}


def _evidence():
    """Two validated scenes. frozen is cheap and good to 2e-4 only; loss_gain_2nd stops before
    2e-3; loss_gain_cs is good to 1e-3 and misses eta at 1e-2."""
    se = _errors([0.005] * 4, [0.002] * 4, [0.003] * 4, [1e-5] * 4)
    laws = {
        "frozen": _errors([0.01, 0.2, 0.3, 0.5], [0.005, 0.05, 0.1, 0.2], [0.01, 0.2, 0.3, 0.5],
                          [1e-5, 1e-4, 1e-3, 1e-2]),
        "loss_gain_2nd": _errors([0.01, 0.03, NAN, NAN], [0.01, 0.03, NAN, NAN],
                                 [0.01, 0.03, NAN, NAN], [1e-5, 1e-4, NAN, NAN]),
        "loss_gain_cs": _errors([0.01, 0.02, 0.03, 0.04], [0.01, 0.02, 0.03, 0.04],
                                [-0.01, -0.02, 0.04, -0.2], [1e-5, -2e-5, 3e-5, 4e-5]),
    }
    scenes = [{"name": name, "seeds": [f"{name}_s1"], "errors": laws, "dem_se": se,
               "drive_seconds": {"frozen": 0.1, "loss_gain_2nd": 0.3, "loss_gain_cs": 0.6}}
              for name in ("dense_mu0.3_k1e4", "dense_mu0.5_k1e3", "loose_mu0.5_k1e4")]
    return {"benchmark": "model_validation", "strains": [2e-4, 1e-3, 2e-3, 1e-2],
            "scenes": scenes}


def test_the_cheapest_law_within_the_tolerance_is_chosen():
    ev = _evidence()
    key = select.SceneKey("dense", 0.3, 1e4)
    assert select.select_model(ev, key, 2e-4, 0.05)["choice"] == "frozen"
    # to 1e-3 frozen misses; loss_gain_2nd is cheaper than loss_gain_cs and meets 0.05
    assert select.select_model(ev, key, 1e-3, 0.05)["choice"] == "loss_gain_2nd"
    # between 1e-3 and 2e-3 the bracket's upper end counts: loss_gain_2nd has stopped there
    out = select.select_model(ev, key, 1.5e-3, 0.05)
    assert out["choice"] == "loss_gain_cs"
    assert out["checked_strains"] == [2e-4, 1e-3, 2e-3]
    lg2 = next(c for c in out["candidates"] if c["law"] == "loss_gain_2nd")
    assert math.isinf(lg2["quantities"]["dZ"]["error"]) and not lg2["ok"]
    # to 1e-2 nothing meets 0.05 on eta, but without eta loss_gain_cs does
    assert select.select_model(ev, key, 1e-2, 0.05)["choice"] is None
    assert select.select_model(ev, key, 1e-2, 0.05, ("dZ", "da_c"))["choice"] == "loss_gain_cs"


def test_nearest_scene_and_the_noise_floor():
    ev = _evidence()
    out = select.select_model(ev, select.SceneKey("dense", 0.45, 2e3), 2e-4, 0.004)
    assert out["evidence_scene"] == "dense_mu0.5_k1e3"
    assert out["below_noise"] == ["dZ", "eta"]  # 0.004 < 2 x 0.005 and 2 x 0.003


@pytest.mark.parametrize("kwargs, key", [
    ({"strain": 2e-2}, "--strain"),
    ({"strain": -1e-3}, "--strain"),
    ({"tolerance": 0.0}, "--tolerance"),
    ({"key": select.SceneKey("dense", 0.9, 1e4)}, "mu"),
    ({"key": select.SceneKey("dense", 0.4, 1e6)}, "kappa"),
])
def test_bad_input_names_the_value(kwargs, key):
    args = {"key": select.SceneKey("dense", 0.3, 1e4), "strain": 1e-3, "tolerance": 0.05,
            **kwargs}
    with pytest.raises(InputError) as err:
        select.select_model(_evidence(), args["key"], args["strain"], args["tolerance"])
    assert err.value.key == key


def test_quantity_names():
    assert select.quantities_from("Z,a_c,eta") == ("dZ", "da_c", "eta")
    with pytest.raises(InputError, match="unknown quantity"):
        select.quantities_from("Z,q")


def test_cli_reads_the_scene_of_a_run_and_exits_2_on_bad_input(tmp_path, capsys):
    ev = tmp_path / "ev.json"
    ev.write_text(json.dumps(_evidence()))
    run = FAMILY / "dense_mu0.3_k1e4_s1.h5"
    assert main(["select", str(run), "--strain", "2e-4", "--tolerance", "0.05",
                 "--evidence", str(ev), "--json"]) == 0
    out = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    assert out["choice"] == "frozen" and out["evidence_scene"] == "dense_mu0.3_k1e4"
    assert "exact" in out["integrator"]["note"]
    assert main(["select", str(run), "--strain", "1", "--tolerance", "0.05",
                 "--evidence", str(ev)]) == 2
    assert "--strain" in capsys.readouterr().err
    assert main(["select", str(run), "--strain", "1e-3", "--tolerance", "0.05",
                 "--quantities", "Z,xi", "--evidence", str(ev)]) == 2


def test_the_integrator_choice_is_the_cheapest_within_a_tenth_of_the_tolerance():
    """On the bundled card along a family run: the chosen setting's errors are within the
    bound, and every cheaper setting tried missed it."""
    from granfab.config import load_card
    from granfab.driver.card import bind

    law, params, y0 = load_card(ROOT / "models" / "cards" / "disks_family.toml").build()
    tol = 0.02
    out = select.cheapest_integrator(
        bind(law, params, y0), FAMILY / "dense_mu0.5_k1e4_s1.h5", 5e-4, tol,
        settings=(("rk4", "steps", 1), ("rk4", "steps", 2), ("rk4", "steps", 8)), repeats=1,
        reference=("rk4", "steps", 32))
    pick = out["choice"]
    assert pick is not None and out["bound"] == pytest.approx(0.1 * tol)
    assert all(e <= out["bound"] for e in pick["errors"].values())
    for t in out["tried"]:
        if t.get("seconds", math.inf) < pick["seconds"]:
            assert not t["ok"]
    errs = [max(t["errors"].values()) for t in out["tried"]]
    assert errs[-1] <= errs[0]  # finer steps are not worse


def test_dem_selection_on_a_tiny_scene(tmp_path):
    """The chosen DEM setting's errors against the finest are within the tolerance, the finest
    is never chosen over a passing coarser one, and the seed noise is measured."""
    from _tiny_scene import BIAXIAL_4E3, tiny_scene
    from granfab_dem.scene import load_scene

    path = tmp_path / "tiny.toml"
    path.write_text(tiny_scene(BIAXIAL_4E3))
    scene = load_scene(path)
    out = select.select_dem(scene, 5e-4, 0.5, safeties=(0.3, 0.15), inertials=(1e-3, 1e-4))
    assert all(n > 0 for n in out["noise"].values())  # two seeds differ
    pick = out["choice"]
    assert pick is not None and pick["ok"]
    assert all(e <= 0.5 for e in pick["errors"].values())
    assert pick["setting"] != out["finest"]["setting"]  # a coarser setting passed
    assert pick["particle_steps"] < out["finest"]["particle_steps"]  # and costs less
    with pytest.raises(InputError, match="loading"):
        select.select_dem(scene, 1e-2, 0.5)
    with pytest.raises(InputError, match=r"\(0, 1\)"):
        select.select_dem(scene, 1e-3, 0.5, safeties=(0.3, 1.5))
