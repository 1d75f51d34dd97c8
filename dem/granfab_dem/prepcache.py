"""Prepared packings kept between runs: the engine's exact state at the end of a preparation.

Preparing a packing from a random placement dominates small runs (about 5 s of the demo's 7 s
of DEM). The state a preparation ends in depends only on the scene text, the seed and the
engine, so a later run of the same scene can start from a stored copy of it. What is stored is
the simulation's checkpoint (:meth:`granfab_dem.simulation.Simulation.state_dict`) and the
preparation's report, so the run continues bit for bit as if it had prepared the packing
itself; a packing file (``granfab dem prepare``) keeps only the physical state, which is why a
run from one is close to, but not bitwise equal to, a one-shot run (docs/dem.md).

An entry is keyed by the SHA-256 of the scene text, the seed, the engine's source digest and the
NumPy and numba versions, so any change to one of them prepares afresh. Entries are written to a
temporary file and renamed, so two runs filling the same entry at once cannot leave a torn one.
"""

from __future__ import annotations

import hashlib
import json
import os
import tempfile
from pathlib import Path

import numpy as np

from granfab_dem.cachedirs import cache_folder
from granfab_dem.sourcedigest import engine_digest


def default_folder() -> Path | None:
    """``$GRANFAB_KERNEL_DIR/prepared`` or ``$XDG_CACHE_HOME/granfab/prepared`` (``~/.cache``;
    :mod:`granfab_dem.cachedirs`); None (keep nothing) when ``GRANFAB_PREPARED_CACHE=0``."""
    if os.environ.get("GRANFAB_PREPARED_CACHE") == "0":
        return None
    return cache_folder("prepared")


def entry_key(scene) -> str:
    """The key of ``scene``'s prepared state: what the preparation's outcome depends on."""
    import numba

    h = hashlib.sha256()
    for part in (scene.text, str(scene.seed), engine_digest(), np.__version__,
                 numba.__version__):
        h.update(part.encode())
        h.update(b"\0")
    return h.hexdigest()[:24]


def entry_path(folder: Path, scene) -> Path:
    """Where ``folder`` keeps the prepared state of ``scene``."""
    return Path(folder) / f"{entry_key(scene)}.npz"


def has_entry(folder: Path | None, scene) -> bool:
    """True when ``folder`` keeps a prepared state of ``scene`` (it may still prove unreadable)."""
    return folder is not None and entry_path(folder, scene).is_file()


def _plain(value):
    """A JSON-able copy of a checkpoint attribute (NumPy scalars become Python numbers)."""
    return value.item() if isinstance(value, np.generic) else value


def store(folder: Path, scene, sim, info: dict) -> Path:
    """Keep ``sim`` (just prepared from ``scene``) and its preparation ``info``; returns the
    entry's path. A folder that cannot be written is not an error: nothing is kept."""
    arrays, attrs = sim.state_dict()
    meta = {"attrs": {k: _plain(v) for k, v in attrs.items()},
            "info": {k: _plain(v) for k, v in info.items()}}
    path = entry_path(folder, scene)
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(dir=path.parent, suffix=".npz.part")
        with os.fdopen(fd, "wb") as f:
            np.savez(f, __meta__=np.array(json.dumps(meta)), **arrays)
        os.replace(tmp, path)
    except OSError:
        return path
    return path


def load(folder: Path, scene):
    """(simulation, preparation info) from the entry of ``scene``, or None when there is none
    (or it cannot be read: it is then prepared again and the entry rewritten)."""
    from granfab_dem.simulation import Simulation

    path = entry_path(folder, scene)
    if not path.is_file():
        return None
    try:
        with np.load(path, allow_pickle=False) as z:
            meta = json.loads(str(z["__meta__"]))
            arrays = {k: z[k] for k in z.files if k != "__meta__"}
    except (OSError, ValueError, KeyError):
        return None
    return Simulation.from_checkpoint(scene, arrays, meta["attrs"]), meta["info"]
