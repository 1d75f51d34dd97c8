"""The plugin template is a working plugin: found through its own entry point, then driven; its
own tests pass; it builds only on granfab's public plugin API.

Installing it with pip into a fresh virtual environment is slow; instead the test writes the
``*.dist-info`` that ``pip install`` would create (METADATA + entry_points.txt, with the entry
point read from the template's own pyproject.toml) into a temporary folder on sys.path, next to
the template's source folder. importlib.metadata then finds it exactly as an installed plugin.
"""

import ast
import os
import subprocess
import sys
import tomllib
from pathlib import Path

import numpy as np
import pytest

import granfab.laws
from granfab.errors import InputError
from granfab.laws import EvolutionLaw, available_laws, get_law, refresh_laws

TEMPLATE = Path(__file__).resolve().parents[1] / "models" / "granfab_models" / "_template"
#: what a plugin may import from granfab (docs/plugins.md, "What a plugin builds on")
PUBLIC_API = {"granfab.laws": set(granfab.laws.__all__), "granfab.errors": {"InputError"}}


def _write_dist_info(folder: Path) -> dict[str, str]:
    """The dist-info pip would write for the template into ``folder``; its entry points."""
    meta = tomllib.loads((TEMPLATE / "pyproject.toml").read_text())
    eps = meta["project"]["entry-points"]["granfab.laws"]
    info = folder / f"{meta['project']['name'].replace('-', '_')}-0.1.0.dist-info"
    info.mkdir()
    (info / "METADATA").write_text(
        f"Metadata-Version: 2.1\nName: {meta['project']['name']}\nVersion: 0.1.0\n")
    (info / "entry_points.txt").write_text(
        "[granfab.laws]\n" + "".join(f"{k} = {v}\n" for k, v in eps.items()))
    return eps


@pytest.fixture
def installed_template(tmp_path, monkeypatch):
    eps = _write_dist_info(tmp_path)
    monkeypatch.syspath_prepend(str(tmp_path))
    monkeypatch.syspath_prepend(str(TEMPLATE / "src"))
    refresh_laws()
    yield eps
    monkeypatch.undo()
    for mod in [m for m in sys.modules if m.startswith("granfab_example_law")]:
        del sys.modules[mod]
    refresh_laws()


def test_template_law_is_found_by_entry_point_and_driven(installed_template):
    assert list(installed_template) == ["example_relaxation"]
    laws = available_laws()
    assert "example_relaxation" in laws and "loss_gain" in laws
    assert issubclass(laws["example_relaxation"], EvolutionLaw)
    law = get_law("example_relaxation")
    params = law.pack_parameters({"c_Z": 100.0, "Z_cs": 3.1, "c_a": 50.0, "a_max": 0.3})
    y = law.initial_state(params, {"stress": [1e5, 1e5, 0.0], "Z": 4.0})
    deps = np.array([0.0, 0.0, 1e-3])  # pure shear along the 45 degree axes
    out = np.empty_like(y)
    h = 0.05
    for _ in range(200):  # RK4 from s = 0 to 10, i.e. gamma = 1e-2
        ks = []
        for c in (0.0, 0.5, 0.5, 1.0):
            yy = y if not ks else y + c * h * ks[-1]
            assert law.rate_kernel(params, yy, deps, np.zeros(3), False, out) == 0
            ks.append(out.copy())
        y = y + h / 6 * (ks[0] + 2 * ks[1] + 2 * ks[2] + ks[3])
    d = law.derived(params, y)
    assert d["Z"] == pytest.approx(3.1 + 0.9 * np.exp(-100.0 * 1e-2), rel=1e-9)
    assert d["a_c"] == pytest.approx(0.3 * (1.0 - np.exp(-50.0 * 1e-2)), rel=1e-9)
    assert d["theta_c"] == pytest.approx(np.pi / 4, abs=1e-12)  # along the shear direction
    assert y[5] == pytest.approx(2 * 5.0e5 * 1e-2)  # sxy = 2 G gamma


def test_template_is_not_registered_without_its_dist_info():
    refresh_laws()
    assert "example_relaxation" not in available_laws()


