"""Identities 3-7 of docs/theory.md as property tests of the loss/gain laws (hypothesis)."""

import math

import numpy as np
import pytest
from hypothesis import example, given, settings
from hypothesis import strategies as st

from granfab.laws import get_law

K = 36  # bins: rotations by multiples of pi/K are exact symmetries of the grid
# derandomize: the same 40 examples on every run, so a CI verdict does not hang on a random
# draw. A local run with derandomize=False searches new ones (one found the subnormal stress
# deviator kept as an @example of test_rotation_covariance).
PROPS = settings(max_examples=40, deadline=None, derandomize=True)

unit = st.floats(-1.0, 1.0)
fabric = st.tuples(st.floats(3.0, 5.0), st.floats(0.0, 0.5), st.floats(0.0, math.pi))
stress = st.tuples(st.floats(0.0, 0.35), st.floats(0.0, math.pi))  # eta, major direction
vec3 = st.tuples(unit, unit, unit)
CHOICES = [
    ("loss_gain", {"omega_n": 0.85, "rho_g": 3.0, "chi_g": 1.5}),
    ("loss_gain", {"omega_n": 0.7, "rho_g": 2.0, "s_f": 0.5, "s_g": 0.3, "a_g": 0.3}),
    ("loss_gain_kappa", {"kappa": 0.2, "rho_g": 1.0}),
    ("loss_gain_2nd", {"omega_n": 0.85, "rho_g": 3.0, "chi_g": 1.5}),
    ("loss_gain_2nd_closed_form", {"omega_n": 0.85, "rho_g": 3.0, "chi_g": 1.5}),
]
law_choice = st.sampled_from(range(len(CHOICES)))


def make(which):
    name, values = CHOICES[which]
    if name == "loss_gain":
        law = get_law(name, bins=K)
    elif name == "loss_gain_kappa":
        law = get_law("loss_gain", bins=K, closure="kappa")
    elif name == "loss_gain_2nd_closed_form":
        law = get_law("loss_gain_2nd", integration="closed_form")
    else:
        law = get_law(name)
    return law, law.pack_parameters(values)


def stress_of(eta, th):
    d, sxy = eta * math.cos(2 * th), eta * math.sin(2 * th)
    return [1.0 + d, 1.0 - d, sxy]


def state(law, params, fab, sts):
    Z, a_c, theta_c = fab
    return law.initial_state(params, {"stress": stress_of(*sts), "Z": Z, "a_c": a_c,
                                      "theta_c": theta_c})


def rate(law, params, y, deps, dsig, given_stress=True):
    out = np.empty_like(y)
    status = law.rate_kernel(params, y, np.asarray(deps, float), np.asarray(dsig, float),
                             given_stress, out)
    assert status == 0, law.explain(status, params, y, np.asarray(deps, float))
    return out


def fabric_rate(law, y, dy):
    """(dZ, d(Z a_c e^{2i theta_c})) of a rate dy."""
    if law.name == "loss_gain_2nd":
        Z = y[6]
        W = Z * (y[7] + 1j * y[8])
        dW = dy[6] * (y[7] + 1j * y[8]) + Z * (dy[7] + 1j * dy[8])
        return dy[6], dW, Z, W
    e = np.exp(2j * law.bin_centres)
    z, dz = y[6:6 + K], dy[6:6 + K]
    return dz.sum(), 2.0 * (dz * e).sum(), z.sum(), 2.0 * (z * e).sum()


@PROPS
@given(law_choice, fabric, vec3, st.floats(0.01, 2.0))
def test_zero_increment_no_change_and_positive_homogeneity(which, fab, v, c):
    law, params = make(which)
    y = state(law, params, fab, (0.2, 0.4))
    assert np.all(rate(law, params, y, [0, 0, 0], [0, 0, 0]) == 0.0)
    deps = 1e-3 * np.array(v)
    dsig = 0.1 * np.array(v[::-1])
    r1 = rate(law, params, y, deps, dsig)
    rc = rate(law, params, y, c * deps, c * dsig)
    assert np.allclose(rc, c * r1, rtol=1e-9, atol=1e-14)


