"""Exact loss moments of the second-order law on its loss sector (no quadrature).

Without force scatter and with a direction-independent P(0), the rate-form loss density of
``loss_gain_2nd`` is ``P0 <-m>_+ w(phi)`` with ``m = h/g - d eps_v``: a ratio of first
harmonics ``h = h0 + h1 cos phi + h2 sin phi`` (the rate of n.sigma.n from the closure) over ``g
= p + g1 cos phi + g2 sin phi > 0`` (n.sigma.n itself), times the fabric weight ``w = 1 + ax cos
phi + ay sin phi``. Its moments with 1, cos phi, sin phi over the sector where ``m < 0`` reduce,
in the frame psi = phi - phi_g of g, to the basis integrals

    F_n = int e^{i n psi} / (p + r cos psi) d psi,  n = 0..3,   E_n = int e^{i n psi} d psi,

over the sector. ``F_0`` is the arctangent form of the tangent half-angle substitution and
``Im F_1`` a logarithm; the others follow from ``(r/2)(F_{n+1} + F_{n-1}) + p F_n = E_n``. That
recurrence loses a factor of about 2p/r per step, so for ``r/p < K_SERIES`` the F_n are summed
instead from the Fourier series ``1/(p + r cos psi) = (1/sqrt(p^2 - r^2)) sum_m (-beta)^|m|
e^{i m psi}``, ``beta = k/(1 + sqrt(1 - k^2))``, whose tail beyond the harmonics the numerator
reaches collapses into one running sum. The recurrence is 2-3x cheaper than the series (23 ns
against 47-68 ns), so the switch sits as low as accuracy allows: at r/p = 0.1 the recurrence's
error is about 2e-12 relative; elsewhere both are within a few 1e-13 of adaptive quadrature.
"""

from __future__ import annotations

import math

from numba import njit

K_SERIES = 0.1  # r/p below which the Fourier series replaces the (cheaper) recurrence
_TAIL_TOL = 1e-17  # series terms are summed until beta^j falls below this
_TWO_PI = 2.0 * math.pi
_THIRD = 1.0 / 3.0  # divisions on the hot path are taken as products with reciprocals


@njit(cache=True, error_model="numpy", inline="always")
def deviator_size(g1, g2):
    """sqrt(g1^2 + g2^2); near isotropy (squares below 1e-290, subnormal and short of digits)
    by hypot, so the direction g / |g| keeps its digits. The same square root elsewhere."""
    r2 = g1 * g1 + g2 * g2
    return math.sqrt(r2) if r2 > 1e-290 else math.hypot(g1, g2)


@njit(cache=True, error_model="numpy", inline="always")
def _half_angle(c, s):
    """(cos x/2, sin x/2) of one branch for (cos x, sin x) = (c, s), stable for every x."""
    if c >= 0.0:
        ch = math.sqrt(0.5 * (1.0 + c))
        return ch, s / (2.0 * ch)
    sh = math.copysign(math.sqrt(0.5 * (1.0 - c)), s)
    return s / (2.0 * sh), sh


@njit(cache=True, error_model="numpy")
def _basis_recurrence(p, r, ir, ca, cb, cc, sc, hc, plain):
    """(A0..A3, B1..B3) = Re, Im of F_n by the closed forms and the recurrence (r/p large).

    ca, cb: cosines of the sector's ends in the psi frame; (cc, sc): its centre; hc: cosine of
    its half-length hw; ir = 1/r; ``plain``: the plain integrals E_n = C_n + i S_n as the tuple
    (C0, C1, S1, C2, S2, C3, S3) (E_3 is not used here). Full circle: hc = -1.
    The ends' half angles are the centre's turned by -+hw/2, which keeps the sines of hw and
    of the ends (two square roots and a division) off the chain to the arctangent.
    """
    E0r, E1r, E1i, E2r, E2i, _, _ = plain
    t = math.sqrt((p - r) / (p + r))
    two_over_root = 2.0 / math.sqrt((p - r) * (p + r))  # off the atan2 chain: A0 is a product
    kc, ks = _half_angle(cc, sc)
    wc = math.sqrt(0.5 * (1.0 + hc))  # cos, sin of hw/2, hw in [0, pi]
    ws = math.sqrt(0.5 * (1.0 - hc))
    uc = kc * wc + ks * ws  # the start's half angle: the centre's minus hw/2
    us = ks * wc - kc * ws
    vc = kc * wc - ks * ws  # the end's: plus hw/2
    vs = ks * wc + kc * ws
    ux, uy = uc, t * us
    vx, vy = vc, t * vs
    dtheta = math.atan2(ux * vy - uy * vx, ux * vx + uy * vy)
    if hc <= -1.0:
        dtheta = math.pi
    A0 = dtheta * two_over_root
    A1 = (E0r - p * A0) * ir
    B1 = -math.log1p(r * (cb - ca) / (p + r * ca)) * ir
    two_r = 2.0 * ir
    A2 = two_r * (E1r - p * A1) - A0
    B2 = two_r * (E1i - p * B1)
    A3 = two_r * (E2r - p * A2) - A1
    B3 = two_r * (E2i - p * B2) - B1
    return A0, A1, A2, A3, B1, B2, B3


