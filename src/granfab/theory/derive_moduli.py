"""Homogeneous-strain (Voigt) moduli of a disk packing (docs/theory.md), derived symbolically.

Uniform strain ε (compression positive) applied to linear contacts with stiffnesses k_n, k_t
and branch length ℓ̄ gives Δf_n = k_n ℓ̄ n·Δε·n and Δf_t = k_t ℓ̄ t·Δε·n (no particle spin
fluctuation), so

    Δσ = m_v ℓ̄² ∫_0^{2π} E(θ) [k_n (n·Δε·n) n⊗n + k_t (t·Δε·n) sym(n⊗t)] dθ,

with E(θ) = [1 + a_c cos 2(θ−θ_c)]/2π and m_v = Zφ/(2π⟨R²⟩). For isotropic fabric this is
K_HS = m_v ℓ̄² k_n/4 (Δp = K Δε_v) and G_HS = m_v ℓ̄² (k_n + k_t)/8 (Δq = 2G Δε_q). HS stiffness
overestimates the real moduli (Agnolin & Kruyt 2008), so reduction factors β_K, β_G ≤ 1 scale
the volumetric and deviatoric blocks of the tangent written in (p, sd, sxy) × (ε_v, ε_d, ε_xy)
coordinates; the volumetric–deviatoric coupling of an anisotropic fabric is scaled by
√(β_K β_G) (a choice: it keeps the reduced tangent symmetric and positive definite).
The tangent is returned in Voigt form [xx, yy, xy] with tensor shear: dσ = D dε.
"""

from __future__ import annotations

import sympy as sp

from granfab.theory.derive_codegen import KernelSpec

TITLE = "Homogeneous-strain moduli and tangent with reduction factors (docs/theory.md)."
SOURCE = "granfab.theory.derive_moduli"
MODULE = "moduli"

Z, phi, R2, ell, kn = sp.symbols("Z phi R2 ell kn", positive=True)
kt = sp.Symbol("kt", nonnegative=True)
a_c, theta_c = sp.symbols("a_c theta_c", real=True)
beta_K, beta_G = sp.symbols("beta_K beta_G", positive=True)
acx, acy = sp.symbols("acx acy", real=True)
de_xx, de_yy, de_xy = sp.symbols("de_xx de_yy de_xy", real=True)

DOC = {
    Z: "coordination number [-]", phi: "solid fraction [-]", R2: "⟨R²⟩ [m²]",
    ell: "mean branch length ℓ̄ [m]", kn: "normal contact stiffness k_n [N/m per m]",
    kt: "tangential contact stiffness k_t [N/m per m]", a_c: "fabric anisotropy [-]",
    theta_c: "fabric direction [rad]", beta_K: "bulk reduction factor β_K [-]",
    beta_G: "shear reduction factor β_G [-]", acx: "a_c cos 2θ_c [-]", acy: "a_c sin 2θ_c [-]",
    de_xx: "strain rate ε̇_xx [per unit s]", de_yy: "strain rate ε̇_yy [per unit s]",
    de_xy: "strain rate ε̇_xy (tensor shear) [per unit s]",
}


def to_cartesian(expr):
    """Rewrite a_c cos 2θ_c, a_c sin 2θ_c as acx, acy (the tangent is linear in them)."""
    out = sp.expand(sp.expand_trig(expr))
    c, s = sp.cos(theta_c), sp.sin(theta_c)
    out = out.subs({a_c * c**2: (a_c + acx) / 2, a_c * s**2: (a_c - acx) / 2,
                    a_c * s * c: acy / 2})
    out = sp.simplify(out)
    assert not (out.free_symbols & {a_c, theta_c}), out
    return out


def hs_tangent_voigt():
    """3x3 HS tangent D (Voigt, tensor shear) for the second-order fabric."""
    th = sp.Symbol("th", real=True)
    n = sp.Matrix([sp.cos(th), sp.sin(th)])
    t = sp.Matrix([-sp.sin(th), sp.cos(th)])
    E = (1 + a_c * sp.cos(2 * (th - theta_c))) / (2 * sp.pi)
    mv = Z * phi / (2 * sp.pi * R2)
    idx = ((0, 0), (1, 1), (0, 1))
    D = sp.zeros(3, 3)
    for col, (k, l) in enumerate(idx):
        eps = sp.zeros(2, 2)
        if k == l:
            eps[k, k] = 1
        else:
            eps[0, 1] = eps[1, 0] = 1  # a unit tensor shear ε_xy = 1
        enn = (n.T * eps * n)[0, 0]
        etn = (t.T * eps * n)[0, 0]
        for row, (i, j) in enumerate(idx):
            nt_sym = (n[i] * t[j] + n[j] * t[i]) / 2
            integrand = E * (kn * enn * n[i] * n[j] + kt * etn * nt_sym)
            integrand = sp.expand(sp.expand_trig(sp.expand(integrand)))
            D[row, col] = mv * ell**2 * sp.integrate(integrand, (th, 0, 2 * sp.pi))
    # columns are per unit ε_xy with ε_yx = ε_xy; that is exactly the tensor-shear Voigt form
    return D.applyfunc(sp.simplify)


