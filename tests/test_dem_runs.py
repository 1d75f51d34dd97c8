"""DEM engine: preparation, drained biaxial loading, energy balance, run files, determinism."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest
from granfab_dem import micro
from granfab_dem.runfile import open_run, run_digest

SCENE = """
name = "test"
seed = 3
[particles]
n = 300
r_min = 0.5e-3
r_max = 1.0e-3
density = 2650.0
[contact]
kappa = 1.0e4
kt_ratio = 0.5
mu = 0.5
damping_value = 0.1
[prepare]
pressure = 1.0e5
mu = 0.0
[loading]
type = "drained_biaxial"
axial_strain = 1.0e-3
inertial_number = 1.0e-4
[output]
linear_step = 1.0e-4
"""


@pytest.fixture(scope="module")
def prepared(tmp_path_factory):
    """A frictionless isotropic packing at p0 (prepared once for the module)."""
    from granfab_dem.runner import initial_simulation
    from granfab_dem.scene import parse_scene

    scene = parse_scene(SCENE, source="test scene")
    sim, info = initial_simulation(scene)
    path = tmp_path_factory.mktemp("dem") / "packing.h5"
    from granfab_dem.packings import write_packing

    write_packing(path, sim.packing(), scene_text=scene.text, attrs={"prepared": 1})
    return scene, sim, info, path


def test_frictionless_isotropic_packing_reaches_p0_and_isostatic_Zm(prepared):
    scene, sim, info, _ = prepared
    st = sim.stress()
    assert st[0] == pytest.approx(1e5, rel=1e-2) and st[1] == pytest.approx(1e5, rel=1e-2)
    assert abs(st[2]) < 1e-2 * 1e5
    Z, Z_m, n_r, _ = micro.coordination(sim.contact_set(), sim.n)
    assert Z_m == pytest.approx(4.0, abs=0.15)  # isostatic frictionless disks: Z_m -> 4
    assert info["preparation_kinetic_ratio"] < scene.prepare.kinetic_ratio


@pytest.fixture(scope="module")
def biaxial(prepared, tmp_path_factory):
    """Drained biaxial loading of the prepared packing to 1e-3, written to a run file."""
    from granfab_dem.packings import read_packing_h5
    from granfab_dem.runfile import RunWriter
    from granfab_dem.runner import loading_programs, run_programs
    from granfab_dem.simulation import Simulation

    scene, _, _, path = prepared
    pk, _ = read_packing_h5(path)
    sim = Simulation.from_packing(scene, pk)
    out = tmp_path_factory.mktemp("dem") / "run.h5"
    with RunWriter(out, scene_text=scene.text, seed=scene.seed) as w:
        run_programs(sim, scene, loading_programs(scene), writer=w)
    return out


def test_dense_biaxial_Z_falls_and_a_c_rises_below_1e_3(biaxial):
    with open_run(biaxial) as r:
        eps = r.series("strain")[:, 0]
        Z, a_c = r.series("Z"), r.series("a_c")
        stress = r.series("stress")
        err = r.series("servo_error")
    assert eps[-1] == pytest.approx(1e-3, rel=1e-2)
    assert Z[-1] < Z[0] - 0.3
    assert a_c[-1] > a_c[0] + 0.1
    mid = np.argmin(np.abs(eps - 5e-4))
    assert Z[mid] < Z[0] and a_c[mid] > a_c[0]
    assert stress[-1, 0] > 1.5 * stress[-1, 1]  # the deviator has built up
    assert np.max(err[1:]) < 5e-3  # lateral stress held within 0.5 %
    with open_run(biaxial) as r:
        made, broken = r.series("n_made_steps"), r.series("n_broken_steps")
        gained, lost = r.series("n_gained"), r.series("n_lost")
        nc = r.series("n_contacts")
    assert np.all(made >= gained) and np.all(broken >= lost)  # gross counts bound net events
    assert np.array_equal(made - broken, nc - nc[0])  # every make and break is counted
    assert np.allclose(stress[:, 1], 1e5, rtol=5e-3)


def test_energy_balance_with_friction_and_damping(biaxial):
    with open_run(biaxial) as r:
        W = r.series("work_boundary")
        res = r.series("energy_residual")
        d_f, d_d = r.series("dissipated_friction"), r.series("dissipated_damping")
        e_el = r.series("energy_elastic")
    assert W[-1] > 0 and d_f[-1] > 0 and d_d[-1] > 0
    assert e_el[-1] > e_el[0]
    assert np.all(np.abs(res) < 1e-2 * np.maximum(W, W[-1] * 1e-3))


def test_engineering_strain_is_one_minus_the_cell_stretch(biaxial):
    """Beside the logarithmic ``strain`` (integral of D dt) the run records the engineering
    strain 1 - L/L0 of the cell: for this (all but) rectangular cell 1 - exp(-strain), to the
    midpoint rule's accuracy, and the area strain 1 - A/A0."""
    with open_run(biaxial) as r:
        log = r.series("strain")
        eng = r.series("strain_engineering")
        area = r.series("area_strain_engineering")
        assert r.units("strain_engineering") == "1"
    assert np.all(eng[0] == 0.0) and area[0] == 0.0
    assert eng[:, :2] == pytest.approx(-np.expm1(-log[:, :2]), rel=1e-9, abs=1e-15)
    # no shear rate: both shear strains stay at the round-off of the prepared cell's tiny tilt
    assert np.all(np.abs(log[:, 2]) < 1e-20) and np.all(np.abs(eng[:, 2]) < 1e-15)
    assert area == pytest.approx(-np.expm1(-(log[:, 0] + log[:, 1])), rel=1e-9, abs=1e-15)
    assert eng[-1, 0] < log[-1, 0]  # compression: engineering below logarithmic