@njit(cache=True, error_model="numpy")
def _basis_series(p, r, ca, sa, cb, sb, plain):
    """(A0..A3, B1..B3) from the Fourier series of 1/(p + r cos psi) (r/p small); ``plain`` as
    in :func:`_basis_recurrence`."""
    E0r, E1r, E1i, E2r, E2i, E3r, E3i = plain
    k = r / p
    root = math.sqrt((1.0 - k) * (1.0 + k))
    f = 1.0 / (p * root)
    q = -k / (1.0 + root)  # -beta
    # tail T = sum_{j >= 4} q^(j-4) E_j, E_j = (e^{i j psi_b} - e^{i j psi_a}) / (i j)
    ar, ai = ca, sa  # e^{i psi} at the ends, raised to the j-th power as j runs
    br, bi = cb, sb
    pa_r, pa_i = ca, sa
    pb_r, pb_i = cb, sb
    for _ in range(2):  # to the third power; the loop steps to the j-th before using it
        pa_r, pa_i = pa_r * ar - pa_i * ai, pa_r * ai + pa_i * ar
        pb_r, pb_i = pb_r * br - pb_i * bi, pb_r * bi + pb_i * br
    Tr = 0.0
    Ti = 0.0
    w = 1.0
    j = 4
    while True:
        pa_r, pa_i = pa_r * ar - pa_i * ai, pa_r * ai + pa_i * ar
        pb_r, pb_i = pb_r * br - pb_i * bi, pb_r * bi + pb_i * br
        wj = w / j  # (dr + i di) / (i j) = (di - i dr) / j
        Tr += wj * (pb_i - pa_i)
        Ti -= wj * (pb_r - pa_r)
        w *= q
        j += 1
        if abs(w) < _TAIL_TOL:
            break
    # F_n = f [sum_{|j|<=3} q^|j-n| E_j + q^(4-n) T + q^(4+n) conj(T)], E_-j = conj(E_j)
    q2 = q * q
    q3 = q2 * q
    q4 = q2 * q2
    q5 = q4 * q
    q6 = q3 * q3
    q7 = q6 * q
    A0 = f * (E0r + 2.0 * (q * E1r + q2 * E2r + q3 * E3r) + 2.0 * q4 * Tr)
    A1 = f * (E1r + q * (E0r + E2r) + q2 * (E1r + E3r) + q3 * E2r + q4 * E3r
              + (q3 + q5) * Tr)
    B1 = f * (E1i + q * E2i + q2 * (E3i - E1i) - q3 * E2i - q4 * E3i + (q3 - q5) * Ti)
    A2 = f * (E2r + q * (E1r + E3r) + q2 * E0r + q3 * E1r + q4 * E2r + q5 * E3r
              + (q2 + q6) * Tr)
    B2 = f * (E2i + q * (E3i + E1i) - q3 * E1i - q4 * E2i - q5 * E3i + (q2 - q6) * Ti)
    A3 = f * (E3r + q * E2r + q2 * E1r + q3 * E0r + q4 * E1r + q5 * E2r + q6 * E3r
              + (q + q7) * Tr)
    B3 = f * (E3i + q * E2i + q2 * E1i - q4 * E1i - q5 * E2i - q6 * E3i + (q - q7) * Ti)
    return A0, A1, A2, A3, B1, B2, B3


