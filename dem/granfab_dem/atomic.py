"""Atomic file output: a file appears under its final name only once it is complete.

Every file granfab writes (run, packing, drive, model card, figure files) goes through this module
so that an interrupted command -- Ctrl-C, an exception, ``kill -9``, a power cut after the
``fsync`` -- never leaves a file under the final name that looks complete. The recipe is the
classic one:

1. write to a temporary name *in the same folder* (so the final ``rename`` is on one file system
   and therefore atomic), e.g. ``.RUN.h5.3fa9c1.tmp``;
2. flush and ``fsync`` the temporary file;
3. ``os.replace`` it onto the final name (atomic on POSIX: a reader sees the old file or the new
   one, never a mixture), then ``fsync`` the folder so the rename itself is durable;
4. on any exception the temporary file is removed and the old file under the final name, if
   any, is left untouched.

Usage::

    from granfab_dem.atomic import atomic_path, atomic_open, atomic_h5, atomic_write_text

    with atomic_path("fig.png") as tmp:      # any writer that takes a path
        fig.savefig(tmp, format="png")       # give the format: tmp ends in ".tmp"

    with atomic_open("card.toml", "w") as fh:  # a text or binary file object
        fh.write(text)

    with atomic_h5("drive.h5") as f:          # an h5py.File opened on the temporary name
        f.create_dataset(...)

    atomic_write_text("card.toml", text)      # one call for small files

    save_figure(fig, "fig.png", dpi=150)      # format from the suffix; bad suffix: InputError

A killed process can leave a stray ``.NAME.*.tmp`` file behind; it is never mistaken for the
result and :func:`remove_stale_temporaries` clears them.
"""

from __future__ import annotations

import contextlib
import os
import secrets
from collections.abc import Iterator
from pathlib import Path
from typing import IO, Any

TMP_SUFFIX = ".tmp"


def temporary_name(final: str | os.PathLike[str]) -> Path:
    """A fresh, unused temporary path beside ``final``: ``.<name>.<random>.tmp``.

    The file is created empty (so two writers never share a name) and left for the caller to
    overwrite; the name starts with a dot and ends in ``.tmp`` so that it never looks like the
    result.
    """
    final = Path(final)
    check_output_path(final)
    while True:
        tmp = final.parent / f".{final.name}.{secrets.token_hex(6)}{TMP_SUFFIX}"
        try:  # mode 0o666 & ~umask, like a file opened normally (mkstemp would give 0o600)
            fd = os.open(tmp, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o666)
        except FileExistsError:
            continue
        os.close(fd)
        return tmp


def fsync_path(path: str | os.PathLike[str]) -> None:
    """Flush a file's data to disk (``fsync``)."""
    fd = os.open(path, os.O_RDONLY)
    try:
        os.fsync(fd)
    finally:
        os.close(fd)


def fsync_dir(folder: str | os.PathLike[str]) -> None:
    """Make a rename in ``folder`` durable (``fsync`` on the folder; a no-op where unsupported)."""
    try:
        fd = os.open(folder, os.O_RDONLY)
    except OSError:
        return
    try:
        os.fsync(fd)
    except OSError:
        pass
    finally:
        os.close(fd)


def commit(tmp: str | os.PathLike[str], final: str | os.PathLike[str]) -> None:
    """fsync ``tmp``, rename it onto ``final`` atomically and fsync the folder."""
    fsync_path(tmp)
    os.replace(tmp, final)
    fsync_dir(Path(final).parent)


def _remove_quietly(path: Path) -> None:
    with contextlib.suppress(FileNotFoundError):
        path.unlink()


def check_output_path(final: Path) -> None:
    """InputError unless ``final`` can be written: its folder exists and it is not a folder."""
    from granfab_dem.errors import InputError

    if not final.parent.is_dir():
        raise InputError(
            "the output folder does not exist",
            key="output",
            value=str(final),
            allowed="a path in an existing folder",
        )
    if final.is_dir():
        raise InputError(
            "the output path is a folder", key="output", value=str(final), allowed="a file path"
        )


