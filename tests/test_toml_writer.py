"""The one TOML writer (granfab_dem.textfiles.dumps_toml) used by model cards and variant
scenes: what it writes parses back to the same values, whatever the strings, keys and numbers."""

from __future__ import annotations

import math

import numpy as np
import pytest
from granfab_dem.textfiles import dumps_toml, parse_toml, toml_value

from granfab.config import card_text, loads_card
from granfab.errors import InputError

AWKWARD = [
    'say "hi"', "back\\slash", "C:\\new\\table", "two\nlines", "tab\there", "cr\r\nlf",
    "del\x7f and nul\x00", "unicode: é ü ß 中文 ∂σ/∂ε 🙂", "line sep\u2028para\u2029",
    '"""', "\\u00e9 (written, not an escape)", "",
]


@pytest.mark.parametrize("text", AWKWARD)
def test_strings_round_trip(text):
    data = {"s": text, "table": {"s": text, "l": [text, text]}}
    assert parse_toml(dumps_toml(data), "<test>") == data


@pytest.mark.parametrize("key", ["a b", "x.y", "é", 'q"uote', "", "ok_key-1"])
def test_keys_that_are_not_bare_are_quoted(key):
    data = {key: 1, "t": {key: 2.5}}
    assert parse_toml(dumps_toml(data), "<test>") == data


def test_numpy_values_are_written_as_plain_toml():
    data = {"f": np.float64(0.1), "i": np.int64(-3), "b": np.bool_(True),
            "a": np.array([1.5, 2.0]), "t": {"big": 1e300, "tiny": 5e-324}}
    back = parse_toml(dumps_toml(data), "<test>")
    assert back == {"f": 0.1, "i": -3, "b": True, "a": [1.5, 2.0],
                    "t": {"big": 1e300, "tiny": 5e-324}}
    assert type(back["i"]) is int and type(back["b"]) is bool


def test_non_finite_numbers_are_refused_unless_allowed():
    with pytest.raises(InputError, match="non-finite number to a card"):
        toml_value(math.inf, "a card")
    back = parse_toml(dumps_toml({"a": math.inf, "b": -math.inf, "c": math.nan}, finite=False),
                      "<test>")
    assert back["a"] == math.inf and back["b"] == -math.inf and math.isnan(back["c"])


def test_a_card_description_with_quotes_and_newlines_round_trips():
    description = 'fit to "dense" runs\nC:\\runs\\dense — μ = 0.5'
    text = card_text("frozen", parameters={"K": 3.0e8, "G": 1.0e8},
                     initial={"stress": [1.0e5, 1.0e5, 0.0]}, description=description)
    card = loads_card(text, source="card.toml")
    assert card.description == description and card.parameters["K"] == 3.0e8
