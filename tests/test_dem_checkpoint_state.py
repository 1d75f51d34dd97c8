"""Each component's state_dict / load_state, and the checkpoint layout they make together.

* the chatter filter and the net tracker save and restore their own state: a restored one
  goes on exactly as the original;
* the loop position survives its JSON form, "every program done" included;
* a recorder checkpoint in the layout the engine wrote before the net tracker had its own state
  (output 0's contacts as ``net0_<field>``) still loads, and continues bit for bit.
"""

from __future__ import annotations

import json

import numpy as np
import pytest
from granfab_dem.checkpoint import LoopPosition, prefixed, unprefixed
from granfab_dem.events import ChatterFilter, NetTracker
from granfab_dem.recorder import MicroRecorder
from test_micro_events import _trajectory


def _same(a: dict, b: dict) -> None:
    assert set(a) == set(b)
    for k in a:
        assert np.asarray(a[k]).dtype == np.asarray(b[k]).dtype, k
        assert np.array_equal(np.asarray(a[k]), np.asarray(b[k])), k


def test_the_net_tracker_restored_from_its_state_goes_on_as_the_original():
    r, states = _trajectory(2, n=300, steps=6)
    tracker = NetTracker(states[0][0], r.size)
    for cs, _, _ in states[1:3]:
        tracker.update(cs, mu=0.5, k_t=500.0, c_r=5.0)
    assert tracker.slid.any()  # the state is not the initial one
    restored = NetTracker.from_state(tracker.state_dict(), r.size)
    for cs, _, _ in states[3:]:
        a = tracker.update(cs, mu=0.5, k_t=500.0, c_r=5.0)
        b = restored.update(cs, mu=0.5, k_t=500.0, c_r=5.0)
        for x, y in zip(a, b, strict=True):
            assert np.array_equal(x, y)
    _same(tracker.state_dict(), restored.state_dict())


def test_the_chatter_filter_saves_its_pending_contacts():
    r, states = _trajectory(3, n=300, steps=3)
    (prev, x, H), (cur, _, _) = states[0], states[1]
    lost = np.flatnonzero(~np.isin(prev.key, cur.key))
    chatter = ChatterFilter()
    chatter.update(prev, lost, x, r, H, h_tol=1.0)
    assert len(chatter) > 0
    copy = ChatterFilter()
    copy.load_state(chatter.state_dict())
    _same(chatter.state_dict(), copy.state_dict())
    gained = np.arange(cur.n)
    for x_, y_ in zip(chatter.take_back(cur, gained), copy.take_back(cur, gained), strict=True):
        assert np.array_equal(x_, y_)


@pytest.mark.parametrize("position", [LoopPosition(2, 17, None), LoopPosition(0, 0, 350)])
def test_the_loop_position_survives_json(position):
    text = json.dumps(position.to_json())
    assert LoopPosition.from_json(json.loads(text), 5) == position


def test_a_checkpoint_after_the_last_program_is_past_every_program():
    assert LoopPosition.from_json(None, 3) == LoopPosition(3, 0, None)


def _legacy_layout(arrays: dict) -> dict:
    """The recorder arrays as the engine filed them before NetTracker.state_dict: output 0's
    contacts as ``net0_<field>``, the slip flags as ``net_slid``."""
    out = {k: v for k, v in arrays.items() if not k.startswith("net_first_")}
    out.update(prefixed("net0_", unprefixed("net_first_", arrays)))
    return out


def test_a_recorder_checkpoint_of_the_earlier_layout_loads_and_continues_bitwise():
    r, states = _trajectory(4, n=300, steps=8)
    whole = MicroRecorder(r.size, r, mu=0.5, k_t=500.0)
    for cs, x, H in states[:4]:
        whole.record(cs, x, H)
    arrays, attrs = whole.state_dict()
    old = _legacy_layout(arrays)
    assert "net0_key" in old and "net_slid" in old and not any("first" in k for k in old)
    resumed = MicroRecorder(r.size, r, mu=0.5, k_t=500.0)
    resumed.load_state(old, attrs)
    _same(resumed.state_dict()[0], arrays)
    for cs, x, H in states[4:]:
        a, ha = whole.record(cs, x, H)
        b, hb = resumed.record(cs, x, H)
        _same(dict(a), dict(b))
        _same(ha, hb)
