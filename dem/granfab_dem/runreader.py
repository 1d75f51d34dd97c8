"""Reading run files (schema ``granfab.run/1``): :func:`open_run` and :class:`RunFile`.

The layout, the crash-safety scheme and the writer are described in :mod:`granfab_dem.runfile`
(which re-exports everything here). A reader refuses, with a :class:`FileFormatError` naming
the file, a non-HDF5 file, a truncated or corrupt one, a foreign HDF5 file (no or another
``schema``), or one written by a newer schema version (``granfab.run/2`` ...).
"""

from __future__ import annotations

import hashlib
import json
from enum import StrEnum
from pathlib import Path
from typing import Any

import h5py
import numpy as np

from granfab_dem.errors import FileFormatError, InputError
from granfab_dem.h5files import open_h5_checked, plain

SCHEMA_FAMILY = "granfab.run"
SCHEMA_VERSION = 1
SCHEMA = f"{SCHEMA_FAMILY}/{SCHEMA_VERSION}"
CHECKPOINT_SUFFIX = ".ckpt"
SNAPSHOT_DIGITS = 6


class RunStatus(StrEnum):
    """How a run ended (root attribute ``status``)."""

    RUNNING = "running"  #: the working file or a checkpoint sidecar: not finished
    COMPLETE = "complete"
    UNSTABLE = "unstable"  #: a numerical failure stopped it; data valid up to the last output
    INTERRUPTED = "interrupted"  #: Ctrl-C / SIGTERM; resumable from the sidecar
    FAILED = "failed"  #: any other exception; resumable from the sidecar


def checkpoint_path(path: str | Path) -> Path:
    """The checkpoint sidecar of run file ``path``: ``RUN.h5.ckpt`` beside it."""
    path = Path(path)
    return path.with_name(path.name + CHECKPOINT_SUFFIX)


class RunFile:
    """A validated, open ``granfab.run/1`` file (use :func:`open_run`). Reads lazily."""

    def __init__(self, path: Path, f: h5py.File) -> None:
        self.path = path
        self._f = f
        self.attrs: dict[str, Any] = {k: plain(v) for k, v in f.attrs.items()}

    def _read(self, where: str) -> Any:
        try:
            return self._f[where][()]
        except KeyError:
            raise
        except (OSError, RuntimeError, ValueError) as exc:
            raise FileFormatError(
                f"cannot read {where}: corrupt or truncated file ({exc})", source=str(self.path)
            ) from exc

    @property
    def scene_text(self) -> str:
        return str(self.attrs["scene"])

    @property
    def seed(self) -> int:
        return int(self.attrs["seed"])

    @property
    def status(self) -> RunStatus:
        return RunStatus(self.attrs["status"])

    @property
    def message(self) -> str:
        return str(self.attrs.get("message", ""))

    @property
    def n_outputs(self) -> int:
        return int(self.attrs.get("n_outputs", 0))

    @property
    def series_names(self) -> list[str]:
        return sorted(self._f["series"].keys())

    @property
    def hist_names(self) -> list[str]:
        return sorted(self._f["hist"].keys())

    @property
    def snapshot_indices(self) -> list[int]:
        return sorted(int(k) for k in self._f["snapshots"].keys())

    @property
    def has_checkpoint(self) -> bool:
        return "checkpoint" in self._f

    def _lookup(self, group: str, name: str, what: str) -> np.ndarray:
        if name not in self._f[group]:
            raise InputError(
                f"no such {what} in the run file",
                key=what,
                value=name,
                allowed=", ".join(sorted(self._f[group].keys())) or "(none written)",
                source=str(self.path),
            )
        return np.asarray(self._read(f"{group}/{name}"))

    def series(self, name: str) -> np.ndarray:
        """The (K, ...) series ``name``."""
        return self._lookup("series", name, "series")

    def hist(self, name: str) -> np.ndarray:
        """The (K, B) histogram ``name``, or bin edges (``theta_edges`` ...)."""
        return self._lookup("hist", name, "histogram")

    def units(self, name: str) -> str | None:
        """The units attribute of series or histogram ``name`` (None where not recorded)."""
        for group in ("series", "hist"):
            if name in self._f[group]:
                return plain(self._f[group][name].attrs.get("units"))
        return None

    def snapshot(self, k: int) -> dict[str, np.ndarray]:
        """Snapshot of output point ``k``: dict of arrays (positions, radii, cell, ...)."""
        name = f"{int(k):0{SNAPSHOT_DIGITS}d}"
        if name not in self._f["snapshots"]:
            raise InputError(
                "no snapshot at this output index",
                key="snapshot",
                value=int(k),
                allowed=", ".join(map(str, self.snapshot_indices)) or "(none written)",
                source=str(self.path),
            )
        return {key: np.asarray(self._read(f"snapshots/{name}/{key}"))
                for key in self._f["snapshots"][name].keys()}  # fmt: skip

    def checkpoint(self) -> tuple[dict[str, np.ndarray], dict[str, Any]]:
        """``(arrays, attrs)`` of the stored checkpoint (attrs decoded from JSON)."""
        if not self.has_checkpoint:
            raise InputError("the run file holds no checkpoint", source=str(self.path))
        g = self._f["checkpoint"]
        arrays = {key: np.asarray(self._read(f"checkpoint/{key}")) for key in g.keys()}
        try:
            attrs = json.loads(plain(g.attrs["state"]))
        except (KeyError, ValueError) as exc:
            raise FileFormatError(
                f"checkpoint state unreadable ({exc})", source=str(self.path)
            ) from exc
        return arrays, attrs

    def close(self) -> None:
        self._f.close()

    def __enter__(self) -> RunFile:
        return self

    def __exit__(self, *exc: Any) -> None:
        self.close()


