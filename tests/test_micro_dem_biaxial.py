"""Microstatistics of real (small) dense drained biaxial DEM runs of the bundled engine.

* Below eps_a = 1e-3 losses concentrate around the lateral direction (y, theta = 90 deg) and
  gains around the axial one (x); the histograms are pi-periodic (the recorded ones agree with
  a recount by the opposite normals) and mirror-symmetric within Poisson noise.
* The identities of the split hold on engine data read back from the run file.
* Refining the output interval over the *same* trajectory leaves Delta Z and Delta Phi unchanged
  (only the split between gross loss and gain halves may move).
"""

from __future__ import annotations

import numpy as np
import pytest
from granfab_dem import micro
from granfab_dem.recorder import MicroRecorder
from granfab_dem.runreader import open_run

SCENE = """
name = "micro test dense biaxial"
seed = {seed}
[particles]
n = {n}
[contact]
kappa = 1000.0
mu = 0.5
[prepare]
pressure = 1.0e5
mu = 0.0
[loading]
type = "drained_biaxial"
axial_strain = 1.0e-3
inertial_number = 1.0e-3
[output]
first = 1.0e-5
per_decade = 20
snapshots = [0]
"""


@pytest.fixture(scope="module")
def dense_run(tmp_path_factory):
    from granfab.cli.main import main

    d = tmp_path_factory.mktemp("dem")
    scene = d / "dense.toml"
    scene.write_text(SCENE.format(seed=3, n=1000))
    out = d / "dense.h5"
    assert main(["dem", "run", str(scene), "-o", str(out), "--no-progress"]) == 0
    return out


def _cos_sin(edges, counts):
    c = 0.5 * (edges[:-1] + edges[1:])
    w = counts / counts.sum()
    return float(np.sum(w * np.cos(2 * c))), float(np.sum(w * np.sin(2 * c)))


