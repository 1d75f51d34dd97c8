"""Cost of the microstatistics at output points relative to the engine's throughput.

Set-up: the engine's bench scene (``granfab_dem.bench``: k_n = 1e5, p0 = 10, mu = 0.5), a
prepared packing of ``n / 4`` disks tiled 2 x 2 (preparing 4000 disks from scratch takes minutes),
loaded in drained biaxial compression at the scene's default inertial number so that contacts
change between output points. Timed, after a warm-up that compiles every kernel:

* ``step_s``: one engine step (``Simulation.advance``);
* ``contact_set_s`` and ``record_s``: extracting the ContactSet and one
  ``MicroRecorder.record`` call (median over ``records`` output points, ``gap`` steps apart).

The overhead at the default output schedule (``[output]`` defaults, drained biaxial to
``axial_strain``) is ``n_outputs * (contact_set_s + record_s) / (total_steps * step_s)``; the
worst single interval (the first log-spaced ones, often one or two steps long) and the fixed
``steps_per_output`` schedule of stress-only programs are reported too. Prints ONE JSON line.

Usage: ``NUMBA_NUM_THREADS=1 python benchmarks/micro_overhead.py [--n 4000] [--steps 2000]``
"""

from __future__ import annotations

import argparse
import json
import math
import platform
import time

import numpy as np
from _provenance import git_rev  # benchmarks/_provenance.py, beside this script


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=4000)
    ap.add_argument("--steps", type=int, default=2000)
    ap.add_argument("--records", type=int, default=15)
    ap.add_argument("--gap", type=int, default=50)
    ap.add_argument("--axial-strain", type=float, default=1e-2)
    args = ap.parse_args()

    import numba
    from granfab_dem import bench, control, runner
    from granfab_dem.recorder import MicroRecorder
    from granfab_dem.scene import parse_scene
    from granfab_dem.simulation import Simulation

    bench._warm_up()
    t0 = time.perf_counter()
    _, small = bench.prepared_bench_packing(max(args.n // 4, 16))
    packing = bench.tile(small, 2)
    scene = bench.bench_scene(packing.n)
    sim = Simulation.from_packing(scene, packing, mu=scene.contact.mu)
    setup_s = time.perf_counter() - t0

    # the default drained biaxial of this material (rate from the default inertial number)
    text = bench.BENCH_SCENE.format(n=packing.n, seed=1).replace(
        'type = "none"', f'type = "drained_biaxial"\naxial_strain = {args.axial_strain}')
    load_scene = parse_scene(text, source="<bench biaxial>")
    rate = runner.loading_rate(load_scene)
    prog = control.drained_biaxial(rate, load_scene.loading.lateral_stress,
                                   args.axial_strain)[0]
    sim.set_program(prog, load_scene.engine.rate_cap * rate)

    rec = MicroRecorder(sim.n, sim.r, mu=sim.mu, k_t=sim.kt)
    sim.advance(200)
    rec.record(sim.contact_set(), sim.positions(), sim.H)  # compiles the recorder's kernels
    sim.mark_output()

    t1 = time.perf_counter()
    sim.advance(args.steps)
    step_s = (time.perf_counter() - t1) / args.steps

    t_cs, t_rec = [], []
    for _ in range(args.records):
        sim.advance(args.gap)
        a = time.perf_counter()
        cs = sim.contact_set()
        b = time.perf_counter()
        rec.record(cs, sim.positions(), sim.H)
        c = time.perf_counter()
        sim.mark_output()
        t_cs.append(b - a)
        t_rec.append(c - b)
    cs_s, rec_s = float(np.median(t_cs)), float(np.median(t_rec))
    per_output = cs_s + rec_s

    points = runner.output_points(load_scene.output, args.axial_strain)
    strain_per_step = rate * sim.dt
    intervals = np.diff(np.concatenate([[0.0], points]))
    steps = np.maximum(1, np.ceil(intervals / strain_per_step))
    total_steps = float(steps.sum())
    n_out = len(points) + 1  # output 0 as well
    overhead = n_out * per_output / (total_steps * step_s)
    spo = load_scene.output.steps_per_output
    print(json.dumps({
        "benchmark": "micro_overhead",
        "n": int(sim.n),
        "threads": int(numba.get_num_threads()),
        "contacts": int(cs.n),
        "step_s": step_s,
        "contact_set_s": cs_s,
        "record_s": rec_s,
        "record_in_steps": per_output / step_s,
        "default_schedule_outputs": int(n_out),
        "default_schedule_steps": int(total_steps),
        "overhead_default_schedule": overhead,
        "overhead_worst_interval": per_output / (float(steps.min()) * step_s),
        "overhead_steps_per_output": per_output / (spo * step_s),
        "steps_per_output": int(spo),
        "target": 0.20,
        "ok": bool(math.isfinite(overhead) and overhead <= 0.20),
        "setup_s": setup_s,
        "machine": platform.node(),
        "git": git_rev(),
        "date": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()),
    }))


if __name__ == "__main__":
    main()
