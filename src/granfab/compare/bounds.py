"""The error a prediction of a drained biaxial DEM test may have: the validation bounds.

One source for the rule that the validation benchmark, the model-precision chart and the
strain-driven law's calibration all judge by: for the changes from the start of the coordination
number (ΔZ) and of the contact-normal anisotropy (Δa_c), the stress ratio eta = q/p and the
volumetric strain eps_v (compression positive), an absolute error within

* ΔZ: max(0.15 |ΔZ_DEM|, 0.05); Δa_c: max(0.15 |Δa_c,DEM|, 0.02);
* eta: 0.03; eps_v: max(0.2 |eps_v,DEM|, 2e-4).
"""

from __future__ import annotations

import numpy as np

QUANTITIES = ("dZ", "da_c", "eta", "eps_v")


def validation_bound(quantity: str, dem_change: np.ndarray | float) -> np.ndarray:
    """The bound of ``quantity`` (one of :data:`QUANTITIES`) for the DEM's value(s)."""
    d = np.abs(np.asarray(dem_change, dtype=float))
    if quantity == "dZ":
        return np.maximum(0.15 * d, 0.05)
    if quantity == "da_c":
        return np.maximum(0.15 * d, 0.02)
    if quantity == "eta":
        return np.full_like(d, 0.03)
    if quantity == "eps_v":
        return np.maximum(0.2 * d, 2.0e-4)
    raise ValueError(f"unknown quantity {quantity!r}; known: {', '.join(QUANTITIES)}")