def test_run_file_has_the_basic_layout(biaxial):
    basic = ["time", "step", "strain", "stress", "p", "q", "solid_fraction", "n_contacts", "Z",
             "Z_m", "n_rattlers", "fabric", "a_c", "theta_c", "energy_elastic", "energy_kinetic",
             "work_boundary", "dissipated_friction", "dissipated_damping", "inertial_number"]
    with open_run(biaxial) as r:
        assert r.status.value == "complete"
        for name in basic:
            data = np.asarray(r.series(name))
            assert data.shape[0] == r.n_outputs and np.all(np.isfinite(data)), name
        assert np.all(np.diff(r.series("time")) > 0)
        I = r.series("inertial_number")[1:]
        assert np.median(I) == pytest.approx(1e-4, rel=0.3)
        assert r.has_checkpoint


def _cli(*args):
    from granfab.cli.main import main

    return main(list(args))


def test_same_seed_gives_a_bitwise_identical_run_file(prepared, tmp_path):
    _, _, _, path = prepared
    scene = tmp_path / "short.toml"
    scene.write_text(SCENE.replace("axial_strain = 1.0e-3", "axial_strain = 1.0e-4"))
    a, b = tmp_path / "a.h5", tmp_path / "b.h5"
    assert _cli("dem", "run", str(scene), "--packing", str(path), "-o", str(a),
                "--no-progress") == 0
    assert _cli("dem", "run", str(scene), "--packing", str(path), "-o", str(b),
                "--no-progress") == 0
    assert run_digest(a) == run_digest(b)


def test_blow_up_exits_3_and_leaves_a_valid_unstable_run_file(prepared, tmp_path, capsys):
    _, _, _, path = prepared
    scene = tmp_path / "fast.toml"
    scene.write_text(SCENE.replace("inertial_number = 1.0e-4", "strain_rate = 1.0e4")
                     .replace("axial_strain = 1.0e-3", "axial_strain = 0.5"))
    out = tmp_path / "bad.h5"
    assert _cli("dem", "run", str(scene), "--packing", str(path), "-o", str(out),
                "--no-progress") == 3
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "step" in err[0] and "overlap" in err[0]
    with open_run(out) as r:
        assert r.status.value == "unstable"
        assert r.n_outputs >= 1
        assert np.all(np.isfinite(r.series("stress")))


def test_checkpoint_restart_is_bitwise_exact(prepared):
    from granfab_dem.control import drained_biaxial
    from granfab_dem.packings import read_packing_h5
    from granfab_dem.simulation import Simulation

    scene, _, _, path = prepared
    scene = replace(scene, engine=replace(scene.engine, skin=1e-3))  # frequent rebuilds
    pk, _ = read_packing_h5(path)
    a = Simulation.from_packing(scene, pk)
    a.set_program(drained_biaxial(5.0, 1e5, 1.0)[0], 50.0)
    a.advance(700)
    arrays, attrs = a.state_dict()
    arrays = {k: v.copy() for k, v in arrays.items()}
    b = Simulation.from_checkpoint(scene, arrays, attrs)
    a.advance(1500)
    b.advance(1500)
    assert a.n_rebuilds > int(attrs["n_rebuilds"])  # a rebuild happened after the checkpoint
    assert np.array_equal(a.s, b.s) and np.array_equal(a.v, b.v)
    assert np.array_equal(a.H, b.H) and np.array_equal(a.acc, b.acc)
    ca, cb = a.contact_set(), b.contact_set()
    assert np.array_equal(ca.key, cb.key) and np.array_equal(ca.ft, cb.ft)


