"""Finite steps, step limits, loud failures with explanations, and the gap reservoir."""

import numpy as np
import pytest
from _laws_helpers import drained_stress_rate, rk4, rk4_stress_path
from granfab_models._lossgain_core import LossGainStatus

from granfab.laws import LawStatus, get_law

ISOTROPIC = {"stress": [1.0, 1.0, 0.0], "Z": 4.0}


@pytest.mark.parametrize(("pdf", "values"), [("exponential", {}), ("linear", {"P0": 0.7}),
                                             ("power_exp", {"pdf_alpha": 0.2})])
@pytest.mark.parametrize("closure", ["omega_n", "kappa"])
def test_max_step_hint_keeps_the_finite_step_within_x_max(pdf, values, closure):
    law = get_law("loss_gain", bins=72, pdf=pdf, closure=closure)
    params = law.pack_parameters({**values, "x_max": 0.02, "rho_g": 1.0,
                                  **({"omega_n": 0.9} if closure == "omega_n" else {})})
    y = law.initial_state(params, {"stress": [1.3, 0.9, 0.05], "Z": 4.0, "a_c": 0.1})
    deps = np.array([1e-3, -4e-4, 0.0])
    dsig = np.array([0.5, 0.0, 0.02])
    ds = law.max_step_kernel(params, y, deps, dsig, True)
    assert 0.0 < ds < np.inf
    y1 = np.empty_like(y)
    assert law.increment_kernel(params, y, deps, dsig, True, 0.9 * ds, y1) == 0
    assert law.increment_kernel(params, y, deps, dsig, True, 2.0 * ds, y1) == \
        LossGainStatus.INCREMENT_BEYOND_PDF_VALIDITY
    if pdf == "power_exp":  # P(0) is infinite: the rate uses the secant C_P(x_ref)/x_ref
        return
    # a small finite step agrees with the rate to first order
    out = np.empty_like(y)
    assert law.rate_kernel(params, y, deps, dsig, True, out) == 0
    h = 1e-3 * ds
    assert law.increment_kernel(params, y, deps, dsig, True, h, y1) == 0
    np.testing.assert_allclose((y1 - y)[6:] / h, out[6:], rtol=2e-2, atol=1e-6 * abs(out).max())


def test_no_loss_no_limit():
    law = get_law("loss_gain_2nd")
    params = law.pack_parameters({})
    y = law.initial_state(params, ISOTROPIC)
    # isotropic compression raising T everywhere: nothing is lost, no step limit
    assert law.max_step_kernel(params, y, np.zeros(3), np.array([1.0, 1.0, 0.0]), True) == np.inf


@pytest.mark.parametrize("name", ["loss_only", "loss_gain_2nd"])
def test_beyond_the_resiliency_threshold_the_law_stops_and_says_why(name):
    law = get_law(name, bins=72) if name == "loss_only" else get_law(name)
    params = law.pack_parameters({"omega_n": 0.8, **({"rho_g": 0.0} if name != "loss_only"
                                                      else {})})
    # drained loading to eta = 0.6 is fine (threshold 1/(2 omega_n) = 0.625) ...
    y = rk4_stress_path(law, params, law.initial_state(params, ISOTROPIC), drained_stress_rate,
                        0.6, 40)
    # ... at eta = 0.64 the lateral directions would need negative normal forces
    y[3] = 1.64 / 0.36
    out = np.empty_like(y)
    status = law.rate_kernel(params, y, np.zeros(3), np.array([1.0, 0.0, 0.0]), True, out)
    assert status == LossGainStatus.NORMAL_FORCE_NOT_POSITIVE
    msg = law.explain(status, params, y, np.zeros(3))
    assert name in msg and "eta = 0.64" in msg and "omega_n = 0.8" in msg


def test_invalid_states_are_explained_with_the_quantity():
    law = get_law("loss_gain", bins=12)
    params = law.pack_parameters({})
    y = law.initial_state(params, ISOTROPIC)
    y[6 + 5] = -0.01
    out = np.empty_like(y)
    status = law.rate_kernel(params, y, np.array([1e-3, 0, 0]), np.zeros(3), False, out)
    assert status == LossGainStatus.NEGATIVE_CONTACT_DENSITY
    assert "z_005 = -0.01" in law.explain(status, params, y, np.zeros(3))
    y = law.initial_state(params, ISOTROPIC)
    y[6] = np.nan
    status = law.rate_kernel(params, y, np.array([1e-3, 0, 0]), np.zeros(3), False, out)
    assert status == LawStatus.NON_FINITE
    law2 = get_law("loss_gain_2nd")
    p2 = law2.pack_parameters({})
    y2 = law2.initial_state(p2, ISOTROPIC)
    y2[7] = 1.2
    status = law2.rate_kernel(p2, y2, np.array([1e-3, 0, 0]), np.zeros(3), False, np.empty(9))
    assert status == LossGainStatus.ANISOTROPY_OUT_OF_RANGE
    assert "a_c = 1.2" in law2.explain(status, p2, y2, np.zeros(3))


def _cycle(reservoir):
    """Drained loading to eta = 0.3 with lateral extension, then unloading back to eta = 0.1."""
    law = get_law("loss_gain", bins=72, reservoir=reservoir)
    params = law.pack_parameters({"omega_n": 0.9, "rho_g": 1.0, "chi_g": 1.0,
                                  **({"reservoir_gap": 1e-3} if reservoir else {})})
    y = law.initial_state(params, ISOTROPIC)
    deps = np.array([1e-3, -1e-3, 0.0])  # per unit eta: axial shortening, lateral extension

    def run(y, sign, eta_span, n=60):
        return rk4(law, params, y, lambda _: sign * deps,
                   lambda yy: sign * drained_stress_rate(yy), True, eta_span, n)

    loaded = run(y, 1.0, 0.3)
    unloaded = run(loaded, -1.0, 0.2)
    lateral = np.abs(law.bin_centres - np.pi / 2) < np.radians(20)
    z = slice(6, 6 + 72)
    return (law.fabric(loaded)[0], law.fabric(unloaded)[0],
            (unloaded[z] - loaded[z])[lateral].sum())


