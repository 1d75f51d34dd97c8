"""How a run's state is laid out in a checkpoint, and where the stepping loop re-enters.

Each component of a run has ``state_dict()`` -> its own arrays (and JSON-able attributes) under
its own names, and a matching ``load_state`` (or ``from_state``): the simulation, its contact
table, the microstatistics recorder with its chatter filter and net tracker, the run recorder.
A checkpoint (``/checkpoint`` of a ``granfab.run/1`` file) stores them side by side as one flat
group; :func:`prefixed` files a component's arrays under its prefix (``table_``, ``micro_``,
...) and :func:`unprefixed` takes them back. :class:`LoopPosition` is where
:func:`granfab_dem.runner.run_programs` re-enters its loop on resume.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any, NamedTuple

import numpy as np


def prefixed(prefix: str, arrays: Mapping[str, Any]) -> dict[str, Any]:
    """A component's arrays under ``prefix`` in the checkpoint's flat group."""
    return {prefix + name: value for name, value in arrays.items()}


def unprefixed(prefix: str, arrays: Mapping[str, Any]) -> dict[str, Any]:
    """The arrays filed under ``prefix``, by their component's own names."""
    return {name[len(prefix):]: value for name, value in arrays.items()
            if name.startswith(prefix)}


def record_arrays(record: NamedTuple) -> dict[str, np.ndarray]:
    """The fields of a record of arrays (a ContactSet, a ContactTable) as copies, by name."""
    return {name: np.array(value, copy=True) for name, value in record._asdict().items()}


def record_from(cls, arrays: Mapping[str, Any]):
    """The record ``cls`` rebuilt from :func:`record_arrays` (contiguous copies)."""
    return cls(*[np.ascontiguousarray(np.array(arrays[name])) for name in cls._fields])


class LoopPosition(NamedTuple):
    """Where the stepping loop of a run stands: the loading program it runs, the next output
    point it steps towards, and the steps left when the program is counted in steps (None
    when it ends at a strain). A checkpoint taken at the top of the loop re-enters here."""

    program: int
    next_output: int
    steps_left: int | None

    @classmethod
    def start(cls) -> LoopPosition:
        """The first program, before its first step (its step count set when it starts)."""
        return cls(0, 0, None)

    def to_json(self) -> list:
        return [int(self.program), int(self.next_output),
                None if self.steps_left is None else int(self.steps_left)]

    @classmethod
    def from_json(cls, value, n_programs: int) -> LoopPosition:
        """From :meth:`to_json`; ``None`` (every program done, as checkpoints record it after
        the last one) is the position past the last of ``n_programs``."""
        if value is None:
            return cls(n_programs, 0, None)
        program, next_output, steps_left = value
        return cls(int(program), int(next_output),
                   None if steps_left is None else int(steps_left))
