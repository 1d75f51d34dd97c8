"""The Hertz–Mindlin contact law on two-disk analytic cases, energy balance, and its selection.

Analytic references (the convention of :mod:`granfab_dem.hertz_mindlin`): the elastic normal
force is ``F = K delta^(3/2)`` with ``K = (4/3) E* sqrt(R*)``. In an undamped head-on collision
at relative speed ``v`` the energy ``m* v^2 / 2 = (2/5) K delta_max^(5/2)`` gives the largest
overlap ``delta_max = (5 m* v^2 / (4 K))^(2/5)``, and the contact lasts

    t_c = 2 (delta_max / v) int_0^1 dx / sqrt(1 - x^(5/2)) = 2.9432 delta_max / v
        = 2.868 (m*^2 / (R* E*^2 v))^(1/5),

the integral being ``(2/5) B(2/5, 1/2)``; with this prefactor the classical
``2.87 (m*^2 / (R* E*^2 v))^(1/5)`` is the same formula. The undamped collision gives back its
speed (restitution 1).
"""

from __future__ import annotations

import math
import os
import subprocess
import sys

import numpy as np
import pytest
from _tiny_scene import BIAXIAL_4E3, disk_scene, tiny_scene
from granfab_dem.errors import InputError
from granfab_dem.scene import parse_scene
from granfab_dem.simulation import Simulation

E_STAR = 1.0e5  # the kn of disk_scene, which the Hertz law reads as E*


def _scene(contact: str = "", engine: str = "dt = 1.0e-5", n: int = 2, r_min: float = 0.5):
    return disk_scene(f'law = "hertz_mindlin"\n{contact}', engine, n=n, r_min=r_min)


def _pair(scene, r0, r1, gap, v=0.0):
    """Two disks on the x axis, centre distance r0 + r1 - gap (gap < 0: apart), speeds +-v/2."""
    x = np.array([[10.0, 10.0], [10.0 + r0 + r1 - gap, 10.0]])
    vel = np.array([[0.5 * v, 0.0], [-0.5 * v, 0.0]])
    return Simulation(scene, np.eye(2) * 30.0, x, [r0, r1], vel)


def _collision_constant() -> float:
    """2 int_0^1 (1 - x^(5/2))^(-1/2) dx = (4/5) B(2/5, 1/2)."""
    return 0.8 * math.gamma(0.4) * math.gamma(0.5) / math.gamma(0.9)


def test_static_force_overlap_law_is_hertz_with_the_mixed_radius():
    """F_el = (4/3) E* sqrt(R*) delta^(3/2) to round-off, for unequal disks, over 3 decades."""
    sc = _scene("mu = 0.0\ndamping_value = 0.0")
    r0, r1 = 1.0, 0.6
    r_star = r0 * r1 / (r0 + r1)
    deltas = np.array([1e-5, 1e-4, 1e-3, 1e-2])
    forces = []
    for delta in deltas:
        cs = _pair(sc, r0, r1, delta).contact_set()
        assert cs.n == 1
        assert cs.overlap[0] == pytest.approx(delta, rel=1e-9)
        assert cs.fn[0] == cs.fn_elastic[0]  # at rest: no dashpot force
        forces.append(cs.fn_elastic[0])
    forces = np.array(forces)
    expected = 4.0 / 3.0 * E_STAR * math.sqrt(r_star) * deltas ** 1.5
    assert forces == pytest.approx(expected, rel=1e-9)
    slopes = np.diff(np.log(forces)) / np.diff(np.log(deltas))
    assert slopes == pytest.approx(1.5, abs=1e-6)


def _collide(sim, max_steps=200_000):
    touch = end = None
    for _ in range(max_steps):
        sim.advance(1)
        n = sim.contact_set().n
        if n and touch is None:
            touch = sim.time
        if touch is not None and n == 0:
            end = sim.time
            break
    assert touch is not None and end is not None
    return end - touch


