"""DEM engine throughput on the standard bench scene; prints ONE JSON line.

Usage::

    NUMBA_NUM_THREADS=1 python benchmarks/dem_throughput.py [--n 4000] [--steps 10000]
    NUMBA_NUM_THREADS=2 python benchmarks/dem_throughput.py --sweep   # 1k, 4k, 16k, 64k

The scene, the preparation and what is timed are described in :mod:`granfab_dem.bench`.
Prepared packings are cached (``--cache``, default ``$TMPDIR/granfab_bench``) because preparing
4000 disks at kappa = 1e4 takes longer than the timed loop; the set-up time reported is the one
of this invocation (a cache hit makes it small; ``prepare_s`` gives the preparation time when
it was done). Sizes above 4000 tile the 4000-disk packing (same local structure). The JSON line
also records the date, the git revision and the machine (the reference machine is shared by
several jobs: figures are noisy, best of ``--repeat`` is reported).
"""

from __future__ import annotations

import argparse
import datetime
import json
import os
import platform
import sys
import tempfile
import time
from pathlib import Path

from _provenance import git_rev  # benchmarks/_provenance.py, beside this script


def measure(n: int, steps: int, repeat: int, cache: Path) -> dict:
    from granfab_dem.bench import cached_packing, run_benchmark, tile

    base_n = n if n <= 4000 else 4000
    t0 = time.perf_counter()
    pk, prep = cached_packing(base_n, cache)
    k = 1
    while base_n * k * k < n:
        k *= 2
    if k > 1:
        pk = tile(pk, k)
    setup = time.perf_counter() - t0
    best = None
    for _ in range(repeat):
        res = run_benchmark(steps=steps, packing=pk)
        if best is None or res["particle_steps_per_cpu_s"] > best["particle_steps_per_cpu_s"]:
            best = res
    best["setup_s"] = setup + best["setup_s"]
    best["prepare_s"] = prep
    return best


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=4000)
    ap.add_argument("--steps", type=int, default=10000)
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--sweep", action="store_true", help="sizes 1000, 4000, 16000, 64000")
    ap.add_argument("--cache", default=os.path.join(tempfile.gettempdir(), "granfab_bench"))
    args = ap.parse_args(argv)
    cache = Path(args.cache)
    meta = {"date": datetime.datetime.now(datetime.UTC).isoformat(timespec="seconds"),
            "git": git_rev(), "machine": platform.processor() or platform.machine(),
            "cpus": os.cpu_count(), "load_avg_1min": os.getloadavg()[0],
            "note": "shared machine: best of repeats"}
    if args.sweep:
        rows = [measure(n, args.steps, args.repeat, cache) for n in (1000, 4000, 16000, 64000)]
        rates = [r["particle_steps_per_cpu_s"] for r in rows]
        out = {"sweep": [{k: r[k] for k in ("n", "threads", "particle_steps_per_s_per_core",
                                            "particle_steps_per_cpu_s", "bytes_per_particle",
                                            "contacts_per_particle")}
                         for r in rows],
               "cost_ratio_max_over_min": max(rates) / min(rates), **meta}
    else:
        out = {**measure(args.n, args.steps, args.repeat, cache), **meta}
    print(json.dumps(out, allow_nan=False))
    return 0


if __name__ == "__main__":
    sys.exit(main())
