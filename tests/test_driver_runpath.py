"""A path read from a DEM run file: its measured axial strain and lateral stress are imposed,
and a law consistent with the 'measurement' gives back the measured lateral strain."""

import numpy as np
import pytest
from granfab_dem.runfile import RunWriter

from granfab.driver import drive
from granfab.driver.paths import path_from_run, resolve_path

K, G = 1.0e6, 4.0e5


def _write_run(path, K_rows=12):
    # a 'measured' drained path of a linear elastic sample: sigma_yy wanders, eps_xx grows
    exx = np.linspace(0.0, 1e-3, K_rows)
    syy = 1e5 + 2e3 * np.sin(np.linspace(0, 3, K_rows))
    # lateral strain from sigma_yy - sigma_yy0 = (K - G) exx + (K + G) eyy
    eyy = ((syy - syy[0]) - (K - G) * exx) / (K + G)
    sxx = 1.2e5 + (K + G) * exx + (K - G) * eyy
    strain = np.stack([exx, eyy, np.zeros(K_rows)], axis=1)
    stress = np.stack([sxx, syy, np.zeros(K_rows)], axis=1)
    with RunWriter(path, scene_text="# synthetic", seed=1) as w:
        for k in range(K_rows):
            w.append({"strain": strain[k], "stress": stress[k], "time": float(k)})
    return strain, stress


def test_measured_path_is_followed_and_reproduced(tmp_path):
    run = tmp_path / "run.h5"
    strain, stress = _write_run(run)
    lp = resolve_path(run)  # by HDF5 signature
    assert len(lp.segments) == len(strain) - 1
    assert lp.segments[0].control("xx").kind.value == "strain"
    assert lp.segments[0].control("yy").kind.value == "stress"
    r = drive("frozen", run, "rk4", params={"K": K, "G": G},
              initial={"stress": stress[0].tolist()})
    np.testing.assert_allclose(r.y[:, 0:3], strain, atol=1e-14)
    np.testing.assert_allclose(r.y[:, 3:6], stress, rtol=1e-11)


def test_measured_mode_imposes_both(tmp_path):
    run = tmp_path / "run.h5"
    strain, stress = _write_run(run)
    lp = path_from_run(run, controls="measured")
    assert lp.segments[0].given_stress == pytest.approx(tuple(stress[1]))
    r = drive("frozen", lp, "heun", initial={"stress": stress[0].tolist()})
    np.testing.assert_allclose(r.y[:, 3:6], stress, rtol=1e-12)
