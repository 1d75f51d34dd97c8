"""The stress part of ``loss_gain_cs``: a 2D critical-state bounding-surface model whose
stiffness comes from the contact network.

Notation (compression positive, Voigt ``[xx, yy, xy]``, tensor shear): ``p = (sxx + syy)/2``,
deviator ``s = ((sxx - syy)/2, sxy)``, ratio ``r = s/p`` (``|r| = eta = q/p``); strain rates
``eps_v = exx + eyy`` and ``e = ((exx - eyy)/2, exy)`` (``|e|`` is the rate of
``eps_q = (eps_1 - eps_2)/2``). Elasticity ``dp = K d eps_v^e``, ``ds = 2 G de^e`` with moduli
proportional to the contact stiffness and to the coordination above a floor,

    G = k_n gG (Z - zG),   K = k_n gK (Z - zK)

(linear contacts: no pressure dependence but through Z). Plastic flow ``de^p = L n``,
``d eps_v^p = D L`` along the unit deviatoric strain rate ``n``, with (after Dafalias & Manzari
2004 and Li & Dafalias 2012, reduced to 2D, without a yield surface)

    K_p = G h (M_b - r.n) |1 - r.n/M_b|^(m_h - 1) / max((r - r_in).n, b_min)^k_h
    D   = A_d (M_d - r.n)                                  stress-dilatancy (Rowe-type)
    M_b = M exp(-n_b psi)                                  psi > 0
    M_b = M exp(k (n_p (-psi) + n_z <Z - Z_cs>+)),  k = (kappa / 1e4)^a_p,   psi <= 0
    M_d = M exp(n_d' (kappa / 1e4)^a_dl <psi>+ - n_d <-psi>+),
    psi = phi_cs (1 + c_phi p / k_n) - phi

``psi`` is the state parameter in solid fraction (positive loose), ``r_in`` the stress ratio the
loading started from, ``h = h0 (kappa / 1e4)^a_h``, and the peak exponent ``n_p`` is scaled by
``(kappa / 1e4)^a_p`` (a dense packing of stiffer disks peaks lower at the same psi), the loose
side's dilatancy exponent by ``(kappa / 1e4)^a_dl`` (a loose packing of stiffer disks collapses
further at the same psi: at psi ~ 0.03 and kappa >= 1e4 the family's loose runs contract by
9-14e-3 to eps_a = 1e-2, at kappa = 1e3 by 1.5-4e-3); ``n_z``
makes a dense packing resist plastic flow while it has contacts beyond the critical ones to
lose (``M_b`` is then large: a stiff plastic modulus more than a strength). The
exponents shape the hardening: ``k_h`` above 1 keeps the response nearly elastic longer,
``m_h`` above 1 slows the approach to ``M_b`` (the plastic modulus of Dafalias & Manzari 2004
has ``k_h = m_h = 1``). Consistency ``K_p L = (ds - r dp).n`` with the elastic relations gives

    L = <2 G |e| - (r.n) K eps_v> / (K_p + 2 G - (r.n) K D)

At the critical state ``r.n = M`` and ``psi = 0``: ``D = 0`` and ``K_p = 0``, so the stress ratio
and the volume stay while the shear goes on. A dense packing (psi < 0) has ``M_b > M`` (a peak)
and ``M_d < M`` (dilation); a loose one the reverse. The bounding ratio has its own exponent
on each side of the critical state: dense disks show hardly a peak (``n_p`` small) while loose
ones stay far below ``M`` (``n_b`` large); likewise the dilatancy of dense packings turns at
``M_d < M`` (``n_d``) while loose ones contract at a rate ``A_d (M - eta)`` that hardly grows with
psi (``n_d' = n_dl`` small).
"""

from __future__ import annotations

import math
from enum import IntEnum

from numba import njit

from granfab.laws import LawStatus

KAPPA_REF = 1.0e4  # the stiffness number the kappa exponents are relative to
B_MIN = 1.0e-3  # smallest (r - r_in).n in the plastic modulus: elastic at the start
Z_FLOOR = 1.0e-2  # moduli never fall below k_n * g * Z_FLOOR

