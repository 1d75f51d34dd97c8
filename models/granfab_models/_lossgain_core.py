"""Shared pieces of the contact loss/gain law family (docs/theory.md): layout, options, kernels.

Every law of the family (``loss_gain``, ``loss_gain_2nd``, ``loss_only``, ``gain_only``) packs its
parameters the same way, so the njit kernels below serve them all:

* ``params[0:N_PARAMETERS]`` are the numeric parameters of :data:`PARAMETERS` in that order
  (the order of ``law.parameters``), then
* ``params[N_PARAMETERS:]`` are the structural option codes (:data:`TAIL`): number of bins,
  force-PDF family, tangential closure, stiffness model and a flag word. Always build the
  vector with ``law.pack_parameters``.

Physics (compression positive, Voigt ``[xx, yy, xy]``, tensor shear, phi = 2 theta):

* normal part of the deviator ``s^n`` from the closure: ``omega_n`` (``s^n = omega_n s``) or
  ``kappa`` / ``best_fit`` (``a_t = kappa a_n``; tensor form of the SFF relation, ``s^n = (s +
  kappa c0 a_c e(theta_c)) / (1 + kappa)`` with ``c0 = ((1+kappa) p - a_c e(theta_c):s/2) /
  (2(1+kappa) - a_c^2)``, which reduces to the coaxial inversion);
* directional driver ``g(theta) = p + 2 n.s^n.n`` (``T = A g / (pi lbar)``), so
  ``d ln T = dg/g - d eps_v`` (the loss law's driver with the area term);
* rate-form loss (the H2 continuum limit of ``lambda = C_P(x)``): ``dN/N = -P0(theta) <-d ln
  T>_+``, exact (``N ~ T``) for the exponential PDF; with fluctuations the bracket is
  ``s phi(m/s) - m Phi(-m/s)`` with ``m = d ln T`` and ``s = s_f rms_theta(d ln T)``;
* gains: ``dZ(theta) ~ rho_g (lbar/dbar) chi_g E<d eps_nn>_+`` with pair scatter
  ``s_g chi_g |d eps|``, weighted by the gap fabric ``1 + a_g cos 2(theta - theta_g)``.
"""

from __future__ import annotations

import math
from enum import IntEnum

from numba import njit

from granfab.errors import InputError
from granfab.laws import LawStatus, Parameter
from granfab.theory.kernels import (
    force_cdf,
    force_p0,
    hs_moduli,
    hs_stress_rate_xy,
    hs_tangent_xy,
    loss_fraction_exact,
)

