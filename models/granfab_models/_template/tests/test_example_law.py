"""Tests a copied plugin should keep: found by entry point, an analytic solution, the Jacobian
against central differences, positive homogeneity, the tangent, the parameters read by name.

Run them with ``pytest tests/`` after ``pip install -e .`` (docs/plugins.md).
"""

import numpy as np
import pytest

from granfab.laws import get_law

#: strain rates of several directions (xx, yy, xy), with and without a volume change
DIRECTIONS = [np.array([1e-3, -1e-3, 0.0]), np.array([1e-3, -2e-4, 3e-4]),
              np.array([0.0, 0.0, 1e-3]), np.array([-4e-4, 7e-4, -2e-4])]


def _law():
    return get_law("example_relaxation")  # through the entry point: the plugin is installed


def _state(law, params):
    return law.initial_state(params, {"stress": [1e5, 0.8e5, 0.1e5], "Z": 4.0, "a_c": 0.1,
                                      "theta_c": 0.3})


def _rate(law, params, y, deps, dsig, given):
    out = np.empty_like(y)
    assert law.rate_kernel(params, y, deps, dsig, given, out) == 0
    return out


def test_law_is_registered_and_relaxes_analytically():
    law = _law()
    params = law.pack_parameters({"c_Z": 200.0, "Z_cs": 3.0})
    y = law.initial_state(params, {"stress": [1e5, 1e5, 0.0], "Z": 4.0})
    deps = np.array([1e-3, -1e-3, 0.0])  # gamma rate 1e-3 per unit s
    h = 0.1
    for _ in range(50):  # explicit RK4 on the rate kernel, s from 0 to 5
        k = []
        for c, prev in ((0.0, None), (0.5, 0), (0.5, 1), (1.0, 2)):
            yy = y if prev is None else y + c * h * k[prev]
            k.append(_rate(law, params, yy, deps, np.zeros(3), False))
        y = y + h / 6 * (k[0] + 2 * k[1] + 2 * k[2] + k[3])
    assert y[6] == pytest.approx(3.0 + np.exp(-200.0 * 5e-3), rel=1e-8)


@pytest.mark.parametrize("given", [False, True])
@pytest.mark.parametrize("deps", DIRECTIONS, ids=range(len(DIRECTIONS)))
def test_jacobian_equals_central_differences(deps, given):
    law = _law()
    params = law.pack_parameters({})
    y = _state(law, params)
    dsig = np.array([300.0, -50.0, 20.0])
    J = np.empty((law.n_state, law.n_state))
    assert law.jacobian_kernel(params, y, deps, dsig, given, J) == 0
    Jfd = np.empty_like(J)
    for j in range(law.n_state):
        e = np.zeros_like(y)
        e[j] = 1e-6 * max(abs(y[j]), 1e-2)
        Jfd[:, j] = (_rate(law, params, y + e, deps, dsig, given)
                     - _rate(law, params, y - e, deps, dsig, given)) / (2 * e[j])
    assert np.abs(Jfd).max() > 0.0
    np.testing.assert_allclose(J, Jfd, rtol=1e-7, atol=1e-9 * np.abs(Jfd).max())


@pytest.mark.parametrize("given", [False, True])
@pytest.mark.parametrize("deps", DIRECTIONS, ids=range(len(DIRECTIONS)))
def test_rate_is_positively_homogeneous_of_degree_one(deps, given):
    """rate(c deps, c dsig) = c rate(deps, dsig) for every c > 0 (rate independence)."""
    law = _law()
    params = law.pack_parameters({})
    y = _state(law, params)
    dsig = np.array([300.0, -50.0, 20.0])
    base = _rate(law, params, y, deps, dsig, given)
    for c in (1e-3, 0.5, 3.0, 1e4):
        np.testing.assert_allclose(_rate(law, params, y, c * deps, c * dsig, given), c * base,
                                   rtol=1e-13, atol=1e-300)


def test_tangent_equals_the_stress_rate_derivative():
    law = _law()
    params = law.pack_parameters({"K": 2e6, "G": 7e5})
    y = _state(law, params)
    D = np.empty((3, 3))
    assert law.tangent_kernel(params, y, DIRECTIONS[1], D) == 0
    for j in range(3):
        e = np.zeros(3)
        e[j] = 1e-6
        col = (_rate(law, params, y, e, np.zeros(3), False)[3:6]
               - _rate(law, params, y, -e, np.zeros(3), False)[3:6]) / 2e-6
        np.testing.assert_allclose(D[:, j], col, rtol=1e-8)


def test_the_kernel_reads_each_parameter_by_its_name():
    """The rate equals the law's formula evaluated with the parameters unpacked by name, for
    values that differ from each other and from the defaults (a slot read by the wrong index
    would show)."""
    law = _law()
    values = {"K": 1.7e6, "G": 0.6e6, "c_Z": 123.0, "Z_cs": 2.9, "c_a": 45.0, "a_max": 0.35}
    params = law.pack_parameters(values)
    p = law.unpack_parameters(params)
    assert p == pytest.approx(values)
    y = _state(law, params)
    deps = DIRECTIONS[1]
    out = _rate(law, params, y, deps, np.zeros(3), False)
    gx, gy = 0.5 * (deps[0] - deps[1]), deps[2]
    g = np.hypot(gx, gy)
    expected_stress = [(p["K"] + p["G"]) * deps[0] + (p["K"] - p["G"]) * deps[1],
                       (p["K"] - p["G"]) * deps[0] + (p["K"] + p["G"]) * deps[1],
                       2.0 * p["G"] * deps[2]]
    np.testing.assert_allclose(out[3:6], expected_stress, rtol=1e-14)
    assert out[6] == pytest.approx(-p["c_Z"] * (y[6] - p["Z_cs"]) * g, rel=1e-14)
    np.testing.assert_allclose(out[7:9], [p["c_a"] * (p["a_max"] * gx - y[7] * g),
                                          p["c_a"] * (p["a_max"] * gy - y[8] * g)], rtol=1e-14)
