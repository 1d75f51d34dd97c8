"""Model cards: TOML files that say which evolution law to use, with which options, parameters
and initial state (docs/plugins.md §3), read into frozen dataclasses and validated.

A card::

    law = "loss_gain"                 # a registered law name (``granfab laws`` lists them)
    description = "free text"         # optional
    [options]                         # structural options: constructor keywords of the law
    bins = 72
    pdf = "exponential"
    [parameters]                      # numeric parameters (defaults fill the rest)
    omega_n = 0.8
    [initial]                         # initial state: strain, stress (Voigt [xx, yy, xy],
    stress = [1.0e5, 1.0e5, 0.0]      # compression positive), Z, a_c, theta_c ...
    Z = 4.0
    [tables]                          # optional: parameters that are functions of another
    over = "mu"                       # parameter, tabulated (linear interpolation between
    mu = [0.1, 0.3, 0.5, 0.8]         # the rows; a value outside the table's range is an
    M = [0.24, 0.36, 0.40, 0.42]      # error unless the card is built with extrapolate)
    M_sd = [0.01, 0.01, 0.01, 0.01]   # "<name>_sd": the column's uncertainty (kept, not used)
    [ranges]                          # optional: the range each named parameter was measured
    kappa = [1.0e3, 1.0e5]            # over; a value outside is an error unless extrapolated

Everything is checked when the card is read: unknown keys, wrong types, NaN or infinite values,
values out of range, options and parameters the law does not accept. Every failure is an
:class:`~granfab.errors.InputError` naming the file, the key (dotted: ``parameters.omega_n``),
the value and what is allowed. :func:`load_card` returns a :class:`ModelCard`;
:meth:`ModelCard.build` gives the law instance, the packed parameter vector and the initial
state vector the driver integrates. :func:`card_text` writes a card (calibration output).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from types import MappingProxyType
from typing import Any

import numpy as np
from granfab_dem.textfiles import dumps_toml, parse_toml, read_text_file

from granfab.errors import InputError
from granfab.laws import EvolutionLaw, get_law

TOP_KEYS = ("law", "description", "options", "parameters", "initial", "tables",
            "ranges")


@dataclass(frozen=True)
class ModelCard:
    """A validated model card (read-only mappings)."""

    law: str
    options: Mapping[str, Any]
    parameters: Mapping[str, float]
    initial: Mapping[str, Any]
    description: str = ""
    source: str = "<string>"
    text: str = field(default="", repr=False)
    tables: Mapping[str, Any] = field(default_factory=lambda: MappingProxyType({}))
    ranges: Mapping[str, tuple[float, float]] = field(
        default_factory=lambda: MappingProxyType({}))

    def make_law(self) -> EvolutionLaw:
        """A fresh law instance with the card's options."""
        return _with_source(lambda: get_law(self.law, **dict(self.options)), self.source,
                            "options")

    def resolved_parameters(self, extrapolate: bool = False) -> dict[str, float]:
        """The ``[parameters]`` with the ``[tables]`` columns interpolated at the value of the
        table's ``over`` parameter (from ``[parameters]``, else the law's default)."""
        values = dict(self.parameters)
        if not self.tables:
            return values
        over = self.tables["over"]
        x = values.get(over)
        if x is None:
            x = {p.name: p.default for p in self.make_law().parameters}[over]
        values.update(interpolate_tables(self.tables, x, extrapolate, source=self.source))
        return values

    def check_ranges(self, values: Mapping[str, float]) -> None:
        """InputError for a parameter outside the range the card says it was measured over."""
        for name, (lo, hi) in self.ranges.items():
            v = values.get(name)
            if v is None:
                v = {p.name: p.default for p in self.make_law().parameters}.get(name)
            if v is not None and not (lo * (1 - 1e-12) <= v <= hi * (1 + 1e-12)):
                raise InputError(f"{name} lies outside the range the card was measured over",
                                 key=f"parameters.{name}", value=v,
                                 allowed=f"[{lo:g}, {hi:g}] (or extrapolate)",
                                 source=self.source)

    def with_scene(self, parameters: Mapping[str, float], initial: Mapping[str, Any]
                   ) -> ModelCard:
        """The same card with some parameters set (a scene's friction, stiffness ...) and its
        initial state replaced (the state a run starts from)."""
        merged = {**dict(self.parameters), **{k: float(v) for k, v in parameters.items()}}
        return ModelCard(law=self.law, options=self.options,
                         parameters=MappingProxyType(merged),
                         initial=MappingProxyType({k: _freeze(v) for k, v in initial.items()}),
                         description=self.description, source=self.source, text=self.text,
                         tables=self.tables, ranges=self.ranges)

    def build(self, extrapolate: bool = False) -> tuple[EvolutionLaw, np.ndarray, np.ndarray]:
        """(law, params, y0): the law, its packed parameter vector and the initial state.

        The ``[initial]`` keys are checked against the law's ``initial_keys`` (default: strain,
        stress and the names of its state variables), and the state against the bounds its
        state variables declare. ``extrapolate`` lets tabulated parameters leave their table.
        """
        law = self.make_law()
        values = self.resolved_parameters(extrapolate)
        if not extrapolate:
            self.check_ranges(values)
        params = _with_source(lambda: law.pack_parameters(values, source=self.source),
                              self.source, "parameters")
        allowed = law.initial_keys or (("strain", "stress")
                                       + tuple(v.name for v in law.state_variables))
        for key, value in self.initial.items():
            if key not in allowed:
                raise InputError(f"not an initial-state key of law {law.name!r}",
                                 key=f"initial.{key}", value=value,
                                 allowed=", ".join(allowed), source=self.source)
        y0 = _with_source(lambda: np.asarray(law.initial_state(params, _thaw(self.initial)),
                                             dtype=float), self.source, "initial")
        if y0.shape != (law.n_state,) or not np.all(np.isfinite(y0)):
            raise InputError("the initial state is not a finite vector of the law's size",
                             key="initial", value=dict(self.initial),
                             allowed=f"{law.n_state} finite numbers", source=self.source)
        for k, var in enumerate(law.state_variables):
            v = y0[6 + k]
            if not var.lower <= v <= var.upper:
                key = f"initial.{var.name}" if var.name in self.initial else "initial"
                raise InputError(f"the initial {var.name} is out of the law's bounds", key=key,
                                 value=float(v), allowed=f"[{var.lower:g}, {var.upper:g}]",
                                 source=self.source)
        return law, params, y0


