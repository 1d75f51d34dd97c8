"""Closed-form integrals of positive parts (docs/theory.md §6), derived symbolically.

For B ≥ 0 the positive part ⟨A + B cos φ⟩₊ is non-zero on |φ| < φ*, with φ* = arccos(−A/B)
clipped to [0, π] (φ* = π if the whole circle is positive, 0 if none of it is). Then

    I = ∫_0^{2π} ⟨A + B cos φ⟩₊ (1 + a cos φ) dφ = ∫_{−φ*}^{φ*} (A + B cos φ)(1 + a cos φ) dφ,
    J = same with an extra factor cos φ,   K = ∫_0^{2π} ⟨A + B cos φ⟩₊ sin²φ dφ,

integrated here by sympy and compared with the hand-derived I, J of docs/theory.md §6 at
generation time. K gives the out-of-phase moment needed when the weight's axis is not the
driver's axis (second_order).

The integrand vanishes at ±φ*, so by Leibniz' rule the derivatives of I, J, K with respect to
A, B and a are those of the core expressions at fixed φ*: the Jacobian kernel differentiates
with φ* held constant, which is exact (not an approximation) wherever φ* is interior.
The sign cases (B < 0: B → −B, a → −a and J → −J; B = 0) are handled by the hand-written
:func:`granfab.theory.second_order.pos_part_integrals`.
"""

from __future__ import annotations

import sympy as sp

from granfab.theory.derive_codegen import KernelSpec

TITLE = "Closed-form positive-part integrals I, J, K (docs/theory.md §6) at a given φ*."
SOURCE = "granfab.theory.derive_integrals"
MODULE = "integrals"

A, B, a = sp.symbols("A B a", real=True)
phistar = sp.Symbol("phistar", nonnegative=True)
_f = sp.Symbol("f", real=True)


def core_integrals(A_=A, B_=B, a_=a, ps=phistar):
    """(I, J, K) as explicit functions of A, B, a and φ*."""
    base = (A + B * sp.cos(_f))
    I_ = sp.integrate(sp.expand(base * (1 + a * sp.cos(_f))), (_f, -phistar, phistar))
    J_ = sp.integrate(sp.expand(base * (1 + a * sp.cos(_f)) * sp.cos(_f)), (_f, -phistar, phistar))
    K_ = sp.integrate(sp.expand(base * sp.sin(_f) ** 2), (_f, -phistar, phistar))
    exprs = [sp.simplify(sp.expand_trig(e)) for e in (I_, J_, K_)]
    return [e.subs({A: A_, B: B_, a: a_, phistar: ps}, simultaneous=True) for e in exprs]


cphi, sphi = sp.symbols("cphi sphi", real=True)


def _trig_as_symbols(expr):
    """expr with sin and cos of φ* (and of its multiples) written with the symbols cphi, sphi."""
    e = sp.expand_trig(expr).subs({sp.sin(phistar): sphi, sp.cos(phistar): cphi})
    assert not any(f.has(phistar) for f in e.atoms(sp.sin, sp.cos)), e
    return sp.expand(e)


def _check_against_theory():
    s, s2 = sp.sin(phistar), sp.sin(2 * phistar)
    i_th = 2 * (A * phistar + (B + a * A) * s + a * B * (phistar / 2 + s2 / 4))
    j_th = 2 * (A * s + (B + a * A) * (phistar / 2 + s2 / 4) + a * B * (s - s**3 / 3))
    I_, J_, _ = core_integrals()
    for mine, theirs in ((I_, i_th), (J_, j_th)):
        assert sp.simplify(sp.expand_trig(mine - theirs)) == 0


def kernel_specs():
    _check_against_theory()
    I_, J_, K_ = core_integrals()
    args = ((A, "constant part A of the driver [any unit]"),
            (B, "amplitude B ≥ 0 of the driver's cos φ part [unit of A]"),
            (a, "weight modulation a in (1 + a cos φ) [-]"),
            (phistar, "half-width φ* ∈ [0, π] of the positive region [rad]"))
    return [
        KernelSpec("pos_part_integrals_core", args,
                   (("I", I_, "∫⟨A+B cos φ⟩₊(1+a cos φ) dφ [unit of A·rad]"),
                    ("J", J_, "∫⟨A+B cos φ⟩₊(1+a cos φ) cos φ dφ [unit of A·rad]"),
                    ("K", K_, "∫⟨A+B cos φ⟩₊ sin²φ dφ [unit of A·rad]")),
                   "I, J, K (docs/theory.md §6) for B ≥ 0 at the given φ*."),
        KernelSpec("pos_part_integrals_cs", args + (
                       (cphi, "cos φ* (= -A/B where the driver changes sign) [-]"),
                       (sphi, "sin φ* ≥ 0 [-]")),
                   tuple((n, _trig_as_symbols(e), d) for n, e, d in (
                       ("I", I_, "∫⟨A+B cos φ⟩₊(1+a cos φ) dφ [unit of A·rad]"),
                       ("J", J_, "∫⟨A+B cos φ⟩₊(1+a cos φ) cos φ dφ [unit of A·rad]"),
                       ("K", K_, "∫⟨A+B cos φ⟩₊ sin²φ dφ [unit of A·rad]"))),
                   "pos_part_integrals_core with cos φ* and sin φ* given, so a rate kernel that "
                   "already has them pays no sine."),
        KernelSpec("pos_part_integrals_core_jac", args,
                   (("dIJK", sp.Matrix([I_, J_, K_]).jacobian(sp.Matrix([A, B, a])),
                     "rows (I, J, K), columns d/d(A, B, a)"),),
                   "Jacobian of (I, J, K) w.r.t. (A, B, a); φ* held fixed (exact by Leibniz).",
                   matrix=True),
    ]
