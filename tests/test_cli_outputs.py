"""No data loss: every command refuses an output that is one of its inputs or a file of another
kind (suffix, HDF5 ``schema``, TOML contents), exit 2 with one line and the file untouched, and
says on stderr when it replaces a result of the same kind (:mod:`granfab.cli.outputs`)."""

from __future__ import annotations

import shutil
from pathlib import Path

import numpy as np
import pytest

from granfab.cli.main import main
from granfab.cli.outputs import check_output, kind_of

ROOT = Path(__file__).resolve().parents[1]
CARD = ROOT / "models" / "cards" / "benchmark_exponential_w08.toml"
PATH = ROOT / "models" / "paths" / "benchmark_drained_eta045.toml"
RUN = ROOT / "dem" / "reference" / "biaxial_dense.h5"
SCENE = ROOT / "dem" / "scenes" / "demo_quick.toml"


@pytest.fixture
def files(tmp_path):
    """Copies of a card, a load path, a run file and a scene, and a drive file made from them."""
    f = {"card": tmp_path / "card.toml", "path": tmp_path / "path.toml",
         "run": tmp_path / "run.h5", "scene": tmp_path / "scene.toml"}
    for key, src in (("card", CARD), ("path", PATH), ("run", RUN), ("scene", SCENE)):
        shutil.copyfile(src, f[key])
    f["drive"] = tmp_path / "drive.h5"
    assert main(["drive", str(f["card"]), str(f["path"]), "-o", str(f["drive"])]) == 0
    return f


def _refused(capsys, argv, expect: str, untouched: Path) -> None:
    before = untouched.read_bytes()
    code = main([str(a) for a in argv])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2, err
    assert len(err) == 1 and err[0].startswith("granfab: error:") and expect in err[0], err
    assert untouched.read_bytes() == before
    assert not list(untouched.parent.glob(".*.tmp"))


def test_output_that_is_an_input_is_refused(files, capsys):
    f = files
    _refused(capsys, ["drive", f["card"], f["path"], "-o", f["card"]], "is also an input",
             f["card"])
    _refused(capsys, ["compare", f["run"], f["drive"], "-o", f["drive"]], "is also an input",
             f["drive"])
    # the same file under another spelling of its path
    other = f["run"].parent / "." / "run.h5"
    _refused(capsys, ["dem", "show", f["run"], "--from", "0", "--to", "1e-3", "-o", other],
             "is also an input", f["run"])


def test_card_path_for_a_drive_output_is_refused(files, capsys, tmp_path):
    f = files
    second = tmp_path / "other_card.toml"
    shutil.copyfile(CARD, second)
    _refused(capsys, ["drive", f["card"], f["path"], "-o", second],
             "not a name for a drive file", second)
    assert not (tmp_path / "new.toml").exists()
    code = main(["drive", str(f["card"]), str(f["path"]), "-o", str(tmp_path / "new.toml")])
    assert code == 2 and not (tmp_path / "new.toml").exists()


def test_toml_over_a_run_file_is_refused(files, capsys):
    _refused(capsys, ["calibrate", files["run"], "-o", files["drive"]],
             "not a name for a model card", files["drive"])
    scene_as_card = files["scene"]
    _refused(capsys, ["calibrate", files["run"], "-o", scene_as_card],
             "not a model card (a scene?); refusing to replace it with a model card",
             scene_as_card)


def test_hdf5_of_another_schema_is_refused(files, capsys):
    f = files
    _refused(capsys, ["drive", f["card"], f["path"], "-o", f["run"]],
             "is a run file (granfab.run/1); refusing to replace it with a drive file", f["run"])
    _refused(capsys, ["dem", "run", f["scene"], "-o", f["drive"], "--no-progress"],
             "is a drive file (granfab.drive/1)", f["drive"])
    _refused(capsys, ["ensemble", f["scene"], "--samples", "1", "-o", f["run"]],
             "is a run file", f["run"])


def test_replacing_a_result_of_the_same_kind_says_so(files, capsys):
    f = files
    capsys.readouterr()
    assert main(["drive", str(f["card"]), str(f["path"]), "-o", str(f["drive"])]) == 0
    err = capsys.readouterr().err
    assert f"replacing the existing drive file {f['drive']}" in err
    fresh = f["drive"].with_name("fresh.h5")
    assert main(["drive", str(f["card"]), str(f["path"]), "-o", str(fresh)]) == 0
    assert "replacing" not in capsys.readouterr().err


def test_kinds_are_read_from_the_files(files, tmp_path):
    from granfab_dem.packings import Packing, write_packing

    pk = Packing(cell=np.eye(2), positions=np.array([[0.2, 0.2], [0.7, 0.6]]),
                 radii=np.array([0.1, 0.12]), velocities=None, spins=None, density=None,
                 types=None, contact_keys=None, contact_xi=None)
    write_packing(tmp_path / "p.txt", pk)
    write_packing(tmp_path / "p.h5", pk)
    (tmp_path / "notes.txt").write_text("not a packing\n")
    assert kind_of(tmp_path / "p.txt")[0] == "packing"
    assert kind_of(tmp_path / "p.h5")[0] == "packing"
    assert kind_of(tmp_path / "notes.txt")[0] is None
    assert kind_of(files["card"])[0] == "card"
    assert kind_of(files["path"])[0] is None
    assert kind_of(files["run"])[0] == "run"
    assert kind_of(files["drive"])[0] == "drive"
    assert check_output(tmp_path / "p.txt", "packing") is True
    with pytest.raises(Exception, match="not a packing"):
        check_output(tmp_path / "notes.txt", "packing")


def test_demo_refuses_a_folder_whose_result_names_hold_other_files(files, capsys, tmp_path):
    folder = tmp_path / "demo"
    folder.mkdir()
    shutil.copyfile(files["drive"], folder / "run.h5")  # a drive file where the run goes
    _refused(capsys, ["demo", "--quick", "--no-progress", "--out", folder],
             "is a drive file (granfab.drive/1); refusing to replace it with a run file",
             folder / "run.h5")
    assert sorted(p.name for p in folder.iterdir()) == ["run.h5"]