def load_card(path: str | Path) -> ModelCard:
    """Read and validate a model card file (InputError names the file, key and value)."""
    path = Path(path)
    return loads_card(read_text_file(path, "model card"), source=str(path))


def loads_card(text: str, source: str = "<string>") -> ModelCard:
    """Parse and validate a model card from its TOML text."""
    return parse_card(parse_toml(text, source), source=source, text=text)


def parse_card(raw: Mapping[str, Any], source: str = "<dict>", text: str = "") -> ModelCard:
    """Validate a card given as a mapping (the parsed TOML)."""
    for key in raw:
        if key not in TOP_KEYS:
            raise InputError("unknown key in a model card", key=key, value=raw[key],
                             allowed=", ".join(TOP_KEYS), source=source)
    if "law" not in raw:
        raise InputError("a model card must name its law", key="law", value=None,
                         allowed="a registered law name (see `granfab laws`)", source=source)
    law = raw["law"]
    if not isinstance(law, str):
        raise InputError("must be a string", key="law", value=law,
                         allowed="a registered law name", source=source)
    description = raw.get("description", "")
    if not isinstance(description, str):
        raise InputError("must be a string", key="description", value=description,
                         allowed="text", source=source)
    tables = {}
    for key in ("options", "parameters", "initial", "tables", "ranges"):
        table = raw.get(key, {})
        if not isinstance(table, Mapping):
            raise InputError("must be a table", key=key, value=table,
                             allowed=f"a TOML table [{key}]", source=source)
        tables[key] = dict(table)
    for key, value in tables["options"].items():
        if not isinstance(value, bool | int | str) or isinstance(value, float):
            raise InputError("an option must be a string, an integer or a boolean",
                             key=f"options.{key}", value=value,
                             allowed="string, integer, true/false", source=source)
    for key, value in tables["parameters"].items():
        if isinstance(value, bool) or not isinstance(value, int | float):
            raise InputError("must be a number", key=f"parameters.{key}", value=value,
                             allowed="a finite real number", source=source)
        if not _finite(value):
            raise InputError("must be finite", key=f"parameters.{key}", value=value,
                             allowed="a finite real number", source=source)
    for key, value in tables["initial"].items():
        _check_initial_value(f"initial.{key}", value, source)
    param_tables = _check_tables(tables["tables"], tables["parameters"], source)
    ranges = {}
    for key, value in tables["ranges"].items():
        if (not isinstance(value, list) or len(value) != 2
                or any(isinstance(v, bool) or not isinstance(v, int | float) or not _finite(v)
                       for v in value) or not value[0] <= value[1]):
            raise InputError("a range is [low, high], two finite numbers", key=f"ranges.{key}",
                             value=value, allowed="[low, high] with low <= high", source=source)
        ranges[key] = (float(value[0]), float(value[1]))
    card = ModelCard(
        law=law,
        tables=MappingProxyType(param_tables),
        ranges=MappingProxyType(ranges),
        options=MappingProxyType(tables["options"]),
        parameters=MappingProxyType({k: float(v) for k, v in tables["parameters"].items()}),
        initial=MappingProxyType({k: _freeze(v) for k, v in tables["initial"].items()}),
        description=description,
        source=source,
        text=text,
    )
    card.build()  # validates the options, parameters and initial state against the law
    return card


