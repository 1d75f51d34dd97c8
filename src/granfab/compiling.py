"""The one-line notice a command prints before numba compiles something on a cold cache.

A first run compiles the DEM engine and one driver module per law (tens of seconds each, see
the README); without a word the command would look hung. :func:`cold` asks numba's on-disk
cache cheaply (one ``stat`` of the dispatcher's cache index, no unpickling) whether a compiled
function would have to be compiled; :func:`notice_if_cold` prints

    granfab: compiling <what> (first use, about N s)

to standard error, on a terminal or not, when it would.
"""

from __future__ import annotations

import os
import sys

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


def engine_notice() -> bool:
    """The notice for the DEM engine's time step (what ``dem run``, ``dem prepare``, the demo
    and an ensemble compile first)."""
    from granfab_dem import step

    return notice_if_cold("the DEM engine", ENGINE_SECONDS, step.advance)
