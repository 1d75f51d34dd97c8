"""The e / p / delta split: exact sums, event counts, affine convection, chatter hysteresis."""

from __future__ import annotations

import numpy as np
import pytest
from _micro_synthetic import geometric_contact_set, make_contact_set, random_packing
from granfab_dem import events, micro
from granfab_dem.recorder import MicroRecorder, RecorderOptions


def _deform(x, H, eps):
    """Affine compression-positive strain eps (Voigt) applied to positions and cell."""
    Fm = np.eye(2) - np.array([[eps[0], eps[2]], [eps[2], eps[1]]])
    return x @ Fm.T, Fm @ H


def _trajectory(seed, n=600, steps=12, eps_step=(4e-3, -3e-3, 0.0), jitter=0.02):
    rng = np.random.Generator(np.random.PCG64(seed))
    x, r, H = random_packing(rng, n)
    states = []
    for _ in range(steps):
        cs = geometric_contact_set(
            x, r, H, ft=lambda m: rng.normal(0, 1, m),
            slip=lambda m: np.where(rng.uniform(size=m) < 0.2, 1e-6, 0.0),
        )
        states.append((cs, x.copy(), H.copy()))
        x, H = _deform(x, H, eps_step)
        x = x + jitter * rng.normal(size=x.shape)
    return r, states


@pytest.mark.parametrize("seed", [0, 1])
def test_split_sums_exactly_and_counts_match(seed):
    r, states = _trajectory(seed)
    n = r.size
    rec = MicroRecorder(n, r, mu=0.5, k_t=500.0)
    phi0 = None
    for cs, x, H in states:
        s, h = rec.record(cs, x, H)
        phi = micro.extensive_fabric(cs, n)
        phi0 = phi if phi0 is None else phi0
        dZ = s["Z"] - 2.0 * states[0][0].n / n
        for sfx in ("", "_path"):  # net and path bookkeeping
            parts = sum(s[f"fabric_{m}{sfx}"] for m in ("e", "p", "d_gain", "d_loss"))
            assert np.max(np.abs(parts - (phi - phi0))) < 1e-13
            assert s[f"n_gained{sfx}"] - s[f"n_lost{sfx}"] == cs.n - states[0][0].n
            # e and p never change Z: both parts are traceless
            assert abs(s[f"fabric_e{sfx}"][0] + s[f"fabric_e{sfx}"][1]) < 1e-13
            assert abs(s[f"fabric_p{sfx}"][0] + s[f"fabric_p{sfx}"][1]) < 1e-13
            d_n = s[f"n_gained{sfx}"] - s[f"n_lost{sfx}"]
            assert dZ == pytest.approx(2.0 * d_n / n, abs=1e-14)
            assert dZ == pytest.approx(2.0 * (parts[0] + parts[1]), abs=1e-13)
        assert h["gained_dir_net"].sum() == s["n_gained"] and h["lost_dir_net"].sum() == (
            s["n_lost"])
        # a path count includes every re-formation, so it is never below the net count
        assert s["n_lost_path"] >= s["n_lost"] and s["n_gained_path"] >= s["n_gained"]
    # the trajectory does have events of every kind, so the checks above were not vacuous
    assert s["n_gained"] > 10 and s["n_lost"] > 10
    assert np.abs(s["fabric_p"]).max() > 0 and np.abs(s["fabric_e"]).max() > 0


def test_split_detects_a_wrong_class():
    # a persisting contact that slid goes to p, not e
    rng = np.random.Generator(np.random.PCG64(3))
    a = make_contact_set(rng, 100, 50, a_c=0.2)
    th = np.arctan2(a.normal[:, 1], a.normal[:, 0]) + 0.01
    nb = np.stack([np.cos(th), np.sin(th)], axis=1)
    slip = np.zeros(a.n)
    slip[:10] = 1e-7
    b = a._replace(normal=nb, branch=nb * 1.5, slip=slip)
    sp = events.mechanism_split(a, b, 100, mu=0.5, k_t=None)
    change = events.nn_voigt(nb) - events.nn_voigt(a.normal)
    assert np.allclose(sp.dphi_p, change[:10].sum(axis=0) / 100)
    assert np.allclose(sp.dphi_e, change[10:].sum(axis=0) / 100)
    assert sp.n_sliding == 10 and sp.n_rolling == 0
    # with a rolling bound below the rotation every non-sliding contact rolls
    sp2 = events.mechanism_split(a, b, 100, mu=0.5, k_t=1e6, c_r=1.0)
    assert sp2.n_rolling == 40 and np.allclose(sp2.dphi_e, 0.0)


