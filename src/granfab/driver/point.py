"""One material point, one increment at a time: the API for a calling program.

``state = init(law_or_card, ...)`` gives a :class:`PointState`; ``state = step(state, control)``
applies one increment and returns the new state (the old one is kept in ``state.previous``), so
an FE program or a calibration loop can use granfab as its material point::

    s = init("frozen", params={"K": 1e6, "G": 5e5}, initial={"stress": [1e5, 1e5, 0]})
    s = step(s, {"xx": ("strain", 1e-4), "yy": ("stress", 0.0), "xy": ("strain", 0.0)})
    s.stress, s.strain, s.y

A control is a mapping of variables (``xx``, ``yy``, ``xy``, ``ev``, ``eq``, ``p``, ``q``) to
``("strain" | "stress", increment)``, or a tuple ``(E, S, R)`` of the general linear form
``E Δε + S Δσ = R``. :func:`tangent` gives the algorithmic tangent dΔσ/dΔε of the whole
(sub-stepped) update by finite differences.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from typing import Any

import numpy as np
from granfab_dem.loadpath import Control, ControlKind, LoadPath, Segment

from granfab.driver.card import DriveCard
from granfab.driver.integrators import Integrator, get_integrator
from granfab.driver.paths import _E, _S
from granfab.driver.run import _resolve, drive
from granfab.errors import InputError


@dataclass(frozen=True)
class PointState:
    """A material point between increments: its card (law, parameters), state and method."""

    card: DriveCard
    y: np.ndarray
    integrator: Integrator
    substeps: int = 1
    previous: np.ndarray | None = None
    n_rhs: int = 0

    @property
    def strain(self) -> np.ndarray:
        return self.y[0:3]

    @property
    def stress(self) -> np.ndarray:
        return self.y[3:6]


def init(law_or_card: Any, params: dict | np.ndarray | None = None,
         initial: dict | np.ndarray | None = None, integrator: Any = "rk4", substeps: int = 1,
         **options: Any) -> PointState:
    """A :class:`PointState` at the card's (or the given) initial state."""
    card = _resolve(law_or_card, params, initial)
    return PointState(card, card.y0.copy(), get_integrator(integrator, **options), substeps)


def _segment(control: Any, substeps: int) -> Segment:
    if isinstance(control, tuple) and len(control) == 3:
        E, S, R = (np.asarray(a, float) for a in control)
        rows = []
        for i in range(3):
            strain_row = bool(np.any(E[i] != 0.0))
            rows.append(Control("row", ControlKind.STRAIN if strain_row else ControlKind.STRESS,
                                increment=float(R[i]),
                                row=tuple(float(v) for v in (E[i] if strain_row else S[i]))))
        return Segment("increment", tuple(rows), steps=substeps)
    if not isinstance(control, dict) or len(control) != 3:
        raise InputError("a control needs three rows", key="control", value=control,
                         allowed="{var: ('strain'|'stress', increment)} x3, or (E, S, R)")
    rows = []
    for var, spec in control.items():
        kind, inc = spec
        table = _E if kind == "strain" else _S if kind == "stress" else {}
        if var not in table:
            raise InputError("unknown control", key=f"control.{var}", value=spec,
                             allowed="strain: xx yy xy ev eq; stress: xx yy xy p q")
        rows.append(Control(var, ControlKind(kind), increment=float(inc), row=table[var]))
    return Segment("increment", tuple(rows), steps=substeps)


def step(state: PointState, control: Any) -> PointState:
    """Apply one increment; raises UnstableError (with ``.result``) when it fails."""
    path = LoadPath("increment", (_segment(control, state.substeps),), source="<step>")
    card = replace(state.card, y0=state.y)
    res = drive(card, path, state.integrator, record="final")
    return replace(state, y=res.final.copy(), previous=state.y,
                   n_rhs=state.n_rhs + int(res.counters["n_rhs"]))


def tangent(state: PointState, deps: np.ndarray, rel: float = 1e-6) -> np.ndarray:
    """Algorithmic tangent dΔσ/dΔε (3x3) of the strain-controlled increment ``deps``."""
    deps = np.asarray(deps, float)
    h = rel * max(np.max(np.abs(deps)), 1e-12)

    def sig(d):
        ctl = {c: ("strain", float(v)) for c, v in zip(("xx", "yy", "xy"), d)}
        return step(state, ctl).stress

    base = sig(deps)
    C = np.empty((3, 3))
    for j in range(3):
        d = deps.copy()
        d[j] += h
        C[:, j] = (sig(d) - base) / h
    return C
