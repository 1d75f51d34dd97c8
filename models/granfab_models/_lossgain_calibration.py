"""How the core calibrates the loss/gain laws on DEM runs: their ``calibration_plan`` hook.

A card is filled from the run's measures (:class:`~granfab.laws.calibration.RunMeasures`):

* ``[initial]`` stress, Z, a_c, theta_c at output 0;
* ``phi``, ``lbar``, ``R_mean``, ``R2_mean`` from the geometry, ``omega_n`` the run's median
  normal share, ``rho_g`` = ``gap_rho0`` (clipped at 0), ``a_g``, ``theta_g`` the gap fabric,
  ``K``, ``G`` the secant moduli (at least 1 Pa);
* fitted: the effective P(0) of the memoryless-like ``linear`` force-PDF family (C_P = P0 x)
  and the approach efficiency ``chi_g``, from P0 = chi_g = 1; the closure is ``omega_n`` and the
  stiffness ``direct``. A grid law takes ``bins`` (default 72); the second-order laws ignore it.

The plastic variants (:data:`PLASTIC_LAWS`) also fit beta, on a longer default window (1e-3,
past their threshold); G0 is the initial tangent G above, and Z_cs is a setting: the early
window only fixes beta (Z0 - Z_cs)^2, so Z_cs must come from a separate critical-state test.
Without ``z_cs`` the scene's friction is looked up in :data:`Z_CS_BY_FRICTION` (values measured
with this engine, see there), else an InputError asks for it. ``plastic_options`` are their
``plastic_form`` / ``plastic_weight`` options.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from granfab.errors import InputError
from granfab.laws.calibration import CalibrationPlan, CalibrationStart, RunMeasures, RunValues

#: The options every calibrated loss/gain card has.
OPTIONS = {"pdf": "linear", "closure": "omega_n", "stiffness": "direct"}
#: Parameters fitted, their start values (beta's comes from the run) and scales; the one-line
#: report of a card names the fitted two and the measured tangential share.
FITTED = ("P0", "chi_g")
SUMMARY = ("P0", "chi_g", "omega_n")
START = {"P0": 1.0, "chi_g": 1.0}
SCALE = {"P0": 0.5, "chi_g": 1.0}
#: Axial strain fitted by default: the stress-driven laws hold up to about 3e-4 on a dense
#: sample, the plastic laws need the window past their threshold to see beta at all.
WINDOW = 2.0e-4
PLASTIC_WINDOW = 1.0e-3
PLASTIC_LAWS = ("loss_gain_plastic_2nd", "loss_gain_plastic")
# Critical-state coordination number (Z = 2 N_c / N_p, rattlers included) by interparticle
# friction, for the default material (k_n/p0 = 1e4, k_t = 0.5 k_n, r ~ U[0.5, 1] r_max, dense
# frictionless preparation). mu = 0.5: mean Z over eps_a in [5e-3, 4e-2] of a 500-disk drained
# biaxial run of granfab_dem at I = 1e-3 (docs/plastic.md gives the scene): 2.656, standard
# deviation 0.063 over 36 outputs (2.653 over [1e-2, 4e-2]). A peer LAMMPS run gave 2.79 for
# the same friction. Z_cs falls with friction
# (Rothenburg & Kruyt 2004); other frictions need a critical-state run and ``z_cs=``.
Z_CS_BY_FRICTION = {0.5: 2.66}


def family_plan(law: str, grid: bool, settings: Mapping[str, Any]) -> CalibrationPlan:
    """The plan of a loss/gain law without the plastic term (``grid``: it takes ``bins``)."""
    settings = dict(settings)
    bins = settings.pop("bins", 72)
    if "z_cs" in settings:
        raise InputError("z_cs is a parameter of the plastic laws only", key="z_cs",
                         value=settings["z_cs"],
                         allowed=f"no z_cs with {law}; a plastic law: " + ", ".join(PLASTIC_LAWS))
    if settings.get("plastic_options"):
        raise InputError("plastic options need a plastic law", key="plastic_options",
                         value=dict(settings["plastic_options"]), allowed=", ".join(PLASTIC_LAWS))
    settings.pop("plastic_options", None)
    _refuse_unknown(law, settings, "bins")
    return CalibrationPlan(options=_options(grid, bins), fitted=FITTED, window=WINDOW,
                           setup=_family_setup, summary=SUMMARY)


def plastic_plan(law: str, grid: bool, settings: Mapping[str, Any]) -> CalibrationPlan:
    """The plan of a plastic loss/gain law: the family's, beta fitted too, Z_cs and G0 set."""
    settings = dict(settings)
    bins = settings.pop("bins", 72)
    z_cs = settings.pop("z_cs", None)
    plastic_options = settings.pop("plastic_options", None)
    _refuse_unknown(law, settings, "bins, z_cs, plastic_options")
    if z_cs is not None and (isinstance(z_cs, bool) or not (
            isinstance(z_cs, int | float) and math.isfinite(z_cs) and z_cs > 0)):
        raise InputError("must be a positive number", key="z_cs", value=z_cs,
                         allowed="a critical-state coordination number > 0")
    options = _options(grid, bins)
    options.update(plastic_options or {})
    return CalibrationPlan(options=options, fitted=(*FITTED, "beta"), window=PLASTIC_WINDOW,
                           setup=lambda runs: _plastic_setup(runs, z_cs), summary=SUMMARY)


