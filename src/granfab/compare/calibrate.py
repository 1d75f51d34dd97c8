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
"""

from __future__ import annotations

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
LAWS = ("loss_gain_2nd", "loss_gain")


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
    window: float = 2.0e-4,
    skip: float = 5.0e-5,
    bins: int = 72,
    fit: bool = True,
    integrator: str = "rk4",
) -> Calibration:
    """Calibrate ``law`` (``loss_gain_2nd`` or ``loss_gain``) on a DEM run file.

    Args:
        run_path: a ``granfab.run/1`` file of a biaxial run (x axial).
        window: axial strain up to which the fit runs (THEORY §8: the stress-driven regime
            ends near 3e-4 on a dense sample).
        skip: axial strain at the start left out of the omega_n median.
        bins: angular bins for ``loss_gain``.
        fit: fit P0 and chi_g (else keep P0 = 1, chi_g = 1).
    """
    from scipy.optimize import least_squares

    from granfab.driver import drive

    if law not in LAWS:
        raise InputError("calibration is defined for these laws", key="law", value=law,
                         allowed=", ".join(LAWS))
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
    if law == "loss_gain":
        options["bins"] = int(bins)
    params = {
        "P0": 1.0, "omega_n": omega_n, "rho_g": max(rho_g, 0.0), "a_g": a_g,
        "theta_g": theta_g, "chi_g": 1.0, "phi": phi, "lbar": lbar,
        "R_mean": float(radii.mean()), "R2_mean": float(np.mean(radii**2)),
        "K": max(K, 1.0), "G": max(G, 1.0),
    }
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
        trial = dict(params, P0=float(x[0]), chi_g=float(x[1]))
        res = drive(law_obj, path, integrator=integrator, params=trial, initial=initial,
                    record="all")
        s = res.series()
        return s["Z"] - s["Z"][0], s["a_c"] - s["a_c"][0]

    def residuals(x: np.ndarray) -> np.ndarray:
        dZ, da = model(x)
        return np.concatenate([(dZ - dZ_dem) / scale_Z, (da - da_dem) / scale_a])

    x0 = np.array([1.0, 1.0])
    diagnostics: dict[str, Any] = {
        "window": window, "outputs_in_window": int(sel.size), "omega_n": omega_n,
        "K": params["K"], "G": params["G"], "rho_g": params["rho_g"], "a_g": a_g,
    }
    if fit:
        sol = least_squares(residuals, x0, bounds=([0.0, 0.0], [20.0, 100.0]),
                            x_scale=[0.5, 1.0], diff_step=1e-3)
        x0 = sol.x
        diagnostics.update(fit_cost=float(sol.cost), fit_evaluations=int(sol.nfev),
                           fit_status=int(sol.status))
    params["P0"], params["chi_g"] = float(x0[0]), float(x0[1])
    dZ, da = model(x0)
    diagnostics.update(
        P0=params["P0"], chi_g=params["chi_g"],
        dZ_dem=float(dZ_dem[-1]), dZ_model=float(dZ[-1]),
        da_c_dem=float(da_dem[-1]), da_c_model=float(da[-1]),
    )
    return Calibration(law, options, params, initial, diagnostics, str(run_path))
