"""Second-order (Z, a_c, θ_c) loss/gain rates from the closed forms (docs/theory.md §6).

State: N(θ) = (N_c/2π)[1 + a_c cos 2(θ−θ_c)], W = Z a_c e^{2iθ_c} (linear in the contact set,
docs/theory.md), Z = (2/N_p)∫N dθ, W = (4/N_p)∫N e^{2iθ} dθ; φ = 2θ below.

Losses (H1–H3, rate form). dN(θ)/ds = −P(0) ⟨−Ṫ(θ)⟩₊ / f̄_n(θ) with Ṫ = A/(πℓ̄)[ṗ′ + 2n·ṡ′·n],
ṗ′ = ṗ − ε̇_v p, ṡ′ = ṡ^n − ε̇_v s^n (the cell area term). The weight 1/f̄_n is taken as
(1/f0)[1 − a_n cos 2(θ−θ_n)]: exact in a_c, first order in a_n (a_n = 0 gives the "losses
at a_n ≈ 0"), with 1/f0 = N_c [1 + ½ a_c a_n cos 2(θ_c−θ_n)]/T_tot and T_tot = 2Ap/ℓ̄. Then

    Ż_L = −P0 Z c_n M0/(2π p),    Ẇ_L = −P0 Z c_n M2/(π p),    c_n = 1 + ½ a_c a_n cos 2(θ_c−θ_n),

with the moments M0 = ∫⟨A + B cos(φ−ψ)⟩₊ (1 + w cos(φ−α)) dφ and M2 = same × e^{iφ}, where
A = −ṗ′, B e^{iψ} = −2(ṡ′_d + i ṡ′_xy), w = −a_n, α = 2θ_n. With δ = α − ψ:
M0 = I(A, B, w cos δ),  M2 = e^{iψ}[J(A, B, w cos δ) + i w sin δ K(A, B)]  (derive_integrals).

Gains (docs/theory.md, s_g → 0): γ/N_p = ½ E_g ρ̂_g χ_g (ℓ̄/d̄) ⟨ε̇_nn⟩₊, ε̇_nn = ε̇_v/2 + ε̇_d cos φ
+ ε̇_xy sin φ, E_g = [1 + a_g cos 2(θ−θ_g)]/2π:  Ż_G = ρ̂χ(ℓ̄/d̄) M0_g/(2π), Ẇ_G = ρ̂χ(ℓ̄/d̄) M2_g/π.

Fabric: ȧ_c = [Re(Ẇ e^{−2iθ_c}) − a_c Ż]/Z, θ̇_c = Im(Ẇ e^{−2iθ_c})/(2 a_c Z).

The half-widths φ*_L, φ*_G are inputs (computed by the hand-written wrapper in
:mod:`granfab.theory.second_order`); by Leibniz the Jacobian at fixed φ* is exact.

Benchmark (docs/theory.md): exponential PDF, no gains, isotropic start, drained biaxial (σ₂ fixed,
p = p0/(1−η)), constant ω_n > 1/2: in the fixed sector cos φ < −1/(2ω_n) N/N0 = T/T0 =
(1 + 2ω_n η cos φ)/(1−η); Z/Z0 and a_c are integrated here symbolically.
"""

from __future__ import annotations

import sympy as sp

from granfab.theory.derive_codegen import KernelSpec
from granfab.theory.derive_integrals import core_integrals

TITLE = "Second-order (Z, a_c, θ_c) loss/gain rates and the drained-biaxial benchmark."
SOURCE = "granfab.theory.derive_second_order"
MODULE = "second_order"

Z, p = sp.symbols("Z p", positive=True)
a_c, theta_c = sp.symbols("a_c theta_c", real=True)
snd, snxy, dp, dsnd, dsnxy, depsv, de_d, de_xy = sp.symbols(
    "snd snxy dp dsnd dsnxy depsv de_d de_xy", real=True)
P0 = sp.Symbol("P0", nonnegative=True)
a_n, theta_n, a_g, theta_g = sp.symbols("a_n theta_n a_g theta_g", real=True)
rho_hat, chi_g, ell_over_d = sp.symbols("rho_hat chi_g ell_over_d", nonnegative=True)
phis_L, phis_G = sp.symbols("phis_L phis_G", nonnegative=True)
eta, omega_n = sp.symbols("eta omega_n", positive=True)
acx, acy, anx, any_, agx, agy = sp.symbols("acx acy anx any agx agy", real=True)

