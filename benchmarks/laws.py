"""Throughput of the evolution-law rate kernels: increments per second per core.

One "increment" is one evaluation of a law's rate kernel for one material point (what an
explicit integrator pays per stage). Measured for ``loss_gain`` (K = 72 and 360 bins) and
``loss_gain_2nd``, on a single point (a loop of calls) and vectorised over 10^5 points (a numba
loop over points calling the kernel), single-threaded (per core). Compilation / cache loading
is timed separately (first call). The loop over points passes rows of borrowed arrays
(:mod:`granfab.laws.borrow`), as the driver does. Prints ONE JSON line. Rates are per CPU second
of this process (time.process_time), so other processes sharing the core do not count against
them; the wall-clock rates and the load average are reported too.

    NUMBA_NUM_THREADS=1 python benchmarks/laws.py [--points 100000] [--repeat 3]
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import time

import numba
import numpy as np
from _provenance import git_rev  # benchmarks/_provenance.py, beside this script
from numba import njit, prange

from granfab.laws import get_law
from granfab.laws.borrow import borrowed


def make_loops(kernel):
    """(single-point loop, loop over points) calling ``kernel`` (inlined by numba)."""

    @njit
    def single(params, y, deps, dsig, out, n):
        acc = 0.0
        bad = 0
        for i in range(n):
            deps[0] = 1e-4 * (1.0 + 1e-12 * i)  # defeat hoisting
            if kernel(params, y, deps, dsig, False, out) != 0:
                bad += 1
            acc += out[6]
        return bad, acc

    @njit(parallel=True)
    def many(params, Y, deps, dsig, OUT):
        Y = borrowed(Y)  # rows as the driver passes them: views without reference counts
        OUT = borrowed(OUT)
        bad = 0
        for i in prange(Y.shape[0]):
            if kernel(params, Y[i], deps, dsig, False, OUT[i]) != 0:
                bad += 1
        return bad

    return single, many


def measure(name, options, n_points, repeat, n_single):
    law = get_law(name, **options)
    params = law.pack_parameters({"omega_n": 0.85, "rho_g": 3.0, "chi_g": 1.5})
    rng = np.random.Generator(np.random.PCG64(1))
    y0 = law.initial_state(params, {"stress": [1.2e5, 1.0e5, 0.1e5], "Z": 4.0, "a_c": 0.1})
    deps = np.array([1e-4, -5e-5, 1e-5])
    dsig = np.zeros(3)
    out = np.empty_like(y0)
    Y = np.repeat(y0[None, :], n_points, axis=0)
    Y[:, 3:6] *= 1.0 + 0.05 * rng.random((n_points, 3))
    OUT = np.empty_like(Y)
    single, many = make_loops(law.rate_kernel)
    t = time.perf_counter()
    law.rate_kernel(params, y0, deps, dsig, False, out)  # cache load (or compile)
    t_kernel = time.perf_counter() - t
    t = time.perf_counter()
    single(params, y0, deps, dsig, out, 10)
    many(params, Y[:10], deps, dsig, OUT[:10])
    t_loops = time.perf_counter() - t
    best = {"single": 0.0, "many": 0.0, "single_wall": 0.0, "many_wall": 0.0}
    for _ in range(repeat):
        w, c = time.perf_counter(), time.process_time()
        if single(params, y0, deps, dsig, out, n_single)[0] != 0:
            raise RuntimeError(f"{name}: the rate kernel failed")
        w, c = time.perf_counter() - w, time.process_time() - c
        best["single"] = max(best["single"], n_single / c)
        best["single_wall"] = max(best["single_wall"], n_single / w)
        w, c = time.perf_counter(), time.process_time()
        if many(params, Y, deps, dsig, OUT) != 0:
            raise RuntimeError(f"{name}: the rate kernel failed on some points")
        w, c = time.perf_counter() - w, time.process_time() - c
        best["many"] = max(best["many"], n_points / c)
        best["many_wall"] = max(best["many_wall"], n_points / w)
    return best, t_kernel, t_loops


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--points", type=int, default=100_000)
    ap.add_argument("--repeat", type=int, default=3)
    args = ap.parse_args()
    cases = {
        "loss_gain_2nd": ("loss_gain_2nd", {}, 2_000_000),
        "loss_gain_2nd_closed_form": ("loss_gain_2nd", {"integration": "closed_form"}, 2_000_000),
        "loss_gain_k72": ("loss_gain", {"bins": 72}, 400_000),
        "loss_gain_k360": ("loss_gain", {"bins": 360}, 100_000),
    }
    result: dict[str, object] = {
        "benchmark": "laws",
        "unit": "rate evaluations per CPU second of this process, 1 thread (per core); "
                "*_wall_per_s: per wall-clock second (lower when the machine is shared)",
    }
    compile_s = 0.0
    for key, (name, opts, n_single) in cases.items():
        points = args.points if key != "loss_gain_k360" else max(args.points // 5, 1)
        best, tk, tl = measure(name, opts, points, args.repeat, n_single)
        result[f"{key}_per_s"] = round(min(best["single"], best["many"]))
        result[f"{key}_single_per_s"] = round(best["single"])
        result[f"{key}_vectorised_per_s"] = round(best["many"])
        result[f"{key}_wall_per_s"] = round(min(best["single_wall"], best["many_wall"]))
        result[f"{key}_kernel_load_s"] = round(tk, 3)
        compile_s += tk + tl
    result["compile_s"] = round(compile_s, 3)
    result["points"] = args.points
    result["threads"] = numba.get_num_threads()
    result["load_average_1min"] = os.getloadavg()[0]
    result["machine"] = platform.machine()
    result["cpu_count"] = os.cpu_count()
    result["numba"] = numba.__version__
    result["git"] = git_rev()
    result["date"] = time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime())
    print(json.dumps(result))


if __name__ == "__main__":
    main()