def open_run(path: str | Path, *, require_complete: bool = False) -> RunFile:
    """Open and validate a run file (or a checkpoint sidecar) for reading.

    Args:
        path: the run file.
        require_complete: refuse a file whose status is not "complete" (InputError).

    Raises:
        InputError, FileFormatError: see :func:`open_h5_checked`; FileFormatError also for a
            file missing the required attributes or groups.
    """
    path = Path(path)
    f = open_h5_checked(path, SCHEMA_FAMILY, SCHEMA_VERSION)
    try:
        for key in ("scene", "seed", "status"):
            if key not in f.attrs:
                raise FileFormatError(f"missing root attribute {key!r}", source=str(path))
        for group in ("series", "hist", "snapshots"):
            if not isinstance(f.get(group), h5py.Group):
                raise FileFormatError(f"missing group /{group}", source=str(path))
        run = RunFile(path, f)
        try:
            status = run.status
        except ValueError as exc:
            raise FileFormatError(
                f"unknown status {run.attrs['status']!r}", source=str(path)
            ) from exc
        if require_complete and status is not RunStatus.COMPLETE:
            raise InputError(
                f"the run did not complete (status {status.value}: {run.message})",
                source=str(path),
                allowed="a run file with status 'complete'",
            )
    except BaseException:
        f.close()
        raise
    return run


def run_digest(path: str | Path, ignore_attrs: tuple[str, ...] = ("created",)) -> str:
    """SHA-256 over every dataset (dtype, shape, bytes) and attribute except ``ignore_attrs``.

    Two run files with the same digest hold the same data bit for bit.
    """
    h = hashlib.sha256()

    def feed_attrs(obj: h5py.HLObject) -> None:
        for key in sorted(obj.attrs.keys()):
            if key in ignore_attrs:
                continue
            v = obj.attrs[key]
            h.update(key.encode())
            h.update(repr(plain(v) if not isinstance(v, np.ndarray) else v.tolist()).encode())

    def visit(g: h5py.Group) -> None:
        feed_attrs(g)
        for name in sorted(g.keys()):
            item = g[name]
            h.update(item.name.encode())
            if isinstance(item, h5py.Group):
                visit(item)
            else:
                data = np.ascontiguousarray(item[()])
                h.update(f"{data.dtype.str}{data.shape}".encode())
                h.update(data.tobytes())
                feed_attrs(item)

    with open_run(path) as run:
        visit(run._f)
    return h.hexdigest()
