"""SFF inversions and closures, the loss driver and loss fractions, gains and HS moduli
(docs/theory.md): round trips through the SFF integral, limits, and
Jacobians against central differences."""

import math

import numpy as np
import pytest
from scipy import integrate, stats

from granfab.theory import kernels as k

K = 20_000
TH = (np.arange(K) + 0.5) * 2 * np.pi / K
DTH = 2 * np.pi / K


def _stress_from_forces(Z, phi, R2, ell, a_c, th_c, f0, an_x, an_y, at_x, at_y, ft0=0.0):
    """σ_ij = m_v ℓ ∫ E n_i (f_n n_j + f_t t_j) dθ (midpoint rule; exact for these harmonics)."""
    mv = Z * phi / (2 * np.pi * R2)
    E = (1 + a_c * np.cos(2 * (TH - th_c))) / (2 * np.pi)
    c2, s2 = np.cos(2 * TH), np.sin(2 * TH)
    fn = f0 * (1 + an_x * c2 + an_y * s2)
    ft = -f0 * (at_x * s2 - at_y * c2) + ft0  # -f0 a_t sin 2(θ - θ_t)
    n = np.stack([np.cos(TH), np.sin(TH)])
    t = np.stack([-np.sin(TH), np.cos(TH)])
    sig = np.empty((2, 2))
    sig_n = np.empty((2, 2))
    for i in range(2):
        for j in range(2):
            sig[i, j] = mv * ell * (E * n[i] * (fn * n[j] + ft * t[j])).sum() * DTH
            sig_n[i, j] = mv * ell * (E * fn * n[i] * n[j]).sum() * DTH
    return sig, sig_n


def _random_state(rng):
    p = rng.uniform(0.5, 2.0)
    sd, sxy = rng.uniform(-0.25, 0.25, 2) * p
    return (p, sd, sxy, rng.uniform(3, 5), rng.uniform(0.8, 0.88), rng.uniform(0.3, 0.6),
            rng.uniform(1.0, 1.8), rng.uniform(-0.3, 0.3), rng.uniform(0, np.pi))


@pytest.mark.parametrize("closure", ["omega", "kappa", "best_fit"])
def test_sff_inversion_round_trip_non_coaxial(closure):
    rng = np.random.Generator(np.random.PCG64(31))
    for _ in range(10):
        st = _random_state(rng)
        p, sd, sxy, Z, phi, R2, ell, a_c, th_c = st
        if closure == "omega":
            w = rng.uniform(0.6, 1.0)
            out = k.sff_invert_omega(*st, w)
        elif closure == "kappa":
            kap = rng.uniform(0.0, 1.0)
            out = k.sff_invert_kappa(*st, kap)
        else:
            out = k.sff_invert_best_fit(*st)
        f0, anx, any_, atx, aty, snd, snxy, asym = out[:8]
        ft0 = out[8] if closure == "best_fit" else 0.0
        sig, sig_n = _stress_from_forces(Z, phi, R2, ell, a_c, th_c, f0, anx, any_, atx, aty, ft0)
        sym = 0.5 * (sig + sig.T)
        assert 0.5 * np.trace(sym) == pytest.approx(p, rel=1e-9)
        assert 0.5 * (sym[0, 0] - sym[1, 1]) == pytest.approx(sd, abs=1e-9 * p)
        assert sym[0, 1] == pytest.approx(sxy, abs=1e-9 * p)
        assert 0.5 * (sig_n[0, 0] - sig_n[1, 1]) == pytest.approx(snd, abs=1e-9 * p)
        assert sig_n[0, 1] == pytest.approx(snxy, abs=1e-9 * p)
        if closure != "best_fit":
            assert 0.5 * (sig[0, 1] - sig[1, 0]) == pytest.approx(asym, abs=1e-9 * p)
        if closure == "omega":
            assert snd == pytest.approx(w * sd, abs=1e-12) and snxy == pytest.approx(w * sxy)
        if closure == "kappa":
            assert (atx, aty) == pytest.approx((kap * anx, kap * any_), abs=1e-12)
        if closure == "best_fit":
            assert (atx, aty) == pytest.approx((anx, any_), abs=1e-12)


