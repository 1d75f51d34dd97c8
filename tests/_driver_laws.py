"""A small smooth test law for the driver tests (one law, so one compilation).

``toy``: pressure-dependent isotropic elasticity with optional softening, plus three structure
variables moved by the deviatoric strain rate ``deq = (deps_xx - deps_yy)/2``::

    K_t = K0 (p/p0)^n s,  G_t = G0 (p/p0)^n s,  s = 1 - eps_xx/eps_peak
    dZ = -alpha Z deq,  da_c = beta (1 - a_c) deq,  dx = -k (x - a_c) deq

Smooth for monotonic loading (convergence orders), stiff for large alpha or k (stability), and
softening past eps_xx = eps_peak/2 ... under stress control (loss of controllability). It has no
tangent and no Jacobian kernel, so the driver's finite-difference fallbacks are exercised; its
output kernel gives ``Z_weighted = Z (1 + a_c)`` for stop events on derived quantities.
"""

import numpy as np
from numba import njit

from granfab.laws import EvolutionLaw, LawStatus, Parameter, Variable

_INVALID = int(LawStatus.INVALID_STATE)
_NON_FINITE = int(LawStatus.NON_FINITE)


@njit(cache=True)
def toy_rate(params, y, deps, dsig, stress_given, out):
    K0, G0, p0, n = params[0], params[1], params[2], params[3]
    alpha, beta, k, eps_peak = params[4], params[5], params[6], params[7]
    p = 0.5 * (y[3] + y[4])
    if not p > 0.0:
        return _INVALID
    f = (p / p0) ** n * (1.0 - y[0] / eps_peak)
    K = K0 * f
    G = G0 * f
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
    deq = 0.5 * (deps[0] - deps[1])
    out[6] = -alpha * y[6] * deq
    out[7] = beta * (1.0 - y[7]) * deq
    out[8] = -k * (y[8] - y[7]) * deq
    for i in range(9):
        if not np.isfinite(out[i]):
            return _NON_FINITE
    return 0


@njit(cache=True)
def toy_outputs(params, y, out):
    """Outputs the state holds only implicitly (for stop events): Z (1 + a_c)."""
    out[0] = y[6] * (1.0 + y[7])
    return 0


class ToyLaw(EvolutionLaw):
    name = "toy"
    description = "smooth pressure-dependent test law"
    parameters = (
        Parameter("K0", 1.0e7, "Pa", 0.0), Parameter("G0", 6.0e6, "Pa", 0.0),
        Parameter("p0", 1.0e5, "Pa", 1e-9), Parameter("n", 0.5, "-", 0.0, 1.0),
        Parameter("alpha", 40.0, "-", 0.0), Parameter("beta", 60.0, "-", 0.0),
        Parameter("k", 100.0, "-", 0.0), Parameter("eps_peak", 1.0e6, "-", 1e-12),
    )
    _vars = (Variable("Z", lower=0.0), Variable("a_c", lower=0.0, upper=1.0), Variable("x"))

    @property
    def state_variables(self):
        return self._vars

    def initial_state(self, params, initial):
        y = np.zeros(self.n_state)
        y[3:6] = initial.get("stress", (1.0e5, 1.0e5, 0.0))
        y[6] = initial.get("Z", 4.0)
        y[7] = initial.get("a_c", 0.0)
        y[8] = initial.get("x", 0.5)
        return y

    output_kernel_names = ("Z_weighted",)

    @property
    def rate_kernel(self):
        return toy_rate

    @property
    def output_kernel(self):
        return toy_outputs

    def derived(self, params, y):
        y = np.asarray(y)
        return {"p": 0.5 * (y[..., 3] + y[..., 4]), "Z": y[..., 6], "a_c": y[..., 7]}


class StrainOnlyToy(ToyLaw):
    """The same kernels, declared unable to follow stress controls."""

    name = "toy_strain_only"
    supports_stress_control = False
