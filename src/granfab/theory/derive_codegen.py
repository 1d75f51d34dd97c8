"""Print sympy expressions as a numba module on disk (generation time only).

Every derivation module (``derive_*.py``) builds a list of :class:`KernelSpec` objects: a name,
the ordered scalar arguments with their units, the output expressions and a docstring. This
module turns such a list into the source text of one Python module of plain
``@njit(cache=True)`` functions:

* common subexpressions are eliminated with :func:`sympy.cse` (canonical order, so the text is
  deterministic);
* integer literals are printed as floats (numba then never unifies int and float branches),
  except small integer exponents, which stay integers so that ``x**2`` is a multiplication;
* piecewise expressions become conditional expressions, ``math.`` functions are used
  throughout, and a few special functions (regularised incomplete gamma) come from the
  hand-written :mod:`granfab.theory.special`;
* kernels are compiled with ``error_model="numpy"``: they never raise, a division by zero
  gives inf or NaN, which callers check (the law protocol turns it into a status code);
* scalar kernels return a tuple (or one float); matrix kernels (Jacobians) write into an
  ``out`` array given as the last argument and return nothing;
* a spec may group its arguments (:attr:`KernelSpec.groups`): each named group is one tuple
  parameter of floats (a state, a stress, its rate ...), unpacked in the kernel's first lines,
  so no kernel takes more than a dozen parameters; numba passes such a tuple by value;
* the top of the file carries the sha256 of the derivation (sympy ``srepr`` of every
  expression, the argument lists and :data:`GENERATOR_VERSION`), so a stale file is obvious.

Files are written to disk because numba cannot cache functions built with ``exec`` (numba
issue 3501). Only ``granfab.theory.derive*`` modules may import sympy (tests/test_layering.py).
"""

from __future__ import annotations

import hashlib
from dataclasses import dataclass, field

import sympy as sp
from sympy.printing.pycode import PythonCodePrinter

GENERATOR_VERSION = "granfab.theory.codegen/1"
SPECIAL_FUNCTIONS = ("gammainc_p",)
# numpy error model: a division by zero gives inf/nan (which the laws turn into a status code)
# instead of raising inside compiled code; it also drops the zero-division checks.
NJIT = '@njit(cache=True, error_model="numpy")'


@dataclass(frozen=True)
class KernelSpec:
    """One generated kernel.

    Attributes:
        name: function name in the generated module.
        args: ordered ``(symbol, description with unit)`` pairs.
        outputs: ordered ``(name, expression, description with unit)`` triples, or, for a
            matrix kernel, one ``(name, Matrix, description)`` triple.
        doc: one-paragraph summary (what, why, which assumption).
        groups: ``(name, count)`` pairs splitting ``args`` in order into consecutive runs; a
            named run is one tuple parameter of the kernel, a run named None stays plain
            scalars. Empty (the default): every argument is its own parameter.
    """

    name: str
    args: tuple
    outputs: tuple
    doc: str
    matrix: bool = field(default=False)
    groups: tuple = field(default=())

    def __post_init__(self):
        if self.groups:
            assert sum(n for _, n in self.groups) == len(self.args), (
                f"{self.name}: the groups {self.groups} do not cover its {len(self.args)} "
                "arguments")

    def parameters(self) -> list[tuple[str, tuple]]:
        """The kernel's parameters in order: ``(name, members)``, members the ``(symbol,
        description)`` pairs a tuple parameter unpacks to, or ``(name, ())`` for a scalar."""
        if not self.groups:
            return [(sym.name, ()) for sym, _ in self.args]
        out, k = [], 0
        for name, n in self.groups:
            run = self.args[k:k + n]
            k += n
            if name is None:
                out.extend((sym.name, ()) for sym, _ in run)
            else:
                out.append((name, tuple(run)))
        return out

    def call_arguments(self, values) -> list:
        """The kernel's arguments for ``values`` given flat, in the order of ``args``: a
        tuple per group (how a caller that holds the scalars one by one calls it)."""
        values = list(values)
        assert len(values) == len(self.args), (self.name, len(values))
        out, k = [], 0
        for _, members in self.parameters():
            n = max(len(members), 1)
            out.append(tuple(values[k:k + n]) if members else values[k])
            k += n
        return out


def variant(spec: KernelSpec, name: str, replace: dict, subs: dict, doc: str) -> KernelSpec:
    """A copy of ``spec`` named ``name`` whose argument ``old`` is replaced by the (symbol,
    description) pairs ``replace[old]`` and whose expressions get ``subs`` applied."""
    args = []
    for sym, desc in spec.args:
        args.extend(replace.get(sym, ((sym, desc),)))
    outs = tuple((n, e.subs(subs), d) for n, e, d in spec.outputs)
    gone = set(replace)
    for _, e, _ in outs:
        assert not (e.free_symbols & gone), f"{name}: {gone} left in the expression"
    assert not spec.groups, f"{name}: group the arguments of the variant, not of {spec.name}"
    return KernelSpec(name, tuple(args), outs, f"{spec.doc} {doc}", spec.matrix)


def grouped(spec: KernelSpec, *groups: tuple) -> KernelSpec:
    """A copy of ``spec`` with its arguments grouped (:attr:`KernelSpec.groups`)."""
    return KernelSpec(spec.name, spec.args, spec.outputs, spec.doc, spec.matrix, tuple(groups))


