"""The law registry: names, classes and instances resolve; bad names are InputErrors."""

import numpy as np
import pytest

from granfab.errors import InputError
from granfab.laws import EvolutionLaw, available_laws, get_law


def test_builtin_frozen_law_is_found_by_entry_point():
    laws = available_laws()
    assert "frozen" in laws
    assert issubclass(laws["frozen"], EvolutionLaw)


def test_name_class_and_instance_resolve_to_the_same_kind_of_law():
    by_name = get_law("frozen")
    by_class = get_law(type(by_name))
    assert type(by_name) is type(by_class)
    assert get_law(by_name) is by_name


def test_unknown_law_names_the_value_and_the_alternatives():
    with pytest.raises(InputError, match="nonexistent.*frozen"):
        get_law("nonexistent")


def test_parameters_are_validated_with_key_and_range():
    law = get_law("frozen")
    with pytest.raises(InputError, match="K = -1"):
        law.pack_parameters({"K": -1.0})
    with pytest.raises(InputError, match="unknown parameter"):
        law.pack_parameters({"bulk": 1.0})
    with pytest.raises(InputError, match="G = nan"):
        law.pack_parameters({"G": float("nan")})
    p = law.pack_parameters({"K": 2.0})
    assert p[0] == 2.0 and p[1] == law.parameters[1].default


def test_frozen_rate_is_isotropic_elasticity():
    law = get_law("frozen")
    params = law.pack_parameters({"K": 3.0, "G": 2.0})
    y = law.initial_state(params, {"stress": (1.0, 1.0, 0.0), "Z": 4.0})
    out = np.empty_like(y)
    deps = np.array([1e-3, -2e-3, 5e-4])
    status = law.rate_kernel(params, y, deps, np.zeros(3), False, out)
    assert status == 0
    # dp = K de_v, d(sxx - syy)/2 = 2G (exx - eyy)/2, dsxy = 2G exy
    dp = 0.5 * (out[3] + out[4])
    assert dp == pytest.approx(3.0 * (deps[0] + deps[1]))
    assert 0.5 * (out[3] - out[4]) == pytest.approx(2.0 * 2.0 * 0.5 * (deps[0] - deps[1]))
    assert out[5] == pytest.approx(2.0 * 2.0 * deps[2])
    assert np.all(out[6:] == 0.0)
