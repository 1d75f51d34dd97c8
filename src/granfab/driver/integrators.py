"""The integrators behind one interface: a name or an object, as scipy's ``solve_ivp(method=)``.

An :class:`Integrator` is a small frozen description (which compiled scheme, its order, its
linear stability bound and its options); the stepping itself is compiled
(:mod:`granfab.driver._kernels`) so that a whole path runs without returning to Python. The
contract every scheme meets (and the tests check):

1. it advances the state over one path step ("nominal step") whose control rows
   ``E Δε + S Δσ = R/n`` it meets exactly (each stage solves the rows for the strain rate);
2. a failed attempt (law status, state out of bounds, Newton failure, loss of controllability)
   is retried with the step halved, at most ``max_cutbacks`` times, and the size doubles back
   after each success (the adaptive scheme instead shrinks ΔT until ``dt_min``);
3. it counts accepted substeps, rate evaluations, rejections, Newton iterations and Jacobian
   evaluations, and, for the explicit schemes, the steps whose ``h|λ|`` exceeds
   ``stability_bound`` (λ estimated from two stages, Shampine 1977; docs/driver.md). A run of
   ``stiff_run`` such steps is reported with the advice to use ``suggest_instead``.

Names: ``forward_euler``, ``heun``, ``rk4``, ``adaptive`` (alias ``sloan``), ``backward_euler``,
``reference`` (scipy ``solve_ivp``, Radau or LSODA, tight tolerance).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from typing import Any, ClassVar

import numpy as np

from granfab.driver import _kernels as kn
from granfab.driver.methods import Method
from granfab.errors import InputError


@dataclass(frozen=True)
class Integrator:
    """Options shared by every scheme (defaults suit the loss/gain laws).

    Attributes:
        rtol: relative tolerance of the adaptive scheme (Sloan's STOL) and the reference.
        dt_min: smallest pseudo-time substep of the adaptive scheme (fraction of a path step).
        max_cutbacks: how often a failed fixed step may be halved.
        newton_tol: Newton tolerance of backward Euler (scaled max-norm of the update).
        newton_maxit: Newton iterations allowed per step.
        cond_max: largest condition number of the scaled mixed-control matrix E + S D.
        stiff_run: consecutive steps beyond the stability bound that count as stiff.
        event_tol: relative tolerance of a stop-event location (on the quantity).
        max_tiny_substeps: most substeps shorter than 1000 ``dt_min`` (accepted and rejected)
            the adaptive scheme may take for one path step. Near a point the control cannot pass
            (a limit point: the lateral stiffness vanishing under a held stress) the substeps
            that still succeed shrink towards ``dt_min`` and the scheme would crawl on for hours;
            past this it stops loudly. A tight ``rtol`` alone does not make substeps that short.
    """

    name: ClassVar[str] = ""
    method_id: ClassVar[Method]
    order: ClassVar[int] = 0
    stability_bound: ClassVar[float] = math.inf
    suggest_instead: ClassVar[str] = ""
    rtol: float = 1e-6
    dt_min: float = 1e-9
    max_cutbacks: int = 10
    newton_tol: float = 1e-12
    newton_maxit: int = 30
    cond_max: float = 1e12
    stiff_run: int = 15
    event_tol: float = 1e-12
    mixed_tol: float = 1e-13
    mixed_maxit: int = 25
    max_tiny_substeps: int = 10_000

    def options_vector(self) -> np.ndarray:
        o = np.zeros(kn.N_OPTIONS)
        o[kn.O_RTOL] = self.rtol
        o[kn.O_DT_MIN] = self.dt_min
        o[kn.O_MAX_CUT] = self.max_cutbacks
        o[kn.O_NEWTON_TOL] = self.newton_tol
        o[kn.O_NEWTON_MAXIT] = self.newton_maxit
        o[kn.O_COND_MAX] = self.cond_max
        o[kn.O_STIFF_BOUND] = self.stability_bound
        o[kn.O_STIFF_RUN] = self.stiff_run
        o[kn.O_EVENT_TOL] = self.event_tol
        o[kn.O_MIXED_TOL] = self.mixed_tol
        o[kn.O_MIXED_MAXIT] = self.mixed_maxit
        o[kn.O_MAX_TINY] = self.max_tiny_substeps
        return o

    def check(self) -> None:
        for key in ("rtol", "dt_min", "newton_tol", "cond_max", "event_tol", "mixed_tol"):
            v = getattr(self, key)
            if not (isinstance(v, int | float) and math.isfinite(v) and v > 0):
                raise InputError("must be a positive number", key=key, value=v,
                                 allowed="a finite number > 0")
        for key in ("max_cutbacks", "newton_maxit", "stiff_run", "mixed_maxit",
                    "max_tiny_substeps"):
            v = getattr(self, key)
            if not isinstance(v, int) or isinstance(v, bool) or v < 0:
                raise InputError("must be a whole number", key=key, value=v,
                                 allowed="an integer >= 0")
        if self.max_tiny_substeps < 1:
            raise InputError("must be at least 1", key="max_tiny_substeps",
                             value=self.max_tiny_substeps, allowed="an integer >= 1")


@dataclass(frozen=True)
class ForwardEuler(Integrator):
    name: ClassVar[str] = "forward_euler"
    method_id: ClassVar[Method] = Method.FORWARD_EULER
    order: ClassVar[int] = 1
    stability_bound: ClassVar[float] = 2.0
    suggest_instead: ClassVar[str] = "backward_euler (or adaptive with a smaller rtol)"


@dataclass(frozen=True)
class Heun(Integrator):
    name: ClassVar[str] = "heun"
    method_id: ClassVar[Method] = Method.HEUN
    order: ClassVar[int] = 2
    stability_bound: ClassVar[float] = 2.0
    suggest_instead: ClassVar[str] = "backward_euler or reference (Radau)"


@dataclass(frozen=True)
class RK4(Integrator):
    name: ClassVar[str] = "rk4"
    method_id: ClassVar[Method] = Method.RK4
    order: ClassVar[int] = 4
    stability_bound: ClassVar[float] = 2.785
    suggest_instead: ClassVar[str] = "backward_euler or reference (Radau)"


@dataclass(frozen=True)
class Adaptive(Integrator):
    """Sloan (1987) modified-Euler substepping with the Euler error estimate (docs/driver.md):
    accept when the relative error R <= rtol, ``ΔT ← q ΔT`` with ``q = 0.9 sqrt(rtol/R)`` clipped
    to [0.1, 1.1] (q <= 1 right after a rejection); the second-order solution is kept.

    ``dense_output=True`` lets a substep span several path steps of a segment (their control
    rates are equal) and gives the rows at the path steps by quadratic interpolation, so the
    cost follows the smoothness of the solution rather than the number of output rows."""

    name: ClassVar[str] = "adaptive"
    method_id: ClassVar[Method] = Method.ADAPTIVE
    order: ClassVar[int] = 2
    stability_bound: ClassVar[float] = 2.0
    suggest_instead: ClassVar[str] = "backward_euler or reference (Radau)"
    dense_output: bool = False

    def options_vector(self) -> np.ndarray:
        o = super().options_vector()
        o[kn.O_DENSE] = 1.0 if self.dense_output else 0.0
        return o


@dataclass(frozen=True)
class BackwardEuler(Integrator):
    name: ClassVar[str] = "backward_euler"
    method_id: ClassVar[Method] = Method.BACKWARD_EULER
    order: ClassVar[int] = 1


@dataclass(frozen=True)
class Reference(Integrator):
    """scipy ``solve_ivp`` (``method`` Radau or LSODA) at tight tolerance: the yardstick."""

    name: ClassVar[str] = "reference"
    method_id: ClassVar[Method] = Method.REFERENCE
    order: ClassVar[int] = 5
    rtol: float = 1e-10
    atol: float = 1e-14
    method: str = "Radau"

    def check(self) -> None:
        super().check()
        if self.method not in ("Radau", "LSODA", "BDF", "DOP853", "RK45"):
            raise InputError("unknown scipy method", key="method", value=self.method,
                             allowed="Radau, LSODA, BDF, DOP853, RK45")


INTEGRATORS: dict[str, type[Integrator]] = {
    cls.name: cls for cls in (ForwardEuler, Heun, RK4, Adaptive, BackwardEuler, Reference)
}
ALIASES = {"sloan": "adaptive", "euler": "forward_euler", "be": "backward_euler",
           "radau": "reference", "implicit_euler": "backward_euler"}


def get_integrator(spec: str | type[Integrator] | Integrator, **options: Any) -> Integrator:
    """An integrator from a name, a class or an instance, with ``options`` (None ones ignored)."""
    options = {k: v for k, v in options.items() if v is not None}
    if isinstance(spec, Integrator):
        out = replace(spec, **options) if options else spec
    elif isinstance(spec, type) and issubclass(spec, Integrator):
        out = spec(**options)
    elif isinstance(spec, str):
        key = ALIASES.get(spec.lower(), spec.lower())
        if key not in INTEGRATORS:
            raise InputError("unknown integrator", key="integrator", value=spec,
                             allowed=", ".join([*INTEGRATORS, *ALIASES]))
        try:
            out = INTEGRATORS[key](**options)
        except TypeError as exc:
            raise InputError(f"bad integrator option: {exc}", key="integrator", value=spec,
                             allowed="rtol, dt_min, max_cutbacks, newton_tol, ...") from None
    else:
        raise InputError("not an integrator", key="integrator", value=spec,
                         allowed="a name, an Integrator subclass or instance")
    out.check()
    return out
