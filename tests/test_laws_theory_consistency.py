"""The laws' fast bin loops equal granfab.theory's symbolic kernels, bin by bin.

The grid kernels evaluate cos 2theta_k, sin 2theta_k by rotation recurrences for speed; the
formulas themselves are those of :mod:`granfab.theory.kernels` (derived once with sympy). This
test evaluates the theory kernels at every bin centre and compares them with the law's rates,
so the two cannot drift apart.
"""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from granfab.laws import get_law
from granfab.theory import kernels as tk

K = 48


@settings(max_examples=25, deadline=None)
@given(st.floats(0.0, 0.4), st.floats(0.0, math.pi), st.floats(0.0, 0.5), st.floats(0.0, math.pi),
       st.tuples(*[st.floats(-1.0, 1.0)] * 6), st.sampled_from([0.0, 0.4]),
       st.sampled_from([0.0, 0.3]))
def test_grid_rates_equal_theory_kernels(eta, th_s, a_c, th_c, v, s_f, s_g):
    law = get_law("loss_gain", bins=K)
    values = {"omega_n": 0.85, "rho_g": 2.5, "a_g": 0.3, "theta_g": 0.4, "chi_g": 1.7,
              "s_f": s_f, "s_g": s_g, "lbar": 1.6, "R_mean": 0.75}
    params = law.pack_parameters(values)
    d, sxy = eta * math.cos(2 * th_s), eta * math.sin(2 * th_s)
    y = law.initial_state(params, {"stress": [1 + d, 1 - d, sxy], "Z": 4.0, "a_c": a_c,
                                   "theta_c": th_c})
    deps = 1e-3 * np.array(v[:3])
    dsig = 0.1 * np.array(v[3:])
    out = np.empty_like(y)
    assert law.rate_kernel(params, y, deps, dsig, True, out) == 0
    p, dp = 1.0, 0.5 * (dsig[0] + dsig[1])
    w = values["omega_n"]
    snd, snxy = w * d, w * sxy  # omega_n closure (theory sff_invert_omega returns the same)
    *_, snd_t, snxy_t, _ = tk.sff_invert_omega(p, d, sxy, 4.0, 0.84, 1.0, 1.6, a_c, th_c, w)
    assert (snd_t, snxy_t) == pytest.approx((snd, snxy), rel=1e-14, abs=1e-15)
    dsnd, dsnxy = w * 0.5 * (dsig[0] - dsig[1]), w * dsig[2]
    depsv = deps[0] + deps[1]
    th = law.bin_centres
    m = np.array([tk.dlnT_rate(t, p, snd, snxy, dp, dsnd, dsnxy, depsv) for t in th])
    spread = s_f * math.sqrt(np.mean(m**2))
    z = y[6:]
    loss = np.array([tk.loss_rate_bin_fluct(zk, 1.0, spread, t, p, snd, snxy, dp, dsnd, dsnxy,
                                            depsv) if spread > 0 else
                     tk.loss_rate_bin(zk, 1.0, t, p, snd, snxy, dp, dsnd, dsnxy, depsv)
                     for zk, t in zip(z, th)])
    enorm = math.sqrt(deps[0] ** 2 + deps[1] ** 2 + 2 * deps[2] ** 2)
    l_over_d = 1.6 / 1.5
    sg = s_g * 1.7 * l_over_d * enorm  # the law's relative scatter, in theory's units
    # theory: gains per particle per rad on [0, 2 pi); a bin of [0, pi) of width h holds
    # z = 2 contacts/particle from theta and theta + pi: dz = 4 h gamma
    gain = np.array([4.0 * (math.pi / K) * tk.gain_bin(t, *deps, 2.5, 0.3, 0.4, 1.7, l_over_d, sg)
                     for t in th])
    assert out[6:] == pytest.approx(loss + gain, rel=1e-10, abs=1e-15)


