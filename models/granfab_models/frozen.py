"""``frozen``: linear isotropic elasticity with the contact structure held fixed.

The baseline every micromechanical law must beat: Z, a_c and theta_c never change, and the stress
follows ``dp = K d(eps_v)``, ``ds = 2 G d(eps_dev)`` (2D, compression positive, tensor shear).
With Voigt ``[xx, yy, xy]``: ``dsig_xx = (K + G) de_xx + (K - G) de_yy``,
``dsig_yy = (K - G) de_xx + (K + G) de_yy``, ``dsig_xy = 2 G de_xy``.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np
from numba import njit

from granfab.errors import InputError
from granfab.laws import EvolutionLaw, LawStatus, Parameter, Variable, allocation_free

_OK = int(LawStatus.OK)
_NON_FINITE = int(LawStatus.NON_FINITE)


@allocation_free
@njit(cache=True, error_model="numpy")
def frozen_tangent(params, y, deps, D):
    """Isotropic 2D tangent ``D`` (3x3, Voigt, tensor shear) from K = params[0], G = params[1]."""
    K = params[0]
    G = params[1]
    D[0, 0] = K + G
    D[0, 1] = K - G
    D[0, 2] = 0.0
    D[1, 0] = K - G
    D[1, 1] = K + G
    D[1, 2] = 0.0
    D[2, 0] = 0.0
    D[2, 1] = 0.0
    D[2, 2] = 2.0 * G
    return _OK


@allocation_free
@njit(cache=True, error_model="numpy")
def frozen_rate(params, y, deps, dsig, stress_given, out):
    """dy/ds: strain rate copied, stress rate from the isotropic tangent, structure fixed."""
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
    for k in range(out.shape[0]):
        if not np.isfinite(out[k]):
            return _NON_FINITE
    return _OK


@njit(cache=True, error_model="numpy")
def frozen_jacobian(params, y, deps, dsig, stress_given, J):
    """The rate does not depend on the state: J = 0."""
    for i in range(J.shape[0]):
        for j in range(J.shape[1]):
            J[i, j] = 0.0
    return _OK


class FrozenLaw(EvolutionLaw):
    """Linear isotropic elastic point whose contact structure (Z, a_c, theta_c) never changes."""

    name = "frozen"
    description = "linear isotropic elasticity, structure fixed (baseline)"
    parameters = (
        Parameter("K", 1.0e6, "Pa", 0.0, np.inf, "2D bulk modulus: dp = K d(eps_v)"),
        Parameter("G", 5.0e5, "Pa", 0.0, np.inf, "shear modulus: dq = 2 G d(eps_q)"),
    )
    outputs = (
        Variable("p", "Pa", "mean stress (sxx + syy)/2"),
        Variable("q", "Pa", "deviator radius sqrt(((sxx - syy)/2)^2 + sxy^2)"),
        Variable("Z", "-", "coordination number"),
        Variable("a_c", "-", "fabric anisotropy"),
        Variable("theta_c", "rad", "major fabric direction"),
    )
    _state_variables = (
        Variable("Z", "-", "coordination number", 0.0, np.inf),
        Variable("a_c", "-", "fabric anisotropy", 0.0, 1.0),
        Variable("theta_c", "rad", "major fabric direction", 0.0, np.pi, periodic=True),
    )

    @property
    def state_variables(self) -> tuple[Variable, ...]:
        return self._state_variables

    def check_parameters(self, params: np.ndarray, source: str | None = None) -> None:
        if params[0] <= 0.0 and params[1] <= 0.0:
            raise InputError(
                "K and G cannot both be zero", key="K", value=float(params[0]),
                allowed="K > 0 or G > 0", source=source,
            )

    def initial_state(self, params: np.ndarray, initial: Mapping[str, Any]) -> np.ndarray:
        y = np.zeros(self.n_state)
        for key, rows in (("strain", slice(0, 3)), ("stress", slice(3, 6))):
            value = np.asarray(initial.get(key, (0.0, 0.0, 0.0)), dtype=float)
            if value.shape != (3,):  # no broadcasting of a 1-element list
                raise InputError("needs three components", key=f"initial.{key}",
                                 value=value.tolist(), allowed="[xx, yy, xy]")
            y[rows] = value
        y[6] = float(initial.get("Z", 4.0))
        y[7] = float(initial.get("a_c", 0.0))
        y[8] = float(initial.get("theta_c", 0.0))
        return y

    @property
    def rate_kernel(self):
        return frozen_rate

    @property
    def tangent_kernel(self):
        return frozen_tangent

    @property
    def jacobian_kernel(self):
        return frozen_jacobian

    def derived(self, params: np.ndarray, y: np.ndarray) -> dict[str, np.ndarray]:
        y = np.asarray(y)
        sxx, syy, sxy = y[..., 3], y[..., 4], y[..., 5]
        return {
            "p": 0.5 * (sxx + syy),
            "q": np.hypot(0.5 * (sxx - syy), sxy),
            "Z": y[..., 6],
            "a_c": y[..., 7],
            "theta_c": y[..., 8],
        }
