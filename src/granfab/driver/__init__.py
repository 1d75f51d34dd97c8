"""The material-point driver: load paths, mixed control, integrators, many points at once.

* :func:`drive` follows a path (:mod:`granfab_dem.loadpath`) with a law or model card and
  returns a :class:`DriveResult`; ``points=`` runs a parameter or initial-state sweep in
  parallel with the same compiled step code (bitwise equal to single-point drives).
* :func:`init` / :func:`step` are the one-step API for a calling program (FE code, calibration).
* Integrators by name or object: :mod:`granfab.driver.integrators`.
* Presets for laboratory tests: :mod:`granfab.driver.paths`.
"""

from granfab.driver.integrators import Integrator, get_integrator
from granfab.driver.result import DriveResult, DriveStatus
from granfab.driver.run import drive

__all__ = ["DriveResult", "DriveStatus", "Integrator", "drive", "get_integrator"]
