"""Loss moments of the second-order law with a scatter of force increments (``s_f > 0``).

With scatter the lost-rate density of ``loss_gain_2nd`` at direction phi is ``P0 B(m, s) w(phi)``
with ``m = H/g`` the mean relative force change, ``H = H0 + H1 cos phi + H2 sin phi`` (the rate
of n.sigma.n minus d eps_v times it), ``g = p + g1 cos phi + g2 sin phi > 0`` (n.sigma.n), the
fabric weight ``w = 1 + ax cos phi + ay sin phi``, and ``B(m, s) = s pdf(m/s) - m Phi(-m/s)``
the mean of ``<-(m + s xi)>_+`` over a standard normal xi. The spread is ``s = s_f`` times the
root mean square of m over the circle.

Three things keep it cheap:

* the mean of m^2 is a closed form (:func:`mean_square_ratio`): means over the circle of
  ``1/g^2``, ``cos/g^2`` ... in the frame of g, no quadrature pass;
* ``pdf`` and ``Phi`` share one exponential (:func:`normal_pdf_tail`): the normal tail is
  ``exp(-x^2)`` times W. J. Cody's rational approximations of erfc (Cody 1969), accurate to
  about 1e-16 relative;
* the periodic trapezoidal rule converges exponentially, but how fast depends on the state
  (the spread against the variation of m; how close ``r = |(g1, g2)|`` is to p), so the number
  of nodes is chosen per call: 12, then nested doublings (every earlier node kept) until two
  successive rules agree to ``NESTED_TOL`` of the loss rate (or of 1e-3 s when the losses are
  smaller than that), at most ``MAX_NODES``. Along the family runs 24 nodes suffice; states
  where m changes sign over a few degrees (small ``s_f``) or ``r`` near p take 48 or 96.
"""

from __future__ import annotations

import math

from numba import njit

FIRST_NODES = 12  # the coarsest rule; each refinement doubles it
REFINEMENTS = 3  # doublings at most: 96 nodes
MAX_NODES = FIRST_NODES * 2**REFINEMENTS
NESTED_TOL = 1e-5  # two successive rules agree to this fraction of the loss rate
_FLOOR = 1e-3  # ... or of this fraction of the spread, when the losses are smaller
_TWO_PI = 2.0 * math.pi
_INV_SQRT2 = 1.0 / math.sqrt(2.0)
_INV_SQRT2PI = 1.0 / math.sqrt(2.0 * math.pi)
_INV_SQRTPI = 1.0 / math.sqrt(math.pi)
# (cos, sin) of the step 2 pi / n and of half of it, for n = FIRST_NODES, 2 FIRST_NODES, ...
_STEPS = tuple((math.cos(_TWO_PI / n), math.sin(_TWO_PI / n), math.cos(math.pi / n),
                math.sin(math.pi / n)) for n in (FIRST_NODES * 2**k for k in range(REFINEMENTS)))

# W. J. Cody (1969), rational Chebyshev approximations of erf and erfc: erf(x) = x A(x^2)/B(x^2)
# for |x| <= 0.46875; erfc(x) = exp(-x^2) C(x)/D(x) for 0.46875 < x <= 4; erfc(x) = exp(-x^2)/x
# (1/sqrt(pi) - z P(z)/Q(z)), z = 1/x^2, beyond.
_A = (3.16112374387056560e00, 1.13864154151050156e02, 3.77485237685302021e02,
      3.20937758913846947e03, 1.85777706184603153e-1)
_B = (2.36012909523441209e01, 2.44024637934444173e02, 1.28261652607737228e03,
      2.84423683343917062e03)
_C = (5.64188496988670089e-1, 8.88314979438837594e00, 6.61191906371416295e01,
      2.98635138197400131e02, 8.81952221241769090e02, 1.71204761263407058e03,
      2.05107837782607147e03, 1.23033935479799725e03, 2.15311535474403846e-8)
_D = (1.57449261107098347e01, 1.17693950891312499e02, 5.37181101862009858e02,
      1.62138957456669019e03, 3.29079923573345963e03, 4.36261909014324716e03,
      3.43936767414372164e03, 1.23033935480374942e03)
_P = (3.05326634961232344e-1, 3.60344899949804439e-1, 1.25781726111229246e-1,
      1.60837851487422766e-2, 6.58749161529837803e-4, 1.63153871373020978e-2)
_Q = (2.56852019228982242e00, 1.87295284992346725e00, 5.27905102951428412e-1,
      6.05183413124413191e-2, 2.33520497626869185e-3)