@pytest.mark.parametrize("v", [0.5, 2.0])
def test_undamped_head_on_collision_lasts_the_hertz_time_and_gives_back_its_speed(v):
    sc = _scene("mu = 0.0\ndamping_value = 0.0")
    sim = _pair(sc, 1.0, 1.0, -1e-4, v)
    m_star = 0.5 * math.pi  # two disks of mass pi (density 1, r = 1)
    r_star = 0.5
    t_c = _collide(sim)
    k = 4.0 / 3.0 * E_STAR * math.sqrt(r_star)
    delta_max = (5.0 * m_star * v**2 / (4.0 * k)) ** 0.4
    exact = _collision_constant() * delta_max / v
    assert t_c == pytest.approx(exact, rel=2e-3)  # +- one step of 1e-5 s in 3e-2 s
    classic = 2.87 * (m_star**2 / (r_star * E_STAR**2 * v)) ** 0.2
    assert exact == pytest.approx(classic, rel=1e-3)
    restitution = (sim.v[1, 0] - sim.v[0, 0]) / v
    assert restitution == pytest.approx(1.0, abs=1e-5)
    assert abs(sim.v[0, 0] + sim.v[1, 0]) < 1e-12  # momentum


def test_critical_fraction_damping_gives_a_restitution_independent_of_the_speed():
    """c_n = 2 zeta sqrt(m* dF/ddelta) grows as delta^(1/4): e depends on zeta only (< 1)."""
    sc = _scene("mu = 0.0\ndamping_value = 0.2\nlimit_damping = false")
    e = []
    for v in (0.25, 4.0):
        sim = _pair(sc, 1.0, 1.0, -1e-4, v)
        _collide(sim)
        e.append((sim.v[1, 0] - sim.v[0, 0]) / v)
    assert 0.3 < e[0] < 0.95
    assert e[1] == pytest.approx(e[0], rel=2e-3)


def test_mindlin_tangential_spring_sticks_then_slides_at_the_coulomb_cap():
    """A pressed pair sheared slowly: ft = -8 G* sqrt(R* delta) xi while stuck, mu fn once it
    slides, and the spring is rescaled to the cap (xi = -ft / k_t)."""
    mu, kt_ratio = 0.3, 0.8
    sc = _scene(f"mu = {mu}\nkt_ratio = {kt_ratio}\ndamping_value = 0.0")
    delta = 1e-3
    sim = _pair(sc, 1.0, 1.0, delta)
    sim.v[:] = 0.0
    sim.om[:] = [0.05, 0.05]  # v_t = -r0 om0 - r1 om1 at the contact: a steady tangential rate
    g_star = kt_ratio * E_STAR / 4.0
    sim.advance(1)
    t = sim.table
    row = int(np.flatnonzero(t.fn_el > 0)[0])
    assert t.sliding[row] == 0
    k_t = 8.0 * g_star * math.sqrt(0.5 * sim.contact_set().overlap[0])  # at the force's overlap
    assert t.hist[row, 0] != 0.0
    assert t.ft[row] == pytest.approx(-k_t * t.hist[row, 0], rel=1e-9)
    for _ in range(400):
        sim.advance(5)
        if t.sliding[row]:
            break
    assert t.sliding[row] == 1
    fn = t.fn[row]
    assert abs(t.ft[row]) == pytest.approx(mu * fn, rel=1e-12)
    k_now = 8.0 * g_star * math.sqrt(0.5 * sim.contact_set().overlap[0])
    assert t.hist[row, 0] == pytest.approx(-t.ft[row] / k_now, rel=1e-6)


