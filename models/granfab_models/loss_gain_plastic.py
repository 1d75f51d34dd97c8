"""``loss_gain_plastic``: ``loss_gain`` plus a plastic relaxation of Z (docs/plastic.md), on a grid.

The stress-driven losses and the strain-driven gains are exactly those of ``loss_gain`` (its
kernel runs first, reading the family's part of the parameter vector in place); then, per bin
of the angular grid,

    dz_k/ds += dZ^p/ds * z_k w_k / sum_j z_j w_j ,   dZ^p/ds = -beta F(Z - Z_cs) d eps_q^p/ds,

with ``w_k ~ 1/f_n(theta_k) = z_k / g_k`` (``g = p + 2 n.s^n.n`` from the closure, proportional
to the directional normal force T) or ``w_k = 1`` (see :mod:`granfab_models._plastic_core` for
d eps_q^p, F and the options). The sum of the bin rates therefore changes Z by exactly
``dZ^p``. ``beta = 0`` gives ``loss_gain`` bit for bit. The plastic losses do not feed the
reservoir (they are sliding-driven, not the small-gap openings the reservoir regains first).

The tangent and the compiled outputs are the family's own kernels. Not provided: a finite-step
``increment_kernel`` (the family's would ignore the plastic term) and an analytic Jacobian (the
driver differences the rate). With ``stress_given`` false the
stress rate comes from the family's (elastic) stiffness, so d eps_q^p is non-zero only where
that stiffness is softer than G0: this law is meant to be driven by a measured stress path.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from granfab_models import _lossgain_core as core
from granfab_models._lossgain_core import (
    F_PROJECT,
    I_XMAX,
    T_BINS,
    T_FLAGS,
    all_finite,
    bin_rotation,
    normal_deviator,
    project_bins,
)
from granfab_models._plastic_core import (
    PlasticMixin,
    capped_step,
    plastic_dZ,
    uses_force_weight,
)
from granfab_models.loss_gain import (
    LossGainLaw,
    _fabric,
    grid_max_step,
    grid_rate,
)

_OK = core._OK


@njit(cache=True, error_model="numpy")
def _plastic_bins(params, y, deps, out, write):
    """Add the plastic bin rates to out[6:6+K] (if ``write``); return (status, largest
    relative rate |dz_k/ds| / z_k of the plastic term)."""
    K = int(params[T_BINS])
    st, Z, ax, ay = _fabric(y, K)
    if st != _OK:
        return st, 0.0
    dZp = plastic_dZ(params, y, deps, out, Z)
    if dZp == 0.0:
        return _OK, 0.0
    if not uses_force_weight(params):
        if write:
            for k in range(K):
                out[6 + k] += dZp * y[6 + k] / Z
        return _OK, abs(dZp) / Z
    p = 0.5 * (y[3] + y[4])
    dn, sxyn, _ = normal_deviator(params, p, 0.5 * (y[3] - y[4]), y[5], ax, ay)
    c, s, cr, sr = bin_rotation(K)
    total = 0.0
    wmax = 0.0
    for k in range(K):  # sum_j z_j w_j with w ~ z/g; g <= 0 where contacts remain is invalid
        z = y[6 + k]
        if z > 0.0:
            g = p + 2.0 * (dn * c + sxyn * s)
            if g <= 0.0:
                return core._NEG_T, 0.0
            total += z * z / g
            wmax = max(wmax, z / g)
        c, s = c * cr - s * sr, s * cr + c * sr
    if write:
        c, s, cr, sr = bin_rotation(K)
        for k in range(K):
            z = y[6 + k]
            if z > 0.0:
                out[6 + k] += dZp * z * z / ((p + 2.0 * (dn * c + sxyn * s)) * total)
            c, s = c * cr - s * sr, s * cr + c * sr
    return _OK, abs(dZp) * wmax / total


@njit(cache=True, error_model="numpy")
def plastic_grid_rate(params, y, deps, dsig, stress_given, out):
    """dy/ds of ``loss_gain_plastic``: the ``loss_gain`` rate plus the plastic term."""
    st = grid_rate(params, y, deps, dsig, stress_given, out)
    if st != _OK:
        return st
    st, _ = _plastic_bins(params, y, deps, out, True)
    if st != _OK:
        return st
    if (int(params[T_FLAGS]) & F_PROJECT) != 0:
        project_bins(out, int(params[T_BINS]))
    if not all_finite(out):
        return core._NON_FINITE
    return _OK


@njit(cache=True, error_model="numpy")
def plastic_grid_max_step(params, y, deps, dsig, stress_given):
    """The family's step hint, also keeping the plastic relative loss per step <= x_max."""
    ds = grid_max_step(params, y, deps, dsig, stress_given)
    out = np.empty(y.shape[0])
    if grid_rate(params, y, deps, dsig, stress_given, out) != _OK:
        return 0.0
    st, rel = _plastic_bins(params, y, deps, out, False)
    return capped_step(st, ds, rel, params[I_XMAX])


class LossGainPlasticLaw(PlasticMixin, LossGainLaw):
    """``loss_gain`` plus the plastic relaxation (docs/plastic.md) of Z, on the angular grid."""

    name = "loss_gain_plastic"
    description = ("loss_gain on an angular grid plus a plastic relaxation of Z towards Z_cs "
                   "paced by the plastic shear strain (docs/plastic.md, a candidate)")
    option_doc = {**LossGainLaw.option_doc, **PlasticMixin.plastic_option_doc}

    plastic_kernels = {"rate": plastic_grid_rate, "max_step": plastic_grid_max_step}
