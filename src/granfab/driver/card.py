"""Model cards as the driver needs them: law, parameter vector, initial state, card text.

Card files are read and validated by :mod:`granfab.config`; :func:`bind` makes the same from a
law, a parameter mapping and an initial-state table given in Python.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from granfab import config
from granfab.errors import InputError
from granfab.laws import EvolutionLaw, get_law


@dataclass(frozen=True)
class DriveCard:
    """A law bound to its parameters and initial state."""

    law: EvolutionLaw
    params: np.ndarray
    y0: np.ndarray
    text: str = ""
    source: str = ""
    initial: dict[str, Any] = field(default_factory=dict)


def load_card(card: str | Path | DriveCard) -> DriveCard:
    """A model card file read and validated by :func:`granfab.config.load_card`."""
    if isinstance(card, DriveCard):
        return card
    path = Path(card)
    if not path.exists():
        raise InputError("no such model card", key="card", value=str(path),
                         allowed="a model card TOML file")
    mc = config.load_card(path)
    law, params, y0 = mc.build()
    initial = {k: (list(v) if isinstance(v, tuple) else v) for k, v in dict(mc.initial).items()}
    return DriveCard(law, np.asarray(params, float), np.asarray(y0, float), mc.text, str(path),
                     initial)


def bind(law: Any, params: dict | np.ndarray | None = None,
         initial: dict | np.ndarray | None = None,
         law_options: dict[str, Any] | None = None) -> DriveCard:
    """A :class:`DriveCard` from a law (name, class or instance), parameters and initial state;
    ``law_options`` are the law's structural options (``pdf``, ``bins`` ...) for a name or a
    class, as in a card's ``[options]``."""
    law = get_law(law, **(law_options or {}))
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


def for_run(card: DriveCard, run_file: str | Path, extrapolate: bool = False) -> DriveCard:
    """``card`` with what the run file sets for its law (:meth:`EvolutionLaw.run_inputs`): the
    scene's parameters and the state at output 0; the card unchanged for a law that takes
    nothing from a run. ``extrapolate`` lets tabulated parameters leave their table's range."""
    inputs = card.law.run_inputs(str(run_file))
    if inputs is None:
        return card
    parameters, initial = inputs
    if card.text:
        mc = config.loads_card(card.text, source=card.source).with_scene(parameters, initial)
        law, params, y0 = mc.build(extrapolate=extrapolate)
        return DriveCard(law, np.asarray(params, float), np.asarray(y0, float), card.text,
                         card.source, dict(initial))
    values = {**card.law.unpack_parameters(card.params), **parameters}
    return bind(card.law, values, dict(initial))
