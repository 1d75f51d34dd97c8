"""Cost of the strain-driven law ``loss_gain_cs`` against ``loss_gain_2nd`` (issue 16's target:
a ``loss_gain_cs`` drive costs at most 3x a ``loss_gain_2nd`` drive of the same path).

Two ratios, both in CPU seconds of this process (time.process_time, best of ``--repeat``):

* **rate**: one evaluation of each law's rate kernel, strain-driven, on the same state: the
  stress, Z and fabric a ``loss_gain_cs`` drive (``models/cards/disks_family.toml``) reaches
  along a family run at eps_a = ``--at`` (past the threshold: the losses are on), with the
  strain rate of that run's path. ``loss_gain_2nd`` uses ``models/cards/dem_like_2nd.toml``,
  whose closed-form loss moments (no scatter) are the cheap case; ``loss_gain_cs`` with its
  ``s_f`` set to 0 (the same closed forms) is timed beside it.
* **drive**: the compiled drive (RK4, the run's own mixed control: axial strain imposed,
  lateral stress as measured) of each card from the run's initial state, along the path cut
  at eps_a = ``--until`` (``loss_gain_2nd`` with ``dem_like_2nd`` stops at its normal-force
  limit further on). Only the compiled path follower is timed, not the Python set-up; a
  sample is the mean of ``--drives`` drives in a row.

Prints ONE JSON line.

    NUMBA_NUM_THREADS=1 python benchmarks/cs_cost.py [--run dense_mu0.5_k1e4_s1] [--repeat 7]
        [--drives 50] [--at 2e-3] [--until 5e-4]
"""

from __future__ import annotations

import argparse
import json
import os
import time
from pathlib import Path

import numba
import numpy as np
from _provenance import git_rev  # benchmarks/_provenance.py, beside this script
from granfab_models._lossgain_core import I_SF
from laws import make_loops  # benchmarks/laws.py

from granfab.driver import drive
from granfab.driver.bounds import error_floors, state_bounds
from granfab.driver.card import DriveCard, for_run, load_card
from granfab.driver.codegen import family, kernels_for
from granfab.driver.integrators import get_integrator
from granfab.driver.packing import pack_path
from granfab.driver.paths import resolve_path, until_axial_strain
from granfab.driver.records import DriveBuffers

ROOT = Path(__file__).resolve().parents[1]
CS_CARD = ROOT / "models" / "cards" / "disks_family.toml"
SECOND_CARD = ROOT / "models" / "cards" / "dem_like_2nd.toml"
FAMILY = ROOT / "dem" / "reference" / "family"


def cards(run_file: Path) -> tuple[DriveCard, DriveCard]:
    """(the loss_gain_cs card set up for the run, dem_like_2nd from the run's initial state)."""
    cs = for_run(load_card(CS_CARD), run_file)
    second = load_card(SECOND_CARD)
    init = dict(cs.initial)
    keep = {k: init[k] for k in ("stress", "Z", "a_c", "theta_c")}
    y0 = second.law.initial_state(second.params, keep)
    return cs, DriveCard(second.law, second.params, y0)


def rate_cost(card: DriveCard, y: np.ndarray, deps: np.ndarray, n: int, repeat: int) -> float:
    """Best CPU seconds per rate evaluation of ``card``'s law at state ``y``."""
    single, _ = make_loops(card.law.rate_kernel)
    out = np.empty(card.law.n_state)
    dsig = np.zeros(3)
    d = deps.copy()
    if single(card.params, y, d, dsig, out, 10)[0] != 0:
        raise RuntimeError(f"{card.law.name}: the rate kernel failed at the benchmark state")
    best = np.inf
    for _ in range(repeat):
        c = time.process_time()
        single(card.params, y, d, dsig, out, n)
        best = min(best, (time.process_time() - c) / n)
    return best


