"""Basic microstatistics: coordination and rattlers, fabric, Love-Weber stress, SFF round trip."""

from __future__ import annotations

import numpy as np
import pytest
from _micro_synthetic import make_contact_set
from granfab_dem import micro
from granfab_dem.contactset import ContactSet, contact_key


def _hand_set(pairs, n_particles, normals=None, fn=None, ft=None, length=1.0):
    pairs = np.asarray(pairs, dtype=np.int64)
    m = len(pairs)
    image = np.zeros((m, 2), dtype=np.int64)
    key = contact_key(pairs[:, 0], pairs[:, 1], image, n_particles)
    order = np.argsort(key)
    normals = np.tile([1.0, 0.0], (m, 1)) if normals is None else np.asarray(normals, float)
    fn = np.ones(m) if fn is None else np.asarray(fn, float)
    ft = np.zeros(m) if ft is None else np.asarray(ft, float)
    return ContactSet(
        key[order], pairs[order, 0], pairs[order, 1], image[order],
        (length * normals)[order], normals[order], 1e-3 * np.ones(m), fn[order], fn[order],
        ft[order], np.zeros(m, bool), np.zeros(m),
    )


def test_rattlers_removed_iteratively():
    # triangle 0-1-2 (a backbone), a chain 2-3-4 hanging off it, particle 5 isolated
    cs = _hand_set([(0, 1), (1, 2), (0, 2), (2, 3), (3, 4)], 6)
    Z, Z_m, n_r, mask = micro.coordination(cs, 6)
    assert Z == pytest.approx(2 * 5 / 6)
    # 4 has one contact -> rattler; then 3 has one left -> rattler; 5 has none
    assert mask.tolist() == [False, False, False, True, True, True]
    assert n_r == 3
    assert Z_m == pytest.approx(2 * 3 / 3)


def test_force_free_contacts_do_not_bear_load():
    cs = _hand_set([(0, 1), (1, 2), (0, 2)], 3, fn=[1.0, 1.0, 0.0])
    _, Z_m, n_r, _ = micro.coordination(cs, 3)
    assert n_r == 3 and Z_m == 0.0


def test_two_disk_stress_and_fabric():
    # one contact along 30 deg, branch 2, normal force 3, tangential force 1, area 4
    th = np.pi / 6
    n = np.array([[np.cos(th), np.sin(th)]])
    cs = _hand_set([(0, 1)], 2, normals=n, fn=[3.0], ft=[1.0], length=2.0)
    s, sn, st = micro.love_weber_stress(cs, 4.0)
    t = np.array([-n[0, 1], n[0, 0]])
    full = 2.0 * np.outer(n[0], 3.0 * n[0] + 1.0 * t) / 4.0
    sym = 0.5 * (full + full.T)
    assert np.allclose(s, [sym[0, 0], sym[1, 1], sym[0, 1]])
    assert np.allclose(sn + st, s)
    assert sn[0] + sn[1] == pytest.approx(2.0 * 3.0 / 4.0)  # tr sigma^n = l fn / A
    assert st[0] + st[1] == pytest.approx(0.0, abs=1e-15)  # tangential part is traceless
    F, a_c, theta_c = micro.fabric(cs)
    assert a_c == pytest.approx(2.0) and theta_c == pytest.approx(th)
    assert F[0] + F[1] == pytest.approx(1.0)


def test_angle_fold_and_p_q():
    n = np.array([[-1.0, -1e-18], [0.0, -1.0], [np.cos(2.0), np.sin(2.0)]])
    th = micro.fold_angle(n)
    assert np.all((th >= 0) & (th < np.pi))
    assert th[1] == pytest.approx(np.pi / 2) and th[2] == pytest.approx(2.0)
    p, q = micro.p_q([3.0, 1.0, 0.0])
    assert (p, q) == (2.0, 1.0)


@pytest.mark.parametrize("seed", [1, 2])
def test_estimators_recover_fourier_parameters_and_sff(seed):
    rng = np.random.Generator(np.random.PCG64(seed))
    truth = dict(a_c=0.35, theta_c=0.3, a_n=0.45, theta_n=0.3, a_t=0.15, theta_t=0.3, f0=2.0)
    m = 30000
    cs = make_contact_set(rng, 4 * m, m, **truth)
    F, a_c, theta_c = micro.fabric(cs)
    f0, a_n, theta_n, a_t, theta_t = micro.force_anisotropy(cs, a_c, theta_c)
    # sampling error: a ~ 2 sqrt(2/m) for the fabric, larger for force terms (exponential factor)
    se = np.sqrt(2.0 / m)
    assert abs(a_c - truth["a_c"]) < 4 * 2 * se
    assert abs(theta_c - truth["theta_c"]) < 4 * se / truth["a_c"]
    assert abs(f0 / truth["f0"] - 1.0) < 4 * 2 * se
    assert abs(a_n - truth["a_n"]) < 4 * 4 * se
    assert abs(a_t - truth["a_t"]) < 4 * 4 * se
    assert abs(theta_n - 0.3) < 0.05 and abs(theta_t - 0.3) < 0.1
    # SFF against Love-Weber (branch lengths independent of direction and force)
    s, sn, st = micro.love_weber_stress(cs, 1.0)
    p, q = micro.p_q(s)
    sff = (a_c + a_n + a_t) / (2.0 + a_c * a_n)
    assert q / p == pytest.approx(sff, abs=0.02)
    truth_sff = (0.35 + 0.45 + 0.15) / (2 + 0.35 * 0.45)
    assert q / p == pytest.approx(truth_sff, abs=0.03)
    omega = micro.normal_share(s, sn)
    assert omega == pytest.approx((a_c + a_n) / (a_c + a_n + a_t), abs=0.03)


def test_estimators_are_rotation_covariant():
    rng = np.random.Generator(np.random.PCG64(5))
    cs = make_contact_set(rng, 20000, 5000, a_c=0.3, a_n=0.3, a_t=0.1)
    rot = 0.7
    c, s = np.cos(rot), np.sin(rot)
    R = np.array([[c, -s], [s, c]])
    cs2 = cs._replace(normal=cs.normal @ R.T, branch=cs.branch @ R.T)
    _, a1, t1 = micro.fabric(cs)
    _, a2, t2 = micro.fabric(cs2)
    assert a2 == pytest.approx(a1, rel=1e-12)
    assert np.mod(t2 - t1, np.pi) == pytest.approx(rot, abs=1e-10)
    r1 = micro.force_anisotropy(cs, a1, t1)
    r2 = micro.force_anisotropy(cs2, a2, t2)
    assert r2[0] == pytest.approx(r1[0]) and r2[1] == pytest.approx(r1[1])
    assert r2[3] == pytest.approx(r1[3])
