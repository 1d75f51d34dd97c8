"""Property-based fuzzing of load paths (TOML and CSV): valid ones load with their values,
invalid ones raise InputError naming the key or line (never another exception)."""

from __future__ import annotations

import math

from _reliability_toml import (
    loads_or_input_error,
    raises_input_error,
    refuses_non_utf8_file,
    to_toml,
)
from granfab_dem.loadpath import ControlKind, load_path, loads_path
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st

FUZZ = settings(max_examples=120, deadline=None)
FILES = settings(max_examples=60, deadline=None,
                 suppress_health_check=[HealthCheck.function_scoped_fixture])  # fmt: skip
number = st.floats(-1e6, 1e6, allow_nan=False, allow_subnormal=False)
positive = st.floats(1e-9, 1e6, allow_subnormal=False)
CONTROL_KEYS = ("strain", "strain_increment", "stress", "stress_increment")


@st.composite
def component_control(draw):
    form = draw(st.sampled_from(["hold", "fix", *CONTROL_KEYS]))
    return form if form in ("hold", "fix") else {form: draw(number)}


@st.composite
def segments(draw):
    seg = {c: draw(component_control()) for c in ("xx", "yy", "xy")}
    if draw(st.booleans()):
        seg["name"] = draw(st.text(max_size=10))
    size = draw(st.sampled_from(["none", "steps", "increment"]))
    if size == "steps":
        seg["steps"] = draw(st.integers(1, 10**6))
    elif size == "increment":
        seg["increment"] = draw(positive)
    if draw(st.booleans()):
        qty = draw(st.sampled_from(["eta", "p", "q", "Z", "a_c", "strain_xx", "stress_yy"]))
        seg["stop"] = {f"{qty}_{draw(st.sampled_from(['above', 'below']))}": draw(number)}
    if draw(st.booleans()):
        seg["on_stop"] = draw(st.sampled_from(["next", "end"]))
    if draw(st.booleans()):
        seg[draw(st.sampled_from(["rate", "duration"]))] = draw(positive)
    return seg


@st.composite
def valid_paths(draw):
    data = {"segment": draw(st.lists(segments(), min_size=1, max_size=4))}
    if draw(st.booleans()):
        data["name"] = draw(st.text(max_size=10))
    if draw(st.booleans()):
        data["steps"] = draw(st.integers(1, 1000))
    n = len(data["segment"])
    if draw(st.booleans()):
        first = draw(st.integers(1, n))
        data["repeat"] = {"first": first, "last": draw(st.integers(first, n)),
                          "times": draw(st.integers(1, 5))}  # fmt: skip
    return data


def expected_count(data) -> int:
    n = len(data["segment"])
    rep = data.get("repeat")
    if not rep:
        return n
    return n + (rep["last"] - rep["first"] + 1) * (rep["times"] - 1)


@FUZZ
@given(data=valid_paths())
def test_valid_paths_load_with_their_values(data):
    path = loads_path(to_toml(data), source="fuzz.toml")
    assert len(path.segments) == expected_count(data)
    first = path.segments[0]
    raw = data["segment"][0]
    for comp in ("xx", "yy", "xy"):
        ctl = first.control(comp)
        spec = raw[comp]
        if spec == "hold":
            assert ctl.kind is ControlKind.STRESS and ctl.increment == 0.0
        elif spec == "fix":
            assert ctl.kind is ControlKind.STRAIN and ctl.increment == 0.0
        else:
            ((key, value),) = spec.items()
            assert ctl.kind is ControlKind(key.split("_")[0])
            assert (ctl.increment if key.endswith("increment") else ctl.target) == value
    assert first.steps == raw.get("steps", None if "increment" in raw else data.get("steps"))


