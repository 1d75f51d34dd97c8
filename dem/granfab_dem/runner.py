"""Whole runs: loading programs of a scene, the output schedule, and the run file.

:func:`loading_programs` turns ``[loading]`` into a list of
:class:`~granfab_dem.control.ControlProgram`; :func:`output_points` gives the output strains
(log-spaced from ``output.first`` with ``per_decade`` points a decade, then every
``linear_step`` above ``linear_above``), measured along the strain path of the leading
strain-controlled component (``integral |D_c| dt``, so cyclic loading keeps counting).
:func:`run_programs` runs them and writes each output point through a
:class:`granfab_dem.runfile.RunWriter`: the microstatistics of
:class:`granfab_dem.recorder.MicroRecorder` plus time, step, strain, energies, the energy
balance residual and the inertial number.

Energy bookkeeping (all since the start of loading, J per unit thickness): ``work_boundary``
``W = -integral A sigma:L dt`` (compression positive), ``dissipated_friction``,
``dissipated_damping``; ``energy_residual = (E_el + E_kin) - (E_el + E_kin)_0 - W + D_f + D_d``.
"""

from __future__ import annotations

import math
import time

import numpy as np

from granfab_dem import cell as cellmod
from granfab_dem import control as ctl
from granfab_dem import prepcache
from granfab_dem.checkpoint import LoopPosition, prefixed, unprefixed
from granfab_dem.errors import InputError
from granfab_dem.health import HealthLimits, HealthMonitor
from granfab_dem.prepare import QuasiStatic, prepare_rate, relax
from granfab_dem.runfile import RunWriter
from granfab_dem.step import ACC_OUT_PATH, StepStatus

ENGINE_SERIES_UNITS = {"energy_residual": "J/m", "servo_error": "1"}
MICRO = "micro_"  # where the MicroRecorder's arrays sit in a checkpoint


def loading_rate(scene) -> float:
    """Axial strain rate [1/s]: explicit, or from the target inertial number at the held stress."""
    lo = scene.loading
    if lo.strain_rate is not None:
        return lo.strain_rate
    p = lo.lateral_stress
    return lo.inertial_number * math.sqrt(p / scene.particles.density) / scene.mean_diameter


def loading_programs(scene) -> list[ctl.ControlProgram]:
    """The scene's loading as control programs (InputError for unusable load paths)."""
    lo = scene.loading
    rate = loading_rate(scene)
    if lo.type == "drained_biaxial":
        progs = ctl.drained_biaxial(rate, lo.lateral_stress, lo.axial_strain)
    elif lo.type == "isochoric_biaxial":
        progs = ctl.isochoric_biaxial(rate, lo.axial_strain)
    elif lo.type == "isotropic":
        progs = ctl.isotropic_strain(rate, lo.axial_strain)
    elif lo.type == "cyclic_axial":
        progs = ctl.cyclic_axial(rate, lo.amplitude, lo.cycles, lo.lateral_stress)
    elif lo.type == "mixed":
        progs = programs_from_path_file(lo.path, rate, scene)
    else:
        progs = []
    ctl.check_reachable(progs, scene.source)
    return progs


def programs_from_path_file(path: str, rate: float, scene) -> list[ctl.ControlProgram]:
    """Read a load-path file and map it onto control programs (stress starts at p0)."""
    from granfab_dem.loadpath import load_path

    lp = load_path(path)
    p0 = scene.loading.lateral_stress
    return ctl.programs_from_loadpath(lp, default_rate=rate, stress0=np.array([p0, p0, 0.0]),
                                      source=str(path))


def output_points(out, end: float) -> np.ndarray:
    """Output strains in (0, end], increasing (see the module docstring); ``end`` included."""
    pts = []
    x = out.first
    k = 0
    while x < min(out.linear_above, end) * (1 - 1e-12):
        pts.append(x)
        k += 1
        x = out.first * 10.0 ** (k / out.per_decade)
    x = out.linear_above if out.linear_above > out.first else out.first
    while x < end * (1 - 1e-12):
        pts.append(x)
        x += out.linear_step
    pts.append(end)
    return np.unique(np.array(pts))


def path_length(programs) -> float:
    """Total strain path of the leading strain-controlled components of the programs."""
    total = 0.0
    start = np.zeros(3)
    for p in programs:
        u = p.until
        if u.component >= 0:
            total += abs(u.strain - start[u.component])
            start[u.component] = u.strain
    return total


