"""The records a law's calibration hook (:meth:`EvolutionLaw.calibration_plan`) works with.

The core's calibration (:func:`granfab.compare.calibrate.calibrate`) measures each DEM run over
a window (:class:`RunMeasures`: what the run says, in the run file's own terms) and fits some of
a law's parameters by least squares on the DEM's changes of a few quantities. What belongs to
the law comes from its hook, a :class:`CalibrationPlan`: the options of the card, the
parameters fitted, the default window, and how the run's measures become the card's parameters
and initial state (:class:`CalibrationStart`). The fit range of a fitted parameter is its
declared bounds (``Parameter.lower``, ``Parameter.upper``).
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np


@dataclass(frozen=True)
class RunMeasures:
    """What the core measures on one complete biaxial run (x axial) over the window.

    ``strain``, ``stress`` (n, 3) and ``series`` (the run's ``Z``, ``a_c``, ``theta_c``, each
    (n,)) are the outputs inside the window, output 0 first. The scalars are at output 0
    unless said: ``omega_n`` is the median of the run's normal share of the deviator between
    ``skip`` and the window's end; ``K``, ``G`` [Pa] the secant moduli dp/d(eps_v) and
    dq/(2 d(eps_q)) over the first outputs; ``gap_anisotropy``, ``gap_direction`` [rad] the
    second harmonic of the near-neighbour direction histogram; ``R_mean`` [m], ``R2_mean``
    [m^2] from the first snapshot's radii; ``friction`` the scene's ``contact.mu`` (None when
    the scene does not say).
    """

    source: str
    strain: np.ndarray
    stress: np.ndarray
    series: Mapping[str, np.ndarray]
    omega_n: float
    solid_fraction: float
    mean_branch: float
    gap_rho0: float
    R_mean: float
    R2_mean: float
    gap_anisotropy: float
    gap_direction: float
    K: float
    G: float
    friction: float | None


@dataclass(frozen=True)
class RunValues:
    """One run's card values before the fit: every parameter (the fitted ones at the value a
    card has without fitting), the ``[initial]`` table and what was measured, for the report."""

    params: dict[str, float]
    initial: dict[str, Any]
    diagnostics: dict[str, Any] = field(default_factory=dict)


@dataclass(frozen=True)
class CalibrationStart:
    """The runs' card values (in the order of the runs) and the fit's start value and scale of
    each fitted parameter."""

    runs: tuple[RunValues, ...]
    start: Mapping[str, float]
    scale: Mapping[str, float]


@dataclass(frozen=True)
class CalibrationPlan:
    """How the core calibrates a law: a law's answer to :meth:`EvolutionLaw.calibration_plan`.

    ``options`` are the card's options (the law is built with them); ``fitted`` the parameters
    fitted, in order; ``window`` the default axial strain fitted; ``compared`` the quantities
    whose DEM changes the fit matches (run-file series and drive outputs of the same name);
    ``setup`` turns every run's measures into card values and the fit's start; ``summary`` the
    parameters a one-line report of the card names (empty: the fitted ones).
    """

    options: Mapping[str, Any]
    fitted: tuple[str, ...]
    window: float
    setup: Callable[[Sequence[RunMeasures]], CalibrationStart]
    compared: tuple[str, ...] = ("Z", "a_c")
    summary: tuple[str, ...] = ()