def _fields(sim) -> dict:
    """Every field of a simulation as comparable values; the work buffers (overwritten by each
    step before they are read) by their shape and type only."""
    out = {}
    for name, value in vars(sim).items():
        if name == "_buffers":
            value = ("PairBuffers", value.capacity)
        elif name in ("part", "_pp"):
            value = (value.dtype.str, value.shape)
        elif name == "rng":
            value = value.bit_generator.state
        elif name == "law":  # a stateless declaration, one instance per simulation
            value = (type(value).__name__, value.name)
        elif hasattr(value, "_fields"):  # the contact table: a record of arrays
            value = {f: getattr(value, f).tolist() for f in value._fields}
        elif isinstance(value, np.ndarray):
            value = (value.dtype.str, value.tolist())
        out[name] = value
    return out


def test_a_restart_has_every_field_of_the_simulation_it_continues(prepared):
    """One derivation for a fresh start and a restart: the rebuilt simulation has the same
    fields with the same values (buffers sized alike), not only the same trajectory."""
    from granfab_dem.packings import read_packing_h5
    from granfab_dem.simulation import Simulation

    scene, _, _, path = prepared
    pk, _ = read_packing_h5(path)
    a = Simulation.from_packing(scene, pk)
    a.advance(50)
    a.set_friction(0.3)
    a.set_damping(0.05)
    b = Simulation.from_checkpoint(scene, *a.state_dict())
    fa, fb = _fields(a), _fields(b)
    assert set(fa) == set(fb)
    for name in fa:
        assert fa[name] == fb[name], name


def test_load_path_file_drives_the_cell(prepared, tmp_path):
    """A granfab.path/1 file: isochoric then drained segments map onto the control programs."""
    from granfab_dem.loadpath import load_path
    from granfab_dem.packings import read_packing_h5
    from granfab_dem.runner import programs_from_path_file, run_programs
    from granfab_dem.simulation import Simulation

    scene, _, _, path = prepared
    lp = tmp_path / "path.toml"
    lp.write_text("""
name = "two segments"
[[segment]]
name = "isochoric"
xx = { strain_increment = 1e-4 }
yy = { strain_increment = -1e-4 }
xy = "fix"
[[segment]]
name = "unload drained"
xx = { strain_increment = -5e-5 }
yy = "hold"
xy = "fix"
""")
    assert len(load_path(lp).segments) == 2
    progs = programs_from_path_file(str(lp), 0.5, scene)
    sim = Simulation.from_packing(scene, read_packing_h5(path)[0])
    from granfab_dem.runfile import RunWriter

    with RunWriter(tmp_path / "p.h5", scene_text=scene.text, seed=1) as w:
        run_programs(sim, scene, progs, writer=w)
    with open_run(tmp_path / "p.h5") as r:
        eps, sig = r.series("strain"), r.series("stress")
    turn = int(np.argmax(eps[:, 0]))
    assert eps[turn, 0] == pytest.approx(1e-4, rel=2e-2)
    assert eps[turn, 1] == pytest.approx(-1e-4, rel=2e-2)  # isochoric: eps_yy = -eps_xx
    assert eps[-1, 0] == pytest.approx(5e-5, rel=2e-2)
    assert sig[-1, 1] == pytest.approx(sig[turn, 1], rel=5e-3)  # "hold": sigma_yy kept
    assert abs(sig[turn, 1] - 1e5) > 1e3  # ... at its value after the isochoric segment
    assert sig[-1, 0] < sig[turn, 0]  # unloading


def test_scene_starts_from_an_imported_text_packing(prepared, tmp_path):
    """[packing] file = a text packing (x y r per line) with prepared = true: no preparation."""
    from granfab_dem.packings import write_text
    from granfab_dem.runner import initial_simulation
    from granfab_dem.scene import parse_scene

    scene, sim, _, _ = prepared
    txt = tmp_path / "packing.txt"
    write_text(txt, sim.packing())
    text = SCENE.replace("[prepare]", '[packing]\nfile = "packing.txt"\nprepared = true\n[prepare]')
    sc = parse_scene(text, source=str(tmp_path / "s.toml"), base=tmp_path)
    sim2, info = initial_simulation(sc)
    assert info["prepared"] == "imported" and sim2.step_count == 0
    assert np.allclose(sim2.positions(), sim.positions(), rtol=0, atol=1e-15)
    assert sim2.stress()[0] == pytest.approx(sim.stress()[0], rel=1e-4)  # dashpot part differs


