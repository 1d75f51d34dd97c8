"""The plastic relaxation laws (docs/plastic.md): ``loss_gain_plastic``, ``loss_gain_plastic_2nd``.

Each test drives the rate kernels directly and compares with an independent formula: the plastic
term vanishes for elastic increments and at Z = Z_cs, integrates to the closed forms of
dZ/d eps_q^p = -beta F(Z - Z_cs), changes Z by exactly the scalar law whatever w(theta), puts
its losses where 1/f_n is large, is homogeneous of degree one, and is absent at beta = 0.
"""

import math

import numpy as np
import pytest

from granfab.errors import InputError
from granfab.laws import get_law

BASE = {"P0": 0.6, "omega_n": 0.85, "rho_g": 3.0, "a_g": 0.2, "theta_g": 0.4, "chi_g": 1.7,
        "phi": 0.84, "lbar": 1.5, "R_mean": 0.75, "R2_mean": 0.5833, "K": 4.0e7, "G": 3.0e7}
PLASTIC = {"beta": 2500.0, "Z_cs": 2.8, "G0": 3.0e7}
# an anisotropic, non-coaxial state (stress rotated from the fabric)
STRESS = np.array([1.5e5, 0.9e5, 0.12e5])
Z0, A_C, THETA_C = 3.6, 0.18, 0.3
DEPS = np.array([1.0e-4, -0.6e-4, 0.2e-4])


def _pair(plastic_name, base_name, options=None, **values):
    options = dict(options or {})
    law = get_law(plastic_name, pdf="linear", **options)
    base_options = {k: v for k, v in options.items() if not k.startswith("plastic_")}
    base = get_law(base_name, pdf="linear", **base_options)
    pp = law.pack_parameters({**BASE, **PLASTIC, **values})
    pb = base.pack_parameters({k: v for k, v in {**BASE, **values}.items()
                               if k not in PLASTIC})
    return law, pp, base, pb


def _state(law, params, Z=Z0, a_c=A_C, stress=STRESS):
    return law.initial_state(params, {"stress": list(stress), "Z": Z, "a_c": a_c,
                                      "theta_c": THETA_C})


def _rate(law, params, y, deps, dsig, stress_given=True):
    out = np.empty_like(y)
    st = law.rate_kernel(params, y, np.asarray(deps, float), np.asarray(dsig, float),
                         stress_given, out)
    assert st == 0, law.explain(st, params, y, deps)
    return out


def _elastic(deps, G):
    """Isotropic elastic stress rate with bulk K of BASE and shear G (tensor shear)."""
    K = BASE["K"]
    return np.array([(K + G) * deps[0] + (K - G) * deps[1],
                     (K - G) * deps[0] + (K + G) * deps[1], 2.0 * G * deps[2]])


def _plastic_strain_rate(y, deps, dsig, G0):
    """<n.de - n.ds/(2 G0)>_+ with n the unit stress deviator (independent of the kernels)."""
    n = np.array([0.5 * (y[3] - y[4]), y[5]])
    n /= np.linalg.norm(n)
    de = np.array([0.5 * (deps[0] - deps[1]), deps[2]])
    ds = np.array([0.5 * (dsig[0] - dsig[1]), dsig[2]])
    return max(float(n @ de - n @ ds / (2.0 * G0)), 0.0)


LAWS = [("loss_gain_plastic", "loss_gain", {"bins": 90}), ("loss_gain_plastic_2nd",
                                                           "loss_gain_2nd", {})]


@pytest.mark.parametrize(("name", "base_name", "options"), LAWS)
def test_beta_zero_is_the_stress_driven_law_to_round_off(name, base_name, options):
    """Same parameters, same kernel; only LLVM's inlining of the family's kernel into ours
    may change the last bit (measured: 1e-16 relative)."""
    law, pp, base, pb = _pair(name, base_name, options, beta=0.0)
    y = _state(law, pp)
    for deps, dsig, given in ((DEPS, 0.3 * _elastic(DEPS, 3e7), True), (DEPS, DEPS, False),
                              (-DEPS, np.zeros(3), True)):
        mine = _rate(law, pp, y, deps, dsig, given)
        theirs = _rate(base, pb, y, deps, dsig, given)
        assert np.array_equal(mine[:6], theirs[:6])
        np.testing.assert_allclose(mine, theirs, rtol=1e-14,
                                   atol=1e-14 * np.abs(theirs[6:]).max())


