"""A digest of the engine's own source, for run files and for per-law step modules."""

from __future__ import annotations

import hashlib
from pathlib import Path


def engine_digest() -> str:
    """SHA-256 (16 hex digits) of the engine's source files (``granfab_dem/*.py``).

    Stored in every run file: two runs can only be bitwise identical if it is equal, and a
    resume with a different engine warns (the continuation would not reproduce the run). It also
    names the per-law step modules (:mod:`granfab_dem.lawstep`), so an engine edit gives a fresh
    numba cache.
    """
    h = hashlib.sha256()
    for path in sorted(Path(__file__).resolve().parent.glob("*.py")):
        h.update(path.name.encode())
        h.update(path.read_bytes())
    return h.hexdigest()[:16]
