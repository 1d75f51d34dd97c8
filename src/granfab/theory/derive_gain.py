"""Contact-gain law (docs/theory.md), derived symbolically.

Homogeneous-strain approach of a near pair along n: Δa = ℓ̄ Δε_nn, Δε_nn = n·Δε·n =
Δε_xx cos²θ + Δε_yy sin²θ + 2Δε_xy sinθ cosθ (compression positive). The mean approach is
χ_g Δa (approach efficiency χ_g) with Gaussian pair-to-pair scatter s_g. With a gap density
ρ_g(0⁺) at contact (dimensionless ρ̂_g = d̄ ρ_g(0⁺), per particle) and the near-pair direction
density E_g(θ) = [1 + a_g cos 2(θ−θ_g)]/2π, the gains per particle per unit angle are

    γ(θ)/N_p = ½ E_g(θ) ρ̂_g S(v̄, ŝ_g),   v̄ = χ_g (ℓ̄/d̄) Δε_nn,   ŝ_g = s_g/d̄,

with S(v, σ) = σ φ(v/σ) + v Φ(v/σ) (→ ⟨v⟩₊ as σ → 0), so that Z = 2 ∫_0^{2π} n(θ) dθ for a
density n(θ) of contacts per particle per radian. The increment is capped by the near neighbours
available in that direction (``avail``, same unit; pass ``math.inf`` for no cap). The same
expression with rates in place of increments is the rate form (homogeneous of degree one when
the scatter grows in proportion to the strain increment).
"""

from __future__ import annotations

import sympy as sp

from granfab.theory.derive_codegen import KernelSpec
from granfab.theory.derive_loss import smoothed_positive_part

TITLE = "Contact-gain law (docs/theory.md): gains per particle per unit angle."
SOURCE = "granfab.theory.derive_gain"
MODULE = "gain"

theta, theta_g = sp.symbols("theta theta_g", real=True)
de_xx, de_yy, de_xy = sp.symbols("de_xx de_yy de_xy", real=True)
rho_hat, chi_g, ell_over_d = sp.symbols("rho_hat chi_g ell_over_d", nonnegative=True)
a_g = sp.Symbol("a_g", real=True)
s_g = sp.Symbol("s_g", nonnegative=True)
avail = sp.Symbol("avail", nonnegative=True)
c2, s2, agx, agy = sp.symbols("c2 s2 agx agy", real=True)

DOC = {
    theta: "pair direction θ [rad]",
    de_xx: "strain increment (or rate) ε_xx, compression positive [-]",
    de_yy: "strain increment (or rate) ε_yy [-]",
    de_xy: "strain increment (or rate) ε_xy, tensor shear [-]",
    rho_hat: "gap density at contact per particle per mean diameter ρ̂_g = d̄ ρ_g(0⁺) [-]",
    a_g: "anisotropy of the near-pair directions a_g [-]",
    theta_g: "direction θ_g of the near-pair anisotropy [rad]",
    chi_g: "approach efficiency χ_g [-]",
    ell_over_d: "mean branch length over mean diameter ℓ̄/d̄ [-]",
    s_g: "scatter of the approach over d̄, ŝ_g = s_g/d̄ (or its rate) [-]",
    avail: "near neighbours available per particle per rad in this direction (cap) [1/rad]",
}


def eps_nn(theta_=theta):
    c, s = sp.cos(theta_), sp.sin(theta_)
    return de_xx * c**2 + de_yy * s**2 + 2 * de_xy * s * c


def gain_density(spread=s_g):
    Eg = (1 + a_g * sp.cos(2 * (theta - theta_g))) / (2 * sp.pi)
    vbar = chi_g * ell_over_d * eps_nn()
    return Eg * rho_hat * smoothed_positive_part(vbar, spread) / 2


def gain_density_cs(spread=s_g):
    """gain_density in terms of (cos 2θ, sin 2θ) and (a_g cos 2θ_g, a_g sin 2θ_g)."""
    Eg = (1 + agx * c2 + agy * s2) / (2 * sp.pi)
    e_nn = (de_xx + de_yy) / 2 + (de_xx - de_yy) / 2 * c2 + de_xy * s2
    return Eg * rho_hat * smoothed_positive_part(chi_g * ell_over_d * e_nn, spread) / 2


def kernel_specs():
    base = (theta, de_xx, de_yy, de_xy, rho_hat, a_g, theta_g, chi_g, ell_over_d)
    args = tuple((s, DOC[s]) for s in (*base, s_g))
    g = gain_density()
    g0 = gain_density(sp.Integer(0))
    cs_doc = {c2: "cos 2θ [-]", s2: "sin 2θ [-]", agx: "a_g cos 2θ_g [-]", agy: "a_g sin 2θ_g [-]"}
    cs_base = (c2, s2, de_xx, de_yy, de_xy, rho_hat, agx, agy, chi_g, ell_over_d)
    cs_args = tuple((s, cs_doc.get(s) or DOC[s]) for s in (*cs_base, s_g))
    return [
        KernelSpec("gain_bin_cs", cs_args,
                   (("gamma", gain_density_cs(), "gains per particle per rad [1/rad]"),),
                   "gain_bin with (cos 2θ, sin 2θ) and the Cartesian near-pair anisotropy "
                   "(no transcendental call per bin)."),
        KernelSpec("gain_bin_sharp_cs", cs_args[:-1],
                   (("gamma", gain_density_cs(sp.Integer(0)), "gains per particle per rad "
                     "[1/rad]"),),
                   "gain_bin_sharp with (cos 2θ, sin 2θ) and the Cartesian near-pair anisotropy."),
        KernelSpec("eps_nn", tuple((s, DOC[s]) for s in (theta, de_xx, de_yy, de_xy)),
                   (("e_nn", eps_nn(), "normal strain n·Δε·n along θ [-]"),),
                   "Normal strain along θ (homogeneous-strain approach per unit ℓ̄)."),
        KernelSpec("gain_bin", args,
                   (("gamma", g, "gains per particle per rad [1/rad]"),),
                   "Gains per particle per unit angle with approach scatter (docs/theory.md)."),
        KernelSpec("gain_bin_sharp", tuple((s, DOC[s]) for s in base),
                   (("gamma", g0, "gains per particle per rad [1/rad]"),),
                   "s_g → 0 limit: ½ E_g ρ̂_g χ_g (ℓ̄/d̄) ⟨Δε_nn⟩₊ (docs/theory.md)."),
        KernelSpec("gain_bin_capped", (*args, (avail, DOC[avail])),
                   (("gamma", sp.Min(g, avail), "gains per particle per rad [1/rad]"),),
                   "gain_bin capped by the available near neighbours in the direction."),
    ]