def _leading_component(prog: ctl.ControlProgram) -> int:
    best, comp = 0.0, -1
    for c in range(3):
        if prog.mode[c] == ctl.Mode.STRAIN_RATE and abs(prog.value[c]) > best:
            best, comp = abs(prog.value[c]), c
    return comp


class RunRecorder:
    """Writes output points (series, histograms, snapshots, checkpoints) of one run."""

    def __init__(self, sim, scene, writer, recorder=None, resume=None) -> None:
        from granfab_dem.recorder import MicroRecorder

        self.sim, self.scene, self.writer = sim, scene, writer
        self.rec = recorder or MicroRecorder(sim.n, sim.r, mu=sim.mu, k_t=sim.kt)
        self.index = 0
        e = sim.energies()
        self.e0 = e["energy_elastic"] + e["energy_kinetic"]
        self.H0 = sim.H.copy()  # the cell at the start of loading (engineering strains)
        self.target = None
        closes = scene.contact.relative_velocity == "total"  # docs/dem.md §1, energy balance
        self.health = HealthMonitor(HealthLimits(energy_balance=closes))
        self.last: dict = {}
        if resume is not None:  # exact restart: the recorder's state comes from the checkpoint
            self.load_state(*resume)
        self.last_ckpt_step = sim.step_count
        self.last_ckpt_time = time.monotonic()
        if writer is not None:
            writer.set_units(**ENGINE_SERIES_UNITS)
            writer.set_hist_edges(**self.rec.edges())

    def record(self) -> None:
        sim = self.sim
        cs = sim.contact_set()
        made, broken = sim.event_counts()
        series, hist = self.rec.record(cs, sim.positions(), sim.H, n_made=made,
                                       n_broken=broken)
        e = sim.energies()
        resid = (e["energy_elastic"] + e["energy_kinetic"] - self.e0 - e["work_boundary"]
                 + e["dissipated_friction"] + e["dissipated_damping"])
        err = 0.0
        prog = sim.program
        st = sim.stress()
        for c in range(3):
            if prog.mode[c] == ctl.Mode.STRESS:
                ref = max(abs(prog.value[c]), 0.5 * abs(st[0] + st[1]), 1e-300)
                err = max(err, abs(st[c] - prog.value[c]) / ref)
        series = dict(series)
        eng, eng_area = cellmod.engineering_strain(sim.H, self.H0)
        series.update(time=sim.time, step=sim.step_count, strain=sim.strain(),
                      strain_engineering=eng, area_strain_engineering=eng_area, **e,
                      energy_residual=resid, inertial_number=sim.inertial_number(),
                      servo_error=err)
        self.health.check(series, output_index=self.index)  # stops on NaN, warns on drift
        if self.writer is not None:
            self.writer.append(series, hist)
            snaps = self.scene.output.snapshots
            if -1 in snaps or self.index in snaps:
                self.writer.write_snapshot(
                    self.index, positions=sim.positions(), radii=sim.r, cell=sim.H,
                    velocities=sim.v, spins=sim.om, contacts=np.stack([cs.i, cs.j], axis=1),
                    contact_forces=np.stack([cs.fn, cs.ft], axis=1))
        self.last = series
        sim.mark_output()
        self.index += 1

    def state_dict(self) -> tuple[dict, dict]:
        """The recorder's part of a checkpoint: the microstatistics recorder's arrays (under
        ``micro_``) and attributes (``micro``), and where the output series stands (the output
        index, the energy and the cell at the start of loading, the last row written)."""
        micro_arrays, micro_attrs = self.rec.state_dict()
        return prefixed(MICRO, micro_arrays), {
            "output_index": self.index, "e0": self.e0, "H0": self.H0.tolist(),
            "last": self.last, "micro": micro_attrs}

    def load_state(self, arrays, attrs) -> None:
        """Restore what :meth:`state_dict` saved."""
        self.index, self.e0 = int(attrs["output_index"]), float(attrs["e0"])
        self.H0 = np.array(attrs["H0"], dtype=float)
        self.last = {k: np.asarray(v) if isinstance(v, list) else v
                     for k, v in attrs["last"].items()}
        self.rec.load_state(unprefixed(MICRO, arrays), attrs["micro"])

    def maybe_checkpoint(self, position: LoopPosition | None = None, force: bool = False):
        """Checkpoint when due (scene ``output.checkpoint_every`` / ``checkpoint_seconds``).

        ``position`` is where :func:`run_programs` re-enters on resume; None after the last
        program. Returns the sidecar written, or None.
        """
        out = self.scene.output
        if self.writer is None:
            return None
        due = force
        steps = self.sim.step_count - self.last_ckpt_step
        seconds = time.monotonic() - self.last_ckpt_time
        if out.checkpoint_every and steps >= out.checkpoint_every:
            due = True
        if out.checkpoint_seconds and seconds >= out.checkpoint_seconds:
            due = True
        if due:
            arrays, attrs = self.sim.state_dict()
            rec_arrays, rec_attrs = self.state_dict()
            arrays.update(rec_arrays)
            attrs = dict(attrs, **rec_attrs,
                         loop=None if position is None else position.to_json())
            side = self.writer.write_checkpoint(arrays, attrs)
            self.last_ckpt_step = self.sim.step_count
            self.last_ckpt_time = time.monotonic()
            return side
        return None


