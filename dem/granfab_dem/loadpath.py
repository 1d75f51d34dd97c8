"""Load paths (``granfab.path/1``): what the DEM and the material-point driver are told to do.

A path is a list of **segments**. Each segment imposes, over its length, three linear
conditions on the increments of strain and stress (Voigt ``[xx, yy, xy]``, tensor shear,
compression positive):

.. math::  E \\, \\Delta\\varepsilon + S \\, \\Delta\\sigma = R

one row per :class:`Control`. The usual laboratory controls are rows of the identity: a
strain-controlled component (``xx = {strain_increment = 1e-3}``) is the row ``e_xx . Δε = 1e-3``,
a stress-controlled one (``yy = "hold"``) the row ``e_yy . Δσ = 0``. The p–q variables are other
rows: ``ev = ε_xx + ε_yy``, ``eq = (ε_xx − ε_yy)/2``, ``p = (σ_xx + σ_yy)/2``,
``q = (σ_xx − σ_yy)/2`` (signed: x is the axial direction). A segment with
``[segment.linear]`` gives ``E``, ``S`` (3x3) and ``R`` (3,) directly.

TOML layout (every key is checked; unknown keys are errors)::

    schema = "granfab.path/1"          # optional
    name = "drained biaxial"
    steps = 100                        # default steps per segment (or `increment`)
    [[segment]]
    name = "shear"
    xx = { strain_increment = 2e-3 }   # or strain = (absolute target), stress, stress_increment
    yy = "hold"                        # stress held: stress_increment = 0 ("fix": strain held)
    xy = "fix"
    increment = 1e-5                   # max strain change of a strain row per step (or steps)
    stop = { eta_above = 0.45, Z_below = 3.9, a_c_above = 0.3 }
    on_stop = "next"                   # or "end": a stop event ends the whole path
    rate = 1e-3                        # optional, for the DEM [1/s]; or duration [s]
    [repeat]                           # optional: segments first..last run `times` times
    first = 2
    times = 10

Absolute targets (``strain``, ``stress``) are reached at the end of the segment, ramped linearly
from the value at its start; strain is measured from the start of the path (the material point's
initial strain). A stop event ``<quantity>_above = v`` ends the segment where the quantity first
reaches ``v`` from below (``_below``: from above); quantities are ``eta`` (q/p with the deviator
radius), ``p``, ``q``, ``strain_xx`` ... ``stress_xy``, or any state variable of the follower
(``Z``, ``a_c``, ...).

CSV tables (:func:`load_path` on ``*.csv``) have a header naming columns among ``strain_xx``
... ``stress_xy`` and optionally ``steps``; every row after the first is the end of one segment
(absolute targets). :func:`from_series` builds the same from arrays (a DEM-measured path).

This module imports nothing of granfab: the DEM (``granfab dem run --path``) and the driver both
read it.
"""

from __future__ import annotations

import csv
import math
from dataclasses import dataclass, field
from enum import Enum
from pathlib import Path
from typing import Any

import numpy as np

from granfab_dem.errors import InputError
from granfab_dem.textfiles import parse_toml, read_text_file

SCHEMA = "granfab.path/1"
COMPONENTS = ("xx", "yy", "xy")


class ControlKind(Enum):
    """Whether a row constrains the strain increment or the stress increment."""

    STRAIN = "strain"
    STRESS = "stress"


