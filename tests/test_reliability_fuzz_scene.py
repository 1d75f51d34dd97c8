"""Property-based fuzzing of scene files: every valid scene loads with the values given, every
invalid one raises InputError naming the key (never another exception).

Valid and invalid inputs are generated from the scene's own key table (``scene.SPEC``), so a key
added there is fuzzed without editing this file.
"""

from __future__ import annotations

import math
from pathlib import Path

import pytest
from _reliability_toml import (
    loads_or_input_error,
    raises_input_error,
    refuses_non_utf8_file,
    to_toml,
)
from granfab_dem.scene import SPEC, Key, load_scene, parse_scene
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st

FUZZ = settings(max_examples=150, deadline=None)
BIG = 1e12  # magnitude cap for generated valid numbers (keeps kn = kappa * p0 finite)
KEYS = [(t, k) for t, keys in SPEC.items() for k in keys]


def valid_value(key: Key) -> st.SearchStrategy:
    kind = key.kind
    if isinstance(kind, tuple):
        return st.sampled_from(kind)
    if kind is bool:
        return st.booleans()
    if kind is str:
        return st.text(max_size=20)
    if kind is list:
        return st.lists(st.integers(-1, 10**6), max_size=5)
    lo = key.lo if key.lo is not None else -BIG
    hi = key.hi if key.hi is not None else BIG
    if kind is int:
        return st.integers(int(math.ceil(lo)) + (1 if key.lo_open else 0), int(min(hi, 10**9)))
    return st.floats(lo, min(hi, BIG), exclude_min=key.lo_open, allow_nan=False,
                     allow_subnormal=False)  # fmt: skip


@st.composite
def valid_scenes(draw) -> dict:
    """A random valid scene as a dict (tables as sub-dicts); only some keys are given."""
    data: dict = {}
    for table, name in KEYS:
        key = SPEC[table][name]
        if name in ("kn", "kappa") or not draw(st.booleans()):
            continue
        value = draw(valid_value(key))
        (data.setdefault(table, {}) if table else data)[name] = value
    con = data.setdefault("contact", {})
    stiff = draw(st.sampled_from(["kn", "kappa"]))
    con[stiff] = draw(valid_value(SPEC["contact"][stiff]))
    p0 = data.get("prepare", {}).get("pressure", SPEC["prepare"]["pressure"].default)
    if stiff == "kappa" and not 1e-300 < con["kappa"] * p0 < 1e300:
        con["kappa"] = 1e3  # kn = kappa * p0 must be a normal positive number (tested below)
    part = data.get("particles", {})
    if "r_min" in part or "r_max" in part:
        r_min = part.get("r_min", SPEC["particles"]["r_min"].default)
        r_max = part.get("r_max", SPEC["particles"]["r_max"].default)
        part["r_min"], part["r_max"] = min(r_min, r_max), max(r_min, r_max)
    if con.get("damping", "critical_fraction") == "critical_fraction":
        con["damping_value"] = min(con.get("damping_value", 0.1), 0.99)
    load = data.get("loading", {})
    if load.get("type") == "mixed" and not load.get("path"):
        load["path"] = "path.toml"
    return data


def scene_value(scene, table: str, name: str):
    obj = getattr(scene, table) if table else scene
    return getattr(obj, name)


@FUZZ
@given(data=valid_scenes())
def test_valid_scenes_load_with_their_values(data):
    text = to_toml(data)
    scene = parse_scene(text, source="fuzz.toml")
    assert scene.text == text
    for table, name in KEYS:
        given_ = data.get(table, {}) if table else data
        if name not in given_ or name in ("kn", "kappa"):
            continue
        value, got = given_[name], scene_value(scene, table, name)
        if name in ("file", "path"):
            assert got == (str(Path(value)) if value else "")
        elif isinstance(value, list):
            assert got == tuple(value)
        else:
            assert got == value and type(got) is type(value if not isinstance(value, int)
                                                       or isinstance(value, bool)
                                                       or SPEC[table][name].kind is int
                                                       else float(value))  # fmt: skip
    p0 = scene.prepare.pressure
    if "kn" in data["contact"]:
        assert scene.contact.kn == data["contact"]["kn"]
    else:
        assert scene.contact.kn == data["contact"]["kappa"] * p0
    assert math.isfinite(scene.contact.kn) and scene.contact.kn > 0


def wrong_type_values(key: Key) -> st.SearchStrategy:
    kind = key.kind
    text = st.text(max_size=8)
    if isinstance(kind, tuple):
        return st.one_of(text.filter(lambda s: s not in kind), st.integers(), st.booleans())
    if kind is bool:
        return st.one_of(st.integers(), text, st.floats())
    if kind is str:
        return st.one_of(st.integers(), st.booleans(), st.lists(st.integers(), max_size=2))
    if kind is list:
        return st.one_of(
            st.integers(), text, st.lists(st.floats(allow_nan=False), min_size=1, max_size=3)
        )
    if kind is int:
        return st.one_of(st.floats(allow_nan=False).filter(lambda x: True), text, st.booleans())
    return st.one_of(text, st.booleans(), st.lists(st.floats(), max_size=2))