PARAMETERS = (
    Parameter("P0", 1.0, "-", 0.0, 20.0, "P(0) of the 'linear' PDF family (C_P = P0 x)"),
    Parameter("pdf_alpha", 0.0, "-", 0.0, 0.95, "power-law exponent of the 'power_exp' family"),
    Parameter("pdf_k", 2.0, "-", 0.05, 100.0, "shape k of the 'gamma' family"),
    Parameter("x_ref", 0.02, "-", 1e-6, 1.0,
              "reference drop setting P_eff = C_P(x_ref)/x_ref where P(0) is infinite"),
    Parameter("x_max", 0.05, "-", 1e-6, 1.0,
              "largest relative drop x per finite step (increment form, max_step hint)"),
    Parameter("P0_slope", 0.0, "-", -50.0, 50.0,
              "P(0|theta) = P(0) max(0, 1 - P0_slope n.s.n/p): larger in the minor direction"),
    Parameter("s_f", 0.0, "-", 0.0, 100.0,
              "spread of force increments / rms directional d ln T (0 = uniform shift)"),
    Parameter("omega_n", 0.8, "-", 0.0, 1.0, "normal share of the deviator (closure 'omega_n')"),
    Parameter("kappa", 0.25, "-", 0.0, 100.0, "a_t / a_n (closure 'kappa')"),
    Parameter("rho_g", 0.0, "-", 0.0, 1.0e4, "gap density at contact per particle x mean diameter"),
    Parameter("a_g", 0.0, "-", -1.0, 1.0, "anisotropy of the near-neighbour gap fabric"),
    Parameter("theta_g", 0.0, "rad", -math.pi, math.pi, "major direction of the gap fabric"),
    Parameter("chi_g", 1.0, "-", 0.0, 100.0, "approach efficiency of near pairs"),
    Parameter("s_g", 0.0, "-", 0.0, 100.0, "pair-to-pair approach scatter / chi_g lbar |d eps|"),
    Parameter("reservoir_gap", 1.0e-3, "-", 1e-9, 1.0,
              "gap range (/lbar) of the reservoir of recently lost contacts"),
    Parameter("phi", 0.84, "-", 1e-3, 1.0, "solid fraction"),
    Parameter("lbar", 2.0, "m", 1e-12, math.inf, "mean branch length"),
    Parameter("R_mean", 1.0, "m", 1e-12, math.inf, "mean radius <R>"),
    Parameter("R2_mean", 1.0, "m^2", 1e-24, math.inf, "mean squared radius <R^2>"),
    Parameter("K", 1.0e6, "Pa", 0.0, math.inf, "2D bulk modulus (stiffness 'direct')"),
    Parameter("G", 5.0e5, "Pa", 0.0, math.inf, "shear modulus (stiffness 'direct')"),
    Parameter("k_n", 1.0e9, "Pa", 0.0, math.inf, "normal contact stiffness (stiffness 'hs')"),
    Parameter("k_t", 5.0e8, "Pa", 0.0, math.inf, "tangential contact stiffness (stiffness 'hs')"),
    Parameter("beta_K", 1.0, "-", 0.0, 10.0, "bulk reduction factor K = beta_K K_HS"),
    Parameter("beta_G", 1.0, "-", 0.0, 10.0, "shear reduction factor G = beta_G G_HS"),
)
N_PARAMETERS = len(PARAMETERS)
INDEX = {p.name: k for k, p in enumerate(PARAMETERS)}

# numeric parameter slots, for the kernels
I_P0, I_ALPHA, I_PDFK, I_XREF, I_XMAX, I_P0SLOPE, I_SF, I_OMEGA, I_KAPPA = range(9)
I_RHOG, I_AG, I_THETAG, I_CHIG, I_SG, I_RESGAP = range(9, 15)
I_PHI, I_LBAR, I_RMEAN, I_R2MEAN, I_K, I_G, I_KN, I_KT, I_BETAK, I_BETAG = range(15, 25)
# option tail
T_BINS, T_PDF, T_CLOSURE, T_STIFF, T_FLAGS = range(N_PARAMETERS, N_PARAMETERS + 5)
TAIL = ("bins", "pdf", "closure", "stiffness", "flags")
assert N_PARAMETERS + len(TAIL) == 30, "param_tuple spells out 30 slots"


class Pdf(IntEnum):
    """Force-PDF family of H2 (docs/theory.md)."""

    EXPONENTIAL = 0
    LINEAR = 1  # C_P(x) = P0 x: a first-order law with a given (measured, effective) P(0)
    POWER_EXP = 2  # Radjai et al. (1996)
    GAMMA = 3
    DELTA = 4


class Closure(IntEnum):
    """Tangential closure of the SFF inversion (docs/theory.md)."""

    OMEGA_N = 0
    KAPPA = 1
    BEST_FIT = 2


class Stiffness(IntEnum):
    """Where the stress rate comes from when the driver does not give it (docs/theory.md)."""

    DIRECT = 0  # K, G given
    HS = 1  # beta_K K_HS(Z), beta_G G_HS(Z): isotropic
    HS_FABRIC = 2  # the reduced HS tangent of the current second-order fabric (anisotropic)


