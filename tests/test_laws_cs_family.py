"""``loss_gain_cs`` on the reference family: what is measured from the runs is physical, the
command-line calibration writes a card that loads, and the family card drives a run of the
family along its own control from its own state.

The family's run files live in ``dem/reference/family`` (``dem/reference/make_family.py``).
"""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from granfab_models.cs_calibration import measured_material
from granfab_models.cs_runs import read_run

ROOT = Path(__file__).resolve().parents[1]
FAMILY = ROOT / "dem" / "reference" / "family"
CARD = ROOT / "models" / "cards" / "disks_family.toml"
STIFF_CARD = ROOT / "tests" / "data" / "stiff_cs_card.toml"
CRITICAL = sorted(FAMILY.glob("critical_mu*_k1e4_s1.h5"))
pytestmark = pytest.mark.skipif(len(CRITICAL) < 4, reason="the reference family is not made")


def test_critical_state_follows_friction():
    """Rothenburg & Kruyt (2004): the critical coordination falls with friction, the critical
    stress ratio and fabric anisotropy grow (up to a plateau past mu = 0.5, Estrada et al.
    2008); and the moduli grow with Z."""
    runs = [read_run(f) for f in CRITICAL] + [read_run(FAMILY / f"{d}_mu0.5_k1e4_s1.h5")
                                              for d in ("dense", "loose")]
    tables, scalars, _ = measured_material(runs)
    assert tables["mu"] == sorted(tables["mu"]) and len(tables["mu"]) == 4
    assert np.all(np.diff(tables["Z_cs"]) < 0)
    assert np.all(np.diff(tables["M"][:3]) > 0)
    assert abs(tables["M"][3] - tables["M"][2]) < 0.03
    assert np.all(np.diff(tables["a_cs"][:3]) > 0)
    assert abs(tables["a_cs"][3] - tables["a_cs"][2]) < 0.03
    assert 0.2 < tables["M"][0] < tables["M"][-1] < 0.6
    assert scalars["gG"] > 0 and scalars["gK"] > 0
    # the critical solid fraction falls with friction, and lies below a dense packing's
    assert np.all(np.diff(tables["phi_cs"]) < 0) and max(tables["phi_cs"]) < 0.845


def test_critical_state_over_friction_and_stiffness():
    """With critical runs at three stiffness numbers the tables span (mu, kappa): softer disks
    keep more contacts at the critical state (Z_cs falls with kappa at every friction), the
    stress ratio is pooled over kappa, and the critical solid fraction brought to p/k_n -> 0
    by the elastic compression (c_phi) is a function of friction first: it moves over kappa
    by less than half its range over friction. (The runs still dilate slowly at 5e-2, so the
    late solid fraction of one run carries a few 1e-3 of how far it got.)"""
    crit = sorted(FAMILY.glob("critical_mu*_k1e*_s1.h5"))
    if len(crit) < 12:
        pytest.skip("the critical runs at kappa = 1e3 and 1e5 are not made")
    runs = [read_run(f) for f in crit] + [read_run(FAMILY / f"{d}_mu0.5_k1e4_s1.h5")
                                          for d in ("dense", "loose")]
    tables, scalars, warnings = measured_material(runs)
    assert tables["over"] == ["mu", "kappa"] and tables["log"] == ["kappa"] and not warnings
    rows = {(m, k): i for i, (m, k) in enumerate(zip(tables["mu"], tables["kappa"]))}
    for mu in (0.1, 0.3, 0.5, 0.8):
        z = [tables["Z_cs"][rows[(mu, k)]] for k in (1e3, 1e4, 1e5)]
        assert z[0] > z[1] > z[2], (mu, z)
        assert len({tables["M"][rows[(mu, k)]] for k in (1e3, 1e4, 1e5)}) == 1
        phi = [tables["phi_cs"][rows[(mu, k)]] for k in (1e3, 1e4, 1e5)]
        assert max(phi) - min(phi) < 0.5 * (max(tables["phi_cs"]) - min(tables["phi_cs"]))


def test_run_file_measurements():
    run = read_run(FAMILY / "dense_mu0.5_k1e4_s1.h5")
    m = run.measured
    # the secant moduli over the first 3e-6 are near the homogeneous-strain (Voigt) values
    # K_HS / k_n = Z phi (lbar / R)^2 <R>^2 / (8 pi <R^2>) ~ 0.5 for this packing
    assert 0.35 < m["K0"] < 0.6 and 0.2 < m["G0"] < m["K0"]
    assert 0.7 < m["omega_n"] < 1.0
    # in the elastic range the normal forces carry the homogeneous-strain share of the
    # deviator, G_n / (G_n + G_t) = k_n / (k_n + k_t) = 2/3 for k_t = k_n / 2
    assert m["omega_e"] == pytest.approx(2.0 / 3.0, abs=0.05)
    assert 0.1 < m["P0"] < 1.0  # P(0) of the normal-force PDF at output 0
    assert m["s_f"] > 0.1 and m["rho_g"] > 1.0
    assert run.kind == "dense" and run.mu == 0.5 and run.kappa == pytest.approx(1.0e4)


