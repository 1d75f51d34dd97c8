"""Driver speed: material-point steps per second per core, one JSON line.

Measures, for the laws ``frozen`` and ``loss_gain_2nd`` (card models/cards/dem_like_2nd.toml
when it loads, else the law's defaults) on a drained biaxial path (mixed control: σ_yy held)
with RK4 and with the adaptive scheme:

* ``single``: one point, 10^4 steps (``single_path_10k_s`` is loss_gain_2nd with RK4; the
  adaptive scheme with dense output, rtol 1e-6 and 1e-4, is reported beside it);
* ``vectorised``: P points (default 10^5) at once, one thread (per-core figure);
* ``kernel``: the bare law kernel, rate evaluations per second, converted to point-steps per
  second with the evaluations the run actually made per step (rate + tangent calls), i.e. the
  ceiling a driver could reach for the same work (``kernel_over_vectorised`` compares the sweep
  with the ceiling for its own work);
* compile (or cache-load) time separately.

Usage: ``python benchmarks/driver.py [--points P] [--steps S] [--quick]``. The machine may be
shared: single-path times are the median (and the minimum) of 15 runs, taken with one numba
thread and one BLAS thread (an idle OpenBLAS pool spins on the other core after any BLAS call
and was seen to slow the measured thread by up to 1.5x on a 2-core VM).
"""

from __future__ import annotations

import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")  # before numpy is imported
os.environ.setdefault("OMP_NUM_THREADS", "1")

import argparse  # noqa: E402
import json  # noqa: E402
import platform  # noqa: E402
import time  # noqa: E402
from functools import partial  # noqa: E402
from pathlib import Path  # noqa: E402

import numba  # noqa: E402
import numpy as np  # noqa: E402

from granfab.driver import drive, paths  # noqa: E402
from granfab.driver.card import bind, load_card  # noqa: E402
from granfab.driver.codegen import kernels_for  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]


def _card(name: str):
    if name == "loss_gain_2nd":
        f = ROOT / "models" / "cards" / "dem_like_2nd.toml"
        try:
            card = load_card(f)
            if card.law.name == name:
                return card
        except Exception:  # noqa: BLE001 - fall back to defaults, say so in the output
            pass
    return bind(name, {}, {"stress": [1.0e5, 1.0e5, 0.0]} if name == "frozen" else
                {"stress": [1.0e5, 1.0e5, 0.0], "Z": 4.0})


def _median_time(fn, repeats: int) -> float:
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return float(np.median(times))


