"""A model card from DEM runs: the initial state copied, the microparameters measured or fitted.

What is measured directly on the run:

* initial state: stress, Z, a_c, theta_c at output 0;
* geometry: solid fraction, mean branch length (``mean_branch``), <R> and <R^2> from a snapshot;
* tangential closure: omega_n, the median of the DEM's normal share of the deviator over the
  calibration window, skipping the first ``skip`` of axial strain where tangential forces are
  still building up (a packing prepared without tangential history starts at omega_n = 1);
* gap model: rho_g = ``gap_rho0`` at output 0; a_g, theta_g from the near-neighbour direction
  histogram at output 0;
* stiffness (``direct``): K from dp/d(eps_v) and G from dq/(2 d(eps_q)) over the first outputs.

What is fitted: the effective P(0) of the memoryless-like ``linear`` force-PDF family and the
approach efficiency chi_g, by least squares on the DEM's changes of Z and a_c over the window,
with the law driven along the DEM's *measured* strain and stress (stress_given mode), so the fit
tests the loss/gain scheme and not the stiffness closure. A trial parameter set for which the
driver fails (:class:`~granfab.errors.UnstableError`) scores a large penalty instead of ending
the fit. The fit quality per quantity (window-end error and rms over the window) and warnings
(a parameter at its bound, a fit that did not converge, a window-end miss above
:data:`END_MISS`) are returned so they can be reported, not hidden.

Several runs (``calibrate([run1, run2], ...)``) are fitted jointly: one set of fitted
parameters, the residuals of every run summed, each run driven from its own initial state with
its own measured values; the card carries the first run's initial state and measured values.

Plastic laws (``loss_gain_plastic``, ``loss_gain_plastic_2nd``): beta is fitted with P0 and
chi_g on a longer window (default 1e-3, past the threshold; :data:`DEFAULT_WINDOW`), G0 is the
initial tangent G above, and Z_cs is an input: the early window only fixes beta (Z0 - Z_cs)^2,
so Z_cs must come from a separate critical-state test. ``z_cs=None`` looks the scene's friction
up in :data:`Z_CS_BY_FRICTION` (values measured with this engine, see there) and otherwise
raises.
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
from granfab.laws import available_laws, get_law
from granfab.laws.registry import registered_names

FITTED = ("P0", "chi_g")
PLASTIC_LAWS = ("loss_gain_plastic_2nd", "loss_gain_plastic")
LAWS = ("loss_gain_2nd", "loss_gain", *PLASTIC_LAWS)
#: Axial strain fitted by default, per law: the stress-driven laws hold up to about 3e-4 on a
#: dense sample, the plastic laws need the window past their threshold to see beta at all.
DEFAULT_WINDOW = {"loss_gain_2nd": 2.0e-4, "loss_gain": 2.0e-4,
                  "loss_gain_plastic_2nd": 1.0e-3, "loss_gain_plastic": 1.0e-3}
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
# Fitted parameters: start value, bounds and scale of the least-squares fit (beta's start and
# scale come from the run, see _beta_guess).
_START = {"P0": 1.0, "chi_g": 1.0, "beta": 1.0}
_BOUNDS = {"P0": (0.0, 20.0), "chi_g": (0.0, 100.0), "beta": (0.0, 1.0e7)}
_SCALE = {"P0": 0.5, "chi_g": 1.0}
# Critical-state coordination number (Z = 2 N_c / N_p, rattlers included) by interparticle
# friction, for the default material (k_n/p0 = 1e4, k_t = 0.5 k_n, r ~ U[0.5, 1] r_max, dense
# frictionless preparation). mu = 0.5: mean Z over eps_a in [5e-3, 4e-2] of a 500-disk drained
# biaxial run of granfab_dem at I = 1e-3 (docs/plastic.md gives the scene): 2.656, standard
# deviation 0.063 over 36 outputs (2.653 over [1e-2, 4e-2]). A peer LAMMPS run gave 2.79 for
# the same friction. Z_cs falls with friction
# (Rothenburg & Kruyt 2004); other frictions need a critical-state run and ``z_cs=``.
Z_CS_BY_FRICTION = {0.5: 2.66}


def calibration_laws() -> list[str]:
    """The laws calibration is defined for that the law registry has: those of :data:`LAWS`
    (in that order), then every law that declares its own (``EvolutionLaw.calibration``)."""
    names = set(registered_names())
    own = sorted(n for n, cls in available_laws().items()
                 if getattr(cls, "calibration", None) and n not in LAWS)
    return [n for n in LAWS if n in names] + own


def law_calibration(name: str) -> Callable[..., tuple[str, dict]] | None:
    """The calibration a law declares as ``"module:function"`` (``EvolutionLaw.calibration``),
    imported; None for a law that declares none."""
    cls = available_laws().get(name)
    spec = getattr(cls, "calibration", None) if cls is not None else None
    if not spec:
        return None
    module, _, function = spec.partition(":")
    return getattr(importlib.import_module(module), function)


@dataclass(frozen=True)
class Calibration:
    """The card a calibration produced, with what was measured and how well the fit went.

    ``warnings`` are one-line sentences (also in ``diagnostics["warnings"]``); ``sources`` are
    every run fitted, ``source`` the first (whose initial state and measured values the card
    carries).
    """

    law: str
    options: Mapping[str, Any]
    parameters: Mapping[str, float]
    initial: Mapping[str, Any]
    diagnostics: Mapping[str, Any] = field(default_factory=dict)
    source: str = ""
    warnings: tuple[str, ...] = ()
    sources: tuple[str, ...] = ()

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


@dataclass
class _RunWindow:
    """What calibration takes from one run: measured parameters, the initial state, the
    measured path over the window and the DEM's changes along it."""

    source: str
    params: dict[str, float]
    initial: dict[str, Any]
    path: Any
    dZ_dem: np.ndarray
    da_dem: np.ndarray
    scale_Z: float
    scale_a: float
    beta_guess: float | None
    diagnostics: dict[str, Any]


