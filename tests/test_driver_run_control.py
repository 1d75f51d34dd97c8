"""``granfab drive CARD RUN.h5 --control run|measured`` and ``granfab compare`` saying when and
why a drive stopped early."""

import json

import numpy as np
import pytest
from granfab_dem.atomic import atomic_write_text
from granfab_dem.runfile import RunWriter

from granfab.cli.main import main
from granfab.io import read_drive

K, G = 1.0e6, 4.0e5
CARD = f"""
law = "frozen"
[parameters]
K = {K}
G = {G}
[initial]
stress = [1.2e5, 1.0e5, 0.0]
"""


@pytest.fixture
def run(tmp_path):
    """A 'measured' drained path: sigma_yy wanders about its servo target, eps_xx grows."""
    n = 12
    exx = np.linspace(0.0, 1e-3, n)
    syy = 1e5 + 2e3 * np.sin(np.linspace(0, 3, n))
    eyy = ((syy - syy[0]) - (K - G) * exx) / (K + G)
    sxx = 1.2e5 + (K + G) * exx + (K - G) * eyy
    strain = np.stack([exx, eyy, np.zeros(n)], axis=1)
    stress = np.stack([sxx, syy, np.zeros(n)], axis=1)
    file = tmp_path / "run.h5"
    with RunWriter(file, scene_text="# synthetic", seed=1) as w:
        for k in range(n):
            w.append({"strain": strain[k], "stress": stress[k], "time": float(k),
                      "Z": 4.0 - 100.0 * exx[k], "a_c": 50.0 * exx[k]})
    atomic_write_text(tmp_path / "card.toml", CARD)
    return file, strain, stress


def _drive(tmp_path, file, *extra):
    out = tmp_path / f"d{len(extra)}{'_'.join(extra)}.h5"
    rc = main(["drive", str(tmp_path / "card.toml"), str(file), "-o", str(out), *extra])
    return rc, out


def test_run_control_holds_the_lateral_stress_and_measured_imposes_it(run, tmp_path):
    file, strain, stress = run
    rc, out = _drive(tmp_path, file)  # default: the run's own control
    assert rc == 0
    d = read_drive(out)
    np.testing.assert_allclose(d.series["stress"][:, 1], stress[0, 1], rtol=1e-12)
    np.testing.assert_allclose(d.series["strain"][:, 0], strain[:, 0], atol=1e-15)
    assert "run control" in d.attrs["path_name"]
    rc, out = _drive(tmp_path, file, "--control", "measured")
    assert rc == 0
    d = read_drive(out)
    np.testing.assert_allclose(d.series["stress"], stress, rtol=1e-12, atol=1e-9)
    assert np.ptp(d.series["stress"][:, 1]) > 1e3  # the measured wander, imposed


def test_control_on_a_path_file_is_bad_input(run, tmp_path, capsys):
    atomic_write_text(tmp_path / "p.toml", '[[segment]]\nxx = { strain_increment = 1e-3 }\n'
                      'yy = "hold"\nxy = "fix"\nsteps = 2\n')
    rc = main(["drive", str(tmp_path / "card.toml"), str(tmp_path / "p.toml"), "-o",
               str(tmp_path / "x.h5"), "--control", "measured"])
    assert rc == 2 and "--control" in capsys.readouterr().err
    assert not (tmp_path / "x.h5").exists()


def test_compare_says_when_a_drive_stopped_early_and_why(run, tmp_path, capsys):
    file, _, _ = run
    rc, full = _drive(tmp_path, file)
    assert rc == 0
    d = read_drive(full)
    # the same drive, marked as stopped at its 6th row (as a failed drive file is written)
    from granfab.driver import drive

    res = drive(str(tmp_path / "card.toml"), file, check=False)
    res.y = res.y[:6]
    res.segment, res.n_steps, res.n_rhs, res.err_est = (a[:6] for a in (
        res.segment, res.n_steps, res.n_rhs, res.err_est))
    res.status = 1
    res.message = "segment 6: the path reached the law's limit (test)"
    stopped = res.write(tmp_path / "stopped.h5", path_text=d.attrs["path"])
    fig = tmp_path / "cmp.png"
    rc = main(["compare", str(file), str(full), str(stopped), "-o", str(fig), "--json"])
    assert rc == 0 and fig.stat().st_size > 0
    summary = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    marks = {k: v.get("stopped") for k, v in summary["metrics"].items()}
    assert marks["frozen (stopped)"]["message"].endswith("law's limit (test)")
    assert marks["frozen (stopped)"]["axial_strain"] == pytest.approx(d.series["strain"][5, 0])
    assert marks[f"frozen ({full.stem})"] is None


def test_the_figure_notes_where_and_why():
    from granfab.compare.plots import stopped_notes

    series = {"strain": np.array([[0.0, 0, 0], [2e-4, 0, 0]]),
              "stress": np.array([[1e5, 1e5, 0], [1.1e5, 1e5, 0]])}
    (line,) = stopped_notes({"m": series}, {"m": "law's limit eta < 0.69"})
    assert line == "x m: stopped at axial_strain = 0.0002: law's limit eta < 0.69"