def card_text(law: str, options: Mapping[str, Any] | None = None,
              parameters: Mapping[str, float] | None = None,
              initial: Mapping[str, Any] | None = None, description: str = "",
              tables: Mapping[str, Any] | None = None,
              ranges: Mapping[str, Any] | None = None) -> str:
    """TOML text of a card (round-trips through :func:`loads_card`)."""
    data: dict[str, Any] = {"law": law}
    if description:
        data["description"] = description
    for name, table in (("options", options), ("parameters", parameters),
                        ("initial", initial), ("tables", tables), ("ranges", ranges)):
        if table:
            data[name] = table
    return dumps_toml(data, "a card")


def interpolate_tables(tables: Mapping[str, Any], x: float, extrapolate: bool = False,
                       source: str | None = None) -> dict[str, float]:
    """The columns of a ``[tables]`` mapping at ``x`` of its ``over`` column: linear between
    rows, the end segments continued with ``extrapolate``, else an InputError outside."""
    over = tables["over"]
    xs = np.asarray(tables[over], float)
    if not extrapolate and not (xs[0] - 1e-12 <= x <= xs[-1] + 1e-12):
        raise InputError(f"{over} lies outside the range the card's tables were measured over",
                         key=f"parameters.{over}", value=x,
                         allowed=f"[{xs[0]:g}, {xs[-1]:g}] (or extrapolate)", source=source)
    out = {}
    for name, col in tables.items():
        if name in ("over", over) or name.endswith("_sd"):
            continue
        ys = np.asarray(col, float)
        if len(xs) == 1:
            out[name] = float(ys[0])
            continue
        i = int(np.clip(np.searchsorted(xs, x) - 1, 0, len(xs) - 2))
        out[name] = float(ys[i] + (ys[i + 1] - ys[i]) * (x - xs[i]) / (xs[i + 1] - xs[i]))
    return out


