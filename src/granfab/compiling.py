"""The one-line notice a command prints before numba compiles something on a cold cache.

A first run compiles the DEM engine and one driver module per law (tens of seconds each, see
the README); without a word the command would look hung. :func:`cold` asks numba's on-disk
cache cheaply (one ``stat`` of the dispatcher's cache index, no unpickling) whether a compiled
function would have to be compiled; :func:`notice_if_cold` prints

    granfab: compiling <what> (first use, about N s)

to standard error, on a terminal or not, when it would.

Two processes never compile the same generated driver module: whoever starts one first holds a
lock file beside it (the process id inside, :func:`locked`) until its compiled code is in
numba's cache, and the other, when it reaches that module, waits for the lock to go
(:func:`wait_for_compile`) and then loads the cache. A lock whose process has died is ignored.
:mod:`granfab.driver.background` uses this to share a command's compiles with the other core.
"""

from __future__ import annotations

import contextlib
import os
import sys
import time
from collections.abc import Iterator
from pathlib import Path

#: Compile CPU seconds on a cold cache, rough figures from benchmarks/cold_start.py (dem-run:
#: 36 s of CPU cold, 5.5 s warm; a cold demo spent about 250 s of CPU compiling the engine, four
#: driver modules and the law kernels; calibrate: 60 s cold, 3 s warm): the DEM engine, one
#: driver module with its law's kernels.
ENGINE_SECONDS = 30
DRIVER_SECONDS = 55


def cold(dispatcher) -> bool:
    """True when calling ``dispatcher`` (an ``njit`` function) for the first time in this
    process would compile it: it has no compiled signature yet and numba's disk cache has no
    index for it (or it is not cached at all)."""
    if getattr(dispatcher, "signatures", None):
        return False
    cache = getattr(dispatcher, "_cache", None)
    if cache is None or type(cache).__name__ == "NullCache":
        return True
    index = getattr(getattr(cache, "_cache_file", None), "_index_path", None)
    if index is None:  # a numba whose cache is laid out differently: stay quiet
        return False
    return not os.path.exists(index)


def notice_if_cold(what: str, seconds: float, *dispatchers) -> bool:
    """Print the compile notice for ``what`` when any of ``dispatchers`` is :func:`cold`."""
    if not any(cold(d) for d in dispatchers):
        return False
    print(f"granfab: compiling {what} (first use, about {seconds:.0f} s)", file=sys.stderr,
          flush=True)
    return True


def engine_notice(contact_law: str = "linear") -> bool:
    """The notice for the DEM engine's time step (what ``dem run``, ``dem prepare``, the demo
    and an ensemble compile first), built for the scene's ``[contact] law``."""
    from granfab_dem.contactlaw import contact_law as law_named
    from granfab_dem.lawstep import step_module

    what = "the DEM engine" + ("" if contact_law == "linear" else f" ({contact_law} contacts)")
    return notice_if_cold(what, ENGINE_SECONDS, step_module(law_named(contact_law)).advance)


#: How long a process waits for another one's compile before compiling itself [s].
WAIT_SECONDS = 900.0


def lock_path(module) -> Path:
    """The lock file that says a process is compiling the generated module ``module``."""
    return Path(module.__file__).with_suffix(".compiling")


def _holder(lock: Path) -> int:
    """The live process (not this one) holding ``lock``, or 0."""
    try:
        pid = int(lock.read_text().strip() or 0)
    except (OSError, ValueError):
        return 0
    if pid <= 0 or pid == os.getpid():
        return 0
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return 0
    except PermissionError:  # alive, another user's
        return pid
    return pid


def wait_for_compile(module, what: str, timeout: float = WAIT_SECONDS) -> float:
    """Wait while another live process compiles ``module``; return the seconds waited.

    Says so on stderr once, so a pause is never silent."""
    lock = lock_path(module)
    pid = _holder(lock)
    if not pid:
        return 0.0
    print(f"granfab: waiting for {what}, being compiled by process {pid}", file=sys.stderr,
          flush=True)
    t0 = time.perf_counter()
    while _holder(lock) and time.perf_counter() - t0 < timeout:
        time.sleep(0.1)
    return time.perf_counter() - t0


@contextlib.contextmanager
def locked(module) -> Iterator[bool]:
    """Hold the compile lock of ``module``; yields False when a live process holds it."""
    lock = lock_path(module)
    if lock.exists() and not _holder(lock):
        with contextlib.suppress(OSError):
            lock.unlink()  # left by a process that died
    try:
        fd = os.open(lock, os.O_CREAT | os.O_EXCL | os.O_WRONLY)
    except FileExistsError:
        yield False
        return
    try:
        with os.fdopen(fd, "w") as fh:
            fh.write(str(os.getpid()))
        yield True
    finally:
        with contextlib.suppress(OSError):
            lock.unlink()
