"""A :class:`~granfab_dem.loadpath.LoadPath` packed into the arrays the compiled driver reads.

Checks that need the law happen here and raise InputError naming the segment and key: a stop
event on a quantity the law does not have, a stress row for a law that cannot carry stress
control (``law.supports_stress_control`` False).
"""

from __future__ import annotations

import math

import numpy as np
from granfab_dem.loadpath import ControlKind, LoadPath

from granfab.driver import _kernels as kn
from granfab.driver.records import PackedPath
from granfab.errors import InputError

_BUILTIN = {"p": kn.Q_P, "q": kn.Q_Q, "eta": kn.Q_ETA, "strain_xx": 0, "strain_yy": 1,
            "strain_xy": 2, "stress_xx": 3, "stress_yy": 4, "stress_xy": 5}


def quantity_code(name: str, law) -> int | None:
    """Code of a stop-event quantity for the compiled driver (see ``_kernels.quantity``)."""
    if name in _BUILTIN:
        return _BUILTIN[name]
    if name in law.state_names:
        return law.state_names.index(name)
    names = tuple(law.output_kernel_names)
    if law.output_kernel is not None and name in names:
        return kn.Q_OUTPUT0 - names.index(name)
    return None


def pack_path(path: LoadPath, law, y0: np.ndarray, steps: int | None = None) -> PackedPath:
    """Pack ``path`` for ``law`` starting from state ``y0``; ``steps`` overrides every segment's
    step count."""
    n = len(path.segments)
    m = max([len(s.stop) for s in path.segments] + [1])
    packed = PackedPath.empty(n, m)
    (seg_row, seg_kind, seg_value, seg_abs, seg_gsig, seg_mode, seg_steps, seg_inc, stop_code,
     stop_dir, stop_val, seg_end, _) = packed
    stress_ok = law.supports_stress_control
    strain = np.array(y0[0:3], float)
    stress = np.array(y0[3:6], float)
    rows = 1
    src = path.source or "<path>"
    for s, seg in enumerate(path.segments):
        where = f"segment[{s + 1}] ({seg.name})"
        for i, c in enumerate(seg.controls):
            seg_row[s, i] = c.row
            seg_kind[s, i] = 0 if c.kind is ControlKind.STRAIN else 1
            seg_abs[s, i] = 1 if c.target is not None else 0
            seg_value[s, i] = c.target if c.target is not None else c.increment
            if c.kind is ControlKind.STRESS and not stress_ok:
                raise InputError(
                    f"law {law.name!r} cannot follow a stress control (it has no stiffness)",
                    key=f"{where}.{c.variable}", value=f"stress control of {c.variable}",
                    allowed="strain controls only for this law", source=src)
        if seg.given_stress is not None:
            seg_mode[s] = kn.GIVEN
            seg_gsig[s] = seg.given_stress
        elif all(c.kind is ControlKind.STRAIN for c in seg.controls):
            seg_mode[s] = kn.STRAIN_ONLY
        else:
            seg_mode[s] = kn.MIXED
        for e, ev in enumerate(seg.stop):
            code = quantity_code(ev.quantity, law)
            if code is None:
                raise InputError(
                    f"law {law.name!r} has no quantity {ev.quantity!r} for a stop event",
                    key=f"{where}.stop.{ev.key}", value=ev.value,
                    allowed=", ".join([*_BUILTIN, *law.state_names[6:],
                                       *law.output_kernel_names]), source=src)
            stop_code[s, e] = code
            stop_dir[s, e] = ev.direction
            stop_val[s, e] = ev.value
        seg_end[s] = 1 if seg.on_stop == "end" else 0
        if steps is not None:
            seg_steps[s] = steps
        else:
            seg_steps[s] = seg.steps if seg.steps is not None else path.default_steps
            if seg.steps is None and seg.increment is not None:
                seg_inc[s] = seg.increment
        nst = seg.n_steps(strain, stress, path.default_steps) if steps is None else steps
        rows += nst + 1
        # track the start of the next segment where the rows fix it (for the row estimate)
        E, S, R = seg.linear_form(strain, stress)
        if np.all(S == 0.0) and abs(np.linalg.det(E)) > 0.0:
            strain = strain + np.linalg.solve(E, R)
        if not math.isfinite(rows):
            rows = 1
    return packed._replace(n_rows=int(rows))
