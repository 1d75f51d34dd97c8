"""Second-order (Z, a_c, θ_c) representation: closed-form rates, I/J branches, benchmarks.

Hand-written njit wrappers around the generated kernels of ``_generated/integrals.py`` and
``_generated/second_order.py`` (derived in ``derive_integrals.py`` / ``derive_second_order.py``;
the equations are in their module docstrings and in docs/theory.md):

* :func:`positive_half_width` and :func:`pos_part_integrals` — the closed forms I, J of
  docs/theory.md §6 for every sign case of B (B < 0, B = 0, c = −A/B ≤ −1, c ≥ 1);
* :func:`second_order_rates` — (dZ, da_c, dθ_c, dWx, dWy, dZ_loss, dZ_gain) per unit
  pseudo-time for the state (Z, a_c, θ_c) (losses H1–H3 with a first-order a_n weight, gains
  with s_g → 0), and :func:`second_order_rates_jac`, its exact Jacobian (5 × 20);
* :func:`second_order_rates_xy` and :func:`second_order_rates_xy_jac` — the same for the
  Cartesian state (Z, a_c cos 2θ_c, a_c sin 2θ_c), with a_n and a_g also Cartesian: regular at
  a_c = 0 (the state of the ``loss_gain_2nd`` law);
* :func:`initial_loss_rates` — the isotropic-start drained-biaxial table (docs/theory.md);
* :func:`benchmark_drained_biaxial` — the analytic (Z/Z0, a_c) (docs/theory.md, "Benchmark").

Degenerate inputs: if the deviatoric part of a driver vanishes (B = 0) its direction is
arbitrary; the wrappers give it a tiny amplitude 1e-13 |A| along x, which reproduces the exact
B → 0 limit to rounding. At a_c = 0 the fabric direction is undefined: dθ_c = 0 is returned and
da_c is the projection of dW on the current θ_c (a_c is signed). Laws that start from an
isotropic fabric may prefer the Cartesian state W = Z a_c e^{2iθ_c}, whose rates dWx, dWy are
always finite.
"""

from __future__ import annotations

import math

from numba import njit

from granfab.theory._generated.integrals import (
    pos_part_integrals_core,
    pos_part_integrals_core_jac,
    pos_part_integrals_cs,
)
from granfab.theory._generated.second_order import (
    benchmark_drained_biaxial,
    second_order_rates_core,
    second_order_rates_core_jac,
    second_order_rates_xy_core,
    second_order_rates_xy_core_jac,
)

__all__ = [
    "positive_half_width", "pos_part_integrals", "pos_part_integrals_core",
    "pos_part_integrals_core_jac", "pos_part_integrals_cs", "second_order_rates",
    "second_order_rates_jac",
    "initial_loss_rates", "benchmark_drained_biaxial", "N_SECOND_ORDER_INPUTS",
    "second_order_rates_xy", "second_order_rates_xy_jac",
]

N_SECOND_ORDER_INPUTS = 20


_TINY_AMPLITUDE = 1e-150  # deviatoric amplitudes below this are taken as zero (_regularised)

@njit(cache=True, error_model="numpy")
def positive_half_width(A, B):
    """Half-width φ* ∈ [0, π] of the set where A + B cos φ > 0, for B ≥ 0 [rad]."""
    if B <= 0.0:
        return math.pi if A > 0.0 else 0.0
    c = -A / B
    if c >= 1.0:
        return 0.0
    if c <= -1.0:
        return math.pi
    return math.acos(c)


@njit(cache=True, error_model="numpy")
def pos_part_integrals(A, B, a):
    """(I, J) (docs/theory.md §6) for any real A, B, a.

    I = ∫_0^{2π} ⟨A + B cos φ⟩₊ (1 + a cos φ) dφ,  J = the same with an extra cos φ.
    """
    sign = 1.0
    if B < 0.0:
        B, a, sign = -B, -a, -1.0
    ps = positive_half_width(A, B)
    I, J, _ = pos_part_integrals_core(A, B, a, ps)
    return I, sign * J


@njit(cache=True, error_model="numpy")
def _regularised(p, snd, snxy, dp, dsnd, dsnxy, depsv, de_d, de_xy):
    """Half-widths, and a tiny deviatoric amplitude where a driver has none (see module).

    The half-width is computed from the unperturbed driver, so a driver that is zero or negative
    everywhere contributes exactly zero. "None" includes an amplitude below 1e-150: the
    generated closed forms square the amplitude, and a square that underflows to zero gave
    0/0 (a shear strain rate of 1e-240 beside O(1) stress rates, found by hypothesis).
    """
    A_L = -(dp - depsv * p)
    sdd, sdxy = dsnd - depsv * snd, dsnxy - depsv * snxy
    phis_L = positive_half_width(A_L, 2.0 * math.hypot(sdd, sdxy))
    if math.hypot(sdd, sdxy) < _TINY_AMPLITUDE:
        dsnd = depsv * snd + max(0.5e-13 * abs(A_L), _TINY_AMPLITUDE)
    A_G = 0.5 * depsv
    phis_G = positive_half_width(A_G, math.hypot(de_d, de_xy))
    if math.hypot(de_d, de_xy) < _TINY_AMPLITUDE:
        de_d = max(1e-13 * abs(A_G), _TINY_AMPLITUDE)
    return dsnd, de_d, phis_L, phis_G


