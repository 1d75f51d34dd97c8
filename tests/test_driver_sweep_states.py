"""Sweeps over initial states: loss_gain_2nd builds them with array arithmetic, and they equal
the protocol's point-by-point default bit for bit; bad values name the point."""

from __future__ import annotations

import numpy as np
import pytest

from granfab.driver.card import bind
from granfab.driver.run import _points_arrays
from granfab.errors import InputError
from granfab.laws import get_law
from granfab.laws.protocol import EvolutionLaw

_INITIAL = {"stress": [1.2e5, 1.0e5, 3e3], "Z": 4.0, "a_c": 0.1, "theta_c": 0.3}


@pytest.mark.parametrize("sweep", [
    {"Z": np.linspace(3.5, 4.5, 257)},
    {"a_c": np.linspace(0.0, 0.9, 257), "theta_c": np.linspace(-2.0, 5.0, 257)},
    {"Z": np.linspace(3.0, 4.0, 257), "a_c": np.linspace(0.5, 0.0, 257)},
])
def test_vectorised_states_equal_point_by_point(sweep):
    card = bind("loss_gain_2nd", {}, _INITIAL)
    Pm, Y = _points_arrays(card, sweep)
    ref = EvolutionLaw.initial_states(card.law, Pm, dict(card.initial), sweep)
    np.testing.assert_array_equal(Y, ref)
    k = 100  # and a single point with the same values agrees with the sweep's row
    one = card.law.initial_state(Pm[k], {**_INITIAL, **{n: v[k] for n, v in sweep.items()}})
    np.testing.assert_array_equal(Y[k], one)


@pytest.mark.parametrize("name,bad", [("Z", 0.0), ("a_c", 1.0), ("theta_c", np.nan)])
def test_bad_swept_value_names_the_point(name, bad):
    card = bind("loss_gain_2nd", {}, _INITIAL)
    values = np.full(10, 0.2 if name != "Z" else 4.0)
    values[7] = bad
    with pytest.raises(InputError) as err:
        _points_arrays(card, {name: values})
    assert f"points.{name}" in str(err.value) and "point 7" in str(err.value)


def test_other_laws_keep_the_default():
    law = get_law("loss_gain", bins=12)
    card = bind(law, {}, _INITIAL)
    Pm, Y = _points_arrays(card, {"Z": np.linspace(3.5, 4.5, 5)})
    np.testing.assert_allclose(Y[:, 6:].sum(axis=1), np.linspace(3.5, 4.5, 5), rtol=1e-12)
