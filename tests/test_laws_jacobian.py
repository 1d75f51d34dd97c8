"""Every analytic Jacobian (and tangent) equals central finite differences of the rate kernel."""

import numpy as np
import pytest

from granfab.laws import get_law

K = 24

CASES = [
    ("frozen", {}, {"K": 3.0, "G": 2.0}, True),
    ("loss_gain", {"bins": K}, {"omega_n": 0.85, "rho_g": 3.0}, True),
    ("loss_gain", {"bins": K}, {"omega_n": 0.7, "s_f": 0.6, "P0_slope": 0.8, "rho_g": 1.0}, True),
    ("loss_gain", {"bins": K, "stiffness": "hs", "pdf": "linear"},
     {"P0": 0.6, "omega_n": 0.9, "k_n": 1e3, "k_t": 5e2, "beta_K": 0.5, "beta_G": 0.3}, False),
    ("loss_gain", {"bins": K, "reservoir": True}, {"omega_n": 0.8, "rho_g": 2.0,
                                                  "reservoir_gap": 0.01}, True),
    ("loss_gain", {"bins": K, "project_second_order": True, "stiffness": "hs"},
     {"omega_n": 0.8, "s_f": 0.3, "k_n": 1e3}, False),
    ("loss_only", {"bins": K}, {"omega_n": 1.0}, True),
    ("loss_gain_2nd", {}, {"omega_n": 0.85, "rho_g": 3.0}, True),
    ("loss_gain_2nd", {}, {"omega_n": 0.7, "s_f": 0.6, "P0_slope": 0.8, "rho_g": 1.0}, True),
    ("loss_gain_2nd", {"stiffness": "hs", "pdf": "linear"},
     {"P0": 0.6, "omega_n": 0.9, "k_n": 1e3, "k_t": 5e2, "beta_K": 0.5, "beta_G": 0.3}, False),
]


def _state(law, params):
    init = {"stress": [1.3, 0.8, 0.15], "Z": 4.0, "a_c": 0.2, "theta_c": 0.3}
    if getattr(law, "reservoir", False):
        init["reservoir"] = 0.1
    return law.initial_state(params, init)


def _rate(law, params, y, deps, dsig, given):
    out = np.empty_like(y)
    assert law.rate_kernel(params, y, deps, dsig, given, out) == 0
    return out


@pytest.mark.parametrize(("name", "options", "values", "given"), CASES)
def test_jacobian_equals_central_differences(name, options, values, given):
    law = get_law(name, **options)
    params = law.pack_parameters(values)
    y = _state(law, params)
    deps = np.array([1e-3, -6e-4, 2e-4])
    dsig = np.array([0.2, -0.05, 0.03])
    jac = law.jacobian_kernel
    assert jac is not None
    J = np.empty((law.n_state, law.n_state))
    assert jac(params, y, deps, dsig, given, J) == 0
    Jfd = np.empty_like(J)
    for j in range(law.n_state):
        h = 1e-6 * max(abs(y[j]), 1e-2)
        e = np.zeros_like(y)
        e[j] = h
        Jfd[:, j] = (_rate(law, params, y + e, deps, dsig, given)
                     - _rate(law, params, y - e, deps, dsig, given)) / (2 * h)
    scale = np.abs(Jfd).max()
    if name == "frozen":  # the structure is fixed and the stress rate state-free: J = 0
        assert scale == 0.0 and np.all(J == 0.0)
        return
    assert scale > 0.0
    # loss_gain_2nd integrates the derivative integrand (more peaked, ~1/T^2) with the same
    # 33-node rule as the rate: its quadrature error is ~1e-5 (with 257 nodes both agree to 1e-6)
    rtol = 1e-4 if name == "loss_gain_2nd" else 1e-5
    np.testing.assert_allclose(J, Jfd, rtol=rtol, atol=1e-7 * scale)


@pytest.mark.parametrize(("name", "stiffness"), [("frozen", None), ("loss_gain", "hs"),
                                                ("loss_gain_2nd", "hs"),
                                                ("loss_gain", "hs_fabric"),
                                                ("loss_gain_2nd", "hs_fabric")])
def test_tangent_equals_the_stress_rate_derivative(name, stiffness):
    law = get_law(name, stiffness=stiffness) if name != "frozen" else get_law(name)
    params = law.pack_parameters({"k_n": 1e6} if name != "frozen" else {"K": 3.0, "G": 2.0})
    y = _state(law, params)
    D = np.empty((3, 3))
    assert law.tangent_kernel(params, y, np.array([1e-3, 0, 0]), D) == 0
    for j in range(3):
        e = np.zeros(3)
        e[j] = 1e-6
        col = (_rate(law, params, y, e, np.zeros(3), False)[3:6]
               - _rate(law, params, y, -e, np.zeros(3), False)[3:6]) / 2e-6
        np.testing.assert_allclose(D[:, j], col, rtol=1e-8)


def test_kappa_closure_has_no_analytic_jacobian_so_the_driver_uses_differences():
    assert get_law("loss_gain", closure="kappa").jacobian_kernel is None
    assert get_law("loss_gain_2nd", closure="kappa").jacobian_kernel is None
    assert get_law("loss_gain_2nd", integration="closed_form").jacobian_kernel is None


def test_fabric_tangent_reduces_to_the_isotropic_hs_moduli_at_an_isotropic_fabric():
    D = {}
    for stiffness in ("hs", "hs_fabric"):
        law = get_law("loss_gain_2nd", stiffness=stiffness)
        params = law.pack_parameters({"k_n": 1e9, "k_t": 4e8})
        y = law.initial_state(params, {"stress": [1e5, 1e5, 0.0], "Z": 4.0})
        D[stiffness] = np.empty((3, 3))
        assert law.tangent_kernel(params, y, np.zeros(3), D[stiffness]) == 0
        y = law.initial_state(params, {"stress": [1e5, 1e5, 0.0], "Z": 4.0, "a_c": 0.3})
        D[stiffness + "_aniso"] = np.empty((3, 3))
        law.tangent_kernel(params, y, np.zeros(3), D[stiffness + "_aniso"])
    np.testing.assert_allclose(D["hs_fabric"], D["hs"], rtol=1e-12, atol=1e-9 * D["hs"].max())
    # an anisotropic fabric (major direction x) stiffens the xx response
    assert D["hs_fabric_aniso"][0, 0] > D["hs_aniso"][0, 0]
    assert get_law("loss_gain", stiffness="hs_fabric").jacobian_kernel is None