# -- helpers ------------------------------------------------------------------------------------
def _check_tables(raw: Mapping[str, Any], parameters: Mapping[str, Any],
                  source: str) -> dict[str, Any]:
    """Validate a ``[tables]`` table (module docstring); columns become tuples of floats. That
    the column names are parameters of the law is checked when the card is built."""
    if not raw:
        return {}
    over = raw.get("over")
    if not isinstance(over, str) or over not in raw:
        raise InputError("[tables] needs 'over', the name of the column the others are "
                         "functions of", key="tables.over", value=over,
                         allowed="a parameter name that is also a column", source=source)
    out: dict[str, Any] = {"over": over}
    n = None
    for key, col in raw.items():
        if key == "over":
            continue
        if (not isinstance(col, list) or not col
                or any(isinstance(v, bool) or not isinstance(v, int | float) or not _finite(v)
                       for v in col)):
            raise InputError("a table column is a list of finite numbers", key=f"tables.{key}",
                             value=col, allowed="[x1, x2, ...]", source=source)
        if n is not None and len(col) != n:
            raise InputError("every table column has as many rows as the others",
                             key=f"tables.{key}", value=len(col), allowed=f"{n} rows",
                             source=source)
        n = len(col)
        if key in parameters and key != over:
            raise InputError("given both in [parameters] and in [tables]",
                             key=f"tables.{key}", value=col, allowed="one of the two",
                             source=source)
        out[key] = tuple(float(v) for v in col)
    for key in out:
        if key.endswith("_sd") and key[:-3] not in out:
            raise InputError("an uncertainty column without its column", key=f"tables.{key}",
                             value=out[key], allowed=f"a column {key[:-3]!r} beside it",
                             source=source)
    xs = np.asarray(out[over])
    if np.any(np.diff(xs) <= 0.0):
        raise InputError("the table's abscissa must increase strictly", key=f"tables.{over}",
                         value=list(xs), allowed="increasing numbers", source=source)
    return out


def _check_initial_value(key: str, value: Any, source: str) -> None:
    values = value if isinstance(value, list) else [value]
    for v in values:
        if isinstance(v, bool) or not isinstance(v, int | float) or not _finite(v):
            raise InputError("must be a finite number or a list of finite numbers", key=key,
                             value=value, allowed="finite real numbers", source=source)


def _finite(v: int | float) -> bool:
    try:
        return math.isfinite(float(v))
    except OverflowError:  # a TOML integer with hundreds of digits
        return False


def _freeze(v: Any) -> Any:
    return tuple(float(x) for x in v) if isinstance(v, list | tuple) else float(v)


def _thaw(m: Mapping[str, Any]) -> dict[str, Any]:
    return {k: (list(v) if isinstance(v, tuple) else v) for k, v in m.items()}


def _with_source(fn, source: str, table: str):
    """Run ``fn``; an InputError gets the card's file and a dotted key, and any other
    TypeError/ValueError a law raises on bad input becomes an InputError naming the table."""
    try:
        return fn()
    except InputError as exc:
        if exc.source and exc.key and "." in exc.key:
            raise
        key = exc.key
        if key and "." not in key and key != "law":
            key = f"{table}.{key}"
        raise InputError(_bare_message(exc), key=key, value=exc.value, allowed=exc.allowed,
                         source=source) from None
    except (TypeError, ValueError) as exc:
        raise InputError(f"rejected by the law: {exc}", key=table, value=None,
                         allowed="see the law's parameters and state (granfab laws)",
                         source=source) from None


def _bare_message(exc: InputError) -> str:
    msg = str(exc)
    if exc.source and msg.startswith(f"{exc.source}:"):
        msg = msg[len(exc.source) + 2:]
    if exc.key is not None:
        prefix = f"{exc.key} = {exc.value!r}: "
        if msg.startswith(prefix):
            msg = msg[len(prefix):]
    if exc.allowed:
        suffix = f" (allowed: {exc.allowed})"
        if msg.endswith(suffix):
            msg = msg[: -len(suffix)]
    return msg
