"""Model-vs-DEM error metrics on curves with known answers."""

import numpy as np
import pytest

from granfab.compare.metrics import change_errors, derived_series, path_errors
from granfab.errors import InputError


def _series(eps, Z, a_c):
    strain = np.zeros((eps.size, 3))
    strain[:, 0] = eps
    stress = np.zeros((eps.size, 3))
    stress[:, 0] = 1.0 + 100 * eps
    stress[:, 1] = 1.0
    return {"strain": strain, "stress": stress, "Z": Z, "a_c": a_c}


def test_identical_curves_have_zero_error_and_a_scaled_model_the_scale_error():
    eps = np.linspace(0, 1e-3, 51)
    dem = _series(eps, 4.0 - 300 * eps, 200 * eps)
    e0 = change_errors(dem, dem, at=[5e-4, 1e-3])
    assert e0["Z"]["0.0005"] == 0.0 and e0["a_c"]["0.001"] == 0.0
    model = _series(eps[::5], 4.0 - 1.2 * 300 * eps[::5], 0.9 * 200 * eps[::5])
    e = change_errors(dem, model, at=[1e-3])
    assert e["Z"]["0.001"] == pytest.approx(0.2, rel=1e-9)
    assert e["a_c"]["0.001"] == pytest.approx(-0.1, rel=1e-9)
    pe = path_errors(dem, model, quantities=("Z",))
    assert 0.0 < pe["Z"] < 0.2


def test_points_outside_the_common_range_are_nan_and_missing_names_are_input_errors():
    eps = np.linspace(0, 1e-3, 11)
    dem = _series(eps, 4 - eps, eps)
    model = _series(eps / 2, 4 - eps / 2, eps / 2)
    assert np.isnan(change_errors(dem, model, at=[9e-4])["Z"]["0.0009"])
    with pytest.raises(InputError, match="theta_n"):
        change_errors(dem, model, at=[1e-4], quantities=("theta_n",))


def test_derived_eta_is_q_over_p():
    eps = np.linspace(0, 1e-3, 3)
    d = derived_series(_series(eps, eps, eps))
    s = d["stress"]
    assert np.allclose(d["eta"], 0.5 * (s[:, 0] - s[:, 1]) / (0.5 * (s[:, 0] + s[:, 1])))