@pytest.mark.parametrize("a_c", [0.0, 0.4])
def test_affine_convection_of_persisting_contacts(a_c):
    """Under eps = diag(e1, e2) (compression +, x axial), Delta a_c = -2 Delta eps_q.

    Affine convection (docs/theory.md, "Mechanisms"). The change is read from the e part of the
    split alone: Z a_c changes by 4 (dPhi_xx - dPhi_yy) along theta_c = 0 and Z is constant (no
    events).
    """
    rng = np.random.Generator(np.random.PCG64(11))
    m = 40000
    cs = make_contact_set(rng, 2 * m, m, a_c=a_c, theta_c=0.0)
    e1, e2 = 2e-5, -1e-5
    eps_q = 0.5 * (e1 - e2)
    Fm = np.eye(2) - np.diag([e1, e2])
    b2 = cs.branch @ Fm.T
    n2 = b2 / np.hypot(b2[:, 0], b2[:, 1])[:, None]
    cs2 = cs._replace(branch=b2, normal=n2)
    sp = events.mechanism_split(cs, cs2, 2 * m, mu=0.5, k_t=1.0, c_r=5.0)
    assert sp.n_gained == sp.n_lost == 0 and np.allclose(sp.dphi_p, 0.0)
    Z = 2.0 * m / (2 * m)
    d_ac = 4.0 * (sp.dphi_e[0] - sp.dphi_e[1]) / Z
    # exact first-order value for this sample: -4 eps_q <sin^2 2 theta>; the 2nd-order form has
    # <sin^2 2 theta> = 1/2, sampling error ~ 1/sqrt(2 m)
    assert d_ac == pytest.approx(-2.0 * eps_q, rel=4.0 / np.sqrt(m))
    # and the fabric computed directly agrees (no sin 2 theta component is made)
    # (with a_c = 0 the sample's own tiny a_c has a random axis, so compare only when a_c > 0)
    if a_c > 0:
        _, ac1, _ = micro.fabric(cs)
        _, ac2, _ = micro.fabric(cs2)
        assert ac2 - ac1 == pytest.approx(d_ac, rel=1e-3)
    assert abs(sp.dphi_e[2]) < 5.0 * eps_q / np.sqrt(m)


def _pair_states(gaps, k_t=None):
    """Two disks (r = 1) at centre distance 2 + gap, one state per gap, in a big cell."""
    r = np.array([1.0, 1.0, 1.0])
    H = np.diag([50.0, 50.0])
    out = []
    for g in gaps:
        x = np.array([[10.0, 10.0], [12.0 + g, 10.0], [30.0, 30.0]])
        out.append((geometric_contact_set(x, r, H), x, H))
    return r, out


def _run(r, states, **options):
    rec = MicroRecorder(r.size, r, options=RecorderOptions(**options))
    s = None
    for cs, x, H in states:
        s, _ = rec.record(cs, x, H)
    return s


