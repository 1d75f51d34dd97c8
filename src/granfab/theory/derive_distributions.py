"""Force-PDF families of hypothesis H2 (docs/theory.md), derived symbolically.

H2: in every direction the normal force normalised by the directional mean, ξ = f_n/f̄_n(θ),
follows one PDF P(ξ) with unit area and unit mean. The loss law needs, per family,

* the PDF P(x) and the CDF C_P(x) = ∫_0^x P (the first-order loss fraction λ = C_P(x));
* P(0), the slope of C_P at the origin (the linear, rate-form loss coefficient);
* the mean residual R(u) = ∫_u^∞ (ξ − u) P(ξ) dξ: under a uniform shift u (H3) the surviving
  contacts keep T'/T = R(u) of the directional normal force, so the exact finite-step loss
  fraction is C_P(R⁻¹(T'/T)); dR/du = C_P(u) − 1 (used by the Newton inversion in
  :mod:`granfab.theory.kernels`).

Families (all valid for every x ≥ 0; parameters in brackets):

* exponential, P = e^{-ξ}: C = 1 − e^{-x}, R = e^{-u}, P(0) = 1 (memoryless: N'/N = T'/T exactly);
* Radjai et al. (1996) power law below the mean, exponential above [α ∈ [0, 1)]:
  P = k ξ^{-α} (ξ < 1), k e^{β(1-ξ)} (ξ ≥ 1) with β = √((1−α)(2−α)), k = 1/(1/(1−α) + 1/β)
  fixed by unit area and mean (derived and checked below); C = k x^{1−α}/(1−α) for x ≤ 1;
* gamma (q-model family, Coppersmith et al. 1996) [shape k_g > 0]: P = k^k ξ^{k−1} e^{−kξ}/Γ(k),
  C = P(k, kx) (regularised lower incomplete gamma), P(0) = 0 for k > 1;
* delta, P = δ(ξ − 1): C = H(x − 1), R = ⟨1 − u⟩₊, P(0) = 0 (Jenkins & Strack 1993 cut-off).
"""

from __future__ import annotations

import sympy as sp

from granfab.theory.derive_codegen import KernelSpec

TITLE = "Force-PDF families of H2 (docs/theory.md): PDF, CDF, mean residual, P(0)."
SOURCE = "granfab.theory.derive_distributions"
MODULE = "distributions"

x = sp.Symbol("x", nonnegative=True)
u = sp.Symbol("u", nonnegative=True)
xi = sp.Symbol("xi", positive=True)
alpha = sp.Symbol("alpha", nonnegative=True)
k_g = sp.Symbol("k_g", positive=True)


class GammaIncP(sp.Function):
    """Regularised lower incomplete gamma P(a, y), printed as ``gammainc_p`` (special.py)."""

    nargs = 2

    def fdiff(self, argindex=2):
        a, y = self.args
        if argindex == 2:
            return y ** (a - 1) * sp.exp(-y) / sp.gamma(a)
        raise sp.ArgumentIndexError(self, argindex)

    def _pythoncode(self, printer):
        a, y = self.args
        return f"gammainc_p({printer.doprint(a)}, {printer.doprint(y)})"

    def _eval_evalf(self, prec):
        a, y = (arg._eval_evalf(prec) for arg in self.args)
        return sp.lowergamma(a, y).evalf(prec) / sp.gamma(a).evalf(prec)


def radjai_constants(a=alpha):
    """(β, k) of the Radjai family from unit area and unit mean."""
    beta = sp.sqrt((1 - a) * (2 - a))
    k = 1 / (1 / (1 - a) + 1 / beta)
    return beta, k


def _check_radjai_normalisation():
    """Unit area and unit mean of the Radjai family, checked symbolically at generation."""
    beta, k = radjai_constants()
    area = k / (1 - alpha) + k / beta
    mean = k / (2 - alpha) + k * (1 / beta + 1 / beta**2)
    assert sp.simplify(area - 1) == 0
    assert sp.simplify(mean - 1) == 0