@pytest.mark.parametrize(("name", "base_name", "options"), LAWS)
def test_no_plastic_term_for_elastic_increments_or_at_the_critical_state(name, base_name,
                                                                         options):
    law, pp, base, pb = _pair(name, base_name, options)
    y = _state(law, pp)
    elastic = _elastic(DEPS, PLASTIC["G0"])
    np.testing.assert_allclose(_rate(law, pp, y, DEPS, elastic), _rate(base, pb, y, DEPS,
                                                                       elastic),
                               rtol=1e-12, atol=1e-18)
    soft = 0.2 * elastic  # the stress lags the strain: plastic shear, the term is active
    assert not np.allclose(_rate(law, pp, y, DEPS, soft), _rate(base, pb, y, DEPS, soft),
                           rtol=1e-6, atol=0)
    y_cs = _state(law, pp, Z=PLASTIC["Z_cs"])
    np.testing.assert_allclose(_rate(law, pp, y_cs, DEPS, soft),
                               _rate(base, pb, y_cs, DEPS, soft), rtol=1e-12, atol=1e-18)
    # at an isotropic stress the strain-rate direction stands in for n: still zero if elastic
    y_iso = _state(law, pp, stress=[1e5, 1e5, 0.0])
    np.testing.assert_allclose(_rate(law, pp, y_iso, DEPS, elastic),
                               _rate(base, pb, y_iso, DEPS, elastic), rtol=1e-12, atol=1e-18)


@pytest.mark.parametrize(("name", "base_name", "options"), LAWS)
@pytest.mark.parametrize("weight", ["force", "uniform"])
def test_the_term_changes_Z_by_exactly_the_scalar_law(name, base_name, options, weight):
    law, pp, base, pb = _pair(name, base_name, {**options, "plastic_weight": weight})
    y = _state(law, pp)
    dsig = 0.3 * _elastic(DEPS, 3e7)
    diff = _rate(law, pp, y, DEPS, dsig) - _rate(base, pb, y, DEPS, dsig)
    expected = -PLASTIC["beta"] * (Z0 - PLASTIC["Z_cs"]) ** 2 * _plastic_strain_rate(
        y, DEPS, dsig, PLASTIC["G0"])
    dZ = diff[6:].sum() if name == "loss_gain_plastic" else diff[6]
    assert expected < 0
    assert dZ == pytest.approx(expected, rel=1e-12)


def test_grid_losses_go_where_the_mean_normal_force_is_small():
    """dN^p_k / N_k ~ w_k ~ z_k / g_k, g = p + 2 omega_n n.s.n (omega_n closure)."""
    law, pp, base, pb = _pair("loss_gain_plastic", "loss_gain", {"bins": 90})
    y = _state(law, pp)
    dsig = 0.3 * _elastic(DEPS, 3e7)
    diff = (_rate(law, pp, y, DEPS, dsig) - _rate(base, pb, y, DEPS, dsig))[6:]
    z = y[6:]
    th = law.bin_centres
    d, sxy = 0.5 * (STRESS[0] - STRESS[1]), STRESS[2]
    g = 0.5 * (STRESS[0] + STRESS[1]) + 2 * BASE["omega_n"] * (d * np.cos(2 * th)
                                                              + sxy * np.sin(2 * th))
    w = (z / g) / (np.sum(z * z / g) / z.sum())
    assert np.sum(z * w) == pytest.approx(z.sum(), rel=1e-12)  # <w>_N = 1
    np.testing.assert_allclose(diff / z, diff.sum() / z.sum() * w, rtol=1e-10)
    assert w.max() / w.min() > 1.5  # the weight really is anisotropic at this state


