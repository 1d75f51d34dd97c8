"""A model card from a DEM run: the initial state copied, the microparameters measured or fitted.

What is measured directly (THEORY.md §5.4 lists what closes the system):

* initial state: stress, Z, a_c, theta_c at output 0;
* geometry: solid fraction, mean branch length (``mean_branch``), <R> and <R^2> from a snapshot;
* tangential closure: omega_n, the median of the DEM's normal share of the deviator over the
  calibration window, skipping the first ``skip`` of axial strain where tangential forces are
  still building up (a packing prepared without tangential history starts at omega_n = 1,
  THEORY §8 "Pitfalls");
* gap model: rho_g = ``gap_rho0`` at output 0; a_g, theta_g from the near-neighbour direction
  histogram at output 0;
* stiffness (``direct``): K from dp/d(eps_v) and G from dq/(2 d(eps_q)) over the first outputs.

What is fitted: the effective P(0) of the memoryless-like ``linear`` force-PDF family and the
approach efficiency chi_g, by least squares on the DEM's changes of Z and a_c over the window,
with the law driven along the DEM's *measured* strain and stress (stress_given mode), so the fit
tests the loss/gain scheme and not the stiffness closure. THEORY §8 found that this is the form
that holds on a peer DEM (P_eff ≈ 0.67, chi_g ≈ 1.9); the fitted values and residuals are
returned so they can be reported, not hidden.

Plastic laws (``loss_gain_plastic``, ``loss_gain_plastic_2nd``, THEORY §8.1): beta is fitted
with P0 and chi_g on a longer window (default 1e-3, past the threshold), G0 is the initial
tangent G above, and Z_cs is an input: the early window only fixes beta (Z0 - Z_cs)^2, so Z_cs
must come from a separate critical-state test. ``z_cs=None`` looks the scene's friction up in
:data:`Z_CS_BY_FRICTION` (values measured with this engine, see there) and otherwise raises.
"""

from __future__ import annotations

import tomllib
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from granfab_dem.atomic import atomic_write_text
from granfab_dem.loadpath import from_series
from granfab_dem.runfile import open_run

from granfab.config import card_text, loads_card
from granfab.errors import InputError
from granfab.laws import get_law

FITTED = ("P0", "chi_g")
PLASTIC_LAWS = ("loss_gain_plastic_2nd", "loss_gain_plastic")
LAWS = ("loss_gain_2nd", "loss_gain", *PLASTIC_LAWS)
# Critical-state coordination number (Z = 2 N_c / N_p, rattlers included) by interparticle
# friction, for the default material (k_n/p0 = 1e4, k_t = 0.5 k_n, r ~ U[0.5, 1] r_max, dense
# frictionless preparation). mu = 0.5: mean Z over eps_a in [5e-3, 4e-2] of a 500-disk drained
# biaxial run of granfab_dem at I = 1e-3 (docs/plastic.md gives the scene): 2.656, standard
# deviation 0.063 over 36 outputs (2.653 over [1e-2, 4e-2]). The
# peer LAMMPS run of THEORY §8.1 gave 2.79 for the same friction. Z_cs falls with friction
# (Rothenburg & Kruyt 2004); other frictions need a critical-state run and ``z_cs=``.
Z_CS_BY_FRICTION = {0.5: 2.66}


@dataclass(frozen=True)
class Calibration:
    """The card a calibration produced, with what was measured and how well the fit went."""

    law: str
    options: Mapping[str, Any]
    parameters: Mapping[str, float]
    initial: Mapping[str, Any]
    diagnostics: Mapping[str, Any] = field(default_factory=dict)
    source: str = ""

    @property
    def text(self) -> str:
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


