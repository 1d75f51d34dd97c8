"""granfab_dem.kernelcache: numba's cache does not outlive an edit of a function it inlined.

numba checks a cached kernel against the file that defines it only. A package of two modules, a
callee ``a.k`` inlined into the cached ``b.f``: after ``a.py`` changes, a process of the
unguarded package still gets the old value from the cache, while the guarded package (whose
``__init__`` calls :func:`granfab_dem.kernelcache.guard`, as granfab's packages do; plugins
call :func:`granfab.laws.guard_kernel_cache`) clears the stale entry and compiles the new one.
An edit of a module without kernels keeps the cache.
"""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

GUARD = ("from pathlib import Path\nfrom granfab_dem.kernelcache import guard\n"
         "guard(Path(__file__).resolve().parent)\n")
CALLEE = "from numba import njit\n\n\n@njit(inline='always')\ndef k():\n    return {value}\n"
CALLER = ("from numba import njit\n\nfrom {pkg}.a import k\n\n\n@njit(cache=True)\ndef f():\n"
          "    return k() + 0.5\n")


def _package(root: Path, name: str, guarded: bool) -> Path:
    pkg = root / name
    pkg.mkdir()
    (pkg / "__init__.py").write_text(GUARD if guarded else "")
    (pkg / "a.py").write_text(CALLEE.format(value="1.0"))
    (pkg / "b.py").write_text(CALLER.format(pkg=name))
    (pkg / "notes.py").write_text("TEXT = 'no kernels here'\n")
    return pkg


def _value(root: Path, name: str) -> float:
    env = {k: v for k, v in os.environ.items() if k != "NUMBA_CACHE_DIR"}
    env["PYTHONPATH"] = os.pathsep.join([str(root), *sys.path])
    out = subprocess.run([sys.executable, "-c", f"import {name}.b as m; print(m.f())"],
                         env=env, capture_output=True, text=True, check=True).stdout
    return float(out.strip())


def test_an_edited_callee_is_compiled_again_in_a_guarded_package(tmp_path):
    plain = _package(tmp_path, "plainpkg", guarded=False)
    kept = _package(tmp_path, "guardedpkg", guarded=True)
    assert _value(tmp_path, "plainpkg") == 1.5
    assert _value(tmp_path, "guardedpkg") == 1.5
    for pkg in (plain, kept):
        (pkg / "a.py").write_text(CALLEE.format(value="2.0"))
    # the hazard the guard exists for: numba serves the caller compiled with the old callee
    assert _value(tmp_path, "plainpkg") == 1.5
    assert _value(tmp_path, "guardedpkg") == 2.5


def test_an_edit_without_kernels_keeps_the_cache(tmp_path):
    from granfab_dem.kernelcache import guard

    pkg = _package(tmp_path, "quietpkg", guarded=True)
    assert _value(tmp_path, "quietpkg") == 1.5
    cached = sorted(p.name for p in (pkg / "__pycache__").glob("*.nb?"))
    assert cached
    (pkg / "notes.py").write_text("TEXT = 'still no kernels, other words'\n")
    assert guard(pkg) == []
    assert sorted(p.name for p in (pkg / "__pycache__").glob("*.nb?")) == cached