@njit(cache=True, error_model="numpy", inline="always")
def normal_pdf_tail(u):
    """(pdf(u), Phi(-u)) of the standard normal, from one exponential (Cody 1969)."""
    x = abs(u) * _INV_SQRT2
    z = x * x
    e = math.exp(-z)
    if x <= 0.46875:
        num = (((_A[4] * z + _A[0]) * z + _A[1]) * z + _A[2]) * z + _A[3]
        den = (((z + _B[0]) * z + _B[1]) * z + _B[2]) * z + _B[3]
        tail = 0.5 - 0.5 * x * num / den  # Phi(-|u|) = erfc(x) / 2
    elif x <= 4.0:
        num = ((((((((_C[8] * x + _C[0]) * x + _C[1]) * x + _C[2]) * x + _C[3]) * x + _C[4]) * x
                  + _C[5]) * x + _C[6]) * x + _C[7])
        den = (((((((x + _D[0]) * x + _D[1]) * x + _D[2]) * x + _D[3]) * x + _D[4]) * x + _D[5]) * x
               + _D[6]) * x + _D[7]
        tail = 0.5 * e * num / den
    else:
        w = 1.0 / z
        num = (((((_P[5] * w + _P[0]) * w + _P[1]) * w + _P[2]) * w + _P[3]) * w + _P[4]) * w
        den = ((((w + _Q[0]) * w + _Q[1]) * w + _Q[2]) * w + _Q[3]) * w + _Q[4]
        tail = 0.5 * e * (_INV_SQRTPI - num / den) / x
    if u < 0.0:
        tail = 1.0 - tail
    return e * _INV_SQRT2PI, tail


@njit(cache=True, error_model="numpy")
def mean_square_ratio(p, g1, g2, H0, H1, H2):
    """Mean over phi in [0, 2 pi) of ((H0 + H1 cos + H2 sin) / (p + g1 cos + g2 sin))^2.

    In the frame of g (``g = p + r cos psi``, ``rho = sqrt(p^2 - r^2)``, p > r): mean 1/g^2 =
    p/rho^3, cos/g^2 = -r/rho^3, cos^2/g^2 = (p^2 + p rho - rho^2)/((p + rho) rho^3), sin^2/g^2
    = 1/((p + rho) rho), the odd ones vanish; written without the cancellations of small r.
    """
    r = math.sqrt(g1 * g1 + g2 * g2)
    if r > 0.0:
        ir = 1.0 / r
        A = (H1 * g1 + H2 * g2) * ir
        B = (H2 * g1 - H1 * g2) * ir
    else:
        A = H1
        B = H2
    rho = math.sqrt((p - r) * (p + r))
    irho3 = 1.0 / (rho * rho * rho)
    ppr = 1.0 / (p + rho)
    return ((H0 * p - 2.0 * A * r) * H0 * irho3
            + A * A * (p * p + p * rho - rho * rho) * ppr * irho3 + B * B * ppr / rho)


@njit(cache=True, error_model="numpy")
def _node_sums(q, c, s, cd, sd, n):
    """Sums over n nodes, phi stepped by (cd, sd) from (c, s), of B(m, s) w times 1, cos, sin.

    q = (p, g1, g2, H0, H1, H2, ax, ay, spread, 1/spread)."""
    p, g1, g2, H0, H1, H2, ax, ay, spread, ispread = q
    S0 = 0.0
    Sc = 0.0
    Ss = 0.0
    for _ in range(n):
        m = (H0 + H1 * c + H2 * s) / (p + g1 * c + g2 * s)
        pdf, tail = normal_pdf_tail(m * ispread)
        v = (spread * pdf - m * tail) * (1.0 + ax * c + ay * s)
        S0 += v
        Sc += v * c
        Ss += v * s
        c, s = c * cd - s * sd, s * cd + c * sd
    return S0, Sc, Ss


@njit(cache=True, error_model="numpy")
def scatter_loss_moments(p, g, h, depsv, w, sf):
    """Integrals over phi in [0, 2 pi) of B(m, s) (1 + ax cos + ay sin) times 1, cos, sin.

    ``g = (g1, g2)``, ``h = (h0, h1, h2)``: ``m = (h0 + h1 cos + h2 sin)/(p + g1 cos + g2 sin) -
    depsv``; ``w = (ax, ay)``; the spread is sf times the root mean square of m (module
    docstring). p > |g| (every normal force positive)."""
    g1, g2 = g
    H0 = h[0] - depsv * p
    H1 = h[1] - depsv * g1
    H2 = h[2] - depsv * g2
    ms = mean_square_ratio(p, g1, g2, H0, H1, H2)
    if ms < 0.0:  # a positive form: a negative value is the rounding of m = 0 (NaN stays NaN)
        ms = 0.0
    spread = sf * math.sqrt(ms)
    if spread == 0.0:  # m = 0 everywhere: nothing is lost
        return 0.0, 0.0, 0.0
    q = (p, g1, g2, H0, H1, H2, w[0], w[1], spread, 1.0 / spread)
    n = FIRST_NODES
    step = _TWO_PI / n
    S0, Sc, Ss = _node_sums(q, 1.0, 0.0, _STEPS[0][0], _STEPS[0][1], n)
    T0 = S0 * step
    Tc = Sc * step
    Ts = Ss * step
    for level in range(len(_STEPS)):
        # the midpoints of the current rule: the rule on 2n nodes keeps every earlier node
        cd, sd, ch, sh = _STEPS[level]
        a0, ac, as_ = _node_sums(q, ch, sh, cd, sd, n)
        S0 += a0
        Sc += ac
        Ss += as_
        n *= 2
        step *= 0.5
        U0 = S0 * step
        Uc = Sc * step
        Us = Ss * step
        diff = max(abs(U0 - T0), abs(Uc - Tc), abs(Us - Ts))
        T0 = U0
        Tc = Uc
        Ts = Us
        if diff <= NESTED_TOL * (abs(U0) + _FLOOR * spread):
            break
    return T0, Tc, Ts
