"""A model card from DEM runs: the initial state copied, the microparameters measured or fitted.

The core measures each run over the calibration window (:class:`~granfab.laws.calibration.
RunMeasures`):

* the output-0 state (stress, Z, a_c, theta_c) and the outputs inside the window;
* geometry: solid fraction, mean branch length (``mean_branch``), <R> and <R^2> from a snapshot;
* the tangential share omega_n: the median of the DEM's normal share of the deviator over the
  window, skipping the first ``skip`` of axial strain where tangential forces are still
  building up (a packing prepared without tangential history starts at omega_n = 1);
* gaps: ``gap_rho0`` at output 0, the second harmonic of the near-neighbour direction histogram;
* the secant moduli K from dp/d(eps_v) and G from dq/(2 d(eps_q)) over the first outputs;
* the scene's friction.

What a law makes of them is the law's: its hook :meth:`~granfab.laws.EvolutionLaw.
calibration_plan` gives the card's options, turns the measures into the card's parameters and
initial state, and names the parameters fitted and the quantities matched (the DEM's changes of
Z and a_c by default). The fit is least squares over the window with the law driven along the
DEM's *measured* strain and stress (stress_given mode), so it tests the law's structure scheme
and not its stiffness; each fitted parameter stays in its declared bounds. A trial parameter
set for which the driver fails (:class:`~granfab.errors.UnstableError`) scores a large penalty
instead of ending the fit. The fit quality per quantity (window-end error and rms over the
window) and warnings (a parameter at its bound, a fit that did not converge, a window-end miss
above :data:`END_MISS`) are returned so they can be reported, not hidden.

Several runs (``calibrate([run1, run2], ...)``) are fitted jointly: one set of fitted
parameters, the residuals of every run summed, each run driven from its own initial state with
its own measured values; the card carries the first run's initial state and measured values.
"""

from __future__ import annotations

import importlib
import math
import tomllib
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from granfab_dem.atomic import atomic_write_text
from granfab_dem.loadpath import from_series
from granfab_dem.runfile import open_run
from granfab_dem.scene import SPEC

from granfab.config import card_text, loads_card
from granfab.errors import InputError, UnstableError
from granfab.laws import EvolutionLaw, available_laws, get_law
from granfab.laws.calibration import CalibrationPlan, RunMeasures, RunValues
from granfab.laws.registry import registered_names

#: The law ``calibrate`` fits when none is named.
DEFAULT_LAW = "loss_gain_2nd"
#: Loading programs of a run calibration accepts (x axial, y lateral).
BIAXIAL_LOADINGS = ("drained_biaxial", "isochoric_biaxial")
#: A window-end miss of the DEM's change of Z or a_c above this fraction is warned about.
END_MISS = 0.2
#: A fitted value closer to a bound than this fraction of max(|bound|, the parameter's scale)
#: is reported as "at its bound".
AT_BOUND = 1.0e-6
#: ... and so is one closer than this fraction whose bound value fits as well: the cost there
#: no more than SAME_COST (relative) above the fit's.
NEAR_BOUND = 1.0e-2
SAME_COST = 1.0e-2
#: Residual of every entry for a trial parameter set the driver cannot follow (a good fit has
#: entries below 1: they are scaled by the DEM's largest change).
PENALTY = 1.0e3


def law_plan(law: str | type[EvolutionLaw], **settings: Any) -> CalibrationPlan | None:
    """The calibration plan of a law (a registered name or a law class) with ``settings``, or
    None for a law the core's fit does not apply to (no hook, or not installed)."""
    cls = _law_class(law)
    return cls.calibration_plan(**settings) if cls is not None else None


def _law_class(law: str | type[EvolutionLaw]) -> type[EvolutionLaw] | None:
    if isinstance(law, type) and issubclass(law, EvolutionLaw):
        return law
    return available_laws().get(law)


def fit_laws() -> list[str]:
    """Sorted names of the installed laws with a calibration plan (the core's fit)."""
    return [n for n, cls in available_laws().items() if cls.calibration_plan() is not None]


def calibration_laws() -> list[str]:
    """The laws calibration is defined for that the law registry has: those with a plan
    (:func:`fit_laws`), then every law that declares its own (``EvolutionLaw.calibration``)."""
    names = set(registered_names())
    fit = [n for n in fit_laws() if n in names]
    own = sorted(n for n, cls in available_laws().items() if cls.calibration and n not in fit)
    return fit + own


