"""The 40-disk scene the fast DEM tests share: seed 3, radii in [0.8, 1.2], kappa 1000.

``tiny_scene`` writes its TOML text with an optional name and the sections a test adds after
``[contact]`` (loading, output, prepare), so each test states only what it varies.
"""

from __future__ import annotations

_BODY = """\
[particles]
n = 40
r_min = 0.8
r_max = 1.2
[contact]
kappa = 1000.0
"""

#: A drained biaxial loading to axial strain 4e-3 with a few log- then linearly-spaced outputs.
BIAXIAL_4E3 = """\
[loading]
axial_strain = 0.004
[output]
first = 1e-4
per_decade = 4
linear_above = 1e-3
linear_step = 2.5e-4
"""


def tiny_scene(extra: str = "", name: str | None = None) -> str:
    """Scene TOML text: ``seed = 3``, the optional ``name``, the 40 disks, then ``extra``."""
    head = "seed = 3\n" + (f'name = "{name}"\n' if name is not None else "")
    return head + _BODY + extra
