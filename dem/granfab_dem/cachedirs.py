"""Where granfab keeps what it compiles or prepares between runs, one rule for every kind.

``$GRANFAB_KERNEL_DIR/<name>`` when that variable is set, else ``$XDG_CACHE_HOME/granfab/<name>``
(``~/.cache`` without it); made on demand, and the temporary folder's ``granfab-<name>-<uid>``
when it cannot be written. The kinds: ``dem`` (per-law step modules), ``driver`` (per-law
driver modules, which sit in ``$GRANFAB_KERNEL_DIR`` itself) and ``prepared`` (kept
preparations).
"""

from __future__ import annotations

import os
import tempfile
from pathlib import Path


def writable(folder: Path) -> bool:
    """Make ``folder`` if missing; True when a file can be written in it (a private temporary
    probe, so two processes probing at once cannot fail each other)."""
    try:
        Path(folder).mkdir(parents=True, exist_ok=True)
        tempfile.TemporaryFile(dir=folder).close()
    except OSError:
        return False
    return True


def cache_folder(name: str, *, env_is_folder: bool = False) -> Path:
    """The folder of kind ``name``; ``env_is_folder``: ``$GRANFAB_KERNEL_DIR`` is the folder
    itself (the driver modules' layout) rather than its parent."""
    env = os.environ.get("GRANFAB_KERNEL_DIR")
    if env:
        base = Path(env) if env_is_folder else Path(env) / name
    else:
        cache = os.environ.get("XDG_CACHE_HOME") or str(Path.home() / ".cache")
        base = Path(cache) / "granfab" / name
    if not writable(base):
        base = Path(tempfile.gettempdir()) / f"granfab-{name}-{os.getuid()}"
        base.mkdir(parents=True, exist_ok=True)
    return base
