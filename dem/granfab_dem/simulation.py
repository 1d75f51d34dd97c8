"""The engine object: particles, cell, contact table and the stepping loop around them.

:class:`Simulation` is an ordinary object (no module state): build it from a scene and a
packing, then :meth:`Simulation.advance` runs steps under the current :class:`ControlProgram`,
handling neighbour rebuilds (history carried by key) and numerical failures
(:class:`UnstableError` naming the step and the likely cause). At any instant
:meth:`contact_set` gives the :class:`~granfab_dem.contactset.ContactSet` the microstatistics
read; :meth:`mark_output` restarts the per-contact slip counters. :meth:`state_dict` /
:meth:`from_checkpoint` are the exact-restart hook. Whole runs (output schedule, run file) are in
:mod:`granfab_dem.runner`; preparation in :mod:`granfab_dem.prepare`.

Units: SI per unit thickness (forces N/m, energies J/m, stresses Pa); compression positive.
"""

from __future__ import annotations

import json
import math

import numba
import numpy as np

from granfab_dem import cell as cellmod
from granfab_dem.checkpoint import prefixed, record_arrays, record_from, unprefixed
from granfab_dem.contact import DampingMode
from granfab_dem.contactlaw import contact_law
from granfab_dem.contactset import ContactSet, empty_contact_set
from granfab_dem.control import ControlProgram, Mode, Until, affine_stiffness, check_reachable
from granfab_dem.errors import InputError, UnstableError
from granfab_dem.lawstep import step_module
from granfab_dem.neighbours import PairBuffers, build_pairs
from granfab_dem.step import (
    ACC_BROKEN,
    ACC_DAMP,
    ACC_DRAG,
    ACC_FRIC,
    ACC_MADE,
    ACC_MAX_OVERLAP,
    ACC_OUT_PATH,
    ACC_RATE,
    ACC_STRAIN,
    ACC_STRESS,
    ACC_TIME,
    ACC_WORK,
    KINEMATICS_PECULIAR,
    KINEMATICS_TOTAL,
    N_ACC,
    N_CHUNKS,
    N_PART,
    Phase,
    StepStatus,
    packed_rows,
)
from granfab_dem.steprecords import Cell, Counters, Particles, Servo, StepOptions
from granfab_dem.table import (
    DERIVED_FIELDS,
    ContactTable,
    forces_by_j,
    history_arrays,
    new_table,
    restore_history,
    transfer_history,
    unwrapped_image,
)

PARTICLES_PER_THREAD = 1500
#: the arrays of a simulation's state (what a checkpoint holds besides the contact table)
STATE_ARRAYS = ("s", "w", "v", "om", "r", "frc", "tq", "s_ref", "H", "Hdot", "H_ref_inv", "acc",
                "istate", "ctrl_mode", "ctrl_value", "ctrl_K", "ctrl_rate_max", "ctrl_integral")
#: where the contact table's arrays sit in a checkpoint
TABLE_PREFIX = "table_"


