"""Calibration recovers the parameters of a law from data that law generated, and tells the truth.

A synthetic "DEM run" is made by driving ``loss_gain_2nd`` with known P0 and chi_g along a
drained biaxial path and writing the states as a ``granfab.run/1`` file with the measured series
the calibration reads. Calibrating on it must give back P0, chi_g and omega_n; a fit that cannot
work (a parameter at its bound, a fit stopped early, a large miss) must say so, and a run that
is not a complete biaxial test must be refused.
"""

import json
from pathlib import Path

import numpy as np
import pytest
from _synthetic_runs import write_synthetic_run

import granfab.driver
from granfab.cli.main import main
from granfab.compare.calibrate import LAWS, PENALTY, calibrate, calibration_laws
from granfab.config import load_card
from granfab.driver import drive
from granfab.driver.paths import drained_biaxial
from granfab.errors import InputError, UnstableError
from granfab.laws import get_law
from granfab.laws.registry import registered_names

TRUE = {"P0": 0.6, "omega_n": 0.88, "rho_g": 3.0, "a_g": 0.0, "theta_g": 0.0, "chi_g": 1.7,
        "phi": 0.84, "lbar": 1.5, "R_mean": 0.75, "R2_mean": 0.5833, "K": 4.0e7, "G": 3.0e7}
INITIAL = {"stress": [1.0e5, 1.0e5, 0.0], "Z": 4.0, "a_c": 0.0, "theta_c": 0.0}
CARDS = Path(__file__).resolve().parents[1] / "models" / "cards"
FAMILY_CARD = CARDS / "disks_family.toml"
OTHER_LAW_CARD = CARDS / "dem_like_2nd.toml"
RADII = np.where(np.arange(10) % 2 == 0, np.sqrt(2 * 0.5833 - 0.75**2), 0.75)


def _series(truth=TRUE, initial=INITIAL):
    law = get_law("loss_gain_2nd", pdf="linear", closure="omega_n", stiffness="direct")
    res = drive(law, drained_biaxial(axial_strain=4e-4, steps=40), params=truth,
                initial=initial)
    return res.series()


def _run(folder, name, series=None, **kw):
    s = _series() if series is None else series
    return write_synthetic_run(folder / name, s, range(len(s["Z"])), TRUE, RADII, **kw)


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    folder = tmp_path_factory.mktemp("cal")
    loose = _series(initial={**INITIAL, "Z": 3.6})
    return {
        "dense": _run(folder, "synthetic.h5"),
        "loose": _run(folder, "loose.h5", loose),
        "isotropic": _run(folder, "isotropic.h5",
                          scene_text='[loading]\ntype = "isotropic"\n'),
        "interrupted": _run(folder, "interrupted.h5", status="interrupted"),
    }


def test_calibration_recovers_the_generating_parameters(runs, tmp_path):
    cal = calibrate(runs["dense"], window=3e-4, skip=0.0)
    assert cal.parameters["P0"] == pytest.approx(TRUE["P0"], rel=2e-2)
    assert cal.parameters["chi_g"] == pytest.approx(TRUE["chi_g"], rel=5e-2)
    assert cal.parameters["omega_n"] == pytest.approx(TRUE["omega_n"])
    assert cal.parameters["a_g"] == pytest.approx(0.0, abs=1e-12)
    assert cal.diagnostics["dZ_model"] == pytest.approx(cal.diagnostics["dZ_dem"], rel=1e-2)
    card = load_card(cal.write(tmp_path / "card.toml"))
    assert card.law == "loss_gain_2nd" and card.initial["Z"] == pytest.approx(4.0)
    assert "calibrated on synthetic.h5" in (tmp_path / "card.toml").read_text()


def test_fit_quality_is_reported_per_quantity(runs):
    cal = calibrate(runs["dense"], window=3e-4, skip=0.0)
    q = cal.diagnostics["quality"]
    assert set(q) == {"Z", "a_c"}
    assert q["Z"]["dem_change"] == pytest.approx(cal.diagnostics["dZ_dem"])
    assert q["a_c"]["model_change"] == pytest.approx(cal.diagnostics["da_c_model"])
    for m in q.values():  # the law fits its own data: small errors, every one of them
        assert abs(m["end_relative_error"]) < 0.02
        assert m["rms_relative_error"] < 0.02
        assert m["end_error"] == pytest.approx(m["model_change"] - m["dem_change"])
    assert cal.warnings == () and cal.diagnostics["warnings"] == []


def test_a_parameter_at_its_bound_is_warned_about(runs):
    # P0 held at five times the truth: the gains cannot make up for that many losses, so the
    # fit drives chi_g onto the upper end of its range
    cal = calibrate(runs["dense"], window=3e-4, skip=0.0, hold={"P0": 3.0})
    assert cal.parameters["chi_g"] == pytest.approx(100.0, rel=1e-6)
    assert any("chi_g = 100 is at its upper bound 100" in w for w in cal.warnings)
    fitted = calibrate(runs["dense"], window=3e-4, skip=0.0, hold={"chi_g": TRUE["chi_g"]})
    assert not any("bound" in w for w in fitted.warnings)


def test_a_fit_stopped_before_converging_is_warned_about(runs):
    cal = calibrate(runs["dense"], window=3e-4, skip=0.0, max_evaluations=2)
    assert cal.diagnostics["fit_status"] == 0
    assert any("did not converge" in w for w in cal.warnings)


def test_a_window_end_miss_above_20_percent_is_warned_about(runs):
    cal = calibrate(runs["dense"], window=3e-4, skip=0.0, hold={"P0": 3.0, "chi_g": 1.7})
    rel = cal.diagnostics["quality"]["Z"]["end_relative_error"]
    assert abs(rel) > 0.2
    assert any("change of Z" in w and f"{rel:+.0%}" in w for w in cal.warnings)