def test_coaxial_inversions_satisfy_the_boxed_stress_ratio():
    for a_c in (-0.2, 0.0, 0.3):
        for eta in (0.1, 0.4):
            for fn, par in ((k.sff_coaxial_omega, (0.85,)), (k.sff_coaxial_kappa, (0.3,)),
                            (k.sff_coaxial_best_fit, ())):
                f0, an, at = fn(1.0, eta, 4.0, 0.84, 0.4, 1.3, a_c, *par)
                assert (a_c + an + at) / (2 + a_c * an) == pytest.approx(eta, rel=1e-13)
                mv = 4.0 * 0.84 / (2 * np.pi * 0.4)
                assert mv * 1.3 * f0 / 4 * (2 + a_c * an) == pytest.approx(1.0, rel=1e-13)
    # best fit is the kappa = 1 closure, and omega_from_kappa is its normal share
    assert k.sff_coaxial_best_fit(1, 0.3, 4, 0.84, 0.4, 1.3, 0.2) == pytest.approx(
        k.sff_coaxial_kappa(1, 0.3, 4, 0.84, 0.4, 1.3, 0.2, 1.0))
    f0, an, at = k.sff_coaxial_kappa(1, 0.3, 4, 0.84, 0.4, 1.3, 0.2, 0.25)
    om, dom_deta, dom_dac = k.omega_from_kappa(0.3, 0.2, 0.25)
    assert om == pytest.approx((0.2 + an) / (0.2 + an + at), rel=1e-13)
    h = 1e-6
    fd = (k.omega_from_kappa(0.3 + h, 0.2, 0.25)[0] - k.omega_from_kappa(0.3 - h, 0.2, 0.25)[0])
    assert dom_deta == pytest.approx(fd / (2 * h), rel=1e-7)
    fd = (k.omega_from_kappa(0.3, 0.2 + h, 0.25)[0] - k.omega_from_kappa(0.3, 0.2 - h, 0.25)[0])
    assert dom_dac == pytest.approx(fd / (2 * h), rel=1e-7)


def _fd_check(value_fn, jac_fn, x, cols, shape, rtol=1e-6, atol=1e-9):
    out = np.zeros(shape)
    jac_fn(*x, out)
    for c, j in enumerate(cols):
        h = 1e-6 * max(1.0, abs(x[j]))
        xp, xm = list(x), list(x)
        xp[j] += h
        xm[j] -= h
        fd = (np.atleast_1d(value_fn(*xp)) - np.atleast_1d(value_fn(*xm))) / (2 * h)
        np.testing.assert_allclose(out[:, c], fd, rtol=rtol, atol=atol, err_msg=f"column {c}")


def test_normal_deviator_jacobians():
    rng = np.random.Generator(np.random.PCG64(32))
    cols = (0, 1, 2, 7, 8)  # p, sd, sxy, a_c, theta_c
    for name, extra in (("omega", (0.87,)), ("kappa", (0.15,)), ("best_fit", ())):
        inv = getattr(k, f"sff_invert_{name}")
        jac = getattr(k, f"normal_deviator_{name}_jac")
        for _ in range(3):
            x = [*_random_state(rng), *extra]
            _fd_check(lambda *a, inv=inv: np.array(inv(*a)[5:7]), jac, x, cols, (2, 5))


def test_loss_driver_and_loss_rate():
    rng = np.random.Generator(np.random.PCG64(33))
    for _ in range(20):
        th, p = rng.uniform(0, np.pi), rng.uniform(0.5, 2)
        snd, snxy = rng.uniform(-0.2, 0.2, 2) * p
        rates = rng.normal(size=4) * np.array([1, 1, 1, 0.01])
        r = k.dlnT_rate(th, p, snd, snxy, *rates)
        h = 1e-7
        assert k.dT_over_T(th, p, snd, snxy, *(h * rates)) / h == pytest.approx(r, rel=1e-5,
                                                                                   abs=1e-9)
        T0 = k.T_density(th, p, snd, snxy, 2.0, 0.7)
        T1 = k.T_density(th, p + h * rates[0], snd + h * rates[1], snxy + h * rates[2], 2.0, 0.7)
        assert (T1 / T0 - 1) / h - rates[3] == pytest.approx(r, rel=1e-5, abs=1e-8)
        N, P0 = rng.uniform(0.1, 1), rng.uniform(0.2, 1)
        assert k.loss_rate_bin(N, P0, th, p, snd, snxy, *rates) == pytest.approx(
            -P0 * N * max(-r, 0.0), rel=1e-13, abs=1e-300)
        x = [N, P0, th, p, snd, snxy, *rates]
        if abs(r) > 1e-3:  # away from the switching surface
            _fd_check(k.loss_rate_bin, k.loss_rate_bin_jac, x, (0, 3, 4, 5, 6, 7, 8, 9), (1, 8))
            sx = rng.uniform(0.05, 1.0)
            xf = [N, P0, sx, th, p, snd, snxy, *rates]
            _fd_check(k.loss_rate_bin_fluct, k.loss_rate_bin_fluct_jac, xf,
                      (0, 4, 5, 6, 7, 8, 9, 10, 2), (1, 9))


