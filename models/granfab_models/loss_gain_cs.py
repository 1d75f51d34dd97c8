"""``loss_gain_cs``: a strain-driven law whose stress comes from the contact network and whose
network evolves by contact loss, gain and plastic relaxation towards the critical state.

State (after the six kinematic slots): ``Z``, the fabric pair ``a_c_x = a_c cos 2 theta_c``,
``a_c_y = a_c sin 2 theta_c``, the solid fraction ``phi``, the contact stiffness ``k_n`` (fixed:
``kappa`` times the initial mean stress, so a card is the same in any unit system), the stress
ratio ``r_in`` (x, y) the loading started from (fixed) and the normal share ``omega`` of the
deviator.

* **Stress** (:mod:`granfab_models._cs_stress`): elasticity with ``G, K ~ k_n (Z - z)``,
  bounding-surface plasticity with a peak and a dilatancy set by the state parameter
  ``psi = phi_cs - phi`` (Li & Dafalias 2012), and a critical state ``eta = M``.
* **Structure.** The stress rate just computed drives the second-order loss/gain law
  (``loss_gain_2nd``'s kernel, stress given): losses where the normal force a direction carries
  falls, with the measured spread of force increments ``s_f`` (integrated over direction by
  :mod:`granfab_models._scatter_moments`); gains from the near-neighbour gaps approached by the
  strain. On top, the plastic shear strain ``L`` relaxes the network towards
  its critical state, paced by ``d gamma = (kappa / 1e4)^a_beta L`` (elastic strain ranges scale
  with ``p / k_n``, so a plastic strain normalised by it transfers across stiffness levels)::

      dZ   += -beta (Z - Z_cs) |Z - Z_cs| d gamma = dZ_r
      da_c += beta_a (a_cs n - a_c) d gamma          (a_c as the Cartesian pair, n the unit
                                                      deviatoric strain rate in that pair)
      da_c += a_r |dZ_r| n / Z                       (the relaxation's contacts go from the
                                                      minor direction, come along the major)

  The share of the deviator the normal forces carry (it sets how fast the minor direction's
  normal force falls, so how fast contacts are lost there) moves with the same plastic strain
  from its elastic value ``omega_e`` (about 2/3 for ``k_t = k_n / 2``, measured) to ``omega_n``
  (0.8-0.94, measured on the family past 1e-4): sliding contacts hand their share of the deviator
  to the normal forces::

      d omega = b_omega (omega_n - omega) d gamma        (omega = omega_n throughout if b_omega = 0)

* **Solid fraction** ``d phi = phi d eps_v``.

Every parameter is dimensionless. ``mu`` and ``kappa`` are the scene's (a card driven along a run
takes them, with the initial state, from the run file: :meth:`LossGainCSLaw.run_inputs`); the
material's functions of friction (``M``, ``phi_cs``, ``Z_cs``, ...) are tables in the card
(``[tables]``, see docs/validation.md), interpolated at the scene's ``mu``.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any

import numpy as np
from numba import njit

from granfab.errors import InputError
from granfab.laws import EvolutionLaw, Parameter, Variable, allocation_free
from granfab_models import _cs_stress as cs
from granfab_models import _lossgain_core as core
from granfab_models._lossgain_core import (
    I_CHIG,
    I_LBAR,
    I_OMEGA,
    I_P0,
    I_R2MEAN,
    I_RHOG,
    I_RMEAN,
    I_SF,
    I_XMAX,
    T_BINS,
    T_CLOSURE,
    T_FLAGS,
    T_PDF,
    T_STIFF,
    Closure,
    Flag,
    Pdf,
    Stiffness,
    fabric_stress_outputs,
)
from granfab_models.cs_runs import read_run, scene_parameters
from granfab_models.loss_gain_2nd import _rate_values

N_FAMILY = core.N_PARAMETERS + len(core.TAIL)  # the loss/gain block the family kernel reads

PARAMETERS = (
    # the scene (taken from a run file when driven along one)
    Parameter("mu", 0.5, "-", 0.0, 5.0, "interparticle friction during loading"),
    Parameter("kappa", 1.0e4, "-", 1.0, 1.0e9, "stiffness number k_n / p0"),
    # elasticity
    Parameter("gG", 0.1, "-", 0.0, 10.0, "G / k_n per unit of Z above zG"),
    Parameter("zG", 0.0, "-", -10.0, 6.0, "coordination at which G vanishes"),
    Parameter("gK", 0.2, "-", 0.0, 10.0, "K / k_n per unit of Z above zK"),
    Parameter("zK", 0.0, "-", -10.0, 6.0, "coordination at which K vanishes"),
    # critical state and plasticity
    Parameter("M", 0.4, "-", 1e-3, 0.99, "critical-state stress ratio q/p"),
    Parameter("phi_cs", 0.83, "-", 0.1, 0.99, "critical-state solid fraction as p/k_n -> 0"),
    Parameter("c_phi", 3.0, "-", 0.0, 1.0e3, "phi_cs grows as (1 + c_phi p/k_n)"),
    Parameter("h0", 1.0, "-", 1e-6, 1.0e6, "plastic modulus coefficient (K_p = G h ...)"),
    Parameter("a_h", 0.0, "-", -2.0, 2.0, "h grows as (kappa / 1e4)^a_h"),
    Parameter("m_h", 1.0, "-", 0.2, 5.0, "K_p ~ |M_b - r.n|^m_h: slower approach above 1"),
    Parameter("k_h", 1.0, "-", 0.0, 5.0, "K_p ~ 1 / ((r - r_in).n)^k_h: elastic longer above 1"),
    Parameter("n_b", 10.0, "-", 0.0, 1.0e3, "looser than critical: M_b = M exp(-n_b psi)"),
    Parameter("n_p", 1.0, "-", 0.0, 1.0e3, "denser than critical (peak): M_b = M exp(-n_p psi)"),
    Parameter("n_d", 10.0, "-", 0.0, 1.0e3, "denser than critical: dilation from M_d = "
              "M exp(n_d psi)"),
    Parameter("n_dl", 0.0, "-", 0.0, 1.0e3, "looser than critical: M_d = M exp(n_dl psi)"),
    Parameter("A_d", 1.0, "-", 0.0, 100.0, "dilatancy D = A_d (M_d - r.n)"),
    Parameter("a_p", 0.0, "-", -2.0, 2.0, "the peak exponent is n_p (kappa / 1e4)^a_p"),
    Parameter("n_z", 0.0, "-", 0.0, 100.0, "the peak grows as exp(n_z (kappa / 1e4)^a_p "
              "<Z - Z_cs>): the contacts beyond critical"),
    Parameter("a_dl", 0.0, "-", -2.0, 2.0, "the loose side's dilatancy exponent is "
              "n_dl (kappa / 1e4)^a_dl"),
    # the loss/gain engine of the structure
    Parameter("P0", 0.6, "-", 0.0, 20.0, "P(0) of the normal-force PDF (C_P = P0 x)"),
    Parameter("omega_n", 0.85, "-", 0.0, 1.0, "normal share of the deviator (in plastic flow, "
              "when b_omega > 0)"),
    Parameter("s_f", 0.0, "-", 0.0, 100.0, "spread of normal-force increments / their mean"),
    Parameter("rho_g", 1.0, "-", 0.0, 1.0e4, "near-neighbour gap density at contact x dbar"),
    Parameter("chi_g", 1.0, "-", 0.0, 100.0, "approach efficiency of near pairs"),
    Parameter("lbar_d", 1.0, "-", 0.1, 10.0, "mean branch length / mean diameter"),
    # plastic relaxation of the network towards its critical state
    Parameter("Z_cs", 2.7, "-", 0.0, 6.0, "critical-state coordination number"),
    Parameter("a_cs", 0.3, "-", 0.0, 0.99, "critical-state fabric anisotropy"),
    Parameter("beta", 10.0, "-", 0.0, 1.0e8, "rate of the Z relaxation per unit d gamma"),
    Parameter("a_beta", 0.0, "-", -2.0, 2.0, "d gamma = (kappa / 1e4)^a_beta |de^p|"),
    Parameter("beta_a", 10.0, "-", 0.0, 1.0e8, "rate of the fabric relaxation per d gamma"),
    # the normal share of the deviator, from its elastic value to its critical one
    Parameter("omega_e", 0.85, "-", 0.0, 1.0, "normal share of the deviator in the elastic "
              "range (the start, when b_omega > 0)"),
    Parameter("b_omega", 0.0, "-", 0.0, 1.0e8, "d omega = b_omega (omega_n - omega) d gamma; "
              "0: omega = omega_n throughout"),
    Parameter("a_r", 0.0, "-", 0.0, 2.0, "the Z relaxation removes contacts from the minor "
              "direction (adds them along the major): da_c = a_r |dZ_r| n / Z"),
)
_J = {p.name: N_FAMILY + k for k, p in enumerate(PARAMETERS)}
J_MU, J_KAPPA, J_GG = _J["mu"], _J["kappa"], _J["gG"]
J_ZCS, J_ACS, J_BETA, J_ABETA, J_BETAA = (_J[k] for k in ("Z_cs", "a_cs", "beta", "a_beta",
                                                          "beta_a"))
J_OMEGA_E, J_BOMEGA, J_AR = _J["omega_e"], _J["b_omega"], _J["a_r"]
Y_OMEGA = 13  # the state slot of the normal share omega (after r_in)
S0 = J_GG  # the stress model's parameters start here, in _cs_stress's slot order
_STRESS_ORDER = ("gG", "zG", "gK", "zK", "M", "phi_cs", "c_phi", "h0", "a_h", "m_h", "k_h", "n_b",
                 "n_p", "n_d", "n_dl", "A_d", "a_p", "n_z", "a_dl")
assert [_J[k] - S0 for k in _STRESS_ORDER] == list(range(cs.N_STRESS - 2))
_OK = core._OK


@njit(cache=True, error_model="numpy", inline="always")
def _stress_params(params):
    """The stress model's parameter tuple in _cs_stress's slot order (kappa and Z_cs last)."""
    return (params[S0], params[S0 + 1], params[S0 + 2], params[S0 + 3], params[S0 + 4],
            params[S0 + 5], params[S0 + 6], params[S0 + 7], params[S0 + 8], params[S0 + 9],
            params[S0 + 10], params[S0 + 11], params[S0 + 12], params[S0 + 13],
            params[S0 + 14], params[S0 + 15], params[S0 + 16], params[S0 + 17],
            params[S0 + 18], params[J_KAPPA], params[J_ZCS])


@njit(cache=True, error_model="numpy", inline="always")
def _family_tuple(params, omega, eta_cap):
    """The loss/gain block as the tuple the family core reads, with the state's normal share
    ``omega`` in omega_n's slot, capped so that the direction of the minor stress keeps a
    positive normal force (2 omega eta < 1)."""
    om = min(omega, eta_cap)
    return (params[0], params[1], params[2], params[3], params[4], params[5], params[6], om,
            params[8], params[9], params[10], params[11], params[12], params[13], params[14],
            params[15], params[16], params[17], params[18], params[19], params[20], params[21],
            params[22], params[23], params[24], params[25], params[26], params[27], params[28],
            params[29])


@njit(cache=True, error_model="numpy", inline="always")
def _rates(params, y, de0, de1, de2, ds0, ds1, ds2, stress_given):
    """(status, dsxx, dsyy, dsxy, dZ, dax, day, dphi, domega) per unit pseudo-time."""
    q = _stress_params(params)
    if stress_given:
        st, L = cs.plastic_rate_given(q, y, de0, de1, de2, ds0, ds1, ds2)
    else:
        st, ds0, ds1, ds2, L = cs.stress_rate(q, y, de0, de1, de2)
    if st != _OK:
        return st, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0
    p = 0.5 * (y[3] + y[4])
    eta = math.hypot(0.5 * (y[3] - y[4]), y[5]) / p
    cap = 0.49 / eta if eta > 0.0 else 1.0
    st, s0, s1, s2, dZ, dax, day = _rate_values(
        _family_tuple(params, y[Y_OMEGA], cap), (y[0], y[1], y[2]), (y[3], y[4], y[5]),
        (y[6], y[7], y[8]), (de0, de1, de2), (ds0, ds1, ds2), True)
    if st != _OK:
        return st, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0
    dom = 0.0
    if L > 0.0:
        dg = L * (params[J_KAPPA] * (1.0 / cs.KAPPA_REF)) ** params[J_ABETA]
        x = y[6] - params[J_ZCS]
        dZr = params[J_BETA] * x * abs(x) * dg
        dZ -= dZr
        ed = 0.5 * (de0 - de1)
        en = math.hypot(ed, de2)
        acs = params[J_ACS]
        ba = params[J_BETAA] * dg
        dax += ba * (acs * ed / en - y[7])
        day += ba * (acs * de2 / en - y[8])
        ar = params[J_AR]
        if ar != 0.0:
            g = ar * abs(dZr) / (y[6] * en)
            dax += g * ed
            day += g * de2
        dom = params[J_BOMEGA] * (params[I_OMEGA] - y[Y_OMEGA]) * dg
    return _OK, s0, s1, s2, dZ, dax, day, y[9] * (de0 + de1), dom


@allocation_free
@njit(cache=True, error_model="numpy")
def cs_rate(params, y, deps, dsig, stress_given, out):
    """dy/ds of ``loss_gain_cs`` (module docstring); returns a LawStatus code."""
    de0 = deps[0]
    de1 = deps[1]
    de2 = deps[2]
    st, s0, s1, s2, dZ, dax, day, dphi, dom = _rates(params, y, de0, de1, de2, dsig[0],
                                                     dsig[1], dsig[2], stress_given)
    out[0] = de0
    out[1] = de1
    out[2] = de2
    out[3] = s0
    out[4] = s1
    out[5] = s2
    out[6] = dZ
    out[7] = dax
    out[8] = day
    out[9] = dphi
    out[10] = 0.0
    out[11] = 0.0
    out[12] = 0.0
    out[13] = dom
    if st == _OK and not (math.isfinite(s0) and math.isfinite(s1) and math.isfinite(s2)
                          and math.isfinite(dZ) and math.isfinite(dax) and math.isfinite(day)
                          and math.isfinite(dphi) and math.isfinite(dom)):
        return core._NON_FINITE
    return st


@allocation_free
@njit(cache=True, error_model="numpy")
def cs_tangent(params, y, deps, D):
    """The elastoplastic tangent for strain rates along ``deps`` (exact for that direction)."""
    return cs.tangent_values(_stress_params(params), y, deps[0], deps[1], deps[2], D)


@njit(cache=True, error_model="numpy")
def cs_outputs(params, y, out):
    """(Z, a_c, theta_c, p, q, eta) for the driver's compiled stop events."""
    return fabric_stress_outputs(y, y[6], y[7], y[8], out)