def _gas(contact: str, dt: float = 2.0e-4, n_side: int = 8, seed: int = 7):
    """A gas of 64 disks (r in [0.9, 1.3]) with random velocities and spins in a fixed cell."""
    rng = np.random.Generator(np.random.PCG64(seed))
    g = (np.arange(n_side) + 0.5) * 3.0
    x = np.stack(np.meshgrid(g, g), axis=-1).reshape(-1, 2) + 0.3 * rng.random((n_side**2, 2))
    r = rng.uniform(0.9, 1.3, n_side**2)
    sc = _scene(contact, f"dt = {dt}", n=n_side**2, r_min=0.9)
    v = rng.normal(0.0, 1.0, (n_side**2, 2))
    return Simulation(sc, np.eye(2) * 3.0 * n_side, x, r, v, rng.normal(0.0, 1.0, n_side**2))


def _total(e):
    return (e["energy_elastic"] + e["energy_kinetic"] + e["dissipated_friction"]
            + e["dissipated_damping"])


def _residual(contact: str, dt: float, time: float = 4.0):
    """(kinetic + elastic + dissipated - initial) / initial after ``time``, and the energies."""
    sim = _gas(contact, dt)
    total0 = _total(sim.energies())
    sim.advance(int(round(time / dt)))
    e = sim.energies()
    assert sim.n_rebuilds > 1 and e["work_boundary"] == 0.0
    return (_total(e) - total0) / total0, {k: v / total0 for k, v in e.items()}


def test_energy_is_conserved_without_friction_and_damping():
    """Frictionless, undamped Hertz gas: elastic (2/5 F delta) + kinetic to 1e-6 over 2e4 steps."""
    res, e = _residual("mu = 0.0\ndamping_value = 0.0", 2.0e-4)
    assert e["dissipated_friction"] == 0.0 and e["dissipated_damping"] == 0.0
    assert abs(res) < 1e-6


def test_energy_balance_with_damping_closes_as_the_step_shrinks():
    """Damped, frictionless gas: the dashpots take about 65 % of the energy; the balance is off
    by the first-order error of the engine's dashpot bookkeeping (as for the linear law),
    below 1e-3 at dt = 5e-5 (about 800 steps a collision) and falling with dt."""
    coarse, e = _residual("mu = 0.0\ndamping_value = 0.3", 2.0e-4)
    fine, _ = _residual("mu = 0.0\ndamping_value = 0.3", 5.0e-5)
    assert e["dissipated_damping"] > 0.5
    assert abs(fine) < 1e-3
    assert abs(fine) < abs(coarse) / 3.0


def test_energy_balance_with_friction_to_the_mindlin_tolerance():
    """Frictional gas, undamped: friction takes about half the energy; the balance closes to
    6 % of the initial energy (measured 4.4-4.6 %), i.e. about a tenth of what friction took.
    That is the no-slip Mindlin spring itself, not the integration: its stiffness changes with
    the overlap while its elongation is held, which does the unaccounted work k_t' xi^2 / 2
    per unit overlap (stick and slide alike), so the residual does not fall with dt."""
    coarse, e = _residual("mu = 0.5\ndamping_value = 0.0", 2.0e-4)
    fine, e_fine = _residual("mu = 0.5\ndamping_value = 0.0", 5.0e-5)
    assert e["dissipated_friction"] > 0.3 and e["dissipated_damping"] == 0.0
    for res, en in ((coarse, e), (fine, e_fine)):
        assert abs(res) < 0.06
        assert abs(res) < 0.12 * en["dissipated_friction"]
    assert abs(fine) > 0.5 * abs(coarse)  # a property of the law, not of the step


@pytest.mark.parametrize("value", ['"hertz"', '"Hertz_Mindlin"', "1"])
def test_bad_law_is_a_one_line_error_naming_it_and_the_laws(value):
    with pytest.raises(InputError) as err:
        parse_scene(f"[contact]\nlaw = {value}\nkn = 1e5\n", source="s.toml")
    msg = str(err.value)
    assert "\n" not in msg
    assert "contact.law" in msg and "linear, hertz_mindlin" in msg
    assert value.strip('"') in msg