def test_chatter_is_taken_back_and_refinement_changes_nothing():
    # overlap 1e-3, then a flicker to gap 1e-9 (below h_tol = 1e-3 * mean overlap), then back
    gaps = [-1e-3, -1e-3, 1e-9, -1.2e-3, -1e-3]
    r, states = _pair_states(gaps)
    fine = _run(r, states, chatter_gap=1e-3)
    coarse = _run(r, states[::2], chatter_gap=1e-3)
    raw = _run(r, states, chatter_gap=0.0)
    # path counts without hysteresis see the flicker as a loss and a gain
    assert raw["n_lost_path"] == 1 and raw["n_gained_path"] == 1
    assert fine["n_lost_path"] == 0 and fine["n_gained_path"] == 0 and fine["n_chatter"] == 1
    for sfx in ("", "_path"):
        for k in ("n_gained", "n_lost"):
            assert fine[k + sfx] == coarse[k + sfx] == 0
        for k in ("fabric_d_gain", "fabric_d_loss", "fabric_e", "fabric_p"):
            assert np.allclose(fine[k + sfx], coarse[k + sfx], atol=1e-15)
    # net counts never see it, with or without hysteresis
    assert raw["n_lost"] == 0 and raw["n_gained"] == 0
    # a real separation (gap beyond h_tol) is a path loss and gain; net, nothing changed
    r, states = _pair_states([-1e-3, -1e-3, 0.05, -1e-3])
    s = _run(r, states, chatter_gap=1e-3)
    assert s["n_lost_path"] == 1 and s["n_gained_path"] == 1 and s["n_chatter"] == 0
    assert s["fabric_d_loss_path"][0] == pytest.approx(-1.0 / 3)
    assert s["fabric_d_gain_path"][0] == pytest.approx(1.0 / 3)
    assert s["n_lost"] == 0 and np.allclose(s["fabric_d_loss"], 0.0)
    # a loss that lasts is one net loss, by the normal at output 0
    r, states = _pair_states([-1e-3, -1e-3, 0.05, 0.05])
    s = _run(r, states, chatter_gap=1e-3)
    assert s["n_lost"] == 1 and s["fabric_d_loss"][0] == pytest.approx(-1.0 / 3)


def test_recorder_state_round_trip_continues_bitwise():
    r, states = _trajectory(4, n=300, steps=8)
    whole = MicroRecorder(r.size, r, mu=0.5, k_t=500.0)
    first = MicroRecorder(r.size, r, mu=0.5, k_t=500.0)
    for cs, x, H in states[:4]:
        whole.record(cs, x, H)
        first.record(cs, x, H)
    arrays, attrs = first.state_dict()
    resumed = MicroRecorder(r.size, r, mu=0.5, k_t=500.0)
    resumed.load_state(arrays, attrs)
    for cs, x, H in states[4:]:
        a, ha = whole.record(cs, x, H)
        b, hb = resumed.record(cs, x, H)
        for k in a:
            assert np.array_equal(np.asarray(a[k]), np.asarray(b[k])), k
        for k in ha:
            assert np.array_equal(ha[k], hb[k]), k
    assert a["n_lost"] > 0


def test_net_split_ignores_slip_before_output_0():
    # slip recorded at output 0 belongs to the preparation: a contact that merely rotates
    # elastically afterwards stays in class e
    rng = np.random.Generator(np.random.PCG64(21))
    a = make_contact_set(rng, 200, 100)
    a = a._replace(slip=np.full(a.n, 1e-6))
    th = np.arctan2(a.normal[:, 1], a.normal[:, 0]) + 1e-4
    nb = np.stack([np.cos(th), np.sin(th)], axis=1)
    b = a._replace(normal=nb, branch=1.5 * nb, slip=np.zeros(a.n))
    tr = events.NetTracker(a, 200)
    assert np.allclose(tr.update(a, mu=0.5, k_t=None, c_r=5.0).dphi_p, 0.0)
    ns = tr.update(b, mu=0.5, k_t=None, c_r=5.0)
    assert np.allclose(ns.dphi_p, 0.0) and np.abs(ns.dphi_e).max() > 0
    c = b._replace(slip=np.r_[np.full(10, 1e-7), np.zeros(a.n - 10)])
    ns = tr.update(c, mu=0.5, k_t=None, c_r=5.0)
    change = events.nn_voigt(nb) - events.nn_voigt(a.normal)
    assert np.allclose(ns.dphi_p, change[:10].sum(axis=0) / 200)
