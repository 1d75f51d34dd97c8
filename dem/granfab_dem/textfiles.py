"""Reading and writing the text files a user writes (scenes, load paths, model cards).

Every reader in granfab turns the same three failures into an :class:`InputError` naming the
file: the file cannot be read, it is not UTF-8, it is not valid TOML. Every writer of TOML
(variant scenes, model cards) goes through :func:`dumps_toml`, one escaping rule for all. Kept
on the engine floor so that the engine and the core share them.
"""

from __future__ import annotations

import math
import tomllib
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

from granfab_dem.errors import InputError


def read_text_file(path: str | Path, what: str) -> str:
    """The UTF-8 text of ``path``; ``what`` names the kind of file in the message."""
    path = Path(path)
    try:
        return path.read_text(encoding="utf-8")
    except OSError as exc:
        raise InputError(f"cannot read the {what}: {exc.strerror}", source=str(path)) from None
    except UnicodeDecodeError as exc:
        raise InputError(f"not a UTF-8 text file ({exc.reason})", source=str(path)) from None


def parse_toml(text: str, source: str) -> dict[str, Any]:
    """The parsed TOML, or an InputError naming ``source`` and the parser's complaint."""
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise InputError(f"not valid TOML: {exc}", source=source) from None


_BARE_KEY = frozenset("ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789_-")


def _toml_char(ch: str) -> str:
    """One character of a TOML basic string: quote, backslash and control characters escaped
    (any other character, non-ASCII included, is written as it is: the files are UTF-8)."""
    if ch in ('"', "\\"):
        return "\\" + ch
    if ord(ch) < 0x20 or ord(ch) == 0x7F:
        return f"\\u{ord(ch):04x}"
    return ch


def toml_string(s: str) -> str:
    """``s`` as a TOML basic string."""
    return '"' + "".join(_toml_char(ch) for ch in s) + '"'


def toml_key(key: str) -> str:
    """``key`` bare when TOML allows it (letters, digits, ``_``, ``-``), else quoted."""
    return key if key and set(key) <= _BARE_KEY else toml_string(key)


def toml_value(v: Any, what: str = "a TOML file", finite: bool = True) -> str:
    """A value (bool, integer, float, string, list or mapping, numpy scalars and arrays too) as
    TOML text; a mapping becomes an inline table. ``finite`` refuses inf and NaN (InputError
    naming ``what``); without it they are written as TOML's ``inf`` / ``nan``."""
    if isinstance(v, bool | np.bool_):
        return "true" if v else "false"
    if isinstance(v, int | np.integer):
        return str(int(v))
    if isinstance(v, float | np.floating):
        x = float(v)
        if math.isfinite(x):
            return repr(x)
        if finite:
            raise InputError(f"cannot write a non-finite number to {what}", value=v,
                             allowed="finite numbers")
        return "nan" if math.isnan(x) else ("inf" if x > 0 else "-inf")
    if isinstance(v, str):
        return toml_string(v)
    if isinstance(v, list | tuple | np.ndarray):
        return "[" + ", ".join(toml_value(x, what, finite) for x in v) + "]"
    if isinstance(v, Mapping):
        return "{" + ", ".join(f"{toml_key(str(k))} = {toml_value(x, what, finite)}"
                               for k, x in v.items()) + "}"
    raise InputError(f"cannot write this value to {what}", value=v,
                     allowed="numbers, strings, booleans, lists and tables of them")


def dumps_toml(data: Mapping[str, Any], what: str = "a TOML file", finite: bool = True) -> str:
    """TOML text of ``data`` (round-trips through :func:`parse_toml`): its plain keys first,
    then each mapping as a ``[table]`` (deeper mappings inline), in the order given."""
    lines = [f"{toml_key(k)} = {toml_value(v, what, finite)}" for k, v in data.items()
             if not isinstance(v, Mapping)]
    for name, body in data.items():
        if isinstance(body, Mapping):
            lines.append("")
            lines.append(f"[{toml_key(name)}]")
            lines.extend(f"{toml_key(k)} = {toml_value(v, what, finite)}" for k, v in body.items())
    return "\n".join(lines) + "\n"
