"""``loss_gain_2nd``: the cheap variant that keeps only the second-order fabric (Z, a_c, theta_c).

State (after the six kinematic slots): ``Z``, ``a_c_x = a_c cos 2 theta_c``, ``a_c_y = a_c sin
2 theta_c``. The Cartesian pair replaces (a_c, theta_c) because theta_c is singular at a_c = 0,
the isotropic start every test begins from; ``derived`` reports ``a_c`` and ``theta_c``.

The contact density is always the second-order form ``N(theta) ~ Z (1 + a_c cos 2(theta -
theta_c))``; the same rate-form loss and gain laws as ``loss_gain`` (see its docstring and
:mod:`granfab_models._lossgain_core`) are integrated over direction, and the harmonics 0 and 2 of
the result give ``dZ`` and ``d(Z a_c e^{2i theta_c})`` (docs/theory.md). The loss sector is the arc
where ``dg - d eps_v g < 0`` (a single harmonic, so its ends are exact). There the integrand is a
ratio of first harmonics times the fabric weight, integrated in closed form
(:mod:`granfab_models._arc_moments`); only a direction-dependent P(0|theta) falls back to
Romberg's rule on 32 equal steps. The gains (a first-harmonic driver with a first-harmonic
weight) use the closed forms I, J, K of docs/theory.md §6 (``granfab.theory.second_order``).
With force scatter (``s_f > 0``) the loss integrand is smooth on the whole circle: its spread is
a closed form and the periodic trapezoidal rule nests 12, 24, 48 or 96 nodes until two
successive rules agree (:mod:`granfab_models._scatter_moments`); with a direction-dependent
P(0) as well, the rule has 48 nodes. Option ``integration = "closed_form"`` uses instead
the closed forms of :mod:`granfab.theory`
(:func:`granfab.theory.second_order.second_order_rates_xy`, the I, J, K integrals), which weight
the losses by ``1/f_n(theta)`` to first order in ``a_n``: faster, exact at ``a_n = 0``, about
8 % off in the loss rate at ``a_n ~ 0.3`` (no scatter, no P(0|theta)). What the projection loses
(the cos 4 theta content that sector-shaped losses create) is the price of the two variables; the
tests report the difference to the grid law.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any

import numpy as np
from numba import njit

from granfab.errors import InputError
from granfab.laws import Variable, allocation_free
from granfab.theory.kernels import sff_invert_kappa, sff_invert_omega
from granfab.theory.second_order import second_order_rates_xy
from granfab_models import _lossgain_core as core
from granfab_models._arc_moments import loss_arc_moments
from granfab_models._arcs import _N_ARC, _ROMBERG, _TRAP, _TRAP_C, _TRAP_S, _TWO_PI, _arc
from granfab_models._grid_jacobian import second_order_tangent
from granfab_models._lossgain_base import INITIAL_SCALARS, LossGainFamily, bounds_text, in_bounds
from granfab_models._lossgain_core import (
    F_CLOSED_FORM,
    F_GAINS,
    F_LOSSES,
    FIXED_POINT_ITERATIONS,
    FIXED_POINT_TOL,
    I_AG,
    I_CHIG,
    I_LBAR,
    I_OMEGA,
    I_P0SLOPE,
    I_PHI,
    I_R2MEAN,
    I_RHOG,
    I_RMEAN,
    I_SF,
    I_THETAG,
    I_XMAX,
    T_FLAGS,
    closure_kappa,
    fabric_stress_outputs,
    loss_bracket,
    newton2,
    normal_deviator,
    normal_deviator_rate,
    p0_direction,
    param_tuple,
    rate_p0,
    stress_rate_scalars,
)
from granfab_models._scatter_moments import scatter_loss_moments
from granfab_models._second_order_jacobian import second_order_jacobian
from granfab_models._second_order_parts import gain_moments, state_status
from granfab_models._second_order_step import second_order_increment

_OK = core._OK
_INV_TWO_PI = 1.0 / _TWO_PI  # hot-path quotients taken as products (a division costs ~4 products)
_INV_PI = 1.0 / math.pi


@njit(cache=True, error_model="numpy", inline="always")
def _loss_value(params, p0, stress, rate, w, spread, c, s):
    """(lost-rate density at phi, m) with weight 1 + ax cos phi + ay sin phi.

    stress = (p, d, sxy, dn, sxyn); rate = (dp, ddn, dsxyn, depsv); w = (ax, ay)."""
    p, d, sxy, dn, sxyn = stress
    dp, ddn, dsxyn, depsv = rate
    g = p + 2.0 * (dn * c + sxyn * s)
    m = (dp + 2.0 * (ddn * c + dsxyn * s)) / g - depsv
    br, _, _ = loss_bracket(m, spread)
    return p0_direction(params, p0, p, d, sxy, c, s) * br * (1.0 + w[0] * c + w[1] * s), m


@njit(cache=True, error_model="numpy", inline="always")
def _loss_moments(params, p0, stress, rate, w):
    """Integrals over phi in [0, 2 pi) of the lost-rate density times 1, cos phi, sin phi.

    stress, rate, w as in :func:`_loss_value`. A uniform P(0) is in closed form without scatter
    (inlined: the common case) and by the scatter quadrature of
    :mod:`granfab_models._scatter_moments` with it; a direction-dependent P(0) is in
    :func:`_loss_moments_quadrature`. Both are compiled once rather than in each inlined copy."""
    if params[I_P0SLOPE] == 0.0:
        p, _, _, dn, sxyn = stress
        dp, ddn, dsxyn, depsv = rate
        if params[I_SF] == 0.0:  # the common case, in closed form
            M1, Mc, Ms = loss_arc_moments(p, 2.0 * dn, 2.0 * sxyn, dp, 2.0 * ddn, 2.0 * dsxyn,
                                          depsv, w[0], w[1])
        else:
            M1, Mc, Ms = scatter_loss_moments(p, (2.0 * dn, 2.0 * sxyn),
                                              (dp, 2.0 * ddn, 2.0 * dsxyn), depsv, w,
                                              params[I_SF])
        return p0 * M1, p0 * Mc, p0 * Ms
    return _loss_moments_quadrature(params, p0, stress, rate, w)


@njit(cache=True, error_model="numpy")
def _loss_moments_quadrature(params, p0, stress, rate, w):
    """:func:`_loss_moments` with a direction-dependent P(0): with scatter the trapezoidal rule
    on 48 nodes, without it Romberg on the arc."""
    I0 = 0.0
    Ic = 0.0
    Is = 0.0
    sf = params[I_SF]
    if sf > 0.0:
        m2 = 0.0
        c = 1.0
        s = 0.0
        for _ in range(_TRAP):
            _, m = _loss_value(params, p0, stress, rate, w, 0.0, c, s)
            m2 += m * m
            c, s = c * _TRAP_C - s * _TRAP_S, s * _TRAP_C + c * _TRAP_S
        spread = sf * math.sqrt(m2 / _TRAP)
        kind = 2
    else:
        p, _, _, dn, sxyn = stress
        dp, ddn, dsxyn, depsv = rate
        spread = 0.0
        kind, ca, sa, cs, ss, _ = _arc(dp - depsv * p, 2.0 * (ddn - depsv * dn),
                                       2.0 * (dsxyn - depsv * sxyn))
    if kind == 0:
        return 0.0, 0.0, 0.0
    if kind == 2:  # losses everywhere: smooth and periodic, the trapezoidal rule
        c = 1.0
        s = 0.0
        for _ in range(_TRAP):
            v, _ = _loss_value(params, p0, stress, rate, w, spread, c, s)
            I0 += v
            Ic += v * c
            Is += v * s
            c, s = c * _TRAP_C - s * _TRAP_S, s * _TRAP_C + c * _TRAP_S
        h = _TWO_PI / _TRAP
        return I0 * h, Ic * h, Is * h
    # an arc with a direction-dependent P(0): Romberg on equal steps (smooth on the closed arc)
    c = ca
    s = sa
    for j in range(_N_ARC + 1):
        v, _ = _loss_value(params, p0, stress, rate, w, 0.0, c, s)
        v *= _ROMBERG[j]
        I0 += v
        Ic += v * c
        Is += v * s
        c, s = c * cs - s * ss, s * cs + c * ss
    hw = _N_ARC / 2 * math.atan2(ss, cs)  # the step is 2 hw / _N_ARC
    return I0 * hw, Ic * hw, Is * hw


@njit(cache=True, error_model="numpy")
def _cf_map(params, state, stress, stress_rate, strain_rate, normal, loss, gain, dax, day):
    """Closed-form (dZ, dax', day') for a guess (dax, day) of the fabric rate.

    Tuples of floats: ``state`` (Z, ax, ay), ``stress`` (p, d, sxy), ``stress_rate`` (dp, dd,
    dsxy), ``strain_rate`` (d eps_v, d eps_d, d eps_xy), ``normal`` (dn, sxyn, c0: the normal
    deviator and the closure's c0), and theory's ``loss`` (P0, anx, any) and ``gain`` (rho_g,
    agx, agy, chi_g, lbar/dbar) of :func:`~granfab.theory.second_order.second_order_rates_xy`.
    """
    Z, ax, ay = state
    p, d, sxy = stress
    dp, dd, dsxy = stress_rate
    dn, sxyn, c0 = normal
    ddn, dsxyn = normal_deviator_rate(params, p, d, sxy, ax, ay, c0, dp, dd, dsxy, dax, day)
    dZ, nax, nay, _, _, _, _ = second_order_rates_xy(
        state, (p, dn, sxyn), (dp, ddn, dsxyn), strain_rate, loss, gain)
    return dZ, nax, nay


@njit(cache=True, error_model="numpy", inline="always")
def _quad_map(params, p0, state, stress, rate, gains, dax, day):
    """Quadrature (L0, Lc, Ls, dax', day') for a guess (dax, day) of the fabric rate.

    state = (Z, ax, ay); stress = (p, d, sxy, dn, sxyn, c0); rate = (dp, dd, dsxy, depsv), the
    stress and volumetric strain rates; gains = (dZ, d(Z ax), d(Z ay)) of the gains alone."""
    Z, ax, ay = state
    p, d, sxy, dn, sxyn, c0 = stress
    dp, dd, dsxy, depsv = rate
    ddn, dsxyn = normal_deviator_rate(params, p, d, sxy, ax, ay, c0, dp, dd, dsxy, dax, day)
    L0, Lc, Ls = _loss_moments(params, p0, (p, d, sxy, dn, sxyn), (dp, ddn, dsxyn, depsv),
                               (ax, ay))
    tZ = gains[0] - Z * L0 * _INV_TWO_PI
    iZ = 1.0 / Z
    return (L0, Lc, Ls, (gains[1] - Z * Lc * _INV_PI - ax * tZ) * iZ,
            (gains[2] - Z * Ls * _INV_PI - ay * tZ) * iZ)


@njit(cache=True, error_model="numpy")
def _closed_form(params, flags, state, stress, stress_rate, strain_rate):
    """(status, dZ, dax, day) from theory's closed-form second-order kernel (losses first order
    in a_n), for the tuples ``state`` (Z, ax, ay), ``stress`` (p, d, sxy), ``stress_rate`` (dp,
    dd, dsxy) and ``strain_rate`` (d eps_xx, d eps_yy, d eps_xy)."""
    Z, ax, ay = state
    p, d, sxy = stress
    dp, dd, dsxy = stress_rate
    de0, de1, de2 = strain_rate
    a_c = math.hypot(ax, ay)
    th_c = 0.5 * math.atan2(ay, ax)
    kap = closure_kappa(params)
    phi, R2, lbar = params[I_PHI], params[I_R2MEAN], params[I_LBAR]
    if kap < 0.0:
        r = sff_invert_omega(p, d, sxy, Z, phi, R2, lbar, a_c, th_c, params[I_OMEGA])
    else:
        r = sff_invert_kappa(p, d, sxy, Z, phi, R2, lbar, a_c, th_c, kap)
    anx = r[1]
    any_ = r[2]
    if anx * anx + any_ * any_ >= 1.0:  # the second-order normal-force form turns negative
        return core._ANISO, 0.0, 0.0, 0.0
    dn, sxyn, c0 = normal_deviator(params, p, d, sxy, ax, ay)
    if p - 2.0 * math.sqrt(dn * dn + sxyn * sxyn) <= 0.0:
        return core._NEG_T, 0.0, 0.0, 0.0
    p0 = rate_p0(params) if (flags & F_LOSSES) != 0 else 0.0
    rho = params[I_RHOG] if (flags & F_GAINS) != 0 else 0.0
    tg = 2.0 * params[I_THETAG]
    agx = params[I_AG] * math.cos(tg)
    agy = params[I_AG] * math.sin(tg)
    lod = params[I_LBAR] / (2.0 * params[I_RMEAN])
    # the rates are positively homogeneous of degree one: evaluate them for a unit-size
    # increment and scale back (keeps the closed forms away from under- and overflow)
    scale = (abs(dp) + abs(dd) + abs(dsxy)) / p + abs(de0) + abs(de1) + abs(de2)
    if scale == 0.0:
        return _OK, 0.0, 0.0, 0.0
    unit_rate = (dp / scale, dd / scale, dsxy / scale)
    unit_strain_rate = ((de0 + de1) / scale, 0.5 * (de0 - de1) / scale, de2 / scale)
    normal = (dn, sxyn, c0)
    loss = (p0, anx, any_)
    gain = (rho, agx, agy, params[I_CHIG], lod)
    dax = 0.0
    day = 0.0
    for _ in range(FIXED_POINT_ITERATIONS):
        dZ, nax, nay = _cf_map(params, state, stress, unit_rate, unit_strain_rate, normal, loss,
                               gain, dax, day)
        if kap < 0.0 or abs(nax - dax) + abs(nay - day) <= FIXED_POINT_TOL * (
                1.0 + abs(nax) + abs(nay)):
            return _OK, dZ * scale, nax * scale, nay * scale
        hh = 1e-7 * (1.0 + abs(dax) + abs(day))
        _, gxx, gyx = _cf_map(params, state, stress, unit_rate, unit_strain_rate, normal, loss,
                              gain, dax + hh, day)
        _, gxy, gyy = _cf_map(params, state, stress, unit_rate, unit_strain_rate, normal, loss,
                              gain, dax, day + hh)
        dax, day = newton2(dax, day, nax, nay, gxx, gyx, gxy, gyy, hh)
    return core._NOT_CONVERGED, 0.0, 0.0, 0.0


@njit(cache=True, error_model="numpy", inline="always")
def _rate_values(params, strain, stress, fabric, deps, dsig, stress_given):
    """(status, stress rate xx, yy, xy, dZ, dax, day) of the second-order law, from scalars.

    Tuples of scalars in (``strain``, ``stress``: xx, yy, xy; ``fabric``: Z, a_c_x, a_c_y;
    ``deps``, ``dsig``: the rates), scalars out, the parameters as a tuple (``param_tuple``):
    the core holds no array across its branches and early returns, where numba would otherwise
    keep reference-count operations; it is inlined into :func:`second_order_rate`, which unpacks
    and packs the arrays.
    """
    exx, eyy, exy = strain
    sxx, syy, sxy = stress
    Z, ax, ay = fabric
    de0, de1, de2 = deps
    ds0, ds1, ds2 = dsig
    st = state_status(exx, eyy, exy, sxx, syy, sxy, Z, ax, ay)
    if st != _OK:
        return st, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0
    p = 0.5 * (sxx + syy)
    if p <= 0.0:
        return core._INVALID, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0
    d = 0.5 * (sxx - syy)
    s0, s1, s2 = stress_rate_scalars(params, Z, ax, ay, de0, de1, de2, ds0, ds1, ds2,
                                     stress_given)
    dp = 0.5 * (s0 + s1)
    dd = 0.5 * (s0 - s1)
    dsxy = s2
    flags = int(params[T_FLAGS])
    depsv = de0 + de1
    if (flags & F_CLOSED_FORM) != 0:
        st, dZ, dax, day = _closed_form(params, flags, (Z, ax, ay), (p, d, sxy), (dp, dd, dsxy),
                                        (de0, de1, de2))
        if st != _OK:
            return st, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0
        return _finite_rates(s0, s1, s2, dZ, dax, day)
    G0 = 0.0
    Gc = 0.0
    Gs = 0.0
    if (flags & F_GAINS) != 0:
        G0, Gc, Gs = gain_moments(params, de0, de1, de2)
    # per 2 pi: dZ_G = G0 / 2pi, d(Z a)_G = 2 G / 2pi
    dZ = G0 * _INV_TWO_PI
    dWx = Gc * _INV_PI
    dWy = Gs * _INV_PI
    if (flags & F_LOSSES) != 0:
        dn, sxyn, c0 = normal_deviator(params, p, d, sxy, ax, ay)
        if p - 2.0 * math.sqrt(dn * dn + sxyn * sxyn) <= 0.0:
            return core._NEG_T, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0
        p0 = rate_p0(params)
        kap = closure_kappa(params)
        scale = (abs(dp) + abs(dd) + abs(dsxy)) / p + abs(depsv) + abs(de0 - de1) + abs(de2)
        dax = 0.0
        day = 0.0
        converged = False
        L0 = 0.0
        Lc = 0.0
        Ls = 0.0
        state = (Z, ax, ay)
        stress = (p, d, sxy, dn, sxyn, c0)
        rate = (dp, dd, dsxy, depsv)
        gains = (dZ, dWx, dWy)
        for _ in range(FIXED_POINT_ITERATIONS):
            L0, Lc, Ls, nax, nay = _quad_map(params, p0, state, stress, rate, gains, dax, day)
            if kap < 0.0 or abs(nax - dax) + abs(nay - day) <= FIXED_POINT_TOL * (
                    scale + abs(nax) + abs(nay)):
                converged = True
                break
            hh = 1e-7 * (scale + abs(dax) + abs(day)) + 1e-300
            _, _, _, gxx, gyx = _quad_map(params, p0, state, stress, rate, gains, dax + hh, day)
            _, _, _, gxy, gyy = _quad_map(params, p0, state, stress, rate, gains, dax, day + hh)
            dax, day = newton2(dax, day, nax, nay, gxx, gyx, gxy, gyy, hh)
        if not converged:
            return core._NOT_CONVERGED, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0
        dZ -= Z * L0 * _INV_TWO_PI
        dWx -= Z * Lc * _INV_PI
        dWy -= Z * Ls * _INV_PI
    iZ = 1.0 / Z
    return _finite_rates(s0, s1, s2, dZ, (dWx - ax * dZ) * iZ, (dWy - ay * dZ) * iZ)


@njit(cache=True, error_model="numpy", inline="always")
def _finite_rates(s0, s1, s2, dZ, dax, day):
    """(status, the rates): NON_FINITE unless every rate is finite."""
    ok = (math.isfinite(s0) and math.isfinite(s1) and math.isfinite(s2) and math.isfinite(dZ)
          and math.isfinite(dax) and math.isfinite(day))
    return (_OK if ok else core._NON_FINITE), s0, s1, s2, dZ, dax, day


@allocation_free
@njit(cache=True, error_model="numpy", _nrt=False)
def second_order_rate(params, y, deps, dsig, stress_given, out):
    """dy/ds of the second-order law (see the module docstring). Returns a LawStatus code.

    Unpacks the arrays into the scalar core (:func:`_rate_values`) and packs its result into
    ``out``; it only reads and writes arrays it is given, so it is compiled without reference
    counting and is marked allocation-free. On a status other than OK the entries of ``out``
    are not meaningful.
    """
    de0 = deps[0]
    de1 = deps[1]
    de2 = deps[2]
    st, s0, s1, s2, dZ, dax, day = _rate_values(
        param_tuple(params), (y[0], y[1], y[2]), (y[3], y[4], y[5]), (y[6], y[7], y[8]),
        (de0, de1, de2), (dsig[0], dsig[1], dsig[2]), stress_given)
    out[0] = de0
    out[1] = de1
    out[2] = de2
    out[3] = s0
    out[4] = s1
    out[5] = s2
    out[6] = dZ
    out[7] = dax
    out[8] = day
    return st


@njit(cache=True, error_model="numpy")
def second_order_max_step(params, y, deps, dsig, stress_given):
    """Largest ds with max_theta x(theta) ds <= x_max; inf if no direction loses force."""
    out = np.empty(9)
    if second_order_rate(params, y, deps, dsig, stress_given, out) != _OK:
        return 0.0
    ax = y[7]
    ay = y[8]
    p = 0.5 * (y[3] + y[4])
    d = 0.5 * (y[3] - y[4])
    sxy = y[5]
    dp = 0.5 * (out[3] + out[4])
    dd = 0.5 * (out[3] - out[4])
    dn, sxyn, c0 = normal_deviator(params, p, d, sxy, ax, ay)
    ddn, dsxyn = normal_deviator_rate(params, p, d, sxy, ax, ay, c0, dp, dd, out[5], out[7],
                                      out[8])
    depsv = deps[0] + deps[1]
    xmax = 0.0
    for j in range(4 * _TRAP):
        ph = _TWO_PI * j / (4 * _TRAP)
        c = math.cos(ph)
        s = math.sin(ph)
        g = p + 2.0 * (dn * c + sxyn * s)
        xmax = max(xmax, depsv - (dp + 2.0 * (ddn * c + dsxyn * s)) / g)
    if xmax <= 0.0:
        return math.inf
    return params[I_XMAX] / xmax


@njit(cache=True, error_model="numpy")
def second_order_outputs(params, y, out):
    """Compiled outputs for the driver's stop events: out = (Z, a_c, theta_c, p, q, eta)."""
    return fabric_stress_outputs(y, y[6], y[7], y[8], out)


