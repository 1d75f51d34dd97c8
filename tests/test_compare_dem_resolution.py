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