def family_expressions():
    """Dict family -> dict(pdf, cdf, residual, p0) as sympy expressions, and parameters."""
    _check_radjai_normalisation()
    beta, k = radjai_constants()
    bt, kk = sp.symbols("beta k", positive=True)  # integrate with positive placeholders
    fam = {}
    fam["exponential"] = dict(
        params=(),
        pdf=sp.exp(-x), cdf=1 - sp.exp(-x), residual=sp.exp(-u), p0=sp.Integer(1),
    )
    # Radjai: C and R from the two branches, integrated here rather than typed in.
    pdf_low, pdf_high = kk * xi ** (-alpha), kk * sp.exp(bt * (1 - xi))
    values = {bt: beta, kk: k}
    cdf_low = sp.integrate(pdf_low, (xi, 0, x), conds="none")
    cdf_high = kk / (1 - alpha) + sp.integrate(pdf_high, (xi, 1, x), conds="none")
    res_low = 1 - u + sp.integrate((u - xi) * pdf_low, (xi, 0, u), conds="none")
    res_high = sp.integrate((xi - u) * pdf_high, (xi, u, sp.oo), conds="none")
    # Readable closed forms, checked against the integrals (the integrals' own printed form
    # divides u**2 by u**alpha, which is 0/0 at u = 0).
    closed_low = 1 - u + kk * u ** (2 - alpha) / ((1 - alpha) * (2 - alpha))
    assert sp.simplify(res_low - closed_low) == 0
    assert sp.simplify(res_high - kk / bt**2 * sp.exp(bt * (1 - u))) == 0
    res_low, res_high = closed_low, kk / bt**2 * sp.exp(bt * (1 - u))
    cdf_low, cdf_high, res_low, res_high = (
        sp.simplify(e).subs(values) for e in (cdf_low, cdf_high, res_low, res_high))
    fam["radjai"] = dict(
        params=((alpha, "power-law exponent α below the mean, 0 ≤ α < 1 [-]"),),
        pdf=sp.Piecewise((k * x ** (-alpha), x < 1), (k * sp.exp(beta * (1 - x)), True)),
        cdf=sp.Piecewise((cdf_low, x <= 1), (cdf_high, True)),
        residual=sp.Piecewise((res_low, u <= 1), (res_high, True)),
        p0=sp.Piecewise((k, sp.Eq(alpha, 0)), (sp.oo, True)),
    )
    fam["gamma"] = dict(
        params=((k_g, "gamma shape k > 0 (k = 1 is the exponential) [-]"),),
        pdf=k_g**k_g * x ** (k_g - 1) * sp.exp(-k_g * x) / sp.gamma(k_g),
        cdf=GammaIncP(k_g, k_g * x),
        residual=1 - GammaIncP(k_g + 1, k_g * u) - u * (1 - GammaIncP(k_g, k_g * u)),
        p0=sp.Piecewise((sp.Integer(0), k_g > 1), (sp.Integer(1), sp.Eq(k_g, 1)), (sp.oo, True)),
    )
    fam["delta"] = dict(
        params=(),
        pdf=sp.Integer(0),
        cdf=sp.Piecewise((sp.Integer(0), x < 1), (sp.Integer(1), True)),
        residual=sp.Piecewise((1 - u, u < 1), (sp.Integer(0), True)),
        p0=sp.Integer(0),
    )
    return fam


def kernel_specs():
    """The kernels of ``_generated/distributions.py``."""
    specs = []
    xd = (x, "normalised force ξ = f_n/f̄_n(θ), or a relative force drop x ≥ 0 [-]")
    ud = (u, "uniform shift of the normalised forces, u ≥ 0 [-]")
    for name, f in family_expressions().items():
        params = f["params"]
        specs.append(KernelSpec(
            f"{name}_pdf", (xd, *params), (("P", f["pdf"], "probability density P(x) [-]"),),
            f"PDF of the {name} force family (unit area, unit mean)"
            + ("; the delta family has no density, 0 is returned." if name == "delta" else ".")))
        specs.append(KernelSpec(
            f"{name}_cdf", (xd, *params), (("C", f["cdf"], "C_P(x) = ∫_0^x P [-]"),),
            f"CDF of the {name} force family: the first-order loss fraction λ = C_P(x) (H2, H3)."))
        specs.append(KernelSpec(
            f"{name}_residual", (ud, *params),
            (("R", f["residual"], "R(u) = ∫_u^∞ (ξ − u) P(ξ) dξ, the surviving share T'/T [-]"),),
            f"Mean residual of the {name} family: a uniform shift u keeps T'/T = R(u) (H3)."))
        specs.append(KernelSpec(
            f"{name}_p0", params,
            (("P0", f["p0"], "P(0), the slope of C_P at 0 (inf if none) [-]"),),
            f"P(0) of the {name} family: the coefficient of the linear (rate-form) loss law."))
    beta, k = radjai_constants()
    specs.append(KernelSpec(
        "radjai_constants", ((alpha, "power-law exponent α, 0 ≤ α < 1 [-]"),),
        (("beta", beta, "exponential decay rate β above the mean [-]"),
         ("k", k, "prefactor k of the power-law branch [-]")),
        "β and k of the Radjai family, fixed by unit area and unit mean."))
    return specs