def threads_for(n: int) -> int:
    """Threads for n particles: numba's count (NUMBA_NUM_THREADS), at most one per 1500 disks.

    Small systems run faster serially: each step has two parallel regions whose start-up and
    barrier cost more than the work below about a thousand disks a thread. The results do not
    depend on the thread count (fixed chunks, see :mod:`granfab_dem.step`).
    """
    return max(1, min(numba.config.NUMBA_NUM_THREADS, n // PARTICLES_PER_THREAD))


class Simulation:
    """A periodic 2D disk DEM (see the module docstring).

    Args:
        scene: a validated :class:`granfab_dem.scene.Scene`.
        cell: (2, 2) cell matrix, columns are the cell vectors [m].
        positions: (N, 2) [m]; radii: (N,) [m]; velocities (N, 2) [m/s] and spins (N,) [rad/s]
            are the fluctuating motion (default 0).
        mu: friction coefficient to start with (default the scene's loading value).
        rng: the run's generator (kept for checkpoints).
    """

    def __init__(self, scene, cell, positions, radii, velocities=None, spins=None, *,
                 mu: float | None = None, rng: np.random.Generator | None = None) -> None:
        self.scene = scene
        self.rng = rng if rng is not None else np.random.Generator(np.random.PCG64(scene.seed))
        H = np.array(cell, dtype=np.float64).reshape(2, 2)
        if not cellmod.area(H) > 0:
            raise InputError("cell must have a positive area", key="cell", value=H.tolist(),
                             allowed="det > 0")
        self.H = H
        self.Hdot = np.zeros((2, 2))
        r = np.ascontiguousarray(radii, dtype=np.float64)
        n = r.shape[0]
        self.r = r
        self.s = np.ascontiguousarray(np.asarray(positions, dtype=np.float64) @ np.linalg.inv(H).T)
        self.w = np.zeros((n, 2), dtype=np.int64)
        cellmod.wrap(self.s, self.w)
        self.v = np.zeros((n, 2)) if velocities is None else np.array(velocities, dtype=float)
        self.om = np.zeros(n) if spins is None else np.array(spins, dtype=float)
        self._derive_fields()
        self.frc = np.zeros((n, 2))
        self.tq = np.zeros(n)
        c = scene.contact
        self.mu = c.mu if mu is None else float(mu)
        e = scene.engine
        self.dt = e.dt if e.dt is not None else e.dt_safety * math.sqrt(self.m.min() / self.kn)
        self.drag = 0.0
        self.damping_value = c.damping_value
        self.acc = np.zeros(N_ACC)
        self.istate = np.zeros(2, dtype=np.int64)
        self.ctrl_mode = np.zeros(3, dtype=np.int64)
        self.ctrl_value = np.zeros(3)
        self.ctrl_K = np.full(3, 1.0)
        self.ctrl_rate_max = np.zeros(3)
        self.ctrl_integral = np.zeros(3)
        self.n_rebuilds = 0
        self.program = ControlProgram((Mode.STRAIN_RATE,) * 3, (0.0, 0.0, 0.0), Until())
        self.table: ContactTable | None = None
        self.s_ref = self.s.copy()
        self.H_ref_inv = np.linalg.inv(self.H)
        self.rebuild()
        self.compute_forces()

    def _derive_fields(self) -> None:
        """The fields that follow from the scene and the radii alone, the same for a fresh
        start and a restart (a checkpoint holds only the state, :data:`STATE_ARRAYS`): masses,
        inverse inertias, stiffnesses, damping mode, skin and cutoff, thread count, servo
        gains and schedule, and the work buffers of the step and of the neighbour list."""
        scene, r = self.scene, self.r
        n = r.shape[0]
        self.n = n
        self.m = scene.particles.density * np.pi * r**2
        self.inv_m = 1.0 / self.m
        self.inv_I = 2.0 / (self.m * r**2)
        c, e = scene.contact, scene.engine
        self.law = contact_law(c.law)
        self._step = step_module(self.law)
        self.kn, self.kt = self.law.reference_stiffness(scene, r)
        self.damping_mode = (DampingMode.CRITICAL_FRACTION if c.damping == "critical_fraction"
                             else DampingMode.MASS_RATE)
        self.skin = e.skin * float(r.max())
        self.cutoff = 2.0 * float(r.max()) + self.skin
        self.threads = threads_for(n)
        self.ctrl_gain = np.array([e.servo_gain, e.servo_integral])
        self.servo_every = int(e.servo_stiffness_every)
        self.part = np.zeros((N_CHUNKS, N_PART))
        self._pp = np.zeros((n, 8))
        self._buffers = PairBuffers(max(64, 4 * n))  # grows on overflow (neighbours.py)

    # -- construction --------------------------------------------------------------------------
    @classmethod
    def from_packing(cls, scene, packing, *, mu=None, rng=None) -> Simulation:
        """From a :class:`granfab_dem.packings.Packing` (tangential history restored by key)."""
        sim = cls(scene, packing.cell, packing.positions, packing.radii, packing.velocities,
                  packing.spins, mu=mu, rng=rng)
        if packing.contact_keys is not None and packing.contact_xi is not None:
            xi = np.asarray(packing.contact_xi, dtype=float).reshape(len(packing.contact_keys), -1)
            restore_history(sim.table, packing.contact_keys, xi[:, :len(sim.law.history)])
            sim.compute_forces()
        return sim

    # -- parameters ----------------------------------------------------------------------------
    @property
    def params(self) -> tuple:
        """The contact law's run-wide parameters, as the tuple its kernel receives."""
        return self.law.params(self)

    @property
    def kinematics(self) -> int:
        """The relative velocity the contact law sees (``contact.relative_velocity``)."""
        peculiar = self.scene.contact.relative_velocity == "peculiar"
        return KINEMATICS_PECULIAR if peculiar else KINEMATICS_TOTAL

    def set_friction(self, mu: float) -> None:
        """Change the friction coefficient; sliding flags of the old limit are cleared (they
        are re-evaluated at the next step, e.g. every contact of a frictionless packing with
        tangential motion was 'sliding' at mu = 0)."""
        if float(mu) != self.mu and self.table is not None:
            self.table.sliding[:] = 0
        self.mu = float(mu)

    def set_damping(self, value: float) -> None:
        """Change the normal damping value (zeta or gamma_n, the scene's mode) of every pair."""
        self.damping_value = float(value)
        t = self.table
        t.pair[:] = self.law.mix(self, t.pi, t.pj)

    def set_drag(self, rate: float) -> None:
        """Background drag on the fluctuating velocities [1/s] (preparation only)."""
        self.drag = float(rate)

    def set_program(self, program: ControlProgram, rate_max: float) -> None:
        """Switch the loading program; ``rate_max`` caps the servo's strain rates [1/s].

        Relative stress targets are made absolute from the current stress.
        """
        program = program.resolved(self.stress())
        check_reachable([program], "loading program")
        self.program = program
        mode, value = program.arrays()
        self.ctrl_mode[:] = mode
        self.ctrl_value[:] = value
        self.ctrl_rate_max[:] = rate_max
        self.ctrl_integral[:] = 0.0
        self.update_servo_stiffness()
        D = np.array([value[c] if mode[c] == Mode.STRAIN_RATE else 0.0 for c in range(3)])
        self.Hdot[:] = cellmod.rate_matrix_from_voigt(D) @ self.H

    def update_servo_stiffness(self) -> None:
        """Re-estimate the affine stiffness the servo divides by (floor 0.05 kn)."""
        cs = self.contact_set()
        kn, kt = self.law.contact_stiffness(self, np.flatnonzero(self.table.fn_el > 0))
        K = affine_stiffness(cs.normal, cs.branch, kn, kt, cellmod.area(self.H))
        self.ctrl_K[:] = np.maximum(K, 0.05 * self.kn)

    # -- neighbour list ------------------------------------------------------------------------
    def rebuild(self) -> None:
        """Wrap positions, rebuild the Verlet list and carry the history over by key."""
        cellmod.wrap(self.s, self.w)
        pi, pj, kx, ky, key = build_pairs(self.s, self.r, self.H, self.skin, self.w,
                                          self._buffers)
        pair = self.law.mix(self, pi, pj)
        table = new_table(pi, pj, kx, ky, key, pair, len(self.law.history), self.n)
        if self.table is not None:
            lost = transfer_history(self.table, table)
            if lost:
                raise UnstableError(f"{lost} contacts left the Verlet list between two force "
                                    "evaluations (skin too small for the motion)",
                                    step=int(self.istate[0]), method="neighbour rebuild")
        self.table = table
        self.s_ref = self.s.copy()
        self.H_ref_inv = np.linalg.inv(self.H)
        self.n_rebuilds += 1

    # -- stepping ------------------------------------------------------------------------------
    def _call(self, max_steps, out_comp=-1, out_next=math.inf, until: Until | None = None):
        t = self.table
        u = until or Until()
        stop_comp = u.component
        numba.set_num_threads(self.threads)
        self._pp = packed_rows(self.n, self._pp)  # aligned once, then kept
        return self._step.advance(
            Particles(self.s, self.v, self.om, self.frc, self.tq, self.r, self.inv_m, self.inv_I,
                      self.s_ref, self._pp),
            Cell(self.H, self.Hdot, self.H_ref_inv), t, self.params,
            Servo(self.ctrl_mode, self.ctrl_value, self.ctrl_gain, self.ctrl_K,
                  self.ctrl_rate_max, self.ctrl_integral),
            Counters(self.acc, self.istate, self.part),
            StepOptions(self.dt, int(max_steps), self.skin, self.cutoff, self.drag,
                        self.scene.engine.overlap_limit, self.kinematics, int(out_comp),
                        float(out_next), int(stop_comp), float(u.strain), float(u.direction)),
        )

    def compute_forces(self) -> None:
        """Evaluate contact forces at the current positions without advancing time."""
        self.istate[1] = Phase.FORCES_ONLY
        status = self._call(1)
        self._check(status)

    def advance(self, n_steps: int, out_comp: int = -1, out_next: float = math.inf,
                until: Until | None = None) -> StepStatus:
        """Run up to ``n_steps`` steps; stop early at an output crossing or ``until``.

        Returns STEPS_DONE, OUTPUT or STOP; rebuilds happen inside, and so do the re-estimates
        of the servo's stiffness, at every multiple of ``engine.servo_stiffness_every`` steps:
        a schedule of the step count alone, so where the caller stops for outputs does not
        change the trajectory. Raises UnstableError.
        """
        target = int(self.istate[0]) + int(n_steps)
        u = until or self.program.until
        every = self.servo_every
        while True:
            step = int(self.istate[0])
            left = target - step
            if left <= 0:
                return StepStatus.STEPS_DONE
            to_update = every - step % every
            status = StepStatus(self._call(min(left, to_update), out_comp, out_next, u))
            self._check(status)
            now = int(self.istate[0])
            if now % every == 0 and now > step:
                self.update_servo_stiffness()
            if status == StepStatus.REBUILD:
                self.rebuild()
                continue
            if status == StepStatus.STEPS_DONE and now < target:
                continue  # stopped at the stiffness update, not at the caller's end
            return status

    def _check(self, status) -> None:
        step = int(self.istate[0])
        if status == StepStatus.UNSTABLE_OVERLAP:
            raise UnstableError(
                "overlap beyond the allowed fraction of a radius (engine.overlap_limit): the "
                "time step is too large for the stiffness (engine.dt_safety) or the loading is "
                "too fast", step=step, method="DEM velocity Verlet",
                quantity="max overlap / radius", value=float(self.acc[ACC_MAX_OVERLAP]))
        if status == StepStatus.UNSTABLE_NAN:
            raise UnstableError("non-finite contact force or stress (the run blew up: time "
                                "step too large or a servo instability)", step=step,
                                method="DEM velocity Verlet", quantity="contact force",
                                value=float("nan"))

    # -- observables ---------------------------------------------------------------------------
    @property
    def step_count(self) -> int:
        return int(self.istate[0])

    @property
    def time(self) -> float:
        return float(self.acc[ACC_TIME])

    @property
    def area(self) -> float:
        return cellmod.area(self.H)

    def positions(self, unwrapped: bool = False) -> np.ndarray:
        s = self.s + self.w if unwrapped else self.s - np.floor(self.s)
        return cellmod.physical(self.H, s)

    def stress(self) -> np.ndarray:
        """Contact stress at the last force evaluation, Voigt (3,) [Pa], compression positive."""
        return self.acc[ACC_STRESS:ACC_STRESS + 3].copy()

    def strain(self) -> np.ndarray:
        """Strain since the start of loading, integral of D dt, Voigt (3,)."""
        return self.acc[ACC_STRAIN:ACC_STRAIN + 3].copy()

    def strain_rate(self) -> np.ndarray:
        return self.acc[ACC_RATE:ACC_RATE + 3].copy()

    def reset_loading_counters(self) -> None:
        """Zero strain, output path, boundary work and dissipation at the start of loading."""
        self.acc[ACC_STRAIN:ACC_STRAIN + 3] = 0.0
        self.acc[ACC_OUT_PATH] = 0.0
        self.acc[ACC_WORK] = 0.0
        self.acc[ACC_DRAG] = 0.0
        self.acc[ACC_DAMP] = 0.0
        self.acc[ACC_FRIC] = 0.0
        self.acc[ACC_MADE] = 0.0
        self.acc[ACC_BROKEN] = 0.0

    def energies(self) -> dict[str, float]:
        """Elastic, kinetic (translational + rotational), boundary work and dissipation [J/m]."""
        elastic = self.law.elastic_energy(self)
        kinetic = float(0.5 * np.sum(self.m * np.einsum("ij,ij->i", self.v, self.v))
                        + 0.25 * np.sum(self.m * self.r**2 * self.om**2))
        damp = float(self.acc[ACC_DAMP] + self.acc[ACC_DRAG])
        fric = float(self.acc[ACC_FRIC])
        return {"energy_elastic": elastic, "energy_kinetic": kinetic,
                "work_boundary": float(self.acc[ACC_WORK]), "dissipated_friction": fric,
                "dissipated_damping": damp}

    def unbalanced_force_ratio(self) -> float:
        """Mean |net force| on particles with contacts over the mean contact normal force."""
        t = self.table
        on = t.fn_el > 0
        if not np.any(on):
            return math.inf
        deg = np.bincount(t.pi[on], minlength=self.n) + np.bincount(t.pj[on], minlength=self.n)
        act = deg > 0
        if not np.any(act):
            return math.inf
        net = np.hypot(self.frc[act, 0], self.frc[act, 1])
        return float(np.mean(net) / np.mean(t.fn_el[on]))

    def inertial_number(self) -> float:
        """I = max principal |strain rate| * d_mean * sqrt(density / p) (p from the stress)."""
        D = self.strain_rate()
        c = 0.5 * (D[0] + D[1])
        rad = math.hypot(0.5 * (D[0] - D[1]), D[2])
        rate = max(abs(c + rad), abs(c - rad))
        p = 0.5 * (self.acc[ACC_STRESS] + self.acc[ACC_STRESS + 1])
        if p <= 0:
            return 0.0
        return rate * self.scene.mean_diameter * math.sqrt(self.scene.particles.density / p)

    def contact_set(self) -> ContactSet:
        """The contacts (rows with overlap > 0) now, sorted by key (ContactSet conventions)."""
        t = self.table
        if t is None:
            return empty_contact_set()
        on = np.flatnonzero(t.fn_el > 0)
        i = t.pi[on].astype(np.int64)
        j = t.pj[on].astype(np.int64)
        # np.take: the rows of s, several times faster than fancy indexing of an (N, 2) array
        ds = np.take(self.s, j, axis=0) - np.take(self.s, i, axis=0) + np.stack(
            [t.kx[on], t.ky[on]], axis=1)
        branch = ds @ self.H.T
        d = np.hypot(branch[:, 0], branch[:, 1])
        normal = branch / d[:, None]
        image = unwrapped_image(t, on)
        return ContactSet(  # indexing by ``on`` copies: nothing is shared with the table
            key=t.key[on], i=i, j=j, image=image, branch=branch, normal=normal,
            overlap=self.r[i] + self.r[j] - d, fn=t.fn[on], fn_elastic=t.fn_el[on],
            ft=t.ft[on], sliding=t.sliding[on].astype(bool), slip=t.slip[on],
        )

    def mark_output(self) -> None:
        """Restart the per-contact slip counters (ContactSet.slip is 'since the last output')
        and the gross make/break counters."""
        self.table.slip[:] = 0.0
        self.acc[ACC_MADE] = 0.0
        self.acc[ACC_BROKEN] = 0.0

    def event_counts(self) -> tuple[int, int]:
        """Contacts made and broken at the steps since the last :meth:`mark_output` (gross
        counts, each step's change of the table; a chattering contact counts every time)."""
        return int(self.acc[ACC_MADE]), int(self.acc[ACC_BROKEN])

    def packing(self):
        """The current state as a :class:`granfab_dem.packings.Packing` (with history)."""
        from granfab_dem.packings import Packing

        hist = history_arrays(self.table)
        return Packing(cell=self.H.copy(), positions=self.positions(), radii=self.r.copy(),
                       velocities=self.v.copy(), spins=self.om.copy(),
                       density=np.full(self.n, self.scene.particles.density),
                       contact_keys=hist["contact_keys"], contact_xi=hist["contact_xi"])

    def memory_bytes(self) -> int:
        """Bytes held by the particle arrays, the contact table and the pair buffers."""
        arrays = [self.s, self.w, self.v, self.om, self.r, self.m, self.inv_m, self.inv_I, self._pp,
                  self.frc, self.tq, self.s_ref]
        return sum(a.nbytes for a in arrays) + self.table.nbytes() + self._buffers.nbytes()

    # -- checkpoints ---------------------------------------------------------------------------
    def state_dict(self) -> tuple[dict[str, np.ndarray], dict]:
        """Everything an exact restart needs: arrays (:data:`STATE_ARRAYS`, the contact table
        under ``table_``) and JSON-able attributes; the rest is derived again on restart."""
        arrays = {k: np.array(getattr(self, k)) for k in STATE_ARRAYS}
        table = record_arrays(self.table)
        arrays.update(prefixed(TABLE_PREFIX, {k: v for k, v in table.items()
                                              if k not in DERIVED_FIELDS}))
        attrs = {
            "step": int(self.istate[0]), "mu": self.mu, "drag": self.drag, "dt": self.dt,
            "damping_value": self.damping_value,
            "n_rebuilds": self.n_rebuilds, "rng_state": json.dumps(self.rng.bit_generator.state),
            "program": json.dumps({"mode": [int(m) for m in self.program.mode],
                                   "value": list(self.program.value),
                                   "until": [self.program.until.component,
                                             self.program.until.strain,
                                             self.program.until.direction,
                                             self.program.until.steps],
                                   "name": self.program.name}),
        }
        return arrays, attrs

    def load_state(self, arrays, attrs) -> None:
        """Take the state :meth:`state_dict` saved and derive the rest from the scene."""
        bg = np.random.PCG64()
        bg.state = json.loads(attrs["rng_state"])
        self.rng = np.random.Generator(bg)
        for k in STATE_ARRAYS:
            setattr(self, k, np.ascontiguousarray(arrays[k]))
        self._derive_fields()
        self.mu, self.drag, self.dt = float(attrs["mu"]), float(attrs["drag"]), float(attrs["dt"])
        self.damping_value = float(attrs.get("damping_value", self.scene.contact.damping_value))
        self.n_rebuilds = int(attrs["n_rebuilds"])
        prog = json.loads(attrs["program"])
        u = prog["until"]
        self.program = ControlProgram(tuple(Mode(m) for m in prog["mode"]), tuple(prog["value"]),
                                      Until(int(u[0]), float(u[1]), int(u[2]), u[3]),
                                      prog["name"])
        table = dict(unprefixed(TABLE_PREFIX, arrays))
        if "c_n" in table and "pair" not in table:  # written before the contact-law seam
            table["pair"] = np.asarray(table.pop("c_n"))[:, None]
            table["hist"] = np.asarray(table.pop("xi"))[:, None]
        table["j_pos"], table["fj"] = forces_by_j(  # DERIVED_FIELDS, not in a checkpoint
            *(np.asarray(table[k]) for k in ("j_row", "fx", "fy", "ft")))
        self.table = record_from(ContactTable, table)

    @classmethod
    def from_checkpoint(cls, scene, arrays, attrs) -> Simulation:
        """Rebuild a simulation exactly as :meth:`state_dict` saw it."""
        sim = cls.__new__(cls)
        sim.scene = scene
        sim.load_state(arrays, attrs)
        return sim
