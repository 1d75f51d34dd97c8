"""Many material points at once equal the single-point driver point by point, bitwise."""

import numpy as np
import pytest
from _driver_laws import ToyLaw

from granfab.driver import drive, paths

LAW = ToyLaw()
INITIAL = {"stress": [1.0e5, 1.0e5, 0.0], "Z": 4.0, "a_c": 0.0, "x": 0.5}


@pytest.mark.parametrize("method", ["rk4", "adaptive", "adaptive_dense", "backward_euler"])
def test_sweep_equals_single_points_bitwise(method):
    opts = {"dense_output": True} if method == "adaptive_dense" else {}
    method = method.replace("_dense", "")
    path = paths.drained_biaxial(5e-3, 20, stop={"eta_above": 0.08})
    sweep = {"alpha": np.linspace(10.0, 80.0, 5), "Z": np.linspace(3.6, 4.4, 5),
             "K0": np.linspace(0.5e7, 2e7, 5)}
    many = drive(LAW, path, method, points=sweep, initial=INITIAL, record="all", **opts)
    assert many.y.shape[0] == 5 and many.success
    for k in range(5):
        one = drive(LAW, path, method,
                    params={"alpha": sweep["alpha"][k], "K0": sweep["K0"][k]},
                    initial=INITIAL | {"Z": sweep["Z"][k]}, **opts)
        rows = many.extra["n_rows"][k]
        assert len(one.y) == rows
        assert np.array_equal(one.y, many.y[k, :rows]), k
        assert np.array_equal(one.n_rhs, many.n_rhs[k, :rows])
        # the stop event was located on the point's own path
        assert one.series()["eta"][-1] == pytest.approx(0.08, rel=1e-10)
    assert len(set(many.extra["n_rows"].tolist())) > 1
    # the points really differ, and the final-only record holds the same end states
    assert len({float(v) for v in many.final[:, 6]}) == 5
    final = drive(LAW, path, method, points=sweep, initial=INITIAL, **opts)
    assert final.y.shape[1] == 2 and np.array_equal(final.final, many.final)


def test_a_failing_point_does_not_stop_the_others():
    sweep = {"alpha": np.array([10.0, 5000.0, 20.0])}
    res = drive(LAW, paths.drained_biaxial(1e-2, 10), "forward_euler", points=sweep,
                initial=INITIAL, max_cutbacks=0, check=False)
    assert list(res.status) == [0, 2, 0]
    assert "1 of 3 points failed" in res.message and res.extra["failed_point"] == 1


def test_a_sweep_is_written_to_a_drive_file_with_p_k_arrays(tmp_path):
    from granfab.io import read_drive, write_drive

    sweep = {"K0": np.array([0.8e7, 1.2e7, 1.6e7])}
    res = drive(LAW, paths.drained_biaxial(1e-3, 5), "rk4", points=sweep, initial=INITIAL,
                record="all")
    d = read_drive(write_drive(tmp_path / "sweep.h5", res))
    assert d.y.shape == (3, 6, LAW.n_state) and d.series["stress"].shape == (3, 6, 3)
    assert d.series["p"].shape == (3, 6) and int(d.attrs["n_points"]) == 3
    # stiffer points carry more axial stress for the same strain
    assert np.all(np.diff(d.series["stress"][:, -1, 0]) > 0)
