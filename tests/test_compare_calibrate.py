"""Calibration recovers the parameters of a law from data that law generated.

A synthetic "DEM run" is made by driving ``loss_gain_2nd`` with known P0 and chi_g along a
drained biaxial path and writing the states as a ``granfab.run/1`` file with the measured series
the calibration reads. Calibrating on it must give back P0, chi_g and omega_n.
"""

import numpy as np
import pytest
from granfab_dem.runfile import RunWriter

from granfab.compare.calibrate import calibrate
from granfab.config import load_card
from granfab.driver import drive
from granfab.driver.paths import drained_biaxial
from granfab.errors import InputError
from granfab.laws import get_law

TRUE = {"P0": 0.6, "omega_n": 0.88, "rho_g": 3.0, "a_g": 0.0, "theta_g": 0.0, "chi_g": 1.7,
        "phi": 0.84, "lbar": 1.5, "R_mean": 0.75, "R2_mean": 0.5833, "K": 4.0e7, "G": 3.0e7}
INITIAL = {"stress": [1.0e5, 1.0e5, 0.0], "Z": 4.0, "a_c": 0.0, "theta_c": 0.0}


@pytest.fixture(scope="module")
def synthetic_run(tmp_path_factory):
    law = get_law("loss_gain_2nd", pdf="linear", closure="omega_n", stiffness="direct")
    res = drive(law, drained_biaxial(axial_strain=4e-4, steps=40), params=TRUE, initial=INITIAL)
    s = res.series()
    path = tmp_path_factory.mktemp("cal") / "synthetic.h5"
    radii = np.full(10, 0.75)
    radii[::2] = np.sqrt(2 * 0.5833 - 0.75**2)  # <R> and <R^2> of the true geometry, roughly
    with RunWriter(path, scene_text="# synthetic", seed=0) as w:
        w.set_hist_edges(theta_edges=np.linspace(0, np.pi, 19))
        for k in range(len(s["Z"])):
            w.append(
                {"strain": s["strain"][k], "stress": s["stress"][k], "Z": s["Z"][k],
                 "a_c": s["a_c"][k], "theta_c": s["theta_c"][k],
                 "omega_n": TRUE["omega_n"], "solid_fraction": TRUE["phi"],
                 "mean_branch": TRUE["lbar"], "gap_rho0": TRUE["rho_g"]},
                {"neighbours_dir": np.full(18, 10.0)},
            )
            if k == 0:
                w.write_snapshot(0, positions=np.zeros((10, 2)), radii=radii,
                                 cell=np.eye(2) * 10)
    return path


def test_calibration_recovers_the_generating_parameters(synthetic_run, tmp_path):
    cal = calibrate(synthetic_run, window=3e-4, skip=0.0)
    assert cal.parameters["P0"] == pytest.approx(TRUE["P0"], rel=2e-2)
    assert cal.parameters["chi_g"] == pytest.approx(TRUE["chi_g"], rel=5e-2)
    assert cal.parameters["omega_n"] == pytest.approx(TRUE["omega_n"])
    assert cal.parameters["a_g"] == pytest.approx(0.0, abs=1e-12)
    assert cal.diagnostics["dZ_model"] == pytest.approx(cal.diagnostics["dZ_dem"], rel=1e-2)
    card = load_card(cal.write(tmp_path / "card.toml"))
    assert card.law == "loss_gain_2nd" and card.initial["Z"] == pytest.approx(4.0)


def test_bad_window_and_law_are_input_errors(synthetic_run):
    with pytest.raises(InputError, match="window"):
        calibrate(synthetic_run, window=-1.0)
    with pytest.raises(InputError, match="frozen"):
        calibrate(synthetic_run, law="frozen")