@PROPS
@given(law_choice, fabric, stress)
def test_incremental_nonlinearity(which, fab, sts):
    """Loading and unloading are not mirror images (loss switches with the sign)."""
    law, params = make(which)
    y = state(law, params, fab, sts)
    dsig = np.array([0.1, -0.05, 0.02])
    deps = np.array([1e-3, -4e-4, 2e-4])
    up = rate(law, params, y, deps, dsig)
    down = rate(law, params, y, -deps, -dsig)
    assert np.max(np.abs(up[6:] + down[6:])) > 1e-6 * np.max(np.abs(up[6:]))
    # and the structure rate is not zero in both directions
    assert np.max(np.abs(up[6:])) > 0.0


@PROPS
@given(st.sampled_from([0, 3]), fabric, st.floats(-0.2, 0.2))
def test_isotropic_stress_change_is_isotropic(which, fab, dp):
    """Identity 3: equal loss fraction everywhere, a_c and theta_c unchanged, dZ/Z = -P0 <-dlnp>_+.

    Not for ``integration = "closed_form"``: its 1/f_n weight is first order in a_n, and an
    isotropic stress on an anisotropic fabric has a_n = -a_c (error O(a_c^2), 12 % at 0.5)."""
    law, params = make(which)
    params = params.copy()
    params[law.parameter_names.index("rho_g")] = 0.0  # no gains
    y = state(law, params, fab, (0.0, 0.0))
    dy = rate(law, params, y, [0, 0, 0], [dp, dp, 0.0])
    dZ, dW, Z, W = fabric_rate(law, y, dy)
    assert dZ / Z == pytest.approx(-max(-dp, 0.0), abs=1e-12)  # exponential: P0 = 1, p = 1
    assert abs(dW - W * dZ / Z) < 1e-12  # a_c e^{2i theta_c} unchanged


@PROPS
@given(st.sampled_from([0, 3, 4]), fabric, st.floats(0.0, 1e-3))
def test_isotropic_gains_dilute_the_anisotropy(which, fab, e):
    """Isotropic compression with an isotropic gap fabric: d a_c = -a_c dN_c/N_c."""
    law, params = make(which)
    y = state(law, params, fab, (0.0, 0.0))
    # d ln T = dp/p - d eps_v = 0: no losses, only gains
    dy = rate(law, params, y, [e, e, 0.0], [2.0 * e, 2.0 * e, 0.0])
    dZ, dW, Z, W = fabric_rate(law, y, dy)
    assert dZ >= 0.0
    a_c = abs(W) / Z
    da = (abs(W + 1e-6 * dW) / (Z + 1e-6 * dZ) - a_c) / 1e-6
    assert da == pytest.approx(-a_c * dZ / Z, abs=1e-9)


@PROPS
@given(law_choice, fabric, stress, vec3, st.integers(0, 2 * K - 1))
# a shear strain rate whose square underflows, beside O(1) stress rates (was 0/0 in the closed
# form's gain sector; hypothesis found it)
@example(which=4, fab=(3.0, 0.0, 0.0), sts=(0.0, 0.0), v=(0.0, 0.0, 6.329840630636211e-239),
         m=0)
# a stress deviator of 7.5e-159 p, whose square is subnormal: the loss moments' frame lost
# eight digits of its direction (the rate of a_c e^{2i theta_c} missed covariance by 5e-9)
@example(which=3, fab=(3.0, 0.0, 0.0), sts=(7.499405342113328e-159, 1.0), v=(0.0, -1.0, 0.0),
         m=1)
