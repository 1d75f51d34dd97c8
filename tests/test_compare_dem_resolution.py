"""DEM resolution sweeps: variants re-parsed exactly, cost scaling, errors against a reference."""

from pathlib import Path

import pytest
from granfab_dem.resolution import resolution_sweep, scene_with
from granfab_dem.scene import load_scene

from granfab.compare.dem_resolution import (
    cheapest_resolution,
    plot_dem_resolution,
    resolution_errors,
)
from granfab.errors import InputError

SCENE = Path(__file__).resolve().parents[1] / "dem" / "scenes" / "demo_quick.toml"


@pytest.fixture(scope="module")
def rows():
    short = scene_with(load_scene(SCENE), {"loading.axial_strain": 4e-4})
    settings = [{"engine.dt_safety": 0.1}, {"engine.dt_safety": 0.2},
                {"engine.dt_safety": 0.1},
                {"engine.dt_safety": 0.1, "loading.inertial_number": 4e-4}]
    return resolution_errors(resolution_sweep(short, settings, check_strain=3e-4))


def test_variant_scenes_keep_every_other_key_and_validate_the_new_one():
    base = load_scene(SCENE)
    v = scene_with(base, {"engine.dt_safety": 0.3})
    assert v.engine.dt_safety == 0.3
    assert v.particles == base.particles and v.contact == base.contact and v.seed == base.seed
    assert "dt_safety = 0.3" in v.text
    with pytest.raises(InputError, match="dt_safety"):
        scene_with(base, {"engine.dt_safety": 2.0})


def test_steps_scale_inversely_with_safety_and_inertial_number(rows):
    fine, coarse, again, fast = rows
    assert coarse["steps"] / fine["steps"] == pytest.approx(0.5, rel=0.01)
    assert fast["steps"] / fine["steps"] == pytest.approx(0.25, rel=0.02)


def test_a_repeated_setting_reproduces_the_reference_exactly(rows, tmp_path):
    fine, coarse, again, fast = rows
    assert fine["reference"] and fine["error"] == 0.0
    assert again["error"] == 0.0 and again["Z"] == fine["Z"] and again["a_c"] == fine["a_c"]
    assert coarse["shared_packing"] and coarse["Z0"] == fine["Z0"]
    pick = cheapest_resolution(rows, tolerance=1.0)
    assert pick is not None and not pick["reference"]
    assert plot_dem_resolution(rows, tmp_path / "res.png").stat().st_size > 10_000


def _row(setting, seconds, Z, a_c=0.3, eta=0.4):
    return {"setting": setting, "seconds": seconds, "steps": 100, "Z0": 4.0, "a_c0": 0.1,
            "Z": Z, "a_c": a_c, "eta": eta, "check_strain": 1e-3}


def _synthetic(noise_Z):
    """The finest (dZ = -1), two coarser safeties (errors 1 % and 10 %) and the finest on
    another seed whose dZ differs by ``noise_Z``."""
    rows = [_row({"engine.dt_safety": 0.1}, 8.0, 3.0),
            _row({"engine.dt_safety": 0.2}, 4.0, 3.01),
            _row({"engine.dt_safety": 0.4}, 2.0, 3.1)]
    return resolution_errors(rows, noise={**_row({"engine.dt_safety": 0.1}, 8.0,
                                                 3.0 + noise_Z), "seed": 2})


def test_the_noise_floor_is_the_other_seed_and_gates_the_recommendation():
    from granfab.compare.dem_resolution import noise_floor, recommendation

    quiet = _synthetic(0.002)
    assert noise_floor(quiet) == pytest.approx(0.002)
    assert cheapest_resolution(quiet, 0.05)["setting"] == {"engine.dt_safety": 0.2}
    assert cheapest_resolution(quiet, 0.2)["setting"] == {"engine.dt_safety": 0.4}
    noisy = _synthetic(0.08)  # the seeds differ by 8 %: a 5 % tolerance is not resolved
    pick, why = recommendation(noisy, 0.05)
    assert pick is None and "noise floor" in why
    assert cheapest_resolution(noisy, 0.2)["setting"] == {"engine.dt_safety": 0.4}
    assert all(not r["reference"] for r in noisy if r.get("noise_row"))


def test_the_resolution_figure_draws_the_noise_band_bars_and_the_pick(tmp_path, monkeypatch):
    from granfab_dem.figstyle import pyplot
    from matplotlib.container import ErrorbarContainer

    kept = []
    monkeypatch.setattr(pyplot(), "close", kept.append)
    plot_dem_resolution(_synthetic(0.002), tmp_path / "r.png", title="t", tolerance=0.05)
    assert (tmp_path / "r.pdf").is_file()
    fig = kept[0]
    (ax,) = fig.axes
    labels = [t.get_text() for t in fig.legends[0].get_texts()]
    assert any(lb.startswith("seed-to-seed noise floor 0.002") for lb in labels)
    assert "recommended: cheapest within the tolerance" in labels
    bars = [c for c in ax.containers if isinstance(c, ErrorbarContainer)]
    assert bars and bars[0].has_yerr
    assert any("dt_safety=0.2" in t.get_text() for t in fig.texts)
