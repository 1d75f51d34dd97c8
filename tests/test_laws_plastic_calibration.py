"""Calibration of the plastic law recovers beta (with P0, chi_g) from data the law generated.

The synthetic "DEM run" follows a stress path that saturates (q = q_max tanh(2 G0 eps_q /
q_max), lateral stress held), so the plastic shear strain grows from zero to nearly all of the
shear strain: the window contains both regimes, as a dense biaxial test does.
"""

import numpy as np
import pytest
from _synthetic_runs import write_synthetic_run
from granfab_dem.loadpath import from_series

from granfab.compare.calibrate import calibrate
from granfab.driver import drive
from granfab.errors import InputError
from granfab.laws import get_law

TRUE = {"P0": 0.6, "omega_n": 0.88, "rho_g": 3.0, "a_g": 0.0, "theta_g": 0.0, "chi_g": 1.7,
        "phi": 0.84, "lbar": 1.5, "R_mean": 0.75, "R2_mean": 0.5833, "K": 4.0e7, "G": 1.0e8,
        "beta": 2000.0, "Z_cs": 3.0, "G0": 1.0e8}
INITIAL = {"stress": [1.0e5, 1.0e5, 0.0], "Z": 4.0, "a_c": 0.0, "theta_c": 0.0}


def _path():
    e = np.concatenate([[0.0], np.geomspace(1e-6, 1e-4, 9), np.linspace(2e-4, 1.5e-3, 14)])
    strain = np.stack([e, -0.3 * e, np.zeros_like(e)], axis=1)
    eq = 0.5 * (strain[:, 0] - strain[:, 1])
    q_max = 0.667e5
    q = q_max * np.tanh(2.0 * TRUE["G0"] * eq / q_max)
    stress = np.stack([1.0e5 + 2.0 * q, np.full_like(q, 1.0e5), np.zeros_like(q)], axis=1)
    return strain, stress


@pytest.fixture(scope="module")
def synthetic_run(tmp_path_factory):
    law = get_law("loss_gain_plastic_2nd", pdf="linear", closure="omega_n", stiffness="direct")
    strain, stress = _path()
    res = drive(law, from_series(strain, stress, "measured"), params=TRUE, initial=INITIAL,
                record="all")
    assert res.success, res.message
    s = res.series()
    rows = np.searchsorted(s["strain"][:, 0], strain[:, 0] - 1e-15)
    path = tmp_path_factory.mktemp("cal_plastic") / "synthetic.h5"
    write_synthetic_run(path, s, rows, TRUE, np.full(10, 0.75),
                        scene_text="# synthetic, no friction given")
    return path, s


def test_calibration_recovers_beta_p0_and_chi_g(synthetic_run):
    path, s = synthetic_run
    dZ = s["Z"][-1] - s["Z"][0]
    assert dZ < -0.5  # the plastic term did most of it: a fit that ignores it cannot match
    cal = calibrate(path, law="loss_gain_plastic_2nd", z_cs=TRUE["Z_cs"], window=1.5e-3,
                    skip=0.0)
    assert cal.parameters["G0"] == pytest.approx(TRUE["G0"], rel=1e-3)
    assert cal.parameters["Z_cs"] == TRUE["Z_cs"]
    assert cal.parameters["beta"] == pytest.approx(TRUE["beta"], rel=3e-2)
    assert cal.parameters["P0"] == pytest.approx(TRUE["P0"], rel=3e-2)
    assert cal.parameters["chi_g"] == pytest.approx(TRUE["chi_g"], rel=5e-2)
    assert cal.diagnostics["dZ_model"] == pytest.approx(cal.diagnostics["dZ_dem"], rel=1e-2)


def test_z_cs_is_required_without_a_known_friction(synthetic_run):
    path, _ = synthetic_run
    with pytest.raises(InputError, match="z_cs"):
        calibrate(path, law="loss_gain_plastic_2nd", window=1.5e-3, fit=False)
    with pytest.raises(InputError, match="plastic"):
        calibrate(path, law="loss_gain_2nd", plastic_options={"plastic_form": "linear"})


def test_a_held_parameter_stays_and_the_others_are_still_recovered(synthetic_run):
    path, _ = synthetic_run
    cal = calibrate(path, law="loss_gain_plastic_2nd", z_cs=TRUE["Z_cs"], window=1.5e-3,
                    skip=0.0, hold={"chi_g": TRUE["chi_g"]})
    assert cal.parameters["chi_g"] == TRUE["chi_g"]
    assert cal.parameters["beta"] == pytest.approx(TRUE["beta"], rel=3e-2)
    with pytest.raises(InputError, match="hold.omega_n"):
        calibrate(path, law="loss_gain_plastic_2nd", z_cs=3.0, hold={"omega_n": 0.5})


def test_the_command_fits_the_plastic_law_on_its_own_window_with_z_cs(synthetic_run, tmp_path,
                                                                       capsys):
    import json

    from granfab.cli.main import main

    path, _ = synthetic_run
    card = tmp_path / "p.toml"
    argv = ["calibrate", str(path), "--law", "loss_gain_plastic_2nd", "--z-cs", "3.0", "-o",
            str(card), "--json"]
    assert main(argv) == 0
    summary = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    assert summary["window"] == 1e-3  # the plastic law's default, not the 2e-4 of the others
    assert summary["Z_cs"] == 3.0 and summary["beta"] > 0.0
    assert "Z_cs = 3.0" in card.read_text()
