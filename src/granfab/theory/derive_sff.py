"""Stress–force–fabric (SFF) relation (docs/theory.md): inversions and tangential closures.

With the second-order forms E(θ) = [1 + a_c cos 2(θ−θ_c)]/2π, f̄_n = f0[1 + a_n cos 2(θ−θ_n)],
f̄_t = −f0 a_t sin 2(θ−θ_t) and a direction-independent branch length ℓ̄ (Rothenburg & Bathurst
1989), the stress is, with g = m_v ℓ̄ f0/4 and the complex notation X = x e^{2iα} for a traceless
symmetric tensor x e(α) (X = X_xx + i X_xy):

    p = g [2 + Re(C N̄)],   s^n = g (C + N),   s^t = g T,   C = a_c e^{2iθ_c}, N = a_n e^{2iθ_n},
    T = a_t e^{2iθ_t},  m_v = Zφ/(2π⟨R²⟩).

Given the stress (p, s) and the fabric (Z, φ, a_c, θ_c), one closure fixes the split s = s^n + s^t
and the force parameters follow in closed form. Let r = s^n/p (ω_n closure) or s/p (κ closure),
ρ = Re(C r̄) and u = Re(C N̄) = a_c a_n cos 2(θ_c−θ_n):

* ω_n closure, s^n = ω_n s (coaxial reading of ω_n = q_n/q):  u = (2ρ − a_c²)/(1 − ρ),
  N = r(2 + u) − C, T = (1−ω_n) s/g;
* κ closure, T = κ N:  u = (2ρ − a_c²)/(1 + κ − ρ),  N = [r(2 + u) − C]/(1 + κ);
* best fit (Liao et al. 1997; minimum-norm forces), f̄ = σ·F⁻¹·n/(m_v ℓ̄): f0 = tr M/2 and
  f0 N = f0 T = dev sym M with M = σ F⁻¹/(m_v ℓ̄), plus a uniform tangential force f_t0 from the
  skew part of M when σ and F are not coaxial; s^n is the exact normal-force stress.

In the coaxial case these reduce to the coaxial inversions of docs/theory.md
(a_n = (2r − a_c)/(1 − r a_c) etc.; checked below at generation time). Outputs are Cartesian
components (a_n cos 2θ_n, a_n sin 2θ_n), which are smooth and signed; ``asym`` is the skew stress −g
Im(C T̄) that equilibrium requires to vanish
(non-zero only for non-coaxial states).

Stress arguments are compression positive: p = (σ_xx+σ_yy)/2, sd = (σ_xx−σ_yy)/2, sxy = σ_xy.
"""

from __future__ import annotations

import sympy as sp

from granfab.theory.derive_codegen import KernelSpec

TITLE = "SFF inversions and tangential closures (docs/theory.md): force parameters and s^n."
SOURCE = "granfab.theory.derive_sff"
MODULE = "sff"

p = sp.Symbol("p", positive=True)
sd, sxy = sp.symbols("sd sxy", real=True)
Z, phi, R2, ell = sp.symbols("Z phi R2 ell", positive=True)
a_c, theta_c = sp.symbols("a_c theta_c", real=True)
omega_n, kappa = sp.symbols("omega_n kappa", real=True)
q = sp.Symbol("q", real=True)

ARG_DOC = {
    p: "mean stress p = (σ_xx+σ_yy)/2, compression positive [Pa·m = N/m in 2D]",
    sd: "deviator component (σ_xx−σ_yy)/2 [N/m]",
    sxy: "shear stress σ_xy (tensor shear) [N/m]",
    Z: "coordination number Z = 2N_c/N_p [-]",
    phi: "solid fraction φ [-]",
    R2: "mean squared radius ⟨R²⟩ [m²]",
    ell: "mean branch length ℓ̄ [m]",
    a_c: "fabric anisotropy a_c, |a_c| < 1 [-]",
    theta_c: "fabric direction θ_c from +x, counter-clockwise [rad]",
    omega_n: "normal share of the deviator ω_n = q_n/q [-]",
    kappa: "tangential closure κ = a_t/a_n [-]",
    q: "deviator q = (σ_1−σ_2)/2 along the common axis (signed) [N/m]",
}


def _fabric_components():
    """(Re C, Im C) = a_c (cos 2θ_c, sin 2θ_c)."""
    return a_c * sp.cos(2 * theta_c), a_c * sp.sin(2 * theta_c)


def _contact_density():
    return Z * phi / (2 * sp.pi * R2)


def _finish(g, Nr, Ni, Tr, Ti, Cr, Ci):
    """Outputs shared by the closures: f0, a_n and a_t components, s^n, skew stress."""
    f0 = 4 * g / (_contact_density() * ell)
    snd, snxy = g * (Cr + Nr), g * (Ci + Ni)
    asym = -g * (Ci * Tr - Cr * Ti)
    return f0, Nr, Ni, Tr, Ti, snd, snxy, asym


