"""DEM engine: contact law, integration, friction and history on tiny analytic systems."""

from __future__ import annotations

import numpy as np
import pytest
from _tiny_scene import disk_scene
from granfab_dem.contact import (
    DampingMode,
    FrictionCap,
    LinearParams,
    contact_duration,
    linear_coulomb,
    restitution_coefficient,
)
from granfab_dem.control import ControlProgram, Mode, Until
from granfab_dem.simulation import Simulation


def _scene(extra_contact: str = "", engine: str = "", r_min: float = 1.0, n: int = 2):
    return disk_scene(extra_contact, engine, n=n, r_min=r_min)


@pytest.mark.parametrize("mode,value", [("critical_fraction", 0.3), ("mass_rate", 100.0),
                                        ("critical_fraction", 0.0)])
def test_head_on_collision_restitution_and_duration(mode, value):
    """Two equal disks collide head-on: e and t_c of a damped linear spring, within 1 %."""
    sc = _scene(f'mu = 0.0\ndamping = "{mode}"\ndamping_value = {value}\nlimit_damping = false',
                "dt_safety = 0.002")
    x = np.array([[5.0, 10.0], [7.001, 10.0]])
    v = np.array([[1.0, 0.0], [-1.0, 0.0]])
    sim = Simulation(sc, np.eye(2) * 20.0, x, [1.0, 1.0], v)
    touch = end = None
    for _ in range(20000):
        sim.advance(1)
        n = sim.contact_set().n
        if n and touch is None:
            touch = sim.time
        if touch is not None and n == 0:
            end = sim.time
            break
    assert touch is not None and end is not None
    m_eff = np.pi / 2.0
    dm = DampingMode.CRITICAL_FRACTION if mode == "critical_fraction" else DampingMode.MASS_RATE
    e = (sim.v[1, 0] - sim.v[0, 0]) / 2.0
    assert e == pytest.approx(restitution_coefficient(dm, value, 1e5, m_eff), rel=1e-2)
    assert end - touch == pytest.approx(contact_duration(dm, value, 1e5, m_eff), rel=1e-2)
    # momentum is conserved exactly by the pair forces
    assert abs(sim.v[0, 0] + sim.v[1, 0]) < 1e-12


def test_energy_conserved_without_friction_and_damping():
    """Frictionless, undamped disks in a fixed cell: total energy to 1e-6 over 1e4 steps."""
    rng = np.random.Generator(np.random.PCG64(7))
    g = (np.arange(8) + 0.5) * 3.0
    x = np.stack(np.meshgrid(g, g), axis=-1).reshape(-1, 2) + 0.3 * rng.random((64, 2))
    r = rng.uniform(0.9, 1.3, 64)
    sc = _scene("mu = 0.0\ndamping_value = 0.0", "dt_safety = 0.01", r_min=0.9, n=64)
    v = rng.normal(0.0, 1.0, (64, 2))
    sim = Simulation(sc, np.eye(2) * 24.0, x, r, v, rng.normal(0.0, 1.0, 64))
    e0 = sim.energies()
    total0 = e0["energy_elastic"] + e0["energy_kinetic"]
    sim.advance(10_000)
    e1 = sim.energies()
    assert sim.n_rebuilds > 1  # the gas moved through several neighbour lists
    assert e1["dissipated_damping"] == 0.0 and e1["dissipated_friction"] == 0.0
    drift = abs(e1["energy_elastic"] + e1["energy_kinetic"] - total0) / total0
    assert drift < 1e-6


def test_coulomb_kernel_saturates_and_slips():
    """The law caps |f_t| at mu f_n, keeps xi = -f_t/k_t and reports the plastic slip."""
    params = tuple(LinearParams.make(1e5, 5e4, 0.5, True))
    xi = 0.0
    total_slip = 0.0
    dt, vt = 1e-4, 1e-2
    for _ in range(1000):
        f_el, f_n, f_t, xi, sliding, slip = linear_coulomb(params, 1e-3, 0.0, vt, xi, dt, 0.0)
        total_slip += slip
    assert f_n == pytest.approx(100.0)
    assert f_t == pytest.approx(-0.5 * f_n)
    assert sliding and xi == pytest.approx(0.5 * f_n / 5e4)
    assert total_slip + xi == pytest.approx(1000 * vt * dt)


@pytest.mark.parametrize("cap,bound", [("positive", 0.0), ("absolute", 450.0)])
def test_coulomb_cap_of_a_pulling_dashpot(cap, bound):
    """A separating pair whose dashpot outweighs the spring (f_n = 100 - 1000 < 0): the
    "positive" cap leaves no friction, the "absolute" one caps |f_t| at mu |f_n|."""
    params = tuple(LinearParams.make(1e5, 5e4, 0.5, False, FrictionCap[cap.upper()]))
    f_el, f_n, f_t, xi, sliding, slip = linear_coulomb(params, 1e-3, 10.0, 1.0, 0.0, 1.0, 100.0)
    assert f_el == pytest.approx(100.0) and f_n == pytest.approx(-900.0)
    assert sliding and abs(f_t) == pytest.approx(bound) and f_t <= 0.0
    assert xi == pytest.approx(-f_t / 5e4) and slip == pytest.approx(1.0 - xi)
    # below the cap the spring is elastic in both modes
    f_el, f_n, f_t, xi, sliding, slip = linear_coulomb(params, 1e-3, 0.0, 1e-4, 0.0, 1.0, 100.0)
    assert not sliding and f_t == pytest.approx(-5.0) and slip == 0.0