def test_the_reservoir_returns_recently_lost_lateral_contacts_first_on_reversal():
    Z_load, Z_unload, lateral_regain = _cycle(reservoir=True)
    Z_load0, Z_unload0, lateral_regain0 = _cycle(reservoir=False)
    assert Z_load < 4.0 and Z_load0 < 4.0
    # without a reservoir unloading regains little; with one, lost lateral contacts come back
    assert lateral_regain > 5.0 * max(lateral_regain0, 1e-12)
    assert Z_unload - Z_load > Z_unload0 - Z_load0
    assert Z_unload <= 4.0 + 1e-12  # no more contacts than before loading


@pytest.mark.parametrize("name", ["loss_gain", "loss_gain_2nd", "loss_only"])
def test_compiled_outputs_equal_the_derived_outputs(name):
    law = get_law(name)
    params = law.pack_parameters({})
    y = law.initial_state(params, {"stress": [1.4, 0.9, 0.1], "Z": 3.7, "a_c": 0.3,
                                   "theta_c": 2.9})
    out = np.empty(len(law.output_kernel_names))
    assert law.output_kernel(params, y, out) == 0
    d = law.derived(params, y)
    for k, key in enumerate(law.output_kernel_names):
        assert out[k] == pytest.approx(float(d[key]), rel=1e-12, abs=1e-14), key


def test_closed_form_refuses_a_normal_force_anisotropy_beyond_one():
    law = get_law("loss_gain_2nd", integration="closed_form")
    params = law.pack_parameters({"omega_n": 1.0})
    # eta = 0.6 on an isotropic fabric: a_n = 2 omega_n eta = 1.2 > 1
    y = law.initial_state(params, {"stress": [1.6, 0.4, 0.0], "Z": 4.0})
    status = law.rate_kernel(params, y, np.zeros(3), np.array([0.1, 0.0, 0.0]), True,
                             np.empty(9))
    assert status == LossGainStatus.ANISOTROPY_OUT_OF_RANGE
    assert "a_n = 1.2" in law.explain(status, params, y, np.zeros(3))


@pytest.mark.parametrize(("pdf", "closure", "values"),
                         [("exponential", "omega_n", {"omega_n": 0.8}),
                          ("linear", "kappa", {"P0": 0.7, "kappa": 0.3}),
                          ("power_exp", "omega_n", {"pdf_alpha": 0.1, "omega_n": 0.9})])
def test_second_order_finite_step_is_the_projected_grid_step(pdf, closure, values):
    """loss_gain_2nd's increment = the grid's increment projected on the second-order form."""
    vals = {**values, "rho_g": 2.0, "a_g": 0.2, "theta_g": 0.5, "x_max": 1.0}
    init = {"stress": [1.3, 0.85, 0.1], "Z": 4.0, "a_c": 0.15, "theta_c": 0.2}
    deps = np.array([1e-3, -6e-4, 2e-4])
    dsig = np.array([0.25, -0.02, 0.04])
    out = {}
    for name in ("loss_gain", "loss_gain_2nd"):
        law = get_law(name, bins=4000, project_second_order=True, pdf=pdf, closure=closure) \
            if name == "loss_gain" else get_law(name, pdf=pdf, closure=closure)
        params = law.pack_parameters(vals)
        y = law.initial_state(params, init)
        y1 = np.empty_like(y)
        assert law.increment_kernel(params, y, deps, dsig, True, 1.0, y1) == 0
        out[name] = law.derived(params, y1)
    # power law: lambda ~ x^(1 - alpha) is not smooth at the ends of the loss arc, which costs
    # the Romberg rule accuracy (1e-5 relative for alpha = 0.1)
    rel = 3e-5 if pdf == "power_exp" else 2e-6
    for key in ("Z", "a_c", "theta_c"):
        assert float(out["loss_gain_2nd"][key]) == pytest.approx(float(out["loss_gain"][key]),
                                                                 rel=rel)


def test_second_order_finite_step_limits_and_first_order_agreement():
    law = get_law("loss_gain_2nd")
    params = law.pack_parameters({"omega_n": 0.9, "rho_g": 1.0, "x_max": 0.02})
    y = law.initial_state(params, {"stress": [1.3, 0.9, 0.05], "Z": 4.0, "a_c": 0.1})
    deps = np.array([1e-3, -4e-4, 0.0])
    dsig = np.array([0.5, 0.0, 0.02])
    ds = law.max_step_kernel(params, y, deps, dsig, True)
    y1 = np.empty_like(y)
    assert law.increment_kernel(params, y, deps, dsig, True, 0.9 * ds, y1) == 0
    assert law.increment_kernel(params, y, deps, dsig, True, 2.0 * ds, y1) == \
        LossGainStatus.INCREMENT_BEYOND_PDF_VALIDITY
    out = np.empty_like(y)
    assert law.rate_kernel(params, y, deps, dsig, True, out) == 0
    h = 1e-4 * ds
    assert law.increment_kernel(params, y, deps, dsig, True, h, y1) == 0
    np.testing.assert_allclose((y1 - y)[6:] / h, out[6:], rtol=1e-3)
