"""Drive files (``granfab.drive/1``, HDF5; docs/driver.md) and access to run files.

Layout::

    /            attrs: schema = "granfab.drive/1", granfab_version, created (ISO 8601),
                        law, integrator, model_card (TOML text), path (TOML/CSV text or a
                        description), status, message, n_points, versions of numpy/numba/h5py,
                        counters as JSON, state_names, parameter_names, imposed (the
                        quantities the path gave rather than the law predicted, comma
                        separated: "stress,p,q,eta" when every stress was imposed, else "")
    /series/     strain (K,3), stress (K,3), p, q, eta, Z, a_c, theta_c, ... (the law's outputs
                 and state variables, run-file names), n_steps, n_rhs, err_est, segment;
                 a drive over P points stores (P, K, ...) arrays
    /state/      y (.., K, n_state) the full state vectors; params (n_params) or (P, n_params)

Written atomically through :mod:`granfab_dem.atomic` (the file appears under its name only when
complete) with canonical datasets (:func:`granfab_dem.h5files.create_dataset`). The reader checks
the schema and refuses foreign, truncated or newer files with a FileFormatError naming the file.
Run files are read only through :func:`granfab_dem.runfile.open_run`.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

import h5py
import numpy as np
from granfab_dem.atomic import atomic_h5
from granfab_dem.h5files import create_dataset, open_h5_checked
from granfab_dem.runfile import open_run

from granfab import __version__
from granfab.errors import FileFormatError

SCHEMA_FAMILY = "granfab.drive"
SCHEMA_VERSION = 1
SCHEMA = f"{SCHEMA_FAMILY}/{SCHEMA_VERSION}"
REQUIRED_SERIES = ("strain", "stress", "p", "q", "n_steps", "n_rhs", "err_est")

__all__ = ["SCHEMA", "DriveFile", "imposed_quantities", "open_run", "read_drive", "write_drive"]


def _versions() -> dict[str, str]:
    import numba

    return {"numpy_version": np.__version__, "numba_version": numba.__version__,
            "h5py_version": h5py.__version__}


def _jsonable(v: Any) -> Any:
    if isinstance(v, np.ndarray):
        return v.tolist()
    if isinstance(v, np.integer | np.floating):
        return v.item()
    return v


#: the quantities a path imposes when it gives the whole stress (a measured-stress drive)
STRESS_QUANTITIES = ("stress", "p", "q", "eta")


def imposed_quantities(path) -> tuple[str, ...]:
    """The series a load path gives rather than leaves to the law: the stress and what derives
    from it (p, q, eta) when every segment imposes the whole stress (a measured path followed in
    strain and stress, or three stress controls); else none."""
    from granfab_dem.loadpath import ControlKind

    segments = getattr(path, "segments", ())
    whole = segments and all(
        seg.given_stress is not None or all(c.kind is ControlKind.STRESS for c in seg.controls)
        for seg in segments)
    return STRESS_QUANTITIES if whole else ()


def write_drive(file: str | Path, result, card_text: str = "", path_text: str = "",
                attrs: dict[str, Any] | None = None) -> Path:
    """Write a :class:`~granfab.driver.result.DriveResult` as a drive file; returns its path."""
    file = Path(file)
    series = result.series()
    series["segment"] = result.segment
    P = result.y.shape[0] if result.y.ndim == 3 else 0
    root = {
        "schema": SCHEMA,
        "granfab_version": __version__,
        "created": datetime.now(UTC).isoformat(timespec="seconds"),
        "law": result.law.name,
        "integrator": result.integrator.name,
        "model_card": card_text,
        "path": path_text or (result.path.text if result.path.text else result.path.name),
        "path_name": result.path.name,
        "status": (int(result.status) if P == 0
                   else int(np.max(np.asarray(result.status)))),
        "message": result.message,
        "n_points": P,
        "imposed": ",".join(imposed_quantities(result.path)),
        "counters": json.dumps({k: _jsonable(v) for k, v in result.counters.items()}),
        "state_names": json.dumps(list(result.law.state_names)),
        "parameter_names": json.dumps(list(result.law.parameter_names)),
        **_versions(),
    }
    root.update(attrs or {})
    with atomic_h5(file) as f:
        for k in sorted(root):
            f.attrs[k] = root[k]
        g = f.create_group("series")
        for name in sorted(series):
            create_dataset(g, name, np.asarray(series[name]), extendable=False)
        s = f.create_group("state")
        create_dataset(s, "y", result.y, extendable=False)
        create_dataset(s, "params", np.asarray(result.params, float), extendable=False)
        if P:
            create_dataset(s, "status", np.asarray(result.status, np.int64), extendable=False)
            create_dataset(s, "n_rows", np.asarray(result.extra.get("n_rows",
                           np.full(P, result.y.shape[1])), np.int64), extendable=False)
    return file


@dataclass(frozen=True)
class DriveFile:
    """A drive file read back: root attributes, named series and the state arrays."""

    attrs: dict[str, Any]
    series: dict[str, np.ndarray]
    y: np.ndarray
    params: np.ndarray
    source: str

    @property
    def law(self) -> str:
        return str(self.attrs["law"])

    @property
    def state_names(self) -> list[str]:
        return json.loads(self.attrs["state_names"])


def read_drive(file: str | Path) -> DriveFile:
    """Read a drive file (schema checked; missing required series are a FileFormatError)."""
    source = str(file)
    with open_h5_checked(file, SCHEMA_FAMILY, SCHEMA_VERSION) as f:
        attrs = {k: (v.decode() if isinstance(v, bytes) else v) for k, v in f.attrs.items()}
        if "series" not in f or "state" not in f:
            raise FileFormatError("not a complete drive file (no /series or /state)",
                                  source=source)
        series = {k: f["series"][k][()] for k in f["series"]}
        missing = [k for k in REQUIRED_SERIES if k not in series]
        if missing:
            raise FileFormatError(f"drive file lacks the series {missing}", source=source)
        y = f["state"]["y"][()]
        params = f["state"]["params"][()]
    for k in ("law", "integrator", "model_card", "path", "status", "message"):
        if k not in attrs:
            raise FileFormatError(f"drive file lacks the root attribute {k!r}", source=source)
    return DriveFile(attrs, series, y, params, source)