def __getattr__(name: str) -> Any:
    """``LAWS``: the laws with a calibration plan, looked up when asked (loading the plugins
    takes a second, so not at import)."""
    if name == "LAWS":
        return tuple(fit_laws())
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def law_calibration(name: str) -> Callable[..., tuple[str, dict]] | None:
    """The calibration a law declares as ``"module:function"`` (``EvolutionLaw.calibration``),
    imported; None for a law that declares none."""
    cls = available_laws().get(name)
    spec = cls.calibration if cls is not None else None
    if not spec:
        return None
    module, _, function = spec.partition(":")
    return getattr(importlib.import_module(module), function)


@dataclass(frozen=True)
class Calibration:
    """The card a calibration produced, with what was measured and how well the fit went.

    ``warnings`` are one-line sentences (also in ``diagnostics["warnings"]``); ``sources`` are
    every run fitted, ``source`` the first (whose initial state and measured values the card
    carries); ``summary`` the parameters a one-line report names (the plan's).
    """

    law: str
    options: Mapping[str, Any]
    parameters: Mapping[str, float]
    initial: Mapping[str, Any]
    diagnostics: Mapping[str, Any] = field(default_factory=dict)
    source: str = ""
    warnings: tuple[str, ...] = ()
    sources: tuple[str, ...] = ()
    summary: tuple[str, ...] = ()

    @property
    def text(self) -> str:
        if len(self.sources) > 1:
            names = ", ".join(Path(s).name for s in self.sources)
            desc = (f"calibrated jointly on {names} (initial state and measured values of "
                    f"{Path(self.sources[0]).name})")
        else:
            desc = f"calibrated on {Path(self.source).name}" if self.source else "calibrated"
        return card_text(self.law, self.options, self.parameters, self.initial, desc)

    def write(self, path: str | Path) -> Path:
        """Write the card atomically (after checking it loads)."""
        loads_card(self.text, source=str(path))
        atomic_write_text(path, self.text)
        return Path(path)


def _series(run, name: str) -> np.ndarray:
    if name not in run.series_names:
        raise InputError(
            "the run file lacks a series calibration needs", key="series", value=name,
            allowed=", ".join(run.series_names), source=str(run.path),
        )
    return np.asarray(run.series(name))


def _radii(run) -> np.ndarray:
    idx = run.snapshot_indices
    if not idx:
        raise InputError(
            "the run file has no snapshot, so the radii are unknown", key="snapshots",
            value=0, allowed="a run with at least one snapshot", source=str(run.path),
        )
    return np.asarray(run.snapshot(idx[0])["radii"], float)


def _gap_fabric(run) -> tuple[float, float]:
    """(a_g, theta_g) of the near-neighbour direction histogram at output 0."""
    if "neighbours_dir" not in run.hist_names or "theta_edges" not in run.hist_names:
        return 0.0, 0.0
    counts = np.asarray(run.hist("neighbours_dir"))[0].astype(float)
    edges = np.asarray(run.hist("theta_edges"), float)
    mid = 0.5 * (edges[1:] + edges[:-1])
    total = counts.sum()
    if total <= 0:
        return 0.0, 0.0
    m = np.sum(counts * np.exp(2j * mid)) / total
    return float(min(2.0 * abs(m), 0.99)), float(0.5 * np.angle(m) % np.pi)


def _tangent_moduli(strain: np.ndarray, stress: np.ndarray, n: int) -> tuple[float, float]:
    """Secant K and G over the first ``n`` intervals (least squares through the start)."""
    de = strain[1 : n + 1] - strain[0]
    ds = stress[1 : n + 1] - stress[0]
    dev = de[:, 0] + de[:, 1]
    deq = np.hypot(0.5 * (de[:, 0] - de[:, 1]), de[:, 2])
    dp = 0.5 * (ds[:, 0] + ds[:, 1])
    dq = np.hypot(0.5 * (ds[:, 0] - ds[:, 1]), ds[:, 2])
    K = float(np.dot(dev, dp) / np.dot(dev, dev)) if np.dot(dev, dev) > 0 else 0.0
    G = float(np.dot(deq, dq) / (2.0 * np.dot(deq, deq))) if np.dot(deq, deq) > 0 else 0.0
    return abs(K), abs(G)


