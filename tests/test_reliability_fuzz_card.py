"""Property-based fuzzing of model cards: valid cards load (and round-trip through card_text),
invalid ones raise InputError naming the key (never another exception).

Cards of the ``frozen`` law are generated from its own parameter and state declarations; a few
``loss_gain`` cards check that options and parameters of a grid law go through the same gate.
"""

from __future__ import annotations

import math

import numpy as np
from _reliability_toml import (
    loads_or_input_error,
    raises_input_error,
    refuses_non_utf8_file,
    to_toml,
)
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st

from granfab.config import card_text, load_card, loads_card
from granfab.errors import InputError
from granfab.laws import get_law

FUZZ = settings(max_examples=100, deadline=None)
FROZEN = get_law("frozen")
PARAMS = {p.name: p for p in FROZEN.parameters}
STATE = {v.name: v for v in FROZEN.state_variables}
finite = st.floats(-1e9, 1e9, allow_nan=False, allow_subnormal=False)
voigt = st.lists(finite, min_size=3, max_size=3)


def in_bounds(lo: float, hi: float) -> st.SearchStrategy:
    return st.floats(max(lo, -1e12), min(hi, 1e12), allow_nan=False, allow_subnormal=False,
                     exclude_max=hi == math.pi)  # fmt: skip


@st.composite
def frozen_cards(draw) -> dict:
    card: dict = {"law": "frozen"}
    if draw(st.booleans()):
        card["description"] = draw(st.text(max_size=30))
    params = {n: draw(in_bounds(p.lower, p.upper)) for n, p in PARAMS.items()
              if draw(st.booleans())}  # fmt: skip
    if all(params.get(n, p.default) <= 0 for n, p in PARAMS.items()):
        params["K"] = 1e6
    if params:
        card["parameters"] = params
    initial = {}
    for name in ("strain", "stress"):
        if draw(st.booleans()):
            initial[name] = draw(voigt)
    for name, var in STATE.items():
        if draw(st.booleans()):
            initial[name] = draw(in_bounds(var.lower, var.upper))
    if initial:
        card["initial"] = initial
    return card


@FUZZ
@given(card=frozen_cards())
def test_valid_frozen_cards_load_with_their_values(card):
    loaded = loads_card(to_toml(card), source="card.toml")
    law, params, y0 = loaded.build()
    for name, p in PARAMS.items():
        value = card.get("parameters", {}).get(name, p.default)
        assert params[list(PARAMS).index(name)] == value
    initial = card.get("initial", {})
    np.testing.assert_array_equal(y0[0:3], initial.get("strain", [0.0, 0.0, 0.0]))
    np.testing.assert_array_equal(y0[3:6], initial.get("stress", [0.0, 0.0, 0.0]))
    for k, name in enumerate(STATE):
        if name in initial:
            assert y0[6 + k] == initial[name]


@FUZZ
@given(card=frozen_cards())
def test_card_text_round_trips(card):
    text = card_text(card["law"], None, card.get("parameters"), card.get("initial"),
                     card.get("description", ""))  # fmt: skip
    loaded = loads_card(text)
    assert loaded.description == card.get("description", "")
    assert dict(loaded.parameters) == card.get("parameters", {})