def run_programs(sim, scene, programs, writer=None, progress=None, chunk: int = 20000,
                 resume=None, stop=None):
    """Run the programs from the current state, recording output points (module docstring).

    ``resume`` = ``(arrays, attrs)`` of a checkpoint (``RunWriter.resume``), with ``sim`` rebuilt
    by ``Simulation.from_checkpoint``: the run continues exactly where the checkpoint was taken
    (checkpoints are taken at the top of the stepping loop, so that point is re-enterable).
    ``stop``: a :class:`granfab_dem.interrupts.StopRequest`; when it has caught a signal the
    loop writes a checkpoint at its next re-entry point and raises
    :class:`~granfab_dem.interrupts.Interrupted` (resumable with ``RunWriter.resume``).
    Returns the :class:`RunRecorder` (its ``last`` attribute holds the last series row).
    """
    rate = max((p.strain_rate_scale() for p in programs), default=0.0)
    rate_max = scene.engine.rate_cap * (rate if rate > 0 else loading_rate(scene))
    if resume is not None:
        return _run_loop(sim, scene, programs, RunRecorder(sim, scene, writer, resume=resume),
                         rate_max, progress, chunk,
                         LoopPosition.from_json(resume[1]["loop"], len(programs)),
                         resumed=True, stop=stop)
    if scene.loading.relax:
        sim.set_friction(scene.contact.mu)
        pr = scene.prepare
        relax(sim, scene.loading.lateral_stress, QuasiStatic.of_scene(scene),
              rate_max=prepare_rate(scene, pr.inertial_number), what="relaxation before loading",
              stop=stop)
    sim.set_friction(scene.contact.mu)
    sim.reset_loading_counters()
    rec = RunRecorder(sim, scene, writer)
    rec.record()
    return _run_loop(sim, scene, programs, rec, rate_max, progress, chunk, LoopPosition.start(),
                     resumed=False, stop=stop)


def _run_loop(sim, scene, programs, rec, rate_max, progress, chunk, at: LoopPosition, resumed,
              stop=None):
    """The stepping loop of :func:`run_programs`, entered at ``at`` (past the last program:
    only the final output and checkpoint remain). ``resumed``: the first program is already
    set in the restored state."""
    total = path_length(programs)
    points = output_points(scene.output, total) if total > 0 else np.zeros(0)
    first, k, resumed_steps = at
    for index in range(first, len(programs)):
        prog = programs[index]
        if resumed and index == first:
            steps_left = resumed_steps
        else:
            sim.set_program(prog, rate_max)
            steps_left = prog.until.steps
        resumed_steps = None
        comp = _leading_component(prog)
        if comp < 0 and steps_left is None:
            raise InputError("a loading segment without a strain-controlled component "
                             "needs a step count", key=f"segment {prog.name!r}",
                             value=None, allowed="steps > 0", source=scene.source)
        event = False
        while True:
            if stop is not None and stop.requested:
                side = rec.maybe_checkpoint(LoopPosition(index, k, steps_left), force=True)
                stop.raise_if_requested(f"at step {sim.step_count} of {prog.name!r}", side)
            rec.maybe_checkpoint(LoopPosition(index, k, steps_left))
            if comp >= 0:
                nxt = points[k] if k < len(points) else math.inf
                n = chunk if steps_left is None else min(chunk, steps_left)
                before = sim.step_count
                status = sim.advance(n, out_comp=comp, out_next=nxt)
            else:
                every = scene.output.steps_per_output
                n = every if steps_left is None else min(every, steps_left)
                if n <= 0:
                    break
                before = sim.step_count
                status = sim.advance(n)
                if status == StepStatus.STEPS_DONE:
                    status = StepStatus.OUTPUT
            if steps_left is not None:
                steps_left -= sim.step_count - before
            if progress is not None:
                progress(float(sim.acc[ACC_OUT_PATH]), total, prog.name)
            event = False
            if status in (StepStatus.OUTPUT, StepStatus.STOP):
                rec.record()
                while k < len(points) and points[k] <= sim.acc[ACC_OUT_PATH]:
                    k += 1
                event = ctl.stop_reached(prog.until, rec.last)
            if event or status == StepStatus.STOP or (steps_left is not None
                                                      and steps_left <= 0):
                break
        if event and prog.until.end_path:
            break
    if rec.last["step"] != sim.step_count:
        rec.record()
    rec.maybe_checkpoint(force=True)
    return rec


