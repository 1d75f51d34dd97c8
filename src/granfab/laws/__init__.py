"""Evolution laws: the protocol every law implements, and the registry that finds them.

A law is any subclass of :class:`EvolutionLaw`; built-in laws live in :mod:`granfab_models` and
are found, like third-party ones, through the entry-point group ``granfab.laws``. Every place that
takes a law accepts a registered name, a law class or a law instance (:func:`get_law`).
"""

from granfab.laws.calibration import (
    CalibrationPlan,
    CalibrationStart,
    RunMeasures,
    RunValues,
)
from granfab.laws.kernelcache import guard_kernel_cache
from granfab.laws.protocol import (
    N_KINEMATIC,
    STRAIN,
    STRESS,
    EvolutionLaw,
    LawStatus,
    Parameter,
    Variable,
    allocation_free,
)
from granfab.laws.registry import available_laws, get_law, refresh_laws

__all__ = [
    "CalibrationPlan",
    "CalibrationStart",
    "N_KINEMATIC",
    "STRAIN",
    "STRESS",
    "EvolutionLaw",
    "LawStatus",
    "Parameter",
    "RunMeasures",
    "RunValues",
    "Variable",
    "allocation_free",
    "available_laws",
    "get_law",
    "guard_kernel_cache",
    "refresh_laws",
]
