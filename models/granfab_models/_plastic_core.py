"""Shared pieces of the plastic loss laws (docs/plastic.md): parameters, layout, kernels, options.

The candidate of docs/plastic.md adds to the stress-driven loss/gain laws one loss term paced by
the plastic shear strain, the part of the deviatoric strain the stress increment does not explain
elastically:

    dN^p(theta) = -N(theta) w(theta) beta F(Z - Z_cs) / Z * d eps_q^p,
    d eps_q^p   = < n.d e - n.d s / (2 G0) >_+ ,
    w(theta)    = (1 / f_n(theta)) / <1 / f_n>_N ,

so that dZ^p = -beta F(Z - Z_cs) d eps_q^p exactly (``<w>_N = 1``). Here ``e`` and ``s`` are
the strain and stress deviators as 2-vectors ``((xx - yy)/2, xy)`` (tensor shear, compression
positive), ``n`` is the unit direction of the stress deviator (of the deviatoric strain rate
while the stress is isotropic), so ``n.d e = d eps_q`` and ``n.d s = d q`` on a coaxial path,
and ``2 G0`` is the initial tangent of ``q`` against ``eps_q``. ``F(x) = x |x|`` (option
``plastic_form = "square"``, the proposed form, signed so that Z relaxes towards Z_cs from either
side) or ``F(x) = x`` (``"linear"``). ``f_n(theta) = T(theta)/N(theta)`` with ``T ~ p + 2
n.s^n.n`` from the law's closure; option ``plastic_weight = "uniform"`` sets ``w = 1`` (the
ablation of docs/plastic.md). The term is positively homogeneous of degree one in (d eps, d sigma)
and, through ``< >_+``, incrementally nonlinear; it never changes the stress.

Parameter layout (what ``pack_parameters`` builds for these laws): the loss/gain family's whole
vector first (its 25 numeric parameters, then its option tail: bins, pdf, closure, stiffness,
flags), then ``beta, Z_cs, G0``, then the two plastic option codes. The family's kernels read
their slots of it unchanged, so a plastic kernel hands its own vector to them without a copy;
``law.parameter_slots`` says where each declared parameter sits (cards are keyed by name).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any, ClassVar

import numpy as np
from numba import njit

from granfab.errors import InputError
from granfab.laws import LawStatus, Parameter
from granfab.laws.calibration import CalibrationPlan
from granfab_models import _lossgain_core as core
from granfab_models._lossgain_calibration import plastic_plan

PLASTIC_PARAMETERS = (
    Parameter("beta", 0.0, "-", 0.0, 1.0e7,
              "rate of the plastic relaxation of Z per unit plastic shear strain "
              "(dZ^p = -beta F(Z - Z_cs) d eps_q^p; 0 switches it off)"),
    Parameter("Z_cs", 3.0, "-", 0.0, 10.0,
              "critical-state coordination number (from a separate critical-state test; "
              "it cannot be measured in the early window)"),
    Parameter("G0", 1.0e8, "Pa", 1e-12, math.inf,
              "initial tangent shear modulus, q = 2 G0 eps_q elastically"),
)
PLASTIC_NAMES = tuple(p.name for p in PLASTIC_PARAMETERS)
N_FAMILY = core.N_PARAMETERS + len(core.TAIL)  # the family's whole vector, option tail included
I_BETA, I_ZCS, I_G0 = range(N_FAMILY, N_FAMILY + len(PLASTIC_PARAMETERS))
T_FORM = I_G0 + 1
T_WEIGHT = T_FORM + 1
N_PACKED = T_WEIGHT + 1
#: where each of ``PlasticMixin.parameters`` sits in the packed vector
SLOTS = (*range(core.N_PARAMETERS), I_BETA, I_ZCS, I_G0)

FORMS = ("square", "linear")
WEIGHTS = ("force", "uniform")

_OK = int(LawStatus.OK)
_NEG_T = core._NEG_T


@njit(cache=True, error_model="numpy")
def plastic_shear_rate(G0, y, deps, dstress):
    """d eps_q^p / ds = < n.de - n.ds/(2 G0) >_+ [-] (see the module docstring).

    ``y[3:6]`` is the current stress, ``deps`` the strain rate and ``dstress`` the stress rate,
    Voigt [xx, yy, xy] with tensor shear. ``n`` is the unit stress deviator; while the stress
    is isotropic, the unit deviatoric strain rate. Zero if there is no deviatoric strain rate.
    """
    ded = 0.5 * (deps[0] - deps[1])
    dexy = deps[2]
    d = 0.5 * (y[3] - y[4])
    sxy = y[5]
    q = math.hypot(d, sxy)
    if q > 0.0:
        nx = d / q
        ny = sxy / q
    else:
        r = math.hypot(ded, dexy)
        if r == 0.0:
            return 0.0
        nx = ded / r
        ny = dexy / r
    rate = nx * ded + ny * dexy - (nx * 0.5 * (dstress[0] - dstress[1])
                                   + ny * dstress[2]) / (2.0 * G0)
    return max(rate, 0.0)


@njit(cache=True, error_model="numpy")
def relaxation(params, Z):
    """beta F(Z - Z_cs): dZ^p = -relaxation * d eps_q^p (F from the option plastic_form)."""
    x = Z - params[I_ZCS]
    if int(params[T_FORM]) == 0:
        return params[I_BETA] * x * abs(x)
    return params[I_BETA] * x


@njit(cache=True, error_model="numpy")
def plastic_dZ(params, y, deps, out, Z):
    """dZ^p/ds for the state y, strain rate deps and the stress rate already in out[3:6]."""
    if params[I_BETA] == 0.0:
        return 0.0
    rate = plastic_shear_rate(params[I_G0], y, deps, out[3:6])
    if rate == 0.0:
        return 0.0
    return -relaxation(params, Z) * rate


@njit(cache=True, error_model="numpy")
def capped_step(status, ds, rel, x_max):
    """The family's step hint ``ds`` also keeping the plastic relative loss ``rel * ds`` <=
    ``x_max``; 0 when the plastic part failed (``status``)."""
    if status != _OK:
        return 0.0
    if rel > 0.0:
        return min(ds, x_max / rel)
    return ds


@njit(cache=True, error_model="numpy")
def uses_force_weight(params):
    """True for w(theta) = (1/f_n)/<1/f_n>_N, false for w = 1."""
    return int(params[T_WEIGHT]) == 0


class PlasticMixin:
    """Python side of the plastic laws, placed before a loss/gain law class in the MRO.

    Adds the parameters beta, Z_cs, G0 and the options ``plastic_form`` / ``plastic_weight``,
    and packs them in the layout of the module docstring. The tangent and the compiled outputs
    are the family's, which read the family's part of the vector in place.
    """

    parameters = core.PARAMETERS + PLASTIC_PARAMETERS
    parameter_slots = SLOTS
    # njit kernels of the concrete law: rate and max_step
    plastic_kernels: ClassVar[dict[str, Any]] = {}
    plastic_option_doc = {
        "plastic_form": "square (default: beta (Z - Z_cs)|Z - Z_cs|) | linear",
        "plastic_weight": "force (default: w = (1/f_n)/<1/f_n>_N) | uniform (w = 1)",
    }

    def __init__(self, plastic_form: str = "square", plastic_weight: str = "force",
                 **options: Any) -> None:
        for key, val, allowed in (("plastic_form", plastic_form, FORMS),
                                  ("plastic_weight", plastic_weight, WEIGHTS)):
            if val not in allowed:
                raise InputError("unknown option value", key=f"options.{key}", value=val,
                                 allowed=", ".join(allowed))
        super().__init__(**options)
        self.plastic_form = plastic_form
        self.plastic_weight = plastic_weight
        self.options.update(plastic_form=plastic_form, plastic_weight=plastic_weight)

    def used_parameters(self) -> tuple[str, ...]:
        return (*super().used_parameters(), *PLASTIC_NAMES)

    @classmethod
    def calibration_plan(cls, **settings: Any) -> CalibrationPlan:
        """The family's fit with beta fitted too and Z_cs, G0 set
        (:mod:`granfab_models._lossgain_calibration`)."""
        return plastic_plan(cls.name, "bins" in cls.option_doc, settings)

    def pack_parameters(self, values: Mapping[str, Any] | None = None,
                        source: str | None = None) -> np.ndarray:
        """The family's vector, then beta/Z_cs/G0, then the plastic codes."""
        packed = super().pack_parameters(values, source=source)
        # the family packs every declared parameter (its own, then ours), then its option tail
        n_own = core.N_PARAMETERS
        n_ours = len(PLASTIC_PARAMETERS)
        family = np.concatenate([packed[:n_own], packed[n_own + n_ours:]])
        codes = np.array([FORMS.index(self.plastic_form),
                          WEIGHTS.index(self.plastic_weight)], dtype=float)
        return np.concatenate([family, packed[n_own:n_own + n_ours], codes])

    @property
    def rate_kernel(self):
        return self.plastic_kernels["rate"]

    @property
    def max_step_kernel(self):
        return self.plastic_kernels["max_step"]

    @property
    def jacobian_kernel(self):
        """None: the driver differences the rate."""
        return None

    @property
    def increment_kernel(self):
        """None: the family's finite step would leave the plastic term out."""
        return None
