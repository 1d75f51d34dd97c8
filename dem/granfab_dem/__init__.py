"""granfab_dem: the bundled 2D disk DEM (ground floor of granfab).

A periodic, deformable-cell DEM for disks with linear spring-dashpot contacts, Coulomb friction
and tangential history, servo-controlled loading, and the microstatistics that the contact
loss/gain theory is checked against. This package imports nothing of ``granfab``; it owns its
errors (:mod:`granfab_dem.errors`) and its run-file format (:mod:`granfab_dem.runfile`).
"""

from pathlib import Path as _Path

from granfab_dem.kernelcache import guard as _guard

__version__ = "0.1.0"

_guard(_Path(__file__).resolve().parent)  # numba's cache must not outlive an edit of a callee
