"""Directional driver and contact-loss fraction (docs/theory.md), derived symbolically.

Driver (H1). The total normal force per unit angle is fixed by the normal-force stress alone,
T(θ) = A/(π ℓ̄) [p + 2 n·s^n·n], with n·s^n·n = snd cos 2θ + snxy sin 2θ (docs/theory.md, general
non-coaxial form). At constant ℓ̄ and with the cell area following the logarithmic volumetric
strain, d ln A = −dε_v (compression positive),

    d ln T/ds = (ṗ + 2 n·ṡ^n·n)/(p + 2 n·s^n·n) − ε̇_v,
    ΔT/T = [(p + Δp + 2 n·(s^n+Δs^n)·n)/(p + 2 n·s^n·n)] e^{−Δε_v} − 1,

whose first order is ΔT/T = (Δp + 2Δq_n cos 2θ)/(p + 2q_n cos 2θ) − Δε_v.

Losses (H2, H3). Under a uniform force shift in a direction the fraction of its contacts lost is
λ = C_P(x), x = ⟨−ΔT/T⟩₊ to first order (the exact finite-step form uses the mean residual, see
derive_distributions). The rate form on an angular grid is dN/ds = −P(0) N ⟨−d ln T/ds⟩₊ (exact
for the exponential PDF at any step).

Force fluctuations. Increments Δf = −s + ζ, ζ ~ N(0, s_f²), give the loss fraction
λ = P(0) S(x̄, σ_x) with x̄ = −ΔT/T (signed), σ_x = s_f/f̄_n and the Gaussian-smoothed positive
part S(v, σ) = σ φ(v/σ) + v Φ(v/σ) (S → ⟨v⟩₊ as σ → 0; ∂S/∂v = Φ, ∂S/∂σ = φ). This is
(P(0)/f̄_n)[s_f φ(m/s_f) − m Φ(−m/s_f)] with m = −s. Its rate form uses a spread rate σ̇_x
(homogeneous of degree one when the spread grows in proportion to the increment).

Direction-dependent P(0) (choice, documented in docs/theory.md): P0(θ) = P0 [1 + b cos 2(θ−θ_ref)],
|b| ≤ 1; b < 0 with θ_ref the major stress direction raises P(0) laterally, as DEM shows.
"""

from __future__ import annotations

import sympy as sp

from granfab.theory.derive_codegen import KernelSpec, grouped, variant

TITLE = "Directional loss driver, loss fractions and per-bin loss rates (docs/theory.md)."
SOURCE = "granfab.theory.derive_loss"
MODULE = "loss"

theta, theta_ref = sp.symbols("theta theta_ref", real=True)
p = sp.Symbol("p", positive=True)
snd, snxy, dp, dsnd, dsnxy, depsv = sp.symbols("snd snxy dp dsnd dsnxy depsv", real=True)
N, P0 = sp.symbols("N P0", nonnegative=True)
sx, b = sp.symbols("sx b", real=True)
v, sig = sp.symbols("v sig", real=True)
dToT = sp.Symbol("dToT", real=True)
area, ell = sp.symbols("area ell", positive=True)
c2, s2 = sp.symbols("c2 s2", real=True)
ANGLE_ARGS = {theta: ((c2, "cos 2θ of the contact direction [-]"),
                      (s2, "sin 2θ of the contact direction [-]"))}
ANGLE_SUBS = {sp.cos(2 * theta): c2, sp.sin(2 * theta): s2}
ANGLE_DOC = "Variant taking (cos 2θ, sin 2θ) instead of θ (no transcendental call per bin)."

DOC = {
    theta: "contact direction θ from +x, counter-clockwise [rad]",
    p: "mean stress p > 0 [N/m]",
    snd: "normal-force deviator (σ^n_xx−σ^n_yy)/2 [N/m]",
    snxy: "normal-force shear σ^n_xy [N/m]",
    dp: "rate (or increment) of p [N/m per unit s]",
    dsnd: "rate (or increment) of snd [N/m per unit s]",
    dsnxy: "rate (or increment) of snxy [N/m per unit s]",
    depsv: "rate (or increment) of the volumetric strain, compression positive [-]",
    N: "contact density of the bin, any unit (e.g. contacts per particle per rad)",
    P0: "P(0) of the force PDF in this direction [-]",
    sx: "relative spread of the force increments s_f/f̄_n (or its rate) [-]",
    b: "direction modulation of P(0), |b| ≤ 1 [-]",
    theta_ref: "reference direction of the P(0) modulation [rad]",
    v: "signed argument [any unit]",
    sig: "Gaussian spread σ ≥ 0 [same unit as v]",
    dToT: "relative change of the directional normal force ΔT/T [-]",
    area: "cell area A [m²]",
    ell: "mean branch length ℓ̄ [m]",
}


def positive_part(y):
    """⟨y⟩₊ as a Piecewise, so that its derivative is the Heaviside step with H(0) = 0."""
    return sp.Piecewise((y, y > 0), (0, True))


def smoothed_positive_part(val, spread):
    """S(v, σ) = σ φ(v/σ) + v Φ(v/σ), with the limit ⟨v⟩₊ at σ = 0."""
    z = val / spread
    pdf = sp.exp(-z**2 / 2) / sp.sqrt(2 * sp.pi)
    cdf = sp.erfc(-z / sp.sqrt(2)) / 2
    return sp.Piecewise((positive_part(val), sp.Le(spread, 0)), (spread * pdf + val * cdf, True))


def nsn(theta_, d, xy):
    return d * sp.cos(2 * theta_) + xy * sp.sin(2 * theta_)