def test_the_templates_own_tests_pass(tmp_path):
    """The template's tests (analytic solution, Jacobian against central differences, positive
    homogeneity, tangent, parameters by name) run as a copied plugin's would, after install."""
    _write_dist_info(tmp_path)
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join([str(tmp_path), str(TEMPLATE / "src"),
                                         *filter(None, [env.get("PYTHONPATH")])])
    proc = subprocess.run([sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider",
                           "--rootdir", str(TEMPLATE), "-c", str(TEMPLATE / "pyproject.toml"),
                           str(TEMPLATE / "tests")], cwd=tmp_path, env=env,
                          capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, proc.stdout[-3000:] + proc.stderr[-2000:]
    names = {"test_jacobian_equals_central_differences",
             "test_rate_is_positively_homogeneous_of_degree_one",
             "test_the_kernel_reads_each_parameter_by_its_name"}
    tests = ast.parse((TEMPLATE / "tests" / "test_example_law.py").read_text())
    assert names <= {f.name for f in tests.body if isinstance(f, ast.FunctionDef)}
    assert " passed" in proc.stdout and "skipped" not in proc.stdout


def _granfab_imports(path: Path):
    """(module, name) of every ``from granfab... import name`` and every ``import granfab...``
    / ``granfab_models...`` in ``path``."""
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.ImportFrom) and node.module:
            for alias in node.names:
                yield node.module, alias.name
        elif isinstance(node, ast.Import):
            for alias in node.names:
                yield alias.name, None


def _api_violations(path: Path) -> list[str]:
    """Imports of ``path`` outside granfab's public plugin API."""
    bad = []
    for module, name in _granfab_imports(path):
        top = module.split(".")[0]
        public = module in PUBLIC_API and (name is None or name in PUBLIC_API[module])
        if top == "granfab_models" or (top == "granfab" and not public):
            bad.append(f"{path.name} imports {module}" + (f".{name}" if name else ""))
    return bad


def test_the_template_builds_only_on_the_public_plugin_api():
    files = sorted(TEMPLATE.rglob("*.py"))
    assert len(files) >= 2
    assert [v for path in files for v in _api_violations(path)] == []


def test_the_api_checker_sees_an_internal_import(tmp_path):
    bad = tmp_path / "law.py"
    bad.write_text("from granfab_models.frozen import frozen_rate\n"
                   "from granfab.laws.protocol import N_KINEMATIC\n"
                   "import granfab.driver\n"
                   "from granfab.laws import EvolutionLaw\n"
                   "import granfab.laws\n")
    assert _api_violations(bad) == ["law.py imports granfab_models.frozen.frozen_rate",
                                    "law.py imports granfab.laws.protocol.N_KINEMATIC",
                                    "law.py imports granfab.driver"]


def test_the_template_is_calibrated_through_its_hook(installed_template, tmp_path, capsys):
    """A law outside the loss/gain family gets ``calibrate`` from its calibration_plan alone:
    a run it generated with c_Z = 500, c_a = 200 gives them back (the core names neither)."""
    from _synthetic_runs import write_synthetic_run

    from granfab.cli.main import main
    from granfab.compare.calibrate import calibrate, calibration_laws
    from granfab.config import load_card
    from granfab.driver import drive
    from granfab.driver.paths import drained_biaxial

    assert "example_relaxation" in calibration_laws()
    law = get_law("example_relaxation")
    truth = {"K": 4.0e7, "G": 3.0e7, "c_Z": 500.0, "c_a": 200.0}
    s = drive(law, drained_biaxial(axial_strain=2e-3, steps=40), params=truth,
              initial={"stress": [1.0e5, 1.0e5, 0.0], "Z": 4.0}).series()
    constants = {"omega_n": 0.9, "phi": 0.84, "lbar": 1.5, "rho_g": 0.0}
    run = write_synthetic_run(tmp_path / "run.h5", s, range(len(s["Z"])), constants,
                              np.full(10, 0.75))
    cal = calibrate(run, law="example_relaxation", skip=0.0)
    assert cal.law == "example_relaxation" and cal.diagnostics["window"] == 2e-3
    assert cal.parameters["c_Z"] == pytest.approx(500.0, rel=1e-3)
    assert cal.parameters["c_a"] == pytest.approx(200.0, rel=1e-3)
    assert cal.warnings == ()
    with pytest.raises(InputError, match="z_cs = 3.0: not a calibration setting"):
        calibrate(run, law="example_relaxation", z_cs=3.0)
    card = tmp_path / "card.toml"  # the command too: no option of another law's reaches it
    assert main(["calibrate", str(run), "--law", "example_relaxation", "-o", str(card)]) == 0
    last = capsys.readouterr().out.splitlines()[-1]
    assert last.startswith(f"wrote {card}: c_Z = ") and ", c_a = " in last
    assert load_card(card).law == "example_relaxation"
