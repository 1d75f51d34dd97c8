"""The linear contact law reproduces, bit for bit, the run file of the engine before the seam.

``tests/data/linear_tiny_run.json`` holds the SHA-256 of every dataset under ``/series``,
``/hist`` and ``/snapshots`` of the run file of the 40-disk scene below (preparation included),
as written by the engine of commit f86c823, the last one with the linear law wired into the step
directly (before :mod:`granfab_dem.contactlaw`). A refactoring of the engine must give the same
bytes. Bits depend on numba's and numpy's code generation: with other versions than the ones
recorded the test is skipped, not failed. A deliberate change of the trajectory rewrites the file
with ``python tests/test_dem_linear_reference.py --write RUN.h5``.
"""

from __future__ import annotations

import hashlib
import json
import sys
from pathlib import Path

import numpy as np
import pytest
from _tiny_scene import BIAXIAL_4E3, tiny_scene

REFERENCE = Path(__file__).parent / "data" / "linear_tiny_run.json"
GROUPS = ("series", "hist", "snapshots")
SCENE = tiny_scene(BIAXIAL_4E3.replace("[output]\n", "[output]\nsnapshots = [-1]\n"))


def dataset_digests(path) -> dict[str, str]:
    """SHA-256 of dtype, shape and bytes of every dataset under the run file's GROUPS."""
    import h5py

    out: dict[str, str] = {}
    with h5py.File(path, "r") as f:
        def visit(name, obj):
            if isinstance(obj, h5py.Dataset):
                data = np.ascontiguousarray(obj[()])
                h = hashlib.sha256(f"{data.dtype.str}{data.shape}".encode())
                h.update(data.tobytes())
                out[name] = h.hexdigest()

        for group in GROUPS:
            f[group].visititems(lambda n, o, g=group: visit(f"{g}/{n}", o))
    return out


def _versions() -> dict[str, str]:
    import numba

    return {"numba": numba.__version__, "numpy": np.__version__}


def test_linear_law_run_file_is_bitwise_the_pre_seam_one(tmp_path):
    from granfab_dem.runner import run_scene
    from granfab_dem.scene import parse_scene

    ref = json.loads(REFERENCE.read_text(encoding="utf-8"))
    if ref["versions"] != _versions():
        pytest.skip(f"reference digests made with {ref['versions']}, running {_versions()}")
    out = tmp_path / "run.h5"
    run_scene(parse_scene(SCENE, source="tiny linear scene"), out)
    got = dataset_digests(out)
    assert sorted(got) == sorted(ref["datasets"])
    assert len(got) > 60  # every series, histogram and snapshot array, not a few
    differ = [name for name, digest in ref["datasets"].items() if got[name] != digest]
    assert differ == []


if __name__ == "__main__":
    if len(sys.argv) != 3 or sys.argv[1] != "--write":
        sys.exit("usage: python tests/test_dem_linear_reference.py --write RUN.h5")
    REFERENCE.parent.mkdir(exist_ok=True)
    REFERENCE.write_text(json.dumps({"versions": _versions(),
                                     "datasets": dataset_digests(sys.argv[2])},
                                    indent=1, sort_keys=True) + "\n", encoding="utf-8")
