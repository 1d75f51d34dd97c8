"""Compute-then-read analysis objects agree with the recorder's series on run-file snapshots."""

from __future__ import annotations

import numpy as np
import pytest
from _micro_synthetic import write_synthetic_run
from granfab_dem import analysis
from granfab_dem.errors import InputError
from granfab_dem.runreader import open_run


@pytest.fixture(scope="module")
def run(tmp_path_factory):
    path = write_synthetic_run(tmp_path_factory.mktemp("an") / "a.h5", n=400, steps=5,
                               snapshot_every=4)
    with open_run(path) as r:
        return {k: r.series(k) for k in r.series_names}, r.snapshot(0), r.snapshot(4)


def test_objects_reproduce_recorded_series(run):
    s, snap, _ = run
    coord = analysis.Coordination().compute(snap)
    assert coord.coordination_number == pytest.approx(s["Z"][0])
    assert coord.mechanical_coordination_number == pytest.approx(s["Z_m"][0])
    fab = analysis.Fabric().compute(snap)
    assert np.allclose(fab.tensor, s["fabric"][0])
    assert fab.anisotropy == pytest.approx(s["a_c"][0])
    st = analysis.ContactStress().compute(snap)
    assert np.allclose(st.stress, s["stress"][0], rtol=1e-10)
    assert st.mean_stress == pytest.approx(s["p"][0])
    fa = analysis.ForceAnisotropy().compute(snap)
    assert fa.a_n == pytest.approx(s["a_n"][0]) and fa.a_t == pytest.approx(s["a_t"][0])
    fd = analysis.ForceDistribution().compute(snap)
    assert fd.p0 == pytest.approx(s["force_p0"][0])
    assert fd.interval[0] <= fd.p0 <= fd.interval[1]


def test_contact_changes_between_snapshots(run):
    s, a, b = run
    ch = analysis.ContactChanges(mu=0.5).compute(a, b)
    sp = ch.split
    total = sp.dphi_e + sp.dphi_p + sp.dphi_gain + sp.dphi_loss
    phi = (s["Z"][:, None] / 2.0) * s["fabric"]
    assert np.allclose(total, phi[4] - phi[0], atol=1e-13)
    assert sp.n_gained - sp.n_lost == s["n_contacts"][4] - s["n_contacts"][0]
    assert ch.lost_normals.shape == (sp.n_lost, 2)


def test_reading_before_compute_raises_and_bad_input():
    with pytest.raises(analysis.NotComputedError):
        _ = analysis.Fabric().anisotropy
    with pytest.raises(InputError):
        analysis.Fabric().compute([1, 2, 3])
    from granfab_dem.contactset import empty_contact_set

    with pytest.raises(InputError):  # a bare ContactSet has no area
        analysis.ContactStress().compute(empty_contact_set())


def test_plots_return_axes(run):
    _, snap, _ = run
    ax = analysis.Fabric().compute(snap).plot()
    assert ax.name == "polar"
    ax2 = analysis.ForceDistribution().compute(snap).plot()
    assert ax2.get_yscale() == "log"


def test_threshold_coordination_finds_the_crossing():
    # delta changes Z a_c by 1e-3 per interval along x, p by 1e-4 * k: p out-paces delta from
    # k = 10 on; theta_c = 0 so the parallel change is 4 (dPhi_xx - dPhi_yy)
    K = 30
    k = np.arange(K, dtype=float)
    strain = np.stack([1e-4 * k, -0.5e-4 * k, 0 * k], axis=1)
    d_inc = np.full(K, 1e-3)
    p_inc = 1e-4 * k
    d_inc[0] = p_inc[0] = 0.0
    to_phi = np.array([0.125, -0.125, 0.0])  # 4 (xx - yy) = 1 per unit
    series = {
        "strain": strain, "Z": 4.0 - 0.01 * k, "theta_c": np.zeros(K),
        "fabric_p_path": np.cumsum(p_inc)[:, None] * to_phi,
        "fabric_d_gain_path": np.cumsum(d_inc)[:, None] * to_phi,
        "fabric_d_loss_path": np.zeros((K, 3)),
    }
    Z, e, idx = analysis.threshold_coordination(series, window=1, min_strain=0.0)
    assert idx == 11 and Z == pytest.approx(4.0 - 0.11) and e == pytest.approx(1.1e-3)
    # the projection follows theta_c: along y the same changes count with the opposite sign
    assert analysis.parallel_change(to_phi, np.pi / 2) == pytest.approx(-1.0)
    series["fabric_p_path"] = np.zeros((K, 3))
    assert analysis.threshold_coordination(series, window=1, min_strain=0.0) is None
