"""The :class:`EvolutionLaw` protocol: what a law declares and the kernels it provides.

Contract (read this before writing a law or an integrator):

* **State vector.** A material point is one ``float64`` vector ``y`` of length ``law.n_state``.
  Its first six slots are the same for every law: ``y[0:3]`` the strain and ``y[3:6]`` the stress,
  both in Voigt order ``[xx, yy, xy]`` with tensor (not engineering) shear and compression
  positive (docs/theory.md, "Conventions"). The law's own variables follow, in the order of
  ``law.state_variables``; run-file names are used where the quantity is the same (``Z``,
  ``a_c``, ``theta_c``...).
* **Parameters.** One ``float64`` vector ``params`` packed by :meth:`EvolutionLaw.pack_parameters`
  (defaults filled in, bounds checked): ``law.parameters`` in their order unless the law says
  otherwise in ``law.parameter_slots`` (a composed law appends its own after its family's whole
  vector, so the family's kernels read it in place); a law may append option codes of its own.
* **Rate kernel.** ``law.rate_kernel`` is an ``@njit(cache=True)`` function

  ``rate(params, y, deps, dsig, stress_given, out) -> int``

  that writes ``out = dy/ds`` for a pseudo-time ``s`` along which the strain moves at rate
  ``deps`` (3,). ``out[0:3] = deps``. If ``stress_given`` is false the law's own stiffness gives
  the stress rate ``out[3:6]`` from ``deps``; if true, ``out[3:6] = dsig`` and the structure is
  driven by that stress rate (a path measured in a DEM run, where both are known). Laws in this
  class are rate independent: ``rate`` is positively homogeneous of degree one in
  ``(deps, dsig)``, but need not be odd (loss and gain switch with the sign of directional
  rates). It returns a :class:`LawStatus` code; ``0`` means success. A kernel never raises and
  never returns NaN silently: it returns a non-zero status and the driver turns that into an
  :class:`~granfab.errors.UnstableError`, using :meth:`EvolutionLaw.explain` for the message.
* **Tangent kernel** (optional). ``tangent(params, y, deps, D) -> int`` writes the 3x3 tangent
  ``D`` with ``dsig = D @ deps`` (it may depend on the direction of ``deps``). The driver falls
  back to finite differences when a law has none.
* **Jacobian kernel** (optional). ``jacobian(params, y, deps, dsig, stress_given, J) -> int``
  writes ``J = d(rate)/dy`` (n_state x n_state) for implicit integrators and stiffness detection.
* **Allocation-free kernels** (optional). A rate or tangent kernel that allocates nothing, in
  itself or in what it calls (no ``np.empty``, no array returned), may say so with
  :func:`allocation_free`. When both of a law's say so, the driver compiles its per-stage
  functions without numba's reference counting, most of its own cost per step.
* **Step-limit hint** (optional, added after the first release; ``None`` by default).
  ``max_step(params, y, deps, dsig, stress_given) -> float`` returns the largest pseudo-time
  step ``ds`` over which the law's finite-step assumptions hold (for the loss laws: the largest
  relative drop of the directional normal force, ``max_theta x(theta)``, stays below the
  parameter ``x_max``); ``inf`` when there is no limit. A driver that honours it caps its steps.
* **Increment kernel** (optional, ``None`` by default).
  ``increment(params, y, deps, dsig, stress_given, ds, y_out) -> int`` applies one finite step
  ``y -> y_out`` of size ``ds`` with the law's finite-step form (the loss laws: docs/theory.md,
  "Updates", with the finite-step C_P(x)); it returns a status of its own when the step is too
  large. Integrators that work on the rate kernel never need it.
* **Compiled outputs** (optional, ``None`` by default). ``outputs(params, y, out) -> int`` writes
  ``out[k]`` for the names in ``law.output_kernel_names`` (e.g. ``Z``, ``a_c`` of a law whose
  state holds a histogram), so compiled drivers can evaluate stop events on them.
* **Run inputs** (optional). :meth:`EvolutionLaw.run_inputs` returns the parameters and the
  initial state a DEM run file sets by itself (the scene's friction and stiffness, the state at
  output 0), for a law whose card describes a material rather than one run; the driver applies
  them when the law is driven along that run.
* **Status codes.** :class:`LawStatus` holds the codes any law may return (``OK``, a
  non-finite result, an invalid state, an inner iteration that did not converge). A law names
  the codes of its own mechanisms in ``law.status_codes``, a tuple of ``IntEnum`` classes whose
  values differ from the generic ones (checked when the class is made); :meth:`explain` and
  :meth:`status_name` read both.
* **Calibration** (optional). :meth:`EvolutionLaw.calibration_plan` is the core's fit of a law
  on DEM runs (:func:`granfab.compare.calibrate.calibrate`): it returns a
  :class:`~granfab.laws.calibration.CalibrationPlan` (the card's options, the parameters
  fitted within their declared bounds, the default window, how a run's measures become the
  card's values) or None, the default. A law calibrated by a procedure of its own instead names
  it in ``law.calibration`` as ``"module:function"``: ``function(run_files, **options) ->
  (card_text, report)``. The core imports it only when asked, so a plugin's calibration may
  import the law freely.
* **Derived outputs.** :meth:`EvolutionLaw.derived` maps states (any leading shape, last axis
  ``n_state``) to named arrays (``p``, ``q``, ``Z``, ``a_c``, ``a_n``, ``a_t``...). Asking for
  an output a law does not declare raises :class:`~granfab.errors.OutputNotImplementedError`.

Laws know nothing of integrators; integrators know laws only through this protocol.
"""

