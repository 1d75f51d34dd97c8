"""The DEM follows the stop events of a load path, as the driver does (one format, two worlds)."""

from pathlib import Path

import numpy as np
import pytest
from granfab_dem.runfile import open_run

from granfab.cli.main import main

SCENE = Path(__file__).resolve().parents[1] / "dem" / "scenes" / "demo_quick.toml"
PATH = """schema = "granfab.path/1"
name = "drained biaxial to a stress ratio"

[[segment]]
name = "shear"
xx = {{ strain_increment = 1.0e-3 }}
yy = "hold"
xy = "fix"
increment = 1.0e-5
stop = {{ {stop} }}
on_stop = "end"

[[segment]]
name = "after the stop"
xx = {{ strain_increment = 1.0e-3 }}
yy = "hold"
xy = "fix"
increment = 1.0e-5
"""


def test_a_stress_ratio_stop_ends_the_path_at_the_first_output_past_it(tmp_path):
    path = tmp_path / "path.toml"
    path.write_text(PATH.format(stop="eta_above = 0.2"))
    out = tmp_path / "run.h5"
    assert main(["dem", "run", str(SCENE), "--path", str(path), "-o", str(out),
                 "--no-progress"]) == 0
    with open_run(out) as run:
        eta = np.asarray(run.series("q")) / np.asarray(run.series("p"))
        eps = np.asarray(run.series("strain"))[:, 0]
    assert eta[-1] >= 0.2 > eta[-2]  # stopped at the first output point past the event
    assert eps[-1] < 1e-3  # neither the first segment's end nor the second segment was reached


def test_a_stop_quantity_the_dem_does_not_measure_is_bad_input(tmp_path, capsys):
    path = tmp_path / "path.toml"
    path.write_text(PATH.format(stop="theta_c_above = 1.0"))
    out = tmp_path / "run.h5"
    assert main(["dem", "run", str(SCENE), "--path", str(path), "-o", str(out)]) == 2
    err = capsys.readouterr().err
    assert "theta_c_above" in err and "not measured by the DEM" in err
    assert not out.exists()


@pytest.mark.parametrize("quantity", ["eta", "stress_yy", "strain_xx", "Z", "a_c"])
def test_stop_values_are_read_from_the_run_file_names(quantity):
    from granfab_dem.control import Until, stop_reached, stop_value

    row = {"p": 2.0, "q": 1.0, "stress": np.array([3.0, 1.0, 0.0]),
           "strain": np.array([1e-3, -2e-4, 0.0]), "Z": 3.5, "a_c": 0.2}
    v = stop_value(quantity, row)
    assert stop_reached(Until(events=((quantity, 1, v),)), row)
    assert not stop_reached(Until(events=((quantity, 1, v + 1e-9),)), row)
    assert stop_reached(Until(events=((quantity, -1, v),)), row)
