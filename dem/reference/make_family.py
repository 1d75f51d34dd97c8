"""Make the reference family: drained biaxial runs of one disk material over friction, stiffness
and density, the data the strain-driven law is calibrated and validated on.

The material: r ~ U[0.5, 1] mm, 2D density 2650 kg/m^3, k_t = 0.5 k_n, 10 % of critical normal
damping, lateral stress held at p0 = 100 kPa, inertial number 1e-4, N = 2000 disks. The family
spans

* friction during loading mu in {0.1, 0.3, 0.5, 0.8};
* stiffness number kappa = k_n / p0 in {1e3, 1e4, 1e5};
* two densities: ``dense`` (isotropic compression without friction) and ``loose`` (compression
  at the loading friction, so the looseness grows with mu);
* two seeds of each (independent packings), drained biaxial to an axial strain of 1e-2;
* and one ``critical`` run per friction and stiffness (dense, seed 1) to 5e-2, for the critical
  state, at the same inertial number (1e-4: at 1e-3 the critical coordination number is up to
  0.2 lower, so a faster critical run would misplace Z_cs).

A dense packing does not depend on the loading friction, so it is prepared once per (kappa, seed)
with ``granfab dem prepare`` and loaded at each mu (``[packing] prepared = true``); a loose scene
prepares its own. The dense kappa = 1e5 packing is the kappa = 1e4 packing of the same seed,
stiffened tenfold and relaxed again at p0 without friction: compressed from a gas at kappa = 1e5,
a frictionless packing creeps at the jamming point (overlaps of 1e-5 d) and did not reach
kinetic/elastic < 1e-5 in 3,000,000 steps (it stayed near 3e-2), while the stiffened packing
relaxes in a few thousand steps. Each finished run is repacked with gzip (no restart
checkpoint) into ``dem/reference/family/<name>.h5``; the scene text, seed and library
versions are root attributes of each file. Exact procedure, from the repository root::

    NUMBA_NUM_THREADS=1 nice python dem/reference/make_family.py --jobs 2
    python dem/reference/make_family.py --only dense_mu0.5_k1e4_s1     # one run again
    python dem/reference/make_family.py --list                         # the names

Runs already present in ``dem/reference/family/`` are kept (delete one to remake it). The same
engine, scene and seed give the same file, bit for bit.
"""

from __future__ import annotations

import argparse
import math
import os
import subprocess
import sys
import threading
import time
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
from pathlib import Path

HERE = Path(__file__).resolve().parent
OUT = HERE / "family"
sys.path.insert(0, str(HERE))
from make_reference import repack  # noqa: E402  (a sibling script)

MUS = (0.1, 0.3, 0.5, 0.8)
KAPPAS = (1.0e4, 1.0e3, 1.0e5)  # the order runs are made in: the cheap, central stiffness first
SEEDS = (1, 2)
N = 2000
CRITICAL_STRAIN = 5.0e-2
INERTIAL_NUMBER = 1.0e-4  # drained and critical runs alike
STIFFENED_KAPPA, STIFFENED_FROM = 1.0e5, 1.0e4  # dense packing made by stiffening a softer one


def kappa_tag(kappa: float) -> str:
    return f"k1e{round(math.log10(kappa))}"


@dataclass(frozen=True)
class Job:
    """One run of the family: its name and the scene that makes it."""

    name: str
    density: str  # "dense" | "loose" | "critical"
    mu: float
    kappa: float
    seed: int
    axial_strain: float

    @property
    def packing(self) -> str | None:
        """Name of the shared dense packing this run loads, or None (it prepares its own)."""
        if self.density == "loose":
            return None
        return f"packing_dense_{kappa_tag(self.kappa)}_s{self.seed}"


def scene_text(name: str, seed: int, mu: float, kappa: float, prep_mu: float,
               axial_strain: float, packing: str | None = None,
               inertial_number: float = INERTIAL_NUMBER, prepared: bool = True) -> str:
    """The scene TOML of one family member (``packing``: a packing file to load; ``prepared``:
    it is loaded as it is, else it is prepared again at this scene's stiffness)."""
    step = 2.5e-4 if axial_strain <= 1.0e-2 else 1.0e-3  # a critical run needs fewer rows
    lines = [
        f"# Reference family member (dem/reference/make_family.py): {name}",
        f'name = "{name}"',
        f"seed = {seed}",
        "",
        "[particles]",
        f"n = {N}",
        'distribution = "uniform"',
        "r_min = 0.5e-3",
        "r_max = 1.0e-3",
        "density = 2650.0",
        "",
        "[contact]",
        f"kappa = {kappa:.1e}",
        "kt_ratio = 0.5",
        f"mu = {mu}",
        'damping = "critical_fraction"',
        "damping_value = 0.1",
        "",
    ]
    if packing is not None:
        lines += ["[packing]", f'file = "{packing}"', f"prepared = {str(prepared).lower()}", ""]
    lines += [
        "[prepare]",
        "pressure = 1.0e5",
        f"mu = {prep_mu}",
        "",
        "[loading]",
        'type = "drained_biaxial"',
        f"axial_strain = {axial_strain:.1e}",
        f"inertial_number = {inertial_number:.1e}",
        "",
        "[output]",
        "first = 1.0e-6",
        "per_decade = 10",
        "linear_above = 1.0e-3",
        f"linear_step = {step:.2e}",
        "snapshots = [0]",
        "",
    ]
    return "\n".join(lines)