@njit(cache=True, error_model="numpy")
def loss_arc_moments(p, g1, g2, h0, h1, h2, depsv, ax, ay):
    """Integrals over phi in [0, 2 pi) of <-m>_+ (1 + ax cos phi + ay sin phi) {1, cos, sin}.

    m = (h0 + h1 cos phi + h2 sin phi) / (p + g1 cos phi + g2 sin phi) - depsv, with p >
    sqrt(g1^2 + g2^2) (every normal force positive). Exact closed forms (module docstring).
    """
    H0 = h0 - depsv * p
    H1 = h1 - depsv * g1
    H2 = h2 - depsv * g2
    R = math.sqrt(H1 * H1 + H2 * H2)
    tiny = R <= 1e-300 * (1.0 + abs(H0))
    if (tiny and H0 >= 0.0) or (not tiny and H0 >= R):
        return 0.0, 0.0, 0.0  # no direction loses contacts
    full = tiny or -H0 >= R
    r = deviator_size(g1, g2)
    ir = 1.0 / r if r > 0.0 else 0.0
    cg, sg = (g1 * ir, g2 * ir) if r > 0.0 else (1.0, 0.0)
    if full:
        ca, sa, cb, sb = 1.0, 0.0, 1.0, 0.0
        cc, sc = -1.0, 0.0
        hc, hs = -1.0, 0.0
        E0r = _TWO_PI
    else:
        # the sector H < 0: centred on -(H1, H2)/R, half-width hw with cos hw = H0/R
        iR = 1.0 / R
        cc = -(H1 * cg + H2 * sg) * iR  # its centre, in the psi frame
        sc = -(H2 * cg - H1 * sg) * iR
        hc = H0 * iR
        hs = math.sqrt(max(0.0, (1.0 - hc) * (1.0 + hc)))
        ca = cc * hc + sc * hs
        sa = sc * hc - cc * hs
        cb = cc * hc - sc * hs
        sb = sc * hc + cc * hs
        # the arc's length 2 hw: acos is the cheaper, atan2 the better conditioned near the ends
        E0r = 2.0 * (math.acos(hc) if abs(hc) < 0.9 else math.atan2(hs, hc))
    # E_n = (e^{i n psi_b} - e^{i n psi_a}) / (i n): C_n = Re, S_n = Im
    c2a, s2a = ca * ca - sa * sa, 2.0 * ca * sa
    c2b, s2b = cb * cb - sb * sb, 2.0 * cb * sb
    c3a, s3a = c2a * ca - s2a * sa, s2a * ca + c2a * sa
    c3b, s3b = c2b * cb - s2b * sb, s2b * cb + c2b * sb
    E1r, E1i = sb - sa, ca - cb
    E2r, E2i = 0.5 * (s2b - s2a), 0.5 * (c2a - c2b)
    E3r, E3i = (s3b - s3a) * _THIRD, (c3a - c3b) * _THIRD
    plain = (E0r, E1r, E1i, E2r, E2i, E3r, E3i)
    if r < K_SERIES * p:
        A0, A1, A2, A3, B1, B2, B3 = _basis_series(p, r, ca, sa, cb, sb, plain)
    else:
        A0, A1, A2, A3, B1, B2, B3 = _basis_recurrence(p, r, ir, ca, cb, cc, sc, hc, plain)
    # numerator h w in the psi frame: P0 + Pc1 cos + Ps1 sin + Pc2 cos 2 + Ps2 sin 2
    H1p = h1 * cg + h2 * sg
    H2p = h2 * cg - h1 * sg
    W1 = ax * cg + ay * sg
    W2 = ay * cg - ax * sg
    P0 = h0 + 0.5 * (H1p * W1 + H2p * W2)
    Pc1 = h0 * W1 + H1p
    Ps1 = h0 * W2 + H2p
    Pc2 = 0.5 * (H1p * W1 - H2p * W2)
    Ps2 = 0.5 * (H1p * W2 + H2p * W1)
    I1 = P0 * A0 + Pc1 * A1 + Ps1 * B1 + Pc2 * A2 + Ps2 * B2
    Ic = P0 * A1 + 0.5 * (Pc1 * (A2 + A0) + Ps1 * B2 + Pc2 * (A3 + A1) + Ps2 * (B3 + B1))
    Is = P0 * B1 + 0.5 * (Pc1 * B2 + Ps1 * (A0 - A2) + Pc2 * (B3 - B1) + Ps2 * (A1 - A3))
    J1 = E0r + W1 * E1r + W2 * E1i
    Jc = E1r + 0.5 * (W1 * (E0r + E2r) + W2 * E2i)
    Js = E1i + 0.5 * (W1 * E2i + W2 * (E0r - E2r))
    M1 = depsv * J1 - I1
    Mc = depsv * Jc - Ic
    Ms = depsv * Js - Is
    return M1, cg * Mc - sg * Ms, sg * Mc + cg * Ms