def mutate(card: dict, draw) -> str | None:
    """One invalid change of a valid card; returns the key the error must name (or None)."""
    kind = draw(st.sampled_from([
        "unknown_top", "law_unknown", "law_type", "no_law", "option_unknown", "option_type",
        "param_unknown", "param_type", "param_non_finite", "param_huge", "param_range",
        "initial_type", "initial_length", "initial_non_finite", "initial_huge",
        "initial_unknown", "state_range", "table_type",
    ]))  # fmt: skip
    params = card.setdefault("parameters", {})
    initial = card.setdefault("initial", {})
    if kind == "unknown_top":
        card["paramters"] = {"K": 1.0}
        return "paramters"
    if kind == "law_unknown":
        card["law"] = draw(st.text(max_size=10).filter(lambda s: s not in ("frozen",)))
        assume(card["law"] not in ("loss_gain", "loss_gain_2nd", "loss_only", "gain_only"))
        return "law"
    if kind == "law_type":
        card["law"] = draw(st.one_of(st.integers(), st.booleans(), st.lists(st.integers())))
        return "law"
    if kind == "no_law":
        del card["law"]
        return "law"
    if kind == "option_unknown":
        card["options"] = {"bins": 12}
        return "options.bins"
    if kind == "option_type":
        card["options"] = {"x": draw(st.one_of(st.floats(), st.lists(st.integers(), min_size=1)))}
        return "options.x"
    if kind == "param_unknown":
        params["Kx"] = 1.0
        return "parameters.Kx"
    if kind == "param_type":
        params["K"] = draw(st.one_of(st.text(max_size=4), st.booleans(), st.lists(finite)))
        return "parameters.K"
    if kind == "param_non_finite":
        params["G"] = draw(st.sampled_from([math.nan, math.inf, -math.inf]))
        return "parameters.G"
    if kind == "param_huge":
        params["G"] = 10**400
        return "parameters.G"
    if kind == "param_range":
        params["K"] = draw(st.floats(max_value=-1e-300, allow_nan=False))
        return "parameters.K"
    if kind == "initial_type":
        initial[draw(st.sampled_from(["Z", "a_c", "stress"]))] = draw(st.text(max_size=4))
        return "initial"
    if kind == "initial_length":
        name = draw(st.sampled_from(["strain", "stress"]))
        initial[name] = draw(st.lists(finite, max_size=5).filter(lambda v: len(v) != 3))
        return f"initial.{name}"
    if kind == "initial_non_finite":
        initial["Z"] = draw(st.sampled_from([math.nan, math.inf]))
        return "initial.Z"
    if kind == "initial_huge":
        initial["Z"] = 10**400
        return "initial.Z"
    if kind == "initial_unknown":
        initial["Zz"] = 4.0
        return "initial.Zz"
    if kind == "state_range":
        name = draw(st.sampled_from(["Z", "a_c", "theta_c"]))
        var = STATE[name]
        initial[name] = draw(st.one_of(
            st.floats(max_value=var.lower, exclude_max=True, allow_nan=False),
            st.floats(min_value=var.upper, exclude_min=True, allow_nan=False)
            if math.isfinite(var.upper) else st.nothing(),
        ))  # fmt: skip
        assume(math.isfinite(initial[name]))
        return f"initial.{name}"
    card[draw(st.sampled_from(["options", "parameters", "initial"]))] = 3
    return None


@FUZZ
@given(card=frozen_cards(), choice=st.data())
def test_invalid_cards_raise_input_error_naming_the_key(card, choice):
    key = mutate(card, choice.draw)
    exc = raises_input_error(lambda: loads_card(to_toml(card), source="card.toml"))
    assert "card.toml" in str(exc)
    if key is not None:
        assert key in str(exc), str(exc)


@settings(max_examples=25, deadline=None)
@given(bins=st.integers(-5, 400), pdf=st.text(max_size=12))
def test_loss_gain_options_are_validated(bins, pdf):
    text = to_toml({"law": "loss_gain", "options": {"bins": bins, "pdf": pdf},
                    "initial": {"stress": [1e5, 1e5, 0.0]}})  # fmt: skip
    try:
        loads_card(text)
    except InputError as exc:
        assert "options" in str(exc) or "bins" in str(exc) or "pdf" in str(exc)


@settings(max_examples=200, deadline=None)
@given(text=st.text(max_size=150))
def test_any_text_is_a_card_or_an_input_error(text):
    loads_or_input_error(loads_card, text)


@settings(
    max_examples=30, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture]
)
@given(raw=st.binary(max_size=60))
def test_non_utf8_card_file_is_an_input_error(tmp_path, raw):
    refuses_non_utf8_file(load_card, tmp_path / "card.toml", raw)