class Flag(IntEnum):
    """Bits of the flag word."""

    LOSSES = 1
    GAINS = 2
    RESERVOIR = 4
    PROJECT = 8  # project the grid rate onto the second-order form
    CLOSED_FORM = 16  # loss_gain_2nd: theory's closed-form second-order rates


# the bits as module constants for the kernels (numba reads a module-level int as a literal)
F_LOSSES = int(Flag.LOSSES)
F_GAINS = int(Flag.GAINS)
F_RESERVOIR = int(Flag.RESERVOIR)
F_PROJECT = int(Flag.PROJECT)
F_CLOSED_FORM = int(Flag.CLOSED_FORM)


# which parameters each option value uses (the others must not be given in a card)
PDF_PARAMETERS = {
    Pdf.EXPONENTIAL: (), Pdf.LINEAR: ("P0",), Pdf.POWER_EXP: ("pdf_alpha", "x_ref"),
    Pdf.GAMMA: ("pdf_k", "x_ref"), Pdf.DELTA: (),
}
CLOSURE_PARAMETERS = {Closure.OMEGA_N: ("omega_n",), Closure.KAPPA: ("kappa",),
                      Closure.BEST_FIT: ()}
STIFFNESS_PARAMETERS = {Stiffness.DIRECT: ("K", "G"),
                        Stiffness.HS: ("k_n", "k_t", "beta_K", "beta_G"),
                        Stiffness.HS_FABRIC: ("k_n", "k_t", "beta_K", "beta_G")}
LOSS_PARAMETERS = ("x_max", "P0_slope", "s_f")
GAIN_PARAMETERS = ("rho_g", "a_g", "theta_g", "chi_g", "s_g")
GEOMETRY_PARAMETERS = ("phi", "lbar", "R_mean", "R2_mean")



class LossGainStatus(IntEnum):
    """The family's own status codes (``law.status_codes``; the generic ones are LawStatus's)."""

    LOSS_FRACTION_ABOVE_ONE = 1  # lambda = C_P(x) > 1 in some direction
    NEGATIVE_CONTACT_DENSITY = 2
    ANISOTROPY_OUT_OF_RANGE = 3  # |a_c| or |a_n| >= 1 where the second-order forms need < 1
    INCREMENT_BEYOND_PDF_VALIDITY = 4  # a finite step's relative drop x above x_max
    NEGATIVE_COORDINATION = 8
    NORMAL_FORCE_NOT_POSITIVE = 9  # a direction's total normal force T(theta) would be <= 0


_OK = int(LawStatus.OK)
_NON_FINITE = int(LawStatus.NON_FINITE)
_INVALID = int(LawStatus.INVALID_STATE)
_NOT_CONVERGED = int(LawStatus.FIXED_POINT_NOT_CONVERGED)
_NEG_DENSITY = int(LossGainStatus.NEGATIVE_CONTACT_DENSITY)
_NEG_Z = int(LossGainStatus.NEGATIVE_COORDINATION)
_NEG_T = int(LossGainStatus.NORMAL_FORCE_NOT_POSITIVE)
_ANISO = int(LossGainStatus.ANISOTROPY_OUT_OF_RANGE)
_BEYOND = int(LossGainStatus.INCREMENT_BEYOND_PDF_VALIDITY)
_LAMBDA = int(LossGainStatus.LOSS_FRACTION_ABOVE_ONE)

FIXED_POINT_ITERATIONS = 30
FIXED_POINT_TOL = 1e-13
_INV_SQRT2 = 1.0 / math.sqrt(2.0)
_INV_SQRT2PI = 1.0 / math.sqrt(2.0 * math.pi)


