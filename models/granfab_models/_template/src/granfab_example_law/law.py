"""``example_relaxation``: a phenomenological law written as a granfab plugin (the template).

Z relaxes towards a critical value and the fabric towards the direction of the deviatoric
strain rate, both paced by the deviatoric strain (a Rothenburg & Kruyt 2004 style ODE, here only
to show the plugin mechanics):

    dZ/ds   = -c_Z (Z - Z_cs) |d gamma/ds|,
    d a/ds  =  c_a (a_max e - a |d gamma/ds|),

with ``a = (a_c cos 2 theta_c, a_c sin 2 theta_c)``, ``d gamma = ((de_xx - de_yy)/2, de_xy)``
(tensor shear, compression positive), ``|d gamma|`` its norm and ``e = d gamma`` (so both rates
are positively homogeneous of degree one, as the protocol requires). The stress rate is linear
isotropic elasticity with K, G (or the given stress rate). Along a constant-direction shear path
``Z(gamma) = Z_cs + (Z0 - Z_cs) exp(-c_Z gamma)`` exactly, which the template's test checks.

What a plugin must provide (see ``granfab.laws.protocol``): class attributes ``name``,
``description``, ``parameters``; the ``state_variables`` property; ``initial_state``; the njit
``rate_kernel``; ``derived``. Optional: ``tangent_kernel``, ``jacobian_kernel``.

It builds only on granfab's public plugin API: ``granfab.laws`` (``EvolutionLaw``,
``LawStatus``, ``Parameter``, ``Variable``) and ``granfab.errors.InputError``. The kernels read
each parameter through its slot looked up by name in ``PARAMETERS`` (``params[C_Z]``), never
by a number written by hand, so reordering or adding parameters cannot mix them up.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from enum import IntEnum
from typing import Any

import numpy as np
from numba import njit

from granfab.errors import InputError
from granfab.laws import (
    CalibrationPlan,
    CalibrationStart,
    EvolutionLaw,
    LawStatus,
    Parameter,
    RunValues,
    Variable,
)


class ExampleStatus(IntEnum):
    """The law's own status code, beside the generic ``LawStatus`` ones (other values)."""

    NEGATIVE_COORDINATION = 8


_OK = int(LawStatus.OK)
_NON_FINITE = int(LawStatus.NON_FINITE)
_NEG_Z = int(ExampleStatus.NEGATIVE_COORDINATION)

PARAMETERS = (
    Parameter("K", 1.0e6, "Pa", 0.0, math.inf, "2D bulk modulus"),
    Parameter("G", 5.0e5, "Pa", 0.0, math.inf, "shear modulus"),
    Parameter("c_Z", 300.0, "-", 0.0, 1.0e6, "relaxation rate of Z per unit shear strain"),
    Parameter("Z_cs", 3.2, "-", 0.0, 12.0, "critical-state coordination number"),
    Parameter("c_a", 300.0, "-", 0.0, 1.0e6, "relaxation rate of the fabric"),
    Parameter("a_max", 0.4, "-", 0.0, 1.0, "fabric anisotropy reached in steady shear"),
)
_SLOT = {p.name: k for k, p in enumerate(PARAMETERS)}
# each parameter's slot in the packed vector, by name (module constants: numba inlines them)
K_BULK, G_SHEAR, C_Z, Z_CS, C_A, A_MAX = (_SLOT[n] for n in ("K", "G", "c_Z", "Z_cs", "c_a",
                                                               "a_max"))


@njit(cache=True)
def elastic_tangent(params, y, deps, D):
    """Isotropic 2D tangent (Voigt, tensor shear): dp = K d eps_v, ds = 2 G d eps_dev."""
    K = params[K_BULK]
    G = params[G_SHEAR]
    for i in range(3):
        for j in range(3):
            D[i, j] = 0.0
    D[0, 0] = K + G
    D[0, 1] = K - G
    D[1, 0] = K - G
    D[1, 1] = K + G
    D[2, 2] = 2.0 * G
    return _OK


@njit(cache=True)
def relaxation_rate(params, y, deps, dsig, stress_given, out):
    """dy/ds of the example law; returns a LawStatus code (never raises, never a silent NaN)."""
    for k in range(9):
        if not math.isfinite(y[k]):
            return _NON_FINITE
    if y[6] <= 0.0:
        return _NEG_Z
    K = params[K_BULK]
    G = params[G_SHEAR]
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
    gx = 0.5 * (deps[0] - deps[1])
    gy = deps[2]
    g = math.sqrt(gx * gx + gy * gy)
    out[6] = -params[C_Z] * (y[6] - params[Z_CS]) * g
    out[7] = params[C_A] * (params[A_MAX] * gx - y[7] * g)
    out[8] = params[C_A] * (params[A_MAX] * gy - y[8] * g)
    for k in range(9):
        if not math.isfinite(out[k]):
            return _NON_FINITE
    return _OK