from __future__ import annotations

import math
from abc import ABC, abstractmethod
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from enum import IntEnum
from typing import Any, ClassVar

import numpy as np

from granfab.errors import InputError, OutputNotImplementedError
from granfab.laws.calibration import CalibrationPlan

STRAIN = slice(0, 3)
STRESS = slice(3, 6)
N_KINEMATIC = 6
KINEMATIC_NAMES = ("strain_xx", "strain_yy", "strain_xy", "stress_xx", "stress_yy", "stress_xy")


def allocation_free(kernel):
    """Mark an njit kernel as allocating nothing (see the module docstring); returns it.

    The mark sits on the kernel, not on the law, so a subclass that brings kernels of its own
    does not inherit a claim made for its parent's. Claimed wrongly, the driver fails to compile
    with numba's "NRT required but not enabled".
    """
    kernel.allocation_free = True
    return kernel


class LawStatus(IntEnum):
    """The codes any law kernel may return. Anything but ``OK`` is a loud failure; a law's own
    codes (its mechanisms' failures) live in the law's ``status_codes``, with other values."""

    OK = 0
    FIXED_POINT_NOT_CONVERGED = 5  # an iteration inside the kernel did not converge
    NON_FINITE = 6
    INVALID_STATE = 7  # a state the law is not defined for (a mean stress <= 0, say)


@dataclass(frozen=True)
class Parameter:
    """A law parameter: name, default, unit and inclusive bounds."""

    name: str
    default: float
    unit: str = "-"
    lower: float = -math.inf
    upper: float = math.inf
    doc: str = ""

    def check(self, value: Any, source: str | None = None) -> float:
        """Return ``value`` as a float, or raise InputError naming it and the allowed range."""
        if isinstance(value, bool) or not isinstance(value, int | float | np.floating | np.integer):
            raise InputError(
                "must be a number", key=self.name, value=value, allowed="a real number",
                source=source,
            )
        v = float(value)
        if not math.isfinite(v) or not (self.lower <= v <= self.upper):
            raise InputError(
                "out of range", key=self.name, value=value,
                allowed=f"finite, in [{self.lower:g}, {self.upper:g}]", source=source,
            )
        return v


@dataclass(frozen=True)
class Variable:
    """A state variable or output: name (run-file name where one exists), unit and bounds."""

    name: str
    unit: str = "-"
    doc: str = ""
    lower: float = -math.inf
    upper: float = math.inf
    #: an angle that wraps: ``lower`` and ``upper`` bound the initial state only, never the
    #: states a drive reaches (the driver leaves it free)
    periodic: bool = False


def _check_status_codes(cls: type) -> None:
    """TypeError unless a law's own status codes differ from the generic ones and each other."""
    names = {int(m): m.name for m in LawStatus}
    for enum in cls.status_codes:
        for member in enum:
            taken = names.get(int(member))
            if taken is not None and taken != member.name:
                raise TypeError(
                    f"law class {cls.__name__}: status {enum.__name__}.{member.name} = "
                    f"{int(member)} is already {taken}; give it another value")
            names[int(member)] = member.name


