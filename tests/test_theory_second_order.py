"""Second-order rates, the initial-rate table and the benchmark (docs/theory.md), against the
documented numbers, a numpy reference integrator on a fine angular grid and direct quadrature."""

import math

import numpy as np
import pytest

from granfab.theory import second_order as so

ETA = 0.45


@pytest.mark.parametrize(("omega", "z_ratio", "a_c"),
                         [(0.6, 0.9798, 0.0399), (0.8, 0.9080, 0.1871), (1.0, 0.8216, 0.3894)])
def test_benchmark_numbers_of_theory(omega, z_ratio, a_c):
    zr, ac = so.benchmark_drained_biaxial(ETA, omega)
    assert zr == pytest.approx(z_ratio, abs=6e-5)
    assert ac == pytest.approx(a_c, abs=6e-5)


def _grid_reference(omega, eta_end, K=3600, steps=400):
    """Numpy integrator of the grid rate law dN_k = N_k <d ln T_k>_- (exponential PDF, P0 = 1),
    drained biaxial from an isotropic state (p = 1/(1-eta), q = eta p), RK2 in eta."""
    phi = (np.arange(K) + 0.5) * 2 * np.pi / K  # phi = 2 theta, uniform bins
    N = np.ones(K)

    def rate(N, eta):
        p = 1.0 / (1.0 - eta)
        dp = p * p  # d p / d eta
        dq = p + eta * dp
        T = p + 2 * omega * eta * p * np.cos(phi)
        r = (dp + 2 * omega * dq * np.cos(phi)) / T
        return N * np.minimum(r, 0.0)

    etas = np.linspace(0.0, eta_end, steps + 1)
    for e0, e1 in zip(etas[:-1], etas[1:]):
        h = e1 - e0
        k1 = rate(N, e0)
        k2 = rate(N + h * k1, e1)
        N = N + 0.5 * h * (k1 + k2)
    z_ratio = N.mean()
    a_c = 2 * (N * np.cos(phi)).mean() / z_ratio
    return z_ratio, a_c


@pytest.mark.parametrize("omega", [0.6, 0.8, 1.0])
def test_benchmark_against_a_grid_integration(omega):
    zr, ac = so.benchmark_drained_biaxial(ETA, omega)
    zg, ag = _grid_reference(omega, ETA)
    assert zg == pytest.approx(zr, abs=2e-6)
    assert ag == pytest.approx(ac, abs=2e-6)


TABLE = [  # kappa, half-width [deg], dZ_L/(Z P0 deta), da_c/(P0 deta)  (docs/theory.md)
    (0.0, 30.0, 0.2180, 0.3910),
    (0.25, 25.7, 0.1125, 0.2077),
    (0.5, 20.7, 0.0507, 0.0962),
    (0.75, 14.5, 0.0153, 0.0297),
    (1.0, 0.0, 0.0, 0.0),
]


@pytest.mark.parametrize(("kappa", "half_deg", "dz", "dac"), TABLE)
def test_initial_rate_table(kappa, half_deg, dz, dac):
    half, rz, rac = so.initial_loss_rates(1.0 / (1.0 + kappa))
    assert math.degrees(half) == pytest.approx(half_deg, abs=0.05)
    assert rz == pytest.approx(dz, abs=1e-4)
    assert rac == pytest.approx(dac, abs=1e-4)


def _random_inputs(rng):
    Z = rng.uniform(3.0, 5.0)
    a_c = rng.uniform(-0.4, 0.4)
    th_c = rng.uniform(0, np.pi)
    p = rng.uniform(0.5, 2.0)
    snd, snxy = rng.uniform(-0.3, 0.3, 2) * p
    dp, dsnd, dsnxy = rng.normal(size=3)
    depsv, de_d, de_xy = rng.normal(size=3) * 0.05
    P0 = rng.uniform(0.3, 1.0)
    a_n, th_n = rng.uniform(-0.4, 0.4), rng.uniform(0, np.pi)
    rho, a_g, th_g = rng.uniform(1, 6), rng.uniform(-0.5, 0.5), rng.uniform(0, np.pi)
    chi, lod = rng.uniform(0.5, 2.0), rng.uniform(0.9, 1.1)
    return [Z, a_c, th_c, p, snd, snxy, dp, dsnd, dsnxy, depsv, de_d, de_xy, P0, a_n, th_n,
            rho, a_g, th_g, chi, lod]


