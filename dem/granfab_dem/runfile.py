"""The run file (schema ``granfab.run/1``, HDF5): writer, reader and checkpoint sidecar.

Layout (docs/dem.md §4)::

    /                 attrs: schema="granfab.run/1", granfab_version, created (ISO 8601, UTC),
                             scene (TOML text), seed, numpy_version, numba_version,
                             h5py_version, hdf5_version, status, message, n_outputs, + user attrs
    /series/<name>    (K, ...) one row per output point, chunked and extendable; attr units
    /hist/<x>_edges   bin edges (theta_edges [rad], force_edges [f/<f>], gap_edges [g/d])
    /hist/<name>      (K, B) one histogram row per output point
    /snapshots/NNNNNN positions (N,2), radii (N,), velocities (N,2), spins (N,), cell (2,2),
                      contacts (M,2), contact_forces (M,2: f_n, f_t), + extra arrays
    /checkpoint/      the last checkpoint: arrays + attr ``state`` (JSON of the scalar state)

Writer::

    from granfab_dem.runfile import RunWriter, open_run
    with RunWriter(path, scene_text=text, seed=7, attrs={"n_particles": 400}) as w:
        w.set_hist_edges(theta_edges=te, force_edges=fe, gap_edges=ge)
        w.append({"time": t, "step": k, "stress": s3}, hist={"contacts_dir": h})   # each output
        w.write_snapshot(k_out, positions=x, radii=r, velocities=v, spins=w, cell=h,
                         contacts=c, contact_forces=f)
        w.write_checkpoint(arrays, attrs)       # every M steps / T seconds (see below)
    # leaving the block: close("complete"); UnstableError -> "unstable"; KeyboardInterrupt or
    # SystemExit -> "interrupted"; any other exception -> "failed". The exception propagates.

    r = open_run(path)       # RunFile: attrs, scene_text, seed, status, series_names,
    r.series("stress")       # series(name), hist(name), snapshot_indices, snapshot(k),
    arrays, attrs = r.checkpoint()                      # checkpoint(), close(); a context manager

Crash safety. The writer works on a temporary file beside the final one (``.RUN.h5.*.tmp``); the
final name appears only in :meth:`RunWriter.close`, which writes a fresh *canonical* copy
(datasets and attributes in sorted order, no HDF5 timestamps) and renames it into place
(:mod:`granfab_dem.atomic`). An HDF5 file that is being appended to can be left corrupt by
``kill -9``, so resume never trusts the working file: :meth:`RunWriter.write_checkpoint` closes
the working file (flushing it), copies it to a temporary name, adds ``/checkpoint`` to the copy
and renames the copy onto the sidecar ``RUN.h5.ckpt`` -- a complete run file up to the
checkpoint, replaced atomically. :meth:`RunWriter.resume` rebuilds the working file from the
sidecar and continues; the sidecar is removed when the run ends "complete" or "unstable", kept
when it ends "interrupted" or "failed" so that ``--resume`` can continue it. Cost: one copy of
the run file per checkpoint (small: series and a few snapshots).

Reproducibility. Same data written in the same order gives a byte-identical file except for the
value of the ``created`` attribute (a fixed-length string): the canonical copy is produced by the
same sequence of HDF5 calls whatever happened before (an uninterrupted run, or a run resumed from
a checkpoint), with ``track_times=False`` and ``libver=("earliest", "v110")``.
:func:`run_digest` hashes everything but ``created`` for comparisons.

Checkpoint state: ``arrays`` is a mapping name -> ndarray (stored as datasets, bitwise), ``attrs``
a JSON-serialisable mapping (ints of any size, e.g. a PCG64 state, floats exactly; tuples come
back as lists) stored as one JSON attribute.
"""

from __future__ import annotations

import contextlib
import datetime as _dt
import json
import shutil
import warnings
from collections.abc import Mapping
from importlib import metadata
from pathlib import Path
from typing import Any

import h5py
import numpy as np

