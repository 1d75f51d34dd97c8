"""Many material points at once equal the single-point driver point by point, bitwise."""

import numpy as np
import pytest
from _driver_laws import ToyLaw

from granfab.driver import drive, paths

LAW = ToyLaw()
INITIAL = {"stress": [1.0e5, 1.0e5, 0.0], "Z": 4.0, "a_c": 0.0, "x": 0.5}


@pytest.mark.parametrize("method", ["rk4", "adaptive", "backward_euler"])
def test_sweep_equals_single_points_bitwise(method):
    path = paths.drained_biaxial(5e-3, 20, stop={"eta_above": 0.08})
    sweep = {"alpha": np.linspace(10.0, 80.0, 5), "Z": np.linspace(3.6, 4.4, 5),
             "K0": np.linspace(0.5e7, 2e7, 5)}
    many = drive(LAW, path, method, points=sweep, initial=INITIAL, record="all")
    assert many.y.shape[0] == 5 and many.success
    for k in range(5):
        one = drive(LAW, path, method,
                    params={"alpha": sweep["alpha"][k], "K0": sweep["K0"][k]},
                    initial=INITIAL | {"Z": sweep["Z"][k]})
        rows = many.extra["n_rows"][k]
        assert len(one.y) == rows
        assert np.array_equal(one.y, many.y[k, :rows]), k
        assert np.array_equal(one.n_rhs, many.n_rhs[k, :rows])
        # the stop event was located on the point's own path
        assert one.series()["eta"][-1] == pytest.approx(0.08, rel=1e-10)
    assert len(set(many.extra["n_rows"].tolist())) > 1
    # the points really differ, and the final-only record holds the same end states
    assert len({float(v) for v in many.final[:, 6]}) == 5
    final = drive(LAW, path, method, points=sweep, initial=INITIAL)
    assert final.y.shape[1] == 2 and np.array_equal(final.final, many.final)


def test_a_failing_point_does_not_stop_the_others():
    sweep = {"alpha": np.array([10.0, 5000.0, 20.0])}
    res = drive(LAW, paths.drained_biaxial(1e-2, 10), "forward_euler", points=sweep,
                initial=INITIAL, max_cutbacks=0, check=False)
    assert list(res.status) == [0, 2, 0]
    assert "1 of 3 points failed" in res.message and res.extra["failed_point"] == 1
