"""Model cards: good cards build, bad ones raise an InputError naming the file and the key."""

import numpy as np
import pytest

from granfab.config import card_text, load_card, loads_card
from granfab.errors import InputError

GOOD = """
law = "loss_gain"
[options]
bins = 36
pdf = "linear"
[parameters]
P0 = 0.7
omega_n = 0.9
[initial]
stress = [2.0e5, 1.0e5, 0.0]
Z = 4.2
a_c = 0.1
theta_c = 0.3
"""


def test_a_good_card_builds_the_law_parameters_and_state():
    card = loads_card(GOOD, source="good.toml")
    law, params, y0 = card.build()
    assert law.name == "loss_gain" and law.bins == 36
    assert law.unpack_parameters(params)["P0"] == 0.7
    d = law.derived(params, y0)
    assert d["Z"] == pytest.approx(4.2)
    assert d["a_c"] == pytest.approx(0.1)
    assert d["theta_c"] == pytest.approx(0.3)
    assert d["p"] == pytest.approx(1.5e5)
    with pytest.raises(TypeError):
        card.parameters["P0"] = 1.0  # frozen


def test_card_text_round_trips():
    card = loads_card(GOOD)
    again = loads_card(card_text(card.law, dict(card.options), dict(card.parameters),
                                 {k: list(v) if isinstance(v, tuple) else v
                                  for k, v in card.initial.items()}, "round trip"))
    assert dict(again.parameters) == dict(card.parameters)
    _, p1, y1 = card.build()
    _, p2, y2 = again.build()
    assert np.array_equal(p1, p2) and np.array_equal(y1, y2)


@pytest.mark.parametrize(
    ("old", "new", "key"),
    [
        ('law = "loss_gain"', 'law = "no_such_law"', "law"),
        ('law = "loss_gain"', 'law = "loss_gain"\ncolour = "red"', "colour"),
        ("P0 = 0.7", "P0 = nan", "parameters.P0"),
        ("P0 = 0.7", "P0 = -1.0", "parameters.P0"),
        ("P0 = 0.7", 'P0 = "big"', "parameters.P0"),
        ("P0 = 0.7", "P0 = 0.7\nomega = 0.5", "parameters.omega"),
        ("P0 = 0.7", "P0 = 0.7\npdf_alpha = 0.1", "parameters.pdf_alpha"),  # unused by 'linear'
        ("omega_n = 0.9", "omega_n = 1.5", "parameters.omega_n"),
        ("bins = 36", "bins = 2", "options.bins"),
        ("bins = 36", "bins = 36.0", "options.bins"),
        ('pdf = "linear"', 'pdf = "lognormal"', "options.pdf"),
        ('pdf = "linear"', 'pdf = "linear"\ncolour = "red"', "options.colour"),
        ("Z = 4.2", "Z = -1.0", "initial.Z"),
        ("Z = 4.2", "Z = inf", "initial.Z"),
        ("a_c = 0.1", "a_c = 1.0", "initial.a_c"),
        ("stress = [2.0e5, 1.0e5, 0.0]", "stress = [2.0e5, 1.0e5]", "initial.stress"),
        ("stress = [2.0e5, 1.0e5, 0.0]", "stress = [-2.0e5, 1.0e5, 0.0]", "initial.stress"),
        ("theta_c = 0.3", "theta_c = 0.3\nspin = 1.0", "initial.spin"),
    ],
)
def test_bad_cards_name_the_file_and_the_key(old, new, key):
    text = GOOD.replace(old, new)
    assert text != GOOD
    with pytest.raises(InputError) as info:
        loads_card(text, source="bad_card.toml")
    assert info.value.key == key
    assert str(info.value).startswith("bad_card.toml:")
    assert f"{key} = " in str(info.value)


def test_unreadable_and_malformed_files(tmp_path):
    with pytest.raises(InputError, match="cannot read"):
        load_card(tmp_path / "missing.toml")
    bad = tmp_path / "broken.toml"
    bad.write_text("law = \n")
    with pytest.raises(InputError, match="broken.toml.*not valid TOML"):
        load_card(bad)


@pytest.mark.parametrize("name", ["benchmark_exponential_w08", "section55_kappa04",
                                  "dem_like_2nd"])
def test_shipped_cards_load(name):
    law, params, y0 = load_card(f"models/cards/{name}.toml").build()
    assert y0.shape == (law.n_state,)
    assert law.derived(params, y0)["Z"] == pytest.approx(4.0)


FROZEN = 'law = "frozen"\n[initial]\nstress = [1.0, 1.0, 0.0]\n'


@pytest.mark.parametrize(
    ("extra", "key"),
    [("strain = [1.0, 2.0]", "initial.strain"), ("Zz = 4.0", "initial.Zz"),
     ("a_c = 5.0", "initial.a_c"), ("theta_c = 7.0", "initial.theta_c"),
     ("Z = -1.0", "initial.Z"), ("Z = [1.0, 2.0]", "initial"),
     ("G = " + "1" * 400, "initial.G")],
)
def test_initial_tables_of_any_law_are_checked(extra, key):
    """Every law is covered: unknown keys, bounds of the state variables, shapes, overflow."""
    with pytest.raises(InputError) as info:
        loads_card(FROZEN + extra + "\n", source="frozen_card.toml")
    assert info.value.key == key
    assert "frozen_card.toml" in str(info.value)


def test_card_text_escapes_control_characters():
    text = card_text("frozen", {}, {"K": 1.0}, {"stress": [1.0, 1.0, 0.0]},
                     description='tab\there "quoted" \\ \x1f end\nline')
    assert loads_card(text).description == 'tab\there "quoted" \\ \x1f end\nline'


def test_non_utf8_card(tmp_path):
    bad = tmp_path / "latin1.toml"
    bad.write_bytes('law = "frozen" # caf\xe9\n'.encode("latin-1"))
    with pytest.raises(InputError, match="UTF-8"):
        load_card(bad)
