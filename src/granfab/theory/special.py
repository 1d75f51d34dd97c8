"""Hand-written numba special functions the generated kernels call.

numba's ``math`` module has ``erf``, ``erfc``, ``gamma`` and ``lgamma`` but no incomplete gamma
function, which the gamma force-PDF family (docs/theory.md) needs for its CDF. The regularised lower
incomplete gamma function is computed here by its power series for ``y < a + 1`` and by the
Lentz continued fraction of the upper function otherwise (Numerical Recipes, Press et al. 2007,
§6.2), to about 1e-15 relative accuracy.
"""

from __future__ import annotations

import math

from numba import njit

_EPS = 1e-16
_TINY = 1e-300
_MAX_ITER = 500


@njit(cache=True, error_model="numpy")
def gammainc_p(a, y):
    """Regularised lower incomplete gamma P(a, y) = γ(a, y)/Γ(a), a > 0, y ≥ 0 [-].

    Returns NaN for a ≤ 0 or y < 0 (the callers check their inputs).
    """
    if a <= 0.0 or y < 0.0 or math.isnan(y):
        return math.nan
    if y == 0.0:
        return 0.0
    if math.isinf(y):
        return 1.0
    log_pref = a * math.log(y) - y - math.lgamma(a)
    if y < a + 1.0:
        term = 1.0 / a
        total = term
        ap = a
        for _ in range(_MAX_ITER):
            ap += 1.0
            term *= y / ap
            total += term
            if abs(term) < abs(total) * _EPS:
                break
        return min(1.0, total * math.exp(log_pref))
    b = y + 1.0 - a
    c = 1.0 / _TINY
    d = 1.0 / b
    h = d
    for i in range(1, _MAX_ITER):
        an = -i * (i - a)
        b += 2.0
        d = an * d + b
        if abs(d) < _TINY:
            d = _TINY
        c = b + an / c
        if abs(c) < _TINY:
            c = _TINY
        d = 1.0 / d
        delta = d * c
        h *= delta
        if abs(delta - 1.0) < _EPS:
            break
    return max(0.0, 1.0 - math.exp(log_pref) * h)