# Row vectors of each named variable, applied to Δε (strain rows) or Δσ (stress rows).
_ROWS: dict[str, tuple[tuple[ControlKind, ...], tuple[float, float, float]]] = {
    "xx": ((ControlKind.STRAIN, ControlKind.STRESS), (1.0, 0.0, 0.0)),
    "yy": ((ControlKind.STRAIN, ControlKind.STRESS), (0.0, 1.0, 0.0)),
    "xy": ((ControlKind.STRAIN, ControlKind.STRESS), (0.0, 0.0, 1.0)),
    "ev": ((ControlKind.STRAIN,), (1.0, 1.0, 0.0)),
    "eq": ((ControlKind.STRAIN,), (0.5, -0.5, 0.0)),
    "p": ((ControlKind.STRESS,), (0.5, 0.5, 0.0)),
    "q": ((ControlKind.STRESS,), (0.5, -0.5, 0.0)),
}
VARIABLES = tuple(_ROWS)
_VALUE_KEYS = {
    "strain": (ControlKind.STRAIN, "target"),
    "strain_increment": (ControlKind.STRAIN, "increment"),
    "stress": (ControlKind.STRESS, "target"),
    "stress_increment": (ControlKind.STRESS, "increment"),
}
_SHORTHAND = {"hold": ("stress_increment", 0.0), "fix": ("strain_increment", 0.0)}
_SEGMENT_KEYS = {
    "name", "steps", "increment", "stop", "on_stop", "rate", "duration", "linear", *VARIABLES,
}
_PATH_KEYS = {"schema", "name", "description", "steps", "increment", "repeat", "segment"}
BUILTIN_QUANTITIES = (
    "eta", "p", "q", "strain_xx", "strain_yy", "strain_xy", "stress_xx", "stress_yy", "stress_xy",
)


@dataclass(frozen=True)
class Control:
    """One row of ``E Δε + S Δσ = R``.

    Attributes:
        variable: ``xx``, ``yy``, ``xy`` (one component), ``ev``, ``eq``, ``p``, ``q``, or
            ``row`` (a row of a ``[segment.linear]`` table).
        kind: :class:`ControlKind` (``STRAIN``: the row acts on Δε; ``STRESS``: on Δσ).
        target: absolute value at the end of the segment, or None.
        increment: change over the segment, or None (exactly one of target/increment is set).
        row: the row vector (3,) applied to strain (kind STRAIN) or stress (kind STRESS).
    """

    variable: str
    kind: ControlKind
    target: float | None = None
    increment: float | None = None
    row: tuple[float, float, float] = (1.0, 0.0, 0.0)

    @property
    def component(self) -> str | None:
        """``xx``/``yy``/``xy`` when the row acts on one component only (the DEM's case)."""
        return self.variable if self.variable in COMPONENTS else None

    def change(self, strain0: np.ndarray, stress0: np.ndarray) -> float:
        """The right-hand side of this row for a segment starting at (strain0, stress0)."""
        if self.increment is not None:
            return float(self.increment)
        start = strain0 if self.kind is ControlKind.STRAIN else stress0
        return float(self.target) - float(np.dot(self.row, start))


@dataclass(frozen=True)
class StopEvent:
    """End the segment where ``quantity`` reaches ``value`` (direction +1: from below)."""

    quantity: str
    direction: int
    value: float

    @property
    def key(self) -> str:
        return f"{self.quantity}_{'above' if self.direction > 0 else 'below'}"