def test_cyclic_axial_strain_program(prepared):
    from granfab_dem.packings import read_packing_h5
    from granfab_dem.runner import run_programs
    from granfab_dem.scene import parse_scene
    from granfab_dem.simulation import Simulation

    scene, _, _, path = prepared
    sc = parse_scene(SCENE.replace('type = "drained_biaxial"', 'type = "cyclic_axial"\n'
                                   "amplitude = 5e-5\ncycles = 1"))
    from granfab_dem.runner import loading_programs

    progs = loading_programs(sc)
    assert [p.value[0] > 0 for p in progs] == [True, False, True]
    sim = Simulation.from_packing(sc, read_packing_h5(path)[0])
    rec = run_programs(sim, sc, progs)
    assert abs(sim.strain()[0]) < 2e-6  # back to zero axial strain
    assert rec.index > 10
    assert sim.stress()[1] == pytest.approx(1e5, rel=5e-3)


def test_cli_prepare_writes_a_prepared_packing_that_run_reuses(tmp_path, capsys):
    from granfab_dem.packings import read_packing_h5

    scene = tmp_path / "small.toml"
    scene.write_text(SCENE.replace("n = 300", "n = 120").replace("kappa = 1.0e4", "kappa = 1.0e3")
                     .replace("axial_strain = 1.0e-3", "axial_strain = 2.0e-4"))
    pk_path = tmp_path / "p.h5"
    assert _cli("dem", "prepare", str(scene), "-o", str(pk_path), "--no-progress") == 0
    pk, attrs = read_packing_h5(pk_path)
    assert pk.n == 120 and attrs["prepared"] == 1 and pk.contact_keys is not None
    out = tmp_path / "r.h5"
    assert _cli("dem", "run", str(scene), "--packing", str(pk_path), "-o", str(out),
                "--no-progress") == 0
    with open_run(out) as r:
        assert r.attrs["prepared"] == "imported"
        assert r.series("stress")[0, 1] == pytest.approx(1e5, rel=1e-2)
        # the resolved contact conventions are visible even though the scene leaves them out
        assert (r.attrs["contact_relative_velocity"], r.attrs["contact_friction_cap"]) == (
            "total", "positive")


def _servo_updates(prepared, chunks):
    """Steps at which the servo's stiffness is re-estimated when a drained biaxial program is
    stepped in the given chunks (as outputs or checkpoints would split it)."""
    from granfab_dem import control
    from granfab_dem.runner import initial_simulation

    scene, _, _, path = prepared
    sim, _ = initial_simulation(scene, packing_file=str(path))
    steps = []
    update = sim.update_servo_stiffness

    def counted():
        steps.append(sim.step_count)
        update()

    sim.update_servo_stiffness = counted
    sim.set_program(control.drained_biaxial(1.0, 1.0e5, 1.0)[0], 10.0)
    for n in chunks:
        sim.advance(n)
    return steps, sim.servo_every


def test_servo_stiffness_schedule_does_not_depend_on_how_the_steps_are_split(prepared):
    a, every = _servo_updates(prepared, [37, 1000, 463, 3, 997])
    b, _ = _servo_updates(prepared, [2500])
    start = a[0]  # set_program's own estimate
    assert a == b
    assert len(a) - 1 == (start + 2500) // every - start // every > 0
    assert all(s % every == 0 for s in a[1:])


def _stepped(prepared, chunks):
    from granfab_dem import control
    from granfab_dem.runner import initial_simulation

    scene, _, _, path = prepared
    sim, _ = initial_simulation(scene, packing_file=str(path))
    sim.set_program(control.drained_biaxial(1.0, 1.0e5, 1.0)[0], 10.0)
    for n in chunks:
        sim.advance(n)
    return sim


def test_splitting_the_stepping_anywhere_gives_the_same_bits(prepared):
    """Outputs, servo updates and checkpoints split the engine's calls; the trajectory must
    not see where (no FMA contraction whose choice depends on the call's shape)."""
    whole = _stepped(prepared, [1700])
    for chunks in ([1, 1699], [700, 600, 400], [850, 850]):
        split = _stepped(prepared, chunks)
        assert split.step_count == whole.step_count
        for name in ("s", "v", "om", "H", "frc", "acc", "ctrl_integral"):
            assert np.array_equal(getattr(split, name), getattr(whole, name)), (chunks, name)
