"""granfab: from the microstatistics of 2D granular packings to constitutive models.

The core package. It stands on the engine (:mod:`granfab_dem`) and holds the model cards and
configuration, the evolution-law protocol and registry (:mod:`granfab.laws`), the symbolic theory
and its generated kernels (:mod:`granfab.theory`), the material-point driver
(:mod:`granfab.driver`), calibration and comparison (:mod:`granfab.compare`) and the command line.
"""

from pathlib import Path as _Path

import granfab_dem as _engine
from granfab_dem.kernelcache import guard as _guard

__version__ = "0.1.0"

# numba's cache must not outlive an edit of a callee (granfab_dem.kernelcache)
_guard(_Path(__file__).resolve().parent, [_Path(_engine.__file__).resolve().parent])

__all__ = ["__version__", "drive"]


def __getattr__(name: str):
    """``granfab.drive`` is imported lazily (it pulls in numba and the driver)."""
    if name == "drive":
        from granfab.driver import drive

        return drive
    raise AttributeError(f"module 'granfab' has no attribute {name!r}")