def test_fluctuation_variant_is_theory_3_4_and_recovers_3_2():
    for dToT in (-0.05, -0.01, 0.0, 0.02):
        for sx in (0.003, 0.02, 0.1):
            m = dToT  # mean relative force change; the formula: (P0/f)[s φ(m/s) - m Φ(-m/s)]
            theirs = 0.6 * (sx * stats.norm.pdf(m / sx) - m * stats.norm.cdf(-m / sx))
            assert k.loss_fraction_fluct(dToT, sx, 0.6) == pytest.approx(theirs, rel=1e-12)
            mc = integrate.quad(lambda z, d=dToT, s=sx: max(-d - z, 0) * stats.norm.pdf(z, 0, s),
                                -12 * sx, 12 * sx, points=[-dToT], limit=200)[0]
            assert k.loss_fraction_fluct(dToT, sx, 0.6) == pytest.approx(0.6 * mc, rel=1e-7,
                                                                         abs=1e-14)
        assert k.loss_fraction_fluct(dToT, 1e-9, 0.6) == pytest.approx(0.6 * max(-dToT, 0),
                                                                       abs=1e-9)
        assert k.loss_fraction_fluct(dToT, 0.0, 0.6) == 0.6 * max(-dToT, 0.0)
    x = (0.7, 0.8, 1.5, 1.0, 0.25, -0.05, 0.2, 1.0, 0.1, 0.0)
    sharp = k.loss_rate_bin(*x)
    assert sharp < 0
    assert k.loss_rate_bin_fluct(x[0], x[1], 1e-10, *x[2:]) == pytest.approx(sharp, rel=1e-9)
    S, dSv, dSs = k.smoothed_positive_part(0.3, 0.2)
    assert dSv == pytest.approx(stats.norm.cdf(1.5)) and dSs == pytest.approx(stats.norm.pdf(1.5))


def test_gain_law_and_its_sharp_limit():
    args = (0.3, 1e-3, -6e-4, 2e-4, 5.0, 0.2, 0.1, 1.9, 1.05)
    sharp = k.gain_bin_sharp(*args)
    e_nn = k.eps_nn(0.3, 1e-3, -6e-4, 2e-4)
    Eg = (1 + 0.2 * math.cos(2 * (0.3 - 0.1))) / (2 * math.pi)
    assert sharp == pytest.approx(0.5 * Eg * 5.0 * 1.9 * 1.05 * max(e_nn, 0), rel=1e-13)
    assert k.gain_bin(*args, 1e-12) == pytest.approx(sharp, rel=1e-8)
    assert k.gain_bin(*args, 0.0) == sharp
    sg = 4e-4
    v = 1.9 * 1.05 * e_nn
    mc = integrate.quad(lambda z: max(v + z, 0) * stats.norm.pdf(z, 0, sg), -12 * sg, 12 * sg,
                        points=[-v])[0]
    assert k.gain_bin(*args, sg) == pytest.approx(0.5 * Eg * 5.0 * mc, rel=1e-7)
    assert k.gain_bin_capped(*args, sg, 1e-5) == 1e-5
    assert k.gain_bin_capped(*args, sg, math.inf) == k.gain_bin(*args, sg)
    # scatter makes gains in extension directions too
    ext = (1.5, 1e-3, -6e-4, 0.0, 5.0, 0.0, 0.0, 1.9, 1.0)
    assert k.gain_bin_sharp(*ext) == 0.0 and k.gain_bin(*ext, 1e-3) > 0.0


