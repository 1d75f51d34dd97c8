"""Helpers for the fuzz tests: a small TOML writer and the 'must raise InputError' check.

The writer covers what the granfab input files use: strings, booleans, integers (of any size:
TOML parsers accept more than 64 bits), floats including nan/inf, lists, inline tables, tables
and arrays of tables. Strings are escaped so that any Python text becomes valid TOML.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any

from granfab_dem.errors import InputError


def toml_string(s: str) -> str:
    out = []
    for ch in s:
        code = ord(ch)
        if ch == "\\":
            out.append("\\\\")
        elif ch == '"':
            out.append('\\"')
        elif code < 0x20 or code == 0x7F or 0xD800 <= code <= 0xDFFF:
            out.append(f"\\u{code:04x}" if code < 0xD800 else "\\ufffd")
        else:
            out.append(ch)
    return '"' + "".join(out) + '"'


def toml_key(k: str) -> str:
    bare = k and all(c.isascii() and (c.isalnum() or c in "_-") for c in k)
    return k if bare else toml_string(k)


def toml_value(v: Any) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        if math.isnan(v):
            return "nan"
        if math.isinf(v):
            return "inf" if v > 0 else "-inf"
        text = repr(v)
        return text if any(c in text for c in ".en") else text + ".0"
    if isinstance(v, str):
        return toml_string(v)
    if isinstance(v, (list, tuple)):
        return "[" + ", ".join(toml_value(x) for x in v) + "]"
    if isinstance(v, dict):
        return "{" + ", ".join(f"{toml_key(k)} = {toml_value(x)}" for k, x in v.items()) + "}"
    raise TypeError(type(v))


def to_toml(data: dict[str, Any]) -> str:
    """TOML text of a nested dict: scalars first, then [tables] and [[arrays of tables]]."""
    lines = []
    tables = {}
    arrays = {}
    for k, v in data.items():
        if isinstance(v, dict):
            tables[k] = v
        elif isinstance(v, list) and v and all(isinstance(x, dict) for x in v):
            arrays[k] = v
        else:
            lines.append(f"{toml_key(k)} = {toml_value(v)}")
    for k, v in tables.items():
        lines.append(f"[{toml_key(k)}]")
        lines.extend(f"{toml_key(kk)} = {toml_value(vv)}" for kk, vv in v.items())
    for k, rows in arrays.items():
        for row in rows:
            lines.append(f"[[{toml_key(k)}]]")
            lines.extend(f"{toml_key(kk)} = {toml_value(vv)}" for kk, vv in row.items())
    return "\n".join(lines) + "\n"


def raises_input_error(fn: Callable[[], Any]) -> InputError:
    """Call fn; it must raise InputError (any other exception or none fails the test)."""
    try:
        result = fn()
    except InputError as exc:
        assert str(exc), "an InputError needs a message"
        return exc
    raise AssertionError(f"accepted invalid input, returned {result!r:.300}")


def loads_or_input_error(parse: Callable[[str], Any], text: str) -> None:
    """parse(text) either returns or raises InputError; any other exception fails the test."""
    try:
        parse(text)
    except InputError:
        pass


def refuses_non_utf8_file(load: Callable[[Any], Any], path, raw: bytes) -> InputError:
    """A file starting with an invalid UTF-8 byte is refused with an InputError naming it."""
    path.write_bytes(b"\xff" + raw)
    exc = raises_input_error(lambda: load(path))
    assert str(path) in str(exc), str(exc)
    return exc
