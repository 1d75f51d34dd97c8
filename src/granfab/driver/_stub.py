"""Stand-in law kernels that the kernel template binds until a real law is bound.

:mod:`granfab.driver._kernels` imports ``law_rate``, ``law_tangent``, ``law_jacobian`` and
``law_outputs`` from
here so that the template is an ordinary importable (and lintable) module. The generator in
:mod:`granfab.driver.codegen` writes a copy of the template with that one import line replaced by
the law's own kernels. ``no_tangent`` / ``no_jacobian`` / ``no_outputs`` are bound when a law
lacks a kernel: they
return :data:`NOT_PROVIDED`, and the template then uses finite differences.
"""

from __future__ import annotations

from numba import njit

NOT_PROVIDED = -1


@njit(cache=True)
def law_rate(params, y, deps, dsig, stress_given, out):
    """Placeholder: linear elasticity with K = params[0], G = params[1], structure fixed."""
    K = params[0]
    G = params[1]
    out[0] = deps[0]
    out[1] = deps[1]
    out[2] = deps[2]
    if stress_given:
        out[3] = dsig[0]
        out[4] = dsig[1]
        out[5] = dsig[2]
    else:
        out[3] = (K + G) * deps[0] + (K - G) * deps[1]
        out[4] = (K - G) * deps[0] + (K + G) * deps[1]
        out[5] = 2.0 * G * deps[2]
    for k in range(6, out.shape[0]):
        out[k] = 0.0
    return 0


@njit(cache=True)
def no_tangent(params, y, deps, D):
    """Bound when a law has no tangent kernel: the driver differentiates the rate instead."""
    return NOT_PROVIDED


@njit(cache=True)
def no_jacobian(params, y, deps, dsig, stress_given, J):
    """Bound when a law has no Jacobian kernel: the driver differentiates the rate instead."""
    return NOT_PROVIDED


@njit(cache=True)
def no_outputs(params, y, out):
    """Bound when a law has no output kernel: only state slots, p, q and eta can stop a path."""
    return NOT_PROVIDED


law_tangent = no_tangent
law_jacobian = no_jacobian
law_outputs = no_outputs