def test_rotation_covariance(which, fab, sts, v, m):
    """Rotating loading and fabric by alpha rotates theta_c by alpha; Z's rate is unchanged."""
    law, params = make(which)
    alpha = m * math.pi / K
    Z, a_c, theta_c = fab
    eta, th = sts
    deps = 1e-3 * np.array(v)
    dsig = np.array([0.1 * v[1], -0.05, 0.03 * v[0]])

    def rot(t):  # rotate a Voigt tensor by alpha
        c, s = math.cos(alpha), math.sin(alpha)
        R = np.array([[c, -s], [s, c]])
        T = np.array([[t[0], t[2]], [t[2], t[1]]])
        Tr = R @ T @ R.T
        return np.array([Tr[0, 0], Tr[1, 1], Tr[0, 1]])

    y = state(law, params, fab, sts)
    yr = law.initial_state(params, {"stress": list(rot(np.array(stress_of(eta, th)))), "Z": Z,
                                    "a_c": a_c, "theta_c": theta_c + alpha})
    r = rate(law, params, y, deps, dsig)
    params_r = params.copy()
    params_r[law.parameter_names.index("theta_g")] += alpha  # the gap fabric turns too
    rr = rate(law, params_r, yr, rot(deps), rot(dsig))
    dZ, dW, _, _ = fabric_rate(law, y, r)
    dZr, dWr, _, _ = fabric_rate(law, yr, rr)
    assert dZr == pytest.approx(dZ, rel=1e-9, abs=1e-12), (CHOICES[which], dZr, dZ)
    assert abs(dWr - dW * np.exp(2j * alpha)) < 1e-9 * (abs(dW) + 1e-9)
    if law.name != "loss_gain_2nd":  # the grid: bins shift by m (pi-periodic)
        assert np.allclose(rr[6:6 + K], np.roll(r[6:6 + K], m), rtol=1e-9, atol=1e-14)


@PROPS
@given(law_choice, st.floats(3.0, 5.0), st.floats(0.0, 0.5), st.floats(0.0, 0.35), unit, unit)
def test_coaxial_loading_is_mirror_symmetric(which, Z, a_c, eta, e1, s1):
    """Identity 4: no sin 2theta is created; histograms mirror about the x axis."""
    law, params = make(which)
    y = law.initial_state(params, {"stress": [1 + eta, 1 - eta, 0.0], "Z": Z, "a_c": a_c})
    dy = rate(law, params, y, [1e-3 * e1, -5e-4, 0.0], [0.1 * s1, -0.02, 0.0])
    _, dW, _, _ = fabric_rate(law, y, dy)
    assert abs(dW.imag) < 1e-12
    if law.name != "loss_gain_2nd":
        assert np.allclose(dy[6:6 + K], dy[6:6 + K][::-1], rtol=1e-10, atol=1e-15)


def test_pi_periodicity_of_the_representation():
    for name in ("loss_gain", "loss_gain_2nd"):
        law = get_law(name)
        params = law.pack_parameters({})
        a = law.initial_state(params, {"stress": [1, 1, 0], "Z": 4.0, "a_c": 0.3, "theta_c": 0.2})
        b = law.initial_state(params, {"stress": [1, 1, 0], "Z": 4.0, "a_c": 0.3,
                                       "theta_c": 0.2 + math.pi})
        assert np.allclose(a, b, atol=1e-14)


@settings(max_examples=40, deadline=None, derandomize=True)
@given(fabric, stress, vec3, st.floats(1e-3, 0.3), st.booleans())
def test_finite_steps_keep_lambda_in_0_1_and_gains_within_the_reservoir(fab, sts, v, size,
                                                                        reservoir):
    """Identity 5 on the finite-step form: 0 <= lambda <= 1, N' >= 0, regained <= reservoir."""
    law = get_law("loss_gain", bins=K, reservoir=reservoir, pdf="power_exp")
    params = law.pack_parameters({"omega_n": 0.9, "rho_g": 2.0, "pdf_alpha": 0.2,
                                  "x_max": 1.0})
    init = {"stress": stress_of(*sts), "Z": fab[0], "a_c": fab[1], "theta_c": fab[2]}
    if reservoir:
        init["reservoir"] = 0.05
    y = law.initial_state(params, init)
    y1 = np.empty_like(y)
    dsig = size * np.array([0.3 * v[0], 0.3 * v[1], 0.1 * v[2]])
    deps = size * 1e-3 * np.array(v)
    status = law.increment_kernel(params, y, deps, dsig, True, 1.0, y1)
    if status == 9:  # the step drives a direction's normal force through zero: refused
        return
    assert status == 0
    z0, z1 = y[6:6 + K], y1[6:6 + K]
    assert np.all(z1 >= 0.0)
    params_no_gain = params.copy()
    params_no_gain[law.parameter_names.index("rho_g")] = 0.0
    y2 = np.empty_like(y)
    assert law.increment_kernel(params_no_gain, y, deps, dsig, True, 1.0, y2) == 0
    z2 = y2[6:6 + K]
    assert np.all(z2 >= 0.0)
    if reservoir:
        # without a static gap population, a bin can only regain what its reservoir holds,
        # and contacts move between bins and reservoir without being created
        r0, r2 = y[6 + K:], y2[6 + K:]
        assert np.all(r2 >= -1e-15)
        assert np.all(z2 - z0 <= r0 + 1e-14)
        assert np.all(z2 + r2 <= z0 + r0 + 1e-14)
    else:
        lam = (z0 - z2) / z0
        assert np.all(lam >= -1e-15) and np.all(lam <= 1.0 + 1e-15)


