"""Model-vs-DEM error metrics on curves with known answers."""

import numpy as np
import pytest

from granfab.compare.metrics import (
    change_error_measures,
    change_errors,
    derived_series,
    path_errors,
)
from granfab.errors import InputError


def _series(eps, Z, a_c):
    strain = np.zeros((eps.size, 3))
    strain[:, 0] = eps
    stress = np.zeros((eps.size, 3))
    stress[:, 0] = 1.0 + 100 * eps
    stress[:, 1] = 1.0
    return {"strain": strain, "stress": stress, "Z": Z, "a_c": a_c}


def test_identical_curves_have_zero_error_and_a_scaled_model_the_scale_error():
    eps = np.linspace(0, 1e-3, 51)
    dem = _series(eps, 4.0 - 300 * eps, 200 * eps)
    e0 = change_errors(dem, dem, at=[5e-4, 1e-3])
    assert e0["Z"]["0.0005"] == 0.0 and e0["a_c"]["0.001"] == 0.0
    model = _series(eps[::5], 4.0 - 1.2 * 300 * eps[::5], 0.9 * 200 * eps[::5])
    e = change_errors(dem, model, at=[1e-3])
    assert e["Z"]["0.001"] == pytest.approx(0.2, rel=1e-9)
    assert e["a_c"]["0.001"] == pytest.approx(-0.1, rel=1e-9)
    pe = path_errors(dem, model, quantities=("Z",))
    assert 0.0 < pe["Z"] < 0.2


def test_points_outside_the_common_range_are_nan_and_missing_names_are_input_errors():
    eps = np.linspace(0, 1e-3, 11)
    dem = _series(eps, 4 - eps, eps)
    model = _series(eps / 2, 4 - eps / 2, eps / 2)
    assert np.isnan(change_errors(dem, model, at=[9e-4])["Z"]["0.0009"])
    with pytest.raises(InputError, match="theta_n"):
        change_errors(dem, model, at=[1e-4], quantities=("theta_n",))


def test_derived_eta_is_q_over_p():
    eps = np.linspace(0, 1e-3, 3)
    d = derived_series(_series(eps, eps, eps))
    s = d["stress"]
    assert np.allclose(d["eta"], 0.5 * (s[:, 0] - s[:, 1]) / (0.5 * (s[:, 0] + s[:, 1])))


def _wave(eps, shift):
    """Z that rises and comes back to its start at eps = 1e-3 (DEM change there ~ 0)."""
    return 4.0 + 0.1 * np.sin(2 * np.pi * eps / 1e-3) + shift * eps


def test_errors_stay_meaningful_where_the_dem_change_is_near_zero():
    eps = np.linspace(0, 1e-3, 201)
    dem = _series(eps, _wave(eps, 0.0), 200 * eps)
    model = _series(eps, _wave(eps, 10.0), 200 * eps)  # 0.01 more Z change at 1e-3
    m = change_error_measures(dem, model, at=[1e-3], quantities=("Z",))["Z"]
    dem_change = _wave(np.array([1e-3]), 0.0)[0] - 4.0
    assert abs(dem_change) < 1e-15
    rel = m["relative"]["0.001"]
    assert np.isnan(rel) or abs(rel) > 1e10  # the relative error says nothing here
    assert m["absolute"]["0.001"] == pytest.approx(0.01, rel=1e-9)
    span = _wave(eps, 0.0).max() - _wave(eps, 0.0).min()
    assert span == pytest.approx(0.2, rel=1e-3)
    assert m["of_range"]["0.001"] == pytest.approx(0.01 / span, rel=1e-9)
    np.testing.assert_equal(change_errors(dem, model, at=[1e-3], quantities=("Z",))["Z"],
                            m["relative"])


def _write_drive(path, series):
    """A minimal granfab.drive/1 file holding ``series`` (what read_drive needs)."""
    import json

    import h5py

    k = series["Z"].size
    full = dict(series, p=np.ones(k), q=np.zeros(k), n_steps=np.ones(k),
                n_rhs=np.ones(k), err_est=np.zeros(k))
    with h5py.File(path, "w") as f:
        f.attrs.update({"schema": "granfab.drive/1", "law": "synthetic", "integrator": "rk4",
                        "model_card": "", "path": "", "status": 0, "message": "ok",
                        "state_names": json.dumps(["Z", "a_c"])})
        for name, v in full.items():
            f.create_dataset(f"series/{name}", data=v)
        f.create_dataset("state/y", data=np.zeros((k, 2)))
        f.create_dataset("state/params", data=np.zeros(1))


def test_compare_prints_and_writes_all_three_errors(tmp_path, capsys):
    import json

    from granfab_dem.runfile import RunWriter

    from granfab.cli.main import main

    eps = np.linspace(0, 1e-3, 101)
    dem = _series(eps, _wave(eps, 0.0), 200 * eps)
    run = tmp_path / "run.h5"
    with RunWriter(run, scene_text="# synthetic", seed=0) as w:
        for k in range(eps.size):
            w.append({key: dem[key][k] for key in ("strain", "stress", "Z", "a_c")})
    drive = tmp_path / "model.h5"
    _write_drive(drive, _series(eps, _wave(eps, 10.0), 200 * eps))
    fig = tmp_path / "fig.png"
    assert main(["compare", str(run), str(drive), "-o", str(fig)]) == 0
    lines = capsys.readouterr().out.splitlines()
    header = lines[0].split("  ")
    assert [h.strip() for h in header if h.strip()] == [
        "drive", "quantity", "eps_a", "rel. error", "abs. error", "error / range", "path error"]
    row = next(ln for ln in lines if " Z " in f" {ln} " and ln.split()[3] == "0.001")
    assert row.split()[5:7] == ["0.01", "0.05"]
    assert main(["compare", str(run), str(drive), "-o", str(fig), "--json"]) == 0
    out = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    m = out["metrics"]["synthetic (model)"]
    assert m["change_error_absolute"]["Z"]["0.001"] == pytest.approx(0.01, rel=1e-6)
    assert m["change_error_of_range"]["Z"]["0.001"] == pytest.approx(0.05, rel=1e-3)
