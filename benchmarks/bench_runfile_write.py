"""Run-file writer cost: appending output points, checkpoints (a copy of the file each) and the
canonical close, for a run of realistic shape. Prints ONE JSON line.

Shape (defaults): N = 10000 disks, K = 400 output points with 60 series (a third of them Voigt
(3,)) and 10 histograms of 18-50 bins, a snapshot every 40 outputs, a checkpoint every 40
outputs with an engine-sized state (about 30 arrays of N or 3N rows).

    python benchmarks/bench_runfile_write.py [--n 10000] [--outputs 400] [--every 40]
"""

from __future__ import annotations

import argparse
import json
import platform
import tempfile
import time
from pathlib import Path

import numpy as np
from _provenance import git_rev  # benchmarks/_provenance.py, beside this script
from granfab_dem.runfile import RunWriter, run_digest


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--n", type=int, default=10000)
    ap.add_argument("--outputs", type=int, default=400)
    ap.add_argument("--every", type=int, default=40)
    args = ap.parse_args()
    rng = np.random.Generator(np.random.PCG64(1))
    n, m = args.n, 2 * args.n
    series = {f"s{k}": (rng.normal(size=3) if k % 3 == 0 else float(k)) for k in range(60)}
    hist = {f"h{k}": rng.random(18 if k < 6 else 50) for k in range(10)}
    snap = dict(positions=rng.random((n, 2)), radii=rng.random(n), cell=np.eye(2),
                velocities=rng.random((n, 2)), spins=rng.random(n),
                contacts=rng.integers(0, n, (m, 2)), contact_forces=rng.random((m, 2)))  # fmt: skip
    state = {f"a{k}": rng.random((n, 2) if k % 2 else n) for k in range(20)}
    state.update({f"t{k}": rng.random(3 * n) for k in range(10)})
    t_append = t_snap = t_ckpt = 0.0
    n_ckpt = 0
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "run.h5"
        t0 = time.perf_counter()
        w = RunWriter(out, scene_text="n = 1\n", seed=1)
        w.set_hist_edges(theta_edges=np.linspace(0, np.pi, 19))
        for k in range(args.outputs):
            t = time.perf_counter()
            w.append(series, hist)
            t_append += time.perf_counter() - t
            if k % args.every == 0:
                t = time.perf_counter()
                w.write_snapshot(k, **snap)
                t_snap += time.perf_counter() - t
                t = time.perf_counter()
                w.write_checkpoint(state, {"step": k, "rng": {"state": 2**100}})
                t_ckpt += time.perf_counter() - t
                n_ckpt += 1
        t = time.perf_counter()
        w.close()
        t_close = time.perf_counter() - t
        total = time.perf_counter() - t0
        size = out.stat().st_size
        t = time.perf_counter()
        run_digest(out)
        t_digest = time.perf_counter() - t
    git = git_rev()
    print(json.dumps({
        "bench": "runfile_write", "n": n, "outputs": args.outputs, "checkpoints": n_ckpt,
        "append_ms_per_output": 1e3 * t_append / args.outputs,
        "snapshot_ms": 1e3 * t_snap / n_ckpt, "checkpoint_ms_mean": 1e3 * t_ckpt / n_ckpt,
        "close_ms": 1e3 * t_close, "digest_ms": 1e3 * t_digest, "total_s": total,
        "file_mb": size / 1e6, "machine": platform.node(), "git": git,
        "date": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()),
    }))  # fmt: skip


if __name__ == "__main__":
    main()
