"""granfab ensemble: K seeds of one scene, each the same run as ``granfab dem run --seed``, their
series stacked with NaN padding and nan-aware statistics; bad input exits 2 before anything
is written."""

from __future__ import annotations

import importlib.util
import json

import numpy as np
import pytest
from granfab_dem.runfile import open_run

from granfab.cli.main import main
from granfab.ensemble import _statistics, read_ensemble, samples_folder

SCENE = """
name = "tiny ensemble"
seed = 5
[particles]
n = 80
r_min = 0.5e-3
r_max = 1.0e-3
[contact]
kappa = 1.0e3
mu = 0.5
[prepare]
pressure = 1.0e5
mu = 0.0
[loading]
type = "drained_biaxial"
axial_strain = 5.0e-4
inertial_number = 1.0e-3
[output]
linear_above = 1.0e-4
linear_step = 1.0e-4
snapshots = [0]
"""


@pytest.fixture(scope="module")
def ensemble(tmp_path_factory):
    d = tmp_path_factory.mktemp("ens")
    scene = d / "tiny.toml"
    scene.write_text(SCENE)
    out = d / "ens.h5"
    assert main(["ensemble", str(scene), "--samples", "2", "--seed", "11", "-o", str(out),
                 "--no-progress"]) == 0
    return scene, out


def test_each_sample_is_the_dem_run_of_its_seed(ensemble, tmp_path):
    scene, out = ensemble
    ens = read_ensemble(out)
    assert ens.seeds == [11, 12] and ens.statuses == ["complete", "complete"]
    assert sorted(p.name for p in samples_folder(out).iterdir()) == ["sample_11.h5",
                                                                     "sample_12.h5"]
    single = tmp_path / "s12.h5"
    assert main(["dem", "run", str(scene), "--seed", "12", "-o", str(single),
                 "--no-progress"]) == 0
    with open_run(single) as r:
        for name in ("strain", "stress", "Z", "a_c"):
            assert np.array_equal(np.asarray(r.series(name)), ens.series[name][1]), name
    # different seeds are different packings
    assert not np.array_equal(ens.series["Z"][0], ens.series["Z"][1])


def test_statistics_are_over_the_samples(ensemble):
    ens = read_ensemble(ensemble[1])
    Z = ens.series["Z"]
    assert Z.shape[0] == 2 and np.all(ens.count == 2)
    assert np.allclose(ens.mean["Z"], Z.mean(axis=0), rtol=0, atol=1e-15)
    assert np.allclose(ens.std["Z"], Z.std(axis=0, ddof=1), rtol=0, atol=1e-15)
    assert ens.mean["stress"].shape == Z.shape[1:] + (3,)


def test_statistics_skip_samples_that_ended_early():
    a = np.array([[1.0, 2.0, 4.0], [3.0, np.nan, np.nan], [5.0, 6.0, np.nan]])
    mean, std = _statistics(a, np.array([3, 2, 1]))
    assert np.allclose(mean, [3.0, 4.0, 4.0])
    assert np.allclose(std[:2], [2.0, np.sqrt(8.0)]) and np.isnan(std[2])


@pytest.mark.parametrize("argv, key", [
    (["--samples", "0"], "--samples"),
    (["--samples", "2", "--seed", "-1"], "seed"),
])
def test_bad_input_exits_2_and_writes_nothing(tmp_path, capsys, argv, key):
    scene = tmp_path / "tiny.toml"
    scene.write_text(SCENE)
    out = tmp_path / "e.h5"
    assert main(["ensemble", str(scene), *argv, "-o", str(out)]) == 2
    assert key in capsys.readouterr().err
    assert not out.exists() and not samples_folder(out).exists()


@pytest.mark.skipif(importlib.util.find_spec("distributed") is not None,
                    reason="dask.distributed is installed")
def test_a_scheduler_without_dask_is_bad_input(tmp_path, capsys):
    scene = tmp_path / "tiny.toml"
    scene.write_text(SCENE)
    out = tmp_path / "e.h5"
    assert main(["ensemble", str(scene), "--samples", "2", "--scheduler", "tcp://127.0.0.1:1",
                 "-o", str(out)]) == 2
    err = capsys.readouterr().err
    assert "--scheduler" in err and "granfab[dask]" in err
    assert not samples_folder(out).exists()


def test_json_summary(ensemble, capsys, tmp_path):
    scene, _ = ensemble
    out = tmp_path / "one.h5"
    assert main(["ensemble", str(scene), "--samples", "1", "-o", str(out), "--json"]) == 0
    summary = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    assert summary["seeds"] == [5] and summary["statuses"] == ["complete"]
    assert 2.0 < summary["Z_mean"] < 6.0 and summary["Z_std"] is None  # one sample: no spread


@pytest.mark.skipif(importlib.util.find_spec("distributed") is None,
                    reason="dask.distributed is not installed (the granfab[dask] extra)")
def test_samples_on_a_dask_cluster_are_the_local_ones(ensemble, tmp_path):
    from dask.distributed import LocalCluster

    from granfab.ensemble import run_ensemble

    scene, out = ensemble
    with LocalCluster(n_workers=2, threads_per_worker=1, processes=False) as cluster:
        ens = run_ensemble(scene, 2, tmp_path / "d.h5", seed=11,
                           scheduler=cluster.scheduler_address)
    local = read_ensemble(out)
    assert ens.statuses == ["complete", "complete"]
    for name in ("strain", "stress", "Z", "a_c"):
        assert np.array_equal(ens.series[name], local.series[name]), name


