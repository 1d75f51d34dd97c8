"""granfab_models: the built-in evolution-law plugins.

Each law lives in its own module and is registered under the entry-point group ``granfab.laws``
in granfab's ``pyproject.toml``, exactly as a third-party plugin would be. Nothing in the core
imports this package; the registry finds it through the entry points.
"""

from pathlib import Path as _Path

import granfab_dem as _engine
from granfab_dem.kernelcache import guard as _guard

import granfab as _core

# the laws' kernels inline the core's theory and helpers: their cache must not outlive an edit
# of those (granfab_dem.kernelcache)
_guard(_Path(__file__).resolve().parent, [_Path(_core.__file__).resolve().parent,
                                          _Path(_engine.__file__).resolve().parent])