def jobs() -> list[Job]:
    """Every run of the family, in the order they are made."""
    out = []
    for kappa in KAPPAS:
        for seed in SEEDS:
            for density in ("dense", "loose"):
                for mu in MUS:
                    out.append(Job(f"{density}_mu{mu}_{kappa_tag(kappa)}_s{seed}", density, mu,
                                   kappa, seed, 1.0e-2))
        out += [Job(f"critical_mu{mu}_{kappa_tag(kappa)}_s1", "critical", mu, kappa, 1,
                    CRITICAL_STRAIN) for mu in MUS]
    return out


def _granfab(*args: str, log: Path) -> None:
    cmd = [sys.executable, "-m", "granfab.cli.main", *args]
    with open(log, "a") as fh:
        fh.write("$ " + " ".join(cmd) + "\n")
        fh.flush()
        subprocess.run(cmd, check=True, stdout=fh, stderr=subprocess.STDOUT)


def prepare_packing(job: Job, work: Path, locks: dict[str, threading.Lock]) -> Path:
    """The shared dense packing of ``job`` (made once; frictionless preparation). ``locks``
    holds one lock per packing name, so two workers never prepare the same packing."""
    out = work / f"{job.packing}.h5"
    source = None
    if job.kappa == STIFFENED_KAPPA:  # made from the softer packing (module docstring)
        softer = Job(job.name, job.density, job.mu, STIFFENED_FROM, job.seed, job.axial_strain)
        source = prepare_packing(softer, work, locks).name
    with locks.setdefault(job.packing, threading.Lock()):
        if not out.exists():
            scene = work / f"{job.packing}.toml"
            scene.write_text(scene_text(job.packing, job.seed, 0.0, job.kappa, 0.0, 1.0e-2,
                                        source, prepared=False))
            _granfab("dem", "prepare", str(scene), "-o", str(out),
                     log=work / f"{job.packing}.log")
    return out


def make(job: Job, work: Path, locks: dict[str, threading.Lock]) -> str:
    """Run one family member into ``dem/reference/family/<name>.h5``; returns a report line."""
    final = OUT / f"{job.name}.h5"
    if final.exists():
        return f"{job.name}: kept"
    t0 = time.time()
    packing = None
    if job.packing is not None:
        packing = prepare_packing(job, work, locks).name
    prep_mu = job.mu if job.density == "loose" else 0.0
    scene = work / f"{job.name}.toml"
    scene.write_text(scene_text(job.name, job.seed, job.mu, job.kappa, prep_mu,
                                job.axial_strain, packing))
    raw = work / f"{job.name}.raw.h5"
    _granfab("dem", "run", str(scene), "-o", str(raw), "--no-progress",
             log=work / f"{job.name}.log")
    OUT.mkdir(parents=True, exist_ok=True)
    repack(raw, final)
    raw.unlink()
    return f"{job.name}: {time.time() - t0:.0f} s, {final.stat().st_size / 1e6:.2f} MB"


def main() -> None:
    ap = argparse.ArgumentParser(description="make the reference family of DEM runs")
    ap.add_argument("--jobs", type=int, default=1, help="runs at once (default 1)")
    ap.add_argument("--only", action="append", help="make only this run (repeatable)")
    ap.add_argument("--work", default=os.environ.get("TMPDIR", "/tmp") + "/granfab_family",
                    help="folder for packings, scenes, raw runs and logs")
    ap.add_argument("--list", action="store_true", help="print the names and stop")
    args = ap.parse_args()
    todo = [j for j in jobs() if args.only is None or j.name in args.only]
    if args.list:
        print("\n".join(j.name for j in todo))
        return
    work = Path(args.work)
    work.mkdir(parents=True, exist_ok=True)
    locks: dict[str, threading.Lock] = {}
    with ThreadPoolExecutor(max_workers=max(1, args.jobs)) as pool:
        for line in pool.map(lambda j: make(j, work, locks), todo):
            print(line, flush=True)


if __name__ == "__main__":
    main()