@contextlib.contextmanager
def atomic_path(final: str | os.PathLike[str]) -> Iterator[Path]:
    """Yield a temporary path; on success it is fsynced and renamed onto ``final``.

    On an exception (including KeyboardInterrupt) the temporary file is removed, ``final`` is not
    touched, and the exception propagates. The body must have closed every handle on the
    temporary path before the ``with`` block ends.

    Raises:
        InputError: the folder of ``final`` does not exist, or ``final`` is a folder.
    """
    final = Path(final)
    tmp = temporary_name(final)
    try:
        yield tmp
        commit(tmp, final)
    except BaseException:
        _remove_quietly(tmp)
        raise


@contextlib.contextmanager
def atomic_open(final: str | os.PathLike[str], mode: str = "w", **kwargs: Any) -> Iterator[IO[Any]]:
    """Open a temporary file for writing (``mode`` "w", "wb", "x" ...); rename on success."""
    if not any(c in mode for c in "wx"):
        raise ValueError(f"atomic_open writes a new file; mode {mode!r} must contain 'w' or 'x'")
    if "x" in mode and Path(final).exists():
        raise FileExistsError(final)
    mode = mode.replace("x", "w")
    if "b" not in mode:
        kwargs.setdefault("encoding", "utf-8")
    with atomic_path(final) as tmp, open(tmp, mode, **kwargs) as fh:
        yield fh
        fh.flush()


@contextlib.contextmanager
def atomic_h5(final: str | os.PathLike[str], **kwargs: Any) -> Iterator[Any]:
    """Yield an ``h5py.File`` opened for writing on a temporary name; rename on success.

    Keyword arguments go to ``h5py.File`` (default ``libver=("earliest", "v110")``, the layout
    granfab uses for reproducible files). Datasets should be created with ``track_times=False``
    when the file is meant to be bitwise reproducible.
    """
    import h5py

    kwargs.setdefault("libver", ("earliest", "v110"))
    with atomic_path(final) as tmp:
        with h5py.File(tmp, "w", **kwargs) as f:
            yield f


def save_figure(
    fig: Any, final: str | os.PathLike[str], default_format: str = "png", **savefig_kwargs: Any
) -> Path:
    """Save a matplotlib figure atomically, in the format its suffix names (no suffix:
    ``default_format``).

    Raises:
        InputError: the suffix is not a format the figure's canvas can write (key ``--out``,
            allowed: the supported suffixes), or the folder does not exist.
    """
    from granfab_dem.errors import InputError

    final = Path(final)
    fmt = final.suffix.lstrip(".").lower() or default_format
    supported = fig.canvas.get_supported_filetypes()
    if fmt not in supported:
        raise InputError(
            "unsupported figure format",
            key="--out",
            value=str(final),
            allowed=", ".join(f".{k}" for k in sorted(supported)),
        )
    with atomic_path(final) as tmp:
        fig.savefig(tmp, format=fmt, **savefig_kwargs)
    return final


def atomic_write_bytes(final: str | os.PathLike[str], data: bytes) -> None:
    """Write ``data`` to ``final`` atomically."""
    with atomic_open(final, "wb") as fh:
        fh.write(data)


def atomic_write_text(final: str | os.PathLike[str], text: str) -> None:
    """Write ``text`` (UTF-8) to ``final`` atomically."""
    with atomic_open(final, "w") as fh:
        fh.write(text)


def remove_stale_temporaries(final: str | os.PathLike[str]) -> list[Path]:
    """Delete leftover ``.<name>.*.tmp`` files of ``final`` (from killed writers); return them.

    Only call this when no other process is writing ``final``.
    """
    final = Path(final)
    stale = sorted(final.parent.glob(f".{final.name}.*{TMP_SUFFIX}"))
    for path in stale:
        _remove_quietly(path)
    return stale
