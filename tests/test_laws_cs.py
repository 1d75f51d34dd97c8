"""``loss_gain_cs``: the strain-driven law's stress model, structure coupling and run inputs.

Physics checked: elasticity with moduli from Z at the start of loading; the critical state
(eta = M, psi = 0: no dilatancy, no hardening, so isochoric shear changes no stress); the tangent
equals the rate for strain rates of its direction; rate independence (homogeneous of degree one,
not odd); frame indifference in the plane; the structure rates are the second-order loss/gain
law's for the same stress rate when the plastic relaxation is off; kappa scaling of the stress
response; zero increment, zero rate; the normal share of the deviator relaxing from its elastic
to its plastic value, and the minor direction losing fewer contacts at the elastic share; the
relaxation's contacts leaving the minor direction (a_c grows by exactly a_r |dZ_r| / Z); and the
inputs a run file gives.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from granfab_models import _cs_stress as cs
from granfab_models.loss_gain_2nd import LossGain2ndLaw, second_order_rate
from granfab_models.loss_gain_cs import LossGainCSLaw, cs_rate, cs_tangent

ROOT = Path(__file__).resolve().parents[1]
LAW = LossGainCSLaw()
CARD = dict(mu=0.5, kappa=1.0e4, gG=0.134, zG=1.47, gK=0.162, zK=0.83, M=0.395,
            phi_cs=0.8385, c_phi=2.9, h0=3.0, m_h=1.2, k_h=1.1, n_b=42.0, n_p=0.5, n_d=60.0,
            n_dl=1.0, A_d=6.0, P0=0.5, omega_n=0.85, s_f=0.6, rho_g=30.0, chi_g=0.1,
            lbar_d=1.02, Z_cs=2.76, a_cs=0.31, beta=1500.0, a_beta=1.0, beta_a=70.0)


def _params(**over):
    return LAW.pack_parameters({**CARD, **over})


def _state(params, stress=(1.0e5, 1.0e5, 0.0), Z=3.86, a_c=0.0, phi=0.843, r_in=None):
    y = LAW.initial_state(params, {"stress": list(stress), "Z": Z, "a_c": a_c, "phi": phi})
    if r_in is not None:
        y[11:13] = r_in
    return y


def _rate(params, y, deps, dsig=None, given=False):
    out = np.empty(LAW.n_state)
    st = cs_rate(params, y, np.asarray(deps, float),
                 np.zeros(3) if dsig is None else np.asarray(dsig, float), given, out)
    return st, out


def test_start_is_elastic_with_moduli_from_Z():
    params = _params()
    y = _state(params)
    kn = 1.0e4 * 1.0e5
    D = np.empty((3, 3))
    assert cs_tangent(params, y, np.array([1e-6, -0.3e-6, 0.0]), D) == 0
    G = kn * CARD["gG"] * (3.86 - CARD["zG"])
    K = kn * CARD["gK"] * (3.86 - CARD["zK"])
    elastic = np.array([[K + G, K - G, 0.0], [K - G, K + G, 0.0], [0.0, 0.0, 2.0 * G]])
    # b_min keeps the plastic modulus finite but ~1e3 G at the start: elastic to < 1 %
    np.testing.assert_allclose(D, elastic, rtol=1e-2)
    assert D[0, 0] < elastic[0, 0]  # and the little plasticity there is softens
    d = LAW.derived(params, y)
    assert d["G"] == pytest.approx(G) and d["K"] == pytest.approx(K)


def test_critical_state_isochoric_shear_changes_no_stress():
    params = _params()
    p = 1.5e5
    M = CARD["M"]
    kn = 1.0e4 * 1.0e5
    phi_cs = CARD["phi_cs"] * (1.0 + CARD["c_phi"] * p / kn)
    y = _state(params, stress=(p * (1 + M), p * (1 - M), 0.0), Z=2.76, phi=phi_cs,
               r_in=(0.0, 0.0))
    y[10] = kn
    st, out = _rate(params, y, [1e-4, -1e-4, 0.0])
    assert st == 0
    # K_p = 0 and D = 0: all the shear is plastic, the stress and the volume stay
    assert np.max(np.abs(out[3:6])) < 1e-9 * p
    assert out[9] == 0.0


def test_tangent_reproduces_the_rate_for_its_direction():
    params = _params()
    y = _state(params, stress=(1.6e5, 1.0e5, 0.0), Z=3.3, phi=0.842, r_in=(0.0, 0.0))
    for deps in ([1e-5, -0.4e-5, 0.0], [1e-5, -0.2e-5, 0.3e-5], [-1e-5, 0.5e-5, 0.0]):
        D = np.empty((3, 3))
        assert cs_tangent(params, y, np.asarray(deps), D) == 0
        st, out = _rate(params, y, deps)
        assert st == 0
        np.testing.assert_allclose(D @ np.asarray(deps), out[3:6], rtol=1e-10, atol=1e-6)


def test_rate_independent_and_not_odd():
    params = _params(a_r=0.5, b_omega=300.0, omega_e=0.67)
    y = _state(params, stress=(1.6e5, 1.0e5, 0.0), Z=3.3, phi=0.842, r_in=(0.0, 0.0))
    deps = np.array([1e-5, -0.4e-5, 0.0])
    _, a = _rate(params, y, deps)
    _, b = _rate(params, y, 7.0 * deps)
    np.testing.assert_allclose(b, 7.0 * a, rtol=1e-10, atol=1e-15)  # a_c_y: round-off of 0
    _, c = _rate(params, y, -deps)
    # loading is plastic, unloading elastic: the response to -de is not minus the response
    assert abs(c[3] + a[3]) > 1e-3 * abs(a[3])
    st, z = _rate(params, y, np.zeros(3))
    assert st == 0 and np.all(z == 0.0)


def _rotated(v, alpha):
    """A Voigt tensor (xx, yy, xy) turned by alpha in the plane."""
    c, s = math.cos(alpha), math.sin(alpha)
    R = np.array([[c, -s], [s, c]])
    T = np.array([[v[0], v[2]], [v[2], v[1]]])
    Tr = R @ T @ R.T
    return np.array([Tr[0, 0], Tr[1, 1], Tr[0, 1]])


def test_frame_indifference_in_the_plane():
    params = _params(s_f=0.0, a_r=0.5, b_omega=300.0, omega_e=0.67)
    sig = np.array([1.6e5, 1.0e5, 0.0])
    deps = np.array([1e-5, -0.4e-5, 0.0])
    y = _state(params, stress=sig, Z=3.3, a_c=0.1, phi=0.842, r_in=(0.0, 0.0))
    _, out = _rate(params, y, deps)
    alpha = 0.4
    ys = y.copy()
    ys[3:6] = _rotated(sig, alpha)
    ys[7:9] = (0.1 * math.cos(2 * alpha), 0.1 * math.sin(2 * alpha))
    _, outs = _rate(params, ys, _rotated(deps, alpha))
    np.testing.assert_allclose(outs[3:6], _rotated(out[3:6], alpha), rtol=1e-9, atol=1e-4)
    assert outs[6] == pytest.approx(out[6], rel=1e-9)
    a = math.hypot(out[7] + y[7], out[8] + y[8]) - 0.1
    a_s = math.hypot(outs[7] + ys[7], outs[8] + ys[8]) - 0.1
    assert a_s == pytest.approx(a, rel=1e-8)


def test_structure_is_the_loss_gain_law_when_relaxation_is_off():
    params = _params(beta=0.0, beta_a=0.0, s_f=0.0)
    y = _state(params, stress=(1.5e5, 1.0e5, 0.0), Z=3.6, a_c=0.05, phi=0.843,
               r_in=(0.0, 0.0))
    deps = np.array([1e-5, -0.3e-5, 0.0])
    st, out = _rate(params, y, deps)
    assert st == 0
    family = LossGain2ndLaw(pdf="linear", closure="omega_n")
    fp = family.pack_parameters({"P0": CARD["P0"], "omega_n": CARD["omega_n"],
                                 "rho_g": CARD["rho_g"], "chi_g": CARD["chi_g"],
                                 "lbar": 2.0 * CARD["lbar_d"], "R_mean": 1.0, "R2_mean": 1.0,
                                 "K": 1.0, "G": 1.0})
    ref = np.empty(9)
    assert second_order_rate(fp, y[:9].copy(), deps, out[3:6].copy(), True, ref) == 0
    np.testing.assert_allclose(out[6:9], ref[6:9], rtol=1e-12, atol=1e-300)


Y_OMEGA = 13  # the state slot of the normal share


def test_normal_share_starts_elastic_and_relaxes_to_its_plastic_value():
    off = _params()
    assert _state(off)[Y_OMEGA] == CARD["omega_n"]  # b_omega = 0: omega_n throughout
    params = _params(b_omega=300.0, omega_e=0.67)
    y = _state(params, stress=(1.6e5, 1.0e5, 0.0), Z=3.3, phi=0.842, r_in=(0.0, 0.0))
    assert y[Y_OMEGA] == 0.67
    deps = np.array([1e-5, -0.4e-5, 0.0])
    st, out = _rate(params, y, deps)
    assert st == 0 and out[Y_OMEGA] > 0.0  # plastic loading moves it towards omega_n
    y2 = y.copy()
    y2[Y_OMEGA] = 0.76  # half-way: half the rate (linear relaxation)
    _, out2 = _rate(params, y2, deps)
    assert out2[Y_OMEGA] == pytest.approx(0.5 * out[Y_OMEGA], rel=1e-12)
    y2[Y_OMEGA] = CARD["omega_n"]  # at the plastic value it stays
    _, out3 = _rate(params, y2, deps)
    assert out3[Y_OMEGA] == 0.0


def test_elastic_normal_share_loses_fewer_contacts():
    """At the share 2/3 the minor direction's normal force, ~ p (1 - 2 omega eta), falls more
    slowly under the same stress increment than at 0.85: fewer contacts are lost."""
    params = _params(beta=0.0, beta_a=0.0, s_f=0.0, chi_g=0.0)
    y = _state(params, stress=(1.4e5, 1.0e5, 0.0), Z=3.8, phi=0.843, r_in=(0.0, 0.0))
    deps = np.array([1e-5, -0.3e-5, 0.0])
    _, plastic = _rate(params, y, deps)
    y[Y_OMEGA] = 2.0 / 3.0
    _, elastic = _rate(params, y, deps)
    assert plastic[6] < elastic[6] < 0.0
    assert np.all(elastic[3:6] == plastic[3:6])  # the share acts on the structure only


@pytest.mark.parametrize("Z", [3.3, 2.4])  # above Z_cs (losses) and below (gains)
def test_relaxation_contacts_leave_the_minor_direction(Z):
    params = _params(s_f=0.0)
    y = _state(params, stress=(1.5e5, 1.0e5, 0.0), Z=Z, a_c=0.05, phi=0.843, r_in=(0.0, 0.0))
    deps = np.array([1e-5, -0.2e-5, 0.6e-5])
    _, base = _rate(params, y, deps)
    _, still = _rate(_params(s_f=0.0, beta=0.0), y, deps)
    _, aniso = _rate(_params(s_f=0.0, a_r=0.5), y, deps)
    dZr = base[6] - still[6]
    assert abs(dZr) > 0.0 and np.all(aniso[:7] == base[:7])
    n = np.array([0.5 * (deps[0] - deps[1]), deps[2]])
    n /= np.hypot(*n)
    # losses (Z > Z_cs) from the minor direction and gains (Z < Z_cs) along the major one
    # both turn the fabric towards the major direction of the strain rate
    np.testing.assert_allclose(aniso[7:9] - base[7:9], 0.5 * abs(dZr) * n / Z, rtol=1e-9)


def test_loose_packings_of_stiffer_disks_contract_faster_with_a_dl():
    """a_dl scales the loose side's dilatancy exponent by (kappa/1e4)^a_dl: at kappa = 1e4 it
    changes nothing, at 1e5 a loose state contracts faster, a dense one is untouched."""
    deps = np.array([1e-5, -0.3e-5, 0.0])
    for kappa in (1.0e4, 1.0e5):
        for phi, loose in ((0.825, True), (0.845, False)):  # psi = +0.014, -0.006
            base = _params(kappa=kappa, n_dl=10.0)
            more = _params(kappa=kappa, n_dl=10.0, a_dl=0.5)
            y = _state(base, stress=(1.1e5, 1.0e5, 0.0), Z=3.0, phi=phi, r_in=(0.0, 0.0))
            sa, a = _rate(base, y, deps)
            sb, b = _rate(more, y, deps)
            assert sa == sb == 0
            if kappa == 1.0e4 or not loose:
                assert np.all(a == b)
            else:
                # more plastic compaction takes up more of the imposed volume change: the mean
                # stress rises less, dp = K (d eps_v - D L)
                assert b[3] + b[4] < a[3] + a[4]


def test_stress_response_scales_with_kappa():
    """Moduli and plastic modulus both scale with k_n: eta(kappa eps) does not depend on kappa
    (structure frozen, no pressure term in phi_cs)."""
    etas = []
    for kappa in (1.0e3, 1.0e5):
        params = _params(kappa=kappa, P0=0.0, chi_g=0.0, beta=0.0, beta_a=0.0, c_phi=0.0,
                         n_b=0.0, n_p=0.0, n_d=0.0, n_dl=0.0)
        y = _state(params)
        deps = np.array([1.0, -0.4, 0.0]) * (10.0 / kappa) / 200
        for _ in range(200):  # RK2 along a fixed strain direction: enough to compare
            _, k1 = _rate(params, y, deps)
            _, k2 = _rate(params, y + 0.5 * k1, deps)
            y = y + k2
        etas.append(LAW.derived(params, y)["eta"])
    assert etas[0] > 0.1
    assert etas[0] == pytest.approx(etas[1], rel=1e-9)


def test_run_inputs_come_from_the_run_file():
    path = ROOT / "dem" / "reference" / "biaxial_dense.h5"
    params, initial = LAW.run_inputs(str(path))
    assert params["mu"] == 0.5 and params["kappa"] == pytest.approx(1.0e4)
    assert 0.9 < params["lbar_d"] < 1.2
    assert initial["Z"] == pytest.approx(3.894, abs=0.01)
    assert 0.8 < initial["phi"] < 0.86
    assert initial["stress"][0] == pytest.approx(1.0e5, rel=1e-2)


def test_bad_initial_state_is_an_input_error():
    from granfab.errors import InputError

    with pytest.raises(InputError, match="phi"):
        LAW.initial_state(_params(), {"stress": [1e5, 1e5, 0.0], "phi": 1.2})
    with pytest.raises(InputError, match="mean stress"):
        LAW.initial_state(_params(), {"stress": [-1e5, -1e5, 0.0]})


def test_softening_faster_than_elasticity_is_a_loud_status():
    # a dense state far above its bounding ratio with no dilatancy help: K_p + 2G < 0
    params = _params(n_p=0.0, A_d=0.0, h0=50.0, k_h=1.0, m_h=1.0)
    y = _state(params, stress=(2.4e5, 1.0e5, 0.0), Z=3.3, phi=0.842, r_in=(0.0, 0.0))
    st, _ = _rate(params, y, [1e-5, -0.4e-5, 0.0])
    assert st == cs.SOFTENING
    msg = LAW.explain(st, params, y, np.array([1e-5, -0.4e-5, 0.0]))
    assert "no longer positive" in msg