@pytest.mark.parametrize(
    ("pdf", "values"),
    [("delta", {}), ("gamma", {"pdf_k": 2.5})],
)
def test_pdfs_without_small_forces_lose_nothing_at_first_order(pdf, values):
    """Identity 7: delta and gamma (k > 1) PDFs: no loss in the rate form; the delta PDF loses a
    direction only when its normal force drops by 100 %."""
    law = get_law("loss_gain", bins=K, pdf=pdf)
    params = law.pack_parameters({"omega_n": 1.0, **values, "x_max": 1.0})
    y = law.initial_state(params, {"stress": [1.0, 1.0, 0.0], "Z": 4.0})
    assert np.all(rate(law, params, y, [0, 0, 0], [2.0, 0.0, 0.0])[6:] == 0.0)
    y1 = np.empty_like(y)
    assert law.increment_kernel(params, y, np.zeros(3), np.array([0.6, 0.0, 0.0]), True, 1.0,
                                y1) == 0
    lost = y[6:] - y1[6:]
    if pdf == "delta":
        assert np.all(lost == 0.0)
    else:
        assert np.all(lost >= 0.0) and lost.max() > 0.0  # gamma: higher-order losses only
        assert lost.sum() / y[6:].sum() < 0.05


@pytest.mark.parametrize("name", ["loss_gain", "loss_gain_2nd"])
@pytest.mark.parametrize(("closure", "values"), [("omega_n", {"omega_n": 0.5}),
                                                 ("omega_n", {"omega_n": 0.3}),
                                                 ("best_fit", {})])
def test_no_first_order_loss_at_an_isotropic_start_when_omega_is_at_most_half(name, closure,
                                                                              values):
    law = get_law(name, closure=closure)
    params = law.pack_parameters(values)
    y = law.initial_state(params, {"stress": [1.0, 1.0, 0.0], "Z": 4.0})
    out = rate(law, params, y, [0, 0, 0], [2.0, 0.0, 0.0])  # drained: d sigma_yy = 0
    assert np.all(np.abs(out[6:]) < 1e-14)


@PROPS
@given(fabric, stress, vec3)
def test_the_ablations_add_up_to_the_full_law(fab, sts, v):
    """With the omega_n closure losses do not feel gains: loss_only + gain_only = loss_gain."""
    values = {"omega_n": 0.85, "rho_g": 3.0, "chi_g": 1.5, "a_g": 0.2}
    rates = {}
    for name in ("loss_gain", "loss_only", "gain_only"):
        law = get_law(name, bins=K)
        params = law.pack_parameters({k: x for k, x in values.items()
                                      if k in law.used_parameters()})
        y = state(law, params, fab, sts)
        rates[name] = rate(law, params, y, 1e-3 * np.array(v), 0.1 * np.array(v[::-1]))
    both = rates["loss_only"][6:] + rates["gain_only"][6:]
    assert np.allclose(rates["loss_gain"][6:], both, rtol=1e-12, atol=1e-16)
    assert np.all(rates["loss_only"][6:] <= 0.0) and np.all(rates["gain_only"][6:] >= 0.0)
