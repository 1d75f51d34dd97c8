"""Where the CPU time of one ``granfab dem run`` goes, stage by stage; ONE JSON line.

Usage::

    NUMBA_NUM_THREADS=1 python benchmarks/dem_run_stages.py [SCENE] [--out RUN.h5]

SCENE defaults to ``dem/validation/lammps_biaxial_n4000/scene.toml`` (the run
``benchmarks/peer_wall.py`` times against LAMMPS). The command runs in this process, as
``granfab dem run SCENE -o RUN.h5 --no-progress`` does, with a CPU-time clock
(``time.process_time``) around the engine's stages:

* ``startup_s``: from the interpreter's start to the first step (imports, numba's start-up and
  cache loads, the scene, the packing, the first neighbour list);
* ``step_s``: the compiled stepping (``Simulation._call``), ``rebuild_s`` the neighbour
  rebuilds and ``servo_stiffness_s`` the servo's stiffness re-estimates between steps;
* ``record_s``: the output points (``RunRecorder.record``), of which ``contact_set_s`` (the
  contacts of the outputs), ``micro_s`` (``MicroRecorder.record``) and ``append_s`` (the
  run-file rows);
* ``checkpoint_s`` and ``close_s``: the checkpoints and the final write of the run file;
* ``total_s``: the whole process (user + system).

A stage called inside another counts in both (the first neighbour list in ``startup_s`` and
``rebuild_s``, the servo's contact sets in ``servo_stiffness_s``); ``calls`` has the number of
calls per stage and per ``outer/inner`` pair.

Kernels come from numba's cache: run once before to fill it. CPU seconds are steadier than
wall seconds on a shared machine, but other processes still inflate them (shared caches): the
line records the load average.
"""

from __future__ import annotations

import argparse
import contextlib
import datetime
import json
import os
import platform
import resource
import sys
import tempfile
import time
from pathlib import Path

from _provenance import git_rev  # benchmarks/_provenance.py, beside this script

ROOT = Path(__file__).resolve().parents[1]
CASE = ROOT / "dem" / "validation" / "lammps_biaxial_n4000" / "scene.toml"


class StageClock:
    """CPU seconds and calls per stage, and the process CPU time at the first step (the
    clock counts from the interpreter's start, so that is the start-up)."""

    def __init__(self) -> None:
        self.seconds: dict[str, float] = {}
        self.calls: dict[str, int] = {}
        self.first_step: float | None = None
        self.open: list[str] = []

    def wrap(self, owner, name: str, stage: str) -> None:
        """Time every call of ``owner.name`` under ``stage``; a stage inside another counts in
        both, and also as ``outer/stage``."""
        inner = getattr(owner, name)

        def timed(*args, **kwargs):
            t = time.process_time()
            if stage == "step" and self.first_step is None:
                self.first_step = t
            keys = [stage] + [f"{outer}/{stage}" for outer in self.open]
            self.open.append(stage)
            try:
                return inner(*args, **kwargs)
            finally:
                self.open.pop()
                for key in keys:
                    self.seconds[key] = self.seconds.get(key, 0.0) + time.process_time() - t
                    self.calls[key] = self.calls.get(key, 0) + 1

        setattr(owner, name, timed)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n", 1)[0])
    ap.add_argument("scene", nargs="?", default=str(CASE))
    ap.add_argument("--out", default=None, help="the run file (default: a temporary one)")
    args = ap.parse_args(argv)
    load = os.getloadavg()[0]

    from granfab_dem import recorder, runfile, runner, simulation

    from granfab.cli.main import main as granfab

    clock = StageClock()
    sim = simulation.Simulation
    for owner, name, stage in (
            (sim, "_call", "step"), (sim, "rebuild", "rebuild"),
            (sim, "update_servo_stiffness", "servo_stiffness"), (sim, "contact_set", "contacts"),
            (runner.RunRecorder, "record", "record"), (recorder.MicroRecorder, "record", "micro"),
            (runfile.RunWriter, "append", "append"),
            (runner.RunRecorder, "maybe_checkpoint", "checkpoint"),
            (runfile.RunWriter, "close", "close")):
        clock.wrap(owner, name, stage)
    with tempfile.TemporaryDirectory() as tmp, contextlib.redirect_stdout(sys.stderr):
        out = args.out or str(Path(tmp) / "run.h5")
        status = granfab(["dem", "run", args.scene, "-o", out, "--no-progress"])
    ru = resource.getrusage(resource.RUSAGE_SELF)
    s, n = clock.seconds, clock.calls
    result = {
        "scene": str(args.scene), "status": status,
        "startup_s": clock.first_step or 0.0,
        "step_s": s.get("step", 0.0), "rebuild_s": s.get("rebuild", 0.0),
        "servo_stiffness_s": s.get("servo_stiffness", 0.0), "record_s": s.get("record", 0.0),
        "contact_set_s": s.get("record/contacts", 0.0),
        "micro_s": s.get("micro", 0.0), "append_s": s.get("append", 0.0),
        "checkpoint_s": s.get("checkpoint", 0.0), "close_s": s.get("close", 0.0),
        "total_s": ru.ru_utime + ru.ru_stime,
        "calls": n, "load_average": load,
        "date": datetime.datetime.now(datetime.UTC).isoformat(timespec="seconds"),
        "git": git_rev(), "machine": platform.node(),
        "numba_threads": os.environ.get("NUMBA_NUM_THREADS", ""),
    }
    print(json.dumps(result, allow_nan=False))
    return 0 if status == 0 else 1


if __name__ == "__main__":
    sys.exit(main())