def test_hs_tangent_against_quadrature_and_isotropic_moduli():
    Z, phi, R2, ell, kn, kt, a_c, th_c = 4.0, 0.84, 0.5, 1.5, 1000.0, 500.0, 0.3, 0.4
    mv = Z * phi / (2 * np.pi * R2)
    E = (1 + a_c * np.cos(2 * (TH - th_c))) / (2 * np.pi)
    n = np.stack([np.cos(TH), np.sin(TH)])
    t = np.stack([-np.sin(TH), np.cos(TH)])
    D_ref = np.empty((3, 3))
    idx = ((0, 0), (1, 1), (0, 1))
    for col, (a, b) in enumerate(idx):
        eps = np.zeros((2, 2))
        eps[a, b] = eps[b, a] = 1.0
        enn = np.einsum("ik,ij,jk->k", n, eps, n)
        etn = np.einsum("ik,ij,jk->k", t, eps, n)
        for row, (i, j) in enumerate(idx):
            integrand = E * (kn * enn * n[i] * n[j] + kt * etn * 0.5 * (n[i] * t[j] + n[j] * t[i]))
            D_ref[row, col] = mv * ell**2 * integrand.sum() * DTH
    D = np.zeros((3, 3))
    k.hs_tangent(Z, phi, R2, ell, kn, kt, a_c, th_c, 1.0, 1.0, D)
    np.testing.assert_allclose(D, D_ref, rtol=1e-10)
    K_, G_ = k.hs_moduli(Z, phi, R2, ell, kn, kt, 0.4, 0.3)
    Di = np.zeros((3, 3))
    k.hs_tangent(Z, phi, R2, ell, kn, kt, 0.0, 0.0, 0.4, 0.3, Di)
    assert 0.5 * (Di[0, 0] + Di[0, 1]) == pytest.approx(K_, rel=1e-13)  # dp per d eps_v
    assert 0.5 * Di[2, 2] == pytest.approx(G_, rel=1e-13)  # d sxy = 2 G d eps_xy
    assert 0.5 * (Di[0, 0] - Di[0, 1]) == pytest.approx(G_, rel=1e-13)  # dq = 2G deps_q
    # magnitude (docs/theory.md): G_HS/p ≈ Z φ κ_s (1 + kt/kn)/(4π) ≈ 400 for monodisperse l = 2R
    R = 1.0
    p = Z * phi * 2 * R / (4 * np.pi * R**2) * 1.0  # p for f0 = 1
    _, G1 = k.hs_moduli(Z, phi, R**2, 2 * R, 1e3 * p, 0.5e3 * p, 1.0, 1.0)
    assert G1 / p == pytest.approx(Z * phi * 1e3 * 1.5 / (4 * np.pi), rel=1e-12)


def test_angle_variants_equal_the_theta_kernels():
    rng = np.random.Generator(np.random.PCG64(34))
    for _ in range(10):
        th = rng.uniform(0, np.pi)
        c2, s2 = math.cos(2 * th), math.sin(2 * th)
        p = rng.uniform(0.5, 2)
        st = (p, *(rng.uniform(-0.2, 0.2, 2) * p), *rng.normal(size=3), rng.normal() * 0.01)
        N, P0, sx = rng.uniform(0.1, 1, 3)
        assert k.dlnT_rate_cs(c2, s2, *st) == pytest.approx(k.dlnT_rate(th, *st), rel=1e-12)
        assert k.loss_rate_bin_cs(N, P0, c2, s2, *st) == pytest.approx(
            k.loss_rate_bin(N, P0, th, *st), rel=1e-12, abs=1e-300)
        # the scatter kernels take the stress (p, snd, snxy) and its rate as tuples
        fluct = k.loss_rate_bin_fluct_cs(N, P0, sx, c2, s2, st[0:3], st[3:6], st[6])
        assert fluct == pytest.approx(k.loss_rate_bin_fluct(N, P0, sx, th, *st), rel=1e-12)
        a, b = np.zeros((1, 8)), np.zeros((1, 8))
        k.loss_rate_bin_jac(N, P0, th, *st, a)
        k.loss_rate_bin_cs_jac(N, P0, c2, s2, *st, b)
        np.testing.assert_allclose(a, b, rtol=1e-12, atol=1e-15)
        a, b = np.zeros((1, 9)), np.zeros((1, 9))
        k.loss_rate_bin_fluct_jac(N, P0, sx, th, *st, a)
        k.loss_rate_bin_fluct_cs_jac(N, P0, sx, c2, s2, st[0:3], st[3:6], st[6], b)
        np.testing.assert_allclose(a, b, rtol=1e-12, atol=1e-15)
        de = rng.normal(size=3) * 1e-3
        a_g, th_g = rng.uniform(-0.5, 0.5), rng.uniform(0, np.pi)
        gx, gy = a_g * math.cos(2 * th_g), a_g * math.sin(2 * th_g)
        g = (5.0, 1.9, 1.05)
        assert k.gain_bin_cs(c2, s2, *de, g[0], gx, gy, g[1], g[2], 2e-4) == pytest.approx(
            k.gain_bin(th, *de, g[0], a_g, th_g, g[1], g[2], 2e-4), rel=1e-12)
        assert k.gain_bin_sharp_cs(c2, s2, *de, g[0], gx, gy, g[1], g[2]) == pytest.approx(
            k.gain_bin_sharp(th, *de, g[0], a_g, th_g, g[1], g[2]), rel=1e-12, abs=1e-300)