def test_a_failing_trial_is_a_penalty_not_an_abort(runs, monkeypatch):
    real = granfab.driver.drive
    tried = []

    def fragile(law, path, **kw):
        tried.append(kw["params"]["chi_g"])
        if kw["params"]["chi_g"] > 1.2:
            raise UnstableError("test: this trial cannot be followed", step=3, method="rk4")
        return real(law, path, **kw)

    monkeypatch.setattr(granfab.driver, "drive", fragile)
    cal = calibrate(runs["dense"], window=3e-4, skip=0.0)
    assert max(tried) > 1.2  # the fit did try a failing set ...
    assert cal.diagnostics["failed_trials"] >= 1  # ... scored it as a penalty ...
    assert cal.parameters["chi_g"] <= 1.2  # ... and ended where the driver works
    assert PENALTY > 10 * cal.diagnostics["fit_cost"]


def test_runs_that_are_not_complete_biaxial_tests_are_refused(runs):
    with pytest.raises(InputError, match=r"loading\.type = 'isotropic'.*biaxial"):
        calibrate(runs["isotropic"])
    with pytest.raises(InputError, match=r"status = 'interrupted'.*did not complete"):
        calibrate(runs["interrupted"])


def test_several_runs_are_fitted_jointly(runs, tmp_path):
    cal = calibrate([runs["dense"], runs["loose"]], window=3e-4, skip=0.0)
    assert cal.parameters["P0"] == pytest.approx(TRUE["P0"], rel=2e-2)
    assert cal.parameters["chi_g"] == pytest.approx(TRUE["chi_g"], rel=5e-2)
    per_run = cal.diagnostics["runs"]
    assert [r["run"] for r in per_run] == [str(runs["dense"]), str(runs["loose"])]
    assert per_run[0]["dZ_dem"] != pytest.approx(per_run[1]["dZ_dem"], rel=1e-3)
    for r in per_run:  # each run followed from its own initial state
        assert r["quality"]["Z"]["end_relative_error"] == pytest.approx(0.0, abs=0.02)
    assert cal.initial["Z"] == pytest.approx(4.0)
    text = cal.write(tmp_path / "joint.toml").read_text()
    assert "jointly on synthetic.h5, loose.h5" in text


def test_bad_window_and_law_are_input_errors(runs):
    with pytest.raises(InputError, match="window"):
        calibrate(runs["dense"], window=-1.0)
    with pytest.raises(InputError, match="frozen"):
        calibrate(runs["dense"], law="frozen")
    with pytest.raises(InputError, match="z_cs.*plastic"):
        calibrate(runs["dense"], z_cs=2.7)


def test_the_command_reports_quality_and_warnings(runs, tmp_path, capsys):
    card = tmp_path / "c.toml"
    args = ["calibrate", str(runs["dense"]), "-o", str(card), "--window", "3e-4"]
    assert main([*args, "--json"]) == 0
    out, err = capsys.readouterr()
    summary = json.loads(out.strip().splitlines()[-1])
    assert summary["window"] == 3e-4 and set(summary["quality"]) == {"Z", "a_c"}
    assert summary["warnings"] == [] and err == ""
    assert main(args) == 0
    out, _ = capsys.readouterr()
    lines = out.splitlines()
    assert lines[-1].startswith(f"wrote {card}: P0 = ")
    assert lines[1].split() == ["quantity", "DEM", "change", "model", "change", "end", "error",
                                "rms", "error", "rms", "/", "max", "DEM", "change"]
    assert lines[2].split()[0] == "Z" and lines[3].split()[0] == "a_c"
    assert main([*args[:2], str(runs["loose"]), *args[2:]]) == 0
    out, _ = capsys.readouterr()
    assert "fit on synthetic.h5" in out and "fit on loose.h5" in out


def test_the_command_refuses_what_it_cannot_calibrate(runs, tmp_path, capsys):
    card = tmp_path / "c.toml"
    for run, law, extra, needle in (
        (runs["isotropic"], "loss_gain_2nd", [], "loading.type = 'isotropic'"),
        (runs["interrupted"], "loss_gain_2nd", [], "status = 'interrupted'"),
        (runs["dense"], "frozen", [], "--law = 'frozen'"),
        (runs["dense"], "loss_gain_2nd", ["--z-cs", "2.7"], "z_cs = 2.7"),
        (runs["dense"], "loss_gain_2nd", ["--start", str(FAMILY_CARD)], "--start = "),
        (runs["dense"], "loss_gain_cs", ["--start", str(OTHER_LAW_CARD)],
         "the starting card is of another law"),
        (runs["dense"], "loss_gain_cs", ["--start", str(tmp_path / "missing.toml")],
         "missing.toml"),
    ):
        assert main(["calibrate", str(run), "--law", law, *extra, "-o", str(card)]) == 2
        err = capsys.readouterr().err
        assert needle in err and len(err.strip().splitlines()) == 1
        assert not card.exists()


def test_law_choices_and_help_come_from_the_registry(capsys):
    # the built-in plugins are installed: the four of LAWS, then the one with its own hook
    assert calibration_laws() == [n for n in LAWS if n in registered_names()] + ["loss_gain_cs"]
    with pytest.raises(SystemExit) as exc:
        main(["calibrate", "--help"])
    assert exc.value.code == 0
    out = capsys.readouterr().out
    for name in calibration_laws():
        assert f"  {name} " in out
    assert "--z-cs VALUE" in out