class KernelPrinter(PythonCodePrinter):
    """Python printer with float literals and small integer powers, numba friendly."""

    def __init__(self):
        super().__init__({"fully_qualified_modules": True, "standard": "python3"})

    def _print_Integer(self, expr):
        return f"{float(expr.p)!r}"

    def _print_Rational(self, expr):
        return repr(expr.p / expr.q)

    def _print_Half(self, expr):
        return "0.5"

    def _print_Float(self, expr):
        return repr(float(expr))

    def _print_Pow(self, expr, rational=False):
        base, ex = expr.as_base_exp()
        if ex.is_Integer and 1 < int(ex) <= 4:
            return f"{self.parenthesize(base, sp.printing.precedence.PRECEDENCE['Pow'])}**{int(ex)}"
        if ex.is_Integer and -4 <= int(ex) < 0:
            b = self.parenthesize(base, sp.printing.precedence.PRECEDENCE['Pow'])
            return f"(1.0/{b}**{-int(ex)})" if int(ex) != -1 else f"(1.0/{b})"
        if ex == sp.Rational(1, 2):
            return f"math.sqrt({self._print(base)})"
        if ex == -sp.Rational(1, 2):
            return f"(1.0/math.sqrt({self._print(base)}))"
        return super()._print_Pow(expr, rational=rational)


def derivation_hash(specs) -> str:
    """sha256 over the srepr of all arguments and outputs of ``specs`` plus the generator."""
    h = hashlib.sha256(GENERATOR_VERSION.encode())
    for spec in specs:
        h.update(spec.name.encode())
        for sym, _ in spec.args:
            h.update(sp.srepr(sym).encode())
        if spec.groups:  # (an ungrouped spec hashes as before the groups existed)
            h.update(repr(spec.groups).encode())
        for name, expr, _ in spec.outputs:
            h.update(name.encode())
            h.update(sp.srepr(expr).encode())
    return h.hexdigest()


def _docstring(spec: KernelSpec) -> str:
    lines = [spec.doc.strip(), "", "Args (in this order):"]
    descs = {sym.name: desc for sym, desc in spec.args}
    for name, members in spec.parameters():
        if not members:
            lines.append(f"    {name}: {descs[name]}")
            continue
        lines.append(f"    {name}: tuple ({', '.join(sym.name for sym, _ in members)}) of")
        lines.extend(f"        {sym.name}: {desc}" for sym, desc in members)
    if not spec.args and not spec.matrix:
        lines.append("    (none)")
    if spec.matrix:
        name, mat, desc = spec.outputs[0]
        lines.append(f"    out: float64 array of shape {mat.shape}, overwritten: {name}, {desc}")
        lines.append("")
        lines.append("Returns:")
        lines.append("    None (the result is written into ``out``).")
    else:
        lines.append("")
        lines.append("Returns:")
        for name, _, desc in spec.outputs:
            lines.append(f"    {name}: {desc}")
    body = "\n".join(("    " + ln) if ln else "" for ln in lines)
    return f'    """{body.strip()}\n    """'


def _kernel_source(spec: KernelSpec, printer: KernelPrinter) -> str:
    arg_names = [sym.name for sym, _ in spec.args]
    params = [name for name, _ in spec.parameters()]
    if spec.matrix:
        name, mat, _ = spec.outputs[0]
        exprs = list(mat)
        signature = ", ".join([*params, "out"])
    else:
        exprs = [expr for _, expr, _ in spec.outputs]
        signature = ", ".join(params)
    taken = {n for n in arg_names} | set(params)
    gen = sp.numbered_symbols("t", start=0)
    repl, reduced = sp.cse(exprs, symbols=(s for s in gen if s.name not in taken),
                           order="canonical")
    out = [NJIT, f"def {spec.name}({signature}):", _docstring(spec)]
    for name, members in spec.parameters():
        if members:
            out.append(f"    {', '.join(sym.name for sym, _ in members)} = {name}")
    for sym, expr in repl:
        out.append(f"    {sym.name} = {printer.doprint(expr)}")
    if spec.matrix:
        ncol = mat.shape[1]
        for k, expr in enumerate(reduced):
            out.append(f"    out[{k // ncol}, {k % ncol}] = {printer.doprint(expr)}")
    elif len(reduced) == 1:
        out.append(f"    return {printer.doprint(reduced[0])}")
    else:
        values = ", ".join(printer.doprint(e) for e in reduced)
        out.append(f"    return ({values})")
    return "\n".join(out)


def render_module(title: str, source: str, specs) -> str:
    """The full text of a generated module for ``specs``, derived in module ``source``."""
    printer = KernelPrinter()
    kernels = [_kernel_source(spec, printer) for spec in specs]
    text = "\n\n\n".join(kernels)
    header = [
        f'"""{title}',
        "",
        f"GENERATED by ``python -m granfab.theory.generate`` from ``{source}``: do not edit.",
        f"Derivation sha256: {derivation_hash(specs)}",
        '"""',
        "",
    ]
    if "math." in text:
        header += ["import math", ""]
    header += ["from numba import njit"]
    used = [f for f in SPECIAL_FUNCTIONS if f + "(" in text]
    if used:
        header += ["", f"from granfab.theory.special import {', '.join(used)}"]
    names = ", ".join(f'"{spec.name}"' for spec in specs)
    header += ["", f"__all__ = [{names}]", "", "", ""]
    return "\n".join(header) + text + "\n"
