"""DEM scenes: validation of every kind of bad input, and the command line's exit status 2."""

from __future__ import annotations

import pytest
from granfab_dem.errors import InputError
from granfab_dem.scene import SPEC, parse_scene, spec_markdown

GOOD = """
[particles]
n = 100
[contact]
kappa = 1e3
"""


def test_defaults_and_kappa_resolution():
    sc = parse_scene(GOOD)
    assert sc.contact.kn == pytest.approx(1e3 * sc.prepare.pressure)
    assert sc.loading.lateral_stress == sc.prepare.pressure
    assert sc.particles.r_min == 0.5 and sc.particles.r_max == 1.0
    assert parse_scene(GOOD, seed=11).seed == 11
    text = spec_markdown()
    for keys in SPEC.values():
        for key in keys:
            assert f"`{key}`" in text


@pytest.mark.parametrize("text,key,value", [
    (GOOD + "\n[particles.extra]\n", "particles.extra", None),
    (GOOD.replace("n = 100", "n = 100\nradius = 1"), "particles.radius", 1),
    (GOOD.replace("n = 100", "n = 100\nr_min = -1.0"), "particles.r_min", -1.0),
    (GOOD.replace("n = 100", "n = 100\nr_min = 2.0"), "particles.r_min", 2.0),
    (GOOD.replace("kappa = 1e3", "kappa = -5.0"), "contact.kappa", -5.0),
    (GOOD.replace("kappa = 1e3", "kappa = 1e3\nmu = -0.1"), "contact.mu", -0.1),
    (GOOD.replace("kappa = 1e3", "kappa = 1e3\nkn = 1e6"), "contact.kn", 1e6),
    (GOOD.replace("kappa = 1e3", "kappa = nan"), "contact.kappa", None),
    (GOOD.replace("kappa = 1e3", "kappa = inf"), "contact.kappa", None),
    (GOOD.replace("n = 100", 'n = "many"'), "particles.n", "many"),
    (GOOD.replace("n = 100", "n = 100.5"), "particles.n", 100.5),
    (GOOD + "[engine]\ndt_safety = 1.5\n", "engine.dt_safety", 1.5),
    (GOOD + '[loading]\ntype = "triaxial"\n', "loading.type", "triaxial"),
    (GOOD + "[loading]\nlateral_stress = -1e5\n", "loading.lateral_stress", -1e5),
    (GOOD + "[contact2]\n", "[contact2]", None),
    ("speed = 3\n" + GOOD, "speed", 3),
])
def test_bad_scene_raises_input_error_naming_key_and_value(text, key, value):
    with pytest.raises(InputError) as info:
        parse_scene(text, source="bad.toml")
    err = info.value
    assert err.key == key
    if value is not None:
        assert err.value == value
    msg = str(err)
    assert "bad.toml" in msg and key in msg and "\n" not in msg


def test_unreachable_stress_target_is_an_input_error(tmp_path):
    from granfab_dem.control import ControlProgram, Mode, Until, check_reachable

    prog = ControlProgram((Mode.STRAIN_RATE, Mode.STRESS, Mode.STRAIN_RATE), (1.0, -5.0, 0.0),
                          Until())
    with pytest.raises(InputError, match="stress"):
        check_reachable([prog], "path.toml")
    prog = ControlProgram((Mode.STRESS,) * 3, (1e5, 1e5, 2e5), Until())
    with pytest.raises(InputError, match="shear"):
        check_reachable([prog], "path.toml")


@pytest.mark.parametrize("content,args", [
    (GOOD.replace("kappa = 1e3", "kappa = 0"), ["run"]),
    (GOOD + "[engine]\nskin = -1\n", ["prepare"]),
    ("this is not toml = = =", ["run"]),
    (None, ["run"]),
])
def test_cli_exits_2_with_one_line(tmp_path, capsys, content, args):
    from granfab.cli.main import main

    scene = tmp_path / "scene.toml"
    if content is not None:
        scene.write_text(content)
    code = main(["dem", *args, str(scene), "-o", str(tmp_path / "out.h5"), "--no-progress"])
    assert code == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "scene.toml" in err[0]
    assert not (tmp_path / "out.h5").exists()


def test_docs_list_the_current_scene_keys():
    from pathlib import Path

    doc = Path(__file__).resolve().parents[1] / "docs" / "dem.md"
    assert spec_markdown() in doc.read_text(encoding="utf-8")
