"""``loss_gain_plastic_2nd``: ``loss_gain_2nd`` plus the plastic relaxation of Z (docs/plastic.md).

State and stress-driven/gain rates as ``loss_gain_2nd`` (its kernel runs first, reading the
family's part of the parameter vector in place; the tangent is the family's). The plastic term
(see :mod:`granfab_models._plastic_core`) removes contacts with the density
``dN^p(theta) ~ N(theta) w(theta)``, ``w ~ 1/f_n = N/T ~ N/g`` with
``N ~ 1 + a_c cos 2(theta - theta_c)`` and ``g = p + 2 n.s^n.n``; its harmonics give

    dZ += dZ^p,   d(Z a_c e^{2i theta_c}) += 2 dZ^p <u e^{i phi}> / <u>,   u = N^2 / g,

with the means over phi = 2 theta taken by the periodic trapezoidal rule on the family's 48
nodes (the integrand is smooth and periodic while g > 0, so the rule converges geometrically).
With ``plastic_weight = "uniform"`` (u = N) the fabric is left unchanged: a_c stays, Z falls.
"""

from __future__ import annotations

from numba import njit

from granfab.laws import allocation_free
from granfab_models import _lossgain_core as core
from granfab_models._arcs import _TRAP, _TRAP_C, _TRAP_S
from granfab_models._lossgain_core import I_XMAX, all_finite, normal_deviator
from granfab_models._plastic_core import (
    PlasticMixin,
    capped_step,
    plastic_dZ,
    uses_force_weight,
)
from granfab_models.loss_gain_2nd import (
    LossGain2ndLaw,
    second_order_max_step,
    second_order_rate,
)

_OK = core._OK


@njit(cache=True, error_model="numpy")
def _weight_moments(params, y):
    """(status, <u cos phi>/<u>, <u sin phi>/<u>, max_phi w) for u = N^2/g (see docstring)."""
    ax = y[7]
    ay = y[8]
    p = 0.5 * (y[3] + y[4])
    dn, sxyn, _ = normal_deviator(params, p, 0.5 * (y[3] - y[4]), y[5], ax, ay)
    c = 1.0
    s = 0.0
    m0 = 0.0
    mc = 0.0
    ms = 0.0
    wmax = 0.0
    for _ in range(_TRAP):
        g = p + 2.0 * (dn * c + sxyn * s)
        if g <= 0.0:
            return core._NEG_T, 0.0, 0.0, 0.0
        n = 1.0 + ax * c + ay * s
        u = n * n / g
        m0 += u
        mc += u * c
        ms += u * s
        wmax = max(wmax, n / g)
        c, s = c * _TRAP_C - s * _TRAP_S, s * _TRAP_C + c * _TRAP_S
    # <w>_N = 1: w = (n/g) / (<n^2/g> / <n>) with <n> = 1
    return _OK, mc / m0, ms / m0, wmax * _TRAP / m0


@njit(cache=True, error_model="numpy")
def _plastic_moments(params, y, deps, out):
    """(status, dZ^p, d a_c_x^p, d a_c_y^p, largest relative directional rate) per unit s."""
    Z = y[6]
    ax = y[7]
    ay = y[8]
    dZp = plastic_dZ(params, y, deps, out, Z)
    if dZp == 0.0:
        return _OK, 0.0, 0.0, 0.0, 0.0
    if not uses_force_weight(params):
        return _OK, dZp, 0.0, 0.0, abs(dZp) / Z
    st, mc, ms, wmax = _weight_moments(params, y)
    if st != _OK:
        return st, 0.0, 0.0, 0.0, 0.0
    dWx = 2.0 * dZp * mc
    dWy = 2.0 * dZp * ms
    return _OK, dZp, (dWx - ax * dZp) / Z, (dWy - ay * dZp) / Z, abs(dZp) * wmax / Z


@allocation_free
@njit(cache=True, error_model="numpy")
def plastic_2nd_rate(params, y, deps, dsig, stress_given, out):
    """dy/ds of ``loss_gain_plastic_2nd``: the ``loss_gain_2nd`` rate plus the plastic term.

    The family's kernel reads its part of ``params`` in place and nothing here allocates, so
    the kernel is marked allocation-free (the tangent is the family's, marked too)."""
    st = second_order_rate(params, y, deps, dsig, stress_given, out)
    if st != _OK:
        return st
    st, dZp, dax, day, _ = _plastic_moments(params, y, deps, out)
    if st != _OK:
        return st
    out[6] += dZp
    out[7] += dax
    out[8] += day
    if not all_finite(out):
        return core._NON_FINITE
    return _OK


@njit(cache=True, error_model="numpy")
def plastic_2nd_max_step(params, y, deps, dsig, stress_given):
    """The family's step hint, also keeping the plastic relative loss per step <= x_max."""
    ds = second_order_max_step(params, y, deps, dsig, stress_given)
    out = y.copy()
    if second_order_rate(params, y, deps, dsig, stress_given, out) != _OK:
        return 0.0
    st, _, _, _, rel = _plastic_moments(params, y, deps, out)
    return capped_step(st, ds, rel, params[I_XMAX])


class LossGainPlastic2ndLaw(PlasticMixin, LossGain2ndLaw):
    """``loss_gain_2nd`` plus the plastic relaxation of Z (docs/plastic.md), second-order fabric."""

    name = "loss_gain_plastic_2nd"
    description = ("loss_gain_2nd (second-order fabric) plus a plastic relaxation of Z towards "
                   "Z_cs paced by the plastic shear strain (docs/plastic.md, a candidate)")
    option_doc = {**LossGain2ndLaw.option_doc, **PlasticMixin.plastic_option_doc}

    plastic_kernels = {"rate": plastic_2nd_rate, "max_step": plastic_2nd_max_step}
