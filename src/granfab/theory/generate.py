"""Regenerate (or check) the committed numba kernels in ``granfab/theory/_generated/``.

Usage::

    python -m granfab.theory.generate           # rewrite the generated modules
    python -m granfab.theory.generate --check   # exit 1 and list the files that differ

Each derivation module ``granfab.theory.derive_<topic>`` exposes ``TITLE``, ``SOURCE``,
``MODULE`` (the generated file's stem) and ``kernel_specs()``; the printing is done by
:mod:`granfab.theory.derive_codegen`. This module itself never imports sympy, so the layering
rule "only ``granfab.theory.derive*`` imports sympy" holds; it is used at generation and test
time only, never by the run-time kernels.
"""

from __future__ import annotations

import argparse
import importlib
import sys
from pathlib import Path

DERIVATIONS = (
    "granfab.theory.derive_distributions",
    "granfab.theory.derive_sff",
    "granfab.theory.derive_loss",
    "granfab.theory.derive_gain",
    "granfab.theory.derive_moduli",
    "granfab.theory.derive_integrals",
    "granfab.theory.derive_second_order",
)
GENERATED_DIR = Path(__file__).resolve().parent / "_generated"


def render_all() -> dict[str, str]:
    """Map generated file name -> its full source text, freshly derived (in memory)."""
    from granfab.theory.derive_codegen import render_module

    texts = {}
    for name in DERIVATIONS:
        mod = importlib.import_module(name)
        texts[f"{mod.MODULE}.py"] = render_module(mod.TITLE, mod.SOURCE, mod.kernel_specs())
    return texts


def differing_files(texts: dict[str, str]) -> list[str]:
    """Names of generated files whose committed text differs from ``texts`` (or is missing)."""
    bad = []
    for fname, text in sorted(texts.items()):
        path = GENERATED_DIR / fname
        if not path.exists() or path.read_text() != text:
            bad.append(fname)
    return bad


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(prog="python -m granfab.theory.generate",
                                     description=__doc__.splitlines()[0])
    parser.add_argument("--check", action="store_true",
                        help="compare with the committed files, write nothing")
    args = parser.parse_args(argv)
    texts = render_all()
    if args.check:
        bad = differing_files(texts)
        for fname in bad:
            print(f"out of date: {GENERATED_DIR / fname}")
        return 1 if bad else 0
    GENERATED_DIR.mkdir(exist_ok=True)
    init = GENERATED_DIR / "__init__.py"
    if not init.exists():
        init.write_text('"""Generated numba kernels (granfab.theory.generate). Do not edit."""\n')
    for fname, text in sorted(texts.items()):
        (GENERATED_DIR / fname).write_text(text)
        print(f"wrote {GENERATED_DIR / fname}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
