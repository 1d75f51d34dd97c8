"""Errors raised by the engine and re-exported by the core.

Two kinds matter to a user, and the command line maps them to exit codes:

* :class:`InputError` (exit 2): something the user typed or supplied is wrong. The message names
  the file (when there is one), the key, the offending value and what is allowed.
* :class:`UnstableError` (exit 3): a numerical method failed. The message names the method or
  quantity, the step and the likely cause.
"""

from __future__ import annotations

from typing import Any


class GranfabError(Exception):
    """Base class of every error granfab raises on purpose."""


class InputError(GranfabError, ValueError):
    """Bad user input: a key, value or combination that is not allowed.

    Args:
        message: what is wrong, in one line.
        key: the offending key (dotted path for nested tables), if any.
        value: the offending value, if any.
        allowed: what would have been accepted, in words.
        source: the file or option the input came from.
    """

    def __init__(
        self,
        message: str,
        *,
        key: str | None = None,
        value: Any = None,
        allowed: str | None = None,
        source: str | None = None,
    ) -> None:
        self.key = key
        self.value = value
        self.allowed = allowed
        self.source = source
        parts = []
        if source:
            parts.append(f"{source}:")
        if key is not None:
            parts.append(f"{key} = {value!r}:")
        parts.append(message)
        if allowed:
            parts.append(f"(allowed: {allowed})")
        super().__init__(" ".join(parts))


class FileFormatError(InputError):
    """A file that is foreign, truncated, or written by a newer schema version."""


class UnstableError(GranfabError, ArithmeticError):
    """A numerical method failed loudly instead of producing NaN.

    Args:
        message: what failed and why.
        step: the step (DEM time step or driver increment) at which it failed.
        method: the integrator, law or engine part that failed.
        quantity: the quantity that went out of range, and ``value`` its value.
    """

    def __init__(
        self,
        message: str,
        *,
        step: int | None = None,
        method: str | None = None,
        quantity: str | None = None,
        value: float | None = None,
    ) -> None:
        self.step = step
        self.method = method
        self.quantity = quantity
        self.value = value
        parts = []
        if method:
            parts.append(f"{method}:")
        if step is not None:
            parts.append(f"step {step}:")
        if quantity is not None:
            parts.append(f"{quantity} = {value!r}:")
        parts.append(message)
        super().__init__(" ".join(parts))
