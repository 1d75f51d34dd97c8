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
* ``B(m, s) = s b(m/s)`` with ``b(u) = pdf(u) - u Phi(-u)``, which is read from a table of
  polynomials (:func:`standard_bracket`: degree 9 on intervals of 0.5 over [-8, 8], its
  Chebyshev interpolant, within 2e-14 of b; ``b = -u`` below and 0 above): no exponential and
  no erfc per node, about half the cost of the two;
* the periodic trapezoidal rule converges exponentially, but how fast depends on the state
  (the spread against the variation of m; how close ``r = |(g1, g2)|`` is to p), so the number
  of nodes is chosen per call: 12, then nested doublings (every earlier node kept) until two
  successive rules agree to ``NESTED_TOL`` of the loss rate (or of 1e-3 s when the losses are
  smaller than that), at most ``MAX_NODES``. Along the family runs 24 nodes suffice on 71 % of
  the calls and 48 on the rest; states where m changes sign over a few degrees (small ``s_f``)
  or ``r`` near p take up to 96. Where the count changes with the state the moments step by
  about the rule's error (below 1e-6 of the loss rate), which a finite difference of the rate
  may see.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit
from numpy.polynomial import chebyshev

from granfab_models._arc_moments import deviator_size

FIRST_NODES = 12  # the coarsest rule; each refinement doubles it
REFINEMENTS = 3  # doublings at most: 96 nodes
MAX_NODES = FIRST_NODES * 2**REFINEMENTS
NESTED_TOL = 1e-5  # two successive rules agree to this fraction of the loss rate
_FLOOR = 1e-3  # ... or of this fraction of the spread, when the losses are smaller
_TWO_PI = 2.0 * math.pi
_INV_SQRT2 = 1.0 / math.sqrt(2.0)
_INV_SQRT2PI = 1.0 / math.sqrt(2.0 * math.pi)
# (cos, sin) of the step 2 pi / n and of half of it, for n = FIRST_NODES, 2 FIRST_NODES, ...
_STEPS = tuple((math.cos(_TWO_PI / n), math.sin(_TWO_PI / n), math.cos(math.pi / n),
                math.sin(math.pi / n)) for n in (FIRST_NODES * 2**k for k in range(REFINEMENTS)))

BRACKET_RANGE = 8.0  # b(u) = -u below -8 and 0 above 8, to within b(8) < 1e-16
_PIECE = 0.5  # the width of one polynomial piece
_DEGREE = 9
_N_PIECES = int(2.0 * BRACKET_RANGE / _PIECE)


def exact_bracket(u: float) -> float:
    """b(u) = pdf(u) - u Phi(-u) from exp and erfc (what the table interpolates)."""
    return math.exp(-0.5 * u * u) * _INV_SQRT2PI - u * 0.5 * math.erfc(u * _INV_SQRT2)


def _bracket_table() -> np.ndarray:
    """Monomial coefficients (highest first, in y in [-1, 1] across the piece) of the Chebyshev
    interpolant of b on each piece, read-only."""
    table = np.empty((_N_PIECES, _DEGREE + 1))
    for j in range(_N_PIECES):
        lo = -BRACKET_RANGE + j * _PIECE

        def f(y, lo=lo):
            return np.array([exact_bracket(lo + 0.5 * _PIECE * (v + 1.0)) for v in y])

        table[j] = chebyshev.cheb2poly(chebyshev.chebinterpolate(f, _DEGREE))[::-1]
    table.flags.writeable = False
    return table


_TABLE = _bracket_table()


@njit(cache=True, error_model="numpy", inline="always")
def standard_bracket(u):
    """b(u) = pdf(u) - u Phi(-u) >= 0, the lost fraction per unit spread at m = u s [-]."""
    if u >= BRACKET_RANGE:
        return 0.0
    if u <= -BRACKET_RANGE:
        return -u
    t = (u + BRACKET_RANGE) * (1.0 / _PIECE)
    j = min(max(int(t), 0), _N_PIECES - 1)  # NaN: any piece, and the NaN goes through
    y = 2.0 * (t - j) - 1.0
    acc = _TABLE[j, 0]
    for i in range(1, _DEGREE + 1):
        acc = acc * y + _TABLE[j, i]
    return acc


@njit(cache=True, error_model="numpy")
def mean_square_ratio(p, g1, g2, H0, H1, H2):
    """Mean over phi in [0, 2 pi) of ((H0 + H1 cos + H2 sin) / (p + g1 cos + g2 sin))^2.

    In the frame of g (``g = p + r cos psi``, ``rho = sqrt(p^2 - r^2)``, p > r): mean 1/g^2 =
    p/rho^3, cos/g^2 = -r/rho^3, cos^2/g^2 = (p^2 + p rho - rho^2)/((p + rho) rho^3), sin^2/g^2
    = 1/((p + rho) rho), the odd ones vanish; written without the cancellations of small r.
    """
    r = deviator_size(g1, g2)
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
    """Sums over n nodes, phi stepped by (cd, sd) from (c, s), of b(m/s) w times 1, cos, sin.

    q = (p, g1, g2, H0, H1, H2, ax, ay, 1/s)."""
    p, g1, g2, H0, H1, H2, ax, ay, ispread = q
    S0 = 0.0
    Sc = 0.0
    Ss = 0.0
    for _ in range(n):
        m = (H0 + H1 * c + H2 * s) / (p + g1 * c + g2 * s)
        v = standard_bracket(m * ispread) * (1.0 + ax * c + ay * s)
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
    q = (p, g1, g2, H0, H1, H2, w[0], w[1], 1.0 / spread)
    n = FIRST_NODES
    step = _TWO_PI / n * spread  # B = s b(m/s): the spread goes with the weights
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