INPUTS = (
    (Z, "coordination number Z [-]"),
    (a_c, "fabric anisotropy a_c (signed) [-]"),
    (theta_c, "fabric direction θ_c [rad]"),
    (p, "mean stress p > 0 [N/m]"),
    (snd, "normal-force deviator (σ^n_xx−σ^n_yy)/2 [N/m]"),
    (snxy, "normal-force shear σ^n_xy [N/m]"),
    (dp, "rate of p [N/m per unit s]"),
    (dsnd, "rate of snd [N/m per unit s]"),
    (dsnxy, "rate of snxy [N/m per unit s]"),
    (depsv, "volumetric strain rate ε̇_v, compression positive [per unit s]"),
    (de_d, "deviatoric strain rate (ε̇_xx−ε̇_yy)/2 [per unit s]"),
    (de_xy, "shear strain rate ε̇_xy (tensor) [per unit s]"),
    (P0, "P(0) of the force PDF [-]"),
    (a_n, "normal-force anisotropy for the 1/f̄_n weight (0: losses at a_n ≈ 0) [-]"),
    (theta_n, "normal-force direction θ_n [rad]"),
    (rho_hat, "gap density at contact ρ̂_g = d̄ ρ_g(0⁺) per particle [-]"),
    (a_g, "near-pair anisotropy a_g [-]"),
    (theta_g, "near-pair direction θ_g [rad]"),
    (chi_g, "approach efficiency χ_g [-]"),
    (ell_over_d, "ℓ̄/d̄ [-]"),
)
CARTESIAN = {a_c: (acx, "a_c cos 2θ_c [-]"), theta_c: (acy, "a_c sin 2θ_c [-]"),
             a_n: (anx, "a_n cos 2θ_n for the 1/f̄_n weight [-]"),
             theta_n: (any_, "a_n sin 2θ_n [-]"),
             a_g: (agx, "a_g cos 2θ_g [-]"), theta_g: (agy, "a_g sin 2θ_g [-]")}
INPUTS_XY = tuple(CARTESIAN.get(s, (s, d)) for s, d in INPUTS)
OUT_NAMES_XY = ("dZ", "dacx", "dacy", "dWx", "dWy", "dZ_loss", "dZ_gain")
HALF_WIDTHS = (
    (phis_L, "loss half-width φ*_L ∈ [0, π] (from second_order.positive_half_width) [rad]"),
    (phis_G, "gain half-width φ*_G ∈ [0, π] [rad]"),
)
OUT_NAMES = ("dZ", "da_c", "dtheta_c", "dWx", "dWy", "dZ_loss", "dZ_gain")
#: the kernels' tuple parameters, in order over INPUTS (or INPUTS_XY) + HALF_WIDTHS
GROUPS = (("state", 3), ("stress", 3), ("stress_rate", 3), ("strain_rate", 3), ("loss", 3),
          ("gain", 5), ("half_widths", 2))


def moments(A_, Bc, Bs, wx, wy, ps):
    """(M0, Re M2, Im M2) for ⟨A + Bc cos φ + Bs sin φ⟩₊ (1 + wx cos φ + wy sin φ) at ps."""
    B_ = sp.sqrt(Bc**2 + Bs**2)
    cpsi, spsi = Bc / B_, Bs / B_
    wc = wx * cpsi + wy * spsi  # w cos δ, δ = α − ψ
    ws = wy * cpsi - wx * spsi  # w sin δ
    I_, J_, _ = core_integrals(A_, B_, wc, ps)
    _, _, K_ = core_integrals(A_, B_, 0, ps)
    m2x = cpsi * J_ - spsi * ws * K_
    m2y = spsi * J_ + cpsi * ws * K_
    return I_, m2x, m2y


def rates(cartesian=False):
    """Rates for the (Z, a_c, θ_c) state, or for (Z, acx, acy) with every anisotropy given by
    its Cartesian components (``cartesian``: a_c, a_n, a_g → (x, y) = a (cos 2θ, sin 2θ))."""
    if cartesian:
        cx, cy, nx, ny, gx, gy = acx, acy, anx, any_, agx, agy
    else:
        cx, cy = a_c * sp.cos(2 * theta_c), a_c * sp.sin(2 * theta_c)
        nx, ny = a_n * sp.cos(2 * theta_n), a_n * sp.sin(2 * theta_n)
        gx, gy = a_g * sp.cos(2 * theta_g), a_g * sp.sin(2 * theta_g)
    pdot = dp - depsv * p
    sdd, sdxy = dsnd - depsv * snd, dsnxy - depsv * snxy
    cn = 1 + (cx * nx + cy * ny) / 2
    m0, m2x, m2y = moments(-pdot, -2 * sdd, -2 * sdxy, -nx, -ny, phis_L)
    dZ_L = -P0 * Z * cn * m0 / (2 * sp.pi * p)
    dWx_L, dWy_L = (-P0 * Z * cn * m / (sp.pi * p) for m in (m2x, m2y))
    g0, g2x, g2y = moments(depsv / 2, de_d, de_xy, gx, gy, phis_G)
    gain = rho_hat * chi_g * ell_over_d
    dZ_G = gain * g0 / (2 * sp.pi)
    dWx_G, dWy_G = gain * g2x / sp.pi, gain * g2y / sp.pi
    dZ = dZ_L + dZ_G
    dWx, dWy = dWx_L + dWx_G, dWy_L + dWy_G
    if cartesian:
        return (dZ, (dWx - acx * dZ) / Z, (dWy - acy * dZ) / Z, dWx, dWy, dZ_L, dZ_G)
    c2, s2 = sp.cos(2 * theta_c), sp.sin(2 * theta_c)
    w_par = dWx * c2 + dWy * s2
    w_perp = -dWx * s2 + dWy * c2
    da_c = (w_par - a_c * dZ) / Z
    dtheta_c = w_perp / (2 * a_c * Z)
    return (dZ, da_c, dtheta_c, dWx, dWy, dZ_L, dZ_G)