def _bench_law(law_name: str, args, strain: float) -> tuple[dict, dict]:
    card = _card(law_name)
    mod = kernels_for(card.law)
    extra: dict = {f"{law_name}_card": card.source or "law defaults"}
    t0 = time.perf_counter()
    drive(card, paths.drained_biaxial(strain, 2), "rk4")
    drive(card, paths.drained_biaxial(strain, 2), "rk4", points=2)
    extra[f"{law_name}_compile_or_load_s"] = round(time.perf_counter() - t0, 3)
    deps = np.array([1.0, -0.3, 0.0])
    nk = 20_000 if args.quick else 200_000
    mod.kernel_loop(card.params, card.y0, deps, 10)
    tk = _median_time(partial(mod.kernel_loop, card.params, card.y0, deps, nk), 3)
    evals_per_s = nk / tk
    extra[f"{law_name}_kernel_rate_evals_per_s"] = evals_per_s
    P = args.points
    Pm = np.tile(card.params, (P, 1))
    Y = np.tile(card.y0, (P, 1))
    mod.kernel_points(Pm[:2], Y[:2], deps, 10)
    nkp = max(1, 4 * args.vsteps)
    tkp = _median_time(partial(mod.kernel_points, Pm, Y, deps, nkp), 1)
    results = {}
    for key, method, opts in (("rk4", "rk4", {}), ("adaptive", "adaptive", {}),
                              ("adaptive_dense", "adaptive", {"dense_output": True}),
                              ("adaptive_dense_rtol1e-4", "adaptive",
                               {"dense_output": True, "rtol": 1e-4})):
        path = paths.drained_biaxial(strain, args.steps)
        res = drive(card, path, method, **opts)
        ts = _median_time(partial(drive, card, path, method, **opts), 3)
        runs = [drive(card, path, method, **opts).run_seconds for _ in range(15)]
        if opts.get("dense_output"):
            # dense output spans path steps: sweep the whole path, with fewer points
            Pv, vsteps, vpath = max(100, P // 100), args.steps, path
        else:  # the same step size as the single path: its first vsteps steps
            Pv, vsteps = P, args.vsteps
            vpath = paths.drained_biaxial(strain * vsteps / args.steps, vsteps)
        vres = drive(card, vpath, method, points=Pv, **opts)
        evals_per_step = res.counters["n_rhs"] / args.steps
        tan_per_step = res.counters["n_tangent"] / args.steps
        cost = max(evals_per_step + tan_per_step, 1e-300)
        kernel_steps = evals_per_s / cost
        vec_rate = Pv * vsteps / vres.run_seconds
        # the kernel ceiling for the same work as the sweep did (its own evaluations per step)
        v_cost = (float(np.sum(vres.counters["n_rhs"]) + np.sum(vres.counters["n_tangent"]))
                  / (Pv * vsteps))
        kernel_steps_v = evals_per_s / max(v_cost, 1e-300)
        results[f"{law_name}_{key}"] = {
            "single_path_s_with_python": ts,
            "single_run_s": float(np.median(runs)),
            "single_run_min_s": float(np.min(runs)),
            "single_point_steps_per_s": args.steps / float(np.median(runs)),
            "vectorised_point_steps_per_s": vec_rate,
            "vectorised_points": Pv,
            "vectorised_steps": vsteps,
            "kernel_point_steps_per_s": kernel_steps,
            "kernel_points_point_steps_per_s": P * nkp / tkp / cost,
            "rhs_per_step": evals_per_step,
            "tangents_per_step": tan_per_step,
            "substeps_per_step": res.counters["n_substeps"] / args.steps,
            "kernel_over_vectorised": kernel_steps_v / vec_rate,
            "vectorised_evals_per_step": v_cost,
        }
    return results, extra


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--points", type=int, default=100_000)
    ap.add_argument("--steps", type=int, default=10_000)
    ap.add_argument("--vsteps", type=int, default=20, help="steps of the vectorised runs")
    ap.add_argument("--quick", action="store_true")
    args = ap.parse_args()
    if args.quick:
        args.points, args.steps, args.vsteps = 2000, 1000, 10
    numba.set_num_threads(1)
    out: dict = {"benchmark": "driver", "threads": 1, "points": args.points,
                 "steps": args.steps, "machine": platform.machine(),
                 "cpu_count": os.cpu_count(), "numba": numba.__version__,
                 "shared_machine": True}
    strain = 5e-4  # axial strain of the drained path (eta stays below 1/(2 omega_n))
    results = {}
    for law_name in ("frozen", "loss_gain_2nd"):
        res, extra = _bench_law(law_name, args, strain)
        results.update(res)
        out.update(extra)
    out["results"] = results
    lg = results["loss_gain_2nd_rk4"]
    out["single_path_10k_s"] = lg["single_run_s"]
    out["single_path_10k_s_min"] = lg["single_run_min_s"]
    out["single_path_10k_s_with_python_overhead"] = lg["single_path_s_with_python"]
    out["vectorised_point_steps_per_s"] = lg["vectorised_point_steps_per_s"]
    out["kernel_point_steps_per_s"] = lg["kernel_point_steps_per_s"]
    out["vectorised_within_2x_of_kernel"] = bool(lg["kernel_over_vectorised"] <= 2.0)
    out["single_path_10k_under_10ms"] = bool(lg["single_run_s"] < 0.010)
    dense = results["loss_gain_2nd_adaptive_dense"]
    out["single_path_10k_s_adaptive_dense_rtol1e-6"] = dense["single_run_s"]
    out["single_path_10k_s_adaptive_dense_rtol1e-4"] = results[
        "loss_gain_2nd_adaptive_dense_rtol1e-4"]["single_run_s"]
    print(json.dumps(out))


if __name__ == "__main__":
    main()