@njit(cache=True, error_model="numpy")
def newton2(a0, a1, f0, f1, g0x, g1x, g0y, g1y, h):
    """One Newton step on r(a) = F(a) - a for a 2-vector a (the fabric rate or end fabric).

    (f0, f1) = F(a); (g0x, g1x) = F(a + h e_x); (g0y, g1y) = F(a + h e_y). The closure's fabric
    feedback makes F piecewise smooth (piecewise linear in the rate form), so Newton with a
    forward-difference Jacobian converges in a few steps where plain iteration may not.
    Falls back to the plain iterate F(a) when the 2x2 system is singular.
    """
    r0 = f0 - a0
    r1 = f1 - a1
    j00 = (g0x - f0) / h - 1.0
    j10 = (g1x - f1) / h
    j01 = (g0y - f0) / h
    j11 = (g1y - f1) / h - 1.0
    det = j00 * j11 - j01 * j10
    if det == 0.0 or not math.isfinite(det):
        return f0, f1
    return a0 - (j11 * r0 - j01 * r1) / det, a1 - (-j10 * r0 + j00 * r1) / det


def parse_choice(enum: type[IntEnum], key: str, value, source: str | None) -> IntEnum:
    """An option value (string, case-insensitive) as an enum member, or InputError."""
    names = [m.name.lower() for m in enum]
    if isinstance(value, str) and value.lower() in names:
        return enum[value.upper()]
    raise InputError("unknown option value", key=key, value=value, allowed=", ".join(names),
                     source=source)


@njit(cache=True, error_model="numpy", inline="always")
def param_tuple(p):
    """The packed parameter vector (length N_PARAMETERS + len(TAIL)) as a tuple of floats.

    Kernels index it exactly like the array; a tuple is a value, so a kernel that holds it
    across branches and calls carries no reference count (numba's atomic increments and
    decrements otherwise cost about 5 ns each on every call).
    """
    return (p[0], p[1], p[2], p[3], p[4], p[5], p[6], p[7], p[8], p[9], p[10], p[11],
            p[12], p[13], p[14], p[15], p[16], p[17], p[18], p[19], p[20], p[21], p[22],
            p[23], p[24], p[25], p[26], p[27], p[28], p[29])


# -- force PDF (granfab.theory.kernels: family 0 exponential, 1 Radjai, 2 gamma, 3 delta) ------
@njit(cache=True, error_model="numpy", inline="always")
def _family(params):
    """(theory family code, its parameter) of the selected PDF; -1 for the 'linear' family."""
    fam = int(params[T_PDF])
    if fam == 0:
        return 0, 0.0
    if fam == 2:
        return 1, params[I_ALPHA]
    if fam == 3:
        return 2, params[I_PDFK]
    if fam == 4:
        return 3, 0.0
    return -1, params[I_P0]


@njit(cache=True, error_model="numpy")
def pdf_cdf(params, x):
    """C_P(x) of the selected family [-] (the first-order loss fraction)."""
    f, par = _family(params)
    if f < 0:
        return par * x
    return force_cdf(f, x, par)


@njit(cache=True, error_model="numpy", inline="always")
def rate_p0(params):
    """Coefficient of the rate-form loss law dN/N = -P0 <-d ln T>_+ [-].

    P(0) where it is finite; where it is infinite (power law with alpha > 0, gamma with k < 1)
    the H2 continuum limit does not exist and the secant C_P(x_ref)/x_ref is used instead.
    """
    f, par = _family(params)
    if f < 0:
        return par
    p0 = force_p0(f, par)
    if math.isinf(p0):
        return force_cdf(f, params[I_XREF], par) / params[I_XREF]
    return p0


@njit(cache=True, error_model="numpy")
def finite_step_loss(params, ratio):
    """(relative drop x, lost fraction lambda, ok) for a finite step with T'/T = ratio.

    Exact H3 form lambda = C_P(R^-1(T'/T)) (theory ``loss_fraction_exact``); the 'linear'
    family uses the first-order form lambda = P0 x. ``ok`` is false if Newton failed.
    """
    x = max(1.0 - ratio, 0.0)
    f, par = _family(params)
    if f < 0:
        return x, par * x, True
    lam = loss_fraction_exact(f, ratio - 1.0, par)
    return x, lam, not math.isnan(lam)


