"""The plugin template is a working plugin: found through its own entry point, then driven.

Installing it with pip into a fresh virtual environment is slow; instead the test writes the
``*.dist-info`` that ``pip install`` would create (METADATA + entry_points.txt, with the entry
point read from the template's own pyproject.toml) into a temporary folder on sys.path, next to
the template's source folder. importlib.metadata then finds it exactly as an installed plugin.
"""

import sys
import tomllib
from pathlib import Path

import numpy as np
import pytest

from granfab.laws import EvolutionLaw, available_laws, get_law, refresh_laws

TEMPLATE = Path(__file__).resolve().parents[1] / "models" / "granfab_models" / "_template"


@pytest.fixture
def installed_template(tmp_path, monkeypatch):
    meta = tomllib.loads((TEMPLATE / "pyproject.toml").read_text())
    eps = meta["project"]["entry-points"]["granfab.laws"]
    info = tmp_path / f"{meta['project']['name'].replace('-', '_')}-0.1.0.dist-info"
    info.mkdir()
    (info / "METADATA").write_text(
        f"Metadata-Version: 2.1\nName: {meta['project']['name']}\nVersion: 0.1.0\n")
    (info / "entry_points.txt").write_text(
        "[granfab.laws]\n" + "".join(f"{k} = {v}\n" for k, v in eps.items()))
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
