"""DEM runs as ``loss_gain_cs`` reads them: scene inputs, initial state, series, measurements.

A drained biaxial run file gives, without any fit: the scene's friction ``mu`` and stiffness
number ``kappa``; the state at output 0 (stress, Z, a_c, theta_c, solid fraction); the elastic
moduli ``G0``, ``K0`` (secants over the first ~3e-6 of axial strain, per unit k_n); the normal
share of the deviator ``omega_n`` (mean past 1e-4) and ``omega_e`` in the elastic range
(median over 2e-6 to 2e-5); the measured P(0) of the normal-force PDF at output 0 ``P0``
(``force_p0``); the relative spread of normal-force
increments ``s_f`` (rms over directions of the spread of the increments of persisting contacts,
over the rms of their mean, in the outputs up to 1e-4); the gap density at contact ``rho_g``; the
branch length over the mean diameter ``lbar_d``; and, for a critical-state run, the mean stress
ratio, Z, a_c and solid fraction of its last 40 % of strain.
"""

from __future__ import annotations

import math
import tomllib
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from granfab.compare.bounds import QUANTITIES, validation_bound  # noqa: F401  (re-exported)
from granfab.errors import InputError

CHECK_STRAINS = (2.0e-4, 1.0e-3, 2.0e-3, 1.0e-2)


def tolerance(quantity: str, dem_change: np.ndarray) -> np.ndarray:
    """The error a prediction may have (the validation targets,
    :func:`granfab.compare.bounds.validation_bound`)."""
    return validation_bound(quantity, dem_change)


@dataclass
class FamilyRun:
    """One DEM run as the calibration sees it: scene inputs, series and measurements."""

    name: str
    path: str
    mu: float
    kappa: float
    prep_mu: float
    axial_strain: float
    initial: dict
    series: dict = field(repr=False)
    measured: dict = field(default_factory=dict)

    @property
    def kind(self) -> str:
        """'critical' for a run that goes well past 1e-2, else 'dense' or 'loose'."""
        if self.axial_strain > 1.5e-2:
            return "critical"
        return "dense" if self.prep_mu == 0.0 else "loose"


def read_run(path: str | Path) -> FamilyRun:
    """A drained biaxial run file as a :class:`FamilyRun` (InputError if it is not one)."""
    from granfab_dem.runreader import open_run

    with open_run(path, require_complete=False) as r:
        scene = tomllib.loads(r.scene_text)
        names = ("strain", "stress", "p", "q", "Z", "a_c", "theta_c", "solid_fraction",
                 "omega_n", "mean_branch", "gap_rho0", "a_n", "a_t", "force_p0")
        s = {k: np.asarray(r.series(k), float) for k in names}
        hist = {k: np.asarray(r.hist(k), float) for k in ("dfn_mean_dir", "dfn_std_dir")}
        radii = np.asarray(r.snapshot(r.snapshot_indices[0])["radii"], float)
    load = scene.get("loading", {})
    if load.get("type", "drained_biaxial") != "drained_biaxial":
        raise InputError("not a drained biaxial run", key="loading.type",
                         value=load.get("type"), allowed="drained_biaxial", source=str(path))
    contact = scene.get("contact", {})
    p0 = float(scene.get("prepare", {}).get("pressure", 1.0e5))
    kappa = float(contact["kappa"]) if "kappa" in contact else float(contact["kn"]) / p0
    mu = float(contact.get("mu", 0.5))
    run = FamilyRun(
        name=str(scene.get("name", Path(path).stem)), path=str(path), mu=mu, kappa=kappa,
        prep_mu=float(scene.get("prepare", {}).get("mu", 0.0)),
        axial_strain=float(load.get("axial_strain", 1e-2)),
        initial={"stress": s["stress"][0].tolist(), "Z": float(s["Z"][0]),
                 "a_c": float(s["a_c"][0]), "theta_c": float(s["theta_c"][0]),
                 "phi": float(s["solid_fraction"][0])},
        series=s)
    run.measured = _measure(s, hist, radii, kappa)
    return run


