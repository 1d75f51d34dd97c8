"""Theory of contact loss and gain (docs/theory.md): derivations and generated kernels.

* ``derive_*.py`` — sympy derivations, used only at generation time (the only modules that
  import sympy);
* ``generate.py`` — writes (or checks) ``_generated/*.py`` from the derivations;
* ``_generated/`` — committed ``@njit(cache=True)`` kernels, one module per derivation;
* ``kernels.py`` — the stable public names: re-exports of the generated kernels plus
  hand-written njit helpers (empirical CDF, exact finite-step losses, I/J branches);
* ``special.py`` — hand-written special functions the generated code calls.

Import :mod:`granfab.theory.kernels` at run time; never the derivations.
"""
