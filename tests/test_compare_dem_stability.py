"""The engine's stability map over time-step safety x contact damping, on the 40-disk scene.

Velocity Verlet on a spring-dashpot contact is stable only for dt < (2/omega) (sqrt(1 + z^2) - z)
(z the fraction of critical damping): damping lowers the largest stable time step, so a safety
that is bounded without damping may drift with it; far below that bound every damping is
bounded, and at the bound with strong damping the engine stops the run itself.
"""

import json

import pytest
from _tiny_scene import BIAXIAL_4E3, tiny_scene
from granfab_dem.scene import parse_scene

from granfab.cli.main import main
from granfab.compare.dem_stability import dem_stability


@pytest.fixture(scope="module")
def scene_file(tmp_path_factory):
    path = tmp_path_factory.mktemp("scene") / "tiny.toml"
    path.write_text(tiny_scene(BIAXIAL_4E3, name="tiny"))
    return path


def test_damping_lowers_the_stable_time_step_and_the_cli_writes_every_cell(scene_file, tmp_path,
                                                                           capsys):
    out = tmp_path / "dem.png"
    rc = main(["chart", "dem-stability", str(scene_file), "--safety", "0.15,0.7,1.0",
               "--damping", "0", "0.5", "-o", str(out), "--json"])
    captured = capsys.readouterr()
    assert rc == 0, captured.err
    smap = json.loads(captured.out.strip().splitlines()[-1])
    assert out.stat().st_size > 5_000 and (tmp_path / "dem.pdf").exists()
    cell = {(c["safety"], c["damping"]): c for c in smap["cells"]}
    assert len(cell) == 6
    for d in (0.0, 0.5):  # far below the bound: the energy balance closes to 1e-3
        assert cell[0.15, d]["outcome"] == "bounded" and cell[0.15, d]["energy_drift"] < 1e-3
    assert cell[0.7, 0.0]["outcome"] == "bounded"
    assert cell[0.7, 0.5]["outcome"] in ("energy drift", "unstable"), cell[0.7, 0.5]
    assert cell[1.0, 0.0]["outcome"] == "energy drift" and cell[1.0, 0.0]["energy_drift"] > 0.1
    assert cell[1.0, 0.5]["outcome"] == "unstable" and "step" in cell[1.0, 0.5]["reason"]
    assert cell[0.7, 0.0]["steps"] < cell[0.15, 0.0]["steps"]  # a larger step, fewer of them


def test_a_fast_loading_is_not_quasi_static():
    fast = BIAXIAL_4E3.replace("axial_strain = 0.004", "axial_strain = 0.004\n"
                               "inertial_number = 0.01")
    smap = dem_stability(parse_scene(tiny_scene(fast), source="fast"), safeties=(0.15,),
                         dampings=(0.1,))
    (cell,) = smap["cells"]
    assert cell["outcome"] == "not quasi-static", cell
    assert cell["kinetic_ratio"] > 1e-3 and "on average" in cell["reason"]


@pytest.mark.parametrize("args, named", [
    (["--safety", "0"], "--safety = 0.0"),
    (["--safety", "1.5"], "--safety = 1.5"),
    (["--damping", "1"], "--damping = 1.0"),
    (["--damping", "x"], "--damping = 'x'"),
])
def test_bad_grid_exits_2_naming_the_value_and_writes_nothing(scene_file, tmp_path, capsys,
                                                              args, named):
    rc = main(["chart", "dem-stability", str(scene_file), "-o", str(tmp_path / "d.png"), *args])
    err = capsys.readouterr().err
    assert rc == 2, err
    assert len(err.strip().splitlines()) == 1 and named in err and "allowed" in err, err
    assert list(tmp_path.iterdir()) == []