def _check_run(run) -> None:
    """InputError unless ``run`` is a complete biaxial test."""
    status = run.status.value
    if status != "complete":
        why = f" ({run.message})" if run.message else ""
        raise InputError(
            f"the run did not complete{why}; calibration needs a finished run (resume it with "
            "granfab dem run --resume)", key="status", value=status, allowed="complete",
            source=str(run.path),
        )
    try:
        loading = tomllib.loads(run.scene_text).get("loading", {})
    except tomllib.TOMLDecodeError:
        loading = {}
    kind = loading.get("type", SPEC["loading"]["type"].default) if isinstance(
        loading, dict) else None
    if kind not in BIAXIAL_LOADINGS:
        raise InputError(
            "calibration needs a biaxial test (x axial, y lateral)", key="loading.type",
            value=kind, allowed=", ".join(BIAXIAL_LOADINGS), source=str(run.path),
        )


def _friction(run) -> float | None:
    """The scene's ``contact.mu``, or None when the scene does not give a number."""
    try:
        mu = tomllib.loads(run.scene_text).get("contact", {}).get("mu")
    except (tomllib.TOMLDecodeError, KeyError):
        mu = None
    return float(mu) if isinstance(mu, int | float) and not isinstance(mu, bool) else None


def _measure(run_path, window: float, skip: float, compared: Sequence[str]) -> RunMeasures:
    """What one run says over the calibration window (see the module docstring)."""
    with open_run(run_path) as run:
        _check_run(run)
        strain = _series(run, "strain")
        stress = _series(run, "stress")
        eps_a = strain[:, 0] - strain[0, 0]
        fabric = {name: _series(run, name) for name in dict.fromkeys(("Z", "a_c", "theta_c",
                                                                        *compared))}
        omega = _series(run, "omega_n")
        phi = float(_series(run, "solid_fraction")[0])
        lbar = float(_series(run, "mean_branch")[0])
        rho_g = float(_series(run, "gap_rho0")[0])
        radii = _radii(run)
        a_g, theta_g = _gap_fabric(run)
        friction = _friction(run)
    sel = np.flatnonzero(eps_a <= window * (1 + 1e-9))
    if sel.size < 3:
        raise InputError("fewer than 3 output points inside the calibration window",
                         key="window", value=window,
                         allowed=f"a window reaching past the third output ({eps_a[:3]})",
                         source=str(run_path))
    in_skip = (eps_a > skip) & (eps_a <= window)
    omega_n = float(np.median(omega[in_skip])) if in_skip.any() else float(omega[sel[-1]])
    K, G = _tangent_moduli(strain, stress, n=min(3, sel.size - 1))
    return RunMeasures(
        source=str(run_path), strain=strain[sel], stress=stress[sel],
        series={name: v[sel] for name, v in fabric.items()},
        omega_n=float(np.clip(omega_n, 0.0, 1.0)), solid_fraction=phi, mean_branch=lbar,
        gap_rho0=rho_g, R_mean=float(radii.mean()), R2_mean=float(np.mean(radii**2)),
        gap_anisotropy=a_g, gap_direction=theta_g, K=K, G=G, friction=friction,
    )


@dataclass
class _RunWindow:
    """One run as the fit sees it: its card values, the measured path over the window and the
    DEM's changes along it of the compared quantities, with their scales (largest change)."""

    source: str
    params: dict[str, float]
    initial: dict[str, Any]
    path: Any
    changes: dict[str, np.ndarray]
    scales: dict[str, float]
    diagnostics: dict[str, Any]

    @property
    def path_rows(self) -> int:
        """Outputs inside the window (each compared quantity has one residual per output)."""
        return int(next(iter(self.changes.values())).size)

    @classmethod
    def build(cls, m: RunMeasures, values: RunValues, window: float,
              compared: Sequence[str]) -> _RunWindow:
        path = from_series(m.strain - m.strain[0], m.stress, "measured",
                           name="calibration window", source=m.source)
        changes = {q: m.series[q] - m.series[q][0] for q in compared}
        scales = {q: max(np.max(np.abs(c)), 1e-12) for q, c in changes.items()}
        diagnostics = {"window": window, "outputs_in_window": int(m.strain.shape[0]),
                       **values.diagnostics}
        return cls(m.source, dict(values.params), dict(values.initial), path, changes, scales,
                   diagnostics)


def _quality(dem: np.ndarray, model: np.ndarray) -> dict[str, float]:
    """How well a model change follows the DEM's over the window: at its end (absolute and
    relative to the DEM's end change) and as an rms (absolute and over the DEM's largest
    change)."""
    diff = model - dem
    rms = float(np.sqrt(np.mean(diff**2)))
    end = float(dem[-1])
    return {
        "dem_change": end, "model_change": float(model[-1]), "end_error": float(diff[-1]),
        "end_relative_error": float(diff[-1] / abs(end)) if end != 0.0 else math.inf,
        "rms_error": rms, "rms_relative_error": rms / max(float(np.max(np.abs(dem))), 1e-12),
    }