def _family_block(v: Mapping[str, float]) -> np.ndarray:
    """The 30 numbers the loss/gain kernel reads, from this law's dimensionless parameters:
    the 'linear' PDF with P0, the omega_n closure, losses and gains on, lengths in units of the
    mean radius (the kernel only uses lbar / dbar)."""
    b = np.array([p.default for p in core.PARAMETERS] + [0.0] * len(core.TAIL))
    b[I_P0] = v["P0"]
    b[I_OMEGA] = v["omega_n"]
    b[I_SF] = v["s_f"]
    b[I_RHOG] = v["rho_g"]
    b[I_CHIG] = v["chi_g"]
    b[I_RMEAN] = 1.0
    b[I_LBAR] = 2.0 * v["lbar_d"]
    b[I_R2MEAN] = 1.0
    b[I_XMAX] = 1.0
    b[T_BINS] = 0.0
    b[T_PDF] = float(Pdf.LINEAR)
    b[T_CLOSURE] = float(Closure.OMEGA_N)
    b[T_STIFF] = float(Stiffness.DIRECT)
    b[T_FLAGS] = float(Flag.LOSSES | Flag.GAINS)
    return b


class LossGainCSLaw(EvolutionLaw):
    """Strain-driven: critical-state stress from the network, loss/gain structure (docstring)."""

    name = "loss_gain_cs"
    description = ("strain-driven: critical-state bounding-surface stress with moduli from Z, "
                   "loss/gain structure and plastic relaxation towards the critical state")
    parameters = PARAMETERS
    outputs = (
        Variable("p", "Pa", "mean stress (sxx + syy)/2"),
        Variable("q", "Pa", "deviator radius"),
        Variable("eta", "-", "q/p"),
        Variable("eps_v", "-", "volumetric strain, compression positive"),
        Variable("Z", "-", "coordination number"),
        Variable("a_c", "-", "fabric anisotropy"),
        Variable("theta_c", "rad", "major fabric direction, in [0, pi)"),
        Variable("a_f", "-", "force anisotropy a_n + a_t from the stress-force-fabric relation "
                 "eta = (a_c + a_n + a_t)/2"),
        Variable("phi", "-", "solid fraction"),
        Variable("psi", "-", "state parameter phi_cs - phi (positive: looser than critical)"),
        Variable("G", "Pa", "elastic shear modulus"),
        Variable("K", "Pa", "elastic bulk modulus"),
    )
    output_kernel_names = ("Z", "a_c", "theta_c", "p", "q", "eta")
    status_codes = (core.LossGainStatus, cs.CsStatus)
    parameter_slots = tuple(_J[p.name] for p in PARAMETERS)  # after the loss/gain block
    initial_keys = ("strain", "stress", "Z", "a_c", "theta_c", "phi")
    calibration = "granfab_models.cs_calibration:calibrate_runs"
    # the Z relaxation's pace grows with kappa ** a_beta (15x from kappa = 1e4 to 1e5 with the
    # family card): one RK4 step a path row is then beyond its stability limit near the peak,
    # where the plastic multiplier is largest, and the drive ends in an invalid state
    default_integrator = "adaptive"
    # on family runs (kappa 1e4 and 1e5, dense and loose) the states stay within 1.5e-5 of
    # their scale from an rtol = 1e-8 drive, far inside any validation bound, at a quarter of
    # the rate evaluations of the integrator's own 1e-6
    default_rtol = 1e-4

    @property
    def state_variables(self) -> tuple[Variable, ...]:
        return (
            Variable("Z", "-", "coordination number", 0.0, 12.0),
            Variable("a_c_x", "-", "a_c cos 2 theta_c", -1.0, 1.0),
            Variable("a_c_y", "-", "a_c sin 2 theta_c", -1.0, 1.0),
            Variable("phi", "-", "solid fraction", 0.0, 1.0),
            Variable("k_n", "Pa", "contact stiffness kappa * initial p (fixed)", 0.0, math.inf),
            Variable("r_in_x", "-", "initial (sxx - syy)/2p (fixed)", -1.0, 1.0),
            Variable("r_in_y", "-", "initial sxy/p (fixed)", -1.0, 1.0),
            Variable("omega", "-", "normal share of the deviator (omega_e at the start, "
                     "omega_n with b_omega = 0)", 0.0, 1.0),
        )

    def pack_parameters(self, values: Mapping[str, Any] | None = None,
                        source: str | None = None) -> np.ndarray:
        """The loss/gain block (30 numbers, built from the parameters), then the parameters."""
        own = super().pack_parameters(values, source=source)
        return np.concatenate([_family_block(self.unpack_parameters(own)), own])

    def unpack_parameters(self, params: np.ndarray) -> dict[str, float]:
        tail = params[N_FAMILY:] if len(params) == N_FAMILY + len(PARAMETERS) else params
        return {p.name: float(v) for p, v in zip(PARAMETERS, tail, strict=True)}

    def initial_state(self, params: np.ndarray, initial: Mapping[str, Any]) -> np.ndarray:
        strain = np.asarray(initial.get("strain", [0.0, 0.0, 0.0]), float)
        stress = np.asarray(initial.get("stress", [1.0e5, 1.0e5, 0.0]), float)
        if strain.shape != (3,) or stress.shape != (3,):
            raise InputError("strain and stress are three numbers [xx, yy, xy]",
                             key="initial.stress", value=initial.get("stress"),
                             allowed="[xx, yy, xy]")
        p = 0.5 * (stress[0] + stress[1])
        if not p > 0.0:
            raise InputError("the initial mean stress must be positive (compression)",
                             key="initial.stress", value=stress.tolist(),
                             allowed="sxx + syy > 0")
        Z = float(initial.get("Z", 4.0))
        a_c = float(initial.get("a_c", 0.0))
        th = float(initial.get("theta_c", 0.0))
        phi = float(initial.get("phi", 0.84))
        for key, v, lo, hi in (("Z", Z, 0.0, 12.0), ("a_c", a_c, 0.0, 0.999),
                               ("phi", phi, 0.0, 1.0)):
            if not (lo < v <= hi) and not (key == "a_c" and v == 0.0):
                raise InputError("out of range", key=f"initial.{key}", value=v,
                                 allowed=f"({lo:g}, {hi:g}]")
        kn = params[J_KAPPA] * p
        r_in = (0.5 * (stress[0] - stress[1]) / p, stress[2] / p)
        omega = params[J_OMEGA_E] if params[J_BOMEGA] > 0.0 else params[I_OMEGA]
        return np.array([*strain, *stress, Z, a_c * math.cos(2 * th), a_c * math.sin(2 * th),
                         phi, kn, *r_in, omega])

    def run_inputs(self, run_file: str) -> tuple[dict[str, float], dict[str, Any]]:
        """The scene's friction, stiffness number and branch length, and the state at output 0
        (stress, Z, a_c, theta_c, solid fraction) of a drained biaxial run file."""
        run = read_run(run_file)
        return scene_parameters(run), dict(run.initial)

    @property
    def rate_kernel(self):
        return cs_rate

    @property
    def tangent_kernel(self):
        return cs_tangent

    @property
    def output_kernel(self):
        return cs_outputs

    def derived(self, params: np.ndarray, y: np.ndarray) -> dict[str, np.ndarray]:
        y = np.asarray(y, float)
        params = np.asarray(params, float)
        extra = y.ndim - params.ndim  # (P, n_params) beside (P, K, n_state): broadcast over K
        v = {p.name: params[..., _J[p.name]].reshape(params.shape[:-1] + (1,) * extra)
             for p in PARAMETERS}
        p = 0.5 * (y[..., 3] + y[..., 4])
        q = np.hypot(0.5 * (y[..., 3] - y[..., 4]), y[..., 5])
        Z = y[..., 6]
        a_c = np.hypot(y[..., 7], y[..., 8])
        kn = y[..., 10]
        eta = q / p
        G = kn * v["gG"] * np.maximum(Z - v["zG"], cs.Z_FLOOR)
        K = kn * v["gK"] * np.maximum(Z - v["zK"], cs.Z_FLOOR)
        return {
            "p": p, "q": q, "eta": eta, "eps_v": y[..., 0] + y[..., 1], "Z": Z, "a_c": a_c,
            "theta_c": (0.5 * np.arctan2(y[..., 8], y[..., 7])) % np.pi,
            "a_f": 2.0 * eta - a_c, "phi": y[..., 9],
            "psi": v["phi_cs"] * (1.0 + v["c_phi"] * p / kn) - y[..., 9],
            "G": G, "K": K,
        }

    def range_limit(self, params: np.ndarray, y: np.ndarray, near: float = 0.02) -> str:
        """The end of the law's range at state ``y``, or "": the stress ratio at the bounding
        ratio of the state (a stress-controlled path cannot go past the material's strength),
        or the fabric anisotropy at 1 (the second-order contact density turns negative: the
        contacts of one direction are all gone, which a reversal of monotonic loading brings,
        since the law has no memory of the contacts just lost)."""
        y = np.asarray(y, dtype=float)
        d = self.derived(np.asarray(params, dtype=float), y)
        eta, psi, a_c = float(d["eta"]), float(d["psi"]), float(d["a_c"])
        Mb = cs.bounding_ratio(_stress_params(np.asarray(params, dtype=float)), psi,
                               float(d["Z"]))
        if eta > (1.0 - near) * Mb:
            return (f"the path reached the law's limit eta < M_b = {Mb:.4g} (the strength of "
                    f"this state, psi = {psi:.3g}): eta = {eta:.4g} where the drive stopped; a "
                    "stress path past it lies outside this card's range")
        if a_c > 1.0 - near:
            return (f"the path reached the law's limit a_c < 1 (every contact of one direction "
                    f"lost): a_c = {a_c:.4g} where the drive stopped; reversed loading lies "
                    "outside this law's range")
        return ""

    def explain(self, status: int, params: np.ndarray, y: np.ndarray, deps: np.ndarray) -> str:
        if status == cs.SOFTENING:
            d = self.derived(params, y)
            return (f"law {self.name!r}: the elastoplastic tangent is no longer positive "
                    f"(softening faster than the elastic stiffness at eta = "
                    f"{float(d['eta']):.3f}, psi = {float(d['psi']):.4f}); the strain-driven "
                    "response is not unique here")
        return super().explain(status, params, y, deps)
