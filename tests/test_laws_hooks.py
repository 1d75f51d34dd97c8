"""What the law protocol declares so the core knows nothing of a plugin's internals: the
calibration hook (its fit range is the law's declared bounds), the law's own status codes,
periodic state variables and the flag word read through named constants."""

import dataclasses
import enum
import math
import re
from pathlib import Path

import numpy as np
import pytest
from _synthetic_runs import write_synthetic_run
from granfab_models.frozen import FrozenLaw
from granfab_models.loss_gain_2nd import LossGain2ndLaw

from granfab.compare.calibrate import calibrate, law_plan
from granfab.driver import drive
from granfab.driver.bounds import state_bounds
from granfab.driver.paths import drained_biaxial
from granfab.errors import InputError
from granfab.laws import EvolutionLaw, LawStatus, Variable, get_law

MODELS = Path(__file__).resolve().parents[1] / "models" / "granfab_models"
TRUE = {"P0": 0.6, "omega_n": 0.88, "rho_g": 3.0, "a_g": 0.0, "theta_g": 0.0, "chi_g": 1.7,
        "phi": 0.84, "lbar": 1.5, "R_mean": 0.75, "R2_mean": 0.5833, "K": 4.0e7, "G": 3.0e7}
INITIAL = {"stress": [1.0e5, 1.0e5, 0.0], "Z": 4.0, "a_c": 0.0, "theta_c": 0.0}


class _NarrowChi(LossGain2ndLaw):
    """loss_gain_2nd with chi_g declared in [0, 1.2]: below the value that made the run."""

    name = "loss_gain_2nd_narrow_chi"
    parameters = tuple(dataclasses.replace(p, upper=1.2) if p.name == "chi_g" else p
                       for p in LossGain2ndLaw.parameters)


@pytest.fixture(scope="module")
def dense_run(tmp_path_factory):
    law = get_law("loss_gain_2nd", pdf="linear", closure="omega_n", stiffness="direct")
    s = drive(law, drained_biaxial(axial_strain=4e-4, steps=40), params=TRUE,
              initial=INITIAL).series()
    radii = np.where(np.arange(10) % 2 == 0, np.sqrt(2 * 0.5833 - 0.75**2), 0.75)
    return write_synthetic_run(tmp_path_factory.mktemp("hooks") / "run.h5", s,
                               range(len(s["Z"])), TRUE, radii)


def test_the_fit_range_is_the_laws_declared_bounds(dense_run):
    cal = calibrate(dense_run, law=_NarrowChi, window=3e-4, skip=0.0)
    assert cal.law == "loss_gain_2nd_narrow_chi"
    assert cal.parameters["chi_g"] == pytest.approx(1.2, rel=1e-6)
    assert any("chi_g = 1.2 is at its upper bound 1.2" in w for w in cal.warnings)


def test_the_plan_is_the_laws():
    assert law_plan("frozen") is None  # no hook
    assert law_plan("loss_only") is None  # an ablation lacks the gains the fit needs
    assert law_plan("not_a_law") is None
    stress_driven = law_plan("loss_gain_2nd")
    assert stress_driven.fitted == ("P0", "chi_g") and stress_driven.window == 2e-4
    assert "bins" not in stress_driven.options and law_plan("loss_gain").options["bins"] == 72
    plastic = law_plan("loss_gain_plastic_2nd", plastic_options={"plastic_form": "linear"})
    assert plastic.fitted == ("P0", "chi_g", "beta") and plastic.window == 1e-3
    assert plastic.options["plastic_form"] == "linear"
    with pytest.raises(InputError, match=r"colour = 3: not a calibration setting"):
        law_plan("loss_gain_plastic", colour=3)
    with pytest.raises(InputError, match=r"z_cs = -1\.0: must be a positive number"):
        law_plan("loss_gain_plastic_2nd", z_cs=-1.0)


def test_a_law_names_its_own_status_codes():
    assert {m.name for m in LawStatus} == {"OK", "FIXED_POINT_NOT_CONVERGED", "NON_FINITE",
                                           "INVALID_STATE"}
    assert get_law("loss_gain_2nd").status_name(9) == "normal force not positive"
    assert get_law("loss_gain_cs").status_name(10) == "elastoplastic instability"
    assert get_law("frozen").status_name(9) == "unknown status 9"
    assert get_law("frozen").status_name(6) == "non finite"
    assert "normal force not positive" in get_law("loss_gain").explain(
        9, get_law("loss_gain").pack_parameters(), np.full(6 + 72, np.nan), np.zeros(3))


def test_a_status_code_taken_twice_is_refused_when_the_class_is_made():
    class Clash(enum.IntEnum):
        MY_FAILURE = int(LawStatus.NON_FINITE)

    with pytest.raises(TypeError, match="MY_FAILURE = 6 is already NON_FINITE"):
        type("ClashingLaw", (FrozenLaw,), {"name": "clashing", "status_codes": (Clash,)})


class _BoundedAngle(FrozenLaw):
    """frozen with its angle declared as an ordinary (non-periodic) variable."""

    name = "frozen_bounded_angle"
    _state_variables = (*FrozenLaw._state_variables[:2],
                        dataclasses.replace(FrozenLaw._state_variables[2], periodic=False))


def test_only_a_variable_declared_periodic_is_left_free():
    lo, hi = state_bounds(get_law("frozen"))
    assert (lo[6], hi[7]) == (0.0, 1.0)  # Z >= 0, a_c <= 1
    assert (lo[8], hi[8]) == (-math.inf, math.inf)  # theta_c wraps
    lo, hi = state_bounds(_BoundedAngle())
    assert (lo[8], hi[8]) == (0.0, math.pi)  # the name alone no longer frees it
    assert isinstance(_BoundedAngle(), EvolutionLaw) and not Variable("theta_x").periodic


def test_kernels_read_the_flag_word_through_named_constants():
    raw = re.compile(r"(flags|T_FLAGS\]\))\s*&\s*\d")
    hits = [f"{p.name}: {line.strip()}" for p in sorted(MODELS.glob("*.py"))
            for line in p.read_text().splitlines() if raw.search(line)]
    assert hits == []


def test_a_sweep_sets_a_composed_laws_parameter_in_its_own_slot():
    """beta sits after the family's whole vector: a sweep over it must write that slot (the
    declaration order would put it on the family's option tail)."""
    law = get_law("loss_gain_plastic_2nd", pdf="linear")
    card = {"P0": 0.6, "rho_g": 2.0, "Z_cs": 3.0, "G0": 1.0e8}
    path = drained_biaxial(2e-3, 30)
    sweep = drive(law, path, "rk4", params=card, initial=INITIAL,
                  points={"beta": np.array([0.0, 2000.0])}, record="final")
    for k, beta in enumerate((0.0, 2000.0)):
        one = drive(law, path, "rk4", params=dict(card, beta=beta), initial=INITIAL)
        assert np.array_equal(sweep.final[k], one.y[-1])
    assert sweep.final[1, 6] < sweep.final[0, 6] - 0.1