def benchmark():
    """(Z/Z0, a_c) of the drained-biaxial benchmark, integrated over the loss sector."""
    f = sp.Symbol("f", real=True)
    ps = sp.acos(-1 / (2 * omega_n))
    drop = (1 + 2 * omega_n * eta * sp.cos(f)) / (1 - eta) - 1
    z_ratio = 1 + 2 * sp.integrate(drop, (f, ps, sp.pi)) / (2 * sp.pi)
    w = 2 * sp.integrate(drop * sp.cos(f), (f, ps, sp.pi)) / (2 * sp.pi)
    return sp.simplify(z_ratio), sp.simplify(2 * w / z_ratio)


def _check_benchmark_against_theory(zr, ac):
    ps = sp.acos(-1 / (2 * omega_n))
    zr_th = 1 - eta / (1 - eta) * (2 * omega_n * sp.sin(ps) - (sp.pi - ps)) / sp.pi
    ac_th = (eta / (1 - eta) * (2 * omega_n * ((sp.pi - ps) - sp.sin(2 * ps) / 2)
                                - 2 * sp.sin(ps)) / (sp.pi * zr_th))
    for e1, e2 in ((zr, zr_th), (ac, ac_th)):
        for vals in ({eta: sp.Rational(9, 20), omega_n: sp.Rational(3, 5)},
                     {eta: sp.Rational(1, 5), omega_n: 1}):
            assert abs(float((e1 - e2).subs(vals).evalf(30))) < 1e-25


def kernel_specs():
    outs = rates()
    args = INPUTS + HALF_WIDTHS
    docs = ("dZ/ds, losses plus gains [per unit s]", "da_c/ds [per unit s]",
            "dθ_c/ds (inf/NaN at a_c = 0; see second_order.second_order_rates) [rad per unit s]",
            "d(Z a_c cos 2θ_c)/ds [per unit s]", "d(Z a_c sin 2θ_c)/ds [per unit s]",
            "loss part of dZ/ds (≤ 0) [per unit s]", "gain part of dZ/ds (≥ 0) [per unit s]")
    wrt = sp.Matrix([s for s, _ in INPUTS])
    jac = sp.Matrix(outs[:5]).jacobian(wrt)
    zr, ac = benchmark()
    _check_benchmark_against_theory(zr, ac)
    outs_xy = rates(cartesian=True)
    docs_xy = (docs[0], "d(a_c cos 2θ_c)/ds [per unit s]", "d(a_c sin 2θ_c)/ds [per unit s]",
               *docs[3:])
    jac_xy = sp.Matrix(outs_xy[:5]).jacobian(sp.Matrix([s for s, _ in INPUTS_XY]))
    return [
        KernelSpec("second_order_rates_xy_core", INPUTS_XY + HALF_WIDTHS,
                   tuple((n, e, d) for n, e, d in zip(OUT_NAMES_XY, outs_xy, docs_xy)),
                   "second_order_rates_core for the Cartesian state (Z, a_c cos 2θ_c, "
                   "a_c sin 2θ_c), regular at a_c = 0; anisotropies a_n, a_g Cartesian too.",
                   groups=GROUPS),
        KernelSpec("second_order_rates_xy_core_jac", INPUTS_XY + HALF_WIDTHS,
                   (("jac", jac_xy, "rows (dZ, dacx, dacy, dWx, dWy), columns d/d(the 20 "
                     "inputs before phis_L, in order)"),),
                   "Jacobian of second_order_rates_xy_core (half-widths fixed: exact by Leibniz).",
                   matrix=True, groups=GROUPS),
        KernelSpec("second_order_rates_core", args,
                   tuple((n, e, d) for n, e, d in zip(OUT_NAMES, outs, docs)),
                   "Closed-form (Z, a_c, θ_c) rates of the second-order representation "
                   "(docs/theory.md §6) at given half-widths.", groups=GROUPS),
        KernelSpec("second_order_rates_core_jac", args,
                   (("jac", jac, "rows (dZ, da_c, dθ_c, dWx, dWy), columns d/d(the 20 inputs "
                     "before phis_L, in order)"),),
                   "Jacobian of second_order_rates_core w.r.t. its 20 physical inputs "
                   "(half-widths fixed: exact by Leibniz).", matrix=True, groups=GROUPS),
        KernelSpec("benchmark_drained_biaxial",
                   ((eta, "stress ratio η = q/p, 0 ≤ η ≤ 1/(2ω_n) [-]"),
                    (omega_n, "normal share of the deviator, 1/2 < ω_n ≤ 1 [-]")),
                   (("Z_ratio", zr, "Z/Z0 [-]"), ("a_c", ac, "fabric anisotropy [-]")),
                   "Analytic benchmark of docs/theory.md (exponential PDF, no gains, isotropic "
                   "start, drained biaxial, constant ω_n)."),
    ]