def reduced_tangent(D):
    """Scale the volumetric/deviatoric blocks by β_K, √(β_Kβ_G), β_G."""
    # stress coords (p, sd, sxy) = Ts σ; strain coords (ε_v, ε_d, ε_xy) = Te ε
    Ts = sp.Matrix([[sp.Rational(1, 2), sp.Rational(1, 2), 0],
                    [sp.Rational(1, 2), -sp.Rational(1, 2), 0], [0, 0, 1]])
    Te = sp.Matrix([[1, 1, 0], [sp.Rational(1, 2), -sp.Rational(1, 2), 0], [0, 0, 1]])
    Dp = Ts * D * Te.inv()
    c = sp.sqrt(beta_K * beta_G)
    S = sp.Matrix([[beta_K, c, c], [c, beta_G, beta_G], [c, beta_G, beta_G]])
    Dr = Dp.multiply_elementwise(S)
    return (Ts.inv() * Dr * Te).applyfunc(sp.simplify)


def kernel_specs():
    D = hs_tangent_voigt()
    iso = D.subs(a_c, 0)
    K_hs = sp.simplify((iso[0, 0] + iso[0, 1]) / 2)  # Δp per Δε_v
    G_hs = sp.simplify(iso[2, 2] / 2)  # Δσ_xy = 2G Δε_xy
    mv = Z * phi / (2 * sp.pi * R2)
    assert sp.simplify(K_hs - mv * ell**2 * kn / 4) == 0
    assert sp.simplify(G_hs - mv * ell**2 * (kn + kt) / 8) == 0
    base = tuple((s, DOC[s]) for s in (Z, phi, R2, ell, kn, kt))
    red = tuple((s, DOC[s]) for s in (beta_K, beta_G))
    fab = tuple((s, DOC[s]) for s in (a_c, theta_c))
    D_red = reduced_tangent(D)
    D_xy = D_red.applyfunc(to_cartesian)
    rate = D_xy * sp.Matrix([de_xx, de_yy, de_xy])
    fab_xy = tuple((s, DOC[s]) for s in (acx, acy))
    rates = tuple((s, DOC[s]) for s in (de_xx, de_yy, de_xy))
    # the stress-rate kernels take 13 scalars: as four tuples (the packing and its contact
    # stiffnesses, the Cartesian fabric, the reduction factors, the strain rate)
    rate_groups = (("packing", len(base)), ("fabric", len(fab_xy)), ("reduction", len(red)),
                   ("strain_rate", len(rates)))
    return [
        KernelSpec("hs_tangent_xy", base + fab_xy + red,
                   (("D", D_xy, "Voigt tangent, dσ = D dε [N/m]"),),
                   "hs_tangent with the Cartesian fabric (a_c cos 2θ_c, a_c sin 2θ_c).",
                   matrix=True),
        KernelSpec("hs_stress_rate_xy", base + fab_xy + red + rates,
                   tuple((n, rate[k], f"stress rate σ̇_{n[-2:]} = (D ε̇)_{n[-2:]} [N/m]")
                         for k, n in enumerate(("dsig_xx", "dsig_yy", "dsig_xy"))),
                   "The HS stress rate D(Z, fabric) ε̇ as values: the rate kernels' form (no "
                   "array, so nothing is allocated per call).", groups=rate_groups),
        KernelSpec("hs_stress_rate_jac_xy", base + fab_xy + red + rates,
                   (("dsig", rate.jacobian(sp.Matrix([Z, acx, acy])),
                     "rows σ̇ (xx, yy, xy), columns d/d(Z, acx, acy)"),),
                   "Derivative of the HS stress rate D(Z, fabric) ε̇ with respect to the fabric "
                   "state, for implicit integrators.", matrix=True, groups=rate_groups),
        KernelSpec("hs_moduli", base + red,
                   (("K", beta_K * K_hs, "bulk modulus β_K K_HS, Δp = K Δε_v [N/m]"),
                    ("G", beta_G * G_hs, "shear modulus β_G G_HS, Δq = 2G Δε_q [N/m]")),
                   "Homogeneous-strain moduli of an isotropic fabric with reduction factors."),
        KernelSpec("hs_tangent", base + fab + red,
                   (("D", D_red, "Voigt tangent, dσ = D dε [N/m]"),),
                   "Reduced homogeneous-strain tangent for the second-order fabric "
                   "(Voigt [xx, yy, xy], tensor shear).", matrix=True),
    ]
