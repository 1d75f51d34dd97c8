"""The README's main job: ``granfab demo`` runs end to end and writes what it promises."""

import json

from granfab.cli.main import main


def test_quick_demo_writes_every_result_and_sees_the_small_strain_regime(tmp_path, capsys):
    out = tmp_path / "demo"
    assert main(["demo", "--quick", "--no-progress", "--out", str(out)]) == 0
    for name in ("run.h5", "contacts.png", "card.toml", "drive_measured.h5", "drive_control.h5",
                 "drive_frozen.h5", "compare.png", "work_precision.png", "summary.json",
                 "card_plastic.toml", "drive_plastic.h5"):
        assert (out / name).is_file(), name
    summary = json.loads((out / "summary.json").read_text())
    dem = summary["dem"]
    # The physics the demo exists to show: Z falls and a_c rises below eps_a = 1e-3.
    assert dem["Z_at_check"] < dem["Z0"] - 0.05
    assert dem["a_c_at_check"] > dem["a_c0"] + 0.02
    # The stress-driven law moves Z the right way; the frozen baseline cannot move it at all.
    m = summary["metrics"]
    assert m["frozen baseline"]["change_error"]["Z"]["0.001"] == -1.0
    assert -1.0 < m["loss_gain_2nd, measured stress"]["change_error"]["Z"]["0.0002"] < 1.0
    assert summary["work_precision"]["cheapest_1e-4"] is not None
    # docs/plastic.md: past the threshold the plastic term recovers the losses the stress misses
    plastic = m["loss_gain_plastic_2nd, measured stress"]["change_error"]["Z"]["0.001"]
    assert abs(plastic) < abs(m["loss_gain_2nd, measured stress"]["change_error"]["Z"]["0.001"])
    assert "done in" in capsys.readouterr().out


def test_demo_refuses_a_file_as_output_folder(tmp_path, capsys):
    f = tmp_path / "afile"
    f.write_text("x")
    assert main(["demo", "--quick", "--out", str(f)]) == 2
    assert "not a folder" in capsys.readouterr().err
