"""``loss_gain``: contact loss and gain on an angular grid (docs/theory.md, its finite step).

State (after the six kinematic slots): ``z_0 .. z_{K-1}``, the partial coordination numbers of
K bins of width ``h = pi/K`` covering [0, pi) (pi-periodicity: each contact counted once, by its
normal folded into [0, pi)), bin centres ``theta_k = (k + 1/2) h``. So ``Z = sum_k z_k`` exactly
and ``a_c exp(2i theta_c) = 2 sum_k z_k exp(2i theta_k) / Z`` (midpoint convention: a
second-order start ``z_k = (Z/K)(1 + a_c cos 2(theta_k - theta_c))`` projects back exactly).
With the option ``reservoir = true`` K more slots ``r_k`` follow: recently lost contacts, kept at
gaps below ``reservoir_gap * lbar``, regained first when their direction closes again
(docs/theory.md, "Gain law").

Rate form (what ``rate_kernel`` returns, per unit pseudo-time ``s``):

* losses ``dz_k/ds = -z_k P0(theta_k) <-d ln T(theta_k)/ds>_+`` — the H2 continuum limit of
  ``lambda = C_P(x)``; for the exponential PDF it integrates exactly to ``N ~ T`` in the loss
  sector (memoryless). PDF families whose P(0) is infinite use ``C_P(x_ref)/x_ref``;
* with ``s_f > 0`` the bracket is the Gaussian-scatter form (losses in every direction);
* gains ``dz_k/ds = (h/pi) (1 + a_g cos 2(theta_k - theta_g)) rho_g (lbar/dbar)
  E<chi_g d eps_nn/ds>_+`` (scatter ``s_g``);
* with ``project_second_order = true`` the bin rates are projected onto ``1, cos 2theta,
  sin 2theta`` (the two-variable representation, for comparison).

The finite step (docs/theory.md, "Updates") is ``increment_kernel``
(``lambda = C_P(R^-1(T'/T))`` with the family's mean residual R, the closure's fabric feedback
solved by Newton, and ``INCREMENT_BEYOND_PDF_VALIDITY`` when the shift exceeds ``x_max``);
``max_step_kernel`` tells a driver the largest step keeping ``max x <= x_max``. Kernels never
raise: they return a :class:`~granfab.laws.LawStatus`.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any

import numpy as np
from numba import njit

from granfab.errors import InputError
from granfab.laws import Variable
from granfab_models import _lossgain_core as core
from granfab_models._grid_jacobian import grid_jacobian, grid_tangent
from granfab_models._lossgain_base import LossGainFamily
from granfab_models._lossgain_core import (
    F_GAINS,
    F_LOSSES,
    F_PROJECT,
    F_RESERVOIR,
    FIXED_POINT_ITERATIONS,
    FIXED_POINT_TOL,
    I_CHIG,
    I_RESGAP,
    I_SF,
    I_SG,
    I_XMAX,
    T_BINS,
    T_FLAGS,
    all_finite,
    bin_moments,
    bin_rotation,
    closure_kappa,
    fabric_stress_outputs,
    finite_step_loss,
    gain_bracket,
    gain_weights,
    kinematics,
    loss_bracket,
    newton2,
    normal_deviator,
    normal_deviator_rate,
    p0_direction,
    project_bins,
    rate_p0,
)

_OK = core._OK


@njit(cache=True, error_model="numpy")
def _fabric(y, K):
    """(status, Z, ax, ay) of the bin counts y[6:6+K]."""
    for k in range(K):
        if y[6 + k] < 0.0:
            return core._NEG_DENSITY, 0.0, 0.0, 0.0
    Z, Wx, Wy = bin_moments(y, K)
    if Z <= 0.0:
        return core._NEG_Z, 0.0, 0.0, 0.0
    return _OK, Z, 2.0 * Wx / Z, 2.0 * Wy / Z


@njit(cache=True, error_model="numpy")
def _checked_fabric(y, K):
    """(status, Z, ax, ay) of a grid state after checking that it is finite."""
    if not all_finite(y):
        return core._NON_FINITE, 0.0, 0.0, 0.0
    return _fabric(y, K)


@njit(cache=True, error_model="numpy")
def _loss_pass(params, y, K, p0, stress, normal, normal_rate, depsv, spread, out, write):
    """One pass over the bins: lost rate per bin; returns (status, L, Lx, Ly, sum m^2).

    Tuples of floats: ``stress`` (p, d, sxy), ``normal`` (dn, sxyn: the normal deviator s^n),
    ``normal_rate`` (dp, ddn, dsxyn: the rates of p and s^n). With ``write`` the loss is
    subtracted from out[6+k] (and fed to the reservoir slots).
    """
    p, d, sxy = stress
    dn, sxyn = normal
    dp, ddn, dsxyn = normal_rate
    c, s, cr, sr = bin_rotation(K)
    L = 0.0
    Lx = 0.0
    Ly = 0.0
    m2 = 0.0
    reservoir = (int(params[T_FLAGS]) & F_RESERVOIR) != 0
    for k in range(K):
        z = y[6 + k]
        g = p + 2.0 * (dn * c + sxyn * s)
        if g <= 0.0:
            if z > 0.0:
                return core._NEG_T, 0.0, 0.0, 0.0, 0.0
        else:
            dg = dp + 2.0 * (ddn * c + dsxyn * s)
            m = dg / g - depsv
            m2 += m * m
            if z > 0.0:
                br, _, _ = loss_bracket(m, spread)
                lost = z * p0_direction(params, p0, p, d, sxy, c, s) * br
                L += lost
                Lx += lost * c
                Ly += lost * s
                if write:
                    out[6 + k] -= lost
                    if reservoir:
                        out[6 + K + k] += lost
        c, s = c * cr - s * sr, s * cr + c * sr
    return _OK, L, Lx, Ly, m2


@njit(cache=True, error_model="numpy")
def _static_gains(params, K, deps, v):
    """v[6 + k] = gains of bin k from the static gap population for the strain rate (or step)
    deps (rho_g (lbar/dbar) E<chi_g d eps_nn>_+ times the gap fabric, per bin 1/K)."""
    amp, wc, ws = gain_weights(params)
    chi = params[I_CHIG]
    spread = params[I_SG] * chi * math.sqrt(deps[0] ** 2 + deps[1] ** 2 + 2.0 * deps[2] ** 2)
    depsv = deps[0] + deps[1]
    ded = 0.5 * (deps[0] - deps[1])
    c, s, cr, sr = bin_rotation(K)
    for k in range(K):
        gm, _, _ = gain_bracket(chi * (0.5 * depsv + ded * c + deps[2] * s), spread)
        v[6 + k] = amp * (1.0 + wc * c + ws * s) * gm / K  # bin width / pi = 1/K
        c, s = c * cr - s * sr, s * cr + c * sr


@njit(cache=True, error_model="numpy")
def _fabric_map(params, y, K, p0, stress, fabric, normal, stress_rate, depsv, gains, guess,
                out):
    """Fabric rate implied by a guess (dax, day) of it (the closure feeds it back into the
    driver): returns (status, dax', day', spread).

    Tuples of floats: ``stress`` (p, d, sxy), ``fabric`` (Z, ax, ay), ``normal`` (dn, sxyn,
    c0: the normal deviator and the closure's c0), ``stress_rate`` (dp, dd, dsxy), ``gains``
    (the gained rate's moments G, Gx, Gy), ``guess`` (dax, day).
    """
    p, d, sxy = stress
    Z, ax, ay = fabric
    dn, sxyn, c0 = normal
    dp, dd, dsxy = stress_rate
    Gs, Gx, Gy = gains
    dax, day = guess
    ddn, dsxyn = normal_deviator_rate(params, p, d, sxy, ax, ay, c0, dp, dd, dsxy, dax, day)
    spread = 0.0
    if params[I_SF] > 0.0:
        st, _, _, _, m2 = _loss_pass(params, y, K, 0.0, stress, (dn, sxyn), (dp, ddn, dsxyn),
                                     depsv, 0.0, out, False)
        if st != _OK:
            return st, 0.0, 0.0, 0.0
        spread = params[I_SF] * math.sqrt(m2 / K)
    st, L, Lx, Ly, _ = _loss_pass(params, y, K, p0, stress, (dn, sxyn), (dp, ddn, dsxyn), depsv,
                                  spread, out, False)
    dZ = Gs - L
    return st, (2.0 * (Gx - Lx) - ax * dZ) / Z, (2.0 * (Gy - Ly) - ay * dZ) / Z, spread


@njit(cache=True, error_model="numpy")
def grid_rate(params, y, deps, dsig, stress_given, out):
    """dy/ds of the grid law (see the module docstring). Returns a LawStatus code."""
    K = int(params[T_BINS])
    flags = int(params[T_FLAGS])
    n = y.shape[0]
    st, Z, ax, ay = _checked_fabric(y, K)
    if st != _OK:
        return st
    st, p, d, sxy, dp, dd, dsxy = kinematics(params, y, Z, ax, ay, deps, dsig, stress_given, out)
    if st != _OK:
        return st
    depsv = deps[0] + deps[1]
    ded = 0.5 * (deps[0] - deps[1])
    dexy = deps[2]
    for k in range(6, n):
        out[k] = 0.0
    # gains: static gap population and reservoir (independent of the closure)
    reservoir = (flags & F_RESERVOIR) != 0
    if (flags & F_GAINS) != 0:
        _static_gains(params, K, deps, out)
    if reservoir:
        chi = params[I_CHIG]
        c, s, cr, sr = bin_rotation(K)
        for k in range(K):
            enn = 0.5 * depsv + ded * c + dexy * s
            r = y[6 + K + k]
            if r < 0.0:
                return core._NEG_DENSITY
            rate_r = r * chi / params[I_RESGAP]
            closing = rate_r * max(enn, 0.0)
            out[6 + K + k] = -closing - rate_r * max(-enn, 0.0)
            out[6 + k] += closing
            c, s = c * cr - s * sr, s * cr + c * sr
    Gs, Gx, Gy = bin_moments(out, K)
    if (flags & F_LOSSES) != 0:
        p0 = rate_p0(params)
        dn, sxyn, c0 = normal_deviator(params, p, d, sxy, ax, ay)
        kap = closure_kappa(params)
        scale = (abs(dp) + abs(dd) + abs(dsxy)) / p + abs(depsv) + abs(ded) + abs(dexy)
        dax = 0.0
        day = 0.0
        spread = 0.0
        converged = kap < 0.0  # omega_n closure: no feedback of the fabric on the driver
        if converged and params[I_SF] > 0.0:
            ddn, dsxyn = normal_deviator_rate(params, p, d, sxy, ax, ay, c0, dp, dd, dsxy, 0.0,
                                              0.0)
            st, _, _, _, m2 = _loss_pass(params, y, K, 0.0, (p, d, sxy), (dn, sxyn),
                                         (dp, ddn, dsxyn), depsv, 0.0, out, False)
            if st != _OK:
                return st
            spread = params[I_SF] * math.sqrt(m2 / K)
        stress = (p, d, sxy)
        fabric = (Z, ax, ay)
        normal = (dn, sxyn, c0)
        stress_rate = (dp, dd, dsxy)
        gains = (Gs, Gx, Gy)
        for _ in range(0 if converged else FIXED_POINT_ITERATIONS):
            st, fx, fy, spread = _fabric_map(params, y, K, p0, stress, fabric, normal,
                                             stress_rate, depsv, gains, (dax, day), out)
            if st != _OK:
                return st
            if abs(fx - dax) + abs(fy - day) <= FIXED_POINT_TOL * (scale + abs(fx) + abs(fy)):
                dax = fx
                day = fy
                converged = True
                break
            hh = 1e-7 * (scale + abs(dax) + abs(day)) + 1e-300
            st, gxx, gyx, _ = _fabric_map(params, y, K, p0, stress, fabric, normal, stress_rate,
                                          depsv, gains, (dax + hh, day), out)
            st2, gxy, gyy, _ = _fabric_map(params, y, K, p0, stress, fabric, normal, stress_rate,
                                           depsv, gains, (dax, day + hh), out)
            if st != _OK or st2 != _OK:
                return st if st != _OK else st2
            dax, day = newton2(dax, day, fx, fy, gxx, gyx, gxy, gyy, hh)
        ddn, dsxyn = normal_deviator_rate(params, p, d, sxy, ax, ay, c0, dp, dd, dsxy, dax, day)
        if not converged:
            return core._NOT_CONVERGED
        st, _, _, _, _ = _loss_pass(params, y, K, p0, (p, d, sxy), (dn, sxyn), (dp, ddn, dsxyn),
                                    depsv, spread, out, True)
        if st != _OK:
            return st
    if (flags & F_PROJECT) != 0:
        project_bins(out, K)
    if not all_finite(out):
        return core._NON_FINITE
    return _OK


@njit(cache=True, error_model="numpy")
def grid_outputs(params, y, out):
    """Compiled outputs for the driver's stop events: out = (Z, a_c, theta_c, p, q, eta)."""
    st, Z, ax, ay = _fabric(y, int(params[T_BINS]))
    if st != _OK:
        return st
    return fabric_stress_outputs(y, Z, ax, ay, out)


_project = project_bins  # the name the plastic variant imports


@njit(cache=True, error_model="numpy")
def grid_max_step(params, y, deps, dsig, stress_given):
    """Largest ds with max_theta x(theta) ds <= x_max (x = <-d ln T>_+ rate); inf if none."""
    K = int(params[T_BINS])
    out = np.empty(y.shape[0])
    st = grid_rate(params, y, deps, dsig, stress_given, out)
    if st != _OK:
        return 0.0
    _, Z, ax, ay = _fabric(y, K)
    p = 0.5 * (y[3] + y[4])
    d = 0.5 * (y[3] - y[4])
    sxy = y[5]
    dp = 0.5 * (out[3] + out[4])
    dd = 0.5 * (out[3] - out[4])
    dsxy = out[5]
    dZ, Wx, Wy = bin_moments(out, K)
    dax = (2.0 * Wx - ax * dZ) / Z
    day = (2.0 * Wy - ay * dZ) / Z
    dn, sxyn, c0 = normal_deviator(params, p, d, sxy, ax, ay)
    ddn, dsxyn = normal_deviator_rate(params, p, d, sxy, ax, ay, c0, dp, dd, dsxy, dax, day)
    depsv = deps[0] + deps[1]
    xmax = 0.0
    c, s, cr, sr = bin_rotation(K)
    for k in range(K):
        g = p + 2.0 * (dn * c + sxyn * s)
        if g > 0.0 and y[6 + k] > 0.0:
            m = (dp + 2.0 * (ddn * c + dsxyn * s)) / g - depsv
            xmax = max(xmax, -m)
        c, s = c * cr - s * sr, s * cr + c * sr
    if xmax <= 0.0:
        return math.inf
    return params[I_XMAX] / xmax


@njit(cache=True, error_model="numpy")
def _step_bins(params, y, K, end_normal, de, y_out, ratio_area, gains, fab0):
    """Apply the finite-step loss to the bins given the end-of-step normal-force stress
    ``end_normal`` (p1, dn1, sxyn1: p and the normal deviator s^n at the step's end).

    ``gains[6 + k]`` holds the static gains of bin k, ``y_out`` receives bins (and reservoir).
    Returns (status, max shift u over occupied bins).
    """
    p1, dn1, sxyn1 = end_normal
    flags = int(params[T_FLAGS])
    reservoir = (flags & F_RESERVOIR) != 0
    chi = params[I_CHIG]
    resgap = params[I_RESGAP]
    c, s, cr, sr = bin_rotation(K)
    p = 0.5 * (y[3] + y[4])
    d = 0.5 * (y[3] - y[4])
    sxy = y[5]
    dn0, sxyn0, _ = normal_deviator(params, p, d, sxy, fab0[0], fab0[1])
    umax = 0.0
    do_loss = (flags & F_LOSSES) != 0
    for k in range(K):
        z = y[6 + k]
        lost = 0.0
        if do_loss and z > 0.0:
            g0 = p + 2.0 * (dn0 * c + sxyn0 * s)
            g1 = p1 + 2.0 * (dn1 * c + sxyn1 * s)
            if g0 <= 0.0 or g1 <= 0.0:
                return core._NEG_T, 0.0
            ratio = g1 / g0 * ratio_area
            u, lam, ok = finite_step_loss(params, ratio)
            if not ok:
                return core._NOT_CONVERGED, 0.0
            lam *= p0_direction(params, 1.0, p, d, sxy, c, s)
            if lam > 1.0 + 1e-12:
                return core._LAMBDA, u
            umax = max(umax, u)
            lost = z * min(lam, 1.0)
        enn = 0.5 * (de[0] + de[1]) + 0.5 * (de[0] - de[1]) * c + de[2] * s
        znew = z - lost + gains[6 + k]
        if reservoir:
            r = y[6 + K + k]
            closing = r * (1.0 - math.exp(-chi * max(enn, 0.0) / resgap))
            opening = r * (1.0 - math.exp(-chi * max(-enn, 0.0) / resgap))
            znew += closing
            y_out[6 + K + k] = r - closing - opening + lost
        if znew < 0.0:
            return core._NEG_DENSITY, umax
        y_out[6 + k] = znew
        c, s = c * cr - s * sr, s * cr + c * sr
    return _OK, umax


@njit(cache=True, error_model="numpy")
def _end_fabric_map(params, y, K, flags, end_stress, guess, de, y_out, ratio_area, gains, fab0):
    """Apply the step with an end-of-step fabric guess ``guess`` (ax1, ay1) and the stress
    ``end_stress`` (p1, d1, sxy1) at the step's end; return the fabric it gives: (status, ax',
    ay', largest drop x)."""
    p1, d1, sxy1 = end_stress
    ax1, ay1 = guess
    dn1, sxyn1, _ = normal_deviator(params, p1, d1, sxy1, ax1, ay1)
    st, umax = _step_bins(params, y, K, (p1, dn1, sxyn1), de, y_out, ratio_area, gains, fab0)
    if st != _OK:
        return st, 0.0, 0.0, umax
    if (flags & F_PROJECT) != 0:
        _project_increment(y, y_out, K)
    st, _, nax, nay = _fabric(y_out, K)
    return st, nax, nay, umax


@njit(cache=True, error_model="numpy")
def grid_increment(params, y, deps, dsig, stress_given, ds, y_out):
    """One finite step of size ds (docs/theory.md "Updates", with lambda = C_P(R^-1(T'/T)))."""
    K = int(params[T_BINS])
    flags = int(params[T_FLAGS])
    n = y.shape[0]
    st, Z, ax, ay = _checked_fabric(y, K)
    if st != _OK:
        return st
    rate = np.empty(n)
    st, _, _, _, _, _, _ = kinematics(params, y, Z, ax, ay, deps, dsig, stress_given, rate)
    if st != _OK:
        return st
    for k in range(6):
        y_out[k] = y[k] + ds * rate[k]
    de = np.empty(3)
    for k in range(3):
        de[k] = ds * deps[k]
    p1 = 0.5 * (y_out[3] + y_out[4])
    d1 = 0.5 * (y_out[3] - y_out[4])
    sxy1 = y_out[5]
    if p1 <= 0.0:
        return core._INVALID
    gains = np.zeros(n)
    if (flags & F_GAINS) != 0:
        _static_gains(params, K, de, gains)
    ratio_area = math.exp(-(de[0] + de[1]))
    fab0 = np.array([ax, ay])
    end_stress = (p1, d1, sxy1)
    ax1 = ax
    ay1 = ay
    converged = False
    umax = 0.0
    for _ in range(FIXED_POINT_ITERATIONS):
        st, nax, nay, umax = _end_fabric_map(params, y, K, flags, end_stress, (ax1, ay1), de,
                                             y_out, ratio_area, gains, fab0)
        if st != _OK:
            return st
        if closure_kappa(params) < 0.0:
            converged = True
            break
        change = abs(nax - ax) + abs(nay - ay)  # the step's fabric change sets the scales
        if abs(nax - ax1) + abs(nay - ay1) <= 1e-12 * change + 4e-16 * (1.0 + abs(ax) + abs(ay)):
            converged = True
            break
        hh = max(1e-6 * change, 1e-13)
        st, gxx, gyx, _ = _end_fabric_map(params, y, K, flags, end_stress, (ax1 + hh, ay1), de,
                                          y_out, ratio_area, gains, fab0)
        st2, gxy, gyy, _ = _end_fabric_map(params, y, K, flags, end_stress, (ax1, ay1 + hh), de,
                                           y_out, ratio_area, gains, fab0)
        if st != _OK or st2 != _OK:
            return st if st != _OK else st2
        ax1, ay1 = newton2(ax1, ay1, nax, nay, gxx, gyx, gxy, gyy, hh)
    if converged and closure_kappa(params) >= 0.0:  # leave y_out at the converged fabric
        st, _, _, umax = _end_fabric_map(params, y, K, flags, end_stress, (ax1, ay1), de,
                                         y_out, ratio_area, gains, fab0)
        if st != _OK:
            return st
    if not converged:
        return core._NOT_CONVERGED
    if umax > params[I_XMAX]:
        return core._BEYOND
    if (flags & F_PROJECT) != 0 and ax1 * ax1 + ay1 * ay1 >= 1.0:
        return core._ANISO
    if not all_finite(y_out):
        return core._NON_FINITE
    return _OK


@njit(cache=True, error_model="numpy")
def _project_increment(y, y_out, K):
    """Project the bin increment y_out - y onto the second-order form."""
    for k in range(K):
        y_out[6 + k] -= y[6 + k]
    project_bins(y_out, K)
    for k in range(K):
        y_out[6 + k] += y[6 + k]


class LossGainLaw(LossGainFamily):
    """Contact loss and gain on an angular grid of K bins (docs/theory.md)."""

    name = "loss_gain"
    description = ("contact loss (force PDF, SFF closure) and gain (gap statistics) on an "
                   "angular grid of K bins over [0, pi)")
    option_doc = {
        "bins": "number K of angular bins on [0, pi) (default 72)",
        **LossGainFamily.option_doc,
        "reservoir": "true: recently lost contacts are regained first (default false)",
        "project_second_order": "true: project the bin rates on the 2nd-order form",
    }

    initial_keys = (*LossGainFamily.initial_keys, "reservoir")

    def __init__(self, bins: int = 72, reservoir: bool = False,
                 project_second_order: bool = False, **options: Any) -> None:
        if isinstance(bins, bool) or not isinstance(bins, int) or not 4 <= bins <= 20000:
            raise InputError("number of angular bins", key="options.bins", value=bins,
                             allowed="an integer in [4, 20000]")
        for key, val in (("reservoir", reservoir), ("project_second_order",
                                                    project_second_order)):
            if not isinstance(val, bool):
                raise InputError("must be true or false", key=f"options.{key}", value=val,
                                 allowed="true, false")
        super().__init__(**options)
        self.bins = bins
        self.reservoir = reservoir
        self.project_second_order = project_second_order
        self.options.update(bins=bins, reservoir=reservoir,
                            project_second_order=project_second_order)
        self.flags = self._flags()

    # -- declarations -------------------------------------------------------------------------
    @property
    def state_variables(self) -> tuple[Variable, ...]:
        K = self.bins
        v = tuple(Variable(f"z_{k:03d}", "-", f"partial coordination of bin {k} "
                           f"(theta = {(k + 0.5) * 180.0 / K:.4g} deg)", 0.0, np.inf)
                  for k in range(K))
        if self.reservoir:
            v += tuple(Variable(f"r_{k:03d}", "-", f"reservoir of recently lost contacts, bin {k}",
                                0.0, np.inf) for k in range(K))
        return v

    @property
    def bin_centres(self) -> np.ndarray:
        return (np.arange(self.bins) + 0.5) * np.pi / self.bins

    def initial_state(self, params: np.ndarray, initial: Mapping[str, Any]) -> np.ndarray:
        init = self.check_initial(initial, extra=("reservoir",))
        y = np.zeros(self.n_state)
        y[0:3] = init["strain"]
        y[3:6] = init["stress"]
        th = self.bin_centres
        y[6:6 + self.bins] = (init["Z"] / self.bins) * (
            1.0 + init["a_c"] * np.cos(2.0 * (th - init["theta_c"])))
        if "reservoir" in initial:
            if not self.reservoir:
                raise InputError("a reservoir needs options.reservoir = true",
                                 key="initial.reservoir", value=initial["reservoir"],
                                 allowed="omit it")
            y[6 + self.bins:] = init["Z"] * self.check_fraction("initial.reservoir",
                                                                initial["reservoir"]) / self.bins
        return y

    # -- kernels ------------------------------------------------------------------------------
    @property
    def rate_kernel(self):
        return grid_rate

    @property
    def output_kernel(self):
        """njit ``outputs(params, y, out) -> int`` (names in ``output_kernel_names``)."""
        return grid_outputs

    @property
    def tangent_kernel(self):
        return grid_tangent

    @property
    def jacobian_kernel(self):
        """Analytic for the omega_n closure; None (finite differences) for kappa closures,
        whose fabric feedback goes through a fixed point, and for the fabric-dependent HS
        tangent."""
        if self.closure is not core.Closure.OMEGA_N or self.stiffness is core.Stiffness.HS_FABRIC:
            return None
        return grid_jacobian

    @property
    def max_step_kernel(self):
        return grid_max_step

    @property
    def increment_kernel(self):
        return grid_increment

    # -- outputs ------------------------------------------------------------------------------
    def fabric(self, y: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(Z, a_c, theta_c) of states (..., n_state) by projection of the bins."""
        z = np.asarray(y)[..., 6:6 + self.bins]
        e = np.exp(2j * self.bin_centres)
        Z = z.sum(axis=-1)
        w = 2.0 * (z * e).sum(axis=-1) / Z
        return Z, np.abs(w), np.mod(0.5 * np.angle(w), np.pi)

    def explain(self, status: int, params: np.ndarray, y: np.ndarray, deps: np.ndarray) -> str:
        base = super().explain(status, params, y, deps)
        y = np.asarray(y, dtype=float)
        z = y[6:6 + self.bins]
        if status == core.LossGainStatus.NEGATIVE_CONTACT_DENSITY and z.size and z.min() < 0:
            k = int(np.argmin(z))
            return (f"{base}: N(theta) = z_{k:03d} = {z[k]:.6g} < 0 at theta = "
                    f"{np.degrees(self.bin_centres[k]):.4g} deg")
        return base

