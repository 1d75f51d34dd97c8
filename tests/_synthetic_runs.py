"""A synthetic ``granfab.run/1`` file from a drive's series, for calibration round trips.

Writes what ``granfab.compare.calibrate`` reads: strain, stress, Z, a_c, theta_c per output,
the constant measured series (omega_n, solid fraction, mean branch, gap density) from the true
parameters, an isotropic near-neighbour histogram and one snapshot with the radii.
"""

import numpy as np
from granfab_dem.runfile import RunWriter


def write_synthetic_run(path, series, rows, truth, radii, scene_text="# synthetic",
                        status="complete"):
    """Write rows ``rows`` of a drive's ``series`` to ``path`` (returns ``path``), closed with
    ``status`` (a :class:`~granfab_dem.runfile.RunStatus` value)."""
    with RunWriter(path, scene_text=scene_text, seed=0) as w:
        w.set_hist_edges(theta_edges=np.linspace(0, np.pi, 19))
        for n, k in enumerate(rows):
            w.append(
                {"strain": series["strain"][k], "stress": series["stress"][k],
                 "Z": series["Z"][k], "a_c": series["a_c"][k],
                 "theta_c": series["theta_c"][k], "omega_n": truth["omega_n"],
                 "solid_fraction": truth["phi"], "mean_branch": truth["lbar"],
                 "gap_rho0": truth["rho_g"]},
                {"neighbours_dir": np.full(18, 10.0)},
            )
            if n == 0:
                w.write_snapshot(0, positions=np.zeros((len(radii), 2)), radii=radii,
                                 cell=np.eye(2) * 10)
        w.close(status, "" if status == "complete" else "stopped by the test")
    return path
