"""kill -9 in the middle of a write: no file with the final name, or the old one intact."""

from __future__ import annotations

import subprocess
import sys
import textwrap
import time

import pytest
from granfab_dem.errors import FileFormatError
from granfab_dem.runfile import RunWriter, open_run

WRITER = textwrap.dedent(
    """
    import sys, time
    import numpy as np
    from granfab_dem.atomic import atomic_h5, atomic_open
    from granfab_dem.runfile import RunWriter
    kind, final, flag = sys.argv[1:4]
    if kind == "text":
        with atomic_open(final, "w") as fh:
            fh.write("partial " * 1000)
            fh.flush()
            open(flag, "w").close()
            time.sleep(60)
            fh.write("end")
    elif kind == "h5":
        with atomic_h5(final) as f:
            f.create_dataset("x", data=np.arange(100000.0))
            f.flush()
            open(flag, "w").close()
            time.sleep(60)
    else:  # a run file mid-run, between outputs
        w = RunWriter(final, scene_text="a = 1", seed=1)
        for k in range(3):
            w.append({"time": float(k)})
        open(flag, "w").close()
        time.sleep(60)
        w.close()
    """
)


def kill_mid_write(kind, final, tmp_path):
    flag = tmp_path / f"{kind}.flag"
    proc = subprocess.Popen([sys.executable, "-c", WRITER, kind, str(final), str(flag)])
    try:
        deadline = time.monotonic() + 60
        while not flag.exists():
            assert proc.poll() is None, "writer exited early"
            assert time.monotonic() < deadline, "writer never reached the write"
            time.sleep(0.02)
        proc.kill()  # SIGKILL: no cleanup handler runs
        proc.wait(timeout=30)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    assert proc.returncode == -9


@pytest.mark.parametrize("kind", ["text", "h5", "run"])
def test_kill_without_old_file_leaves_no_final_name(tmp_path, kind):
    final = tmp_path / ("out.txt" if kind == "text" else "out.h5")
    kill_mid_write(kind, final, tmp_path)
    assert not final.exists()
    leftovers = [p.name for p in tmp_path.iterdir() if not p.name.endswith(".flag")]
    assert all(name.startswith(".out.") and name.endswith(".tmp") for name in leftovers)


def test_kill_keeps_old_files_intact(tmp_path):
    text = tmp_path / "out.txt"
    text.write_text("old complete file\n")
    kill_mid_write("text", text, tmp_path)
    assert text.read_text() == "old complete file\n"

    run = tmp_path / "out.h5"
    with RunWriter(run, scene_text="old", seed=5) as w:
        w.append({"time": 0.5})
    before = run.read_bytes()
    kill_mid_write("run", run, tmp_path)
    assert run.read_bytes() == before
    with open_run(run) as r:
        assert r.scene_text == "old" and r.status.value == "complete"
    # the killed run's working file never claims to be complete
    for tmp in tmp_path.glob(".out.h5.*.tmp"):
        try:
            with open_run(tmp) as r:
                assert r.status.value == "running"
        except FileFormatError:
            pass  # a half-written working file may be unreadable: that is allowed