def _bound_warnings(names, x, lower, upper, scale, active, cost, cost_at) -> list[str]:
    """A warning per fitted value that cannot be told from a bound of the fit range: within
    :data:`AT_BOUND` of it, reported active by scipy (``active``: -1 lower, +1 upper), or within
    :data:`NEAR_BOUND` of it with the cost there (``cost_at(x)``) no more than
    :data:`SAME_COST` above the fit's ``cost``."""
    out = []
    for k, (name, v, lo, hi, sc) in enumerate(zip(names, x, lower, upper, scale, strict=True)):
        for bound, side, sign in ((lo, "lower", -1), (hi, "upper", 1)):
            size = max(abs(bound), sc)
            hit = active[k] == sign or abs(v - bound) <= AT_BOUND * size
            if not hit and abs(v - bound) <= NEAR_BOUND * size:
                xb = np.array(x, float)
                xb[k] = bound
                hit = cost_at(xb) <= cost * (1.0 + SAME_COST) + 1e-30
            if hit:
                out.append(
                    f"{name} = {v:.3g} is at its {side} bound {bound:g} (fit range [{lo:g}, "
                    f"{hi:g}]): the fit ran into the limit, so the card is degenerate rather "
                    "than fitted; try another window, law or hold")
    return out


def _miss_warnings(source: str, quality: Mapping[str, Mapping[str, float]],
                   several: bool) -> list[str]:
    out = []
    where = f"{Path(source).name}: " if several else ""
    for q, m in quality.items():
        rel = m["end_relative_error"]
        if not abs(rel) <= END_MISS:
            out.append(
                f"{where}the model misses the DEM's change of {q} at the window end by "
                f"{rel:+.0%} (model {m['model_change']:.4g}, DEM {m['dem_change']:.4g}; more "
                f"than {END_MISS:.0%})")
    return out


