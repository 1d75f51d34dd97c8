"""Small HDF5 helpers shared by granfab's file formats (run, packing and drive files).

* :func:`open_h5_checked` opens a file read-only and refuses, with a :class:`FileFormatError`
  that names the file, anything that is not HDF5, truncated or corrupt, foreign (no or another
  ``schema`` attribute) or written by a newer schema version.
* :func:`create_dataset`, :func:`copy_attrs`, :func:`copy_tree` write in a *canonical* way: no
  HDF5 timestamps (``track_times=False``), names and attributes in sorted order, chunk shapes
  from the row shape only, so that the same data gives the same bytes (with ``LIBVER``).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import h5py
import numpy as np

from granfab_dem.errors import FileFormatError, InputError

#: the HDF5 format bounds granfab writes with (reproducible layout across HDF5 library versions)
LIBVER = ("earliest", "v110")
HDF5_SIGNATURE = b"\x89HDF\r\n\x1a\n"


def chunk_rows(row_shape: tuple[int, ...]) -> int:
    """Rows per chunk for an extendable (K, *row_shape) dataset: about 64 KiB, 16..1024 rows."""
    row_items = int(np.prod(row_shape)) if row_shape else 1
    return int(min(1024, max(16, 8192 // max(1, row_items))))


def create_dataset(
    group: h5py.Group, name: str, data: np.ndarray, extendable: bool, fit: bool = False
) -> h5py.Dataset:
    """Create ``group[name]`` from ``data`` without timestamps.

    ``extendable``: chunked with an unlimited first axis and :func:`chunk_rows` rows per chunk
    (for series that grow by one row per output point); with ``fit`` the chunk is no longer
    than the data (a finished file: no empty chunk space); otherwise contiguous.
    """
    data = np.ascontiguousarray(data)
    if extendable:
        row = data.shape[1:]
        rows = chunk_rows(row)
        if fit:
            rows = max(1, min(rows, data.shape[0]))
        return group.create_dataset(
            name,
            data=data,
            maxshape=(None, *row),
            chunks=(rows, *row),
            track_times=False,
        )
    return group.create_dataset(name, data=data, track_times=False)


def copy_attrs(src: h5py.AttributeManager, dst: h5py.AttributeManager) -> None:
    """Copy every attribute, in sorted order (attribute creation order shapes the bytes)."""
    for key in sorted(src.keys()):
        dst[key] = src[key]


def copy_tree(src: h5py.Group, dst: h5py.Group, extendable: bool) -> None:
    """Copy a group recursively in sorted order (the canonical layout)."""
    copy_attrs(src.attrs, dst.attrs)
    for name in sorted(src.keys()):
        item = src[name]
        if isinstance(item, h5py.Group):
            copy_tree(item, dst.create_group(name), extendable)
        else:
            ext = extendable and item.maxshape[:1] == (None,)
            ds = create_dataset(dst, name, item[()], ext, fit=True)
            copy_attrs(item.attrs, ds.attrs)


def plain(value: Any) -> Any:
    """An HDF5 attribute value as a plain Python value (bytes decoded, numpy scalars unwrapped)."""
    if isinstance(value, bytes):
        return value.decode("utf-8")
    if isinstance(value, np.generic):
        return value.item()
    return value


def check_schema(value: Any, family: str, version: int, source: str) -> None:
    """Refuse a file whose ``schema`` attribute is not ``family/N`` with ``N <= version``."""
    text = plain(value) if value is not None else None
    if not isinstance(text, str) or "/" not in text:
        raise FileFormatError(
            f"not a {family} file (schema attribute {text!r}; expected '{family}/{version}')",
            source=source,
        )
    fam, _, ver = text.partition("/")
    if fam != family:
        raise FileFormatError(f"this is a {fam} file, not a {family} file", source=source)
    if not ver.isdigit():
        raise FileFormatError(f"malformed schema {text!r}", source=source)
    if int(ver) > version:
        raise FileFormatError(
            f"written by a newer granfab (schema {text}); this version reads "
            f"{family}/{version} and older -- upgrade granfab",
            source=source,
        )


def open_h5_checked(path: str | Path, family: str, version: int) -> h5py.File:
    """Open an HDF5 file read-only and check its schema; clear errors for anything else.

    Raises:
        InputError: the path does not exist or is a folder.
        FileFormatError: not HDF5, truncated or corrupt, foreign, or a newer schema version.
    """
    path = Path(path)
    source = str(path)
    if not path.exists():
        raise InputError("file not found", source=source)
    if path.is_dir():
        raise InputError("is a folder, not a file", source=source)
    with open(path, "rb") as fh:
        head = fh.read(8)
    if not h5py.is_hdf5(path):
        if head == HDF5_SIGNATURE:
            raise FileFormatError("truncated or corrupt HDF5 file", source=source)
        raise FileFormatError(f"not an HDF5 file (expected a {family} file)", source=source)
    try:
        f = h5py.File(path, "r")
    except OSError as exc:
        raise FileFormatError(
            f"cannot open: truncated or corrupt HDF5 file ({exc})", source=source
        ) from exc
    try:
        check_schema(f.attrs.get("schema"), family, version, source)
    except BaseException:
        f.close()
        raise
    return f