def drive_cost(card: DriveCard, path, repeat: int, drives: int) -> tuple[float, int]:
    """(best CPU seconds of the compiled RK4 drive of ``card`` along ``path``, rate calls): the
    best of ``repeat`` means over ``drives`` drives in a row."""
    res = drive(card, path, check=False)  # compiles or loads the kernels, checks it follows
    if not res.success:
        raise RuntimeError(f"{card.law.name}: the drive failed: {res.message}")
    integ = get_integrator("rk4")
    law = card.law
    mod = kernels_for(law, family(integ.method_id))
    packed = pack_path(path, law, card.y0, None)
    lo, hi = state_bounds(law)
    floors = error_floors(law, card.y0)
    opt = integ.options_vector()
    best = np.inf
    outs = [DriveBuffers.allocate(1, packed.n_rows, law.n_state).point(0)
            for _ in range(drives)]
    for _ in range(repeat):
        c = time.process_time()
        for out in outs:
            mod.drive_point(int(integ.method_id), card.params, card.y0, packed, opt, floors,
                            lo, hi, out)
        best = min(best, (time.process_time() - c) / drives)
    return best, int(res.counters["n_rhs"])


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--run", default="dense_mu0.5_k1e4_s1", help="a run of the family")
    ap.add_argument("--at", type=float, default=2e-3, help="eps_a of the rate benchmark state")
    ap.add_argument("--until", type=float, default=5e-4, help="eps_a where the drives stop")
    ap.add_argument("--calls", type=int, default=200_000)
    ap.add_argument("--repeat", type=int, default=7)
    ap.add_argument("--drives", type=int, default=50, help="drives per timed sample")
    args = ap.parse_args()
    run_file = FAMILY / f"{args.run}.h5"
    cs, second = cards(run_file)
    path = resolve_path(run_file)
    along = drive(cs, until_axial_strain(path, args.at), check=True)
    y = along.y[-1].copy()
    deps = along.y[-1, 0:3] - along.y[-2, 0:3]
    deps /= np.abs(deps).sum()
    t_cs = rate_cost(cs, y, deps, args.calls, args.repeat)
    t_2nd = rate_cost(second, y[:second.law.n_state].copy(), deps, args.calls, args.repeat)
    no_scatter = DriveCard(cs.law, cs.params.copy(), cs.y0)
    no_scatter.params[I_SF] = 0.0  # the loss/gain block's s_f, the slot the kernel reads
    t_cs0 = rate_cost(no_scatter, y, deps, args.calls, args.repeat)
    cut = until_axial_strain(path, args.until)
    d_cs, n_cs = drive_cost(cs, cut, args.repeat, args.drives)
    d_2nd, n_2nd = drive_cost(second, cut, args.repeat, args.drives)
    result = {
        "benchmark": "cs_cost",
        "unit": "CPU seconds of this process (time.process_time), best of repeat, 1 thread",
        "run": args.run,
        "rate_state_eps_a": args.at,
        "rate_loss_gain_cs_us": round(t_cs * 1e6, 4),
        "rate_loss_gain_2nd_us": round(t_2nd * 1e6, 4),
        "rate_ratio": round(t_cs / t_2nd, 3),
        "rate_loss_gain_cs_no_scatter_us": round(t_cs0 * 1e6, 4),
        "rate_ratio_no_scatter": round(t_cs0 / t_2nd, 3),
        "drive_until_eps_a": args.until,
        "drive_loss_gain_cs_ms": round(d_cs * 1e3, 4),
        "drive_loss_gain_2nd_ms": round(d_2nd * 1e3, 4),
        "drive_ratio": round(d_cs / d_2nd, 3),
        "drive_rate_calls_cs": n_cs,
        "drive_rate_calls_2nd": n_2nd,
        "s_f": float(cs.law.unpack_parameters(cs.params)["s_f"]),
        "threads": numba.get_num_threads(),
        "load_average_1min": os.getloadavg()[0],
        "numba": numba.__version__,
        "git": git_rev(),
        "date": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()),
    }
    print(json.dumps(result))


if __name__ == "__main__":
    main()
