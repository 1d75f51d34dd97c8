"""Model cards with ``[tables]``: parameters tabulated over another parameter (a material's
functions of friction), interpolated when the card is built; bad tables are input errors."""

from __future__ import annotations

import math

import numpy as np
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


# -- tables over several abscissae (granfab.paramtables) ----------------------------------------
from granfab.paramtables import check_tables, interpolate_tables  # noqa: E402


def _grid_table(f, mus=(0.1, 0.3, 0.8), kappas=(1.0e3, 1.0e4, 1.0e5), log=("kappa",)):
    rows = [(m, k) for m in mus for k in kappas]
    raw = {"over": ["mu", "kappa"], "mu": [m for m, _ in rows], "kappa": [k for _, k in rows],
           "Z_cs": [f(m, k) for m, k in rows]}
    if log:
        raw["log"] = list(log)
    return check_tables(raw, {}, "card.toml")


def _bilinear(mu, kappa):
    return 1.0 + 2.0 * mu - 0.3 * math.log10(kappa) + 0.7 * mu * math.log10(kappa)


def test_a_grid_table_is_exact_for_a_function_bilinear_in_its_abscissae():
    """Multilinear interpolation reproduces a function linear in mu, in log(kappa) and in
    their product, anywhere on the grid, and on the end segments when extrapolating."""
    t = _grid_table(_bilinear)
    for mu, kappa in [(0.1, 1.0e3), (0.2, 3.0e3), (0.55, 4.4e4), (0.8, 1.0e5), (0.3, 1.0e4)]:
        got = interpolate_tables(t, {"mu": mu, "kappa": kappa})["Z_cs"]
        assert got == pytest.approx(_bilinear(mu, kappa), rel=1e-12)
    got = interpolate_tables(t, {"mu": 1.0, "kappa": 3.0e5}, extrapolate=True)["Z_cs"]
    assert got == pytest.approx(_bilinear(1.0, 3.0e5), rel=1e-12)
    linear = _grid_table(_bilinear, log=())  # in kappa itself it is not linear: not exact
    off = interpolate_tables(linear, {"mu": 0.3, "kappa": 3.0e3})["Z_cs"]
    assert abs(off - _bilinear(0.3, 3.0e3)) > 1e-3


def test_a_grid_table_names_the_abscissa_it_leaves():
    t = _grid_table(_bilinear)
    with pytest.raises(InputError, match=r"parameters\.kappa.*\[1000, 100000\]"):
        interpolate_tables(t, {"mu": 0.3, "kappa": 2.0e5})
    with pytest.raises(InputError, match=r"parameters\.kappa.*must be positive"):
        interpolate_tables(t, {"mu": 0.3, "kappa": -1.0}, extrapolate=True)


@pytest.mark.parametrize("change, match", [
    (lambda r: r.update(mu=r["mu"][:-1], kappa=r["kappa"][:-1], Z_cs=r["Z_cs"][:-1]),
     "full grid"),
    (lambda r: r.update(kappa=[1.0e3] * len(r["kappa"])), "full grid"),
    (lambda r: r.update(log=["G"]), "'log' lists abscissae"),
    (lambda r: r.update(over=["mu", "nu"]), "needs 'over'"),
    (lambda r: r.update(kappa=[0.0] + r["kappa"][1:]), "must be positive"),
])
def test_bad_grid_tables_are_input_errors(change, match):
    rows = [(m, k) for m in (0.1, 0.5) for k in (1.0e3, 1.0e4)]
    raw = {"over": ["mu", "kappa"], "log": ["kappa"], "mu": [m for m, _ in rows],
           "kappa": [k for _, k in rows], "Z_cs": [3.0, 2.9, 2.8, 2.7]}
    change(raw)
    with pytest.raises(InputError, match=match):
        check_tables(raw, {}, "card.toml")


def test_a_one_abscissa_table_interpolates_as_it_always_did():
    """Bit for bit the formula cards were driven with before grids existed."""
    rng = np.random.default_rng(3)
    xs = np.sort(rng.uniform(0.0, 1.0, 5))
    ys = rng.normal(size=5)
    t = check_tables({"over": "G", "G": xs.tolist(), "K": ys.tolist()}, {}, "card.toml")
    for x in rng.uniform(xs[0], xs[-1], 50):
        i = int(np.clip(np.searchsorted(xs, x) - 1, 0, 3))
        old = float(ys[i] + (ys[i + 1] - ys[i]) * (x - xs[i]) / (xs[i + 1] - xs[i]))
        assert interpolate_tables(t, float(x))["K"] == old


def test_a_card_reads_a_grid_table_at_its_scene():
    rows = [(m, k) for m in (0.1, 0.5) for k in (1.0e3, 1.0e5)]
    text = card_text("loss_gain_cs", parameters={"mu": 0.3, "kappa": 1.0e4},
                     initial={"stress": [1.0e5, 1.0e5, 0.0]},
                     tables={"over": ["mu", "kappa"], "log": ["kappa"],
                             "mu": [m for m, _ in rows], "kappa": [k for _, k in rows],
                             "Z_cs": [3.6, 3.2, 3.0, 2.4]})
    card = _card(text)
    # halfway in mu and (logarithmically) in kappa: the mean of the four corners
    assert card.resolved_parameters()["Z_cs"] == pytest.approx(3.05)
    moved = card.with_scene({"kappa": 1.0e6}, {"stress": [1e5, 1e5, 0.0]})
    with pytest.raises(InputError, match=r"parameters\.kappa.*outside the range"):
        moved.build()
