"""First-run (cold) and second-run (warm) wall time of the main commands, one JSON line each.

Each command runs as a subprocess with a fresh ``NUMBA_CACHE_DIR`` and ``GRANFAB_KERNEL_DIR``
in a temporary folder: once cold (every numba kernel compiled) and once warm (the same caches,
so everything loads from disk). The line also says how many "compiling" notices each run
printed on stderr and the exit status (a command that fails still has a compile time), and
the CPU seconds of each run (user + system), which a loaded machine inflates far less than the
wall time.

Usage: ``python benchmarks/cold_start.py [--only NAME ...] [--quick]``. Commands: ``demo``
(``granfab demo``; ``--quick`` makes it ``granfab demo --quick``), ``dem-run`` (the quick demo
scene), ``calibrate`` (``dem/reference/biaxial_dense.h5``), ``drive`` (a bundled card on a
bundled path), ``work-precision`` (the same pair). The times are wall seconds on whatever else
the machine is doing: say how loaded it was when you quote them.
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def _commands(quick: bool) -> dict[str, list[str]]:
    cards, paths = ROOT / "models" / "cards", ROOT / "models" / "paths"
    card, path = str(cards / "dem_like_2nd.toml"), str(paths / "drained_biaxial.toml")
    return {
        "demo": ["demo", "--no-progress", "--out", "{tmp}/demo",
                 *(["--quick"] if quick else [])],
        "dem-run": ["dem", "run", str(ROOT / "dem" / "scenes" / "demo_quick.toml"),
                    "--no-progress", "-o", "{tmp}/run.h5"],
        "calibrate": ["calibrate", str(ROOT / "dem" / "reference" / "biaxial_dense.h5"),
                      "-o", "{tmp}/card.toml"],
        "drive": ["drive", card, path, "-o", "{tmp}/drive.h5"],
        "work-precision": ["chart", "work-precision", card, path, "-o", "{tmp}/wp.png",
                           "--repeats", "1"],
    }


def _children_cpu() -> float:
    r = resource.getrusage(resource.RUSAGE_CHILDREN)
    return r.ru_utime + r.ru_stime


def _run(args: list[str], env: dict[str, str], tmp: str) -> dict:
    argv = [sys.executable, "-m", "granfab.cli.main", *(a.format(tmp=tmp) for a in args)]
    t0, c0 = time.perf_counter(), _children_cpu()
    proc = subprocess.run(argv, env=env, capture_output=True, text=True, cwd=tmp)
    seconds, cpu = time.perf_counter() - t0, _children_cpu() - c0
    notices = [ln for ln in proc.stderr.splitlines() if "compiling" in ln]
    return {"seconds": round(seconds, 1), "cpu": round(cpu, 1), "exit": proc.returncode,
            "notices": len(notices),
            "stderr_tail": proc.stderr.strip().splitlines()[-1:] if proc.returncode else []}


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--only", nargs="*", default=None, help="commands to time (default all)")
    ap.add_argument("--quick", action="store_true", help="granfab demo --quick")
    args = ap.parse_args(argv)
    commands = _commands(args.quick)
    names = args.only or list(commands)
    for name in names:
        if name not in commands:
            ap.error(f"unknown command {name!r}; known: {', '.join(commands)}")
    for name in names:
        with tempfile.TemporaryDirectory(prefix="granfab-cold-") as tmp:
            env = dict(os.environ, NUMBA_CACHE_DIR=f"{tmp}/numba",
                       GRANFAB_KERNEL_DIR=f"{tmp}/kernels")
            env["PYTHONPATH"] = os.pathsep.join(
                [str(ROOT / "src"), str(ROOT / "dem"), str(ROOT / "models"),
                 env.get("PYTHONPATH", "")])
            cold = _run(commands[name], env, tmp)
            warm = _run(commands[name], env, tmp)
        print(json.dumps({"command": name, "cold_s": cold["seconds"], "warm_s": warm["seconds"],
                          "cold_cpu_s": cold["cpu"], "warm_cpu_s": warm["cpu"],
                          "cold_exit": cold["exit"], "warm_exit": warm["exit"],
                          "cold_notices": cold["notices"], "warm_notices": warm["notices"],
                          "cpus": os.cpu_count(), "load_1min": round(os.getloadavg()[0], 2),
                          **({"error": cold["stderr_tail"]} if cold["exit"] else {})}),
              flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
