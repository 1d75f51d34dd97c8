"""The second-order variant against the grid law: equal to first order, different later.

Both start from the same second-order fabric, so their rates agree exactly at the start and the
difference of the changes grows like the square of the loading (relative difference ~ eta).
The difference at larger loading (the cos 4theta content the projection throws away,
docs/theory.md, "Updates") is printed and recorded in the test report, not asserted away.
"""

import numpy as np
import pytest
from _laws_helpers import drained_stress_rate, rk4

from granfab.laws import get_law

VALUES = {"omega_n": 0.8, "rho_g": 5.0, "chi_g": 1.0}
START = {"stress": [1.0, 1.0, 0.0], "Z": 4.0, "a_c": 0.05, "theta_c": 0.0}
DEPS_PER_ETA = np.array([2e-3, -2e-3, 0.0])  # isochoric shear accompanying the stress path


def _run(name, eta_end, n):
    law = get_law(name, bins=360) if name == "loss_gain" else get_law(name)
    params = law.pack_parameters(VALUES)
    y = rk4(law, params, law.initial_state(params, START), lambda _: DEPS_PER_ETA,
            drained_stress_rate, True, eta_end, n)
    d = law.derived(params, y)
    return float(d["Z"]), float(d["a_c"])


def _relative_differences(eta):
    zg, ag = _run("loss_gain", eta, 20)
    z2, a2 = _run("loss_gain_2nd", eta, 20)
    return abs(z2 - zg) / abs(zg - 4.0), abs(a2 - ag) / abs(ag - 0.05), (zg, ag, z2, a2)


def test_second_order_variant_agrees_to_first_order(record_property):
    small = [_relative_differences(e)[:2] for e in (0.02, 0.005)]
    # the relative difference of the changes falls in proportion to the loading
    for k in range(2):
        assert small[0][k] < 0.02
        assert small[1][k] < 0.4 * small[0][k]
    record_property("second_order_rel_diff_eta_0.02", small[0])
    record_property("second_order_rel_diff_eta_0.005", small[1])


def test_second_order_difference_at_large_loading_is_reported(record_property, capsys):
    dz, da, (zg, ag, z2, a2) = _relative_differences(0.45)
    with capsys.disabled():
        print(f"\n[loss_gain_2nd vs loss_gain at eta = 0.45] grid Z = {zg:.5f}, a_c = {ag:.5f}; "
              f"2nd-order Z = {z2:.5f}, a_c = {a2:.5f}; relative difference of the changes: "
              f"dZ {dz:.3%}, da_c {da:.3%}")
    record_property("second_order_eta_0.45", {"grid": (zg, ag), "second_order": (z2, a2),
                                               "rel_diff_dZ": dz, "rel_diff_da_c": da})
    assert zg < 4.0 and z2 < 4.0 and ag > 0.05 and a2 > 0.05  # both lose lateral contacts
    assert dz > 1e-4 or da > 1e-4  # the projection does change the result at large loading


@pytest.mark.parametrize("closure", ["omega_n", "kappa"])
@pytest.mark.parametrize("s_f", [0.0, 0.5])
def test_second_order_rates_equal_the_grid_at_a_second_order_state(closure, s_f):
    """At a state the grid can hold exactly (a second-order density), both laws integrate the
    same directional rates; the grid's midpoint rule with 8000 bins is the reference."""
    values = {"rho_g": 2.0, "a_g": 0.3, "theta_g": 0.7, "chi_g": 1.3, "s_f": s_f,
              "P0_slope": 0.5, **({"omega_n": 0.8} if closure == "omega_n" else {"kappa": 0.3})}
    init = {"stress": [1.4, 0.8, 0.2], "Z": 4.0, "a_c": 0.25, "theta_c": 0.4}
    deps = np.array([1e-3, -7e-4, 3e-4])
    dsig = np.array([0.3, -0.1, 0.05])
    rates = {}
    for name in ("loss_gain", "loss_gain_2nd"):
        law = get_law(name, bins=8000, closure=closure) if name == "loss_gain" else \
            get_law(name, closure=closure)
        params = law.pack_parameters(values)
        y = law.initial_state(params, init)
        out = np.empty_like(y)
        assert law.rate_kernel(params, y, deps, dsig, True, out) == 0
        if name == "loss_gain":
            e = np.exp(2j * law.bin_centres)
            dZ, dW = out[6:].sum(), 2 * (out[6:] * e).sum()
        else:
            Z = y[6]
            dZ = out[6]
            dW = out[6] * (y[7] + 1j * y[8]) + Z * (out[7] + 1j * out[8])
        rates[name] = (dZ, dW)
    (zg, wg), (z2, w2) = rates["loss_gain"], rates["loss_gain_2nd"]
    assert z2 == pytest.approx(zg, rel=1e-6)
    assert abs(w2 - wg) < 1e-6 * abs(wg)


def test_closed_form_integration_equals_quadrature_where_a_n_vanishes():
    """Isotropic stress and fabric: a_n = 0, so theory's closed forms are exact there."""
    values = {"omega_n": 0.8, "rho_g": 2.0, "a_g": 0.3, "theta_g": 0.7, "chi_g": 1.3}
    rates = []
    for integration in ("quadrature", "closed_form"):
        law = get_law("loss_gain_2nd", integration=integration)
        params = law.pack_parameters(values)
        y = law.initial_state(params, {"stress": [1.0, 1.0, 0.0], "Z": 4.0})
        out = np.empty_like(y)
        assert law.rate_kernel(params, y, np.array([1e-3, -7e-4, 3e-4]),
                               np.array([0.3, -0.1, 0.05]), True, out) == 0
        rates.append(out[6:9].copy())
    np.testing.assert_allclose(rates[1], rates[0], rtol=1e-9)
    with pytest.raises(Exception, match="s_f"):
        get_law("loss_gain_2nd", integration="closed_form").pack_parameters({"s_f": 0.5})


def test_grid_projected_every_step_follows_the_second_order_law():
    """project_second_order keeps the grid in second-order form, which is what loss_gain_2nd
    integrates: the two trajectories coincide (to the angular quadrature)."""
    finals = []
    for name in ("loss_gain", "loss_gain_2nd"):
        law = get_law(name, bins=2000, project_second_order=True) if name == "loss_gain" \
            else get_law(name)
        params = law.pack_parameters(VALUES)
        y = rk4(law, params, law.initial_state(params, START), lambda _: DEPS_PER_ETA,
                drained_stress_rate, True, 0.45, 20)
        d = law.derived(params, y)
        finals.append((float(d["Z"]), float(d["a_c"])))
        if name == "loss_gain":  # no harmonic beyond the second is ever created
            z = y[6:]
            h4 = abs((z * np.exp(4j * law.bin_centres)).sum()) / z.sum()
            assert h4 < 1e-12
    (zg, ag), (z2, a2) = finals
    assert z2 == pytest.approx(zg, rel=1e-6)
    assert a2 == pytest.approx(ag, rel=1e-5)
