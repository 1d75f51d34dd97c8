"""The 40-disk scene the fast DEM tests share: seed 3, radii in [0.8, 1.2], kappa 1000.

``tiny_scene`` writes its TOML text with an optional name and the sections a test adds after
``[contact]`` (loading, output, prepare), so each test states only what it varies.
``disk_scene`` is the parsed few-disk scene of the contact-law tests (unit density, k_n = 1e5).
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


def disk_scene(contact: str = "", engine: str = "", *, n: int = 2, r_min: float = 1.0):
    """A parsed scene of ``n`` disks of unit density, radii in [r_min, 1], ``kn = 1e5``, with
    the ``[contact]`` and ``[engine]`` lines a contact-law test adds."""
    from granfab_dem.scene import parse_scene

    return parse_scene(f"""
[particles]
n = {n}
r_min = {r_min}
r_max = 1.0
density = 1.0
[contact]
kn = 1e5
{contact}
[engine]
{engine}
""", source="contact-law test scene")
