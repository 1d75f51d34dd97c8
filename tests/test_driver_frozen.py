"""The frozen (linear elastic) law under every control mode against the closed form.

For linear elasticity Δσ = D Δε, so a segment's rows E Δε + S Δσ = R give
(E + S D) Δε = R exactly: the driver must land on that answer with every integrator.
"""

import numpy as np
import pytest
from granfab_dem.loadpath import loads_path

from granfab.driver import drive, paths

K, G = 1.0e6, 4.0e5
D = np.array([[K + G, K - G, 0.0], [K - G, K + G, 0.0], [0.0, 0.0, 2.0 * G]])
SIG0 = np.array([1.0e5, 0.8e5, 0.0])
INTEGRATORS = ["forward_euler", "heun", "rk4", "adaptive", "backward_euler"]


def closed_form(path, eps0=None, sig0=SIG0):
    eps = np.zeros(3) if eps0 is None else eps0.copy()
    sig = sig0.copy()
    for seg in path.segments:
        E, S, R = seg.linear_form(eps, sig)
        de = np.linalg.solve(E + S @ D, R)
        eps, sig = eps + de, sig + D @ de
    return eps, sig


def run(path, method="rk4", **kw):
    return drive("frozen", path, method, params={"K": K, "G": G},
                 initial={"stress": SIG0.tolist(), "Z": 4.2, "a_c": 0.1}, **kw)


PRESETS = {
    "drained": paths.drained_biaxial(2e-3, 7),
    "isochoric": paths.isochoric_biaxial(2e-3, 7),
    "constant_p": paths.constant_p_biaxial(2e-3, 7),
    "isotropic": paths.isotropic(2.0e5, 5),
    "oedometric": paths.oedometric(1e-3, 5),
    "simple_shear": paths.simple_shear(1e-3, 5),
    "cyclic": paths.cyclic_axial(1e-4, 2, 4),
}


@pytest.mark.parametrize("method", INTEGRATORS)
@pytest.mark.parametrize("name", sorted(PRESETS))
def test_every_preset_and_integrator_matches_the_closed_form(name, method):
    path = PRESETS[name]
    r = run(path, method)
    eps, sig = closed_form(path)
    np.testing.assert_allclose(r.final[0:3], eps, rtol=1e-10, atol=1e-15)
    np.testing.assert_allclose(r.final[3:6], sig, rtol=1e-10, atol=1e-6)
    # the structure of the frozen law never moves
    assert r.final[6] == 4.2 and r.final[7] == 0.1


def test_general_linear_form_and_p_q_rows_from_toml():
    path = loads_path("""
        [[segment]]
        steps = 3
        [segment.linear]
        E = [[1, 1, 0], [0, 0, 0], [0, 0, 1]]
        S = [[0, 0, 0], [1, -2, 0], [0, 0, 0]]
        R = [1e-4, 5e3, 2e-5]
        [[segment]]
        steps = 4
        p = { stress = 1.5e5 }
        eq = { strain_increment = -3e-4 }
        xy = "hold"
    """)
    r = run(path)
    eps, sig = closed_form(path)
    np.testing.assert_allclose(r.final[0:3], eps, rtol=1e-10, atol=1e-15)
    np.testing.assert_allclose(r.final[3:6], sig, rtol=1e-10)
    assert 0.5 * (r.final[3] + r.final[4]) == pytest.approx(1.5e5, rel=1e-12)


def test_strain_path_rows_are_linear_in_the_step():
    r = run(paths.drained_biaxial(1e-3, 10))
    # each row adds the same axial strain and the lateral stress never moves
    np.testing.assert_allclose(np.diff(r.y[:, 0]), 1e-4, rtol=1e-12)
    np.testing.assert_allclose(r.y[:, 4], SIG0[1], rtol=1e-14)
    assert r.n_rhs[1:].min() > 0 and len(r.y) == 11


def test_measured_mode_imposes_strain_and_stress(tmp_path):
    csv = tmp_path / "m.csv"
    csv.write_text("strain_xx,strain_yy,strain_xy,stress_xx,stress_yy,stress_xy\n"
                   "0,0,0,1e5,0.8e5,0\n1e-4,-2e-5,0,1.3e5,0.7e5,1e3\n")
    from granfab_dem.loadpath import load_path
    r = run(load_path(csv, controls={"xx": "strain", "yy": "stress", "xy": "stress"}))
    eps, sig = closed_form(load_path(csv, controls={"xx": "strain", "yy": "stress",
                                                    "xy": "stress"}))
    np.testing.assert_allclose(r.final[3:6], sig, rtol=1e-10)
    from granfab_dem.loadpath import from_series
    both = from_series(np.array([[0, 0, 0], [1e-4, -2e-5, 0]]),
                       np.array([[1e5, 0.8e5, 0], [1.3e5, 0.7e5, 1e3]]), "measured")
    r2 = run(both)
    np.testing.assert_allclose(r2.final[0:6], [1e-4, -2e-5, 0, 1.3e5, 0.7e5, 1e3], rtol=1e-12)
