"""Whole DEM runs through the command line, as a user starts them (subprocesses):

* same seed and thread count -> bitwise-identical run files (apart from ``created``);
* NUMBA_NUM_THREADS=1 vs 2 -> results agree to round-off (measured: bitwise equal; asserted to
  a relative 1e-12 of each series' scale so that a legitimate reduction-order change would not
  break it, while any real difference would);
* ``kill -9`` in the middle of a run after a checkpoint, then ``--resume`` -> the final file is
  bitwise identical to the uninterrupted run's.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
from _tiny_scene import BIAXIAL_4E3, tiny_scene
from granfab_dem.runfile import RunStatus, checkpoint_path, open_run, run_digest

TINY_SCENE = tiny_scene(name="reliability tiny biaxial", extra=BIAXIAL_4E3 + """\
snapshots = [0, 3, -1]
checkpoint_every = 1500
checkpoint_seconds = 0.0
""")


def granfab(*args, threads=1, check=True, **popen):
    env = dict(os.environ, NUMBA_NUM_THREADS=str(threads))
    cmd = [sys.executable, "-m", "granfab.cli.main", *map(str, args)]
    if popen:
        return subprocess.Popen(cmd, env=env, **popen)
    proc = subprocess.run(cmd, env=env, capture_output=True, text=True, timeout=300)
    if check:
        assert proc.returncode == 0, proc.stderr[-3000:]
    return proc


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    """The tiny scene and its reference run (one thread)."""
    root = tmp_path_factory.mktemp("runs")
    scene = root / "tiny.toml"
    scene.write_text(TINY_SCENE)
    ref = root / "ref.h5"
    granfab("dem", "run", scene, "-o", ref, "--no-progress")
    return scene, ref


def test_reference_run_is_complete(runs):
    scene, ref = runs
    with open_run(ref, require_complete=True) as r:
        assert r.scene_text == TINY_SCENE and r.seed == 3
        assert r.n_outputs >= 8 and r.has_checkpoint
        assert r.snapshot_indices[0] == 0 and len(r.snapshot_indices) == r.n_outputs
    assert not checkpoint_path(ref).exists()


def test_same_seed_same_threads_bitwise_identical(runs, tmp_path):
    scene, ref = runs
    again = tmp_path / "again.h5"
    granfab("dem", "run", scene, "-o", again, "--no-progress")
    assert run_digest(again) == run_digest(ref)


def test_other_seed_differs(runs, tmp_path):
    scene, ref = runs
    other = tmp_path / "other.h5"
    granfab("dem", "run", scene, "-o", other, "--no-progress", "--seed", 4)
    assert run_digest(other) != run_digest(ref)


def max_relative_difference(a, b) -> float:
    worst = 0.0
    with open_run(a) as ra, open_run(b) as rb:
        assert ra.series_names == rb.series_names and ra.n_outputs == rb.n_outputs
        for name in ra.series_names:
            x, y = ra.series(name), rb.series(name)
            if x.dtype.kind != "f":
                assert np.array_equal(x, y), name
                continue
            both_nan = np.isnan(x) & np.isnan(y)
            assert np.array_equal(np.isnan(x), np.isnan(y)), name
            scale = np.max(np.abs(np.where(both_nan, 0.0, x)), initial=0.0) or 1.0
            diff = np.abs(np.where(both_nan, 0.0, x - y)) / scale
            worst = max(worst, float(np.max(diff, initial=0.0)))
    return worst


def test_thread_count_changes_results_only_at_round_off(runs, tmp_path):
    scene, ref = runs
    two = tmp_path / "two_threads.h5"
    granfab("dem", "run", scene, "-o", two, "--no-progress", threads=2)
    worst = max_relative_difference(ref, two)
    print(f"NUMBA_NUM_THREADS 1 vs 2: max relative series difference {worst:.3g}")
    assert worst <= 1e-12


def test_kill_minus_9_then_resume_is_bitwise_identical(runs, tmp_path):
    scene, ref = runs
    out = tmp_path / "killed.h5"
    side = checkpoint_path(out)
    proc = granfab("dem", "run", scene, "-o", out, "--no-progress",
                   stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)  # fmt: skip
    try:
        deadline = time.monotonic() + 240
        while not side.exists():
            assert proc.poll() is None, proc.stderr.read().decode()[-3000:]
            assert time.monotonic() < deadline, "no checkpoint was written"
            time.sleep(0.005)
        os.kill(proc.pid, signal.SIGKILL)
        proc.wait(timeout=60)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    assert proc.returncode == -signal.SIGKILL
    assert not out.exists(), "the run finished before it was killed: lengthen TINY_SCENE"
    with open_run(side) as ck, open_run(ref) as r:
        assert ck.status is RunStatus.RUNNING and 0 < ck.n_outputs < r.n_outputs
    resumed = granfab("dem", "run", scene, "-o", out, "--no-progress", "--resume")
    assert resumed.returncode == 0
    assert run_digest(out) == run_digest(ref)
    assert not side.exists()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["killed.h5"]


def test_resume_without_checkpoint_is_a_usage_error(runs, tmp_path):
    scene, _ = runs
    proc = granfab("dem", "run", scene, "-o", tmp_path / "none.h5", "--resume", check=False)
    assert proc.returncode == 2
    assert "nothing to resume" in proc.stderr


def _bytes_without_created(path) -> bytes:
    import h5py

    with h5py.File(path, "r") as f:
        created = f.attrs["created"]
    created = created.encode() if isinstance(created, str) else bytes(created)
    data = path.read_bytes()
    assert data.count(created) == 1
    return data.replace(created, b"#" * len(created))


def test_driver_same_input_bitwise_identical(tmp_path):
    models = Path(__file__).resolve().parents[1] / "models"
    card = models / "cards" / "benchmark_exponential_w08.toml"
    path = models / "paths" / "benchmark_drained_eta045.toml"
    outs = [tmp_path / "d1.h5", tmp_path / "d2.h5"]
    for out in outs:
        granfab("drive", card, path, "-o", out)
    assert _bytes_without_created(outs[0]) == _bytes_without_created(outs[1])


def test_resume_with_another_load_path_is_refused(runs, tmp_path):
    scene, _ = runs
    out = tmp_path / "run.h5"
    from granfab_dem.runfile import RunWriter

    w = RunWriter(out, scene_text=TINY_SCENE, seed=3, attrs={"load_path": ""})
    w.write_checkpoint({"x": np.zeros(1)}, {"step": 0})
    w.abandon()
    other = Path(__file__).resolve().parents[1] / "models" / "paths" / "drained_biaxial.toml"
    proc = granfab("dem", "run", scene, "-o", out, "--resume", "--path", other, check=False)
    assert proc.returncode == 2 and "--path" in proc.stderr
    assert checkpoint_path(out).exists()


def test_resume_of_a_checkpoint_without_the_loading_cell_is_refused(runs, tmp_path):
    """A checkpoint of an engine that did not record the cell at the start of loading cannot
    give the engineering strains: exit 2 naming --resume, the sidecar kept."""
    scene, _ = runs
    out = tmp_path / "run.h5"
    from granfab_dem.runfile import RunWriter

    w = RunWriter(out, scene_text=TINY_SCENE, seed=3, attrs={"load_path": ""})
    w.write_checkpoint({"x": np.zeros(1)}, {"step": 0})
    w.abandon()
    proc = granfab("dem", "run", scene, "-o", out, "--resume", check=False)
    err = proc.stderr.strip().splitlines()
    assert proc.returncode == 2 and len(err) == 1
    assert "--resume" in err[0] and "engineering strains" in err[0]
    assert checkpoint_path(out).exists()


def test_sigterm_closes_interrupted_and_resumes(runs, tmp_path):
    """SIGTERM (a scheduler's kill) ends the run like Ctrl-C: exit 130, a run file marked
    'interrupted' up to the last output, the sidecar kept; --resume completes it bitwise."""
    scene, ref = runs
    out = tmp_path / "term.h5"
    side = checkpoint_path(out)
    proc = granfab("dem", "run", scene, "-o", out, "--no-progress",
                   stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)  # fmt: skip
    try:
        deadline = time.monotonic() + 240
        while not side.exists():
            assert proc.poll() is None, proc.stderr.read().decode()[-3000:]
            assert time.monotonic() < deadline, "no checkpoint was written"
            time.sleep(0.005)
        proc.terminate()
        proc.wait(timeout=120)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    assert proc.returncode == 130, proc.stderr.read().decode()[-3000:]
    with open_run(out) as r, open_run(ref) as full:
        assert r.status is RunStatus.INTERRUPTED and r.n_outputs < full.n_outputs
    assert side.exists()
    granfab("dem", "run", scene, "-o", out, "--no-progress", "--resume")
    assert run_digest(out) == run_digest(ref)


def test_wall_clock_checkpoints_do_not_change_the_run(runs, tmp_path):
    """Checkpoints at arbitrary (wall-clock) moments leave every dataset bit-identical."""
    scene, ref = runs
    busy = tmp_path / "busy.toml"
    busy.write_text(TINY_SCENE.replace("checkpoint_every = 1500", "checkpoint_every = 1")
                    .replace("checkpoint_seconds = 0.0", "checkpoint_seconds = 1e-9"))  # fmt: skip
    out = tmp_path / "busy.h5"
    granfab("dem", "run", busy, "-o", out, "--no-progress")
    assert run_digest(out, ignore_attrs=("created", "scene")) == run_digest(
        ref, ignore_attrs=("created", "scene")
    )


# The tiny scene loaded ten times further, with the default checkpoints (every 600 s: none in a
# run this short), so that only the interrupt itself can write the checkpoint.
LONG_SCENE = (TINY_SCENE.replace("axial_strain = 0.004", "axial_strain = 0.04")
              .replace("checkpoint_every = 1500\ncheckpoint_seconds = 0.0\n", ""))


@pytest.fixture(scope="module")
def long_run(tmp_path_factory):
    root = tmp_path_factory.mktemp("long")
    scene = root / "long.toml"
    scene.write_text(LONG_SCENE)
    ref = root / "ref.h5"
    granfab("dem", "run", scene, "-o", ref, "--no-progress")
    return scene, ref


def _interrupt_mid_run(scene, out, sig, delay: float):
    """Start ``dem run``, send ``sig`` ``delay`` seconds after loading began; (rc, stderr)."""
    proc = granfab("dem", "run", scene, "-o", out, "--no-progress",
                   stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)  # fmt: skip
    try:
        deadline = time.monotonic() + 240
        while not list(out.parent.glob(f".{out.name}.*.tmp")):  # the working file: loading
            assert proc.poll() is None, proc.stderr.read().decode()[-3000:]
            assert time.monotonic() < deadline, "the loading never started"
            time.sleep(0.005)
        time.sleep(delay)
        os.kill(proc.pid, sig)
        _, err = proc.communicate(timeout=120)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    return proc.returncode, err.decode()


@pytest.mark.parametrize(("sig", "delay"), [(signal.SIGINT, 0.5), (signal.SIGTERM, 0.0)],
                         ids=["SIGINT", "SIGTERM"])
def test_interrupt_writes_a_checkpoint_and_says_how_to_resume(long_run, tmp_path, sig, delay):
    """No periodic checkpoint is due, yet the signal leaves a resumable run; the command the
    message names completes it bit for bit as the uninterrupted run."""
    import shlex

    scene, ref = long_run
    out = tmp_path / "interrupted.h5"
    rc, err = _interrupt_mid_run(scene, out, sig, delay)
    assert rc == 130, err[-3000:]
    line = err.strip().splitlines()[-1]
    assert line.startswith(f"granfab: interrupted: {signal.Signals(sig).name} at step "), line
    assert f"checkpoint written to {checkpoint_path(out)}" in line
    with open_run(out) as r, open_run(ref) as full:
        assert r.status is RunStatus.INTERRUPTED and r.n_outputs < full.n_outputs
    command = shlex.split(line.split("resume with: ", 1)[1])
    assert command[:3] == ["granfab", "dem", "run"] and command[-1] == "--resume"
    granfab(*command[1:])
    assert run_digest(out) == run_digest(ref)
    assert not checkpoint_path(out).exists()
    again = granfab(*command[1:])
    assert "already complete" in again.stdout


def test_resume_of_a_complete_run_of_another_scene_is_refused(long_run, runs):
    scene, _ = runs
    _, long_ref = long_run
    proc = granfab("dem", "run", scene, "-o", long_ref, "--resume", check=False)
    assert proc.returncode == 2 and "another scene or seed" in proc.stderr


def test_interrupted_ensemble_sample_resumes_from_its_checkpoint(long_run, tmp_path):
    """SIGINT in an ensemble sample checkpoints it; the named --resume command continues the
    sample from there and it ends equal, series by series, to the uninterrupted run."""
    import shlex

    scene, ref = long_run
    out = tmp_path / "ens.h5"
    folder = tmp_path / "ens.samples"
    proc = granfab("ensemble", scene, "--samples", "1", "-o", out, "--no-progress",
                   stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)  # fmt: skip
    try:
        deadline = time.monotonic() + 240
        while not (folder.is_dir() and list(folder.glob(".sample_3.h5.*.tmp"))):
            assert proc.poll() is None, proc.stderr.read().decode()[-3000:]
            assert time.monotonic() < deadline, "the sample's loading never started"
            time.sleep(0.005)
        time.sleep(0.5)
        proc.send_signal(signal.SIGINT)
        _, err = proc.communicate(timeout=120)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    err = err.decode()
    assert proc.returncode == 130, err[-3000:]
    sample = folder / "sample_3.h5"
    assert checkpoint_path(sample).exists() and not out.exists()
    line = err.strip().splitlines()[-1]
    command = shlex.split(line.split("resume with: ", 1)[1])
    assert command[:2] == ["granfab", "ensemble"] and command[-1] == "--resume"
    granfab(*command[1:])
    assert not checkpoint_path(sample).exists()
    with open_run(sample, require_complete=True) as a, open_run(ref) as b:
        assert a.series_names == b.series_names
        for name in a.series_names:
            assert np.array_equal(a.series(name), b.series(name), equal_nan=True), name
