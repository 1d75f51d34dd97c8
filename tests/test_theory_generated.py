"""The generated kernels are what the derivations say: regeneration is exact, and every
generated kernel equals a high-precision (mpmath) evaluation of its sympy expressions."""

import importlib
import math

import mpmath
import numpy as np
import pytest

from granfab.theory import generate


@pytest.fixture(scope="module")
def derivations():
    """(module name, spec list) for every derivation, derived once for this module."""
    out = []
    for name in generate.DERIVATIONS:
        mod = importlib.import_module(name)
        out.append((mod, mod.kernel_specs()))
    return out


@pytest.fixture(scope="module")
def fresh_texts(derivations):
    from granfab.theory.derive_codegen import render_module

    return {f"{m.MODULE}.py": render_module(m.TITLE, m.SOURCE, specs) for m, specs in derivations}


def test_committed_files_equal_a_fresh_generation(fresh_texts):
    texts = dict(fresh_texts)
    assert generate.differing_files(texts) == []
    # and the check can fail: a one-character change is detected
    name = sorted(texts)[0]
    texts[name] = texts[name] + " "
    assert generate.differing_files(texts) == [name]


def test_check_mode_of_the_generator_cli(fresh_texts, monkeypatch, capsys):
    texts = dict(fresh_texts)
    monkeypatch.setattr(generate, "render_all", lambda: texts)
    assert generate.main(["--check"]) == 0
    texts["sff.py"] = "stale"
    assert generate.main(["--check"]) == 1
    assert "out of date" in capsys.readouterr().out


def _mp_function(sym_args, expr):
    import sympy as sp

    # the custom sympy function GammaIncP of derive_distributions is looked up by name
    mods = [{"GammaIncP": lambda a, y: mpmath.gammainc(a, 0, y, regularized=True),
             "Min": min, "Max": max}, "mpmath"]
    return sp.lambdify(sym_args, expr, modules=mods, cse=True)


def _close(a, b):
    """Generated float a against the mpmath value b (undefined b must give NaN)."""
    if isinstance(b, mpmath.mpc):
        if abs(b.imag) > 1e-30:
            return math.isnan(a)
        b = b.real
    b = float(b)
    if math.isnan(b):
        return math.isnan(a)
    if math.isinf(a) or math.isinf(b):
        return a == b
    return abs(a - b) <= 1e-9 * max(1.0, abs(b))


def test_generated_kernels_equal_mpmath_evaluation(derivations):
    rng = np.random.Generator(np.random.PCG64(3))
    mpmath.mp.dps = 40
    checked = 0
    for mod, specs in derivations:
        gen = importlib.import_module(f"granfab.theory._generated.{mod.MODULE}")
        for spec in specs:
            fn = getattr(gen, spec.name)
            syms = [s for s, _ in spec.args]
            if spec.matrix:
                mat = spec.outputs[0][1]
                exprs = list(mat)
            else:
                exprs = [e for _, e, _ in spec.outputs]
            ref = _mp_function(syms, exprs)
            for trial in range(4):
                hi = 0.9 if trial < 2 else 1.9  # the wider range reaches the x > 1 branches
                x = [float(v) for v in rng.uniform(0.05, hi, len(syms))]
                if spec.matrix:
                    out = np.full(mat.shape, np.nan)
                    fn(*spec.call_arguments(x), out)
                    got = list(out.ravel())
                else:
                    got = fn(*spec.call_arguments(x))
                    got = list(got) if isinstance(got, tuple) else [got]
                wants = ref(*[mpmath.mpf(v) for v in x])
                for g, want, e in zip(got, wants, exprs):
                    assert _close(float(g), want), (spec.name, x, g, want, e)
                    checked += 1
    assert checked > 500


def test_grouped_arguments_become_tuple_parameters(tmp_path):
    """A spec's argument groups are tuple parameters, unpacked in order; the docstring lists
    each group's members; plain runs stay scalars; the hash tells the grouping apart."""
    import importlib.util

    import sympy as sp

    from granfab.theory.derive_codegen import KernelSpec, derivation_hash, grouped, render_module

    a, b, c, d = sp.symbols("a b c d", real=True)
    flat = KernelSpec("f", ((a, "a [-]"), (b, "b [-]"), (c, "c [-]"), (d, "d [-]")),
                      (("u", a - 2 * b, "u [-]"), ("v", c * d + a, "v [-]")), "A test kernel.")
    spec = grouped(flat, (None, 1), ("pair", 2), (None, 1))
    text = render_module("Test.", "tests", [spec])
    assert "def f(a, pair, d):" in text and "    b, c = pair" in text
    assert "pair: tuple (b, c) of\n            b: b [-]\n            c: c [-]" in text
    assert derivation_hash([spec]) != derivation_hash([flat])
    path = tmp_path / "grouped_kernel.py"
    path.write_text(text)
    loader = importlib.util.spec_from_file_location("grouped_kernel", path)
    mod = importlib.util.module_from_spec(loader)
    loader.loader.exec_module(mod)
    assert mod.f(*spec.call_arguments([1.0, 2.0, 3.0, 4.0])) == (-3.0, 13.0)
    with pytest.raises(AssertionError, match="do not cover"):
        grouped(flat, ("pair", 2))