def test_bad_law_on_the_command_line_exits_2_with_one_line_and_no_file(tmp_path, capsys):
    from granfab.cli.main import main

    scene = tmp_path / "scene.toml"
    scene.write_text('[contact]\nlaw = "hertz"\nkn = 1e5\n')
    out = tmp_path / "out.h5"
    assert main(["dem", "run", str(scene), "-o", str(out), "--no-progress"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "contact.law" in err[0] and "linear, hertz_mindlin" in err[0]
    assert not out.exists()


def test_the_law_is_recorded_in_the_run_file_and_a_restart_is_exact(tmp_path):
    from granfab_dem.runner import contact_attrs

    sc = _scene("mu = 0.4\ndamping_value = 0.1")
    assert contact_attrs(sc)["contact_law"] == "hertz_mindlin"
    assert contact_attrs(parse_scene("[contact]\nkn = 1e5\n"))["contact_law"] == "linear"
    sim = _pair(sc, 1.0, 0.8, -1e-4, 1.0)
    sim.om[:] = [3.0, -1.0]
    sim.advance(500)
    arrays, attrs = sim.state_dict()
    again = Simulation.from_checkpoint(sc, arrays, attrs)
    sim.advance(2000)
    again.advance(2000)
    assert np.array_equal(sim.v, again.v) and np.array_equal(sim.table.hist, again.table.hist)


def test_a_hertz_scene_prepares_loads_and_records_its_law(tmp_path):
    """The 40-disk scene with law = "hertz_mindlin": preparation at p0 with the law's stiffness
    scale, drained biaxial loading with the servo on the contacts' tangent stiffnesses; the
    run file names the law, the lateral stress is held and the energy residual stays within a
    hundredth of the boundary work (measured 4e-3: the Mindlin spring, docs/dem.md)."""
    import h5py
    from granfab_dem.runner import run_scene

    text = tiny_scene(BIAXIAL_4E3).replace(
        "kappa = 1000.0\n", 'law = "hertz_mindlin"\nkn = 2.0e8\nmu = 0.5\n')
    out = tmp_path / "hertz.h5"
    sim, _ = run_scene(parse_scene(text, source="tiny hertz scene"), out)
    assert sim.law.name == "hertz_mindlin"
    with h5py.File(out, "r") as f:
        assert f.attrs["contact_law"] == "hertz_mindlin"
        s = f["series"]
        stress, work = s["stress"][()], s["work_boundary"][()]
        residual = s["energy_residual"][()]
        assert s["strain"][-1, 0] == pytest.approx(4e-3, rel=1e-2)
    assert stress[-1, 0] > 1.5 * stress[-1, 1]  # the axial stress rose
    assert np.abs(stress[1:, 1] / 1e5 - 1.0).max() < 0.02  # lateral stress held at p0
    assert work[-1] > 0 and np.abs(residual).max() < 1e-2 * work[-1]


def test_the_hertz_step_kernel_is_served_from_numba_s_cache_in_a_new_process():
    """The per-law step module is a file numba can cache (not a closure or dynamic global)."""
    _pair(_scene(), 1.0, 1.0, 1e-3).advance(1)  # compiled and cached here, if not before
    code = (
        "from test_dem_hertz_mindlin import _pair, _scene\n"
        "sim = _pair(_scene(), 1.0, 1.0, 1e-3)\n"
        "sim.advance(1)\n"
        "st = sim._step.advance.stats\n"
        "print(len(st.cache_hits), len(st.cache_misses), sim._step.__name__)\n"
    )
    env = dict(os.environ, PYTHONPATH=os.pathsep.join(
        [os.path.dirname(__file__), os.environ.get("PYTHONPATH", "")]))
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env,
                         check=True).stdout.split()
    hits, misses, name = int(out[0]), int(out[1]), out[2]
    assert name.startswith("granfab_dem_step_hertz_mindlin_")
    assert hits >= 1 and misses == 0
