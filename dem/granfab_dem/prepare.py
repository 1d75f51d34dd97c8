"""Packings from scratch: random placement, isotropic compression to p0, relaxation.

:func:`random_packing` draws radii and places disks without overlap (random sequential
addition on a grid) in a square periodic cell at the scene's initial solid fraction, then orders
them along bins for memory locality. :func:`compress_and_relax` drives the cell with an
isotropic stress servo to ``p0`` with the preparation friction ``mu_prep`` (0 gives the densest
random packings, a large friction looser ones), under a background drag, until the packing is
quasi-static: ``|sigma_c - p0| < tol p0`` for xx and yy, kinetic/elastic energy below a ratio and
the mean unbalanced force below a fraction of the mean contact force. :func:`relax` does the
same at the loading friction without changing the target. A relaxation that stops converging
(:class:`StagnationWatch`) ends with an error naming the three measures well before
``max_steps``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numba import njit

from granfab_dem.control import isotropic_stress
from granfab_dem.errors import InputError, UnstableError


@dataclass(frozen=True)
class RelaxReport:
    """How a relaxation ended (for logs and run-file attributes)."""

    steps: int
    pressure: float
    kinetic_ratio: float
    unbalanced_force: float
    Z: float


#: a measure has improved when it falls below this fraction of its best value so far
IMPROVEMENT = 0.9
#: the stagnation clock starts once |p - p0| / p0 is below this (the packing carries load)
LOADED = 0.5


class StagnationWatch:
    """Tells a relaxation that no longer converges from one that is slow.

    Fed the three convergence measures (relative pressure error, kinetic/elastic energy,
    unbalanced force ratio) after every chunk, it remembers the step of the last *improvement*
    (a measure below ``IMPROVEMENT`` times its value at its own last improvement, so a slow
    steady decrease counts too). Before the
    pressure error first falls below ``LOADED`` (a loose gas of disks being compressed, where
    none of the measures means much) the clock does not run. :meth:`stalled` is True when no
    measure has improved for ``window`` steps (``window`` 0: never). It only reads the measures,
    so a run that converges is unchanged by it.
    """

    def __init__(self, window: int) -> None:
        self.window = int(window)
        self.best = [math.inf, math.inf, math.inf]  # lowest values seen (for the message)
        self.level = [math.inf, math.inf, math.inf]  # the values of the last improvements
        self.since: int | None = None
        self.longest = 0  # the longest stretch without an improvement so far [steps]

    def update(self, step: int, p_error: float, kinetic: float, unbalanced: float) -> None:
        if self.since is None:
            if not p_error < LOADED:
                return
            self.since = step
        improved = False
        for k, value in enumerate((p_error, kinetic, unbalanced)):
            if value < IMPROVEMENT * self.level[k]:
                improved = True
                self.level[k] = value
            self.best[k] = min(self.best[k], value)
        if improved:
            self.since = step
        self.longest = max(self.longest, step - self.since)

    def stalled(self, step: int) -> bool:
        return self.window > 0 and self.since is not None and step - self.since >= self.window


def draw_radii(particles, rng: np.random.Generator) -> np.ndarray:
    """Radii of the scene's size distribution [m]."""
    n = particles.n
    if particles.distribution == "uniform":
        return rng.uniform(particles.r_min, particles.r_max, size=n)
    small = rng.random(n) < particles.small_fraction
    return np.where(small, particles.r_min, particles.r_max).astype(np.float64)