def _column(shift_x: float = 0.0, vx: float = 0.0, contact: str = ""):
    """Two disks stacked in y with a periodic image above: a block that can only slide."""
    sc = _scene("mu = 0.4\nkt_ratio = 0.5\ndamping_value = 0.2\n" + contact, "dt_safety = 0.05")
    r = 1.0
    gap = 2 * r - 0.01
    H = np.array([[10.0, 0.0], [0.0, 2 * gap]])
    x = np.array([[2.0 + shift_x, 0.5], [2.0 + shift_x, 0.5 + gap]])
    v = np.array([[vx, 0.0], [vx, 0.0]])
    sim = Simulation(sc, H, x, [r, r], v)
    sim.inv_I[:] = 0.0  # no rotation: the block must slide
    return sim


def _shear(sim, rate: float, sigma_yy: float | None = None):
    """Shear at a tensor shear rate; hold sigma_yy (servo) if given, else fix the cell height."""
    mode_yy = Mode.STRAIN_RATE if sigma_yy is None else Mode.STRESS
    prog = ControlProgram((Mode.STRAIN_RATE, mode_yy, Mode.STRAIN_RATE),
                          (0.0, 0.0 if sigma_yy is None else sigma_yy, rate), Until())
    sim.set_program(prog, 1.0)


def test_block_slides_at_the_coulomb_limit():
    """Sheared stacked disks (rotation locked) at held normal stress: first elastic, then every
    contact at |f_t| = mu f_n, and the friction work equals |f_t| times the plastic slip."""
    sim = _column()
    _shear(sim, -2e-2, sigma_yy=100.0)
    sim.advance(200)
    cs = sim.contact_set()
    assert cs.n == 2 and not cs.sliding.any()
    sim.advance(10_000)
    sim.mark_output()
    d0 = sim.energies()["dissipated_friction"]
    sim.advance(2_000)
    cs = sim.contact_set()
    assert cs.n == 2 and cs.sliding.all()
    assert np.abs(cs.ft) == pytest.approx(0.4 * cs.fn, rel=1e-9)
    assert sim.stress()[1] == pytest.approx(100.0, rel=1e-3)
    d1 = sim.energies()["dissipated_friction"]
    assert np.all(cs.slip > 0)
    assert d1 - d0 == pytest.approx(float(np.sum(np.abs(cs.ft) * cs.slip)), rel=1e-2)


def test_peculiar_kinematics_leaves_the_affine_motion_out_of_the_contact_law():
    """The stacked disks at rest in a cell sheared at fixed height: the affine motion of the
    branch (0, h) is purely tangential, L branch = (-rate h, 0). With "total" kinematics the
    springs load by exactly that after one step and keep growing; with "peculiar" ones they
    never see it: no tangential force, the disks stay at rest, while the overlap (from the
    positions) follows the same cell."""
    rate = -2e-3
    sims = {}
    for kin in ("total", "peculiar"):
        sim = _column(contact=f'relative_velocity = "{kin}"')
        _shear(sim, rate)
        sim.advance(1)
        sims[kin] = sim
    sim = sims["total"]
    cs = sim.contact_set()
    L = sim.Hdot @ np.linalg.inv(sim.H - 0.5 * sim.dt * sim.Hdot)  # at mid-step
    tangent = np.stack([-cs.normal[:, 1], cs.normal[:, 0]], axis=1)
    xi_affine = sim.dt * np.einsum("ij,ij->i", cs.branch @ L.T, tangent)
    assert np.all(np.abs(xi_affine) > 0)
    assert sim.table.hist[sim.table.fn_el > 0, 0] == pytest.approx(xi_affine, rel=1e-6)
    assert np.all(sims["peculiar"].table.hist == 0.0)
    for sim in sims.values():
        sim.advance(2999)
    tot, pec = sims["total"].contact_set(), sims["peculiar"].contact_set()
    assert np.array_equal(sims["total"].H, sims["peculiar"].H)
    kt = sims["total"].kt
    assert tot.n == pec.n == 2 and np.all(np.abs(tot.ft) > 0.5 * kt * np.abs(xi_affine) * 3000)
    assert np.all(pec.ft == 0.0) and np.all(sims["peculiar"].v == 0.0)
    assert pec.fn == pytest.approx(tot.fn, rel=1e-2)


def test_history_survives_rebuilds_and_periodic_wraps():
    """A sheared column, at rest and drifting through the periodic boundary, has the same
    tangential history: translation invariance through images, history carried by key."""
    ref = _column()
    moving = _column(shift_x=0.0, vx=40.0)  # crosses the 10-wide cell several times
    for sim in (ref, moving):
        _shear(sim, -2e-3)
    keys0 = moving.contact_set().key.copy()
    ref.advance(3000)
    moving.advance(3000)
    assert moving.n_rebuilds > 5
    assert np.any(moving.w != 0)  # particles really wrapped
    a, b = ref.contact_set(), moving.contact_set()
    assert np.array_equal(b.key, keys0)  # stable keys across wraps and rebuilds
    assert not b.sliding.any() and np.all(np.abs(b.ft) > 0)
    assert b.ft == pytest.approx(a.ft, rel=1e-9, abs=1e-12)
    assert b.fn == pytest.approx(a.fn, rel=1e-9)
    moving.rebuild()  # an explicit rebuild keeps the springs
    c = moving.contact_set()
    assert np.array_equal(c.ft, b.ft)