def out_of_range_values(key: Key) -> st.SearchStrategy:
    options = []
    if key.kind is int:
        if key.lo is not None:
            options.append(st.integers(max_value=int(key.lo) - (0 if key.lo_open else 1)))
        if key.hi is not None:
            options.append(st.integers(min_value=int(math.floor(key.hi)) + 1))
    else:
        if key.lo is not None:
            options.append(st.floats(max_value=key.lo, exclude_max=not key.lo_open,
                                     allow_nan=False))  # fmt: skip
        if key.hi is not None:
            options.append(st.floats(min_value=key.hi, exclude_min=True, allow_nan=False))
        options.append(st.sampled_from([math.nan, math.inf, -math.inf, 10**400, -(10**400)]))
    return st.one_of(options)


NUMERIC = [(t, k) for t, k in KEYS if SPEC[t][k].kind in (int, float)]
RANGED = [
    (t, k) for t, k in NUMERIC
    if SPEC[t][k].lo is not None or SPEC[t][k].hi is not None or SPEC[t][k].kind is float
]  # fmt: skip


def with_value(base: dict, table: str, name: str, value) -> dict:
    data = {k: dict(v) if isinstance(v, dict) else v for k, v in base.items()}
    if name in ("kn", "kappa"):
        data["contact"] = {k: v for k, v in data["contact"].items() if k not in ("kn", "kappa")}
    (data.setdefault(table, {}) if table else data)[name] = value
    return data


def refused_naming_key(base: dict, where: tuple[str, str], value) -> None:
    table, name = where
    exc = raises_input_error(lambda: parse_scene(to_toml(with_value(base, table, name, value))))
    assert exc.key == (f"{table}.{name}" if table else name)


@FUZZ
@given(base=valid_scenes(), where=st.sampled_from(KEYS), data=st.data())
def test_wrong_type_names_the_key(base, where, data):
    refused_naming_key(base, where, data.draw(wrong_type_values(SPEC[where[0]][where[1]])))


@FUZZ
@given(base=valid_scenes(), where=st.sampled_from(RANGED), data=st.data())
def test_out_of_range_or_non_finite_names_the_key(base, where, data):
    refused_naming_key(base, where, data.draw(out_of_range_values(SPEC[where[0]][where[1]])))


@FUZZ
@given(
    base=valid_scenes(), table=st.sampled_from(list(SPEC)), name=st.text(min_size=1, max_size=10)
)
def test_unknown_key_or_table_is_refused(base, table, name):
    assume(name not in SPEC[table] and name not in SPEC)
    exc = raises_input_error(lambda: parse_scene(to_toml(with_value(base, table, name, 1.0))))
    assert name in str(exc)


@FUZZ
@given(base=valid_scenes(), data=st.data())
def test_cross_key_rules(base, data):
    rule = data.draw(st.sampled_from(["both_stiffness", "no_stiffness", "radii", "damping"]))
    scene = {k: dict(v) if isinstance(v, dict) else v for k, v in base.items()}
    con = scene["contact"]
    if rule == "both_stiffness":
        con["kn"], con["kappa"] = 1e6, 100.0
    elif rule == "no_stiffness":
        con.pop("kn", None)
        con.pop("kappa", None)
    elif rule == "radii":
        scene.setdefault("particles", {}).update(r_min=2.0, r_max=1.0)
    else:
        con.update(damping="critical_fraction", damping_value=data.draw(st.floats(1.0, 1e3)))
    raises_input_error(lambda: parse_scene(to_toml(scene)))


@pytest.mark.parametrize("scale", [1e200, 1e-200])
def test_stiffness_overflowing_or_underflowing_is_refused(scale):
    text = to_toml({"contact": {"kappa": scale}, "prepare": {"pressure": scale}})
    exc = raises_input_error(lambda: parse_scene(text))
    assert exc.key == "contact.kappa"


@settings(max_examples=300, deadline=None)
@given(text=st.text(max_size=200))
def test_any_text_is_a_scene_or_an_input_error(text):
    loads_or_input_error(parse_scene, text)


@settings(
    max_examples=50, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture]
)
@given(raw=st.binary(max_size=100))
def test_any_bytes_file_is_a_scene_or_an_input_error(tmp_path, raw):
    refuses_non_utf8_file(load_scene, tmp_path / "scene.toml", raw)


def test_missing_scene_file(tmp_path):
    exc = raises_input_error(lambda: load_scene(tmp_path / "none.toml"))
    assert "none.toml" in str(exc)


@pytest.mark.parametrize("seed", [-1, True, 1.5, "7"])
def test_bad_seed_override(seed):
    raises_input_error(lambda: parse_scene(to_toml({"contact": {"kappa": 1e3}}), seed=seed))