@njit(cache=True, error_model="numpy")
def second_order_rates(Z, a_c, theta_c, p, snd, snxy, dp, dsnd, dsnxy, depsv, de_d, de_xy,
                       P0, a_n, theta_n, rho_hat, a_g, theta_g, chi_g, ell_over_d):
    """Rates of the second-order state: (dZ, da_c, dθ_c, dWx, dWy, dZ_loss, dZ_gain).

    Arguments as in the generated ``second_order_rates_core`` (units there): state (Z, a_c,
    θ_c), stress (p, snd, snxy) with snd/snxy the normal-force deviator s^n, their rates, the
    strain rates (ε̇_v, ε̇_d, ε̇_xy), the loss parameters (P0, a_n, θ_n; a_n = 0 gives the
    "a_n ≈ 0") and the gain parameters (ρ̂_g, a_g, θ_g, χ_g, ℓ̄/d̄). Rate independent: degree
    one in the rates.
    """
    dsnd, de_d, phis_L, phis_G = _regularised(p, snd, snxy, dp, dsnd, dsnxy, depsv, de_d, de_xy)
    dZ, da_c, dth, dWx, dWy, dZL, dZG = second_order_rates_core(
        Z, a_c, theta_c, p, snd, snxy, dp, dsnd, dsnxy, depsv, de_d, de_xy, P0, a_n, theta_n,
        rho_hat, a_g, theta_g, chi_g, ell_over_d, phis_L, phis_G)
    if a_c == 0.0:
        dth = 0.0
    return dZ, da_c, dth, dWx, dWy, dZL, dZG


@njit(cache=True, error_model="numpy")
def second_order_rates_jac(Z, a_c, theta_c, p, snd, snxy, dp, dsnd, dsnxy, depsv, de_d, de_xy,
                           P0, a_n, theta_n, rho_hat, a_g, theta_g, chi_g, ell_over_d, out):
    """Jacobian of (dZ, da_c, dθ_c, dWx, dWy) w.r.t. the 20 inputs, written into out (5, 20).

    Column order = argument order. Exact where the loss and gain sectors have interior edges
    (the half-widths are held fixed, which Leibniz' rule makes exact). Row 2 (dθ_c) is set to 0
    at a_c = 0, like :func:`second_order_rates`.
    """
    dsnd, de_d, phis_L, phis_G = _regularised(p, snd, snxy, dp, dsnd, dsnxy, depsv, de_d, de_xy)
    second_order_rates_core_jac(
        Z, a_c, theta_c, p, snd, snxy, dp, dsnd, dsnxy, depsv, de_d, de_xy, P0, a_n, theta_n,
        rho_hat, a_g, theta_g, chi_g, ell_over_d, phis_L, phis_G, out)
    if a_c == 0.0:
        for j in range(out.shape[1]):
            out[2, j] = 0.0


@njit(cache=True, error_model="numpy")
def second_order_rates_xy(Z, acx, acy, p, snd, snxy, dp, dsnd, dsnxy, depsv, de_d, de_xy,
                          P0, anx, any_, rho_hat, agx, agy, chi_g, ell_over_d):
    """Rates of the Cartesian second-order state: (dZ, dacx, dacy, dWx, dWy, dZ_loss, dZ_gain).

    acx, acy = a_c (cos 2θ_c, sin 2θ_c); anx, any_ = a_n (cos 2θ_n, sin 2θ_n) of the 1/f̄_n
    weight; agx, agy = a_g (cos 2θ_g, sin 2θ_g). Other arguments as in
    :func:`second_order_rates`.
    """
    dsnd, de_d, phis_L, phis_G = _regularised(p, snd, snxy, dp, dsnd, dsnxy, depsv, de_d, de_xy)
    return second_order_rates_xy_core(
        Z, acx, acy, p, snd, snxy, dp, dsnd, dsnxy, depsv, de_d, de_xy, P0, anx, any_,
        rho_hat, agx, agy, chi_g, ell_over_d, phis_L, phis_G)


@njit(cache=True, error_model="numpy")
def second_order_rates_xy_jac(Z, acx, acy, p, snd, snxy, dp, dsnd, dsnxy, depsv, de_d, de_xy,
                              P0, anx, any_, rho_hat, agx, agy, chi_g, ell_over_d, out):
    """Jacobian of (dZ, dacx, dacy, dWx, dWy) w.r.t. the 20 inputs of
    :func:`second_order_rates_xy` (columns in argument order), written into out (5, 20)."""
    dsnd, de_d, phis_L, phis_G = _regularised(p, snd, snxy, dp, dsnd, dsnxy, depsv, de_d, de_xy)
    second_order_rates_xy_core_jac(
        Z, acx, acy, p, snd, snxy, dp, dsnd, dsnxy, depsv, de_d, de_xy, P0, anx, any_,
        rho_hat, agx, agy, chi_g, ell_over_d, phis_L, phis_G, out)


@njit(cache=True, error_model="numpy")
def initial_loss_rates(omega_n):
    """Initial-rate table (docs/theory.md): isotropic start, drained biaxial (σ_yy fixed), rigid.

    Returns (half-width of the loss sector about the minor axis [rad],
    ΔZ_L/(Z P(0) Δη) [-] (positive = number lost), Δa_c/(P(0) Δη) [-]), computed with
    :func:`second_order_rates` at Z = 1, P0 = 1, p = 1, dp = dq = dη, ds^n = ω_n dη, no gains.
    """
    dZ, da_c, _, _, _, _, _ = second_order_rates(
        1.0, 0.0, 0.0, 1.0, 0.0, 0.0, 1.0, omega_n, 0.0, 0.0, 0.0, 0.0,
        1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0)
    if omega_n <= 0.5:
        half = 0.0
    else:
        half = 0.5 * (math.pi - math.acos(-1.0 / (2.0 * omega_n)))
    return half, -dZ, da_c