@dataclass(frozen=True)
class Segment:
    """One leg of a path: three controls, a step count or size, optional stop events.

    Attributes:
        name: label used in messages.
        controls: three :class:`Control` rows (for per-component segments in xx, yy, xy order).
        steps: number of steps, or None when ``increment`` sets it.
        increment: largest change of a strain row per step (steps = ceil(max|ΔR|/increment)).
        stop: stop events, checked after every step.
        on_stop: ``"next"`` (go on with the next segment) or ``"end"`` (end the path).
        rate: for the DEM, the strain rate of the fastest strain row [1/s], or None.
        duration: for the DEM, the segment's duration [s], or None.
        given_stress: for a measured path followed in both strain and stress (the law's
            ``stress_given`` mode), the absolute stress targets (3,); else None.
    """

    name: str
    controls: tuple[Control, Control, Control]
    steps: int | None = None
    increment: float | None = None
    stop: tuple[StopEvent, ...] = ()
    on_stop: str = "next"
    rate: float | None = None
    duration: float | None = None
    given_stress: tuple[float, float, float] | None = None

    @property
    def per_component(self) -> bool:
        """True when every row controls one of xx, yy, xy (each once): a DEM servo segment."""
        return sorted(c.variable for c in self.controls) == sorted(COMPONENTS)

    def control(self, component: str) -> Control:
        """The control of ``xx``, ``yy`` or ``xy`` in a per-component segment."""
        for c in self.controls:
            if c.variable == component:
                return c
        raise KeyError(f"segment {self.name!r} has no per-component control of {component!r}")

    def linear_form(
        self, strain0: np.ndarray, stress0: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(E, S, R)`` of the whole segment starting at (strain0, stress0)."""
        E = np.zeros((3, 3))
        S = np.zeros((3, 3))
        R = np.zeros(3)
        for i, c in enumerate(self.controls):
            (E if c.kind is ControlKind.STRAIN else S)[i] = c.row
            R[i] = c.change(np.asarray(strain0, float), np.asarray(stress0, float))
        return E, S, R

    def n_steps(self, strain0: np.ndarray, stress0: np.ndarray, default: int = 100) -> int:
        """Number of steps for this segment starting at (strain0, stress0)."""
        if self.steps is not None:
            return self.steps
        if self.increment is not None:
            _, _, R = self.linear_form(strain0, stress0)
            moves = [abs(R[i]) for i, c in enumerate(self.controls) if c.kind is ControlKind.STRAIN]
            biggest = max(moves, default=0.0)
            if biggest > 0.0:
                return max(1, math.ceil(biggest / self.increment * (1.0 - 1e-12)))
        return default


@dataclass(frozen=True)
class LoadPath:
    """A parsed path: expanded segments (repeats applied) and where it came from."""

    name: str
    segments: tuple[Segment, ...]
    description: str = ""
    default_steps: int = 100
    source: str = ""
    text: str = field(default="", repr=False)


def _err(msg: str, key: str, value: Any, allowed: str, source: str) -> InputError:
    return InputError(msg, key=key, value=value, allowed=allowed, source=source)


def _number(v: Any, key: str, source: str, positive: bool = False) -> float:
    if isinstance(v, bool) or not isinstance(v, int | float):
        raise _err("must be a number", key, v, "a real number", source)
    try:
        x = float(v)
    except OverflowError:  # a TOML integer beyond the float range
        x = math.inf
    if not math.isfinite(x) or (positive and x <= 0.0):
        raise _err("out of range", key, v, "a finite number" + (" > 0" if positive else ""),
                   source)
    return x


def _steps(v: Any, key: str, source: str) -> int:
    if isinstance(v, bool) or not isinstance(v, int) or v < 1:
        raise _err("must be a whole number of steps", key, v, "an integer >= 1", source)
    return int(v)


def _parse_control(var: str, spec: Any, where: str, source: str) -> Control:
    kinds, row = _ROWS[var]
    key = f"{where}.{var}"
    if isinstance(spec, str):
        if spec not in _SHORTHAND:
            raise _err("unknown control", key, spec, '"hold" (stress held), "fix" (strain held)'
                       " or a table", source)
        spec = dict([_SHORTHAND[spec]])
    if not isinstance(spec, dict) or len(spec) != 1:
        raise _err("a control needs exactly one of its keys", key, spec,
                   "one of " + ", ".join(_VALUE_KEYS), source)
    (name, value), = spec.items()
    if name not in _VALUE_KEYS:
        raise _err("unknown control", f"{key}.{name}", value, ", ".join(_VALUE_KEYS), source)
    kind, slot = _VALUE_KEYS[name]
    if kind not in kinds:
        allowed = ", ".join(k for k, (kk, _) in _VALUE_KEYS.items() if kk in kinds)
        raise _err(f"{var} is a {kinds[0].value} variable", f"{key}.{name}", value, allowed,
                   source)
    x = _number(value, f"{key}.{name}", source)
    return Control(var, kind, **{slot: x}, row=row)


def _parse_linear(spec: Any, where: str, source: str) -> tuple[Control, Control, Control]:
    key = f"{where}.linear"
    if not isinstance(spec, dict) or set(spec) != {"E", "S", "R"}:
        raise _err("needs exactly the keys E, S, R", key, spec,
                   "E, S: 3x3 lists; R: 3 numbers (changes over the segment)", source)
    try:
        E = np.array(spec["E"], dtype=float).reshape(3, 3)
        S = np.array(spec["S"], dtype=float).reshape(3, 3)
        R = np.array(spec["R"], dtype=float).reshape(3)
    except (TypeError, ValueError):
        raise _err("wrong shape", key, spec, "E, S: 3x3 lists of numbers; R: 3 numbers",
                   source) from None
    if not (np.all(np.isfinite(E)) and np.all(np.isfinite(S)) and np.all(np.isfinite(R))):
        raise _err("must be finite", key, spec, "finite numbers", source)
    rows = []
    for i in range(3):
        e_on, s_on = np.any(E[i] != 0.0), np.any(S[i] != 0.0)
        if e_on == s_on:
            raise _err("each row must act on strain or on stress, not both or neither",
                       f"{key}.row{i + 1}", [E[i].tolist(), S[i].tolist()],
                       "a row with E != 0 and S = 0, or E = 0 and S != 0", source)
        kind = ControlKind.STRAIN if e_on else ControlKind.STRESS
        vec = E[i] if e_on else S[i]
        rows.append(Control("row", kind, increment=float(R[i]), row=tuple(float(v) for v in vec)))
    return tuple(rows)


def _parse_stop(spec: Any, where: str, source: str) -> tuple[StopEvent, ...]:
    if not isinstance(spec, dict):
        raise _err("must be a table", f"{where}.stop", spec,
                   "{ <quantity>_above = v, <quantity>_below = v }", source)
    out = []
    for k, v in spec.items():
        qty, _, side = k.rpartition("_")
        if side not in ("above", "below") or not qty:
            raise _err("unknown stop event", f"{where}.stop.{k}", v,
                       "<quantity>_above or <quantity>_below, quantity among "
                       + ", ".join(BUILTIN_QUANTITIES) + " or a state variable (Z, a_c ...)",
                       source)
        out.append(StopEvent(qty, 1 if side == "above" else -1,
                             _number(v, f"{where}.stop.{k}", source)))
    return tuple(out)


def _check_independent(controls: tuple[Control, ...], where: str, source: str) -> None:
    M = np.zeros((3, 6))
    for i, c in enumerate(controls):
        off = 0 if c.kind is ControlKind.STRAIN else 3
        M[i, off:off + 3] = c.row
    if np.linalg.matrix_rank(M) < 3:
        raise _err("the three controls are not independent", where,
                   [c.variable for c in controls],
                   "three independent rows, e.g. one control for each of xx, yy, xy", source)


def _parse_segment(raw: Any, index: int, defaults: dict, source: str) -> Segment:
    where = f"segment[{index + 1}]"
    if not isinstance(raw, dict):
        raise _err("must be a table", where, raw, "a [[segment]] table", source)
    for k in raw:
        if k not in _SEGMENT_KEYS:
            raise _err("unknown key", f"{where}.{k}", raw[k], ", ".join(sorted(_SEGMENT_KEYS)),
                       source)
    name = str(raw.get("name", f"segment {index + 1}"))
    where = f"segment[{index + 1}] ({name})" if "name" in raw else where
    variables = [v for v in VARIABLES if v in raw]
    if "linear" in raw:
        if variables:
            raise _err("give either [linear] or named controls, not both", f"{where}.linear",
                       variables, "one form per segment", source)
        controls = _parse_linear(raw["linear"], where, source)
    else:
        if len(variables) != 3:
            missing = [c for c in COMPONENTS if c not in raw]
            raise _err("a segment needs exactly three controls", where,
                       variables, "three of " + ", ".join(VARIABLES)
                       + (f" (missing target for {', '.join(missing)})" if missing else ""),
                       source)
        order = sorted(variables, key=lambda v: (COMPONENTS + VARIABLES).index(v))
        controls = tuple(_parse_control(v, raw[v], where, source) for v in order)
    _check_independent(controls, where, source)
    steps = raw.get("steps", None)
    increment = raw.get("increment", None)
    if steps is not None and increment is not None:
        raise _err("give steps or increment, not both", f"{where}.increment", increment,
                   "one of steps, increment", source)
    if steps is None and increment is None:
        steps, increment = defaults.get("steps"), defaults.get("increment")
    steps = None if steps is None else _steps(steps, f"{where}.steps", source)
    increment = (None if increment is None
                 else _number(increment, f"{where}.increment", source, positive=True))
    on_stop = raw.get("on_stop", "next")
    if on_stop not in ("next", "end"):
        raise _err("unknown value", f"{where}.on_stop", on_stop, '"next" or "end"', source)
    rate = raw.get("rate")
    duration = raw.get("duration")
    return Segment(
        name=name,
        controls=controls,
        steps=steps,
        increment=increment,
        stop=_parse_stop(raw.get("stop", {}), where, source),
        on_stop=on_stop,
        rate=None if rate is None else _number(rate, f"{where}.rate", source, positive=True),
        duration=(None if duration is None
                  else _number(duration, f"{where}.duration", source, positive=True)),
    )


def parse_path(data: dict, source: str = "<path>", text: str = "") -> LoadPath:
    """A :class:`LoadPath` from a parsed TOML table (raises InputError naming key and value)."""
    for k in data:
        if k not in _PATH_KEYS:
            raise _err("unknown key", k, data[k], ", ".join(sorted(_PATH_KEYS)), source)
    schema = data.get("schema", SCHEMA)
    if schema != SCHEMA:
        raise _err("unsupported schema", "schema", schema, SCHEMA, source)
    defaults = {}
    if "steps" in data:
        defaults["steps"] = _steps(data["steps"], "steps", source)
    if "increment" in data:
        defaults["increment"] = _number(data["increment"], "increment", source, positive=True)
    if "steps" in defaults and "increment" in defaults:
        raise _err("give steps or increment, not both", "increment", data["increment"],
                   "one of steps, increment", source)
    raw = data.get("segment")
    if not isinstance(raw, list) or not raw:
        raise _err("a path needs at least one [[segment]]", "segment", raw,
                   "one or more [[segment]] tables", source)
    segments = [_parse_segment(s, i, defaults, source) for i, s in enumerate(raw)]
    if "repeat" in data:
        rep = data["repeat"]
        if not isinstance(rep, dict) or set(rep) - {"first", "last", "times"} or "times" not in rep:
            raise _err("must be a table with first, last (optional) and times", "repeat", rep,
                       "{ first = i, last = j, times = n } (1-based, inclusive)", source)
        first = _steps(rep.get("first", 1), "repeat.first", source)
        last = _steps(rep.get("last", len(segments)), "repeat.last", source)
        times = _steps(rep["times"], "repeat.times", source)
        if not first <= last <= len(segments):
            raise _err("out of range", "repeat.last", last,
                       f"first <= last <= {len(segments)}", source)
        block = segments[first - 1:last]
        segments = segments[:first - 1] + block * times + segments[last:]
    return LoadPath(
        name=str(data.get("name", Path(source).stem)),
        segments=tuple(segments),
        description=str(data.get("description", "")),
        default_steps=defaults.get("steps", 100),
        source=source,
        text=text,
    )


def from_series(
    strain: np.ndarray,
    stress: np.ndarray,
    controls: dict[str, str] | None = None,
    steps_per_row: int | np.ndarray = 1,
    name: str = "measured path",
    source: str = "<series>",
) -> LoadPath:
    """A path through measured points: one segment per row after the first.

    Args:
        strain, stress: (K, 3) measured strain and stress (absolute, Voigt, compression +);
            either may be None if every control uses the other.
        controls: per component ``"strain"`` or ``"stress"`` (default: xx strain, yy stress,
            xy strain: axial strain imposed, lateral stress as measured), or the string
            ``"measured"`` for all three strains *and* stresses imposed (stress_given mode).
        steps_per_row: steps for each interval (an int, or (K,) with row 0 ignored).
    """
    rows = None if strain is None else np.asarray(strain, float)
    srows = None if stress is None else np.asarray(stress, float)
    K = len(rows) if rows is not None else len(srows)
    if K < 2:
        raise _err("a measured path needs at least two rows", "rows", K, ">= 2 rows", source)
    measured = controls == "measured"
    if measured:
        controls = dict.fromkeys(COMPONENTS, "strain")
        if srows is None or rows is None:
            raise _err("measured mode needs both strain and stress", "controls", "measured",
                       "strain and stress columns", source)
    controls = {"xx": "strain", "yy": "stress", "xy": "strain"} | dict(controls or {})
    for comp, kind in controls.items():
        if comp not in COMPONENTS or kind not in ("strain", "stress"):
            raise _err("unknown control", f"controls.{comp}", kind,
                       "xx, yy, xy each 'strain' or 'stress'", source)
        if (rows if kind == "strain" else srows) is None:
            raise _err(f"no {kind} column for this control", f"controls.{comp}", kind,
                       f"a {kind}_{comp} column", source)
    steps = np.broadcast_to(np.asarray(steps_per_row), (K,))
    segments = []
    for k in range(1, K):
        ctl = []
        for c, comp in enumerate(COMPONENTS):
            kind = ControlKind(controls[comp])
            vals = rows if kind is ControlKind.STRAIN else srows
            ctl.append(Control(comp, kind, target=float(vals[k, c]), row=_ROWS[comp][1]))
        segments.append(Segment(
            name=f"row {k}",
            controls=tuple(ctl),
            steps=_steps(int(steps[k]), f"steps[row {k}]", source),
            given_stress=tuple(float(v) for v in srows[k]) if measured else None,
        ))
    return LoadPath(name=name, segments=tuple(segments), source=source)


def _read_csv(text: str, source: str, controls: dict[str, str] | None) -> LoadPath:
    """A CSV table as a path; every error about a row names its line in the file (from 1)."""
    numbered = [(n, ln) for n, ln in enumerate(text.splitlines(), start=1)
                if ln.strip() and not ln.lstrip().startswith("#")]
    if not numbered:
        raise _err("empty table", "header", "", "a header line and rows", source)
    header = [h.strip() for h in next(csv.reader([numbered[0][1]]))]
    allowed = [f"{q}_{c}" for q in ("strain", "stress") for c in COMPONENTS] + ["steps"]
    for h in header:
        if h not in allowed:
            raise _err("unknown column", f"line {numbered[0][0]}", h, ", ".join(allowed),
                       source)
    data = []
    for n, line in numbered[1:]:
        row = next(csv.reader([line]))
        if len(row) != len(header):
            raise _err("wrong number of columns", f"line {n}", row, f"{len(header)} values",
                       source)
        try:
            values = [float(v) for v in row]
        except ValueError:
            raise _err("not a number", f"line {n}", row, "numbers", source) from None
        if not all(np.isfinite(values)):
            raise _err("must be finite", f"line {n}", row, "finite numbers", source)
        if "steps" in header:
            k = values[header.index("steps")]
            if not (1 <= k <= 2**53 and k == int(k)):  # 2^53: exact as a float and an int64
                raise _err("must be a whole number of steps", f"line {n}", row,
                           "steps: an integer in [1, 2^53]", source)
        data.append(values)
    arr = np.array(data, dtype=float).reshape(-1, len(header))

    def block(q: str) -> np.ndarray | None:
        cols = [f"{q}_{c}" for c in COMPONENTS]
        if not any(c in header for c in cols):
            return None
        out = np.full((len(arr), 3), np.nan)
        for i, c in enumerate(cols):
            if c in header:
                out[:, i] = arr[:, header.index(c)]
        return out

    strain, stress = block("strain"), block("stress")
    if controls is None:  # one column per component decides; both present: the DEM default
        controls = {}
        for comp in COMPONENTS:
            has_e, has_s = f"strain_{comp}" in header, f"stress_{comp}" in header
            if not (has_e or has_s):
                raise _err("no column for this component (missing target)", "header",
                           header, f"strain_{comp} or stress_{comp}", source)
            if has_e != has_s:
                controls[comp] = "strain" if has_e else "stress"
    for comp, kind in list(controls.items()) + [
        (c, k) for c, k in {"xx": "strain", "yy": "stress", "xy": "strain"}.items()
        if c not in controls
    ]:
        if f"{kind}_{comp}" not in header:
            raise _err("missing column for this control", "header", header, f"{kind}_{comp}",
                       source)
    steps = arr[:, header.index("steps")].astype(int) if "steps" in header else 1
    path = from_series(strain, stress, controls, steps, name=Path(source).stem, source=source)
    return LoadPath(path.name, path.segments, source=source, text=text)


def load_path(file: str | Path, controls: dict[str, str] | None = None) -> LoadPath:
    """Read a path from a TOML file or a CSV table (by suffix). Raises InputError."""
    p = Path(file)
    text = read_text_file(p, "load path")
    if p.suffix.lower() == ".csv":
        return _read_csv(text, str(p), controls)
    return parse_path(parse_toml(text, str(p)), source=str(p), text=text)


def loads_path(text: str, source: str = "<string>") -> LoadPath:
    """Parse a path from TOML text."""
    return parse_path(parse_toml(text, source), source=source, text=text)
