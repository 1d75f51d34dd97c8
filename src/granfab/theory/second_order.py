"""Second-order (Z, a_c, θ_c) representation: closed-form rates, I/J branches, benchmarks.

Hand-written njit wrappers around the generated kernels of ``_generated/integrals.py`` and
``_generated/second_order.py`` (derived in ``derive_integrals.py`` / ``derive_second_order.py``;
the equations are in their module docstrings and in docs/theory.md):

* :func:`positive_half_width` and :func:`pos_part_integrals` — the closed forms I, J of
  docs/theory.md §6 for every sign case of B (B < 0, B = 0, c = −A/B ≤ −1, c ≥ 1);
* :func:`second_order_rates` — (dZ, da_c, dθ_c, dWx, dWy, dZ_loss, dZ_gain) per unit
  pseudo-time for the state (Z, a_c, θ_c) (losses H1–H3 with a first-order a_n weight, gains
  with s_g → 0), and :func:`second_order_rates_jac`, its exact Jacobian (5 × 20); their 20
  inputs come as six tuples of floats: state, stress, stress_rate, strain_rate, loss, gain;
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
def _regularised(stress, stress_rate, strain_rate):
    """(stress rate, strain rate, half-widths): a tiny deviatoric amplitude where a driver has
    none (see module), and the half-widths (φ*_L, φ*_G) of the loss and gain sectors.

    The half-width is computed from the unperturbed driver, so a driver that is zero or negative
    everywhere contributes exactly zero. "None" includes an amplitude below 1e-150: the
    generated closed forms square the amplitude, and a square that underflows to zero gave
    0/0 (a shear strain rate of 1e-240 beside O(1) stress rates, found by hypothesis).
    """
    p, snd, snxy = stress
    dp, dsnd, dsnxy = stress_rate
    depsv, de_d, de_xy = strain_rate
    A_L = -(dp - depsv * p)
    sdd, sdxy = dsnd - depsv * snd, dsnxy - depsv * snxy
    phis_L = positive_half_width(A_L, 2.0 * math.hypot(sdd, sdxy))
    if math.hypot(sdd, sdxy) < _TINY_AMPLITUDE:
        dsnd = depsv * snd + max(0.5e-13 * abs(A_L), _TINY_AMPLITUDE)
    A_G = 0.5 * depsv
    phis_G = positive_half_width(A_G, math.hypot(de_d, de_xy))
    if math.hypot(de_d, de_xy) < _TINY_AMPLITUDE:
        de_d = max(1e-13 * abs(A_G), _TINY_AMPLITUDE)
    return (dp, dsnd, dsnxy), (depsv, de_d, de_xy), (phis_L, phis_G)


@njit(cache=True, error_model="numpy")
def second_order_rates(state, stress, stress_rate, strain_rate, loss, gain):
    """Rates of the second-order state: (dZ, da_c, dθ_c, dWx, dWy, dZ_loss, dZ_gain).

    The arguments are tuples of floats, their members as in the generated
    ``second_order_rates_core`` (units there): ``state`` (Z, a_c, θ_c), ``stress`` (p, snd,
    snxy) with snd/snxy the normal-force deviator s^n, ``stress_rate`` their rates,
    ``strain_rate`` (ε̇_v, ε̇_d, ε̇_xy), the ``loss`` parameters (P0, a_n, θ_n; a_n = 0 gives
    the "a_n ≈ 0") and the ``gain`` parameters (ρ̂_g, a_g, θ_g, χ_g, ℓ̄/d̄): the 20 inputs.
    Rate independent: degree one in the rates.
    """
    stress_rate, strain_rate, half_widths = _regularised(stress, stress_rate, strain_rate)
    dZ, da_c, dth, dWx, dWy, dZL, dZG = second_order_rates_core(
        state, stress, stress_rate, strain_rate, loss, gain, half_widths)
    if state[1] == 0.0:
        dth = 0.0
    return dZ, da_c, dth, dWx, dWy, dZL, dZG


@njit(cache=True, error_model="numpy")
def second_order_rates_jac(state, stress, stress_rate, strain_rate, loss, gain, out):
    """Jacobian of (dZ, da_c, dθ_c, dWx, dWy) w.r.t. the 20 inputs, written into out (5, 20).

    Column order = the members of the argument tuples in order. Exact where the loss and gain
    sectors have interior edges (the half-widths are held fixed, which Leibniz' rule makes
    exact). Row 2 (dθ_c) is set to 0 at a_c = 0, like :func:`second_order_rates`.
    """
    stress_rate, strain_rate, half_widths = _regularised(stress, stress_rate, strain_rate)
    second_order_rates_core_jac(state, stress, stress_rate, strain_rate, loss, gain,
                                half_widths, out)
    if state[1] == 0.0:
        for j in range(out.shape[1]):
            out[2, j] = 0.0


@njit(cache=True, error_model="numpy")
def second_order_rates_xy(state, stress, stress_rate, strain_rate, loss, gain):
    """Rates of the Cartesian second-order state: (dZ, dacx, dacy, dWx, dWy, dZ_loss, dZ_gain).

    ``state`` is (Z, acx, acy) with acx, acy = a_c (cos 2θ_c, sin 2θ_c); ``loss`` is (P0, anx,
    any_) with anx, any_ = a_n (cos 2θ_n, sin 2θ_n) of the 1/f̄_n weight; ``gain`` is (ρ̂_g, agx,
    agy, χ_g, ℓ̄/d̄) with agx, agy = a_g (cos 2θ_g, sin 2θ_g). The other tuples as in
    :func:`second_order_rates`.
    """
    stress_rate, strain_rate, half_widths = _regularised(stress, stress_rate, strain_rate)
    return second_order_rates_xy_core(state, stress, stress_rate, strain_rate, loss, gain,
                                      half_widths)


@njit(cache=True, error_model="numpy")
def second_order_rates_xy_jac(state, stress, stress_rate, strain_rate, loss, gain, out):
    """Jacobian of (dZ, dacx, dacy, dWx, dWy) w.r.t. the 20 inputs of
    :func:`second_order_rates_xy` (columns: the members of the argument tuples in order),
    written into out (5, 20)."""
    stress_rate, strain_rate, half_widths = _regularised(stress, stress_rate, strain_rate)
    second_order_rates_xy_core_jac(state, stress, stress_rate, strain_rate, loss, gain,
                                   half_widths, out)


@njit(cache=True, error_model="numpy")
def initial_loss_rates(omega_n):
    """Initial-rate table (docs/theory.md): isotropic start, drained biaxial (σ_yy fixed), rigid.

    Returns (half-width of the loss sector about the minor axis [rad],
    ΔZ_L/(Z P(0) Δη) [-] (positive = number lost), Δa_c/(P(0) Δη) [-]), computed with
    :func:`second_order_rates` at Z = 1, P0 = 1, p = 1, dp = dq = dη, ds^n = ω_n dη, no gains.
    """
    dZ, da_c, _, _, _, _, _ = second_order_rates(
        (1.0, 0.0, 0.0), (1.0, 0.0, 0.0), (1.0, omega_n, 0.0), (0.0, 0.0, 0.0),
        (1.0, 0.0, 0.0), (0.0, 0.0, 0.0, 0.0, 1.0))
    if omega_n <= 0.5:
        half = 0.0
    else:
        half = 0.5 * (math.pi - math.acos(-1.0 / (2.0 * omega_n)))
    return half, -dZ, da_c