def general_omega():
    Cr, Ci = _fabric_components()
    rr, ri = omega_n * sd / p, omega_n * sxy / p
    rho = Cr * rr + Ci * ri
    u = (2 * rho - a_c**2) / (1 - rho)
    g = p / (2 + u)
    Nr, Ni = rr * (2 + u) - Cr, ri * (2 + u) - Ci
    Tr, Ti = (1 - omega_n) * sd / g, (1 - omega_n) * sxy / g
    return _finish(g, Nr, Ni, Tr, Ti, Cr, Ci)


def general_kappa():
    Cr, Ci = _fabric_components()
    rr, ri = sd / p, sxy / p
    rho = Cr * rr + Ci * ri
    u = (2 * rho - a_c**2) / (1 + kappa - rho)
    g = p / (2 + u)
    Nr, Ni = (rr * (2 + u) - Cr) / (1 + kappa), (ri * (2 + u) - Ci) / (1 + kappa)
    return _finish(g, Nr, Ni, kappa * Nr, kappa * Ni, Cr, Ci)


def general_best_fit():
    """Best-fit forces f̄(n) = M n, M = σ F⁻¹/(m_v ℓ̄), F = [I + (a_c/2) e(θ_c)]/2."""
    c2, s2 = sp.cos(2 * theta_c), sp.sin(2 * theta_c)
    F = sp.Rational(1, 2) * (sp.eye(2) + a_c / 2 * sp.Matrix([[c2, s2], [s2, -c2]]))
    sig = sp.Matrix([[p + sd, sxy], [sxy, p - sd]])
    M = sig * F.inv() / (_contact_density() * ell)
    M = M.applyfunc(sp.simplify)
    f0 = (M[0, 0] + M[1, 1]) / 2
    Nr, Ni = (M[0, 0] - M[1, 1]) / 2 / f0, (M[0, 1] + M[1, 0]) / 2 / f0
    ft0 = (M[1, 0] - M[0, 1]) / 2
    # exact normal-force stress: s^n = m_v ℓ̄ ∫ E f̄_n dev(n⊗n) dθ
    th = sp.Symbol("th", real=True)
    E = (1 + a_c * sp.cos(2 * (th - theta_c))) / (2 * sp.pi)
    n = sp.Matrix([sp.cos(th), sp.sin(th)])
    fn = (n.T * M * n)[0, 0]
    w = _contact_density() * ell * E * fn
    snd = sp.integrate(sp.expand(sp.expand_trig(w * sp.cos(2 * th))) / 2, (th, 0, 2 * sp.pi))
    snxy = sp.integrate(sp.expand(sp.expand_trig(w * sp.sin(2 * th))) / 2, (th, 0, 2 * sp.pi))
    g = _contact_density() * ell * f0 / 4
    Cr, Ci = _fabric_components()
    asym = -g * (Ci * Nr - Cr * Ni)
    return (f0, Nr, Ni, Nr, Ni, sp.simplify(snd), sp.simplify(snxy), asym, ft0)


def coaxial(closure: str):
    """(f0, a_n, a_t), coaxial (docs/theory.md), from (p, q, Z, φ, ⟨R²⟩, ℓ̄, a_c, closure)."""
    eta = q / p
    if closure == "omega":
        r = omega_n * eta
        an = (2 * r - a_c) / (1 - r * a_c)
        at = (1 - omega_n) * eta * (2 + a_c * an)
    elif closure == "kappa":
        an = (2 * eta - a_c) / ((1 + kappa) - eta * a_c)
        at = kappa * an
    else:
        an = (2 * eta - a_c) / (2 - eta * a_c)
        at = an
    f0 = 4 * p / (_contact_density() * ell * (2 + a_c * an))
    return f0, an, at


def _check_coaxial_reduction(general):
    """The general inversions reduce to the coaxial formulas at θ_c = 0, sxy = 0 (checked in
    exact rational arithmetic at two points)."""
    for point in ({p: sp.Rational(3, 2), q: sp.Rational(2, 5), a_c: sp.Rational(1, 7)},
                  {p: sp.Rational(1, 1), q: -sp.Rational(1, 3), a_c: -sp.Rational(2, 9)}):
        sub = {theta_c: 0, sxy: 0, sd: q, Z: 4, phi: sp.Rational(4, 5), R2: sp.Rational(1, 3),
               ell: sp.Rational(3, 2), omega_n: sp.Rational(7, 8), kappa: sp.Rational(1, 6)}
        for closure, out in general.items():
            f0c, anc, atc = coaxial(closure)
            for a, b in ((out[0], f0c), (out[1], anc), (out[3], atc)):
                diff = (a.subs(sub).subs(point) - b.subs(sub).subs(point))
                assert sp.nsimplify(sp.simplify(diff)) == 0, closure