def run_scene(scene, out, *, programs=None, packing_file: str | None = None,
              load_path: str | None = None, progress=None, stop=None, prepared_cache=None):
    """A fresh run of ``scene`` into the run file ``out``; returns (simulation, recorder).

    The packing is placed and prepared (or read from ``packing_file``), then the scene's loading
    programs (or ``programs``) run. The run file's attributes (engine, dt, n_particles, the
    preparation's, and ``load_path`` when given) are the same whoever starts the run: ``granfab
    dem run``, the demo, an ensemble sample. A failure inside the loading leaves a valid run
    file with status "unstable"; one in preparation leaves none. ``stop``: see
    :func:`run_programs`. ``prepared_cache``: a folder of prepared states
    (:mod:`granfab_dem.prepcache`) to start from, and to fill, when the packing is placed at
    random: every dataset of the run file is the same bit for bit either way (the attribute
    ``preparation_cached`` says which it was).
    """
    sim, info = initial_simulation(scene, packing_file=packing_file, progress=progress,
                                   stop=stop, prepared_cache=prepared_cache)
    attrs = {"engine": "granfab_dem", "dt": sim.dt, "n_particles": sim.n,
             **contact_attrs(scene)}
    if load_path is not None:
        attrs["load_path"] = load_path
    attrs.update(info)
    if programs is None:
        programs = loading_programs(scene)
    with RunWriter(out, scene_text=scene.text, seed=scene.seed, attrs=attrs) as w:
        rec = run_programs(sim, scene, programs, writer=w, progress=progress, stop=stop)
    return sim, rec


def contact_attrs(scene) -> dict[str, str]:
    """The resolved contact conventions a comparison with another code must match, as run-file
    attributes (the scene text holds them only when they differ from the defaults)."""
    c = scene.contact
    return {"contact_law": c.law, "contact_relative_velocity": c.relative_velocity,
            "contact_friction_cap": c.friction_cap,
            "strain_measure": "strain = integral of D dt (logarithmic); "
                              "strain_engineering = 1 - F of the cell"}


def resume_scene(scene, out, *, programs=None, load_path: str = "", progress=None, stop=None):
    """Continue the interrupted run ``out`` of ``scene`` from its checkpoint sidecar.

    ``load_path`` must be the one the run was started with (InputError otherwise, the sidecar
    kept). Returns (simulation, recorder) as :func:`run_scene`; the finished file is the one an
    uninterrupted run writes, bit for bit.
    """
    from granfab_dem.simulation import Simulation

    if programs is None:
        programs = loading_programs(scene)
    w = RunWriter.resume(out, scene_text=scene.text, seed=scene.seed)
    before = w.attrs.get("load_path", "")
    if before != (load_path or ""):
        w.abandon()  # the sidecar stays for a resume with the right --path
        raise InputError("give the same --path as the interrupted run", key="--path",
                         value=load_path or None, allowed=repr(before))
    arrays, attrs = w.resumed_checkpoint
    if "H0" not in attrs:
        w.abandon()  # the sidecar stays; it needs the engine that wrote it
        raise InputError("the checkpoint was written by an engine without engineering strains "
                         "(it lacks the cell at the start of loading)", key="--resume",
                         value=str(out), allowed="a checkpoint of this engine; start the run "
                         "again without --resume")
    with w:
        sim = Simulation.from_checkpoint(scene, arrays, attrs)
        rec = run_programs(sim, scene, programs, writer=w, progress=progress,
                           resume=(arrays, attrs), stop=stop)
    return sim, rec


def programs_for(scene, path_file: str | None = None) -> list[ctl.ControlProgram]:
    """The loading programs of a run: the load-path file's, when given, else the scene's."""
    if path_file:
        return programs_from_path_file(path_file, loading_rate(scene), scene)
    return loading_programs(scene)