def test_second_order_fabric_change_matches_a_fine_grid():
    """Trapezoid moments of the 2nd-order form against the projection of a 2000-bin grid."""
    grid, pg, _, _ = _pair("loss_gain_plastic", "loss_gain", {"bins": 2000}, rho_g=0.0, P0=0.0)
    sec, ps, _, _ = _pair("loss_gain_plastic_2nd", "loss_gain_2nd", rho_g=0.0, P0=0.0)
    dsig = 0.3 * _elastic(DEPS, 3e7)
    yg = _state(grid, pg)
    ys = _state(sec, ps)
    rg = _rate(grid, pg, yg, DEPS, dsig)
    rs = _rate(sec, ps, ys, DEPS, dsig)
    zg = yg[6:]
    e = np.exp(2j * grid.bin_centres)
    Zg = zg.sum()
    w_dot = 2 * np.sum(rg[6:] * e)
    dZ = rg[6:].sum()
    da = (w_dot - (2 * np.sum(zg * e) / Zg) * dZ) / Zg
    assert rs[6] == pytest.approx(dZ, rel=1e-12)
    assert abs(da) > 1e-3 * abs(dZ)
    assert rs[7] == pytest.approx(da.real, rel=1e-5)
    assert rs[8] == pytest.approx(da.imag, rel=1e-5)


def _integrate(law, params, y, deps, dsig, n):
    """Classical RK4 on the rate kernel, unit pseudo-time steps (stress_given)."""
    for _ in range(n):
        k1 = _rate(law, params, y, deps, dsig)
        k2 = _rate(law, params, y + 0.5 * k1, deps, dsig)
        k3 = _rate(law, params, y + 0.5 * k2, deps, dsig)
        k4 = _rate(law, params, y + k3, deps, dsig)
        y = y + (k1 + 2 * k2 + 2 * k3 + k4) / 6.0
    return y


@pytest.mark.parametrize(("name", "base_name", "options"), LAWS)
@pytest.mark.parametrize("form", ["square", "linear"])
def test_constant_plastic_strain_rate_integrates_to_the_closed_form(name, base_name, options,
                                                                    form):
    """Losses and gains off, stress held: d eps_q^p = d eps_q, and
    square: Z - Z_cs = (Z0 - Z_cs) / (1 + beta (Z0 - Z_cs) eps);  linear: ~ exp(-beta eps)."""
    beta = 2500.0 if form == "square" else 2000.0
    law, pp, _, _ = _pair(name, base_name, {**options, "plastic_form": form}, P0=0.0,
                          rho_g=0.0, beta=beta)
    y0 = _state(law, pp, stress=[1.5e5, 0.9e5, 0.0])  # coaxial with the strain rate
    deps = np.array([2.0e-5, -2.0e-5, 0.0])  # pure shear: d eps_q = 2e-5 per unit s
    n = 50
    y = _integrate(law, pp, y0, deps, np.zeros(3), n)
    Z = y[6:].sum() if name == "loss_gain_plastic" else y[6]
    x0 = Z0 - PLASTIC["Z_cs"]
    eps = n * 2.0e-5
    closed = x0 / (1 + beta * x0 * eps) if form == "square" else x0 * math.exp(-beta * eps)
    assert Z - PLASTIC["Z_cs"] == pytest.approx(closed, rel=1e-7)
    assert abs(closed - x0) > 0.3 * x0  # a large change, not a linearised one


@pytest.mark.parametrize(("name", "base_name", "options"), LAWS)
def test_rate_is_homogeneous_of_degree_one_and_not_odd(name, base_name, options):
    law, pp, _, _ = _pair(name, base_name, options)
    y = _state(law, pp)
    dsig = 0.3 * _elastic(DEPS, 3e7)
    r = _rate(law, pp, y, DEPS, dsig)
    for lam in (0.37, 3.1, 1e3):
        np.testing.assert_allclose(_rate(law, pp, y, lam * DEPS, lam * dsig), lam * r,
                                   rtol=1e-12, atol=1e-20)
    r_back = _rate(law, pp, y, -DEPS, -dsig)  # unloading: no plastic shear, other losses
    assert not np.allclose(r_back[6:], -r[6:], rtol=1e-3, atol=0)


