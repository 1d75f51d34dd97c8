"""A preparation that stops converging ends early with the numbers, not after max_steps; the
watch that decides it only reads the convergence measures."""

from __future__ import annotations

import math

from _tiny_scene import tiny_scene
from granfab_dem.prepare import StagnationWatch

from granfab.cli.main import main

STUCK_SCENE = tiny_scene(name="preparation that cannot meet its criteria", extra="""\
[prepare]
pressure_tolerance = 1e-12
kinetic_ratio = 1e-30
unbalanced_force = 1e-12
stagnation_steps = 20000
""")


def test_watch_waits_for_load_then_stalls_on_flat_measures():
    w = StagnationWatch(1000)
    for step in range(0, 5000, 200):  # a loose gas: p error ~ 1, nothing means much
        w.update(step, 0.99, math.inf, math.inf)
        assert not w.stalled(step)
    for step in range(5000, 20000, 200):  # loaded, every measure improving steadily
        w.update(step, 0.4 * 0.95 ** ((step - 5000) / 200), 1e-3, 1e-2)
        assert not w.stalled(step)
    for step in range(20000, 21000, 200):  # flat from here on
        w.update(step, 1e-3, 1e-3, 1e-2)
        assert not w.stalled(step)
    w.update(21000, 1e-3, 1e-3, 1e-2)
    assert w.stalled(21000) and w.longest >= 1000
    assert not StagnationWatch(0).stalled(10**9)


def test_watch_restarts_the_clock_on_an_improvement_of_any_measure():
    w = StagnationWatch(1000)
    w.update(0, 0.1, 1e-3, 1e-2)
    w.update(900, 0.1, 1e-3, 0.85e-2)  # only the unbalanced force improves, by 15 %
    assert not w.stalled(1800)
    assert w.stalled(1900)


def test_stagnating_preparation_stops_early_naming_the_numbers(tmp_path, capsys):
    scene = tmp_path / "stuck.toml"
    scene.write_text(STUCK_SCENE)
    code = main(["dem", "prepare", str(scene), "-o", str(tmp_path / "p.h5"), "--no-progress"])
    err = capsys.readouterr().err.strip().splitlines()[-1]
    assert code == 3, err
    assert "preparation stagnates: no improvement by 10 % in 20000 steps" in err
    assert "kinetic/elastic (now" in err and "needed 1.0e-30" in err
    step = int(err.split("step ")[1].split(":")[0])
    assert step < 3_000_000 // 10  # max_steps (the default) is far away
    assert not (tmp_path / "p.h5").exists()