def dlnT_rate():
    return (dp + 2 * nsn(theta, dsnd, dsnxy)) / (p + 2 * nsn(theta, snd, snxy)) - depsv


def dT_over_T_finite():
    ratio = (p + dp + 2 * nsn(theta, snd + dsnd, snxy + dsnxy)) / (p + 2 * nsn(theta, snd, snxy))
    return ratio * sp.exp(-depsv) - 1


def loss_rate_bin():
    return -P0 * N * positive_part(-dlnT_rate())


def loss_rate_bin_fluct():
    return -P0 * N * smoothed_positive_part(-dlnT_rate(), sx)


def _args(*syms):
    return tuple((s, DOC[s]) for s in syms)


def kernel_specs():
    drv = (theta, p, snd, snxy, dp, dsnd, dsnxy, depsv)
    specs = [
        KernelSpec("dlnT_rate", _args(*drv),
                   (("r", dlnT_rate(), "d ln T/ds in direction θ [per unit s]"),),
                   "Rate of the log directional normal force (H1), general non-coaxial form."),
        KernelSpec("dT_over_T", _args(*drv),
                   (("dT", dT_over_T_finite(), "finite relative change ΔT/T [-]"),),
                   "Finite-increment ΔT/T (H1); the d* arguments are increments here."),
        KernelSpec("T_density", _args(theta, p, snd, snxy, area, ell),
                   (("T", area / (sp.pi * ell) * (p + 2 * nsn(theta, snd, snxy)),
                     "total normal force per unit angle T(θ) [N/rad per unit thickness]"),),
                   "T(θ) = A/(π ℓ̄)[p + 2 n·s^n·n] (docs/theory.md)."),
        KernelSpec("smoothed_positive_part", _args(v, sig),
                   (("S", smoothed_positive_part(v, sig), "σ φ(v/σ) + v Φ(v/σ) [unit of v]"),
                    ("dS_dv", sp.diff(smoothed_positive_part(v, sig), v), "∂S/∂v = Φ(v/σ) [-]"),
                    ("dS_dsig", sp.diff(smoothed_positive_part(v, sig), sig),
                     "∂S/∂σ = φ(v/σ) [-]")),
                   "Expected positive part E⟨v + ζ⟩₊ of a Gaussian ζ ~ N(0, σ²); ⟨v⟩₊ at σ = 0."),
        KernelSpec("loss_fraction_fluct", _args(dToT, sx, P0),
                   (("lam", P0 * smoothed_positive_part(-dToT, sx),
                     "fraction of the bin's contacts lost [-]"),),
                   "Loss fraction with Gaussian force-increment scatter (docs/theory.md); "
                   "P0 ⟨−ΔT/T⟩₊ as sx → 0."),
        KernelSpec("p0_directional", _args(P0, b, theta, theta_ref),
                   (("P0_theta", P0 * (1 + b * sp.cos(2 * (theta - theta_ref))),
                     "P(0|θ) [-]"),),
                   "Direction-dependent P(0|θ) = P0 [1 + b cos 2(θ − θ_ref)] (relaxes H2)."),
    ]
    rate_args = (N, P0, *drv)
    rate = loss_rate_bin()
    specs.append(KernelSpec(
        "loss_rate_bin", _args(*rate_args),
        (("dN", rate, "dN/ds of the bin, ≤ 0 [unit of N per unit s]"),),
        "Per-bin loss rate dN/ds = −P(0) N ⟨−d ln T/ds⟩₊ (H1–H3; exact for the exponential PDF)."))
    wrt = (N, p, snd, snxy, dp, dsnd, dsnxy, depsv)
    specs.append(KernelSpec(
        "loss_rate_bin_jac", _args(*rate_args),
        (("jac", sp.Matrix([[rate]]).jacobian(sp.Matrix(wrt)),
          "row d(dN/ds)/d(N, p, snd, snxy, dp, dsnd, dsnxy, depsv)"),),
        "Gradient of loss_rate_bin (Heaviside convention: zero on the switching surface).",
        matrix=True))
    fl_args = (N, P0, sx, *drv)
    fl = loss_rate_bin_fluct()
    specs.append(KernelSpec(
        "loss_rate_bin_fluct", _args(*fl_args),
        (("dN", fl, "dN/ds of the bin, ≤ 0 [unit of N per unit s]"),),
        "Per-bin loss rate with force-increment scatter: −P0 N S(−d ln T/ds, sx), sx a spread "
        "rate (docs/theory.md)."))
    specs.append(KernelSpec(
        "loss_rate_bin_fluct_jac", _args(*fl_args),
        (("jac", sp.Matrix([[fl]]).jacobian(sp.Matrix((*wrt, sx))),
          "row d(dN/ds)/d(N, p, snd, snxy, dp, dsnd, dsnxy, depsv, sx)"),),
        "Gradient of loss_rate_bin_fluct.", matrix=True))
    by_name = {spec.name: spec for spec in specs}
    for name in ("dlnT_rate", "loss_rate_bin", "loss_rate_bin_jac", "loss_rate_bin_fluct",
                 "loss_rate_bin_fluct_jac"):
        cs_name = name.replace("_jac", "_cs_jac") if name.endswith("_jac") else name + "_cs"
        specs.append(variant(by_name[name], cs_name, ANGLE_ARGS, ANGLE_SUBS, ANGLE_DOC))
    # the scatter kernels of the angle form take 12 (13 with out) scalars: the stress and its
    # rate as tuples (p, snd, snxy), (dp, dsnd, dsnxy)
    groups = ((None, 5), ("stress", 3), ("stress_rate", 3), (None, 1))
    return [grouped(s, *groups) if s.name.startswith("loss_rate_bin_fluct_cs") else s
            for s in specs]
