"""numba's on-disk cache, kept true to the sources it was compiled from.

numba checks a cached kernel only against the file that defines it, yet the compiled kernel
holds the code of every jitted function it inlines or calls from other files. After an edit (or
a ``git pull``) that changes only a callee, the cache keeps serving the old callee: results that
are silently those of the previous code. :func:`guard` closes that gap for a package: each of its
cache folders keeps a stamp, the SHA-256 of the package's sources and of the packages it calls
into; when the stamp differs, the folder's cache files (``*.nbi``, ``*.nbc``) are deleted before
any kernel of the package loads, and the new stamp is written. Each package calls it first thing
in its ``__init__``; an unchanged tree costs one hash of its sources (a few milliseconds).
"""

from __future__ import annotations

import hashlib
import os
import tempfile
from collections.abc import Iterable
from functools import cache
from pathlib import Path

from granfab_dem.cachedirs import writable

STAMP = "granfab-sources.sha256"


def _probe():
    """A stand-in function for numba's cache locators, which read a function's first line."""


@cache
def _package_digest(root: Path) -> tuple[str, tuple[Path, ...]]:
    """(SHA-256 of the kernel sources below ``root``, the folders holding its modules), read
    once a process: every package's guard that depends on ``root`` uses it again."""
    h = hashlib.sha256()
    dirs = set()
    for path in sorted(root.rglob("*.py")):
        if "__pycache__" in path.parts:
            continue
        dirs.add(path.parent)
        text = path.read_bytes()
        if b"numba" not in text:
            continue
        h.update(str(path.relative_to(root.parent)).encode())
        h.update(b"\0")
        h.update(text)
    return h.hexdigest(), tuple(sorted(dirs))


def sources_digest(packages: Iterable[Path]) -> str:
    """SHA-256 of the kernel sources below the ``packages`` folders: every ``*.py`` file that
    mentions numba (relative name and bytes). An edit of a module without kernels (the command
    line, say) compiles nothing again."""
    h = hashlib.sha256()
    for root in packages:
        h.update(_package_digest(Path(root).resolve())[0].encode())
    return h.hexdigest()


def numba_cache_folder(source_dir: Path) -> Path | None:
    """The folder numba caches the kernels of ``source_dir``'s modules in: the first of its
    locators (``NUMBA_CACHE_DIR``, beside the sources, the user-wide folder) that applies and
    can be written, as numba chooses it; None when none can. The common case, a writable
    ``__pycache__`` beside the sources and no ``NUMBA_CACHE_DIR``, is decided without importing
    numba (about 0.4 s that a command which compiles nothing need not pay)."""
    if not os.environ.get("NUMBA_CACHE_DIR"):
        beside = Path(source_dir) / "__pycache__"
        if writable(beside):
            return beside
    from numba.core.caching import CacheImpl

    probe = str(Path(source_dir) / "__init__.py")
    for cls in CacheImpl._locator_classes:
        locator = cls.from_function(_probe, probe)
        if locator is None:
            continue
        try:
            locator.ensure_cache_path()
        except OSError:
            continue
        return Path(locator.get_cache_path())
    return None


def _write_stamp(folder: Path, digest: str) -> None:
    fd, tmp = tempfile.mkstemp(dir=folder, prefix=".stamp-")
    with os.fdopen(fd, "w") as f:
        f.write(digest + "\n")
    os.replace(tmp, folder / STAMP)


def guard(package: Path, depends_on: Iterable[Path] = ()) -> list[Path]:
    """Clear the cache folders of ``package`` whose stamp is not the digest of ``package`` and
    ``depends_on`` (the packages its kernels call into); returns the folders cleared. A folder
    that cannot be read or written is left alone (numba then does not use it either)."""
    package = Path(package).resolve()
    digest = sources_digest([package, *depends_on])
    cleared = []
    for source_dir in _package_digest(package)[1]:
        try:
            folder = numba_cache_folder(source_dir)
            if folder is None:
                continue
            stamp = folder / STAMP
            if stamp.is_file() and stamp.read_text().strip() == digest:
                continue
            for f in folder.iterdir():
                if f.suffix in (".nbi", ".nbc"):
                    f.unlink(missing_ok=True)
            _write_stamp(folder, digest)
            cleared.append(folder)
        except OSError:
            continue
    return cleared