def normal_stiffness(s: dict, kappa: float) -> float:
    """k_n [stress units] of a run: kappa times the mean stress at output 0."""
    return kappa * 0.5 * (s["stress"][0, 0] + s["stress"][0, 1])


def _measure(s: dict, hist: dict, radii: np.ndarray, kappa: float) -> dict:
    """Moduli, omega_n, omega_e, P0, s_f, rho_g and lbar_d of one run (module docstring)."""
    e = s["strain"] - s["strain"][0]
    sg = s["stress"] - s["stress"][0]
    ea = e[:, 0]
    k = int(np.argmax(ea >= 2.5e-6))
    kn = normal_stiffness(s, kappa)
    deq = 0.5 * (e[k, 0] - e[k, 1])
    dev = e[k, 0] + e[k, 1]
    G0 = 0.5 * (sg[k, 0] - sg[k, 1]) / (2.0 * deq) / kn
    K0 = 0.5 * (sg[k, 0] + sg[k, 1]) / dev / kn
    late = ea >= 1e-4
    om = float(np.nanmean(s["omega_n"][late])) if np.any(late) else math.nan
    elastic = (ea >= 2e-6) & (ea <= 2e-5)
    om_e = float(np.nanmedian(s["omega_n"][elastic])) if np.any(elastic) else math.nan
    early = (ea > 0) & (ea <= 1e-4)
    m = hist["dfn_mean_dir"][early]
    sd = hist["dfn_std_dir"][early]
    rm = np.sqrt(np.nanmean(m * m, axis=1))
    rs = np.sqrt(np.nanmean(sd * sd, axis=1))
    ok = rm > 0
    s_f = float(np.nanmedian(rs[ok] / rm[ok])) if np.any(ok) else 0.0
    return {"G0": float(G0), "K0": float(K0), "omega_n": om, "omega_e": om_e,
            "P0": float(s["force_p0"][0]), "s_f": s_f,
            "rho_g": float(s["gap_rho0"][0]),
            "lbar_d": float(s["mean_branch"][0] / (2.0 * radii.mean()))}


def critical_values(run: FamilyRun, start: float = 0.6) -> dict:
    """Mean eta, Z, a_c, phi and p / k_n over the last ``1 - start`` of a critical run's
    strain (k_n = kappa p0, p0 the mean stress at output 0)."""
    s = run.series
    ea = s["strain"][:, 0] - s["strain"][0, 0]
    m = ea >= start * ea.max()
    p_over_kn = float(np.mean(s["p"][m])) / normal_stiffness(s, run.kappa)
    return {"M": float(np.mean(s["q"][m] / s["p"][m])), "Z_cs": float(np.mean(s["Z"][m])),
            "p_over_kn": p_over_kn,
            "a_cs": float(np.mean(s["a_c"][m])), "phi": float(np.mean(s["solid_fraction"][m])),
            "Z_cs_sd": float(np.std(s["Z"][m])), "M_sd": float(np.std(s["q"][m] / s["p"][m]))}


def run_rows(run: FamilyRun, until: float | None = None, every: int = 1):
    """(axial strain from the start, lateral stress) rows of a run, to ``until``."""
    s = run.series
    ea = s["strain"][:, 0] - s["strain"][0, 0]
    sy = s["stress"][:, 1]
    m = ea <= (until if until is not None else np.inf) * (1 + 1e-9)
    idx = np.nonzero(m)[0][::every]
    return idx, ea[idx], sy[idx]


def dem_changes(run: FamilyRun, rows: np.ndarray) -> dict:
    """The DEM's dZ, da_c, eta and eps_v at ``rows`` (changes from output 0)."""
    s = run.series
    e = s["strain"] - s["strain"][0]
    return {"dZ": s["Z"][rows] - s["Z"][0], "da_c": s["a_c"][rows] - s["a_c"][0],
            "eta": s["q"][rows] / s["p"][rows], "eps_v": e[rows, 0] + e[rows, 1]}


def scene_parameters(run: FamilyRun) -> dict:
    """The parameters a run sets by itself: its friction, stiffness and branch length."""
    return {"mu": run.mu, "kappa": run.kappa, "lbar_d": run.measured["lbar_d"]}
