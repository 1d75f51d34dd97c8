"""``granfab dem run`` loads what a run needs and nothing else: no sympy, no matplotlib, neither
granfab's driver nor its theory, no law plugin, and of scipy only ``scipy.linalg``, which numba
itself imports to find BLAS. The start-up of every run pays for each module it loads, so a
module-level import of a plotting or symbolic package anywhere on the way shows up here."""

from __future__ import annotations

import json
import subprocess
import sys

from _tiny_scene import BIAXIAL_4E3, tiny_scene

PROBE = """
import json, sys
from granfab.cli.main import main
status = main(sys.argv[1:])
print(json.dumps({"status": status, "modules": sorted(sys.modules)}))
"""


def test_dem_run_loads_no_plotting_symbolics_driver_or_plugins(tmp_path):
    scene = tmp_path / "scene.toml"
    scene.write_text(tiny_scene(BIAXIAL_4E3), encoding="utf-8")
    proc = subprocess.run(
        [sys.executable, "-c", PROBE, "dem", "run", str(scene), "-o", str(tmp_path / "run.h5"),
         "--no-progress"], capture_output=True, text=True, check=False)
    assert proc.returncode == 0, proc.stderr[-2000:]
    report = json.loads(proc.stdout.strip().splitlines()[-1])
    assert report["status"] == 0
    modules = report["modules"]
    assert "granfab_dem.runner" in modules  # the probe did run the command
    unwanted = [m for m in modules
                if m.split(".")[0] in ("sympy", "matplotlib", "granfab_models")
                or m.startswith(("granfab.driver", "granfab.theory"))]
    assert unwanted == []
    scipy_public = {m.split(".")[1] for m in modules
                    if m.startswith("scipy.") and not m.split(".")[1].startswith("_")}
    assert scipy_public <= {"linalg", "version"}
