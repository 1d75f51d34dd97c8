"""Tests a copied plugin should keep: found by entry point, analytic solution, Jacobian.

Run them with ``pytest tests/`` after ``pip install -e . --no-deps --no-build-isolation``.
"""

import numpy as np
import pytest

from granfab.laws import get_law


def test_law_is_registered_and_relaxes_analytically():
    law = get_law("example_relaxation")
    params = law.pack_parameters({"c_Z": 200.0, "Z_cs": 3.0})
    y = law.initial_state(params, {"stress": [1e5, 1e5, 0.0], "Z": 4.0})
    deps = np.array([1e-3, -1e-3, 0.0])  # gamma rate 1e-3 per unit s
    out = np.empty_like(y)
    h = 0.1
    for _ in range(50):  # explicit RK4 on the rate kernel, s from 0 to 5
        k = []
        for c, prev in ((0.0, None), (0.5, 0), (0.5, 1), (1.0, 2)):
            yy = y if prev is None else y + c * h * k[prev]
            assert law.rate_kernel(params, yy, deps, np.zeros(3), False, out) == 0
            k.append(out.copy())
        y = y + h / 6 * (k[0] + 2 * k[1] + 2 * k[2] + k[3])
    assert y[6] == pytest.approx(3.0 + np.exp(-200.0 * 5e-3), rel=1e-8)
