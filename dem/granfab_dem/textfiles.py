"""Reading the text files a user writes (scenes, load paths, model cards) with one set of errors.

Every reader in granfab turns the same three failures into an :class:`InputError` naming the
file: the file cannot be read, it is not UTF-8, it is not valid TOML. Kept on the engine floor
so that the engine's readers and the core's share it.
"""

from __future__ import annotations

import tomllib
from pathlib import Path
from typing import Any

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
