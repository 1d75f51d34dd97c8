"""The command line's small promises: show warns on a distant snapshot, a closed pipe is not an
error, --debug goes anywhere, CSV errors name the line, results print as aligned tables, the
demo's folder is ignored by git, and prepare + run --packing follows the one-shot run."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from _tiny_scene import BIAXIAL_4E3, tiny_scene
from granfab_dem.loadpath import load_path

from granfab.cli.main import main
from granfab.cli.tables import cell, table
from granfab.errors import InputError

ROOT = Path(__file__).resolve().parents[1]
RUN = ROOT / "dem" / "reference" / "biaxial_dense.h5"  # snapshots at eps_a = 0 and 1.12e-3
CARD = ROOT / "models" / "cards" / "benchmark_exponential_w08.toml"


def test_show_warns_when_it_snaps_to_a_distant_snapshot(tmp_path, capsys):
    assert main(["dem", "show", str(RUN), "--from", "0", "--to", "2e-3",
                 "-o", str(tmp_path / "far.png")]) == 0
    err = capsys.readouterr().err
    assert "warning: --to 0.002: the nearest snapshot is at axial strain 0.00112" in err
    assert "snapshots at 0, 0.00112" in err and "--from" not in err
    assert main(["dem", "show", str(RUN), "--from", "0", "--to", "1.1e-3",
                 "-o", str(tmp_path / "near.png")]) == 0
    assert "warning" not in capsys.readouterr().err


def test_closed_pipe_ends_quietly():
    env = dict(os.environ)
    proc = subprocess.Popen([sys.executable, "-m", "granfab.cli.main", "laws"],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, env=env)
    proc.stdout.close()  # the reader is gone before the first line (as `| head -0` would)
    err = proc.stderr.read().decode()
    assert proc.wait(timeout=120) == 0, err
    assert "BrokenPipeError" not in err and "Traceback" not in err and err == ""


def test_debug_is_accepted_anywhere(tmp_path, capsys):
    assert main(["--debug", "laws"]) == 0
    assert main(["laws", "--debug"]) == 0
    capsys.readouterr()
    code = main(["drive", str(CARD), str(tmp_path / "missing.toml"), "--debug",
                 "-o", str(tmp_path / "d.h5")])
    err = capsys.readouterr().err
    assert code == 2 and "Traceback" in err and "missing.toml" in err.splitlines()[-1]


@pytest.mark.parametrize(("bad_row", "expect"), [
    ("1e-4,oops,0", "not a number"),
    ("1e-4,1e5", "wrong number of columns"),
    ("nan,1e5,0", "must be finite"),
    ("1e-4,1e5,0.5", "whole number of steps"),
])
def test_csv_errors_name_the_line_of_the_file(tmp_path, bad_row, expect):
    text = ("# a measured path\n\nstrain_xx,stress_yy,steps\n0,1e5,1\n# comment\n"
            f"{bad_row}\n2e-4,1e5,1\n")
    if "steps" in expect:
        text = text.replace("0,1e5,1\n", "0,1e5,2\n")
    path = tmp_path / "p.csv"
    path.write_text(text)
    with pytest.raises(InputError) as info:
        load_path(path)
    assert "line 6" in str(info.value) and expect in str(info.value)


def test_gitignore_covers_the_demo_folder():
    lines = (ROOT / ".gitignore").read_text().splitlines()
    assert "granfab-demo/" in lines


def test_tables_are_aligned_and_never_raw_dicts():
    text = table(["name", "value"], [["a", 1.5], ["longer", float("nan")],
                                     ["d", {"x": 1, "y": 2.0}]])
    lines = text.splitlines()
    assert lines[0].startswith("name    value") and set(lines[1]) == {"-", " "}
    assert lines[2] == "a       1.5" and lines[3] == "longer  -"
    assert lines[4] == "d       x=1, y=2"
    assert cell(np.float64(2.0e-5)) == "2e-05" and cell(None) == "-"


def test_bench_prints_a_table(capsys):
    assert main(["dem", "bench", "--n", "500", "--steps", "20"]) == 0
    out = capsys.readouterr().out.splitlines()
    assert out[0].split() == ["quantity", "value"]
    assert "{" not in "".join(out) and len(out) > 5
    col = out[0].index("value")
    assert all(len(ln) > col and ln[col - 2:col] == "  " for ln in out[2:])


TWO_STEP_SCENE = tiny_scene(BIAXIAL_4E3, name="prepare then run")


def test_prepare_then_run_follows_the_one_shot_run(tmp_path, capsys):
    """Not bit for bit (docs/dem.md says why), but the same trajectory to 1e-4 of its scale;
    with --json each step ends with one JSON line."""
    import json

    from granfab_dem.runfile import open_run

    scene = tmp_path / "s.toml"
    scene.write_text(TWO_STEP_SCENE)
    one, two, pk = tmp_path / "one.h5", tmp_path / "two.h5", tmp_path / "pk.h5"
    assert main(["dem", "run", str(scene), "-o", str(one), "--no-progress"]) == 0
    assert main(["dem", "prepare", str(scene), "-o", str(pk), "--no-progress", "--json"]) == 0
    prepared = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    assert prepared["n"] == 40 and abs(prepared["p"] - 1e5) < 1e2 and prepared["steps"] > 0
    assert main(["dem", "run", str(scene), "--packing", str(pk), "-o", str(two),
                 "--no-progress", "--json"]) == 0
    ran = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    assert ran["status"] == "complete" and ran["strain"][0] == pytest.approx(0.004, rel=1e-3)
    assert main(["dem", "run", str(scene), "-o", str(two), "--resume", "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["status"] == "already complete"
    with open_run(one) as a, open_run(two) as b:
        assert a.n_outputs == b.n_outputs
        for name in ("strain", "stress", "Z", "a_c"):
            x, y = np.asarray(a.series(name)), np.asarray(b.series(name))
            scale = np.max(np.abs(x))
            assert np.max(np.abs(x - y)) <= 1e-4 * scale, name
        # the step and time counters start at the end of the preparation only in one shot
        assert a.series("step")[0] > 0 and b.series("step")[0] == 0


def test_work_precision_prints_its_points_as_a_table(tmp_path, capsys, monkeypatch):
    """The printing only (the measurement is tested in test_compare_work_precision.py)."""
    from granfab.compare import work_precision as wp_module

    measured = wp_module.WorkPrecision(
        points=[{"method": "rk4", "steps": 4, "seconds": 0.0123, "n_rhs": 400, "n_rejected": 0,
                 "error": 3.2e-6, "stiff": False},
                {"method": "adaptive", "rtol": 1e-6, "seconds": 0.5, "n_rhs": 90,
                 "n_rejected": 2, "error": 2e-7, "stiff": False}],
        omissions=[{"method": "heun", "steps": 1, "reason": "step 3: blew up"}],
        reference={"method": "reference at rtol 1e-10"})
    monkeypatch.setattr(wp_module, "work_precision", lambda *a, **k: measured)
    monkeypatch.setattr(wp_module, "plot_work_precision", lambda *a, **k: None)
    path = ROOT / "models" / "paths" / "benchmark_drained_eta045.toml"
    assert main(["chart", "work-precision", str(CARD), str(path), "-o",
                 str(tmp_path / "wp.png")]) == 0
    out = capsys.readouterr().out.splitlines()
    assert out[0].split() == ["method", "steps", "rtol", "seconds", "n_rhs", "n_rejected",
                              "error", "stiff"]
    assert out[2].split() == ["rk4", "4", "-", "0.0123", "400", "0", "3.2e-06", "no"]
    assert out[3].split()[:3] == ["adaptive", "-", "1e-06"]
    assert "omitted: heun: step 3: blew up" in out
    assert "cheapest within 0.0001: method=rk4, steps=4, seconds=0.0123" in out[-2]
    assert not any("{" in ln for ln in out)
