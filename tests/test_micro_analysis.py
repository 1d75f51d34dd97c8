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
