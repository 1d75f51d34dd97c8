"""One unit table: the units a run file stores are the units the glossary labels plots with
(dimensionless is "1" in both), and every glossary quantity has its unit in the engine's table."""

from __future__ import annotations

import numpy as np
from granfab_dem.runfile import RunWriter, open_run
from granfab_dem.units import DIMENSIONLESS

from granfab.glossary import GLOSSARY, quantity


def test_a_run_file_and_the_glossary_give_the_same_units(tmp_path):
    path = tmp_path / "run.h5"
    names = ("strain", "stress", "p", "Z", "a_c", "theta_c", "solid_fraction")
    with RunWriter(path, scene_text="# units", seed=0) as w:
        w.append({"strain": np.zeros(3), "stress": np.ones(3), "p": 1.0, "Z": 4.0, "a_c": 0.1,
                  "theta_c": 0.2, "solid_fraction": 0.8})
        w.close("complete", "")
    with open_run(path) as run:
        stored = {name: run.units(name) for name in names}
    assert stored == {name: quantity(name).unit for name in names}
    assert stored["Z"] == DIMENSIONLESS and stored["p"] == "Pa" and stored["theta_c"] == "rad"


def test_axis_labels_show_units_but_not_the_dimensionless_one():
    assert quantity("p").axis_label == "$p$ [Pa]"
    assert quantity("theta_c").axis_label.endswith("[rad]")
    assert "[" not in quantity("Z").axis_label and "[" not in quantity("eta").axis_label
    assert all(q.unit in (DIMENSIONLESS, "Pa", "rad") for q in GLOSSARY.values())
