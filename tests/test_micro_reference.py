"""The bundled reference runs (dem/reference/*.h5, N = 4000): layout, identities, physics.

They are the data later calibration starts from, so the checks are the ones a user relies on:
the run-file identities, losses around the lateral and gains around the axial direction below
eps_a = 1e-3 in the dense run, the stress-force-fabric relation (identity 2 of docs/theory.md)
against the Love-Weber stress, and the e-part's affine convection Delta(Z a_c)^e ~ -2 Z Delta eps_q.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from granfab_dem.recorder import HIST_NAMES, SERIES_NAMES
from granfab_dem.runreader import open_run

REF = Path(__file__).resolve().parents[1] / "dem" / "reference"
RUNS = ["biaxial_dense", "biaxial_loose"]


def _series(name):
    with open_run(REF / f"{name}.h5", require_complete=True) as r:
        s = {k: r.series(k) for k in r.series_names}
        h = {k: r.hist(k) for k in r.hist_names}
        snaps = r.snapshot_indices
    return s, h, snaps


@pytest.mark.parametrize("name", RUNS)
def test_reference_layout_and_identities(name):
    s, h, snaps = _series(name)
    assert set(SERIES_NAMES) <= set(s) and set(HIST_NAMES) <= set(h)
    assert s["strain"][-1, 0] == pytest.approx(1e-2, rel=1e-2)
    assert np.sum(s["strain"][:, 0] < 1e-3) >= 100  # dense below 1e-3
    assert len(snaps) >= 2
    phi = (s["Z"][:, None] / 2.0) * s["fabric"]
    nc = s["n_contacts"]
    for sfx in ("", "_path"):
        parts = sum(s[f"fabric_{m}{sfx}"] for m in ("e", "p", "d_gain", "d_loss"))
        assert np.max(np.abs(parts - (phi - phi[0]))) < 1e-11
        assert np.array_equal(nc - nc[0], s["n_gained" + sfx] - s["n_lost" + sfx])
    for k in s:
        if s[k].dtype.kind == "f":
            assert np.all(np.isfinite(s[k])), k


@pytest.mark.parametrize("name", RUNS)
def test_reference_sff_relation(name):
    s, _, _ = _series(name)
    m = s["strain"][:, 0] > 1e-4
    eta = s["q"][m] / s["p"][m]
    sff = (s["a_c"] + s["a_n"] + s["a_t"])[m] / (2.0 + (s["a_c"] * s["a_n"])[m])
    assert np.max(np.abs(sff - eta)) < 0.01 + 0.05 * float(eta.max())


def test_dense_reference_loses_laterally_and_gains_axially():
    s, h, _ = _series("biaxial_dense")
    edges = h["theta_edges"]
    c = np.cos(2 * 0.5 * (edges[:-1] + edges[1:]))
    k = int(np.argmin(np.abs(s["strain"][:, 0] - 1e-3)))
    lost = h["lost_dir_net"][k]  # net since output 0
    gained = h["gained_dir_net"][k]
    assert lost.sum() > 100 and gained.sum() > 20
    # <cos 2 theta> is -1 for losses all along y, +1 for gains all along x, 0 if isotropic
    assert lost @ c / lost.sum() < -0.25
    assert gained @ c / gained.sum() > 0.2
    lateral = np.abs(0.5 * (edges[:-1] + edges[1:]) - np.pi / 2) < np.pi / 4
    assert lost[lateral].sum() / lost.sum() > 0.6
    # mirror symmetry of the loss rose within Poisson noise
    a, b = lost, lost[::-1]
    chi2 = np.sum((a - b) ** 2 / np.maximum(a + b, 1.0)) / 2.0
    dof = len(a) // 2
    assert chi2 < dof + 5.0 * np.sqrt(2.0 * dof)


def test_dense_reference_e_part_is_affine_convection():
    """Delta (Z a_c)^e along x ~ -2 Z Delta eps_q (docs/theory.md), delta dominating.

    Net bookkeeping moves a contact to p once it has slid in any interval, so by 1e-3 most
    persisting contacts are p; per interval (path) e keeps the affine value. Both are checked
    where they apply.
    """
    s, _, _ = _series("biaxial_dense")
    e = s["strain"]
    for strain, sfx in ((2e-4, ""), (1e-3, "_path")):
        k = int(np.argmin(np.abs(e[:, 0] - strain)))
        eps_q = 0.5 * (e[k, 0] - e[k, 1])
        fe = s["fabric_e" + sfx][k]
        d_zac = 4.0 * (fe[0] - fe[1])
        assert d_zac == pytest.approx(-2.0 * s["Z"][0] * eps_q, rel=0.3)
        fd = s["fabric_d_gain" + sfx][k] + s["fabric_d_loss" + sfx][k]
        assert abs(4.0 * (fd[0] - fd[1])) > 20.0 * abs(d_zac)
