"""The per-state limits every integrator of the driver works with: the bounds an accepted state
must keep and the floors of the relative error measures.

Both the compiled drives (:mod:`granfab.driver.run`) and the reference integrator
(:mod:`granfab.driver.reference`) use them, so they live here, below both.
"""

from __future__ import annotations

import numpy as np


def state_bounds(law) -> tuple[np.ndarray, np.ndarray]:
    """Bounds every accepted state must keep: the law's declared variable bounds (a variable
    declared ``periodic``, an angle, is left free: it wraps)."""
    lo = np.full(law.n_state, -np.inf)
    hi = np.full(law.n_state, np.inf)
    for k, v in enumerate(law.state_variables):
        if v.periodic:
            continue
        lo[6 + k] = v.lower
        hi[6 + k] = v.upper
    return lo, hi


def error_floors(law, y0: np.ndarray) -> np.ndarray:
    """Floors of the relative error measures: strain 1e-9, stress 1e-9 max(|σ0|, 1 Pa),
    internal variables 1e-6 max(|y0|, 1)."""
    y0 = np.asarray(y0, float)
    f = np.empty(y0.shape)
    f[..., 0:3] = 1e-9
    s = np.maximum(np.linalg.norm(y0[..., 3:6], axis=-1, keepdims=True), 1.0)
    f[..., 3:6] = 1e-9 * s
    f[..., 6:] = 1e-6 * np.maximum(np.abs(y0[..., 6:]), 1.0)
    return f