def _quadrature_rates(x, K=200_000):
    """The defining integrals of derive_second_order, by the midpoint rule on theta."""
    (Z, a_c, th_c, p, snd, snxy, dp, dsnd, dsnxy, depsv, de_d, de_xy, P0, a_n, th_n,
     rho, a_g, th_g, chi, lod) = x
    th = (np.arange(K) + 0.5) * 2 * np.pi / K
    dth = 2 * np.pi / K
    c2, s2 = np.cos(2 * th), np.sin(2 * th)
    Nc_over_Np = Z / 2
    # losses: dN/Np = -P0 (1/f0)(1 - a_n cos 2(th - th_n)) <-Tdot>_+ / Np
    Tdot_scaled = (dp - depsv * p) + 2 * ((dsnd - depsv * snd) * c2 + (dsnxy - depsv * snxy) * s2)
    # 1/f0 times A/(pi l), per N_c: (1 + a_c a_n cos/2)/(2 pi p)
    inv_f0 = (1 + 0.5 * a_c * a_n * np.cos(2 * (th_c - th_n))) / (2 * p * np.pi)
    dn_loss = -P0 * Nc_over_Np * inv_f0 * (1 - a_n * np.cos(2 * (th - th_n))) * np.maximum(
        -Tdot_scaled, 0.0)
    e_nn = 0.5 * depsv + de_d * c2 + de_xy * s2
    Eg = (1 + a_g * np.cos(2 * (th - th_g))) / (2 * np.pi)
    dn_gain = 0.5 * Eg * rho * chi * lod * np.maximum(e_nn, 0.0)
    dn = dn_loss + dn_gain
    dZ = 2 * dn.sum() * dth
    dW = 4 * (dn * np.exp(2j * th)).sum() * dth
    rot = dW * np.exp(-2j * th_c)
    return (dZ, (rot.real - a_c * dZ) / Z, rot.imag / (2 * a_c * Z), dW.real, dW.imag,
            2 * dn_loss.sum() * dth, 2 * dn_gain.sum() * dth)


def _grouped(x):
    """The 20 flat inputs as the kernels' six tuples: state, stress, stress_rate, strain_rate,
    loss, gain."""
    x = [float(v) for v in x]
    return (tuple(x[0:3]), tuple(x[3:6]), tuple(x[6:9]), tuple(x[9:12]), tuple(x[12:15]),
            tuple(x[15:20]))


def test_second_order_rates_equal_direct_quadrature():
    rng = np.random.Generator(np.random.PCG64(21))
    for _ in range(25):
        x = _random_inputs(rng)
        got = np.array(so.second_order_rates(*_grouped(x)))
        ref = np.array(_quadrature_rates(x))
        np.testing.assert_allclose(got, ref, rtol=1e-7, atol=1e-9)


def test_rates_are_positively_homogeneous_and_not_odd():
    rng = np.random.Generator(np.random.PCG64(22))
    x = np.array(_random_inputs(rng))
    rates = slice(6, 12)

    def rates_at(v):
        return np.array(so.second_order_rates(*_grouped(v)))

    y = x.copy()
    y[rates] *= 3.7
    np.testing.assert_allclose(rates_at(y), 3.7 * rates_at(x), rtol=1e-12, atol=1e-14)
    z = x.copy()
    z[rates] *= -1.0
    assert not np.allclose(rates_at(z), -rates_at(x))
    zero = x.copy()
    zero[rates] = 0.0
    assert np.all(rates_at(zero) == 0.0)


def test_rotating_the_loading_rotates_the_fabric_rate():
    """Identity 4 (docs/theory.md): rotate every direction; dZ and da_c unchanged, dW rotates."""
    rng = np.random.Generator(np.random.PCG64(23))
    x = np.array(_random_inputs(rng))
    alpha = 0.37
    y = x.copy()
    for i in (2, 14, 17):  # theta_c, theta_n, theta_g
        y[i] += alpha
    for i, j in ((4, 5), (7, 8), (10, 11)):  # deviators rotate by 2 alpha
        c, s = math.cos(2 * alpha), math.sin(2 * alpha)
        y[i], y[j] = c * x[i] - s * x[j], s * x[i] + c * x[j]
    rx, ry = so.second_order_rates(*_grouped(x)), so.second_order_rates(*_grouped(y))
    np.testing.assert_allclose([ry[0], ry[1], ry[2]], [rx[0], rx[1], rx[2]], rtol=1e-11)
    w = complex(rx[3], rx[4]) * complex(math.cos(2 * alpha), math.sin(2 * alpha))
    assert complex(ry[3], ry[4]) == pytest.approx(w, rel=1e-11)


