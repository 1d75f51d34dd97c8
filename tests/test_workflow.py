"""granfab.workflow: the steps the commands and the demo share, and the chart registry.

* ``read_dem`` measures a run's strains from its first row;
* ``compare_curves`` gives every drive its errors, and a drive that stopped early its message
  and the axial strain it reached; ``granfab compare --json`` reports exactly those;
* ``granfab chart`` lists the chart modules it finds: a new chart is one module, and a module
  that does not declare the protocol is named.
"""

from __future__ import annotations

import json
import sys
import textwrap

import h5py
import numpy as np
import pytest
from granfab_dem.runfile import RunWriter
from test_compare_metrics import _series, _wave, _write_drive

from granfab.cli.main import main
from granfab.workflow import compare_curves, curve_of_drive_file, json_safe, read_dem


def _run_file(path, eps, offset=0.0):
    dem = _series(eps, _wave(eps, 0.0), 200 * eps)
    with RunWriter(path, scene_text="# synthetic", seed=0) as w:
        for k in range(eps.size):
            row = {key: dem[key][k] for key in ("strain", "stress", "Z", "a_c")}
            row["strain"] = row["strain"] + offset
            w.append(row)
    return dem


def test_read_dem_measures_strain_from_the_first_row(tmp_path):
    eps = np.linspace(0, 1e-3, 11)
    dem = _run_file(tmp_path / "run.h5", eps, offset=0.25)
    truth = read_dem(tmp_path / "run.h5")
    assert truth.band is None and truth.label == "DEM"
    np.testing.assert_allclose(truth.series["strain"], dem["strain"], atol=1e-15)
    np.testing.assert_array_equal(truth.series["Z"], dem["Z"])


def test_compare_curves_names_a_stopped_drive_and_the_command_reports_the_same(tmp_path,
                                                                               capsys):
    eps = np.linspace(0, 1e-3, 101)
    _run_file(tmp_path / "run.h5", eps)
    drive = tmp_path / "model.h5"
    _write_drive(drive, _series(eps[:61], _wave(eps[:61], 10.0), 200 * eps[:61]))
    with h5py.File(drive, "r+") as f:
        f.attrs.update({"status": 3, "message": "stopped at the law's limit"})
    label, curve = curve_of_drive_file(drive)
    assert label == "synthetic (model)" and curve.stopped == "stopped at the law's limit"
    metrics = compare_curves(read_dem(tmp_path / "run.h5"), {label: curve},
                             tmp_path / "a.png", title="t")
    m = metrics[label]
    assert m["stopped"] == {"message": "stopped at the law's limit",
                            "axial_strain": pytest.approx(6e-4)}
    assert m["change_error_absolute"]["Z"]["0.0005"] == pytest.approx(0.005, rel=1e-6)
    assert np.isnan(m["change_error"]["Z"]["0.001"])  # past the drive's end
    assert main(["compare", str(tmp_path / "run.h5"), str(drive), "-o",
                 str(tmp_path / "b.png"), "--json"]) == 0
    printed = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    assert printed["metrics"] == json.loads(json.dumps(json_safe(metrics)))


CHART = '''
"""A chart for the test: prints its one argument."""

NAME = "echo-test"
HELP = "say the word back"


def add_arguments(p):
    p.add_argument("word")


def run(args):
    print("echo:", args.word)
    return 0
'''


@pytest.fixture
def chart_folder(tmp_path, monkeypatch):
    """A second folder of the chart package, for modules the test drops in."""
    import granfab.cli.charts as charts

    folder = tmp_path / "charts"
    folder.mkdir()
    monkeypatch.setattr(charts, "__path__", [*charts.__path__, str(folder)])
    yield folder
    for name in ("echo_test", "broken_test"):
        sys.modules.pop(f"granfab.cli.charts.{name}", None)


def test_a_new_chart_is_one_module(chart_folder, capsys):
    (chart_folder / "echo_test.py").write_text(textwrap.dedent(CHART))
    with pytest.raises(SystemExit):
        main(["chart", "--help"])
    help_text = capsys.readouterr().out
    assert "echo-test" in help_text and "say the word back" in help_text
    assert "work-precision" in help_text and "dem-stability" in help_text
    assert main(["chart", "echo-test", "hello"]) == 0
    assert capsys.readouterr().out == "echo: hello\n"
    assert main(["chart"]) == 2
    assert "echo-test" in capsys.readouterr().err


def test_a_chart_module_without_the_protocol_is_named(chart_folder):
    from granfab.cli.charts import chart_modules

    (chart_folder / "broken_test.py").write_text('NAME = "broken"\n')
    with pytest.raises(ValueError, match="broken_test lacks HELP, add_arguments, run"):
        chart_modules()


def test_every_chart_has_its_help_and_granfab_chart_lists_them(capsys):
    from granfab.cli.charts import chart_modules

    names = [m.NAME for m in chart_modules()]
    assert {"work-precision", "model-precision", "dem-resolution", "stability",
            "dem-stability"} <= set(names)
    for name in names:
        with pytest.raises(SystemExit) as exc:
            main(["chart", name, "--help"])
        assert exc.value.code == 0
        assert f"usage: granfab chart {name}" in capsys.readouterr().out
    assert main(["chart"]) == 2
    err = capsys.readouterr().err
    assert "say which chart" in err and all(n in err for n in names)
