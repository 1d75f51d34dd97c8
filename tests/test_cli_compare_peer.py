"""``granfab dem compare-peer``: a run against a peer code's curve (mapping, axis swap, strain
measure), its row-wise and rms differences, the figure, and one-line errors for bad input.

The peer curves are made from the tiny run itself, written the way another code that loads
along y would write them, with a known offset in Z: the command must find exactly that offset
and nothing in q/p, and only when told the right axes and strain measure.
"""

from __future__ import annotations

import json

import numpy as np
import pytest
from _tiny_scene import BIAXIAL_4E3, tiny_scene
from granfab_dem.runfile import open_run

from granfab.cli.main import main

DZ = 0.05


@pytest.fixture(scope="module")
def run(tmp_path_factory):
    folder = tmp_path_factory.mktemp("peer")
    scene = folder / "tiny.toml"
    scene.write_text(tiny_scene(BIAXIAL_4E3, name="peer"))
    out = folder / "run.h5"
    assert main(["dem", "run", str(scene), "-o", str(out), "--no-progress"]) == 0
    return out


def _peer_csv(run, path, measure="engineering", every=2, w=0.5):
    """The run's own curve as a code loading along y writes it: axial = y, every other row,
    at a fraction ``w`` of the way to the next output (w = 0.5: midpoints, so the comparison
    has to interpolate), Z + DZ."""
    with open_run(run) as r:
        eng = r.series("strain_engineering")[:, 0]
        log = r.series("strain")[:, 0]
        s = r.series("stress")
        Z = r.series("Z")
    e = eng if measure == "engineering" else log
    k = np.arange(0, len(e) - 1, every)
    mid = lambda a: (1 - w) * a[k] + w * a[k + 1]  # noqa: E731
    rows = np.column_stack([mid(e), mid(s[:, 1]), mid(s[:, 0]), mid(Z) + DZ])
    np.savetxt(path, rows, delimiter=",", header="ea,sxx,syy,coord", comments="")
    return path


def _json(capsys):
    return json.loads(capsys.readouterr().out.strip().splitlines()[-1])


def test_offset_is_found_row_by_row_with_swapped_axes(run, tmp_path, capsys):
    peer = _peer_csv(run, tmp_path / "peer.csv")
    fig = tmp_path / "fig.png"
    args = ["dem", "compare-peer", str(run), str(peer), "--columns",
            "strain=ea,Z=coord,sigma_xx=sxx,sigma_yy=syy", "--swap-axes", "--split", "1e-3",
            "-o", str(fig), "--json"]
    assert main(args) == 0
    res = _json(capsys)["runs"][0]
    assert fig.stat().st_size > 0
    assert res["rows"] >= 5
    # Z is piecewise linear in strain between outputs only approximately: the offset is exact
    # up to the interpolation error at midpoints, bounded by the Z change of one interval
    d = np.array([row["Z"]["diff"] for row in res["row_diffs"]])
    assert np.all(np.abs(d + DZ) < 0.03)
    assert res["all"]["Z"]["rms"] == pytest.approx(DZ, abs=0.01)
    qp = np.array([row["q_over_p"]["diff"] for row in res["row_diffs"]])
    assert np.all(np.abs(qp) < 0.02)  # q/p from the swapped stresses: the run's own
    assert res["below"]["Z"]["rows"] + res["above"]["Z"]["rows"] == res["rows"]
    # without the swap the peer's lateral stress is taken for the axial one: q/p flips sign
    args_noswap = [a for a in args if a != "--swap-axes"]
    assert main(args_noswap) == 0
    flipped = _json(capsys)["runs"][0]
    assert flipped["all"]["q_over_p"]["rms"] > 0.1


def test_strain_measure_decides_where_rows_are_matched(run, tmp_path, capsys):
    """Peer rows at the run's own output points, in logarithmic strain: read as "log" they
    fall on the outputs (no interpolation: q/p equal to round-off, Z off by exactly DZ); read
    as engineering strains they land between outputs and differ."""
    peer = _peer_csv(run, tmp_path / "log.csv", measure="log", every=1, w=0.0)
    base = ["dem", "compare-peer", str(run), str(peer), "--columns",
            "strain=ea,Z=coord,sigma_xx=sxx,sigma_yy=syy", "--swap-axes", "--json"]
    assert main(base + ["--strain", "log"]) == 0
    as_log = _json(capsys)["runs"][0]
    assert main(base + ["--strain", "engineering"]) == 0
    as_eng = _json(capsys)["runs"][0]
    assert as_log["all"]["q_over_p"]["max_abs"] < 1e-12
    assert as_log["all"]["Z"]["max_abs"] == pytest.approx(DZ, rel=1e-9)
    assert as_eng["all"]["q_over_p"]["max_abs"] > 1e-6
    assert main(base[:-1] + ["--strain", "log"]) == 0  # the table form
    out = capsys.readouterr().out
    assert "max |diff|" in out and "Z" in out


@pytest.mark.parametrize("extra,expect", [
    (["--columns", "Z=nope"], "--columns Z = 'nope': unknown column of the peer curve"),
    (["--columns", "volume=ea"], "--columns = 'volume': unknown quantity"),
    (["--columns", "strain"], "expected QUANTITY=COLUMN pairs"),
    (["--compare", "Z,eps_vol"], "quantity missing from the run or the peer curve"),
])
def test_bad_columns_exit_2_with_one_line(run, tmp_path, capsys, extra, expect):
    peer = _peer_csv(run, tmp_path / "peer.csv")
    assert main(["dem", "compare-peer", str(run), str(peer), "--columns", "strain=ea"]
                + extra) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and expect in err[0] and "Traceback" not in err[0]


def test_unreadable_files_exit_2_and_leave_no_figure(run, tmp_path, capsys):
    text = tmp_path / "notes.csv"
    text.write_text("a,b\n1,x\n")
    holes = tmp_path / "holes.csv"
    holes.write_text("eps_axial,Z\n0,4\n1e-4,nan\n")
    peer = str(_peer_csv(run, tmp_path / "peer.csv"))
    fig = tmp_path / "fig.png"
    for files in ([str(run), str(text)], [str(tmp_path / "missing.h5"), peer],
                  [str(text), peer], [str(run)], [str(run), str(holes)]):
        assert main(["dem", "compare-peer", *files, "-o", str(fig)]) == 2
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and err[0].startswith("granfab: error:")
    assert not fig.exists()
