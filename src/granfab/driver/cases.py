"""Failure cases: one failed step written as a small standalone file that can be rerun.

A case (``granfab.case/1``, JSON so that every float round-trips exactly) holds the law (name,
options and class), the parameter vector, the model card text, the state before the failed
step, that step's control (``E``, ``S``, the row rates ``R`` of the step, the stress rates of a
measured segment, the mode), the integrator and its options, and the message. ``granfab drive
--replay CASE`` (or :func:`granfab.driver.replay.replay_case`) reruns exactly that step, so a
failure can be reproduced and turned into a test.
"""

from __future__ import annotations

import dataclasses
import importlib
import json
from pathlib import Path
from typing import Any

import numpy as np
from granfab_dem.atomic import atomic_write_text
from granfab_dem.loadpath import Control, ControlKind, LoadPath, Segment

from granfab.driver import _kernels as kn
from granfab.driver.card import DriveCard
from granfab.errors import InputError
from granfab.laws import get_law

SCHEMA = "granfab.case/1"


def control_dict(ctl: np.ndarray) -> dict[str, Any]:
    """A failed step's packed control (``N_CTL``: E, S, row rates, stress rates, mode) by name."""
    ctl = np.asarray(ctl, float)
    return {"E": ctl[0:9].reshape(3, 3).tolist(), "S": ctl[9:18].reshape(3, 3).tolist(),
            "R": ctl[18:21].tolist(), "stress_rate": ctl[21:24].tolist(), "mode": int(ctl[24])}


def write_case(file: str | Path, card: DriveCard, lp: LoadPath, integ, result) -> Path:
    """Write the failed step of ``result`` to ``file``."""
    law = card.law
    params = np.asarray(result.params, float)
    if params.ndim == 2:
        params = params[result.extra.get("failed_point", 0)]
    data = {
        "schema": SCHEMA,
        "law": law.name,
        "law_class": f"{type(law).__module__}:{type(law).__qualname__}",
        "law_options": law.options,
        "parameter_names": list(law.parameter_names),
        "params": params.tolist(),
        "state_names": list(law.state_names),
        "state": np.asarray(result.failed_state, float).tolist(),
        "control": control_dict(result.failed_control),
        "integrator": {"name": integ.name,
                       **{f.name: getattr(integ, f.name) for f in dataclasses.fields(integ)}},
        "step": result.failed_step,
        "path": lp.name,
        "message": result.message,
        "model_card": card.text,
    }
    file = Path(file)
    atomic_write_text(file, json.dumps(data, indent=1) + "\n")
    return file


def case_law(data: dict[str, Any], source: str):
    """The law a case was written with: by registered name, else by its class."""
    try:
        return get_law(data["law"], **data.get("law_options", {}))
    except InputError:
        mod, _, name = str(data.get("law_class", "")).partition(":")
        try:
            cls = getattr(importlib.import_module(mod), name)
        except (ImportError, AttributeError, ValueError):
            raise InputError("the case's law is not installed", key="law", value=data["law"],
                             source=source) from None
        return cls(**data.get("law_options", {}))


def read_case(file: str | Path) -> dict[str, Any]:
    source = str(file)
    try:
        data = json.loads(Path(file).read_text())
    except (OSError, ValueError) as exc:
        raise InputError(f"cannot read case file: {exc}", source=source) from None
    if not isinstance(data, dict) or data.get("schema") != SCHEMA:
        raise InputError("not a failure case file", key="schema",
                         value=data.get("schema") if isinstance(data, dict) else None,
                         allowed=SCHEMA, source=source)
    return data


def step_path(control: dict[str, Any], state: Any, step: int, name: str) -> LoadPath:
    """The one-step path that reruns a failed step from ``state`` (its start)."""
    return case_path({"control": control, "state": list(state), "step": step, "path": name})


def case_path(data: dict[str, Any]) -> LoadPath:
    """The one-step path of a case."""
    c = data["control"]
    E, S, R = np.array(c["E"]), np.array(c["S"]), np.array(c["R"])
    rows = []
    for i in range(3):
        strain_row = np.any(E[i] != 0.0)
        rows.append(Control("row", ControlKind.STRAIN if strain_row else ControlKind.STRESS,
                            increment=float(R[i]),
                            row=tuple(float(v) for v in (E[i] if strain_row else S[i]))))
    given = None
    if c["mode"] == kn.GIVEN:
        given = tuple(float(a + b) for a, b in zip(data["state"][3:6], c["stress_rate"]))
    seg = Segment(f"replay of step {data['step']}", tuple(rows), steps=1, given_stress=given)
    return LoadPath(name=f"replay: {data['path']}", segments=(seg,), source="<case>")