def _read_window(run_path, law: str, plastic: bool, window: float, skip: float,
                 z_cs: float | None) -> tuple[_RunWindow, float | None]:
    """The calibration data of one run, and its Z_cs (``z_cs`` or the friction table's)."""
    with open_run(run_path) as run:
        _check_run(run)
        strain = _series(run, "strain")
        stress = _series(run, "stress")
        eps_a = strain[:, 0] - strain[0, 0]
        Z = _series(run, "Z")
        a_c = _series(run, "a_c")
        theta_c = _series(run, "theta_c")
        omega = _series(run, "omega_n")
        phi = float(_series(run, "solid_fraction")[0])
        lbar = float(_series(run, "mean_branch")[0])
        rho_g = float(_series(run, "gap_rho0")[0])
        radii = _radii(run)
        a_g, theta_g = _gap_fabric(run)
        if plastic and z_cs is None:
            z_cs = _default_z_cs(run)
    sel = np.flatnonzero(eps_a <= window * (1 + 1e-9))
    if sel.size < 3:
        raise InputError("fewer than 3 output points inside the calibration window",
                         key="window", value=window,
                         allowed=f"a window reaching past the third output ({eps_a[:3]})",
                         source=str(run_path))
    in_skip = (eps_a > skip) & (eps_a <= window)
    omega_n = float(np.median(omega[in_skip])) if in_skip.any() else float(omega[sel[-1]])
    omega_n = float(np.clip(omega_n, 0.0, 1.0))
    K, G = _tangent_moduli(strain, stress, n=min(3, sel.size - 1))
    params = {
        "P0": 1.0, "omega_n": omega_n, "rho_g": max(rho_g, 0.0), "a_g": a_g,
        "theta_g": theta_g, "chi_g": 1.0, "phi": phi, "lbar": lbar,
        "R_mean": float(radii.mean()), "R2_mean": float(np.mean(radii**2)),
        "K": max(K, 1.0), "G": max(G, 1.0),
    }
    diagnostics: dict[str, Any] = {
        "window": window, "outputs_in_window": int(sel.size), "omega_n": omega_n,
        "K": params["K"], "G": params["G"], "rho_g": params["rho_g"], "a_g": a_g,
    }
    beta0 = None
    if plastic:
        params.update(beta=0.0, Z_cs=float(z_cs), G0=params["G"])
        beta0 = _beta_guess(strain[sel], stress[sel], Z[sel], params["G0"], params["Z_cs"])
        diagnostics.update(Z_cs=params["Z_cs"], G0=params["G0"], beta_guess=beta0)
    initial = {"stress": [float(v) for v in stress[0]], "Z": float(Z[0]),
               "a_c": float(a_c[0]), "theta_c": float(theta_c[0])}
    path = from_series(strain[sel] - strain[0], stress[sel], "measured",
                       name="calibration window", source=str(run_path))
    dZ_dem = Z[sel] - Z[0]
    da_dem = a_c[sel] - a_c[0]
    data = _RunWindow(
        str(run_path), params, initial, path, dZ_dem, da_dem,
        max(np.max(np.abs(dZ_dem)), 1e-12), max(np.max(np.abs(da_dem)), 1e-12), beta0,
        diagnostics,
    )
    return data, z_cs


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
    law: str = "loss_gain_2nd",
    *,
    window: float | None = None,
    skip: float = 5.0e-5,
    bins: int = 72,
    fit: bool = True,
    integrator: str = "rk4",
    z_cs: float | None = None,
    plastic_options: Mapping[str, str] | None = None,
    hold: Mapping[str, float] | None = None,
    max_evaluations: int | None = None,
) -> Calibration:
    """Calibrate ``law`` (one of :data:`LAWS`) on a DEM run file, or jointly on several.

    Args:
        run_path: a complete ``granfab.run/1`` file of a biaxial run (x axial), or a sequence
            of them (fitted jointly: one set of fitted parameters, residuals summed).
        window: axial strain up to which the fit runs; default :data:`DEFAULT_WINDOW` of the
            law (2e-4: the stress-driven regime ends near 3e-4 on a dense sample; 1e-3 for the
            plastic laws, past their threshold).
        skip: axial strain at the start left out of the omega_n median.
        bins: angular bins for ``loss_gain`` and ``loss_gain_plastic``.
        fit: fit P0 and chi_g (and beta) (else keep P0 = 1, chi_g = 1, beta = 0).
        z_cs: critical-state Z for the plastic laws (default: :data:`Z_CS_BY_FRICTION` at the
            scene's friction).
        plastic_options: ``plastic_form`` / ``plastic_weight`` options of a plastic law.
        hold: fitted parameters to hold at given values instead (e.g. ``{"chi_g": 1.9}``
            measured from how fast near pairs close).
        max_evaluations: cap on the least-squares fit's residual evaluations (None: scipy's
            default); a fit stopped by it is reported as not converged.

    Raises:
        InputError: a bad argument, or a run that is not a complete biaxial test.
        UnstableError: the driver cannot follow a run with the fitted parameters.
    """
    from scipy.optimize import least_squares

    from granfab.driver import drive

    if law not in LAWS:
        raise InputError("calibration is defined for these laws", key="law", value=law,
                         allowed=", ".join(LAWS))
    plastic = law in PLASTIC_LAWS
    if window is None:
        window = DEFAULT_WINDOW[law]
    if not (0.0 < window < 1.0) or not (0.0 <= skip < window):
        raise InputError("need 0 <= skip < window < 1", key="window", value=window,
                         allowed="0 < window < 1 and 0 <= skip < window")
    if z_cs is not None:
        if not plastic:
            raise InputError("z_cs is a parameter of the plastic laws only", key="z_cs",
                             value=z_cs, allowed=f"no z_cs with {law}; a plastic law: "
                             + ", ".join(PLASTIC_LAWS))
        if isinstance(z_cs, bool) or not (isinstance(z_cs, int | float)
                                           and math.isfinite(z_cs) and z_cs > 0):
            raise InputError("must be a positive number", key="z_cs", value=z_cs,
                             allowed="a critical-state coordination number > 0")
    paths = [run_path] if isinstance(run_path, str | Path) else list(run_path)
    if not paths:
        raise InputError("no run file given", key="run_path", value=run_path,
                         allowed="one or more run files")
    runs: list[_RunWindow] = []
    z_runs = z_cs
    for p in paths:
        data, z_run = _read_window(p, law, plastic, window, skip, z_cs)
        if plastic and z_runs is not None and z_run != z_runs:
            raise InputError("the runs' frictions give different critical-state Z: pass one",
                             key="z_cs", value=None, allowed="a number", source=str(p))
        z_runs = z_run
        runs.append(data)
    options: dict[str, Any] = {"pdf": "linear", "closure": "omega_n", "stiffness": "direct"}
    if law in ("loss_gain", "loss_gain_plastic"):
        options["bins"] = int(bins)
    if plastic_options and not plastic:
        raise InputError("plastic options need a plastic law", key="plastic_options",
                         value=dict(plastic_options), allowed=", ".join(PLASTIC_LAWS))
    options.update(plastic_options or {})
    names = (*FITTED, "beta") if plastic else FITTED
    beta0 = float(np.mean([r.beta_guess for r in runs])) if plastic else 1.0
    x0 = np.array([beta0 if n == "beta" else _START[n] for n in names])
    lower = [_BOUNDS[n][0] for n in names]
    upper = [_BOUNDS[n][1] for n in names]
    x_scale = [max(beta0, 1.0) if n == "beta" else _SCALE[n] for n in names]
    if not fit and plastic:
        x0[2] = 0.0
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

    law_obj = get_law(law, **options)

    def model(r: _RunWindow, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        trial = dict(r.params, **{n: float(v) for n, v in zip(names, x, strict=True)})
        res = drive(law_obj, r.path, integrator=integrator, params=trial, initial=r.initial,
                    record="all")
        s = res.series()
        return s["Z"] - s["Z"][0], s["a_c"] - s["a_c"][0]

    failed_trials = 0

    def residuals(x: np.ndarray) -> np.ndarray:
        nonlocal failed_trials
        parts = []
        for r in runs:
            try:
                dZ, da = model(r, x)
            except UnstableError:
                failed_trials += 1
                return np.full(sum(2 * q.dZ_dem.size for q in runs), PENALTY)
            parts += [(dZ - r.dZ_dem) / r.scale_Z, (da - r.da_dem) / r.scale_a]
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
            dZ, da = model(r, x0)
        except UnstableError as exc:
            raise UnstableError(
                f"calibrate: the driver cannot follow {Path(r.source).name} with the fitted "
                f"{', '.join(f'{n} = {v:.4g}' for n, v in fitted_values.items())}: {exc}",
                step=exc.step, method=exc.method) from exc
        quality = {"Z": _quality(r.dZ_dem, dZ), "a_c": _quality(r.da_dem, da)}
        notes += _miss_warnings(r.source, quality, len(runs) > 1)
        per_run.append({"run": r.source, **r.diagnostics, "quality": quality,
                        "dZ_dem": float(r.dZ_dem[-1]), "dZ_model": float(dZ[-1]),
                        "da_c_dem": float(r.da_dem[-1]), "da_c_model": float(da[-1])})
    params = runs[0].params
    first = per_run[0]
    diagnostics.update(
        {n: params[n] for n in fitted},
        dZ_dem=first["dZ_dem"], dZ_model=first["dZ_model"],
        da_c_dem=first["da_c_dem"], da_c_model=first["da_c_model"],
        quality=first["quality"], warnings=list(notes),
    )
    if len(runs) > 1:
        diagnostics["runs"] = per_run
    return Calibration(law, options, params, runs[0].initial, diagnostics, str(paths[0]),
                       tuple(notes), tuple(str(p) for p in paths))


def _default_z_cs(run) -> float:
    """Z_cs for the run's friction from :data:`Z_CS_BY_FRICTION`, or InputError."""
    try:
        mu = tomllib.loads(run.scene_text).get("contact", {}).get("mu")
    except (tomllib.TOMLDecodeError, KeyError):
        mu = None
    for friction, value in Z_CS_BY_FRICTION.items():
        if isinstance(mu, int | float) and abs(float(mu) - friction) <= 1e-9:
            return value
    raise InputError(
        "no critical-state Z for this friction: pass z_cs (from a critical-state test; the "
        "early window cannot fix it)", key="z_cs", value=None,
        allowed=f"a number, or a scene with contact.mu in {sorted(Z_CS_BY_FRICTION)}",
        source=str(run.path),
    )


def _beta_guess(strain: np.ndarray, stress: np.ndarray, Z: np.ndarray, G0: float,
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