# -- loss and gain brackets ---------------------------------------------------------------------
@njit(cache=True, error_model="numpy", inline="always")
def loss_bracket(m, spread):
    """Lost fraction per unit rate for a mean relative force change m with scatter [-].

    ``<-m>_+`` without scatter, ``s phi(m/s) - m Phi(-m/s)`` with scatter ``s``.
    Returns (value, d value/d m, d value/d s).
    """
    if spread <= 0.0:
        if m < 0.0:
            return -m, -1.0, 0.0
        return 0.0, 0.0, 0.0
    u = m / spread
    pdf = _INV_SQRT2PI * math.exp(-0.5 * u * u)
    cdf_m = 0.5 * math.erfc(u * _INV_SQRT2)  # Phi(-u)
    return spread * pdf - m * cdf_m, -cdf_m, pdf


@njit(cache=True, error_model="numpy", inline="always")
def gain_bracket(v, spread):
    """Mean positive approach E<v>_+ for mean v and scatter; (value, d/dv, d/ds)."""
    if spread <= 0.0:
        if v > 0.0:
            return v, 1.0, 0.0
        return 0.0, 0.0, 0.0
    u = v / spread
    pdf = _INV_SQRT2PI * math.exp(-0.5 * u * u)
    cdf = 0.5 * math.erfc(-u * _INV_SQRT2)  # Phi(u)
    return spread * pdf + v * cdf, cdf, pdf


# -- stiffness ----------------------------------------------------------------------------------
@njit(cache=True, error_model="numpy", inline="always")
def moduli(params, Z):
    """(K, G) [Pa] and their derivatives with respect to Z: direct, or HS with beta factors.

    HS (docs/theory.md, theory ``hs_moduli``): both are proportional to Z.
    """
    if int(params[T_STIFF]) == 0:
        return params[I_K], params[I_G], 0.0, 0.0
    K, G = hs_moduli(Z, params[I_PHI], params[I_R2MEAN], params[I_LBAR], params[I_KN],
                     params[I_KT], params[I_BETAK], params[I_BETAG])
    return K, G, K / Z, G / Z


@njit(cache=True, error_model="numpy", inline="always")
def tangent(params, Z, ax, ay, D):
    """The 3x3 tangent (Voigt, tensor shear) of the law's stiffness at (Z, fabric)."""
    if int(params[T_STIFF]) == 2:
        hs_tangent_xy(Z, params[I_PHI], params[I_R2MEAN], params[I_LBAR], params[I_KN],
                      params[I_KT], ax, ay, params[I_BETAK], params[I_BETAG], D)
        return _OK
    K, G, _, _ = moduli(params, Z)
    for i in range(3):
        for j in range(3):
            D[i, j] = 0.0
    D[0, 0] = K + G
    D[0, 1] = K - G
    D[1, 0] = K - G
    D[1, 1] = K + G
    D[2, 2] = 2.0 * G
    return _OK


@njit(cache=True, error_model="numpy", inline="always")
def stress_rate_scalars(params, Z, ax, ay, de0, de1, de2, ds0, ds1, ds2, stress_given):
    """The stress rate (xx, yy, xy) [Pa]: given (ds), or the law's tangent at (Z, fabric) times
    the strain rate (de; Voigt, tensor shear). Scalars in and out, so a kernel that calls it
    holds no array references across its branches."""
    if stress_given:
        return ds0, ds1, ds2
    stiff = int(params[T_STIFF])
    if stiff == 2:
        return hs_stress_rate_xy((Z, params[I_PHI], params[I_R2MEAN], params[I_LBAR],
                                  params[I_KN], params[I_KT]), (ax, ay),
                                 (params[I_BETAK], params[I_BETAG]), (de0, de1, de2))
    K, G, _, _ = moduli(params, Z)
    return (K + G) * de0 + (K - G) * de1, (K - G) * de0 + (K + G) * de1, 2.0 * G * de2


