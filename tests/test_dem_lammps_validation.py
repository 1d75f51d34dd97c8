"""The engine against LAMMPS on the same 4000-disk packing (dem/validation/lammps_biaxial_n4000).

With LAMMPS's conventions (relative velocity without the affine part, Coulomb cap on |f_n|,
engineering strain, axes swapped on import) the engine follows LAMMPS's drained biaxial curve
row by row: Z within 0.03 and q/p within 0.01 at every LAMMPS row up to the strain the run
reaches. The run stops at eps_a = 1e-3 (about 7100 steps, 5 s on one core; the full case to
1e-2 with its rms criteria is ``benchmarks/lammps_validation.py``). With the engine's own
"total" kinematics the same packing is stiffer early: q/p above LAMMPS's by more than the
tolerance.
"""

from __future__ import annotations

import math
import warnings
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
from granfab_dem.health import HealthWarning
from granfab_dem.runfile import open_run
from granfab_dem.runner import run_scene
from granfab_dem.scene import load_scene

from granfab.compare.peer import compare_curves, read_peer_curve, run_curve

CASE = Path(__file__).resolve().parents[1] / "dem" / "validation" / "lammps_biaxial_n4000"
END = 1e-3  # engineering axial strain the test runs to


def _run(tmp_path, relative_velocity: str):
    scene = load_scene(CASE / "scene.toml")
    scene = replace(scene, contact=replace(scene.contact, relative_velocity=relative_velocity),
                    loading=replace(scene.loading, axial_strain=-math.log(1.0 - END)))
    out = tmp_path / f"{relative_velocity}.h5"
    run_scene(scene, out)
    return out


def _compare(out):
    peer = read_peer_curve(CASE / "lammps_biaxial.csv")
    return compare_curves(run_curve(out, "engineering"), peer, ["Z", "q_over_p"])


@pytest.fixture(scope="module")
def peculiar(tmp_path_factory):
    """The peculiar run; its energy balance cannot close (docs/dem.md §1), so the health check
    must stay silent about it."""
    with warnings.catch_warnings():
        warnings.simplefilter("error", HealthWarning)
        return _run(tmp_path_factory.mktemp("lammps"), "peculiar")


def test_the_case_is_lammps_conventions():
    scene = load_scene(CASE / "scene.toml")
    c = scene.contact
    assert (c.relative_velocity, c.friction_cap, c.limit_damping) == ("peculiar", "absolute",
                                                                      False)
    assert (c.kn, c.kt_ratio, c.mu, c.damping, c.damping_value) == (1e5, 0.5, 0.5, "mass_rate",
                                                                    200.0)
    assert scene.engine.dt == pytest.approx(0.2 * math.sqrt(math.pi * 0.25 / 1e5), rel=1e-15)
    assert 1.0 - math.exp(-scene.loading.axial_strain) == pytest.approx(1e-2, rel=1e-12)


def test_peculiar_kinematics_follows_lammps_row_by_row(peculiar):
    with open_run(peculiar) as r:
        assert r.attrs["contact_relative_velocity"] == "peculiar"
        assert r.attrs["contact_friction_cap"] == "absolute"
        eng = r.series("strain_engineering")[:, 0]
        residual = r.series("energy_residual")[-1] / r.series("work_boundary")[-1]
    assert eng[-1] == pytest.approx(END, rel=1e-3)
    # the affine shear of the contacts is booked nowhere: about 12 % of the work at 1e-3
    assert -0.2 < residual < -0.05
    cmp = _compare(peculiar)
    assert cmp.strain.size >= 14 and cmp.strain[-1] > 0.95 * END  # LAMMPS rows to 9.8e-4
    assert np.max(np.abs(cmp.difference("Z"))) < 0.03
    assert np.max(np.abs(cmp.difference("q_over_p"))) < 0.01
    assert cmp.peer["Z"][-1] < cmp.peer["Z"][0] - 0.6  # the comparison spans the Z drop


def test_total_kinematics_is_stiffer_than_lammps_early(tmp_path, peculiar):
    total = _compare(_run(tmp_path, "total"))
    pec = _compare(peculiar)
    early = total.strain <= 5e-4
    assert np.all(total.difference("q_over_p")[1:][early[1:]] > 0.01)
    assert np.all(total.run["q_over_p"][1:] > pec.run["q_over_p"][1:])