class LossGain2ndLaw(LossGainFamily):
    """Loss and gain with the fabric kept in second-order form (Z, a_c, theta_c)."""

    name = "loss_gain_2nd"
    description = "contact loss and gain keeping only the second-order fabric (Z, a_c, theta_c)"
    _state_variables = (
        Variable("Z", "-", "coordination number", 0.0, np.inf),
        Variable("a_c_x", "-", "a_c cos 2 theta_c", -1.0, 1.0),
        Variable("a_c_y", "-", "a_c sin 2 theta_c", -1.0, 1.0),
    )

    option_doc = {
        **LossGainFamily.option_doc,
        "integration": "quadrature (default: exact 1/T weight on the exact arcs) | closed_form "
                       "(theory's closed forms, first order in a_n, no scatter)",
    }

    def __init__(self, integration: str = "quadrature", **options: Any) -> None:
        for key in ("bins", "reservoir", "project_second_order"):
            if key in options:
                raise InputError(f"law {self.name!r} has no angular grid", key=f"options.{key}",
                                 value=options[key], allowed="omit it (use law 'loss_gain')")
        if integration not in ("quadrature", "closed_form"):
            raise InputError("unknown option value", key="options.integration",
                             value=integration, allowed="quadrature, closed_form")
        super().__init__(**options)
        self.closed_form = integration == "closed_form"
        self.options["integration"] = integration
        self.flags = self._flags()

    @property
    def state_variables(self) -> tuple[Variable, ...]:
        return self._state_variables

    def initial_state(self, params: np.ndarray, initial: Mapping[str, Any]) -> np.ndarray:
        return self.initial_states(np.asarray(params)[None, :], initial, {})[0]

    def initial_states(self, params: np.ndarray, initial: Mapping[str, Any],
                       sweep: Mapping[str, np.ndarray]) -> np.ndarray:
        """Sweeps of Z, a_c and theta_c as array arithmetic (others: point by point)."""
        if not set(sweep) <= {"Z", "a_c", "theta_c"}:
            return super().initial_states(params, initial, sweep)
        init = self.check_initial(initial)
        P = params.shape[0]
        values = {}
        for name, _, lo, hi, open_lower, open_upper in INITIAL_SCALARS:
            v = np.broadcast_to(np.asarray(sweep.get(name, init[name]), float), (P,))
            ok = in_bounds(v, lo, hi, open_lower, open_upper)
            if not np.all(ok):
                k = int(np.argmin(ok))
                raise InputError("out of range", key=f"points.{name}", value=float(v[k]),
                                 allowed=f"{bounds_text(lo, hi, open_lower, open_upper)} "
                                         f"(point {k})")
            values[name] = v
        Y = np.empty((P, self.n_state))
        Y[:, 0:3] = init["strain"]
        Y[:, 3:6] = init["stress"]
        Y[:, 6] = values["Z"]
        Y[:, 7] = values["a_c"] * np.cos(2.0 * values["theta_c"])
        Y[:, 8] = values["a_c"] * np.sin(2.0 * values["theta_c"])
        return Y

    @property
    def rate_kernel(self):
        return second_order_rate

    @property
    def output_kernel(self):
        """njit ``outputs(params, y, out) -> int`` (names in ``output_kernel_names``)."""
        return second_order_outputs

    @property
    def tangent_kernel(self):
        return second_order_tangent

    @property
    def jacobian_kernel(self):
        """Analytic for quadrature integration with the omega_n closure; otherwise None (the
        driver differences the rate)."""
        if (self.closed_form or self.closure is not core.Closure.OMEGA_N
                or self.stiffness is core.Stiffness.HS_FABRIC):
            return None
        return second_order_jacobian

    @property
    def max_step_kernel(self):
        return second_order_max_step

    @property
    def increment_kernel(self):
        """The finite step (docs/theory.md) projected on (Z, a_c) (quadrature integration only)."""
        if self.closed_form:
            return None
        return second_order_increment

    def fabric(self, y: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        y = np.asarray(y)
        return (y[..., 6], np.hypot(y[..., 7], y[..., 8]),
                np.mod(0.5 * np.arctan2(y[..., 8], y[..., 7]), np.pi))