def calibrate(
    run_path: str | Path | Sequence[str | Path],
    law: str | type[EvolutionLaw] = DEFAULT_LAW,
    *,
    window: float | None = None,
    skip: float = 5.0e-5,
    fit: bool = True,
    integrator: str = "rk4",
    hold: Mapping[str, float] | None = None,
    max_evaluations: int | None = None,
    **settings: Any,
) -> Calibration:
    """Calibrate ``law`` (one with a calibration plan, :func:`fit_laws`, by name, or a law class
    that has one) on a DEM run file, or jointly on several.

    Args:
        run_path: a complete ``granfab.run/1`` file of a biaxial run (x axial), or a sequence
            of them (fitted jointly: one set of fitted parameters, residuals summed).
        window: axial strain up to which the fit runs; default: the law's plan's (the
            loss/gain laws: 2e-4, where the stress-driven regime ends near 3e-4 on a dense
            sample; 1e-3 for their plastic variants, past their threshold).
        skip: axial strain at the start left out of the omega_n median.
        fit: fit the plan's parameters (else keep the values the plan gives without a fit).
        hold: fitted parameters to hold at given values instead (e.g. ``{"chi_g": 1.9}``
            measured from how fast near pairs close).
        max_evaluations: cap on the least-squares fit's residual evaluations (None: scipy's
            default); a fit stopped by it is reported as not converged.
        settings: the law's own calibration settings, passed to its plan (the loss/gain laws:
            ``bins``; their plastic variants also ``z_cs`` and ``plastic_options``); a setting
            given as None counts as not given.

    Raises:
        InputError: a bad argument, or a run that is not a complete biaxial test.
        UnstableError: the driver cannot follow a run with the fitted parameters.
    """
    from scipy.optimize import least_squares

    from granfab.driver import drive

    plan = law_plan(law, **{k: v for k, v in settings.items() if v is not None})
    if plan is None:
        raise InputError("calibration is defined for these laws", key="law", value=law,
                         allowed=", ".join(fit_laws()))
    if window is None:
        window = plan.window
    if not (0.0 < window < 1.0) or not (0.0 <= skip < window):
        raise InputError("need 0 <= skip < window < 1", key="window", value=window,
                         allowed="0 < window < 1 and 0 <= skip < window")
    paths = [run_path] if isinstance(run_path, str | Path) else list(run_path)
    if not paths:
        raise InputError("no run file given", key="run_path", value=run_path,
                         allowed="one or more run files")
    measures = [_measure(p, window, skip, plan.compared) for p in paths]
    setup = plan.setup(measures)
    runs = [_RunWindow.build(m, v, window, plan.compared)
            for m, v in zip(measures, setup.runs, strict=True)]
    names = plan.fitted
    cls = _law_class(law)
    declared = {p.name: p for p in cls.parameters}
    x0 = np.array([setup.start[n] if fit else runs[0].params[n] for n in names])
    lower = [declared[n].lower for n in names]
    upper = [declared[n].upper for n in names]
    x_scale = [setup.scale[n] for n in names]
    for key, value in (hold or {}).items():
        if key not in names:
            raise InputError("only fitted parameters can be held", key=f"hold.{key}",
                             value=value, allowed=", ".join(names))
        for r in runs:
            r.params[key] = float(value)
    free = [k for k, n in enumerate(names) if n not in (hold or {})]
    fitted = names
    names = tuple(names[k] for k in free)
    x0 = x0[free]

    law_obj = get_law(cls, **plan.options)

    def model(r: _RunWindow, x: np.ndarray) -> list[np.ndarray]:
        trial = dict(r.params, **{n: float(v) for n, v in zip(names, x, strict=True)})
        res = drive(law_obj, r.path, integrator=integrator, params=trial, initial=r.initial,
                    record="all")
        s = res.series()
        return [s[q] - s[q][0] for q in plan.compared]

    failed_trials = 0

    def residuals(x: np.ndarray) -> np.ndarray:
        nonlocal failed_trials
        parts = []
        for r in runs:
            try:
                changes = model(r, x)
            except UnstableError:
                failed_trials += 1
                return np.full(sum(len(plan.compared) * q.path_rows for q in runs), PENALTY)
            parts += [(c - r.changes[q]) / r.scales[q]
                      for q, c in zip(plan.compared, changes, strict=True)]
        return np.concatenate(parts)

    diagnostics: dict[str, Any] = dict(runs[0].diagnostics)
    notes: list[str] = []
    if fit and free:
        sol = least_squares(residuals, x0, bounds=([lower[k] for k in free],
                                                   [upper[k] for k in free]),
                            x_scale=[x_scale[k] for k in free], diff_step=1e-3,
                            max_nfev=max_evaluations)
        x0 = sol.x
        diagnostics.update(fit_cost=float(sol.cost), fit_evaluations=int(sol.nfev),
                           fit_status=int(sol.status), failed_trials=failed_trials)
        if sol.status <= 0:
            notes.append(f"the least-squares fit did not converge (status {sol.status}: "
                         f"{sol.message}) after {sol.nfev} evaluations")
        notes += _bound_warnings(names, x0, [lower[k] for k in free],
                                 [upper[k] for k in free], [x_scale[k] for k in free],
                                 sol.active_mask, float(sol.cost),
                                 lambda xb: 0.5 * float(np.sum(residuals(xb) ** 2)))
    fitted_values = {n: float(v) for n, v in zip(names, x0, strict=True)}
    per_run = []
    for r in runs:
        r.params.update(fitted_values)
        try:
            changes = model(r, x0)
        except UnstableError as exc:
            raise UnstableError(
                f"calibrate: the driver cannot follow {Path(r.source).name} with the fitted "
                f"{', '.join(f'{n} = {v:.4g}' for n, v in fitted_values.items())}: {exc}",
                step=exc.step, method=exc.method) from exc
        quality = {q: _quality(r.changes[q], c)
                   for q, c in zip(plan.compared, changes, strict=True)}
        notes += _miss_warnings(r.source, quality, len(runs) > 1)
        ends = {}
        for q, c in zip(plan.compared, changes, strict=True):
            ends[f"d{q}_dem"] = float(r.changes[q][-1])
            ends[f"d{q}_model"] = float(c[-1])
        per_run.append({"run": r.source, **r.diagnostics, "quality": quality, **ends})
    params = runs[0].params
    first = per_run[0]
    diagnostics.update(
        {n: params[n] for n in fitted},
        **{k: first[k] for q in plan.compared for k in (f"d{q}_dem", f"d{q}_model")},
        quality=first["quality"], warnings=list(notes),
    )
    if len(runs) > 1:
        diagnostics["runs"] = per_run
    return Calibration(cls.name, dict(plan.options), params, runs[0].initial, diagnostics,
                       str(paths[0]), tuple(notes), tuple(str(p) for p in paths),
                       plan.summary or plan.fitted)