@njit(cache=True, error_model="numpy", inline="always")
def stress_rate_values(params, Z, ax, ay, deps, dsig, stress_given):
    """:func:`stress_rate_scalars` with the strain and stress rates as arrays."""
    return stress_rate_scalars(params, Z, ax, ay, deps[0], deps[1], deps[2], dsig[0], dsig[1],
                               dsig[2], stress_given)


@njit(cache=True, error_model="numpy")
def stress_rate_dZ(params, Z, deps, stress_given):
    """d(stress rate)/dZ of the isotropic stiffness (zero if given or direct moduli)."""
    if stress_given or int(params[T_STIFF]) != 1:
        return 0.0, 0.0, 0.0
    _, _, dK, dG = moduli(params, Z)
    return ((dK + dG) * deps[0] + (dK - dG) * deps[1], (dK - dG) * deps[0] + (dK + dG) * deps[1],
            2.0 * dG * deps[2])


@njit(cache=True, error_model="numpy", inline="always")
def kinematics(params, y, Z, ax, ay, deps, dsig, stress_given, out):
    """Write out[0:6] (strain and stress rates); return (status, p, d, sxy, dp, dd, dsxy).

    p = (sxx + syy)/2 must be positive; d = (sxx - syy)/2; the d-prefixed values are rates.
    """
    p = 0.5 * (y[3] + y[4])
    if p <= 0.0:
        return _INVALID, p, 0.0, 0.0, 0.0, 0.0, 0.0
    s0, s1, s2 = stress_rate_values(params, Z, ax, ay, deps, dsig, stress_given)
    out[0] = deps[0]
    out[1] = deps[1]
    out[2] = deps[2]
    out[3] = s0
    out[4] = s1
    out[5] = s2
    return _OK, p, 0.5 * (y[3] - y[4]), y[5], 0.5 * (s0 + s1), 0.5 * (s0 - s1), s2


@njit(cache=True, error_model="numpy", inline="always")
def all_finite(v):
    """True if every entry of the 1-d array v is finite."""
    for k in range(v.shape[0]):
        if not math.isfinite(v[k]):
            return False
    return True


@njit(cache=True, error_model="numpy", inline="always")
def first_finite(v, n):
    """True if the first n entries of v are finite (no slice: cheaper in a hot kernel)."""
    for k in range(n):
        if not math.isfinite(v[k]):
            return False
    return True


@njit(cache=True, error_model="numpy")
def fabric_stress_outputs(y, Z, ax, ay, out):
    """out = (Z, a_c, theta_c in [0, pi), p, q, eta) for the driver's compiled stop events."""
    out[0] = Z
    out[1] = math.hypot(ax, ay)
    out[2] = (0.5 * math.atan2(ay, ax)) % math.pi
    p = 0.5 * (y[3] + y[4])
    out[3] = p
    out[4] = math.hypot(0.5 * (y[3] - y[4]), y[5])
    out[5] = out[4] / p if p > 0.0 else math.nan
    return _OK


# -- the angular grid (bins of width pi/K on [0, pi), centres (k + 1/2) pi/K) -------------------
@njit(cache=True, error_model="numpy", inline="always")
def bin_rotation(K):
    """(cos, sin) of phi = 2 theta at the first bin centre and the rotation between bins."""
    h = math.pi / K
    return math.cos(h), math.sin(h), math.cos(2.0 * h), math.sin(2.0 * h)


@njit(cache=True, error_model="numpy", inline="always")
def bin_moments(v, K):
    """(sum, sum v cos phi, sum v sin phi) over the bins v[6:6+K]."""
    c, s, cr, sr = bin_rotation(K)
    M0 = 0.0
    Mc = 0.0
    Ms = 0.0
    for k in range(K):
        M0 += v[6 + k]
        Mc += v[6 + k] * c
        Ms += v[6 + k] * s
        c, s = c * cr - s * sr, s * cr + c * sr
    return M0, Mc, Ms