def _mirror_chi2(h):
    a, b = h, h[::-1]
    s = a + b
    m = s > 0
    return float(np.sum((a - b)[m] ** 2 / s[m]) / 2.0), int(m.sum() // 2)


def test_losses_lateral_gains_axial_and_symmetric(dense_run):
    with open_run(dense_run) as r:
        edges = r.hist("theta_edges")
        eps = r.series("strain")[:, 0]
        sel = eps <= 1.0e-3 * (1 + 1e-6)
        k = int(np.flatnonzero(sel)[-1])
        lost = r.hist("lost_dir_net")[k]  # net since output 0
        gained = r.hist("gained_dir_net")[k]
        contacts = r.hist("contacts_dir")
        snap = r.snapshot(0)
    # enough events for the direction tests below (gains are a Poisson count of ~10 here: the
    # guard asks for 6, the directional asserts carry the physics)
    assert lost.sum() >= 30 and gained.sum() >= 6
    c_l, s_l = _cos_sin(edges, lost)
    c_g, s_g = _cos_sin(edges, gained)
    # <cos 2 theta> = -1 for all losses along y, +1 for all gains along x; 0 if isotropic
    assert c_l < -0.3, (c_l, lost)
    assert c_g > 0.15, (c_g, gained)
    B = len(edges) - 1
    lateral = np.abs(0.5 * (edges[:-1] + edges[1:]) - np.pi / 2) < np.pi / 4
    assert lost[lateral].sum() / lost.sum() > 0.65
    # coaxial loading makes no sin 2 theta component beyond noise (mirror symmetry)
    assert abs(s_l) < 3.0 / np.sqrt(lost.sum()) and abs(s_g) < 3.0 / np.sqrt(gained.sum())
    chi2, dof = _mirror_chi2(contacts[-1])
    assert chi2 < dof + 5.0 * np.sqrt(2.0 * dof), (chi2, dof)
    # pi-periodic: recounting the contacts of snapshot 0 by the opposite normals (j -> i)
    x, H, pairs = snap["positions"], snap["cell"], snap["contacts"]
    s = (x[pairs[:, 0]] - x[pairs[:, 1]]) @ np.linalg.inv(H).T
    s -= np.round(s)
    d = s @ H.T
    th = micro.fold_angle(d / np.hypot(d[:, 0], d[:, 1])[:, None])
    recount = np.bincount(np.clip((th * B / np.pi).astype(int), 0, B - 1), minlength=B)
    assert np.array_equal(recount, contacts[0])


def test_identities_on_engine_data(dense_run):
    with open_run(dense_run) as r:
        Z, F, nc = r.series("Z"), r.series("fabric"), r.series("n_contacts")
        parts = {k: r.series(k) for k in ("fabric_e", "fabric_p", "fabric_d_gain",
                                          "fabric_d_loss")}
        parts.update({k + "_path": r.series(k + "_path") for k in list(parts)})
        counts = {k: r.series(k) for k in ("n_gained", "n_lost", "n_gained_path", "n_lost_path")}
    assert counts["n_lost"][-1] > 0
    phi = (Z[:, None] / 2.0) * F
    for sfx in ("", "_path"):
        total = sum(parts[f"fabric_{m}{sfx}"] for m in ("e", "p", "d_gain", "d_loss"))
        assert np.max(np.abs(total - (phi - phi[0]))) < 1e-12
        assert np.array_equal(nc - nc[0], counts["n_gained" + sfx] - counts["n_lost" + sfx])
        for k in ("fabric_e", "fabric_p"):
            assert np.max(np.abs(parts[k + sfx][:, 0] + parts[k + sfx][:, 1])) < 1e-13


def test_refining_the_output_interval_keeps_dZ_and_dPhi():
    from granfab_dem import runner
    from granfab_dem.scene import parse_scene

    scene = parse_scene(SCENE.format(seed=5, n=300), source="<micro test>")
    sim, _ = runner.initial_simulation(scene)
    sim.set_friction(scene.contact.mu)
    prog = runner.loading_programs(scene)[0]
    sim.set_program(prog, scene.engine.rate_cap * runner.loading_rate(scene))
    fine = MicroRecorder(sim.n, sim.r, mu=sim.mu, k_t=sim.kt)
    coarse = MicroRecorder(sim.n, sim.r, mu=sim.mu, k_t=sim.kt)
    out_f = out_c = None
    for k in range(41):
        if k:
            sim.advance(300)
        cs, x = sim.contact_set(), sim.positions()
        out_f, _ = fine.record(cs, x, sim.H)
        if k % 4 == 0:
            out_c, _ = coarse.record(cs, x, sim.H)
        sim.mark_output()
    parts = ("fabric_e", "fabric_p", "fabric_d_gain", "fabric_d_loss")
    assert out_f["n_lost"] > 0 and out_f["Z"] == out_c["Z"]
    for sfx in ("", "_path"):
        tot_f = sum(out_f[p + sfx] for p in parts)
        tot_c = sum(out_c[p + sfx] for p in parts)
        assert np.max(np.abs(tot_f - tot_c)) < 1e-13
        assert (out_f["n_gained" + sfx] - out_f["n_lost" + sfx]
                == out_c["n_gained" + sfx] - out_c["n_lost" + sfx])
    # net: nothing depends on the interval but the e/p split (slip seen per interval)
    for k in ("n_gained", "n_lost"):
        assert out_f[k] == out_c[k]
    for k in ("fabric_d_gain", "fabric_d_loss"):
        assert np.array_equal(out_f[k], out_c[k])
    assert np.allclose(out_f["fabric_e"] + out_f["fabric_p"], out_c["fabric_e"] + out_c["fabric_p"],
                       atol=1e-14)
    # path counts only grow with refinement (breaks and re-formations inside a coarse interval)
    assert out_f["n_lost_path"] >= out_c["n_lost_path"] >= out_c["n_lost"]
    assert out_f["n_gained_path"] >= out_c["n_gained_path"] >= out_c["n_gained"]
