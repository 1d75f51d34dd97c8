"""Canonical quantity names shared by run files, drive files, laws and plots.

One entry per quantity: the series name used in both HDF5 layouts (docs/dem.md §4,
docs/driver.md), its unit, its physical bounds, a plot label and a one-line description. Comparing a
model with a DEM run is a join on these names; plot axes take their labels from here.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from granfab.errors import InputError


@dataclass(frozen=True)
class Quantity:
    """A named physical quantity: unit, bounds, label for plots, description."""

    name: str
    unit: str
    label: str
    description: str
    lower: float = -math.inf
    upper: float = math.inf

    @property
    def axis_label(self) -> str:
        return self.label if self.unit in ("-", "") else f"{self.label} [{self.unit}]"


_ENTRIES = (
    Quantity("strain", "-", r"$\varepsilon$", "strain [xx, yy, xy], compression positive"),
    Quantity("stress", "Pa", r"$\sigma$", "Cauchy stress [xx, yy, xy], compression positive"),
    Quantity("p", "Pa", "$p$", "mean stress (s1 + s2)/2"),
    Quantity("q", "Pa", "$q$", "deviator (s1 - s2)/2"),
    Quantity("eta", "-", r"$\eta = q/p$", "stress ratio"),
    Quantity("axial_strain", "-", r"$\varepsilon_a$", "axial (xx) strain, compression positive"),
    Quantity("volumetric_strain", "-", r"$\varepsilon_v$", "eps_xx + eps_yy"),
    Quantity("Z", "-", "$Z$", "coordination number 2 N_c / N_p", 0.0),
    Quantity("Z_m", "-", "$Z_m$", "mechanical coordination number (rattlers removed)", 0.0),
    Quantity("a_c", "-", "$a_c$", "fabric anisotropy 2 (F1 - F2)", 0.0, 2.0),
    Quantity("theta_c", "rad", r"$\theta_c$", "major fabric direction, in [0, pi)", 0.0, math.pi),
    Quantity("a_n", "-", "$a_n$", "normal-force anisotropy"),
    Quantity("a_t", "-", "$a_t$", "tangential-force anisotropy"),
    Quantity("omega_n", "-", r"$\omega_n$", "normal share of the deviator q_n / q"),
    Quantity("solid_fraction", "-", r"$\phi$", "solid (area) fraction", 0.0, 1.0),
    Quantity("force_p0", "-", "$P(0)$", "normalised force PDF at zero force", 0.0),
    Quantity("gap_rho0", "-", r"$\hat\rho_g$", "near-neighbour gap density at contact", 0.0),
    Quantity("inertial_number", "-", "$I$", "inertial number", 0.0),
)

GLOSSARY: dict[str, Quantity] = {q.name: q for q in _ENTRIES}


def quantity(name: str) -> Quantity:
    """The glossary entry of ``name``; InputError listing the known names otherwise."""
    try:
        return GLOSSARY[name]
    except KeyError:
        raise InputError(
            "unknown quantity", key="quantity", value=name, allowed=", ".join(sorted(GLOSSARY))
        ) from None