from granfab_dem.atomic import atomic_path, remove_stale_temporaries, temporary_name
from granfab_dem.errors import FileFormatError, InputError, UnstableError
from granfab_dem.h5files import LIBVER, copy_attrs, copy_tree, create_dataset, plain
from granfab_dem.runreader import (
    CHECKPOINT_SUFFIX,
    SCHEMA,
    SCHEMA_FAMILY,
    SCHEMA_VERSION,
    SNAPSHOT_DIGITS,
    RunFile,
    RunStatus,
    checkpoint_path,
    open_run,
    run_digest,
)
from granfab_dem.sourcedigest import engine_digest
from granfab_dem.units import UNITS

__all__ = [
    "CHECKPOINT_SUFFIX",
    "SCHEMA",
    "SCHEMA_FAMILY",
    "SCHEMA_VERSION",
    "SNAPSHOT_DIGITS",
    "UNITS",
    "RunFile",
    "RunStatus",
    "RunWriter",
    "checkpoint_path",
    "open_run",
    "run_digest",
]

#: output rows buffered in memory before they are written (a kill loses at most these, and
#: resume never needs them: it starts from the last checkpoint, which flushes)
FLUSH_ROWS = 64

RESERVED_ATTRS = frozenset(
    {
        "schema", "granfab_version", "created", "scene", "seed", "numpy_version",
        "numba_version", "h5py_version", "hdf5_version", "status", "message", "n_outputs",
        "engine_digest",
    }
)  # fmt: skip


def _now() -> str:
    """The ``created`` value: UTC, ISO 8601, to the second (always 25 characters)."""
    return _dt.datetime.now(_dt.UTC).isoformat(timespec="seconds")


def _versions() -> dict[str, str]:
    import granfab_dem

    def dist(name: str) -> str:
        try:
            return metadata.version(name)
        except metadata.PackageNotFoundError:
            return "unknown"

    return {
        "granfab_version": granfab_dem.__version__,
        "engine_digest": engine_digest(),
        "numpy_version": np.__version__,
        "numba_version": dist("numba"),
        "h5py_version": h5py.__version__,
        "hdf5_version": h5py.version.hdf5_version,
    }


def _as_row(name: str, value: Any) -> np.ndarray:
    arr = np.asarray(value)
    if arr.dtype.kind == "b":
        return arr.astype(np.bool_)
    if arr.dtype.kind in "iu":
        return arr.astype(np.int64)
    if arr.dtype.kind == "f":
        return arr.astype(np.float64)
    raise ValueError(f"run file: {name!r} has dtype {arr.dtype}; allowed: bool, integer, float")


def _json_default(obj: Any) -> Any:
    if isinstance(obj, np.integer):
        return int(obj)
    if isinstance(obj, np.floating):
        return float(obj)
    if isinstance(obj, np.bool_):
        return bool(obj)
    if isinstance(obj, np.ndarray) and obj.size <= 64:
        return obj.tolist()
    raise TypeError(f"checkpoint attrs: {type(obj).__name__} is not JSON-serialisable")


def _attr_value(name: str, value: Any) -> Any:
    if isinstance(value, (str, bool, int, float, np.integer, np.floating, np.bool_)):
        return value
    if isinstance(value, np.ndarray) and value.dtype.kind in "biuf":
        return value
    raise ValueError(
        f"run file attribute {name!r}: {type(value).__name__} not allowed; "
        "allowed: str, bool, int, float, numeric ndarray"
    )


