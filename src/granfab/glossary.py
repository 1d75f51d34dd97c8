"""Canonical quantity names shared by run files, drive files, laws and plots.

One entry per quantity: the series name used in both HDF5 layouts (docs/dem.md §4,
docs/driver.md), its unit, its physical bounds, a plot label and a one-line description. Comparing a
model with a DEM run is a join on these names; plot axes take their labels from here. The units
are the engine's table (:data:`granfab_dem.units.UNITS`, dimensionless ``"1"``), the one the run
files are written with.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from granfab_dem.units import DIMENSIONLESS, UNITS

from granfab.errors import InputError


@dataclass(frozen=True)
class Quantity:
    """A named physical quantity: unit, bounds, label for plots, description (build it with
    :func:`_entry`, which takes the unit from the engine's table)."""

    name: str
    unit: str
    label: str
    description: str
    lower: float = -math.inf
    upper: float = math.inf

    @property
    def axis_label(self) -> str:
        return self.label if self.unit in (DIMENSIONLESS, "") else f"{self.label} [{self.unit}]"


def _entry(name: str, label: str, description: str, lower: float = -math.inf,
           upper: float = math.inf) -> Quantity:
    return Quantity(name, UNITS[name], label, description, lower, upper)


_ENTRIES = (
    _entry("strain", r"$\varepsilon$", "strain [xx, yy, xy], compression positive"),
    _entry("stress", r"$\sigma$", "Cauchy stress [xx, yy, xy], compression positive"),
    _entry("p", "$p$", "mean stress (s1 + s2)/2"),
    _entry("q", "$q$", "deviator (s1 - s2)/2"),
    _entry("eta", r"$\eta = q/p$", "stress ratio"),
    _entry("axial_strain", r"$\varepsilon_a$", "axial (xx) strain, compression positive"),
    _entry("volumetric_strain", r"$\varepsilon_v$", "eps_xx + eps_yy"),
    _entry("Z", "$Z$", "coordination number 2 N_c / N_p", 0.0),
    _entry("Z_m", "$Z_m$", "mechanical coordination number (rattlers removed)", 0.0),
    _entry("a_c", "$a_c$", "fabric anisotropy 2 (F1 - F2)", 0.0, 2.0),
    _entry("theta_c", r"$\theta_c$", "major fabric direction, in [0, pi)", 0.0, math.pi),
    _entry("a_n", "$a_n$", "normal-force anisotropy"),
    _entry("a_t", "$a_t$", "tangential-force anisotropy"),
    _entry("omega_n", r"$\omega_n$", "normal share of the deviator q_n / q"),
    _entry("solid_fraction", r"$\phi$", "solid (area) fraction", 0.0, 1.0),
    _entry("force_p0", "$P(0)$", "normalised force PDF at zero force", 0.0),
    _entry("gap_rho0", r"$\hat\rho_g$", "near-neighbour gap density at contact", 0.0),
    _entry("inertial_number", "$I$", "inertial number", 0.0),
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