def test_isotropic_change_keeps_the_fabric():
    """Identity 3 (docs/theory.md): isotropic unloading loses one fraction in every direction."""
    x = [4.0, 0.0, 0.0, 1.0, 0.0, 0.0, -0.2, 0.0, 0.0, 0.0, 0.0, 0.0,
         0.7, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0, 1.0]
    dZ, da_c, _, dWx, dWy, dZL, dZG = so.second_order_rates(*_grouped(x))
    assert dZ == pytest.approx(-0.7 * 4.0 * 0.2, rel=1e-12)  # dZ/Z = -P0 <-dln p>_+
    assert abs(da_c) < 1e-13 and abs(dWx) < 1e-13 and abs(dWy) < 1e-13 and dZG == 0.0


def test_gain_closed_forms_of_theory_4_2():
    """Isotropic gaps, isochoric biaxial, l = d: dZ_G = rho chi deq/pi, da_c = rho chi deq/(2Z)."""
    rho, chi, deq, Z = 5.0, 1.9, 1e-3, 4.0
    x = [Z, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, deq, 0.0,
         0.0, 0.0, 0.0, rho, 0.0, 0.0, chi, 1.0]
    dZ, da_c, *_ = so.second_order_rates(*_grouped(x))
    assert dZ == pytest.approx(rho * chi * deq / math.pi, rel=1e-13)
    assert da_c == pytest.approx(rho * chi * deq / (2 * Z), rel=1e-13)


def test_jacobian_equals_central_differences():
    rng = np.random.Generator(np.random.PCG64(24))
    out = np.zeros((5, so.N_SECOND_ORDER_INPUTS))
    for _ in range(6):
        x = np.array(_random_inputs(rng))
        so.second_order_rates_jac(*_grouped(x), out)
        for j in range(x.size):
            h = 1e-6 * max(1.0, abs(x[j]))
            xp, xm = x.copy(), x.copy()
            xp[j] += h
            xm[j] -= h
            fd = (np.array(so.second_order_rates(*_grouped(xp)))[:5]
                  - np.array(so.second_order_rates(*_grouped(xm)))[:5]) / (2 * h)
            np.testing.assert_allclose(out[:, j], fd, rtol=2e-5, atol=2e-7,
                                       err_msg=f"column {j}")


def _to_cartesian(x):
    """Map the 20 polar inputs to those of second_order_rates_xy."""
    y = list(x)
    for i_a, i_t in ((1, 2), (13, 14), (16, 17)):
        a, t = x[i_a], x[i_t]
        y[i_a], y[i_t] = a * math.cos(2 * t), a * math.sin(2 * t)
    return y


def test_cartesian_state_variant_equals_the_polar_one_and_its_jacobian_is_exact():
    rng = np.random.Generator(np.random.PCG64(25))
    out = np.zeros((5, so.N_SECOND_ORDER_INPUTS))
    for trial in range(5):
        x = _random_inputs(rng)
        r = so.second_order_rates(*_grouped(x))
        y = np.array(_to_cartesian(x))
        rx = so.second_order_rates_xy(*_grouped(y))
        assert rx[0] == pytest.approx(r[0], rel=1e-12)
        np.testing.assert_allclose(rx[3:], r[3:], rtol=1e-11, atol=1e-14)
        # d(a_c e^{2i theta_c}) = (da_c + 2i a_c dtheta_c) e^{2i theta_c}
        dc = (r[1] + 2j * x[1] * r[2]) * np.exp(2j * x[2])
        assert complex(rx[1], rx[2]) == pytest.approx(dc, rel=1e-10, abs=1e-14)
        if trial < 3:
            so.second_order_rates_xy_jac(*_grouped(y), out)
            for j in range(y.size):
                h = 1e-6 * max(1.0, abs(y[j]))
                yp, ym = y.copy(), y.copy()
                yp[j] += h
                ym[j] -= h
                fd = (np.array(so.second_order_rates_xy(*_grouped(yp)))[:5]
                      - np.array(so.second_order_rates_xy(*_grouped(ym)))[:5]) / (2 * h)
                np.testing.assert_allclose(out[:, j], fd, rtol=2e-5, atol=2e-7,
                                           err_msg=f"column {j}")
    # regular at a_c = 0, where the polar form needs dtheta_c := 0
    x = _random_inputs(rng)
    x[1] = 0.0
    y = _to_cartesian(x)
    assert np.all(np.isfinite(so.second_order_rates_xy(*_grouped(y))))
