"""The deformable periodic cell: a 2x2 matrix ``H`` whose columns are the cell edges.

Particles live in reduced (fractional) coordinates ``s``; their physical positions are
``x = H s``. A deforming cell is just a new ``H`` (STYLE pattern 4): the cell rate ``Hdot`` gives
the velocity gradient ``L = Hdot H^-1`` of the homogeneous (affine) motion, which enters relative
contact velocities through the branch vector (``L @ branch``); particles only carry their
*fluctuating* velocity on top of it. Strain and stress are compression positive (docs/theory.md,
"Conventions"): the strain rate is ``D = -sym(L)``.

The functions are plain numpy (called once per output or rebuild); the step kernel inlines the
same algebra.
"""

from __future__ import annotations

import numpy as np


def area(H: np.ndarray) -> float:
    """Cell area [m^2] (determinant of the edge matrix)."""
    return float(H[0, 0] * H[1, 1] - H[0, 1] * H[1, 0])


def velocity_gradient(H: np.ndarray, Hdot: np.ndarray) -> np.ndarray:
    """``L = Hdot H^-1`` [1/s]."""
    return Hdot @ np.linalg.inv(H)


def strain_rate_voigt(H: np.ndarray, Hdot: np.ndarray) -> np.ndarray:
    """Compression-positive strain rate ``D = -sym(L)``, Voigt [xx, yy, xy], tensor shear."""
    L = velocity_gradient(H, Hdot)
    return np.array([-L[0, 0], -L[1, 1], -0.5 * (L[0, 1] + L[1, 0])])


def rate_matrix_from_voigt(D: np.ndarray) -> np.ndarray:
    """Velocity gradient ``L`` (no spin) from a compression-positive Voigt strain rate."""
    return -np.array([[D[0], D[2]], [D[2], D[1]]], dtype=np.float64)


def engineering_strain(H: np.ndarray, H0: np.ndarray) -> tuple[np.ndarray, float]:
    """Engineering strain of the cell ``H`` since ``H0``, compression positive.

    With ``F = H H0^-1``: Voigt ``[1 - F_xx, 1 - F_yy, -(F_xy + F_yx)/2]`` and the area strain
    ``1 - det F`` (= ``1 - A/A0``). For a rectangular cell ``1 - F_xx = 1 - L_x/L_x0``, the
    measure most codes report; the series ``strain`` (``integral D dt``) is its logarithmic
    counterpart ``-ln(L_x/L_x0)``.
    """
    H = np.asarray(H, dtype=float)
    H0 = np.asarray(H0, dtype=float)
    G = (H0 - H) @ np.linalg.inv(H0)  # I - F, without the cancellation of 1 - F at small strain
    voigt = np.array([G[0, 0], G[1, 1], -0.5 * (G[0, 1] + G[1, 0])])
    return voigt, (area(H0) - area(H)) / area(H0)


def widths(H: np.ndarray) -> tuple[float, float]:
    """Perpendicular widths of the cell across reduced directions 0 and 1 [m].

    Planes ``s_0 = const`` are spanned by the edge ``H[:, 1]``; their spacing over one period is
    ``A / |H[:, 1]|``. Cell lists must use bins at least one cutoff wide in these widths.
    """
    A = abs(area(H))
    return A / float(np.hypot(H[0, 1], H[1, 1])), A / float(np.hypot(H[0, 0], H[1, 0]))


def wrap(s: np.ndarray, w: np.ndarray) -> None:
    """Bring reduced coordinates into [0, 1) in place, counting the wraps in ``w`` (int64)."""
    shift = np.floor(s).astype(np.int64)
    s -= shift
    s[s >= 1.0] -= 1.0  # floor rounding at 1 - eps
    w += shift


def physical(H: np.ndarray, s: np.ndarray) -> np.ndarray:
    """Physical positions ``x = H s`` [m], shape (n, 2)."""
    return s @ H.T


def minimum_image(H: np.ndarray, ds: np.ndarray) -> np.ndarray:
    """Physical separation vectors for reduced differences ``ds`` under the minimum image."""
    ds = ds - np.rint(ds)
    return ds @ H.T