# slots of the stress model's parameter tuple (the law builds it from its vector)
(S_GG, S_ZG, S_GK, S_ZK, S_M, S_PHICS, S_CPHI, S_H0, S_AH, S_MH, S_KH, S_NB, S_NP, S_ND, S_NDL,
 S_AD, S_AP, S_NZ, S_ADL, S_KAPPA, S_ZCS) = range(21)
N_STRESS = 21



class CsStatus(IntEnum):
    """The stress model's own status code (``loss_gain_cs``'s, beside the loss/gain family's)."""

    ELASTOPLASTIC_INSTABILITY = 10  # the strain-driven tangent lost positiveness (softening)


OK = int(LawStatus.OK)
SOFTENING = int(CsStatus.ELASTOPLASTIC_INSTABILITY)
INVALID = int(LawStatus.INVALID_STATE)


@njit(cache=True, error_model="numpy", inline="always")
def stiffness_factor(q, exponent):
    """(kappa / 1e4)^exponent: how a term scales with the stiffness number."""
    return (q[S_KAPPA] / KAPPA_REF) ** exponent


@njit(cache=True, error_model="numpy", inline="always")
def moduli(q, Z, kn):
    """(K, G) [stress units] at coordination Z for the contact stiffness kn."""
    G = kn * q[S_GG] * max(Z - q[S_ZG], Z_FLOOR)
    K = kn * q[S_GK] * max(Z - q[S_ZK], Z_FLOOR)
    return K, G


@njit(cache=True, error_model="numpy", inline="always")
def state_parameter(q, p, phi, kn):
    """psi = phi_cs(p / k_n) - phi: positive for a packing looser than critical."""
    return q[S_PHICS] * (1.0 + q[S_CPHI] * p / kn) - phi


@njit(cache=True, error_model="numpy", inline="always")
def bounding_ratio(q, psi, Z):
    """M_b, the strength of a state with state parameter ``psi`` and coordination ``Z`` (the
    module docstring)."""
    if psi > 0.0:
        return q[S_M] * math.exp(-q[S_NB] * psi)
    k = stiffness_factor(q, q[S_AP])
    return q[S_M] * math.exp(-q[S_NP] * k * psi + q[S_NZ] * k * max(Z - q[S_ZCS], 0.0))


@njit(cache=True, error_model="numpy", inline="always")
def flow(q, y, de0, de1, de2):
    """Everything the plastic increment needs at state ``y`` for the strain rate ``de``.

    Returns (status, K, G, nd, nx, en, rn, Kp, D): the moduli, the unit deviatoric strain rate
    (nd, nx) and its size en, the ratio along it rn = r.n, the plastic modulus and the
    dilatancy. ``en = 0`` (no deviatoric strain rate) means no plastic flow.
    """
    Z = y[6]
    phi = y[9]
    kn = y[10]
    p = 0.5 * (y[3] + y[4])
    if p <= 0.0 or kn <= 0.0 or not (0.0 < phi < 1.0):
        return INVALID, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0
    K, G = moduli(q, Z, kn)
    ed = 0.5 * (de0 - de1)
    en = math.hypot(ed, de2)
    if en == 0.0:
        return OK, K, G, 1.0, 0.0, 0.0, 0.0, 0.0, 0.0
    nd = ed / en
    nx = de2 / en
    ip = 1.0 / p
    rn = (0.5 * (y[3] - y[4]) * nd + y[5] * nx) * ip
    b = max(rn - (y[11] * nd + y[12] * nx), B_MIN)
    psi = state_parameter(q, p, phi, kn)
    M = q[S_M]
    Mb = bounding_ratio(q, psi, Z)
    if psi > 0.0:
        Md = M * math.exp(q[S_NDL] * stiffness_factor(q, q[S_ADL]) * psi)
    else:
        Md = M * math.exp(q[S_ND] * psi)
    h = q[S_H0] * stiffness_factor(q, q[S_AH])
    x = Mb - rn
    Kp = G * h * x * abs(x / Mb) ** (q[S_MH] - 1.0) / b ** q[S_KH]
    D = q[S_AD] * (Md - rn)
    return OK, K, G, nd, nx, en, rn, Kp, D