def calibrate(
    run_path: str | Path,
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
) -> Calibration:
    """Calibrate ``law`` (one of :data:`LAWS`) on a DEM run file.

    Args:
        run_path: a ``granfab.run/1`` file of a biaxial run (x axial).
        window: axial strain up to which the fit runs; default 2e-4 (THEORY §8: the
            stress-driven regime ends near 3e-4 on a dense sample), 1e-3 for plastic laws.
        skip: axial strain at the start left out of the omega_n median.
        bins: angular bins for ``loss_gain`` and ``loss_gain_plastic``.
        fit: fit P0 and chi_g (and beta) (else keep P0 = 1, chi_g = 1, beta = 0).
        z_cs: critical-state Z for the plastic laws (default: :data:`Z_CS_BY_FRICTION` at the
            scene's friction).
        plastic_options: ``plastic_form`` / ``plastic_weight`` options of a plastic law.
        hold: fitted parameters to hold at given values instead (e.g. ``{"chi_g": 1.9}``
            measured from how fast near pairs close, THEORY §8).
    """
    from scipy.optimize import least_squares

    from granfab.driver import drive

    if law not in LAWS:
        raise InputError("calibration is defined for these laws", key="law", value=law,
                         allowed=", ".join(LAWS))
    plastic = law in PLASTIC_LAWS
    if window is None:
        window = 1.0e-3 if plastic else 2.0e-4
    if not (0.0 < window < 1.0) or not (0.0 <= skip < window):
        raise InputError("need 0 <= skip < window < 1", key="window", value=window,
                         allowed="0 < window < 1 and 0 <= skip < window")
    with open_run(run_path) as run:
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
    options: dict[str, Any] = {"pdf": "linear", "closure": "omega_n", "stiffness": "direct"}
    if law in ("loss_gain", "loss_gain_plastic"):
        options["bins"] = int(bins)
    if plastic_options and not plastic:
        raise InputError("plastic options need a plastic law", key="plastic_options",
                         value=dict(plastic_options), allowed=", ".join(PLASTIC_LAWS))
    options.update(plastic_options or {})
    params = {
        "P0": 1.0, "omega_n": omega_n, "rho_g": max(rho_g, 0.0), "a_g": a_g,
        "theta_g": theta_g, "chi_g": 1.0, "phi": phi, "lbar": lbar,
        "R_mean": float(radii.mean()), "R2_mean": float(np.mean(radii**2)),
        "K": max(K, 1.0), "G": max(G, 1.0),
    }
    names = FITTED
    if plastic:
        params.update(beta=0.0, Z_cs=float(z_cs), G0=params["G"])
        names = (*FITTED, "beta")
    initial = {"stress": [float(v) for v in stress[0]], "Z": float(Z[0]),
               "a_c": float(a_c[0]), "theta_c": float(theta_c[0])}
    path = from_series(strain[sel] - strain[0], stress[sel], "measured",
                       name="calibration window", source=str(run_path))
    dZ_dem = Z[sel] - Z[0]
    da_dem = a_c[sel] - a_c[0]
    scale_Z = max(np.max(np.abs(dZ_dem)), 1e-12)
    scale_a = max(np.max(np.abs(da_dem)), 1e-12)

    law_obj = get_law(law, **options)

    def model(x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        trial = dict(params, **{n: float(v) for n, v in zip(names, x, strict=True)})
        res = drive(law_obj, path, integrator=integrator, params=trial, initial=initial,
                    record="all")
        s = res.series()
        return s["Z"] - s["Z"][0], s["a_c"] - s["a_c"][0]

    def residuals(x: np.ndarray) -> np.ndarray:
        dZ, da = model(x)
        return np.concatenate([(dZ - dZ_dem) / scale_Z, (da - da_dem) / scale_a])

    x0 = np.array([1.0, 1.0])
    lower, upper, x_scale = [0.0, 0.0], [20.0, 100.0], [0.5, 1.0]
    diagnostics: dict[str, Any] = {
        "window": window, "outputs_in_window": int(sel.size), "omega_n": omega_n,
        "K": params["K"], "G": params["G"], "rho_g": params["rho_g"], "a_g": a_g,
    }
    if plastic:
        beta0 = _beta_guess(strain[sel], stress[sel], Z[sel], params["G0"], params["Z_cs"])
        x0 = np.array([1.0, 1.0, beta0])
        lower, upper, x_scale = [*lower, 0.0], [*upper, 1.0e7], [*x_scale, max(beta0, 1.0)]
        diagnostics.update(Z_cs=params["Z_cs"], G0=params["G0"], beta_guess=beta0)
    if not fit and plastic:
        x0[2] = 0.0
    for key, value in (hold or {}).items():
        if key not in names:
            raise InputError("only fitted parameters can be held", key=f"hold.{key}",
                             value=value, allowed=", ".join(names))
        params[key] = float(value)
    free = [k for k, n in enumerate(names) if n not in (hold or {})]
    fitted = names
    names = tuple(names[k] for k in free)
    x0 = x0[free]
    if fit and free:
        sol = least_squares(residuals, x0, bounds=([lower[k] for k in free],
                                                   [upper[k] for k in free]),
                            x_scale=[x_scale[k] for k in free], diff_step=1e-3)
        x0 = sol.x
        diagnostics.update(fit_cost=float(sol.cost), fit_evaluations=int(sol.nfev),
                           fit_status=int(sol.status))
    params.update({n: float(v) for n, v in zip(names, x0, strict=True)})
    dZ, da = model(x0)
    diagnostics.update(
        {n: params[n] for n in fitted},
        dZ_dem=float(dZ_dem[-1]), dZ_model=float(dZ[-1]),
        da_c_dem=float(da_dem[-1]), da_c_model=float(da[-1]),
    )
    return Calibration(law, options, params, initial, diagnostics, str(run_path))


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
        "early window cannot fix it, THEORY §8.1)", key="z_cs", value=None,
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