GENERAL_OUT = (
    ("f0", "direction-average normal force f0 [N/m]"),
    ("an_x", "a_n cos 2θ_n [-]"),
    ("an_y", "a_n sin 2θ_n [-]"),
    ("at_x", "a_t cos 2θ_t [-]"),
    ("at_y", "a_t sin 2θ_t [-]"),
    ("snd", "normal-force deviator (σ^n_xx−σ^n_yy)/2 [N/m]"),
    ("snxy", "normal-force shear σ^n_xy [N/m]"),
    ("asym", "skew stress −(m_v ℓ̄ f0/4) a_c a_t sin 2(θ_c−θ_t), zero at equilibrium [N/m]"),
)


def kernel_specs():
    general = {"omega": general_omega(), "kappa": general_kappa(),
               "best_fit": general_best_fit()}
    _check_coaxial_reduction(general)
    base = (p, sd, sxy, Z, phi, R2, ell, a_c, theta_c)
    specs = []
    for name, extra, what in (
        ("omega", (omega_n,), "ω_n closure (s^n = ω_n s)"),
        ("kappa", (kappa,), "κ closure (a_t e^{2iθ_t} = κ a_n e^{2iθ_n})"),
        ("best_fit", (), "best-fit (minimum-norm) forces, a_t = a_n"),
    ):
        args = tuple((s, ARG_DOC[s]) for s in base + extra)
        exprs = general[name]
        outs = [(n, e, d) for (n, d), e in zip(GENERAL_OUT, exprs)]
        if name == "best_fit":
            outs.append(("ft0", exprs[8], "uniform tangential force from the skew part [N/m]"))
        specs.append(KernelSpec(
            f"sff_invert_{name}", args, tuple(outs),
            f"Invert the SFF relation for a general (non-coaxial) state with the {what}."))
        # s^n and its Jacobian w.r.t. (p, sd, sxy, a_c, theta_c): the loss driver needs s^n
        # and ds^n/ds = (∂s^n/∂σ) dσ/ds + (∂s^n/∂fabric) d(fabric)/ds.
        sn = sp.Matrix([[exprs[5], exprs[6]]])
        wrt = (p, sd, sxy, a_c, theta_c)
        jac = sn.jacobian(sp.Matrix(wrt)).applyfunc(lambda e: e)
        specs.append(KernelSpec(
            f"normal_deviator_{name}_jac", args,
            (("dsn", jac, "rows (snd, snxy), columns d/d(p, sd, sxy, a_c, theta_c)"),),
            f"Jacobian of s^n = (snd, snxy) under the {what} with respect to the stress and "
            "fabric: multiply by their rates to get ds^n/ds.", matrix=True))
    # ω_n implied by the κ closure (coaxial): ω_n = (a_c + a_n)/(a_c + (1 + κ) a_n)
    eta = sp.Symbol("eta", real=True)
    an = (2 * eta - a_c) / ((1 + kappa) - eta * a_c)
    om = (a_c + an) / (a_c + (1 + kappa) * an)
    specs.append(KernelSpec(
        "omega_from_kappa",
        ((eta, "stress ratio η = q/p along the fabric axis (signed) [-]"),
         (a_c, "fabric anisotropy along the same axis, a_c cos 2(θ_c − θ_σ) [-]"),
         (kappa, ARG_DOC[kappa])),
        (("omega", om, "normal share ω_n = q_n/q [-]"),
         ("domega_deta", sp.diff(om, eta), "∂ω_n/∂η [-]"),
         ("domega_dac", sp.diff(om, a_c), "∂ω_n/∂a_c [-]")),
        "Normal share of the deviator implied by the κ closure (coaxial); κ = 1 is the best "
        "fit. Undefined (0/0) where a_c + (1 + κ) a_n = 0, i.e. at q = 0."))
    for name, extra in (("omega", (omega_n,)), ("kappa", (kappa,)), ("best_fit", ())):
        f0, an, at = coaxial(name)
        args = tuple((s, ARG_DOC[s]) for s in (p, q, Z, phi, R2, ell, a_c) + extra)
        specs.append(KernelSpec(
            f"sff_coaxial_{name}", args,
            (("f0", f0, "direction-average normal force [N/m]"),
             ("a_n", an, "normal-force anisotropy (signed, along the common axis) [-]"),
             ("a_t", at, "tangential-force anisotropy (signed) [-]")),
            f"Coaxial SFF inversion (docs/theory.md) with the {name} closure."))
    return specs