def test_exponential_rate_law_integrates_to_n_following_t():
    """Loss law: with P(0) = 1 the rate law gives N'/N = T'/T wherever T falls (RK4 in s)."""
    th = 1.45  # near the lateral direction
    p0, d0, x0 = 1.0, 0.3, 0.05
    dp, dd, dx, dv = 0.4, 0.25, -0.1, 0.02  # p and s^n grow linearly in s; T(th) falls

    def rate(N, s):
        return k.loss_rate_bin(N, 1.0, th, p0 + dp * s, d0 + dd * s, x0 + dx * s,
                               dp, dd, dx, dv)

    N, n_steps = 1.0, 200
    h = 1.0 / n_steps
    for i in range(n_steps):
        s = i * h
        k1 = rate(N, s)
        k2 = rate(N + 0.5 * h * k1, s + 0.5 * h)
        k3 = rate(N + 0.5 * h * k2, s + 0.5 * h)
        k4 = rate(N + h * k3, s + h)
        N += h * (k1 + 2 * k2 + 2 * k3 + k4) / 6
    T0 = k.T_density(th, p0, d0, x0, 1.0, 1.0)
    T1 = k.T_density(th, p0 + dp, d0 + dd, x0 + dx, 1.0, 1.0) * math.exp(-dv)
    assert 0.5 * T0 < T1 < 0.9 * T0
    assert N == pytest.approx(T1 / T0, rel=1e-9)
    # the finite-step kernels agree: λ = −ΔT/T exactly, and dT_over_T is the same ratio
    dT = k.dT_over_T(th, p0, d0, x0, dp, dd, dx, dv)
    assert 1.0 - k.loss_fraction_exact(k.ForceFamily.EXPONENTIAL, dT, 0.0) == pytest.approx(
        N, rel=1e-9)


def test_cartesian_hs_tangent_and_its_state_jacobian():
    base = (4.0, 0.84, 0.5, 1.5, 1000.0, 500.0)
    a_c, th_c, bK, bG = 0.25, 0.7, 0.4, 0.3
    acx, acy = a_c * math.cos(2 * th_c), a_c * math.sin(2 * th_c)
    D, Dxy = np.zeros((3, 3)), np.zeros((3, 3))
    k.hs_tangent(*base, a_c, th_c, bK, bG, D)
    k.hs_tangent_xy(*base, acx, acy, bK, bG, Dxy)
    np.testing.assert_allclose(Dxy, D, rtol=1e-13)
    de = np.array([1e-3, -4e-4, 2e-4])

    def stress_rate(Z, x, y):
        out = np.zeros((3, 3))
        k.hs_tangent_xy(Z, *base[1:], x, y, bK, bG, out)
        return out @ de

    jac = np.zeros((3, 3))
    k.hs_stress_rate_jac_xy(base, (acx, acy), (bK, bG), tuple(de), jac)
    x0 = np.array([base[0], acx, acy])
    for j in range(3):
        h = 1e-6
        xp, xm = x0.copy(), x0.copy()
        xp[j] += h
        xm[j] -= h
        np.testing.assert_allclose(jac[:, j], (stress_rate(*xp) - stress_rate(*xm)) / (2 * h),
                                   rtol=1e-7, atol=1e-12)