@njit(cache=True, error_model="numpy", inline="always")
def plastic_multiplier(K, G, en, rn, Kp, D, depsv):
    """(status, L): the plastic shear-strain rate |de^p| of a strain-driven increment."""
    num = 2.0 * G * en - rn * K * depsv
    if num <= 0.0:
        return OK, 0.0  # elastic unloading or neutral loading
    den = Kp + 2.0 * G - rn * K * D
    if den <= 0.0:
        return SOFTENING, 0.0  # the elastoplastic tangent is no longer positive
    return OK, num / den


@njit(cache=True, error_model="numpy", inline="always")
def stress_rate(q, y, de0, de1, de2):
    """(status, dsxx, dsyy, dsxy, L) of a strain-driven increment."""
    st, K, G, nd, nx, en, rn, Kp, D = flow(q, y, de0, de1, de2)
    if st != OK:
        return st, 0.0, 0.0, 0.0, 0.0
    depsv = de0 + de1
    L = 0.0
    if en > 0.0:
        st, L = plastic_multiplier(K, G, en, rn, Kp, D, depsv)
        if st != OK:
            return st, 0.0, 0.0, 0.0, 0.0
    dp = K * (depsv - D * L)
    dsd = 2.0 * G * (0.5 * (de0 - de1) - L * nd)
    dsxy = 2.0 * G * (de2 - L * nx)
    return OK, dp + dsd, dp - dsd, dsxy, L


@njit(cache=True, error_model="numpy", inline="always")
def plastic_rate_given(q, y, de0, de1, de2, ds0, ds1, ds2):
    """(status, L) when both rates are given (a measured path): the deviatoric strain rate
    along n that the elastic shear modulus does not explain, never negative."""
    st, K, G, nd, nx, en, rn, Kp, D = flow(q, y, de0, de1, de2)
    if st != OK or en == 0.0:
        return st, 0.0
    elastic = (0.5 * (ds0 - ds1) * nd + ds2 * nx) / (2.0 * G)
    return OK, max(en - elastic, 0.0)


@njit(cache=True, error_model="numpy", inline="always")
def tangent_values(q, y, de0, de1, de2, D_out):
    """Write the 3x3 tangent dsig = D_out de for strain rates along ``de``; returns a status.

    Elastic where the increment unloads; otherwise ``D_e - (D_e m)(a^T) / den`` with the flow
    vector ``m = (D/2 + nd, D/2 - nd, nx)`` and the loading vector
    ``a = (G nd - rn K, -G nd - rn K, 2 G nx)``: exact for every rate with the same n.
    """
    st, K, G, nd, nx, en, rn, Kp, D = flow(q, y, de0, de1, de2)
    if st != OK:
        return st
    D_out[0, 0] = K + G
    D_out[0, 1] = K - G
    D_out[0, 2] = 0.0
    D_out[1, 0] = K - G
    D_out[1, 1] = K + G
    D_out[1, 2] = 0.0
    D_out[2, 0] = 0.0
    D_out[2, 1] = 0.0
    D_out[2, 2] = 2.0 * G
    if en == 0.0:
        return OK
    st, L = plastic_multiplier(K, G, en, rn, Kp, D, de0 + de1)
    if st != OK:
        return st
    if L == 0.0:
        return OK
    den = Kp + 2.0 * G - rn * K * D
    m0 = K * D + 2.0 * G * nd
    m1 = K * D - 2.0 * G * nd
    m2 = 2.0 * G * nx
    a0 = (G * nd - rn * K) / den
    a1 = (-G * nd - rn * K) / den
    a2 = 2.0 * G * nx / den
    D_out[0, 0] -= m0 * a0
    D_out[0, 1] -= m0 * a1
    D_out[0, 2] -= m0 * a2
    D_out[1, 0] -= m1 * a0
    D_out[1, 1] -= m1 * a1
    D_out[1, 2] -= m1 * a2
    D_out[2, 0] -= m2 * a0
    D_out[2, 1] -= m2 * a1
    D_out[2, 2] -= m2 * a2
    return OK
