"""A law plugin's numba cache, kept true to the kernels of granfab it inlines.

numba checks a cached kernel only against the file that defines it; a law's kernels inline
granfab's theory and helpers. :func:`guard_kernel_cache` applies
:func:`granfab_dem.kernelcache.guard` to a plugin package with granfab's core and engine as the
packages it calls into, so an edit of either (or of the plugin) empties its stale cache.
"""

from __future__ import annotations

from pathlib import Path

import granfab_dem
from granfab_dem.kernelcache import guard

import granfab


def guard_kernel_cache(package_file: str | Path) -> list[Path]:
    """Call it first in a plugin package's ``__init__`` as ``guard_kernel_cache(__file__)``;
    returns the cache folders it emptied."""
    return guard(Path(package_file).resolve().parent,
                 [Path(granfab.__file__).resolve().parent,
                  Path(granfab_dem.__file__).resolve().parent])
