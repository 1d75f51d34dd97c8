"""Model cards as the driver needs them: law, parameter vector, initial state, card text.

Uses :mod:`granfab.config` (the laws engineer's card loader) when it is installed; until then a
minimal card is read here::

    law = "frozen"            # or [law] name = "frozen" plus options
    [options]                 # structural law options (optional)
    [parameters]              # law parameters (defaults fill the rest)
    K = 1.0e6
    [initial]                 # the law's initial_state table
    stress = [1.0e5, 1.0e5, 0.0]
"""

from __future__ import annotations

import importlib
import tomllib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from granfab.errors import InputError
from granfab.laws import EvolutionLaw, get_law

_KEYS = {"law", "options", "parameters", "initial", "name", "description", "schema", "source",
         "meta", "provenance"}


@dataclass(frozen=True)
class DriveCard:
    """A law bound to its parameters and initial state."""

    law: EvolutionLaw
    params: np.ndarray
    y0: np.ndarray
    text: str = ""
    source: str = ""
    initial: dict[str, Any] = field(default_factory=dict)


def _from_config(path: Path) -> DriveCard | None:
    """Read the card with granfab.config (the laws engineer's loader) when it is installed."""
    try:
        config = importlib.import_module("granfab.config")
    except ModuleNotFoundError:
        return None
    loader = getattr(config, "load_card", None)
    if loader is None:
        return None
    card = loader(path)
    law, params, y0 = card.build()
    initial = {k: (list(v) if isinstance(v, tuple) else v)
               for k, v in dict(getattr(card, "initial", {}) or {}).items()}
    text = getattr(card, "text", "") or path.read_text()
    return DriveCard(law, np.asarray(params, float), np.asarray(y0, float), text, str(path),
                     initial)


def parse_card(data: dict, source: str = "<card>", text: str = "") -> DriveCard:
    """A :class:`DriveCard` from a minimal card table."""
    for k in data:
        if k not in _KEYS:
            raise InputError("unknown key", key=k, value=data[k], allowed=", ".join(sorted(_KEYS)),
                             source=source)
    spec = data.get("law")
    options = dict(data.get("options", {}))
    if isinstance(spec, dict):
        options |= {k: v for k, v in spec.items() if k != "name"}
        spec = spec.get("name")
    if not isinstance(spec, str):
        raise InputError("a card needs the law's name", key="law", value=spec,
                         allowed="law = \"name\" (see `granfab laws`)", source=source)
    law = get_law(spec, **options)
    params = law.pack_parameters(data.get("parameters", {}), source)
    initial = dict(data.get("initial", {}))
    y0 = np.asarray(law.initial_state(params, initial), float)
    return DriveCard(law, params, y0, text, source, initial)


def load_card(card: str | Path | DriveCard) -> DriveCard:
    """Read a model card file (through granfab.config when available)."""
    if isinstance(card, DriveCard):
        return card
    path = Path(card)
    if not path.exists():
        raise InputError("no such model card", key="card", value=str(path),
                         allowed="a model card TOML file")
    found = _from_config(path)
    if found is not None:
        return found
    text = path.read_text()
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise InputError(f"not valid TOML: {exc}", source=str(path)) from None
    return parse_card(data, str(path), text)


def bind(law: Any, params: dict | np.ndarray | None = None,
         initial: dict | np.ndarray | None = None) -> DriveCard:
    """A :class:`DriveCard` from a law (name, class or instance), parameters and initial state."""
    law = get_law(law)
    if isinstance(params, np.ndarray):
        p = np.asarray(params, float)
    else:
        p = law.pack_parameters(params or {})
    if isinstance(initial, np.ndarray):
        y0 = np.asarray(initial, float)
        if y0.shape != (law.n_state,):
            raise InputError("wrong initial state size", key="initial", value=y0.shape,
                             allowed=f"({law.n_state},)")
    else:
        y0 = np.asarray(law.initial_state(p, dict(initial or {})), float)
    return DriveCard(law, p, y0, "", "", dict(initial) if isinstance(initial, dict) else {})
