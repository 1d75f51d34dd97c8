"""A run started from a kept preparation (granfab_dem.prepcache) is the run that prepares itself.

The 40-disk scene of the fast DEM tests, run three times: without the cache, filling it, and
from it. Every dataset of the three run files must have the same bytes; only the attribute
``preparation_cached`` tells the third apart. A scene that differs in its text or seed, an
entry that cannot be read and a folder that cannot be written each fall back to preparing.
"""

from __future__ import annotations

import h5py
from _tiny_scene import BIAXIAL_4E3, tiny_scene
from test_dem_linear_reference import dataset_digests

SCENE = tiny_scene(BIAXIAL_4E3.replace("[output]\n", "[output]\nsnapshots = [-1]\n"))


def _scene(text=SCENE, seed=None):
    from granfab_dem.scene import parse_scene

    return parse_scene(text, source="tiny scene", seed=seed)


def _run(tmp_path, name, scene, cache):
    from granfab_dem.runner import run_scene

    out = tmp_path / name
    run_scene(scene, out, prepared_cache=cache)
    with h5py.File(out, "r") as f:
        attrs = {k: f.attrs[k] for k in f.attrs if k not in ("created",)}
    return dataset_digests(out), attrs


def test_a_run_from_the_kept_preparation_is_bitwise_the_fresh_run(tmp_path):
    cache = tmp_path / "prepared"
    fresh, fresh_attrs = _run(tmp_path, "fresh.h5", _scene(), None)
    filled, _ = _run(tmp_path, "filled.h5", _scene(), cache)
    assert len(list(cache.glob("*.npz"))) == 1
    reused, reused_attrs = _run(tmp_path, "reused.h5", _scene(), cache)
    assert filled == fresh
    assert reused == fresh
    assert reused_attrs.pop("preparation_cached")
    assert "preparation_cached" not in fresh_attrs
    assert reused_attrs.keys() == fresh_attrs.keys()
    for k, v in fresh_attrs.items():
        assert str(reused_attrs[k]) == str(v), k


def test_another_seed_or_scene_text_prepares_afresh(tmp_path):
    from granfab_dem import prepcache

    base = _scene()
    assert prepcache.entry_key(_scene(seed=4)) != prepcache.entry_key(base)
    assert prepcache.entry_key(_scene(SCENE + "\n# a comment\n")) != prepcache.entry_key(base)
    assert prepcache.entry_key(_scene()) == prepcache.entry_key(base)
    assert prepcache.load(tmp_path, base) is None


def test_an_unreadable_entry_is_prepared_again_and_replaced(tmp_path):
    from granfab_dem import prepcache
    from granfab_dem.runner import initial_simulation

    scene = _scene()
    entry = tmp_path / f"{prepcache.entry_key(scene)}.npz"
    entry.write_bytes(b"not an npz file")
    sim, info = initial_simulation(scene, prepared_cache=tmp_path)
    assert "preparation_cached" not in info and info["prepared"] == "compressed"
    again, info2 = prepcache.load(tmp_path, scene)
    assert info2 == {k: (v.item() if hasattr(v, "item") else v) for k, v in info.items()}
    assert (again.s == sim.s).all() and (again.v == sim.v).all()


def test_a_folder_that_cannot_be_made_is_no_error(tmp_path):
    from granfab_dem.runner import initial_simulation

    blocked = tmp_path / "a_file"
    blocked.write_text("in the way of the cache folder")
    _, info = initial_simulation(_scene(), prepared_cache=blocked / "prepared")
    assert info["prepared"] == "compressed"
    assert blocked.read_text() == "in the way of the cache folder"
