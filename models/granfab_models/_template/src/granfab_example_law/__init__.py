"""An example granfab law plugin (copy the folder that holds this package to start your own)."""

from pathlib import Path as _Path

import granfab_dem as _engine
from granfab_dem.kernelcache import guard as _guard

import granfab as _core

# numba checks a cached kernel only against its own file: clear this package's cache when its
# kernels or those of granfab they inline have changed
_guard(_Path(__file__).resolve().parent, [_Path(_core.__file__).resolve().parent,
                                          _Path(_engine.__file__).resolve().parent])