def run_or_resume(scene, out, *, resume: bool = False, packing_file: str | None = None,
                  path_file: str | None = None, load_path: str | None = None, progress=None,
                  stop=None, on_start=None):
    """A run of ``scene`` into ``out``: fresh (:func:`run_scene`), or with ``resume`` continued
    from its checkpoint (:func:`resume_scene`; the packing is then the checkpoint's).

    ``path_file``: follow this load-path file instead of the scene's loading; ``load_path``: the
    run-file attribute naming it. ``on_start()`` is called once the checks have passed, just
    before the engine starts (a notice that kernels compile). Returns (simulation, recorder), or
    None when ``resume`` finds ``out`` a complete run of this scene with nothing to resume
    (InputError when it is a complete run of another scene or seed).
    """
    if resume and complete_run(out, scene):
        return None
    programs = programs_for(scene, path_file)
    if on_start is not None:
        on_start()
    if resume:
        return resume_scene(scene, out, programs=programs, load_path=load_path or "",
                            progress=progress, stop=stop)
    return run_scene(scene, out, programs=programs, packing_file=packing_file,
                     load_path=load_path, progress=progress, stop=stop)


def complete_run(out, scene) -> bool:
    """True if ``out`` is a complete run of this scene text and seed with no checkpoint left
    to resume (``--resume`` then has nothing to do); InputError if it is complete but of
    another scene or seed."""
    from pathlib import Path

    from granfab_dem.runfile import RunStatus, checkpoint_path, open_run

    out = Path(out)
    if not out.is_file() or checkpoint_path(out).exists():
        return False
    with open_run(out) as r:
        if r.status is not RunStatus.COMPLETE:
            return False
        if r.scene_text != scene.text or r.seed != scene.seed:
            raise InputError("is a complete run of another scene or seed", key="--out",
                             value=str(out), allowed="the output of this scene and seed")
    return True


def initial_simulation(scene, packing_file: str | None = None, progress=None, stop=None,
                       force_prepare: bool = False, prepared_cache=None):
    """The simulation a run starts from, and a dict describing how it was made.

    A packing file (``--packing`` or ``[packing] file``) is read with
    :func:`granfab_dem.packings.read_packing`; a granfab HDF5 packing written by
    ``granfab dem prepare`` (attribute ``prepared = 1``) or a scene with ``packing.prepared``
    skips the preparation, unless ``force_prepare`` (``granfab dem prepare`` always prepares:
    re-preparing a packing at another stiffness or pressure starts from it). Otherwise the
    disks are placed at random and prepared (:func:`granfab_dem.prepare.compress_and_relax`),
    or, with a ``prepared_cache`` folder holding this scene's prepared state, that state is
    taken instead (:mod:`granfab_dem.prepcache`; ``info["preparation_cached"]`` is then True).
    """
    from granfab_dem.packings import packing_format, read_packing, read_packing_h5
    from granfab_dem.prepare import compress_and_relax, random_packing
    from granfab_dem.simulation import Simulation

    rng = np.random.Generator(np.random.PCG64(scene.seed))
    path = packing_file or scene.packing.file
    info: dict = {}
    if path:
        prepared = scene.packing.prepared
        if packing_format(path) == "h5":
            pk, attrs = read_packing_h5(path)
            prepared = prepared or bool(attrs.get("prepared", False))
        else:
            pk = read_packing(path)
        if pk.n < 2:
            raise InputError("a packing needs at least 2 disks", key="packing.file", value=path,
                             allowed=">= 2 disks", source=scene.source)
        sim = Simulation.from_packing(scene, pk, mu=scene.prepare.mu, rng=rng)
        info["packing_file"] = str(path)
        if prepared and not force_prepare:
            info["prepared"] = "imported"
            return sim, info
    else:
        if prepared_cache is not None:
            hit = prepcache.load(prepared_cache, scene)
            if hit is not None:
                return hit[0], {**hit[1], "preparation_cached": True}
        H, x, r = random_packing(scene, rng)
        sim = Simulation(scene, H, x, r, mu=scene.prepare.mu, rng=rng)
    report = compress_and_relax(sim, scene, progress=progress, stop=stop)
    info.update(prepared="compressed", preparation_steps=report.steps,
                preparation_pressure=report.pressure, preparation_Z=report.Z,
                preparation_kinetic_ratio=report.kinetic_ratio,
                preparation_unbalanced_force=report.unbalanced_force)
    if prepared_cache is not None and not path:
        prepcache.store(prepared_cache, scene, sim, info)
    return sim, info
