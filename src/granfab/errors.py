"""The errors of granfab: the engine's, re-exported, plus the core's own."""

from granfab_dem.errors import (
    FileFormatError,
    GranfabError,
    InputError,
    UnstableError,
)


class OutputNotImplementedError(GranfabError, KeyError):
    """A law was asked for an output it does not declare."""


__all__ = [
    "FileFormatError",
    "GranfabError",
    "InputError",
    "OutputNotImplementedError",
    "UnstableError",
]