class EvolutionLaw(ABC):
    """Base class of every evolution law (see the module docstring for the contract).

    Subclasses set the class attributes and implement :meth:`initial_state`, :meth:`derived`
    and the ``rate_kernel`` property. Structural options that change the size of the state
    (an angular grid of K bins, say) are constructor keywords, validated in ``__init__``.
    """

    name: ClassVar[str]
    description: ClassVar[str] = ""
    parameters: ClassVar[tuple[Parameter, ...]] = ()
    outputs: ClassVar[tuple[Variable, ...]] = ()
    #: the constructor's options and what each does, for ``granfab laws``
    option_doc: ClassVar[Mapping[str, str]] = {}
    #: False for a law without a stiffness of its own: a path with a stress control is refused
    supports_stress_control: ClassVar[bool] = True
    #: the keys a card's ``[initial]`` table may hold; None: strain, stress and the names of
    #: the state variables
    initial_keys: ClassVar[tuple[str, ...] | None] = None
    #: the law's own status codes (IntEnum classes, values other than LawStatus's)
    status_codes: ClassVar[tuple[type[IntEnum], ...]] = ()
    calibration: ClassVar[str | None] = None  # "module:function" (see the module docstring)
    #: the integrator a drive uses when the caller names none; a law whose rates grow stiff
    #: (a relaxation that speeds up with the stiffness number, say) asks for error control
    default_integrator: ClassVar[str] = "rk4"
    #: its tolerance (``rtol``) when the caller gives none; None: the integrator's own
    default_rtol: ClassVar[float | None] = None

    def __init_subclass__(cls, **kwargs: Any) -> None:
        super().__init_subclass__(**kwargs)
        _check_status_codes(cls)

    def __init__(self, **options: Any) -> None:
        if options:
            key = sorted(options)[0]
            raise InputError(
                f"law {self.name!r} takes no options", key=key, value=options[key],
                allowed="none",
            )
        self.options: dict[str, Any] = {}

    # -- declarations -------------------------------------------------------------------------
    @property
    @abstractmethod
    def state_variables(self) -> tuple[Variable, ...]:
        """The law's own state variables, stored after the six kinematic slots."""

    @property
    def state_names(self) -> tuple[str, ...]:
        return KINEMATIC_NAMES + tuple(v.name for v in self.state_variables)

    @property
    def n_state(self) -> int:
        return N_KINEMATIC + len(self.state_variables)

    @property
    def parameter_names(self) -> tuple[str, ...]:
        return tuple(p.name for p in self.parameters)

    @property
    def parameter_slots(self) -> tuple[int, ...]:
        """Where each of ``law.parameters`` sits in the packed vector: its declaration order by
        default; a composed law that appends its parameters after its family's vector (option
        codes included) says where they went."""
        return tuple(range(len(self.parameters)))

    def parameter_slot(self, name: str) -> int:
        """The slot of the parameter ``name`` in the packed vector (InputError if unknown)."""
        names = self.parameter_names
        if name not in names:
            raise InputError(f"unknown parameter of law {self.name!r}", key=name, value=None,
                             allowed=", ".join(names) or "none")
        return self.parameter_slots[names.index(name)]

    def used_parameters(self) -> tuple[str, ...]:
        """The parameters the law uses with its options (all of them unless it says)."""
        return self.parameter_names

    def state_index(self, name: str) -> int:
        """Position of a named variable in the state vector."""
        try:
            return self.state_names.index(name)
        except ValueError:
            raise OutputNotImplementedError(
                f"law {self.name!r} has no state variable {name!r}; it has {self.state_names}"
            ) from None

    # -- parameters and state -----------------------------------------------------------------
    def pack_parameters(
        self, values: Mapping[str, Any] | None = None, source: str | None = None
    ) -> np.ndarray:
        """Validated parameter vector in declaration order, defaults filled in."""
        values = dict(values or {})
        known = set(self.parameter_names)
        for key in values:
            if key not in known:
                raise InputError(
                    f"unknown parameter of law {self.name!r}", key=key, value=values[key],
                    allowed=", ".join(self.parameter_names) or "none", source=source,
                )
        out = np.empty(len(self.parameters))
        for k, p in enumerate(self.parameters):
            out[k] = p.check(values.get(p.name, p.default), source=source)
        self.check_parameters(out, source=source)
        return out

    def check_parameters(self, params: np.ndarray, source: str | None = None) -> None:
        """Hook for checks that involve several parameters at once (raise InputError)."""

    def unpack_parameters(self, params: np.ndarray) -> dict[str, float]:
        return {p.name: float(params[k])
                for p, k in zip(self.parameters, self.parameter_slots, strict=True)}

    @abstractmethod
    def initial_state(self, params: np.ndarray, initial: Mapping[str, Any]) -> np.ndarray:
        """State vector from a card's ``[initial]`` table (stress, Z, a_c...). Raise InputError."""

    def initial_states(self, params: np.ndarray, initial: Mapping[str, Any],
                       sweep: Mapping[str, np.ndarray]) -> np.ndarray:
        """(P, n_state) states for P points: ``params`` is (P, n_params), ``initial`` the table
        every point shares and ``sweep`` the initial-state values that differ, one array of
        length P (leading axis) per name. This default calls :meth:`initial_state` point by
        point; a law overrides it with array arithmetic for sweeps of many points."""
        P = params.shape[0]
        Y = np.empty((P, self.n_state))
        for k in range(P):
            Y[k] = self.initial_state(params[k], {**initial,
                                                  **{n: v[k] for n, v in sweep.items()}})
        return Y

    def run_inputs(self, run_file: str) -> tuple[dict[str, float], dict[str, Any]] | None:
        """(parameters, initial-state table) that a DEM run file sets when the law is driven
        along it, or None (the default): the card's own values are used."""
        return None

    @classmethod
    def calibration_plan(cls, **settings: Any) -> CalibrationPlan | None:
        """How the core calibrates this law on DEM runs, with the law's own ``settings`` (a
        plan's options, say); None (the default): the core's fit does not apply. Raise
        InputError naming a setting the law does not take."""
        return None

    # -- kernels ------------------------------------------------------------------------------
    @property
    @abstractmethod
    def rate_kernel(self) -> Callable[..., int]:
        """The njit rate kernel (see the module docstring)."""

    @property
    def tangent_kernel(self) -> Callable[..., int] | None:
        return None

    @property
    def jacobian_kernel(self) -> Callable[..., int] | None:
        return None

    @property
    def kernels_allocate(self) -> bool:
        """False when the rate kernel and the tangent kernel (if any) are marked
        :func:`allocation_free`; the Jacobian and output kernels may allocate either way."""
        tangent = self.tangent_kernel
        return not (getattr(self.rate_kernel, "allocation_free", False)
                    and (tangent is None or getattr(tangent, "allocation_free", False)))

    output_kernel_names: ClassVar[tuple[str, ...]] = ()

    @property
    def output_kernel(self) -> Callable[..., int] | None:
        return None

    # -- outputs ------------------------------------------------------------------------------
    @abstractmethod
    def derived(self, params: np.ndarray, y: np.ndarray) -> dict[str, np.ndarray]:
        """Named outputs for states ``y`` of shape (..., n_state)."""

    def output(self, name: str, params: np.ndarray, y: np.ndarray) -> np.ndarray:
        out = self.derived(params, y)
        if name not in out:
            raise OutputNotImplementedError(
                f"law {self.name!r} does not provide {name!r}; it provides {sorted(out)}"
            )
        return out[name]

    def range_limit(self, params: np.ndarray, y: np.ndarray) -> str:
        """One line naming the end of the law's range when the state ``y`` is at it (the driver
        adds it to a failure's message), else "". The base law declares no range."""
        return ""

    def explain(
        self, status: int, params: np.ndarray, y: np.ndarray, deps: np.ndarray
    ) -> str:
        """One line saying what a non-zero status means for this state and increment."""
        return f"law {self.name!r}: {self.status_name(status)}"

    def status_name(self, status: int) -> str:
        """A status code in words: the law's own name for it, else the generic one."""
        for enum in (*self.status_codes, LawStatus):
            try:
                return enum(status).name.lower().replace("_", " ")
            except ValueError:
                continue
        return f"unknown status {status}"

    def __repr__(self) -> str:
        opts = ", ".join(f"{k}={v!r}" for k, v in self.options.items())
        return f"{type(self).__name__}({opts})"