@settings(max_examples=25, deadline=None)
@given(st.floats(0.0, 0.4), st.floats(0.0, math.pi), st.floats(0.0, 0.6), st.floats(0.0, math.pi),
       st.floats(0.0, 3.0))
def test_kappa_closure_equals_theory_sff_inversion(eta, th_s, a_c, th_c, kappa):
    from granfab_models._lossgain_core import normal_deviator

    law = get_law("loss_gain", bins=K, closure="kappa")
    params = law.pack_parameters({"kappa": kappa})
    d, sxy = eta * math.cos(2 * th_s), eta * math.sin(2 * th_s)
    ax, ay = a_c * math.cos(2 * th_c), a_c * math.sin(2 * th_c)
    dn, sxyn, _ = normal_deviator(params, 1.0, d, sxy, ax, ay)
    *_, snd, snxy, _ = tk.sff_invert_kappa(1.0, d, sxy, 4.0, 0.84, 1.0, 2.0, a_c, th_c, kappa)
    assert (dn, sxyn) == pytest.approx((snd, snxy), rel=1e-12, abs=1e-14)


def test_hs_stiffness_equals_theory_moduli():
    law = get_law("loss_gain_2nd", stiffness="hs")
    params = law.pack_parameters({"k_n": 1e9, "k_t": 4e8, "beta_K": 0.6, "beta_G": 0.3,
                                  "phi": 0.82, "lbar": 1.5, "R2_mean": 0.6})
    y = law.initial_state(params, {"stress": [1e5, 1e5, 0.0], "Z": 3.8})
    out = np.empty_like(y)
    deps = np.array([1e-5, -3e-6, 0.0])
    assert law.rate_kernel(params, y, deps, np.zeros(3), False, out) == 0
    Kb, G = tk.hs_moduli(3.8, 0.82, 0.6, 1.5, 1e9, 4e8, 0.6, 0.3)
    assert 0.5 * (out[3] + out[4]) == pytest.approx(Kb * (deps[0] + deps[1]), rel=1e-12)
    assert 0.5 * (out[3] - out[4]) == pytest.approx(2 * G * 0.5 * (deps[0] - deps[1]), rel=1e-12)


@settings(max_examples=25, deadline=None)
@given(st.floats(0.0, 0.4), st.floats(0.0, math.pi), st.floats(0.05, 0.6),
       st.floats(0.0, math.pi), st.floats(0.0, 3.0), st.tuples(*[st.floats(-1.0, 1.0)] * 5))
def test_kappa_closure_rate_equals_theory_jacobian(eta, th_s, a_c, th_c, kappa, v):
    """The laws' Cartesian rate of s^n equals theory's d s^n/d(p, sd, sxy, a_c, theta_c)."""
    from granfab_models._lossgain_core import normal_deviator, normal_deviator_rate

    law = get_law("loss_gain", bins=K, closure="kappa")
    params = law.pack_parameters({"kappa": kappa})
    d, sxy = eta * math.cos(2 * th_s), eta * math.sin(2 * th_s)
    ax, ay = a_c * math.cos(2 * th_c), a_c * math.sin(2 * th_c)
    dp, dd, dsxy, dax, day = (0.1 * v[0], 0.1 * v[1], 0.1 * v[2], 0.01 * v[3], 0.01 * v[4])
    _, _, c0 = normal_deviator(params, 1.0, d, sxy, ax, ay)
    mine = normal_deviator_rate(params, 1.0, d, sxy, ax, ay, c0, dp, dd, dsxy, dax, day)
    jac = np.empty((2, 5))
    tk.normal_deviator_kappa_jac(1.0, d, sxy, 4.0, 0.84, 1.0, 2.0, a_c, th_c, kappa, jac)
    da_c = (ax * dax + ay * day) / a_c
    dth_c = (ax * day - ay * dax) / (2.0 * a_c * a_c)
    theirs = jac @ np.array([dp, dd, dsxy, da_c, dth_c])
    assert mine == pytest.approx(tuple(theirs), rel=1e-9, abs=1e-12)
