"""StopRequest turns SIGINT / SIGTERM into a request the engine honours where it can: the run
loop checkpoints first (tests/test_reliability_runs.py), the preparation stops with nothing to
resume, and a second signal stops at once."""

from __future__ import annotations

import os
import signal

import pytest
from _tiny_scene import tiny_scene
from granfab_dem.interrupts import Interrupted, StopRequest
from granfab_dem.runner import initial_simulation
from granfab_dem.scene import parse_scene

SCENE = tiny_scene()


def test_signals_are_recorded_then_a_second_one_stops_at_once():
    before = signal.getsignal(signal.SIGINT)
    with StopRequest() as stop:
        assert not stop.requested
        os.kill(os.getpid(), signal.SIGTERM)
        assert stop.requested and stop.signum == signal.SIGTERM
        with pytest.raises(KeyboardInterrupt):
            os.kill(os.getpid(), signal.SIGINT)
    assert signal.getsignal(signal.SIGINT) is before


def test_a_signal_during_the_preparation_stops_it_with_nothing_to_resume():
    scene = parse_scene(SCENE, source="interrupt.toml")
    with StopRequest() as stop:
        os.kill(os.getpid(), signal.SIGINT)
        with pytest.raises(Interrupted) as info:
            initial_simulation(scene, stop=stop)
    exc = info.value
    assert not exc.resumable and exc.checkpoint is None
    assert str(exc) == ("SIGINT during the preparation, before the loading started: no "
                        "checkpoint exists yet, nothing to resume")