@pytest.mark.slow
def test_cli_calibrates_a_family_card(tmp_path):
    runs = [str(f) for f in CRITICAL] + [str(FAMILY / f"{d}_mu{m}_k1e4_s1.h5")
                                         for d in ("dense", "loose") for m in (0.3, 0.5)]
    out = tmp_path / "card.toml"
    proc = subprocess.run([sys.executable, "-m", "granfab.cli.main", "calibrate", *runs,
                           "--law", "loss_gain_cs", "-o", str(out), "--json"],
                          capture_output=True, text=True, timeout=900)
    assert proc.returncode == 0, proc.stderr
    summary = json.loads(proc.stdout.strip().splitlines()[-1])
    assert len(summary["quality"]) == 4  # the drained runs; the critical ones set the tables
    from granfab.config import load_card

    card = load_card(out)
    assert card.tables["over"] == "mu" and len(card.tables["mu"]) == 4
    # a friction outside the card's tables is bad input
    bad = card.with_scene({"mu": 1.2}, dict(card.initial))
    from granfab.errors import InputError

    with pytest.raises(InputError, match="outside the range"):
        bad.build()


@pytest.mark.slow
@pytest.mark.skipif(not CARD.exists(), reason="models/cards/disks_family.toml not made")
def test_family_card_drives_a_run_along_its_own_control(tmp_path):
    run = FAMILY / "dense_mu0.3_k1e3_s2.h5"
    out = tmp_path / "drive.h5"
    proc = subprocess.run([sys.executable, "-m", "granfab.cli.main", "drive", str(CARD),
                           str(run), "-o", str(out), "--json"], capture_output=True, text=True,
                          timeout=1200)
    assert proc.returncode == 0, proc.stderr
    from granfab.io import read_drive

    d = read_drive(out)
    s = d.series
    r = read_run(run)
    # the drive starts from the run's own state and friction, not the card's [initial]
    assert s["Z"][0] == pytest.approx(r.initial["Z"])
    assert s["stress"][0, 0] == pytest.approx(r.initial["stress"][0])
    # the run's own control: axial strain to 1e-2 with the lateral stress held
    assert s["strain"][-1, 0] == pytest.approx(1e-2, rel=1e-3)
    assert np.max(np.abs(s["stress"][:, 1] / s["stress"][0, 1] - 1.0)) < 0.05
    # and it is a prediction, strain-driven: the stress ratio rises to the DEM's (0.38 here;
    # the law's own error at 1e-2 on this dense, soft scene is about 0.07, docs/validation.md)
    eta = 0.5 * (s["stress"][:, 0] - s["stress"][:, 1]) / (0.5 * (s["stress"][:, 0]
                                                                  + s["stress"][:, 1]))
    dem_eta = float(r.series["q"][-1] / r.series["p"][-1])
    assert eta[0] < 0.05 and abs(eta[-1] - dem_eta) < 0.1


@pytest.mark.slow
@pytest.mark.skipif(not CARD.exists(), reason="models/cards/disks_family.toml not made")
def test_the_default_integrator_follows_a_stiff_run_that_one_rk4_step_a_row_cannot():
    """With a card whose Z relaxation runs (1e5 / 1e4) ** a_beta ~ 15 times faster at
    kappa = 1e5 than at 1e4 (tests/data/stiff_cs_card.toml, an earlier family calibration),
    one RK4 step a row of the run is beyond its stability limit near the peak and ends in an
    invalid state, while the law's default (error-controlled) integrator reaches 1e-2 with Z
    staying near Z_cs instead of plunging below it."""
    from granfab.driver import drive
    from granfab.driver.card import for_run, load_card
    from granfab.driver.paths import resolve_path
    from granfab.laws import get_law

    assert get_law("loss_gain_cs").default_integrator == "adaptive"
    run = FAMILY / "dense_mu0.5_k1e5_s1.h5"
    card = for_run(load_card(STIFF_CARD), run, extrapolate=True)
    path = resolve_path(str(run), control="run")
    coarse = drive(card, path, "rk4", check=False)
    assert not coarse.success
    res = drive(card, path, check=False)
    assert res.integrator.name == "adaptive" and res.integrator.rtol == 1e-4
    assert res.success, res.message
    ea = res.y[:, 0] - res.y[0, 0]
    assert ea[-1] == pytest.approx(1e-2, rel=1e-3)
    Z = res.law.derived(res.params, res.y)["Z"]
    z_cs = card.law.unpack_parameters(card.params)["Z_cs"]  # the card's, at the run's scene
    assert abs(Z[-1] - z_cs) < 0.1
    assert Z.min() > z_cs - 0.1
