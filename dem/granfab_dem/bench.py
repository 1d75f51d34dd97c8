"""Throughput benchmark of the engine on the standard bench scene (one JSON-able dict).

Standard scene: disks with r uniform in [0.5, 1], 2D density 1, k_n = 1e5, k_t = 0.5 k_n,
mu = 0.5, mass-scaled normal damping gamma_n = 200 [1/s], p0 = 10 (kappa = 1e4), a dense packing
prepared frictionless then relaxed at mu = 0.5, dt = 0.2 sqrt(m_min / k_n), skin 0.2 r_max,
fixed periodic cell; ``steps`` steps are timed after the set-up (wall clock, and the process
CPU time: on a shared machine the CPU-time rate is the steadier figure). Larger systems are built by
tiling a prepared periodic packing (same local structure, so the cost per particle-step can be
compared across sizes). The compile (or cache load) time of the kernels, the set-up time and the
timed loop are reported separately. The thread count is numba's (``NUMBA_NUM_THREADS``).
"""

from __future__ import annotations

import math
import time

import numpy as np

BENCH_SCENE = """
name = "bench"
seed = {seed}
[particles]
n = {n}
r_min = 0.5
r_max = 1.0
density = 1.0
[contact]
kn = 1e5
kt_ratio = 0.5
mu = 0.5
damping = "mass_rate"
damping_value = 200.0
[prepare]
pressure = 10.0
mu = 0.0
pressure_tolerance = 1e-2
kinetic_ratio = 1e-4
unbalanced_force = 1e-2
[engine]
dt_safety = 0.2
skin = 0.2
[loading]
type = "none"
"""


def bench_scene(n: int, seed: int = 1):
    from granfab_dem.scene import parse_scene

    return parse_scene(BENCH_SCENE.format(n=n, seed=seed), source="<bench scene>")


def prepared_bench_packing(n: int, seed: int = 1):
    """A prepared (frictionless, then relaxed at mu = 0.5) bench packing of ``n`` disks."""
    from dataclasses import replace

    from granfab_dem.prepare import QuasiStatic, compress_and_relax, random_packing, relax
    from granfab_dem.simulation import Simulation

    scene = bench_scene(n, seed)
    rng = np.random.Generator(np.random.PCG64(seed))
    H, x, r = random_packing(scene, rng)
    sim = Simulation(scene, H, x, r, mu=0.0, rng=rng)
    compress_and_relax(sim, scene)
    sim.set_friction(scene.contact.mu)
    pr = scene.prepare
    relax(sim, pr.pressure, replace(QuasiStatic.of_scene(scene), stagnation_steps=0),
          rate_max=1e-3, what="relaxation at mu")
    return scene, sim.packing()


def cached_packing(n: int, cache_dir=None, seed: int = 1):
    """The prepared bench packing of ``n`` disks, from ``cache_dir`` if there (else made and
    stored); returns ``(packing, seconds spent preparing)``. Default cache:
    ``$TMPDIR/granfab_bench``."""
    import tempfile
    from pathlib import Path

    from granfab_dem.packings import read_packing, write_packing

    cache = Path(cache_dir) if cache_dir else Path(tempfile.gettempdir()) / "granfab_bench"
    path = cache / f"bench_{n}_seed{seed}.h5"
    if path.exists():
        return read_packing(path), 0.0
    t0 = time.perf_counter()
    _, pk = prepared_bench_packing(n, seed)
    prep = time.perf_counter() - t0
    cache.mkdir(parents=True, exist_ok=True)
    write_packing(path, pk)
    return pk, prep


def tile(packing, k: int):
    """A k x k tiling of a periodic packing (history of the copies kept off: fresh springs)."""
    from granfab_dem.packings import Packing

    H = packing.cell
    shifts = [(a, b) for b in range(k) for a in range(k)]
    pos = np.concatenate([packing.positions + a * H[:, 0] + b * H[:, 1] for a, b in shifts])
    rad = np.concatenate([packing.radii] * (k * k))
    vel = np.concatenate([packing.velocities] * (k * k))
    spn = np.concatenate([packing.spins] * (k * k))
    return Packing(cell=H * k, positions=pos, radii=rad, velocities=vel, spins=spn)


def _warm_up() -> float:
    """Compile (or load from cache) every kernel on a tiny system; seconds taken."""
    from granfab_dem.simulation import Simulation

    t0 = time.perf_counter()
    scene = bench_scene(64)
    rng = np.random.Generator(np.random.PCG64(0))
    L = 24.0
    g = (np.arange(8) + 0.5) * 3.0
    x = np.stack(np.meshgrid(g, g), axis=-1).reshape(-1, 2) + 0.1 * rng.random((64, 2))
    sim = Simulation(scene, np.eye(2) * L, x, np.full(64, 0.5), mu=0.5, rng=rng)
    sim.advance(10)
    return time.perf_counter() - t0


def run_benchmark(n: int = 4000, steps: int = 10000, seed: int = 1, packing=None) -> dict:
    """Time ``steps`` steps of the bench scene with about ``n`` disks (module docstring).

    Without ``packing``, the prepared packing comes from :func:`cached_packing` (sizes above
    4000 tile the 4000-disk one); ``setup_s`` then includes its preparation (``prepare_s``)
    the first time.
    """
    import numba

    from granfab_dem.simulation import Simulation

    compile_s = _warm_up()
    t0 = time.perf_counter()
    prepare_s = 0.0
    if packing is None:
        base = min(n, 4000)
        packing, prepare_s = cached_packing(base, seed=seed)
        k = 1
        while base * k * k < n:
            k *= 2
        if k > 1:
            packing = tile(packing, k)
    scene = bench_scene(packing.n, seed)
    sim = Simulation.from_packing(scene, packing, mu=scene.contact.mu)
    setup_s = time.perf_counter() - t0
    rebuilds0 = sim.n_rebuilds
    t1 = time.perf_counter()
    c1 = time.process_time()
    sim.advance(steps)
    run_s = time.perf_counter() - t1
    cpu_s = time.process_time() - c1
    threads = numba.get_num_threads()
    cs = sim.contact_set()
    rate = sim.n * steps / run_s
    return {
        "n": int(sim.n),
        "steps": int(steps),
        "threads": int(threads),
        "particle_steps_per_s": rate,
        "particle_steps_per_s_per_core": rate / threads,
        "particle_steps_per_cpu_s": sim.n * steps / cpu_s,
        "contacts_per_particle": 2.0 * cs.n / sim.n,
        "pairs_per_particle": sim.table.n_rows / sim.n,
        "bytes_per_particle": sim.memory_bytes() / sim.n,
        "rebuilds": int(sim.n_rebuilds - rebuilds0),
        "run_s": run_s,
        "cpu_s": cpu_s,
        "setup_s": setup_s,
        "compile_s": compile_s,
        "prepare_s": prepare_s,
        "dt": sim.dt,
        "pressure": float(0.5 * (sim.stress()[0] + sim.stress()[1])),
        "finite": bool(math.isfinite(float(np.sum(sim.v)))),
    }