def test_options_and_parameters_are_checked_and_documented():
    with pytest.raises(InputError, match="plastic_form"):
        get_law("loss_gain_plastic", plastic_form="cubic")
    with pytest.raises(InputError, match="plastic_weight"):
        get_law("loss_gain_plastic_2nd", plastic_weight="random")
    law = get_law("loss_gain_plastic_2nd", pdf="linear")
    with pytest.raises(InputError, match="beta"):
        law.pack_parameters({"beta": -1.0})
    with pytest.raises(InputError, match="G0"):
        law.pack_parameters({"G0": 0.0})
    p = law.pack_parameters({"beta": 7.0, "Z_cs": 2.5, "G0": 1e8, "P0": 0.5})
    assert law.unpack_parameters(p)["beta"] == 7.0
    assert p[law.parameter_slot("Z_cs")] == 2.5  # each parameter sits where its slot says
    # the family's whole vector comes first, unchanged, so its kernels read it in place
    family = get_law("loss_gain_2nd", pdf="linear").pack_parameters({"P0": 0.5})
    np.testing.assert_array_equal(p[:family.size], family)
    assert min(law.parameter_slot(n) for n in ("beta", "Z_cs", "G0")) == family.size
    assert law.derived(p, _state(law, p))["Z"] == pytest.approx(Z0)


def test_peer_card_holds_the_theory_magnitudes():
    """models/cards/peer_plastic_2nd.toml carries the peer-run values of docs/plastic.md."""
    from granfab.config import load_card

    law, params, y0 = load_card("models/cards/peer_plastic_2nd.toml").build()
    pr = law.unpack_parameters(params)
    p0 = 0.5 * (y0[3] + y0[4])
    assert law.name == "loss_gain_plastic_2nd"
    assert (pr["beta"], pr["Z_cs"], pr["P0"], pr["chi_g"]) == (3.1e3, 2.79, 0.67, 1.9)
    assert pr["G0"] / p0 == pytest.approx(1700.0)


@pytest.mark.parametrize(("name", "base_name", "options"), LAWS)
def test_compiled_outputs_read_the_plastic_layout(name, base_name, options):
    law, pp, _, _ = _pair(name, base_name, options)
    y = _state(law, pp)
    out = np.empty(len(law.output_kernel_names))
    assert law.output_kernel(pp, y, out) == 0
    got = dict(zip(law.output_kernel_names, out, strict=True))
    assert got["Z"] == pytest.approx(Z0, rel=1e-12)
    assert got["a_c"] == pytest.approx(A_C, rel=1e-9)


def test_step_hint_caps_the_plastic_relative_loss_at_x_max():
    """Stress held, so the family's own hint is loose (only the area term): the plastic
    relative loss of the most affected bin over the hinted step is exactly x_max."""
    law, pp, base, pb = _pair("loss_gain_plastic", "loss_gain", {"bins": 90})
    y = _state(law, pp)
    hold = np.zeros(3)
    ds = law.max_step_kernel(pp, y, DEPS, hold, True)
    assert ds < base.max_step_kernel(pb, y, DEPS, hold, True)
    plastic = (_rate(law, pp, y, DEPS, hold) - _rate(base, pb, y, DEPS, hold))[6:]
    x_max = law.unpack_parameters(pp)["x_max"]
    assert ds * np.max(-plastic / y[6:]) == pytest.approx(x_max, rel=1e-12)
    sec, ps, _, _ = _pair("loss_gain_plastic_2nd", "loss_gain_2nd")
    assert sec.max_step_kernel(ps, _state(sec, ps), DEPS, hold, True) == pytest.approx(ds,
                                                                                     rel=1e-2)