def _options(grid: bool, bins: Any) -> dict[str, Any]:
    options: dict[str, Any] = dict(OPTIONS)
    if grid:
        options["bins"] = int(bins)
    return options


def _refuse_unknown(law: str, settings: Mapping[str, Any], allowed: str) -> None:
    """InputError naming the first setting left over (not one the law takes)."""
    if settings:
        key = next(iter(settings))
        raise InputError(f"not a calibration setting of law {law!r}", key=key,
                         value=settings[key], allowed=allowed)


def _values(m: RunMeasures) -> RunValues:
    """One run's card values before the fit (module docstring)."""
    params = {
        "P0": START["P0"], "omega_n": m.omega_n, "rho_g": max(m.gap_rho0, 0.0),
        "a_g": m.gap_anisotropy, "theta_g": m.gap_direction, "chi_g": START["chi_g"],
        "phi": m.solid_fraction, "lbar": m.mean_branch, "R_mean": m.R_mean,
        "R2_mean": m.R2_mean, "K": max(m.K, 1.0), "G": max(m.G, 1.0),
    }
    diagnostics = {"omega_n": m.omega_n, "K": params["K"], "G": params["G"],
                   "rho_g": params["rho_g"], "a_g": m.gap_anisotropy}
    initial = {"stress": [float(v) for v in m.stress[0]], "Z": float(m.series["Z"][0]),
               "a_c": float(m.series["a_c"][0]), "theta_c": float(m.series["theta_c"][0])}
    return RunValues(params, initial, diagnostics)


def _family_setup(runs: Sequence[RunMeasures]) -> CalibrationStart:
    return CalibrationStart(tuple(_values(m) for m in runs), START, SCALE)


def _plastic_setup(runs: Sequence[RunMeasures], z_cs: float | None) -> CalibrationStart:
    """The family's values plus beta = 0, Z_cs (given, or by the scene's friction) and G0 = G;
    beta starts at the mean of the runs' guesses."""
    values = []
    guesses = []
    z_runs = z_cs
    for m in runs:
        z_run = z_cs if z_cs is not None else z_cs_for_friction(m)
        if z_runs is not None and z_run != z_runs:
            raise InputError("the runs' frictions give different critical-state Z: pass one",
                             key="z_cs", value=None, allowed="a number", source=m.source)
        z_runs = z_run
        v = _values(m)
        v.params.update(beta=0.0, Z_cs=float(z_run), G0=v.params["G"])
        guess = beta_guess(m.strain, m.stress, m.series["Z"], v.params["G0"], v.params["Z_cs"])
        v.diagnostics.update(Z_cs=v.params["Z_cs"], G0=v.params["G0"], beta_guess=guess)
        values.append(v)
        guesses.append(guess)
    beta0 = float(np.mean(guesses))
    return CalibrationStart(tuple(values), {**START, "beta": beta0},
                            {**SCALE, "beta": max(beta0, 1.0)})


def z_cs_for_friction(m: RunMeasures) -> float:
    """Z_cs for the run's friction from :data:`Z_CS_BY_FRICTION`, or InputError."""
    for friction, value in Z_CS_BY_FRICTION.items():
        if m.friction is not None and abs(m.friction - friction) <= 1e-9:
            return value
    raise InputError(
        "no critical-state Z for this friction: pass z_cs (from a critical-state test; the "
        "early window cannot fix it)", key="z_cs", value=None,
        allowed=f"a number, or a scene with contact.mu in {sorted(Z_CS_BY_FRICTION)}",
        source=m.source,
    )


def beta_guess(strain: np.ndarray, stress: np.ndarray, Z: np.ndarray, G0: float,
               z_cs: float) -> float:
    """Start value of beta: the DEM's Z change over the window per unit of
    (Z - Z_cs)^2 d eps_q^p summed along it, as if the plastic term did all of it."""
    de = np.diff(strain, axis=0)
    deq = np.hypot(0.5 * (de[:, 0] - de[:, 1]), de[:, 2])
    dq = np.diff(np.hypot(0.5 * (stress[:, 0] - stress[:, 1]), stress[:, 2]))
    dep = np.maximum(deq - dq / (2.0 * G0), 0.0)
    drive_sum = float(np.sum((Z[:-1] - z_cs) * np.abs(Z[:-1] - z_cs) * dep))
    if drive_sum <= 0.0 or Z[-1] >= Z[0]:
        return 1.0
    return float((Z[0] - Z[-1]) / drive_sum)
