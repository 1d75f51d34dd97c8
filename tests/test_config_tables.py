"""Model cards with ``[tables]``: parameters tabulated over another parameter (a material's
functions of friction), interpolated when the card is built; bad tables are input errors."""

from __future__ import annotations

import pytest

from granfab.config import card_text, loads_card
from granfab.errors import InputError

CARD = """
law = "frozen"
[parameters]
K = 3.0e8
[tables]
over = "G"
G = [1.0e8, 3.0e8]
K = [2.0e8, 4.0e8]
K_sd = [1.0e6, 1.0e6]
[initial]
stress = [1.0e5, 1.0e5, 0.0]
"""


def _card(text):
    return loads_card(text, source="card.toml")


def test_tables_interpolate_at_the_over_parameter():
    text = CARD.replace("K = 3.0e8\n", "G = 1.5e8\n")
    card = _card(text)
    values = card.resolved_parameters()
    assert values["K"] == pytest.approx(2.5e8)  # a quarter of the way from 2e8 to 4e8
    law, params, _ = card.build()
    assert law.unpack_parameters(params)["K"] == pytest.approx(2.5e8)
    assert card.tables["K_sd"] == (1.0e6, 1.0e6)  # kept, not applied


def test_outside_the_table_is_an_error_naming_the_range():
    text = CARD.replace("K = 3.0e8\n", "G = 5.0e8\n")
    with pytest.raises(InputError, match=r"parameters\.G.*\[1e\+08, 3e\+08\]"):
        _card(text)


def test_with_scene_moves_along_the_table_and_extrapolates_on_request():
    card = _card(CARD.replace("K = 3.0e8\n", "G = 1.0e8\n"))
    moved = card.with_scene({"G": 5.0e8}, {"stress": [2.0e5, 2.0e5, 0.0]})
    with pytest.raises(InputError, match="outside the range"):
        moved.build()
    law, params, y0 = moved.build(extrapolate=True)
    assert law.unpack_parameters(params)["K"] == pytest.approx(6.0e8)  # the last segment, on
    assert y0[3] == 2.0e5


@pytest.mark.parametrize("change, match", [
    ("over = \"G\"\n", "needs 'over'"),
    ("K = [2.0e8, 4.0e8]\n", "as many rows"),
    ("G = [1.0e8, 3.0e8]\n", "increase strictly"),
    ("K_sd = [1.0e6, 1.0e6]\n", "without its column"),
])
def test_bad_tables_are_input_errors(change, match):
    replacement = {"over = \"G\"\n": "", "K = [2.0e8, 4.0e8]\n": "K = [2.0e8]\n",
                   "G = [1.0e8, 3.0e8]\n": "G = [3.0e8, 1.0e8]\n",
                   "K_sd = [1.0e6, 1.0e6]\n": "M_sd = [1.0, 1.0]\n"}[change]
    text = CARD.replace("K = 3.0e8\n", "G = 1.5e8\n").replace(change, replacement)
    with pytest.raises(InputError, match=match):
        _card(text)


def test_a_parameter_in_both_places_is_an_error():
    with pytest.raises(InputError, match="both in"):
        _card(CARD)  # K is in [parameters] and in [tables]


def test_card_text_round_trips_tables():
    text = card_text("frozen", parameters={"G": 2.0e8},
                     initial={"stress": [1.0e5, 1.0e5, 0.0]},
                     tables={"over": "G", "G": [1.0e8, 3.0e8], "K": [2.0e8, 4.0e8]})
    card = _card(text)
    assert card.resolved_parameters()["K"] == pytest.approx(3.0e8)


def test_ranges_refuse_a_parameter_outside_unless_extrapolated():
    text = CARD.replace("K = 3.0e8\n", "G = 1.5e8\n") + "[ranges]\nK = [2.0e8, 2.4e8]\n"
    with pytest.raises(InputError,
                       match=r"parameters\.K.*outside the range.*\[2e\+08, 2\.4e\+08\]"):
        _card(text)  # K from the table is 2.5e8
    card = _card(text.replace("2.4e8]", "3.0e8]"))
    with pytest.raises(InputError, match="outside the range"):
        card.with_scene({"G": 2.9e8}, {"stress": [1e5, 1e5, 0.0]}).build()
    law, params, _ = card.with_scene({"G": 2.9e8}, {"stress": [1e5, 1e5, 0.0]}).build(
        extrapolate=True)
    assert law.unpack_parameters(params)["K"] == pytest.approx(3.9e8)
    with pytest.raises(InputError, match="two finite numbers"):
        _card(text.replace("K = [2.0e8, 2.4e8]", "K = [3.0e8, 2.4e8]"))