@njit(cache=True)
def _place(radii, L, rng_u, max_tries):
    """Random sequential addition in an L x L periodic square; -1 rows where placement failed."""
    n = radii.shape[0]
    rmax = radii.max()
    nb = max(1, int(L // (2.0 * rmax)))
    bw = L / nb
    cap = 64
    grid = -np.ones((nb, nb, cap), dtype=np.int64)
    cnt = np.zeros((nb, nb), dtype=np.int64)
    pos = np.full((n, 2), np.nan)
    u = 0
    for k in range(n):
        placed = False
        for _t in range(max_tries):
            x = rng_u[u % rng_u.shape[0], 0] * L
            y = rng_u[u % rng_u.shape[0], 1] * L
            u += 1
            bx = min(int(x / bw), nb - 1)
            by = min(int(y / bw), nb - 1)
            ok = True
            for dx in range(-1, 2):
                for dy in range(-1, 2):
                    cx = (bx + dx) % nb
                    cy = (by + dy) % nb
                    for q in range(cnt[cx, cy]):
                        j = grid[cx, cy, q]
                        ddx = x - pos[j, 0]
                        ddy = y - pos[j, 1]
                        ddx -= L * np.rint(ddx / L)
                        ddy -= L * np.rint(ddy / L)
                        rs = radii[k] + radii[j]
                        if ddx * ddx + ddy * ddy < rs * rs:
                            ok = False
                            break
                    if not ok:
                        break
                if not ok:
                    break
            if ok and cnt[bx, by] < cap:
                pos[k, 0] = x
                pos[k, 1] = y
                grid[bx, by, cnt[bx, by]] = k
                cnt[bx, by] += 1
                placed = True
                break
        if not placed:
            return pos, k
    return pos, n


def random_packing(scene, rng: np.random.Generator):
    """Non-overlapping random disks in a square periodic cell: ``(cell, positions, radii)``.

    Large disks are placed first (easier to fit); the final order follows bins of the cell for
    locality of the pair loop.
    """
    radii = np.sort(draw_radii(scene.particles, rng))[::-1].copy()
    phi = scene.packing.solid_fraction
    L = math.sqrt(np.sum(np.pi * radii**2) / phi)
    if L < 3.0 * (2.0 * radii.max() * (1.0 + scene.engine.skin)):
        raise InputError("too few particles for a periodic cell of at least 3 neighbour bins",
                         key="particles.n", value=scene.particles.n,
                         allowed="more particles or a higher packing.solid_fraction",
                         source=scene.source)
    u = rng.random((200 * radii.shape[0] + 1000, 2))
    pos, placed = _place(radii, L, u, 100_000)
    if placed < radii.shape[0]:
        raise InputError("random placement failed: initial solid fraction too high",
                         key="packing.solid_fraction", value=phi, allowed="<= 0.55",
                         source=scene.source)
    nb = max(1, int(L // (2.0 * radii.max())))
    b = np.minimum((pos / L * nb).astype(np.int64), nb - 1)
    order = np.lexsort((b[:, 0], b[:, 1]))
    return np.eye(2) * L, pos[order].copy(), radii[order].copy()


def prepare_rate(scene, inertial_number: float) -> float:
    """Strain rate [1/s] of an inertial number at p0: ``I sqrt(p0 / density) / d_mean``."""
    p0 = scene.prepare.pressure
    return inertial_number * math.sqrt(p0 / scene.particles.density) / scene.mean_diameter


@dataclass(frozen=True)
class QuasiStatic:
    """When a relaxation counts as quasi-static, and how long it may take: both normal stresses
    within ``tol`` of the target (relative), kinetic/elastic energy below ``kinetic_ratio``,
    unbalanced-force ratio below ``unbalanced``; at most ``max_steps`` steps, and a stop after
    ``stagnation_steps`` without progress (0: never)."""

    tol: float
    kinetic_ratio: float
    unbalanced: float
    max_steps: int
    stagnation_steps: int = 0

    @classmethod
    def of_scene(cls, scene) -> QuasiStatic:
        """The criteria of the scene's ``[prepare]`` table."""
        pr = scene.prepare
        return cls(pr.pressure_tolerance, pr.kinetic_ratio, pr.unbalanced_force, pr.max_steps,
                   pr.stagnation_steps)


def relax(sim, target: float, until: QuasiStatic, *, rate_max: float, chunk: int = 200,
          drag: float = 0.0, progress=None, what: str = "relaxation",
          stop=None) -> RelaxReport:
    """Hold an isotropic stress ``target`` until quasi-static by ``until`` (module docstring).

    Raises UnstableError after ``until.max_steps``, or earlier when the measures stagnate for
    ``until.stagnation_steps`` (:class:`StagnationWatch`);
    :class:`~granfab_dem.interrupts.Interrupted` when ``stop`` (a
    :class:`~granfab_dem.interrupts.StopRequest`) has caught a signal.
    """
    tol, kinetic_ratio, unbalanced = until.tol, until.kinetic_ratio, until.unbalanced
    max_steps, stagnation_steps = until.max_steps, until.stagnation_steps
    sim.set_program(isotropic_stress(target, what), rate_max)
    sim.set_drag(drag)
    start = sim.step_count
    ok_streak = 0
    watch = StagnationWatch(stagnation_steps)
    while True:
        if stop is not None:
            stop.raise_if_requested(f"during the {what}, before the loading started")
        sim.advance(chunk, until=isotropic_stress(target).until)
        sim.update_servo_stiffness()  # denser than the engine's schedule: Z moves fast here
        st = sim.stress()
        en = sim.energies()
        kr = en["energy_kinetic"] / max(en["energy_elastic"], 1e-300)
        uf = sim.unbalanced_force_ratio()
        p_ok = abs(st[0] - target) < tol * target and abs(st[1] - target) < tol * target
        done = p_ok and kr < kinetic_ratio and uf < unbalanced
        ok_streak = ok_streak + 1 if done else 0
        if progress is not None:
            progress(sim.step_count - start, max_steps, f"{what}: p={0.5 * (st[0] + st[1]):.4g}")
        if ok_streak >= 2:
            break
        p_error = abs(0.5 * (st[0] + st[1]) - target) / target
        watch.update(sim.step_count - start, p_error, kr, uf)
        if watch.stalled(sim.step_count - start):
            raise UnstableError(
                f"{what} stagnates: no improvement by 10 % in {watch.window} steps of the p "
                f"error (now {p_error:.2e}, best {watch.best[0]:.2e}, needed {tol:.1e}), "
                f"kinetic/elastic (now {kr:.2e}, best {watch.best[1]:.2e}, needed "
                f"{kinetic_ratio:.1e}) or unbalanced force (now {uf:.2e}, best "
                f"{watch.best[2]:.2e}, needed {unbalanced:.1e}); loosen the criteria, raise "
                "prepare.background_damping, or raise prepare.stagnation_steps",
                step=sim.step_count, method=what)
        if sim.step_count - start >= max_steps:
            raise UnstableError(
                f"{what} did not reach a quasi-static state (p error "
                f"{abs(0.5 * (st[0] + st[1]) - target) / target:.2e}, kinetic/elastic {kr:.2e}, "
                f"unbalanced force {uf:.2e}); raise prepare.max_steps or loosen the criteria",
                step=sim.step_count, method=what)
    sim.set_drag(0.0)
    sim.Hdot[:] = 0.0
    cs = sim.contact_set()
    return RelaxReport(sim.step_count - start, float(0.5 * (st[0] + st[1])), kr, uf,
                       2.0 * cs.n / sim.n)


def compress_and_relax(sim, scene, progress=None, stop=None) -> RelaxReport:
    """Isotropic compression to p0 at the preparation friction, then relaxation (see module).

    Afterwards the strain, boundary work and dissipation counters start from zero, so a
    loading program's end strain is measured from the prepared state.
    """
    pr = scene.prepare
    sim.set_friction(pr.mu)
    drag = pr.background_damping * math.sqrt(sim.kn / float(sim.m.min()))
    report = relax(sim, pr.pressure, QuasiStatic.of_scene(scene),
                   rate_max=prepare_rate(scene, pr.inertial_number), drag=drag,
                   progress=progress, what="preparation", stop=stop)
    sim.reset_loading_counters()  # strain, work and dissipation count from the prepared state
    return report