@njit(cache=True, error_model="numpy")
def project_bins(v, K):
    """Replace v[6:6+K] by its projection onto 1, cos 2theta, sin 2theta (bin centres)."""
    M0, Mc, Ms = bin_moments(v, K)
    c, s, cr, sr = bin_rotation(K)
    for k in range(K):
        v[6 + k] = (M0 + 2.0 * (Mc * c + Ms * s)) / K
        c, s = c * cr - s * sr, s * cr + c * sr


# -- closure: normal part of the deviator -------------------------------------------------------
@njit(cache=True, error_model="numpy", inline="always")
def closure_kappa(params):
    """kappa = a_t/a_n of the closure, or -1 for the omega_n closure."""
    code = int(params[T_CLOSURE])
    if code == 0:
        return -1.0
    if code == 1:
        return params[I_KAPPA]
    return 1.0


@njit(cache=True, error_model="numpy", inline="always")
def normal_deviator(params, p, d, sxy, ax, ay):
    """Normal part (dn, sxyn) of the deviator (d, sxy) = ((sxx - syy)/2, sxy) [Pa] and c0.

    (ax, ay) = a_c (cos 2 theta_c, sin 2 theta_c). c0 = m_v lbar f0 / 4 (kappa closures only).
    """
    kap = closure_kappa(params)
    if kap < 0.0:
        w = params[I_OMEGA]
        return w * d, w * sxy, 0.0
    den = 2.0 * (1.0 + kap) - ax * ax - ay * ay
    c0 = ((1.0 + kap) * p - (ax * d + ay * sxy)) / den
    return (d + kap * c0 * ax) / (1.0 + kap), (sxy + kap * c0 * ay) / (1.0 + kap), c0


@njit(cache=True, error_model="numpy", inline="always")
def normal_deviator_rate(params, p, d, sxy, ax, ay, c0, dp, dd, dsxy, dax, day):
    """Rate of (dn, sxyn) for stress rate (dp, dd, dsxy) and fabric rate (dax, day)."""
    kap = closure_kappa(params)
    if kap < 0.0:
        w = params[I_OMEGA]
        return w * dd, w * dsxy
    den = 2.0 * (1.0 + kap) - ax * ax - ay * ay
    dnum = (1.0 + kap) * dp - (dax * d + ax * dd + day * sxy + ay * dsxy)
    dden = -2.0 * (ax * dax + ay * day)
    dc0 = (dnum - c0 * dden) / den
    return ((dd + kap * (dc0 * ax + c0 * dax)) / (1.0 + kap),
            (dsxy + kap * (dc0 * ay + c0 * day)) / (1.0 + kap))


@njit(cache=True, error_model="numpy", inline="always")
def p0_direction(params, p0, p, d, sxy, c, s):
    """P(0|theta) = P0 max(0, 1 - P0_slope n.s.n / p), n.s.n = d cos phi + sxy sin phi."""
    slope = params[I_P0SLOPE]
    if slope == 0.0:
        return p0
    return p0 * max(0.0, 1.0 - slope * (d * c + sxy * s) / p)


@njit(cache=True, error_model="numpy", inline="always")
def gain_weights(params):
    """Gap-fabric weight coefficients: dZ_gain(theta) ~ amp (1 + wc cos phi + ws sin phi) E<v>_+.

    amp = rho_g lbar / dbar with dbar = 2 <R> (docs/theory.md, "Gain law");
    (wc, ws) = a_g (cos, sin) 2 theta_g.
    """
    amp = params[I_RHOG] * params[I_LBAR] / (2.0 * params[I_RMEAN])
    ag = params[I_AG]
    if ag == 0.0:  # an isotropic gap fabric (the default): no trigonometry per call
        return amp, 0.0, 0.0
    tg = 2.0 * params[I_THETAG]
    return amp, ag * math.cos(tg), ag * math.sin(tg)
