"""The unit of every named quantity: one table for the engine's run files and the core's glossary.

2D, per unit thickness: a force is [N/m], an energy [J/m], a stress [Pa]. Dimensionless is
written ``"1"`` (:data:`DIMENSIONLESS`), the SI and UDUNITS/CF convention, which a unit parser
reads; it is also what every run file's ``units`` attributes already hold.
"""

from __future__ import annotations

#: the unit of a dimensionless quantity
DIMENSIONLESS = "1"

#: Units of the series, histogram and snapshot datasets whose names are known, and of the
#: derived quantities the core names (eta, axial and volumetric strain).
UNITS: dict[str, str] = {
    "time": "s", "step": "1", "strain": "1", "strain_engineering": "1",
    "area_strain_engineering": "1", "stress": "Pa", "stress_n": "Pa", "stress_t": "Pa",
    "p": "Pa", "q": "Pa", "solid_fraction": "1", "n_contacts": "1", "Z": "1", "Z_m": "1",
    "n_rattlers": "1", "fabric": "1", "a_c": "1", "theta_c": "rad", "a_n": "1", "theta_n": "rad",
    "a_t": "1", "theta_t": "rad", "omega_n": "1", "mean_branch": "m", "sliding_fraction": "1",
    "n_gained": "1", "n_lost": "1", "fabric_e": "1", "fabric_p": "1", "fabric_d_gain": "1",
    "fabric_d_loss": "1", "force_p0": "1", "gap_rho0": "1", "energy_elastic": "J/m",
    "energy_kinetic": "J/m", "work_boundary": "J/m", "dissipated_friction": "J/m",
    "dissipated_damping": "J/m", "inertial_number": "1",
    "theta_edges": "rad", "force_edges": "1", "gap_edges": "1",
    "positions": "m", "radii": "m", "velocities": "m/s", "spins": "rad/s", "cell": "m",
    "contacts": "1", "contact_forces": "N/m",
    "eta": "1", "axial_strain": "1", "volumetric_strain": "1",
}  # fmt: skip
