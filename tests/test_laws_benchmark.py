"""The grid law against the analytic benchmark and the initial rates of docs/theory.md."""

import numpy as np
import pytest
from _laws_helpers import (
    benchmark_exponential,
    drained_stress_rate,
    pos_part_integrals,
    rk4,
    rk4_stress_path,
)

from granfab.config import load_card
from granfab.laws import get_law

ISOTROPIC = {"stress": [1.0, 1.0, 0.0], "Z": 4.0}


@pytest.mark.parametrize("omega", [0.6, 0.8, 1.0])
def test_grid_law_reproduces_the_exponential_benchmark_to_1e6(omega):
    law = get_law("loss_only", bins=7200)
    params = law.pack_parameters({"omega_n": omega})
    y = rk4_stress_path(law, params, law.initial_state(params, ISOTROPIC), drained_stress_rate,
                        0.45, 60)
    Z, a_c, theta_c = law.fabric(y)
    z_ref, a_ref = benchmark_exponential(0.45, omega)
    assert Z / 4.0 == pytest.approx(z_ref, rel=1e-6)
    assert a_c == pytest.approx(a_ref, rel=1e-6)
    assert min(theta_c, np.pi - theta_c) < 1e-9  # the fabric points along the axial (x) axis


def test_one_finite_exponential_step_is_exact():
    """Memoryless PDF: one finite step from eta = 0 to 0.45 equals the integrated rate."""
    law = get_law("loss_only", bins=3600)
    params = law.pack_parameters({"omega_n": 0.8, "x_max": 1.0})
    y0 = law.initial_state(params, ISOTROPIC)
    y1 = np.empty_like(y0)
    dsig = np.array([1.45 / 0.55 - 1.0, 0.0, 0.0])
    assert law.increment_kernel(params, y0, np.zeros(3), dsig, True, 1.0, y1) == 0
    Z, a_c, _ = law.fabric(y1)
    z_ref, a_ref = benchmark_exponential(0.45, 0.8)
    assert Z / 4.0 == pytest.approx(z_ref, rel=1e-6)
    assert a_c == pytest.approx(a_ref, rel=1e-6)
    # with the default x_max the same step is refused loudly
    assert law.increment_kernel(law.pack_parameters({"omega_n": 0.8}), y0, np.zeros(3), dsig,
                                True, 1.0, y1) == 4


def test_benchmark_card_gives_four_significant_figures():
    law, params, y0 = load_card("models/cards/benchmark_exponential_w08.toml").build()
    rate = lambda y: drained_stress_rate(y)  # noqa: E731
    y = rk4_stress_path(law, params, y0, rate, 0.45, 40)
    d = law.derived(params, y)
    assert f"{d['Z'] / 4.0:.4f}" == "0.9080"
    assert f"{d['a_c']:.4f}" == "0.1871"


def test_angular_discretisation_error_falls_with_the_number_of_bins():
    errs = []
    for K in (36, 144, 576):
        law = get_law("loss_only", bins=K)
        params = law.pack_parameters({"omega_n": 0.8})
        y = rk4_stress_path(law, params, law.initial_state(params, ISOTROPIC),
                            drained_stress_rate, 0.45, 30)
        errs.append(abs(law.fabric(y)[1] / benchmark_exponential(0.45, 0.8)[1] - 1.0))
    assert errs[0] > errs[1] > errs[2]
    assert errs[2] < 1e-4


@pytest.mark.parametrize(
    ("omega", "half_width", "dz", "da"),
    [(1.0, 30.0, 0.2180, 0.3910), (0.8, 25.7, 0.1125, 0.2077), (2 / 3, 20.7, 0.0507, 0.0962),
     (4 / 7, 14.5, 0.0153, 0.0297)],
)
@pytest.mark.parametrize("name", ["loss_gain", "loss_gain_2nd", "closed_form"])
def test_initial_loss_rates_match_the_table_and_the_closed_forms(name, omega, half_width, dz,
                                                                  da):
    if name == "closed_form":
        law = get_law("loss_gain_2nd", integration="closed_form")
    else:
        law = get_law(name, bins=3600) if name == "loss_gain" else get_law(name)
    params = law.pack_parameters({"omega_n": omega, "rho_g": 0.0})
    y = law.initial_state(params, ISOTROPIC)
    out = np.empty_like(y)
    # drained start: d sigma_xx = 2 per unit s gives dp = dq = 1, d eta = 1
    assert law.rate_kernel(params, y, np.zeros(3), np.array([2.0, 0.0, 0.0]), True, out) == 0
    if name == "loss_gain":
        th = law.bin_centres
        dZ = out[6:].sum()
        dW = 2.0 * (out[6:] * np.exp(2j * th)).sum()
        lost = th[out[6:] < 0.0]
        exact = np.degrees(np.pi - np.arccos(-1.0 / (2.0 * omega))) / 2.0
        assert exact == pytest.approx(half_width, abs=0.05)
        h = 180.0 / law.bins
        assert np.degrees(lost.max() - np.pi / 2) == pytest.approx(exact, abs=h)
        assert np.degrees(np.pi / 2 - lost.min()) == pytest.approx(exact, abs=h)
    else:
        dZ = out[6]
        dW = 4.0 * (out[7] + 1j * out[8])
    i, j = pos_part_integrals(-1.0, -2.0 * omega, 0.0)
    assert -dZ / 4.0 == pytest.approx(i / (2 * np.pi), rel=1e-4)
    assert dW.real / 4.0 == pytest.approx(-2.0 * j / (2 * np.pi), rel=1e-4)
    assert abs(dW.imag) < 1e-12
    assert -dZ / 4.0 == pytest.approx(dz, abs=6e-5)
    assert dW.real / 4.0 == pytest.approx(da, abs=6e-5)


@pytest.mark.parametrize(("kappa", "Z_ref", "a_ref"), [(0.0, "3.762", "0.115"),
                                                      (0.4, "3.912", "0.043"),
                                                      (None, "4.002", "0.0006")])
def test_section_55_prototype_numbers_from_the_hand_filled_card(kappa, Z_ref, a_ref):
    """The illustrative prototype (docs/theory.md, "Updates"): P(0) = 0.8, rho_g = 5, drained
    biaxial to eta = 0.25 at eps_q = 1e-3 (the losses depend only on the eta path and the gains only
    on the strain path, so a linear eta(eps_q) gives the prototype's hyperbolic-path numbers); kappa
    = 1 is 'gains only'."""
    card = load_card("models/cards/section55_kappa04.toml")
    law, params, y0 = card.build()
    if kappa is None:
        law = get_law("gain_only", bins=law.bins)
        values = {k: v for k, v in card.parameters.items()
                  if k in law.used_parameters()}
        params = law.pack_parameters(values)
        y0 = law.initial_state(params, dict(card.initial, stress=list(card.initial["stress"])))
    else:
        params = params.copy()
        params[law.parameter_names.index("kappa")] = kappa
    p0 = y0[4]

    def dsig(y):  # d sigma/d eps_q on eta = 250 eps_q with sigma_yy held
        eta = (y[3] - y[4]) / (y[3] + y[4])
        return np.array([2.0 * p0 / (1.0 - eta) ** 2 * 250.0, 0.0, 0.0])

    y = rk4(law, params, y0, lambda _: np.array([1.0, -1.0, 0.0]), dsig, True, 1e-3, 40)
    d = law.derived(params, y)
    assert f"{float(d['eta']):.4f}" == "0.2500"
    assert f"{float(d['Z']):.3f}" == Z_ref
    assert f"{float(d['a_c']):.{len(a_ref) - 2}f}" == a_ref