def mutate(data, draw):
    """One invalid change of a valid path, and the key the error must name (or None)."""
    seg = data["segment"][0]
    kind = draw(st.sampled_from([
        "unknown_top", "unknown_segment", "bad_control", "two_control_keys", "missing_control",
        "steps_and_increment", "bad_steps", "bad_increment", "non_finite", "huge_int",
        "bad_stop", "bad_on_stop", "bad_repeat", "schema", "no_segments", "dependent",
        "wrong_kind", "bad_rate",
    ]))  # fmt: skip
    bad = st.one_of(st.text(max_size=5), st.booleans(), st.lists(st.integers(), max_size=2))
    if kind == "unknown_top":
        name = draw(st.text(min_size=1, max_size=8).filter(
            lambda s: s not in {"schema", "name", "description", "steps", "increment",
                                "repeat", "segment"}))  # fmt: skip
        data[name] = 1
        return name
    if kind == "unknown_segment":
        seg["colour"] = "red"
        return "colour"
    if kind == "bad_control":
        seg["xx"] = draw(st.one_of(st.text(max_size=5).filter(lambda s: s not in ("hold", "fix")),
                                   st.integers(), st.just({"strian": 1.0})))  # fmt: skip
        return "xx"
    if kind == "two_control_keys":
        seg["yy"] = {"stress": 1.0, "strain": 0.0}
        return "yy"
    if kind == "missing_control":
        del seg["xy"]
        return None
    if kind == "steps_and_increment":
        seg["steps"], seg["increment"] = 10, 1e-4
        return "increment"
    if kind == "bad_steps":
        seg.pop("increment", None)
        seg["steps"] = draw(st.one_of(st.integers(max_value=0), st.floats(), bad))
        return "steps"
    if kind == "bad_increment":
        seg.pop("steps", None)
        seg["increment"] = draw(st.one_of(st.floats(max_value=0.0), bad))
        return "increment"
    if kind == "non_finite":
        seg["xx"] = {"strain_increment": draw(st.sampled_from([math.nan, math.inf, -math.inf]))}
        return "xx"
    if kind == "huge_int":
        seg["xx"] = {"strain": 10**400}
        return "xx"
    if kind == "bad_stop":
        bad_stops = [{"eta_over": 0.5}, {"_above": 1.0}, 3, {"eta_above": "high"},
                     {"eta_above": math.nan}]  # fmt: skip
        seg["stop"] = draw(st.sampled_from(bad_stops))
        return "stop"
    if kind == "bad_on_stop":
        seg["on_stop"] = draw(st.text(max_size=5).filter(lambda s: s not in ("next", "end")))
        return "on_stop"
    if kind == "bad_repeat":
        n = len(data["segment"])
        data["repeat"] = draw(st.sampled_from([
            {"first": 1, "last": n + 1, "times": 2}, {"first": 0, "times": 2}, {"first": 1},
            {"times": 0}, {"times": 2, "every": 1}, 5,
        ]))  # fmt: skip
        return "repeat"
    if kind == "schema":
        data["schema"] = draw(st.sampled_from(["granfab.path/2", "granfab.run/1", 1]))
        return "schema"
    if kind == "no_segments":
        data["segment"] = []
        return "segment"
    if kind == "dependent":
        for c in ("xx", "yy", "xy"):
            seg.pop(c, None)
        seg.update(xx={"strain_increment": 1e-3}, yy="fix", ev={"strain_increment": 1e-3})
        return None
    if kind == "wrong_kind":
        seg.pop("xy")
        seg["p"] = {"strain_increment": 1e-3}
        return "p"
    seg["rate"] = draw(st.one_of(st.floats(max_value=0.0), bad))
    return "rate"


@FUZZ
@given(data=valid_paths(), choice=st.data())
def test_invalid_paths_raise_input_error_naming_the_key(data, choice):
    key = mutate(data, choice.draw)
    exc = raises_input_error(lambda: loads_path(to_toml(data), source="fuzz.toml"))
    assert "fuzz.toml" in str(exc)
    if key is not None:
        assert key in str(exc)


@settings(max_examples=300, deadline=None)
@given(text=st.text(max_size=200))
def test_any_text_is_a_path_or_an_input_error(text):
    loads_or_input_error(loads_path, text)


@FILES
@given(raw=st.binary(max_size=60), suffix=st.sampled_from([".toml", ".csv"]))
def test_non_utf8_file_is_an_input_error(tmp_path, raw, suffix):
    refuses_non_utf8_file(load_path, tmp_path / f"path{suffix}", raw)


COLUMNS = ["strain_xx", "strain_yy", "strain_xy", "stress_xx", "stress_yy", "stress_xy"]


@st.composite
def csv_tables(draw):
    cols = []
    for comp in ("xx", "yy", "xy"):
        cols += draw(st.sampled_from([[f"strain_{comp}"], [f"stress_{comp}"],
                                      [f"strain_{comp}", f"stress_{comp}"]]))  # fmt: skip
    if draw(st.booleans()):
        cols.append("steps")
    rows = draw(st.lists(st.lists(number, min_size=len(cols), max_size=len(cols)),
                         min_size=2, max_size=5))  # fmt: skip
    if "steps" in cols:
        k = cols.index("steps")
        for row in rows:
            row[k] = float(draw(st.integers(1, 100)))
    return cols, rows


def csv_text(cols, rows) -> str:
    return ",".join(cols) + "\n" + "\n".join(",".join(repr(v) for v in r) for r in rows) + "\n"


@FILES
@given(table=csv_tables())
def test_valid_csv_loads(tmp_path, table):
    cols, rows = table
    path = tmp_path / "p.csv"
    path.write_text(csv_text(cols, rows))
    lp = load_path(path)
    assert len(lp.segments) == len(rows) - 1
    last = lp.segments[-1]
    for comp in ("xx", "yy", "xy"):
        ctl = last.control(comp)
        name = f"{ctl.kind.value}_{comp}"
        assert name in cols and ctl.target == rows[-1][cols.index(name)]


@FILES
@given(table=csv_tables(), choice=st.data())
def test_invalid_csv_raises_input_error(tmp_path, table, choice):
    cols, rows = table
    kind = choice.draw(st.sampled_from(["cell", "columns", "header", "nan", "one_row", "steps"]))
    text_rows = [[repr(v) for v in r] for r in rows]
    if kind == "cell":
        text_rows[-1][0] = choice.draw(st.sampled_from(["x", "", "1..2", "0x1g"]))
    elif kind == "columns":
        text_rows[0].append("1.0")
    elif kind == "header":
        cols = [*cols[:-1], choice.draw(st.sampled_from(["strain_zz", "Strain_xx", "time"]))]
    elif kind == "nan":
        text_rows[0][0] = choice.draw(st.sampled_from(["nan", "inf", "-inf"]))
    elif kind == "one_row":
        text_rows = text_rows[:1]
    else:
        assume("steps" in cols)
        text_rows[-1][cols.index("steps")] = choice.draw(st.sampled_from(["0", "-3", "1e30"]))
    path = tmp_path / "p.csv"
    path.write_text(",".join(cols) + "\n" + "\n".join(",".join(r) for r in text_rows) + "\n")
    exc = raises_input_error(lambda: load_path(path))
    assert str(path) in str(exc)
