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
    [tables]                          # optional: parameters that are functions of others,
    over = "mu"                       # tabulated (linear interpolation between the rows; a
    mu = [0.1, 0.3, 0.5, 0.8]         # value outside the table's range is an error unless
    M = [0.24, 0.36, 0.40, 0.42]      # the card is built with extrapolate; several abscissae
    M_sd = [0.01, 0.01, 0.01, 0.01]   # on a grid: granfab.paramtables)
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

from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from types import MappingProxyType
from typing import Any

import numpy as np
from granfab_dem.textfiles import dumps_toml, parse_toml, read_text_file

from granfab.errors import InputError
from granfab.laws import EvolutionLaw, get_law
from granfab.paramtables import abscissae, check_tables, finite_number, interpolate_tables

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
        """The ``[parameters]`` with the ``[tables]`` columns interpolated at the values of the
        table's ``over`` parameters (from ``[parameters]``, else the law's defaults)."""
        values = dict(self.parameters)
        if not self.tables:
            return values
        defaults = {p.name: p.default for p in self.make_law().parameters}
        at = {name: values.get(name, defaults.get(name)) for name in abscissae(self.tables)}
        values.update(interpolate_tables(self.tables, at, extrapolate, source=self.source))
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
        if not finite_number(value):
            raise InputError("must be finite", key=f"parameters.{key}", value=value,
                             allowed="a finite real number", source=source)
    for key, value in tables["initial"].items():
        _check_initial_value(f"initial.{key}", value, source)
    param_tables = check_tables(tables["tables"], tables["parameters"], source)
    ranges = {}
    for key, value in tables["ranges"].items():
        if (not isinstance(value, list) or len(value) != 2
                or any(isinstance(v, bool) or not isinstance(v, int | float) or not finite_number(v)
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


# -- helpers ------------------------------------------------------------------------------------
def _check_initial_value(key: str, value: Any, source: str) -> None:
    values = value if isinstance(value, list) else [value]
    for v in values:
        if isinstance(v, bool) or not isinstance(v, int | float) or not finite_number(v):
            raise InputError("must be a finite number or a list of finite numbers", key=key,
                             value=value, allowed="finite real numbers", source=source)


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
