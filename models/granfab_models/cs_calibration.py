"""Calibration of ``loss_gain_cs`` on a family of DEM runs of one material.

What is measured, not fitted (:mod:`granfab_models.cs_runs` reads each run):

* the scene inputs ``mu``, ``kappa`` and the initial state (stress, Z, a_c, theta_c, phi);
* the elastic moduli, fitted linearly in Z over the runs' initial secants:
  ``G/k_n = gG (Z - zG)``, ``K/k_n = gK (Z - zK)``;
* ``omega_n`` per friction (the mean of the runs at that friction), its elastic value
  ``omega_e`` (the median over the dense runs: a loose packing starts with too small a deviator
  to measure it), the median P(0) of the normal-force PDF at output 0 ``P0``, the median
  relative spread of normal-force increments ``s_f`` and the median gap density at contact
  ``rho_g``;
* the critical state per friction (and stiffness, where critical runs at several stiffness
  numbers are given) from the ``critical`` runs: ``M``, ``Z_cs``, ``a_cs`` and ``phi_cs``
  (brought to p/k_n -> 0 with ``c_phi = k_n / K_cs``, K_cs the bulk modulus at the mean Z_cs).

What is fitted (robust least squares over every training run at once, errors in units of the
tolerances the validation asks for, Cauchy loss :data:`LOSS`, :data:`FITTED`): the plastic
modulus and its shape (``h0``, ``a_h``, ``m_h``, ``k_h``), the bounding and dilatancy exponents
(``n_b``, ``n_p``, its stiffness exponent ``a_p``, the coordination term ``n_z``, ``n_d``,
``n_dl``), the dilatancy
``A_d``, and the structure's ``chi_g``, ``beta``, ``a_beta``, ``beta_a``, ``b_omega`` and
``a_r``.
:func:`simulate` follows a run's own control (axial strain imposed, lateral stress as measured,
no shear) with the law's kernels in a small compiled RK4 loop, so a fit needs no driver
compilation.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numba import njit

from granfab.errors import InputError
from granfab.paramtables import interpolate_tables
from granfab_models import _cs_stress as cs
from granfab_models import loss_gain_cs as law_module
from granfab_models.cs_runs import (
    CHECK_STRAINS,
    QUANTITIES,
    FamilyRun,
    critical_values,
    dem_changes,
    read_run,
    run_rows,
    scene_parameters,
    tolerance,
)
from granfab_models.loss_gain_cs import LossGainCSLaw

TABLE_COLUMNS = ("M", "phi_cs", "Z_cs", "a_cs", "omega_n")
FITTED = ("h0", "a_h", "m_h", "k_h", "n_b", "n_p", "a_p", "n_z", "n_d", "n_dl", "a_dl",
          "A_d", "chi_g", "beta", "a_beta", "beta_a", "b_omega", "a_r")
FIT_BOUNDS = {"h0": (1e-3, 1e3), "a_h": (-1.0, 1.0), "m_h": (0.3, 4.0), "k_h": (0.05, 4.0),
              "n_b": (0.0, 200.0), "n_p": (0.0, 200.0), "a_p": (-1.5, 1.5), "n_z": (0.0, 5.0),
              "n_d": (0.0, 1000.0), "n_dl": (0.0, 100.0), "a_dl": (-1.5, 1.5),
              "A_d": (0.01, 20.0), "P0": (0.0, 3.0), "chi_g": (0.0, 30.0),
              "beta": (0.0, 1e4), "a_beta": (-1.0, 1.5), "beta_a": (0.0, 1e4),
              "b_omega": (1.0, 1e5), "a_r": (0.0, 2.0)}


# -- the run's own control, followed with the law's kernels (no driver) ------------------------
@njit(cache=True, error_model="numpy")
def _mixed_rate(params, y, a, b, out, D, d, zero):
    """dy/ds with the axial strain rate ``a`` and lateral stress rate ``b`` imposed, no shear
    strain: the lateral strain rate from the law's tangent (three passes, for the direction).
    ``d`` (3) is scratch for the strain rate, ``zero`` (3) the unused stress rate."""
    d[0] = a
    d[1] = -0.5 * a
    d[2] = 0.0
    for _ in range(3):
        st = law_module.cs_tangent(params, y, d, D)
        if st != 0:
            return st
        if D[1, 1] <= 0.0:
            return cs.SOFTENING
        d[1] = (b - D[1, 0] * a) / D[1, 1]
    return law_module.cs_rate(params, y, d, zero, False, out)


@njit(cache=True, error_model="numpy")
def simulate(params, y0, ea, sy, n_sub, Y):
    """Follow rows (axial strain ``ea[k]`` from the start, lateral stress ``sy[k]``) with RK4,
    ``n_sub`` substeps a row; states into ``Y`` (rows, n_state). Returns (status, rows done).
    Every work array is allocated once, before the loop."""
    n = y0.shape[0]
    y = y0.copy()
    Y[0] = y
    k1 = np.empty(n)
    k2 = np.empty(n)
    k3 = np.empty(n)
    k4 = np.empty(n)
    t = np.empty(n)
    D = np.empty((3, 3))
    d = np.empty(3)
    zero = np.zeros(3)
    for r in range(1, ea.shape[0]):
        a = (ea[r] - ea[r - 1]) / n_sub
        b = (sy[r] - sy[r - 1]) / n_sub
        for _ in range(n_sub):
            st = _mixed_rate(params, y, a, b, k1, D, d, zero)
            if st == 0:
                for i in range(n):
                    t[i] = y[i] + 0.5 * k1[i]
                st = _mixed_rate(params, t, a, b, k2, D, d, zero)
            if st == 0:
                for i in range(n):
                    t[i] = y[i] + 0.5 * k2[i]
                st = _mixed_rate(params, t, a, b, k3, D, d, zero)
            if st == 0:
                for i in range(n):
                    t[i] = y[i] + k3[i]
                st = _mixed_rate(params, t, a, b, k4, D, d, zero)
            if st != 0:
                return st, r
            for i in range(n):
                y[i] += (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]) / 6.0
        Y[r] = y
    return 0, ea.shape[0]


def predict(law: LossGainCSLaw, params: np.ndarray, run: FamilyRun, until: float = 1.0e-2,
            n_sub: int = 4) -> dict:
    """Model series along a run's control at the run's rows: (status, rows, and the changes
    dZ, da_c, eta, eps_v as arrays)."""
    idx, ea, sy = run_rows(run, until)
    y0 = law.initial_state(params, run.initial)
    Y = np.full((len(ea), law.n_state), np.nan)
    st, done = simulate(params, y0, ea, sy, n_sub, Y)
    d = law.derived(params, Y)
    return {"status": int(st), "rows": idx, "done": int(done), "eps_a": ea,
            "dZ": d["Z"] - d["Z"][0], "da_c": d["a_c"] - d["a_c"][0], "eta": d["eta"],
            "eps_v": d["eps_v"]}


# -- the family fit -----------------------------------------------------------------------------
FIT_STRAINS = (2e-5, 5e-5, 1e-4, 2e-4, 5e-4, 1e-3, 2e-3, 5e-3, 1e-2)
# the fit's loss on residuals in units of the bounds: Cauchy, log(1 + r^2), grows slowly past a
# bound, so a run the law cannot follow does not drag the others out of theirs (in sample on the
# 60 family runs, before n_z: 470 of 768 checks within the bound, 436 with plain least squares)
LOSS = "cauchy"
FAILED_PENALTY = 20.0  # residual of every point a failed prediction did not reach (tolerances)


@dataclass
class FamilyCard:
    """A calibrated card: tables over friction, scalar parameters, and what backs them."""

    tables: dict  # column name -> list over ``mu``; ``mu`` the abscissa; ``<name>_sd`` spreads
    parameters: dict  # scalar, friction-independent parameters
    ranges: dict  # parameter -> [low, high] the runs covered (the stiffness number)
    uncertainty: dict  # parameter -> standard error of the fit
    quality: dict  # run name -> {quantity: [error / tolerance at CHECK_STRAINS]}
    warnings: list
    runs: list


def _line(x: np.ndarray, y: np.ndarray) -> tuple[float, float]:
    """(slope, intercept at y = 0) of a least-squares line y = slope (x - x0)."""
    A = np.vstack([x, np.ones_like(x)]).T
    (a, b), *_ = np.linalg.lstsq(A, y, rcond=None)
    return float(a), float(-b / a)


def measured_material(runs: list[FamilyRun]) -> tuple[dict, dict, list]:
    """(tables, scalar parameters, warnings) from measurement alone (no fit).

    The tables are over ``mu`` when the critical runs share one stiffness number, else over
    ``mu`` and ``kappa`` (interpolated in log kappa) on the grid of frictions with a critical
    run at every stiffness (:mod:`granfab.paramtables`). ``M`` is the mean over the stiffness
    numbers at each friction: on the reference family it moves by less than its own spread
    from kappa = 1e3 to 1e5, while Z_cs falls by 0.3-0.7."""
    drained = [r for r in runs if r.kind != "critical"]
    if len({round(r.initial["Z"], 6) for r in drained}) < 2:
        raise InputError("the moduli need drained runs of at least two coordinations",
                         key="runs", value=[r.name for r in runs],
                         allowed="dense and loose drained biaxial runs")
    dense = [r for r in drained if r.kind == "dense"] or drained
    crit = {(r.mu, r.kappa): critical_values(r) for r in runs if r.kind == "critical"}
    warnings = []
    Z0 = np.array([r.initial["Z"] for r in drained])
    gG, zG = _line(Z0, np.array([r.measured["G0"] for r in drained]))
    gK, zK = _line(Z0, np.array([r.measured["K0"] for r in drained]))
    kappas = sorted({k for _, k in crit})
    for mu in sorted({r.mu for r in drained} | {m for m, _ in crit}):
        missing = [k for k in kappas if (mu, k) not in crit]
        if missing:
            warnings.append(f"no critical-state run at mu = {mu:g}, kappa = "
                            + ", ".join(f"{k:g}" for k in missing) + ": left out of the tables")
    mus = [m for m in sorted({m for m, _ in crit}) if all((m, k) in crit for k in kappas)]
    points = [(m, k) for m in mus for k in kappas]
    z_cs = [crit[pt]["Z_cs"] for pt in points]
    K_mean = gK * max(float(np.mean(z_cs)) - zK, cs.Z_FLOOR) if z_cs else 1.0
    c_phi = 1.0 / K_mean
    tables: dict[str, list] = {"mu": [m for m, _ in points]}
    if len(kappas) > 1:
        tables["kappa"] = [k for _, k in points]
    for c in TABLE_COLUMNS + tuple(f"{c}_sd" for c in ("M", "Z_cs")):
        tables[c] = []
    for mu, kappa in points:
        c = crit[(mu, kappa)]
        # the stress ratio does not follow the stiffness (within its spread): pooled over kappa
        tables["M"].append(float(np.mean([crit[(mu, k)]["M"] for k in kappas])))
        tables["Z_cs"].append(c["Z_cs"])
        tables["a_cs"].append(c["a_cs"])
        # the law's phi_cs is the line's value as p/k_n -> 0: phi_cs (1 + c_phi p/k_n)
        tables["phi_cs"].append(c["phi"] / (1.0 + c_phi * c["p_over_kn"]))
        om = [r.measured["omega_n"] for r in drained if r.mu == mu and r.kappa == kappa]
        om = om or [r.measured["omega_n"] for r in drained if r.mu == mu]
        tables["omega_n"].append(float(np.mean(om)) if om else 0.85)
        tables["M_sd"].append(c["M_sd"])
        tables["Z_cs_sd"].append(c["Z_cs_sd"])
    tables["over"] = ["mu", "kappa"] if len(kappas) > 1 else "mu"
    if len(kappas) > 1:
        tables["log"] = ["kappa"]
    scalars = {"gG": gG, "zG": zG, "gK": gK, "zK": zK, "c_phi": c_phi,
               "s_f": float(np.median([r.measured["s_f"] for r in drained])),
               "P0": float(np.median([r.measured["P0"] for r in drained])),
               "omega_e": float(np.nanmedian([r.measured["omega_e"] for r in dense])),
               "rho_g": float(np.median([r.measured["rho_g"] for r in drained]))}
    return tables, scalars, warnings


def _params_for(law, run: FamilyRun, tables: dict, scalars: dict, extrapolate=False):
    """The packed parameters for ``run``: its scene, the tables at its friction (and
    stiffness), the scalars."""
    v = dict(scalars)
    v.update(interpolate_tables(tables, {"mu": run.mu, "kappa": run.kappa}, extrapolate))
    v.update(scene_parameters(run))
    return law.pack_parameters(v)


def run_errors(law, params, run: FamilyRun, strains=FIT_STRAINS) -> np.ndarray:
    """(quantities, strains) errors / tolerance of the model along ``run`` (penalty where the
    prediction failed before a strain)."""
    top = max(strains)
    pr = predict(law, params, run, until=top)
    dem = dem_changes(run, pr["rows"])
    out = np.full((len(QUANTITIES), len(strains)), FAILED_PENALTY)
    for j, e in enumerate(strains):
        k = int(np.argmin(np.abs(pr["eps_a"] - e)))
        if abs(pr["eps_a"][k] - e) > 0.35 * e or k >= pr["done"]:
            if k >= pr["done"]:
                continue  # left at the penalty
            out[:, j] = 0.0  # the run has no row near this strain: no information
            continue
        for i, qn in enumerate(QUANTITIES):
            tol = tolerance(qn, np.asarray(dem[qn][k]))
            out[i, j] = (pr[qn][k] - dem[qn][k]) / tol
    return np.nan_to_num(out, nan=FAILED_PENALTY)


GUESS = {"h0": 5.0, "a_h": 0.0, "m_h": 1.0, "k_h": 0.2, "n_b": 46.0, "n_p": 5.0, "a_p": 0.0,
         "n_z": 0.2, "n_d": 300.0, "n_dl": 15.0, "a_dl": 0.0, "A_d": 2.2, "chi_g": 0.01,
         "beta": 1100.0, "a_beta": 1.0, "beta_a": 73.0, "b_omega": 300.0, "a_r": 0.3}
# A fit without a start tries each of these (changes to GUESS) and keeps the lowest robust cost
# on its own runs: the family's cost has (at least) two basins, one where the dense packings'
# resistance comes from the state parameter alone (n_z ~ 0, m_h ~ 1) and one where it comes
# from the contacts beyond critical (n_z ~ 3, m_h ~ 3), and a fit stays in the basin it starts
# in (on half the family: 376 of 768 checks from the first, 519 from the second).
GENERIC_STARTS = ({}, {"n_z": 3.0, "m_h": 3.0})


def fit_family(runs: list[FamilyRun], fitted=FITTED, start: dict | None = None,
               max_nfev: int = 200, verbose: int = 0, loss: str = LOSS) -> FamilyCard:
    """Calibrate one card on ``runs`` (module docstring): measure, then robust least squares
    (``loss``, any of scipy's ``least_squares`` losses; :data:`LOSS` by default) from ``start``
    (a card's parameters), or, without one, from each of :data:`GENERIC_STARTS` (plain least
    squares first), keeping the fit of lowest cost."""
    measured = measured_material(runs)
    if not measured[0]["mu"]:
        raise InputError("the runs hold no critical-state run", key="runs",
                         value=[r.name for r in runs],
                         allowed="at least one run to >= 1.5e-2 of axial strain")
    if start is None:
        fits = [_fit_from(runs, measured, fitted, {**GUESS, **s}, True, max_nfev, verbose, loss)
                for s in GENERIC_STARTS]
        return min(fits, key=lambda f: f[0])[1]
    guess = dict(GUESS)
    guess.update({k: v for k, v in start.items() if k in guess})
    return _fit_from(runs, measured, fitted, guess, False, max_nfev, verbose, loss)[1]


def _fit_from(runs, measured, fitted, guess, plain_first, max_nfev, verbose, loss):
    """(robust cost, :class:`FamilyCard`) of one fit from the parameters ``guess``, with the
    material ``measured`` once for all the fits (:func:`measured_material`); ``plain_first``: a
    plain least-squares pass before the robust one (from a generic guess many runs fail, a flat
    penalty, and a robust loss sees no slope there)."""
    from scipy.optimize import least_squares

    law = LossGainCSLaw()
    tables, scalars, warnings = measured[0], measured[1], list(measured[2])
    drained = [r for r in runs if r.kind != "critical"]
    names = list(fitted)
    if len({r.kappa for r in drained}) < 2:
        fixed = [n for n in ("a_h", "a_p", "a_dl", "a_beta") if n in names]
        names = [n for n in names if n not in fixed]
        if fixed:
            warnings.append(f"one stiffness number only: {', '.join(fixed)} kept at "
                            + ", ".join(f"{guess[n]:g}" for n in fixed))
    lo = np.array([FIT_BOUNDS[n][0] for n in names])
    hi = np.array([FIT_BOUNDS[n][1] for n in names])
    logs = np.array([n in ("h0", "beta", "beta_a", "b_omega") for n in names])

    def unpack(x):
        v = dict(scalars)
        v.update({k: guess[k] for k in guess if k not in names})
        for n, xi, lg in zip(names, x, logs):
            v[n] = float(10 ** xi) if lg else float(xi)
        return v

    def residuals(x):
        v = unpack(x)
        res = [run_errors(law, _params_for(law, r, tables, v), r).ravel() for r in drained]
        return np.concatenate(res)

    x0 = np.array([math.log10(guess[n]) if lg else guess[n] for n, lg in zip(names, logs)])
    lo_x = np.where(logs, np.log10(np.maximum(lo, 1e-12)), lo)
    hi_x = np.where(logs, np.log10(hi), hi)
    x0 = np.clip(x0, lo_x, hi_x)
    if plain_first and loss != "linear":
        x0 = least_squares(residuals, x0, bounds=(lo_x, hi_x), max_nfev=max_nfev,
                           x_scale="jac", diff_step=1e-3, verbose=verbose).x
    sol = least_squares(residuals, x0, bounds=(lo_x, hi_x), max_nfev=max_nfev,
                        x_scale="jac", diff_step=1e-3, verbose=verbose, loss=loss)
    v = unpack(sol.x)
    try:
        J = sol.jac
        cov = np.linalg.pinv(J.T @ J) * (2 * sol.cost / max(1, J.shape[0] - J.shape[1]))
        se = np.sqrt(np.clip(np.diag(cov), 0, None))
    except np.linalg.LinAlgError:
        se = np.full(len(names), np.nan)
    unc = {}
    for n, s_, xi, lg in zip(names, se, sol.x, logs):
        unc[n] = float(10 ** xi * math.log(10) * s_) if lg else float(s_)
        if abs(xi - lo_x[names.index(n)]) < 1e-6 or abs(xi - hi_x[names.index(n)]) < 1e-6:
            warnings.append(f"{n} = {v[n]:.4g} sits at its bound")
    if not sol.success:
        warnings.append(f"the least-squares fit did not converge: {sol.message}")
    quality = {r.name: run_errors(law, _params_for(law, r, tables, v), r,
                                  CHECK_STRAINS).tolist() for r in drained}
    scalars_out = {k: float(v[k]) for k in v if k not in tables}
    kappas = [r.kappa for r in drained]
    ranges = {"kappa": [float(min(kappas)), float(max(kappas))]}
    return float(sol.cost), FamilyCard(tables, scalars_out, ranges, unc, quality, warnings,
                                       [r.name for r in runs])


DEFAULT_INITIAL = {"stress": [1.0e5, 1.0e5, 0.0], "Z": 3.86, "a_c": 0.0, "theta_c": 0.0,
                   "phi": 0.843}


def card_toml(card: FamilyCard, description: str = "") -> str:
    """The card's TOML text: friction tables, scalar parameters (a dense isotropic start of the
    material at mu = 0.5, kappa = 1e4 for driving without a run), and the fit's standard errors
    and quality as comments."""
    from granfab.config import card_text

    params = {"mu": 0.5, "kappa": 1.0e4, **card.parameters}
    text = card_text("loss_gain_cs", parameters=params, initial=DEFAULT_INITIAL,
                     description=description or "loss_gain_cs calibrated on a family of runs",
                     tables=dict(card.tables),
                     ranges=card.ranges)
    lines = ["# Calibrated with granfab_models.cs_calibration.fit_family on "
             f"{len(card.runs)} runs: " + ", ".join(card.runs),
             "# standard errors of the fitted parameters: "
             + ", ".join(f"{k} {v:.3g}" for k, v in card.uncertainty.items())]
    lines += [f"# warning: {w}" for w in card.warnings]
    return "\n".join(lines) + "\n" + text


def calibrate_runs(run_files: list[str], max_nfev: int = 60,
                   start: dict | None = None) -> tuple[str, dict]:
    """The law's calibration from run files (``EvolutionLaw.calibration``): (card TOML, report
    with the parameters, their standard errors, the tables, per-run fit quality in units of the
    tolerances at 2e-4, 1e-3, 2e-3, 1e-2, and warnings). ``start``: parameters the fit starts
    from (a card's ``[parameters]``), else the generic guess."""
    runs = [read_run(f) for f in run_files]
    fc = fit_family(runs, max_nfev=max_nfev, start=start)
    report = {"parameters": fc.parameters, "uncertainty": fc.uncertainty, "tables": fc.tables,
              "quality": fc.quality, "warnings": fc.warnings, "runs": fc.runs}
    return card_toml(fc), report