@njit(cache=True)
def relaxation_jacobian(params, y, deps, dsig, stress_given, J):
    """J = d(rate)/dy: only the structure rows depend on the state, linearly."""
    for i in range(J.shape[0]):
        for j in range(J.shape[1]):
            J[i, j] = 0.0
    gx = 0.5 * (deps[0] - deps[1])
    g = math.sqrt(gx * gx + deps[2] * deps[2])
    J[6, 6] = -params[C_Z] * g
    J[7, 7] = -params[C_A] * g
    J[8, 8] = -params[C_A] * g
    return _OK


class ExampleRelaxationLaw(EvolutionLaw):
    """Coordination relaxation towards Z_cs, fabric towards the shear direction (example)."""

    name = "example_relaxation"
    description = "template plugin: Z relaxes to Z_cs and a_c to a_max with the shear strain"
    parameters = PARAMETERS
    outputs = (
        Variable("p", "Pa", "mean stress"),
        Variable("q", "Pa", "deviator radius"),
        Variable("Z", "-", "coordination number"),
        Variable("a_c", "-", "fabric anisotropy"),
        Variable("theta_c", "rad", "major fabric direction"),
    )
    _state_variables = (
        Variable("Z", "-", "coordination number", 0.0, math.inf),
        Variable("a_c_x", "-", "a_c cos 2 theta_c", -1.0, 1.0),
        Variable("a_c_y", "-", "a_c sin 2 theta_c", -1.0, 1.0),
    )
    initial_keys = ("strain", "stress", "Z", "a_c", "theta_c")
    status_codes = (ExampleStatus,)

    @property
    def state_variables(self) -> tuple[Variable, ...]:
        return self._state_variables

    @classmethod
    def calibration_plan(cls, **settings: Any) -> CalibrationPlan:
        """``granfab calibrate`` for this law: c_Z and c_a fitted on the DEM's changes of Z and
        a_c, K and G the run's secant moduli, Z_cs and a_max left at the card's defaults (an
        early window cannot tell them). The law takes no settings."""
        if settings:
            key = next(iter(settings))
            raise InputError("not a calibration setting of this law", key=key,
                             value=settings[key], allowed="none")
        return CalibrationPlan(options={}, fitted=("c_Z", "c_a"), window=2.0e-3,
                               setup=_calibration_start)

    def initial_state(self, params: np.ndarray, initial: Mapping[str, Any]) -> np.ndarray:
        y = np.zeros(self.n_state)
        for key, sl in (("strain", slice(0, 3)), ("stress", slice(3, 6))):
            v = np.asarray(initial.get(key, (0.0, 0.0, 0.0)), dtype=float)
            if v.shape != (3,):
                raise InputError("must be three numbers [xx, yy, xy]", key=f"initial.{key}",
                                 value=initial.get(key), allowed="[xx, yy, xy]")
            y[sl] = v
        a_c = float(initial.get("a_c", 0.0))
        th = float(initial.get("theta_c", 0.0))
        y[6] = float(initial.get("Z", 4.0))
        y[7] = a_c * math.cos(2.0 * th)
        y[8] = a_c * math.sin(2.0 * th)
        return y

    @property
    def rate_kernel(self):
        return relaxation_rate

    @property
    def tangent_kernel(self):
        return elastic_tangent

    @property
    def jacobian_kernel(self):
        return relaxation_jacobian

    def derived(self, params: np.ndarray, y: np.ndarray) -> dict[str, np.ndarray]:
        y = np.asarray(y, dtype=float)
        return {
            "p": 0.5 * (y[..., 3] + y[..., 4]),
            "q": np.hypot(0.5 * (y[..., 3] - y[..., 4]), y[..., 5]),
            "Z": y[..., 6],
            "a_c": np.hypot(y[..., 7], y[..., 8]),
            "theta_c": np.mod(0.5 * np.arctan2(y[..., 8], y[..., 7]), np.pi),
        }


def _calibration_start(runs) -> CalibrationStart:
    """Each run's card values before the fit (its moduli and its state at output 0) and the
    fit's start (the declared defaults) and scale."""
    start = {"c_Z": PARAMETERS[C_Z].default, "c_a": PARAMETERS[C_A].default}
    values = tuple(
        RunValues({"K": max(m.K, 1.0), "G": max(m.G, 1.0), **start},
                  {"stress": [float(v) for v in m.stress[0]], "Z": float(m.series["Z"][0]),
                   "a_c": float(m.series["a_c"][0]), "theta_c": float(m.series["theta_c"][0])},
                  {"K": m.K, "G": m.G})
        for m in runs)
    return CalibrationStart(values, start=start, scale={"c_Z": 100.0, "c_a": 100.0})