def test_failed_samples_are_kept_and_exit_3(tmp_path, capsys):
    """A sample that fails (here in preparation, so it leaves no run file) is a status in the
    ensemble file, not a crash of the whole ensemble."""
    scene = tmp_path / "short.toml"
    scene.write_text(SCENE.replace("mu = 0.0\n", "mu = 0.0\nmax_steps = 2000\n", 1))
    out = tmp_path / "e.h5"
    assert main(["ensemble", str(scene), "--samples", "2", "-o", str(out)]) == 3
    ens = read_ensemble(out)
    assert ens.statuses == ["unstable", "unstable"]
    assert "preparation" in json.loads(ens.attrs["messages"])[0]
    assert ens.count.size == 0 and not ens.series


def test_resume_keeps_complete_samples_and_runs_the_rest(ensemble, tmp_path):
    scene, out = ensemble
    folder = tmp_path / "r.samples"
    folder.mkdir()
    import shutil

    shutil.copy(samples_folder(out) / "sample_11.h5", folder / "sample_11.h5")
    stamp = (folder / "sample_11.h5").stat().st_mtime_ns
    lines = []
    from granfab.ensemble import run_ensemble

    ens = run_ensemble(scene, 3, tmp_path / "r.h5", seed=11, resume=True, progress=lines.append)
    assert (folder / "sample_11.h5").stat().st_mtime_ns == stamp  # kept, not rerun
    assert lines[0] == "1 of 3 samples already complete, kept" and len(lines) == 3
    assert ens.statuses == ["complete"] * 3
    first = read_ensemble(out)
    for name in ("Z", "stress"):  # the two seeds both ensembles have agree bit for bit
        assert np.array_equal(ens.series[name][:2], first.series[name]), name
    # another scene text (or seed) in the kept file means it is run again
    (folder / "sample_13.h5").unlink()
    scene.write_text(scene.read_text().replace("axial_strain = 5.0e-4", "axial_strain = 4.0e-4"))
    try:
        again = run_ensemble(scene, 3, tmp_path / "r.h5", seed=11, resume=True)
        assert (folder / "sample_11.h5").stat().st_mtime_ns != stamp
        assert again.series["Z"].shape[1] < ens.series["Z"].shape[1]
    finally:
        scene.write_text(SCENE)


def test_the_spread_names_deviation_and_error():
    from granfab.ensemble import spread_text

    text = spread_text(2.95, 0.026, 4)  # se = 0.026 / sqrt(4)
    assert "sd 0.026" in text and "se 0.013" in text and "4 samples" in text
    assert "no spread" in spread_text(2.95, float("nan"), 1)


def test_ensembles_are_inputs_of_compare_calibrate_and_a_figure(ensemble, tmp_path, capsys):
    """compare draws the ensemble's mean with its band; calibrate fits every complete sample;
    ensemble --figure draws the samples."""
    from granfab.compare.plots import plot_ensemble
    from granfab.ensemble import complete_samples, dem_band

    _, out = ensemble
    ens = read_ensemble(out)
    mean, se = dem_band(ens)
    assert mean["strain"][0, 0] == 0.0 and np.all(se["Z"] >= 0) and np.any(se["Z"] > 0)
    assert [p.name for p in complete_samples(out)] == ["sample_11.h5", "sample_12.h5"]
    fig = plot_ensemble(ens, tmp_path / "ens.png")
    assert fig.is_file()

    card = tmp_path / "frozen.toml"
    card.write_text('law = "frozen"\n[parameters]\nK = 5.0e7\nG = 3.0e7\n[initial]\n'
                    "stress = [1.0e5, 1.0e5, 0.0]\nZ = 3.9\na_c = 0.0\ntheta_c = 0.0\n")
    drv = tmp_path / "d.h5"
    assert main(["drive", str(card), str(complete_samples(out)[0]), "-o", str(drv),
                 "--no-progress"]) == 0
    assert main(["compare", str(out), str(drv), "-o", str(tmp_path / "c.png"), "--json"]) == 0
    assert (tmp_path / "c.png").is_file()
    capsys.readouterr()
    assert main(["calibrate", str(out), "--law", "loss_gain_2nd", "--window", "4e-4",
                 "-o", str(tmp_path / "cal.toml"), "--json"]) == 0
    summary = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    assert [r["run"] for r in summary["runs"]] == [str(p) for p in complete_samples(out)]


def test_model_precision_judges_against_the_ensemble_mean(ensemble, tmp_path):
    """An ensemble as the truth of the model-precision chart: each sample is driven, the
    model's mean is held against the samples' mean (not against one sample)."""
    from granfab.compare.model_precision import model_precision
    from granfab.driver.card import load_card
    from granfab.ensemble import complete_samples

    _, out = ensemble
    card = tmp_path / "frozen.toml"
    card.write_text('law = "frozen"\n[parameters]\nK = 5.0e7\nG = 3.0e7\n[initial]\n'
                    "stress = [1.0e5, 1.0e5, 0.0]\nZ = 3.9\na_c = 0.0\ntheta_c = 0.0\n")
    cards = {"frozen": load_card(card)}
    settings = (("rk4", "steps", 1),)
    on_mean = model_precision(cards, [out], settings, ranges=(4e-4,), repeats=1).points[0]
    on_one = model_precision(cards, [complete_samples(out)[0]], settings, ranges=(4e-4,),
                             repeats=1).points[0]
    assert on_mean["run"] == "ens.h5 (mean of 2)" and on_mean["status"] == "ok"
    assert all(np.isfinite(v) for v in on_mean["errors"]["0.0004"].values())
    assert on_mean["errors"]["0.0004"]["dZ"] != on_one["errors"]["0.0004"]["dZ"]
