"""``granfab drive``: drive file written and read back, JSON summary, exit codes, replay."""

import json

import numpy as np
import pytest
from granfab_dem.atomic import atomic_write_text

from granfab.cli.main import main
from granfab.errors import FileFormatError
from granfab.io import read_drive

CARD = """
law = "frozen"
[parameters]
K = 1.0e6
G = 5.0e5
[initial]
stress = [1.0e5, 1.0e5, 0.0]
"""
PATH = """
name = "drained"
[[segment]]
xx = { strain_increment = 2e-3 }
yy = "hold"
xy = "fix"
steps = 20
stop = { eta_above = 0.01 }
"""


@pytest.fixture
def files(tmp_path):
    atomic_write_text(tmp_path / "card.toml", CARD)
    atomic_write_text(tmp_path / "path.toml", PATH)
    return tmp_path


def test_drive_writes_a_drive_file_and_a_json_summary(files, capsys):
    out = files / "d.h5"
    rc = main(["drive", str(files / "card.toml"), str(files / "path.toml"), "-o", str(out),
               "--json", "--integrator", "heun"])
    assert rc == 0
    summary = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    assert summary["status"] == "success" and summary["final"]["eta"] == pytest.approx(0.01)
    d = read_drive(out)
    assert d.attrs["schema"] == "granfab.drive/1" and d.law == "frozen"
    assert d.attrs["integrator"] == "heun" and "frozen" in d.attrs["model_card"]
    assert "eta_above" in d.attrs["path"]
    for name in ("strain", "stress", "p", "q", "Z", "a_c", "theta_c", "n_steps", "n_rhs",
                 "err_est"):
        assert name in d.series, name
    assert d.series["strain"].shape == (len(d.y), 3)
    np.testing.assert_allclose(d.series["stress"][:, 1], 1.0e5, rtol=1e-12)
    assert d.series["q"][-1] / d.series["p"][-1] == pytest.approx(0.01, rel=1e-10)


def test_bad_input_exits_2_in_one_line(files, capsys):
    rc = main(["drive", str(files / "card.toml"), str(files / "nope.toml"), "-o", "x.h5"])
    err = capsys.readouterr().err.strip()
    assert rc == 2 and len(err.splitlines()) == 1 and "nope.toml" in err
    (files / "bad.toml").write_text(PATH.replace('"hold"', '"keep"'))
    assert main(["drive", str(files / "card.toml"), str(files / "bad.toml"), "-o",
                 str(files / "x.h5")]) == 2
    assert "segment[1].yy" in capsys.readouterr().err


def test_numerical_failure_exits_3_writes_a_case_and_replays(files, capsys):
    # a shear stress imposed on a point without shear stiffness cannot be carried
    card = files / "card.toml"
    path = files / "over.toml"
    path.write_text("""
        [[segment]]
        name = "push"
        xx = { stress = 1.0e5 }
        yy = { stress = 1.0e5 }
        xy = { stress = 2.0e6 }
        steps = 4
    """)
    card.write_text(CARD.replace("G = 5.0e5", "G = 0.0"))  # no shear stiffness at all
    out = files / "f.h5"
    rc = main(["drive", str(card), str(path), "-o", str(out), "--json"])
    captured = capsys.readouterr()
    assert rc == 3 and "controllability" in captured.err
    summary = json.loads(captured.out.strip().splitlines()[-1])
    assert summary["status"] == "uncontrollable" and summary["case_file"]
    case = json.loads(open(summary["case_file"]).read())
    assert case["schema"] == "granfab.case/1" and case["step"] == 0
    assert read_drive(out).attrs["status"] != 0
    rc = main(["drive", "--replay", summary["case_file"], "--json"])
    captured = capsys.readouterr()
    assert rc == 3 and json.loads(captured.out.strip())["status"] == "uncontrollable"


def test_reader_refuses_foreign_files(files):
    (files / "x.h5").write_bytes(b"not hdf5 at all")
    with pytest.raises(FileFormatError):
        read_drive(files / "x.h5")