class RunWriter:
    """Writes one run file, crash-safely (see the module docstring).

    Args:
        path: the final run-file path (``RUN.h5``); its folder must exist.
        scene_text: the scene TOML text, stored verbatim in the ``scene`` attribute.
        seed: the seed of the run's ``PCG64`` generator.
        attrs: extra root attributes (str, bool, int, float or numeric arrays), not reserved names.
    """

    def __init__(
        self,
        path: str | Path,
        *,
        scene_text: str,
        seed: int,
        attrs: Mapping[str, Any] | None = None,
    ) -> None:
        self.path = Path(path)
        self._init_state()
        remove_stale_temporaries(self.path)
        # a fresh run makes any old checkpoint of this path meaningless
        with contextlib.suppress(FileNotFoundError):
            checkpoint_path(self.path).unlink()
        self._work = temporary_name(self.path)
        self._f = h5py.File(self._work, "w", libver=LIBVER)
        fa = self._f.attrs
        fa["schema"] = SCHEMA
        for key, value in _versions().items():
            fa[key] = value
        fa["created"] = _now()
        fa["scene"] = str(scene_text)
        fa["seed"] = int(seed)
        fa["status"] = RunStatus.RUNNING.value
        fa["message"] = ""
        fa["n_outputs"] = 0
        for key, value in (attrs or {}).items():
            if key in RESERVED_ATTRS:
                raise ValueError(f"run file attribute {key!r} is reserved")
            fa[key] = _attr_value(key, value)
        self._f.create_group("series")
        self._f.create_group("hist")
        self._f.create_group("snapshots")

    def _init_state(self) -> None:
        self._series_spec: dict[str, tuple[tuple[int, ...], np.dtype]] | None = None
        self._hist_spec: dict[str, tuple[tuple[int, ...], np.dtype]] | None = None
        self._n = 0
        self._last_checkpoint: tuple[dict[str, np.ndarray], dict[str, Any]] | None = None
        self.resumed_checkpoint: tuple[dict[str, np.ndarray], dict[str, Any]] | None = None
        self._closed = False
        self._units: dict[str, str] = {}
        self._pending: list[tuple[dict, dict]] = []  # output rows not yet in the working file

    # -- resume ------------------------------------------------------------------------------

    @classmethod
    def resume(
        cls,
        path: str | Path,
        *,
        scene_text: str | None = None,
        seed: int | None = None,
    ) -> RunWriter:
        """Continue a run from its checkpoint sidecar ``RUN.h5.ckpt``.

        The working file is rebuilt from the sidecar (the one left by the interrupted process
        may be corrupt and is deleted). ``writer.resumed_checkpoint`` holds ``(arrays, attrs)``
        of the checkpoint to restart the engine from; ``writer.n_outputs`` the output points
        already written.

        Raises:
            InputError: there is no sidecar, or ``scene_text``/``seed`` differ from the run's.
            FileFormatError: the sidecar is not a readable ``granfab.run/1`` checkpoint.
        """
        path = Path(path)
        side = checkpoint_path(path)
        if not side.is_file():
            raise InputError(
                "nothing to resume: no checkpoint sidecar",
                key="--resume",
                value=str(side),
                allowed="a run interrupted after its first checkpoint; else run without --resume",
            )
        with open_run(side) as ck:
            if not ck.has_checkpoint:
                raise FileFormatError("the checkpoint sidecar has no /checkpoint", source=str(side))
            if scene_text is not None and ck.scene_text != scene_text:
                raise InputError(
                    "the scene differs from the one of the interrupted run",
                    key="scene",
                    value="(changed)",
                    allowed="the same scene text as the checkpoint, or run without --resume",
                    source=str(side),
                )
            if seed is not None and ck.seed != int(seed):
                raise InputError(
                    "the seed differs from the one of the interrupted run",
                    key="seed",
                    value=int(seed),
                    allowed=f"{ck.seed}",
                    source=str(side),
                )
            resumed = ck.checkpoint()
            before = ck.attrs.get("engine_digest")
        if before is not None and before != engine_digest():
            warnings.warn(
                f"{side}: the engine's code changed since this checkpoint (engine_digest "
                f"{before} -> {engine_digest()}); the resumed run will not reproduce an "
                "uninterrupted one bit for bit",
                RuntimeWarning,
                stacklevel=2,
            )
        self = cls.__new__(cls)
        self.path = path
        self._init_state()
        remove_stale_temporaries(path)
        self._work = temporary_name(path)
        shutil.copyfile(side, self._work)
        self._f = h5py.File(self._work, "r+", libver=LIBVER)
        del self._f["checkpoint"]
        self._f.attrs["status"] = RunStatus.RUNNING.value
        self._n = int(self._f.attrs["n_outputs"])
        self._series_spec = self._spec_of(self._f["series"])
        self._hist_spec = self._spec_of(self._f["hist"], skip_edges=True)
        self.resumed_checkpoint = resumed
        self._last_checkpoint = resumed
        return self

    def _spec_of(self, group: h5py.Group, skip_edges: bool = False):
        spec = {
            name: (ds.shape[1:], ds.dtype)
            for name, ds in group.items()
            if not (skip_edges and name.endswith("_edges"))
        }
        for name, ds in group.items():
            if name in spec and ds.shape[0] != self._n:
                raise FileFormatError(
                    f"{group.name}/{name} has {ds.shape[0]} rows, expected {self._n}",
                    source=str(self.path),
                )
        return spec or None

    # -- writing -----------------------------------------------------------------------------

    @property
    def attrs(self) -> dict[str, Any]:
        """The root attributes so far (plain Python values; after a resume, the original run's)."""
        self._check_open()
        return {k: plain(v) for k, v in self._f.attrs.items()}

    @property
    def n_outputs(self) -> int:
        """Output points written so far (the index the next :meth:`append` gets)."""
        return self._n

    def _check_open(self) -> None:
        if self._closed:
            raise ValueError(f"run file {self.path} is closed")

    def set_units(self, **units: str) -> None:
        """Give (or override) the ``units`` attribute of datasets not in :data:`UNITS`."""
        self._check_open()
        self._units.update(units)
        for group in ("series", "hist"):
            for name, unit in units.items():
                if name in self._f[group]:
                    self._f[group][name].attrs["units"] = unit

    def _unit(self, name: str) -> str | None:
        return self._units.get(name, UNITS.get(name))

    def set_hist_edges(self, **edges: np.ndarray) -> None:
        """Store histogram bin edges (``theta_edges=``, ``force_edges=``, ``gap_edges=`` ...).

        Names must end in ``_edges``; edges must be 1-D, finite and increasing. Setting the same
        edges again (after a resume) is allowed; different edges are an error.
        """
        self._check_open()
        hist = self._f["hist"]
        for name, value in edges.items():
            if not name.endswith("_edges"):
                raise ValueError(f"histogram edges {name!r}: the name must end in '_edges'")
            arr = np.asarray(value, dtype=np.float64)
            if arr.ndim != 1 or arr.size < 2 or not np.all(np.diff(arr) > 0):
                raise ValueError(f"histogram edges {name!r} must be 1-D and increasing")
            if name in hist:
                if not np.array_equal(hist[name][()], arr):
                    raise ValueError(f"histogram edges {name!r} differ from the stored ones")
                continue
            ds = create_dataset(hist, name, arr, extendable=False)
            if self._unit(name):
                ds.attrs["units"] = self._unit(name)

    def _rows(self, kind: str, values: Mapping[str, Any], spec):
        rows = {name: _as_row(name, v) for name, v in values.items()}
        if spec is None:
            return rows, {n: (r.shape, r.dtype) for n, r in rows.items()}
        if set(rows) != set(spec):
            missing = sorted(set(spec) - set(rows))
            extra = sorted(set(rows) - set(spec))
            raise ValueError(
                f"run file {kind}: output {self._n} must give the same names as output 0 "
                f"(missing {missing}, unexpected {extra})"
            )
        for name, row in rows.items():
            shape, dtype = spec[name]
            if row.shape != shape:
                raise ValueError(
                    f"run file {kind} {name!r}: shape {row.shape} at output {self._n}, "
                    f"expected {shape} as at output 0"
                )
            if row.dtype != dtype:
                if dtype.kind == "f" and row.dtype.kind in "iub":
                    rows[name] = row.astype(dtype)
                else:
                    raise ValueError(
                        f"run file {kind} {name!r}: dtype {row.dtype} at output {self._n}, "
                        f"expected {dtype}"
                    )
        return rows, spec

    def append(
        self, series: Mapping[str, Any], hist: Mapping[str, np.ndarray] | None = None
    ) -> int:
        """Append one output point; return its index.

        ``series`` maps names to scalars or fixed-shape arrays (float, int or bool); ``hist``
        maps histogram names to 1-D arrays. The first call fixes names, shapes and dtypes;
        every later call must give the same (ValueError otherwise; an int may fill a float).
        """
        self._check_open()
        if not series:
            raise ValueError("run file: an output point needs at least one series value")
        if (hist is None) != (self._hist_spec is None) and self._n > 0:
            raise ValueError("run file: give hist at every output point or at none")
        srows, sspec = self._rows("series", series, self._series_spec)
        hrows, hspec = self._rows("hist", hist, self._hist_spec) if hist else ({}, None)
        self._pending.append((srows, hrows))
        self._series_spec, self._hist_spec = sspec, hspec
        self._n += 1
        if len(self._pending) >= FLUSH_ROWS:
            self._flush()
        return self._n - 1

    def _flush(self) -> None:
        """Write the buffered output rows (one resize and write per dataset)."""
        if not self._pending:
            return
        n0 = self._n - len(self._pending)
        for slot, group in enumerate(("series", "hist")):
            g = self._f[group]
            for name in self._pending[0][slot]:
                block = np.stack([rows[slot][name] for rows in self._pending])
                if name not in g:
                    ds = create_dataset(g, name, block[:0], extendable=True)
                    if self._unit(name):
                        ds.attrs["units"] = self._unit(name)
                ds = g[name]
                ds.resize(self._n, axis=0)
                ds[n0 : self._n] = block
        self._f.attrs["n_outputs"] = self._n
        self._pending.clear()

    def write_snapshot(
        self,
        output_index: int,
        *,
        positions: np.ndarray,
        radii: np.ndarray,
        cell: np.ndarray,
        velocities: np.ndarray | None = None,
        spins: np.ndarray | None = None,
        contacts: np.ndarray | None = None,
        contact_forces: np.ndarray | None = None,
        extra: Mapping[str, np.ndarray] | None = None,
        attrs: Mapping[str, Any] | None = None,
    ) -> str:
        """Write ``/snapshots/NNNNNN`` (NNNNNN = ``output_index``, six digits); return its name.

        Shapes: positions (N,2) [m], radii (N,) [m], cell (2,2) [m], velocities (N,2) [m/s],
        spins (N,) [rad/s], contacts (M,2) particle indices, contact_forces (M,2) (f_n, f_t)
        [N/m]; ``extra`` holds any further arrays (e.g. contact images).
        """
        self._check_open()
        name = f"{int(output_index):0{SNAPSHOT_DIGITS}d}"
        snaps = self._f["snapshots"]
        if name in snaps:
            raise ValueError(f"run file: snapshot {name} already written")
        x = np.asarray(positions, dtype=np.float64)
        n = x.shape[0] if x.ndim == 2 else -1
        arrays: dict[str, tuple[Any, tuple[int | None, ...], type]] = {
            "positions": (x, (n, 2), np.float64),
            "radii": (radii, (n,), np.float64),
            "cell": (cell, (2, 2), np.float64),
            "velocities": (velocities, (n, 2), np.float64),
            "spins": (spins, (n,), np.float64),
            "contacts": (contacts, (None, 2), np.int64),
            "contact_forces": (contact_forces, (None, 2), np.float64),
        }
        checked: dict[str, np.ndarray] = {}
        for key, (value, shape, dtype) in arrays.items():
            if value is None:
                continue
            arr = np.asarray(value, dtype=dtype)
            ok = arr.ndim == len(shape) and all(
                s is None or s == d for s, d in zip(shape, arr.shape)
            )
            if not ok or n < 0:
                raise ValueError(f"snapshot {key}: shape {arr.shape}, expected {shape}")
            checked[key] = arr
        if ("contacts" in checked) and ("contact_forces" in checked):
            if checked["contacts"].shape[0] != checked["contact_forces"].shape[0]:
                raise ValueError("snapshot: contacts and contact_forces differ in length")
        for key, value in (extra or {}).items():
            if key in checked:
                raise ValueError(f"snapshot extra array {key!r} shadows a standard one")
            checked[key] = _as_row(key, value)
        g = snaps.create_group(name)
        g.attrs["output_index"] = int(output_index)
        for key, value in (attrs or {}).items():
            g.attrs[key] = _attr_value(key, value)
        for key in sorted(checked):
            ds = create_dataset(g, key, checked[key], extendable=False)
            if self._unit(key):
                ds.attrs["units"] = self._unit(key)
        return name

    def write_checkpoint(self, arrays: Mapping[str, np.ndarray], attrs: Mapping[str, Any]) -> Path:
        """Replace the sidecar ``RUN.h5.ckpt`` atomically with the run so far + this state.

        ``arrays`` (name -> ndarray) and ``attrs`` (JSON-serialisable) are what the engine needs
        for an exact restart; the last checkpoint written is also stored in the final file's
        ``/checkpoint``, so write one at the end of a run for a reproducible final file.
        Returns the sidecar path.
        """
        self._check_open()
        state_json = json.dumps(dict(attrs), sort_keys=True, default=_json_default)
        arrs = {str(k): np.array(v, copy=True) for k, v in arrays.items()}
        for key, value in arrs.items():
            if value.dtype.kind not in "biuf":
                raise ValueError(f"checkpoint array {key!r}: dtype {value.dtype} not numeric")
        self._flush()
        self._f.close()
        side = checkpoint_path(self.path)
        try:
            with atomic_path(side) as tmp:
                shutil.copyfile(self._work, tmp)
                with h5py.File(tmp, "r+", libver=LIBVER) as f:
                    _write_checkpoint_group(f, arrs, state_json)
        finally:
            self._f = h5py.File(self._work, "r+", libver=LIBVER)
        self._last_checkpoint = (arrs, json.loads(state_json))
        return side

    # -- closing -----------------------------------------------------------------------------

    def close(self, status: RunStatus | str = RunStatus.COMPLETE, message: str = "") -> Path:
        """Write the canonical final file, rename it onto ``path``; return ``path``.

        ``status`` is one of :class:`RunStatus` (not "running"). The sidecar is deleted for
        "complete" and "unstable", kept for "interrupted" and "failed" (resumable).
        """
        if self._closed:
            return self.path
        status = RunStatus(status)
        if status is RunStatus.RUNNING:
            raise ValueError("close: status 'running' is not a final status")
        self._flush()
        self._f.attrs["status"] = status.value
        self._f.attrs["message"] = str(message)
        self._f.attrs["n_outputs"] = self._n
        self._f.flush()
        src = self._f
        with atomic_path(self.path) as tmp:
            with h5py.File(tmp, "w", libver=LIBVER) as dst:
                copy_attrs(src.attrs, dst.attrs)
                for group in ("series", "hist", "snapshots"):
                    copy_tree(src[group], dst.create_group(group), extendable=True)
                if self._last_checkpoint is not None:
                    arrs, state = self._last_checkpoint
                    _write_checkpoint_group(
                        dst, arrs, json.dumps(state, sort_keys=True, default=_json_default)
                    )
        self._closed = True
        src.close()
        with contextlib.suppress(FileNotFoundError):
            self._work.unlink()
        if status in (RunStatus.COMPLETE, RunStatus.UNSTABLE):
            with contextlib.suppress(FileNotFoundError):
                checkpoint_path(self.path).unlink()
        return self.path

    def abandon(self) -> None:
        """Close and delete the working file without writing the final file."""
        if not self._closed:
            self._closed = True
            self._f.close()
            with contextlib.suppress(FileNotFoundError):
                self._work.unlink()

    def __enter__(self) -> RunWriter:
        return self

    def __exit__(self, exc_type, exc, tb) -> bool:
        if exc_type is None:
            self.close(RunStatus.COMPLETE)
            return False
        if issubclass(exc_type, UnstableError):
            status = RunStatus.UNSTABLE
        elif issubclass(exc_type, (KeyboardInterrupt, SystemExit)):
            status = RunStatus.INTERRUPTED
        else:
            status = RunStatus.FAILED
        try:
            self.close(status, f"{exc_type.__name__}: {exc}")
        except Exception:  # the original exception matters more; keep the sidecar
            self.abandon()
        return False


def _write_checkpoint_group(f: h5py.File, arrays: Mapping[str, np.ndarray], state: str) -> None:
    if "checkpoint" in f:
        del f["checkpoint"]
    g = f.create_group("checkpoint")
    g.attrs["state"] = state
    g.attrs["n_outputs"] = int(f.attrs["n_outputs"])
    for key in sorted(arrays):
        create_dataset(g, key, arrays[key], extendable=False)
