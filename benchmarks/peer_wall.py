"""Wall time of the whole validation run, LAMMPS against the engine, one core; ONE JSON line.

Usage::

    python benchmarks/peer_wall.py [--lmp PATH] [--repeat 1]

Both codes run ``dem/validation/lammps_biaxial_n4000`` from the prepared packing (no
preparation) to eps_a = 1e-2 (LAMMPS 71 365 steps; the engine 71 725, its true strain rate being
constant), each as a fresh process so that start-up counts:

* **LAMMPS** (``--lmp``, default the ``lmp`` on ``PATH``; ``pip install "lammps[mpi]"`` into a
  separate virtual environment gives one): the input this script writes -- ``gran/hooke/history``
  with the case's parameters, ``fix deform ... x erate -2.5e-4 remap x`` on the engine's axes (the
  packing as the engine reads it, so both load the same physical axis), ``press/berendsen y``
  for the lateral stress, and Z, stresses and strains printed every 500 steps as LAMMPS's own
  case did. One MPI rank, ``OMP_NUM_THREADS=1``.
* **the engine**: ``granfab dem run scene.toml -o RUN.h5 --no-progress`` with
  ``NUMBA_NUM_THREADS=1``: its 297 output points with the full microstatistics, the run file,
  the checkpoint at the end. Kernels come from numba's cache (run once before to fill it: a cold
  compilation is reported separately by ``benchmarks/cold_start.py``).

The JSON line has each code's wall time (best of ``--repeat``) and child CPU time, the ratio
``lammps_s / engine_s`` (> 1: the engine is faster), the load average before the runs (the
machine may be shared: wall times then carry that noise), date, git revision and machine. Exit 2
when no LAMMPS executable is found.
"""

from __future__ import annotations

import argparse
import datetime
import json
import os
import platform
import resource
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from _provenance import git_rev  # benchmarks/_provenance.py, beside this script

ROOT = Path(__file__).resolve().parents[1]
CASE = ROOT / "dem" / "validation" / "lammps_biaxial_n4000"

LAMMPS_INPUT = """\
# the validation case on the engine's axes: axial = x, lateral = y (written by peer_wall.py)
units lj
dimension 2
atom_style sphere
boundary p p p
comm_modify vel yes
newton off
read_data packing.data
set group all density/disc 1.0
neighbor 0.2 bin
neigh_modify delay 0 every 1 check yes
timestep 5.604991216397929e-4
pair_style gran/hooke/history 1.0e5 5.0e4 200.0 0.0 0.5 0
pair_coeff * *
fix 1 all nve/sphere disc
fix 2 all enforce2d
compute cn all contact/atom
compute zs all reduce sum c_cn
variable Z equal c_zs/atoms
variable lx0 equal $(lx)
variable ea equal 1.0-lx/${lx0}
thermo_style custom step v_ea pxx pyy pxy v_Z
thermo_modify norm no
thermo 500
fix 3 all deform 1 x erate -2.5e-4 remap x
fix 4 all press/berendsen y 10.0 10.0 1.0 modulus 100.0
fix 5 all print 500 "$(step),$(v_ea:%.6e),$(pxx:%.6f),$(pyy:%.6f),$(v_Z:%.5f)" &
    file curve.csv screen no title "step,eps_axial,sigma_xx,sigma_yy,Z"
run 71365
"""


def _timed(cmd: list[str], cwd: Path, env: dict) -> tuple[float, float]:
    """(wall s, CPU s) of one child process; raises when it fails."""
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.perf_counter()
    proc = subprocess.run(cmd, cwd=cwd, env=env, capture_output=True, text=True, check=False)
    wall = time.perf_counter() - t0
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    if proc.returncode != 0:
        tail = (proc.stderr or proc.stdout)[-2000:]
        raise RuntimeError(f"{cmd[0]} exited {proc.returncode}: {tail}")
    cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    return wall, cpu


def _lammps_case(folder: Path) -> None:
    """The packing as a LAMMPS data file and the input, in ``folder``."""
    from granfab_dem.packings import read_text, write_lammps

    write_lammps(folder / "packing.data", read_text(CASE / "packing.txt"), density=1.0)
    (folder / "in.biax").write_text(LAMMPS_INPUT, encoding="utf-8")


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n", 1)[0])
    ap.add_argument("--lmp", default=None, help="the LAMMPS executable (default: lmp on PATH)")
    ap.add_argument("--repeat", type=int, default=1, help="runs of each code, best reported")
    ap.add_argument("--curve", type=Path, default=None,
                    help="keep LAMMPS's printed rows (engine axes) in this CSV file")
    args = ap.parse_args(argv)
    lmp = args.lmp or shutil.which("lmp")
    if not lmp or not Path(lmp).exists():
        print("peer_wall: no LAMMPS executable (give --lmp, or pip install \"lammps[mpi]\" into "
              "a separate virtual environment)", file=sys.stderr)
        return 2
    env = dict(os.environ, OMP_NUM_THREADS="1", NUMBA_NUM_THREADS="1")
    load = os.getloadavg()[0]
    lammps, engine = [], []
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        _lammps_case(folder)
        for _ in range(max(1, args.repeat)):
            lammps.append(_timed([lmp, "-in", "in.biax", "-log", "log.lammps", "-screen",
                                  "none"], folder, env))
            engine.append(_timed([sys.executable, "-m", "granfab.cli.main", "dem", "run",
                                  str(CASE / "scene.toml"), "-o", str(folder / "run.h5"),
                                  "--no-progress"], folder, env))
        text = (folder / "curve.csv").read_text(encoding="utf-8")
        if args.curve is not None:
            args.curve.write_text(text, encoding="utf-8")
        last = text.splitlines()[-1].split(",")
    lw, lc = min(lammps)
    ew, ec = min(engine)
    result = {"lammps_s": lw, "lammps_cpu_s": lc, "engine_s": ew, "engine_cpu_s": ec,
              "ratio": lw / ew, "ratio_cpu": lc / ec, "steps_lammps": 71365,
              "steps_engine": 71725, "n": 4000,
              "lammps_last_row": {"eps_axial": float(last[1]), "Z": float(last[4])},
              "repeat": max(1, args.repeat), "load_average": load,
              "date": datetime.datetime.now(datetime.UTC).isoformat(timespec="seconds"),
              "git": git_rev(), "machine": platform.node(), "lmp": str(lmp)}
    print(json.dumps(result, allow_nan=False))
    return 0


if __name__ == "__main__":
    sys.exit(main())
