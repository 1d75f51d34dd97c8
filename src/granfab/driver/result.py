"""What a drive returns: arrays, counters, an Enum status and a message (like an OdeResult)."""

from __future__ import annotations

from dataclasses import dataclass, field
from enum import IntEnum
from typing import Any

import numpy as np

from granfab.driver import _kernels as kn


class DriveStatus(IntEnum):
    """Outcome of a drive (values shared with the compiled kernels)."""

    SUCCESS = kn.OK
    LAW_FAILURE = kn.LAW_FAILURE
    OUT_OF_BOUNDS = kn.OUT_OF_BOUNDS
    NON_FINITE = kn.NON_FINITE
    NEWTON_FAILED = kn.NEWTON_FAILED
    UNCONTROLLABLE = kn.UNCONTROLLABLE
    STEP_TOO_SMALL = kn.STEP_TOO_SMALL
    BUFFER_FULL = kn.BUFFER_FULL
    MIXED_NOT_CONVERGED = kn.MIXED_NOT_CONVERGED
    STEP_LIMIT = kn.STEP_LIMIT


COUNTER_NAMES = {
    kn.C_STEPS: "n_substeps",
    kn.C_RHS: "n_rhs",
    kn.C_REJECTED: "n_rejected",
    kn.C_NEWTON: "n_newton",
    kn.C_JAC: "n_jac",
    kn.C_CUTBACKS: "n_cutbacks",
    kn.C_TANGENT: "n_tangent",
    kn.C_STIFF_STEPS: "n_stiff_steps",
    kn.C_MAX_STIFF_RUN: "max_stiff_run",
    kn.C_EVENT_ITER: "n_event_iterations",
    kn.C_ROWS: "n_rows",
    kn.C_MIXED_ITER: "n_mixed_iterations",
}


@dataclass
class DriveResult:
    """Result of :func:`granfab.driver.drive`.

    Attributes:
        y: states, (K, n_state) for one point or (P, K, n_state) for P points (K = 2: start and
            end only, when ``record="final"``).
        segment, n_steps, n_rhs, err_est: per row (K,) or (P, K): the segment index, the
            substeps and rate evaluations spent on the row, the largest accepted error estimate.
        status: :class:`DriveStatus` (one point) or (P,) int array (``statuses``, ``failed``:
            the same as Enums and a bool mask); ``message``: one line. A sweep's failed points
            hold NaN from their failure on, and ``final`` is NaN for them.
        counters: totals (dict of int, or of (P,) arrays).
        failed_step, failed_state: the path step that failed and the state before it.
        stiff, advice: whether an explicit scheme ran stiff, and which method to use instead.
    """

    law: Any
    params: np.ndarray
    integrator: Any
    path: Any
    y: np.ndarray
    segment: np.ndarray
    n_steps: np.ndarray
    n_rhs: np.ndarray
    err_est: np.ndarray
    status: Any
    message: str
    counters: dict[str, Any]
    failed_step: int | None = None
    failed_state: np.ndarray | None = None
    failed_control: np.ndarray | None = None
    stiff: bool = False
    advice: str = ""
    compile_seconds: float = 0.0
    run_seconds: float = 0.0
    extra: dict[str, Any] = field(default_factory=dict)

    @property
    def success(self) -> bool:
        """True when every point followed the path to its end (or to its stop event)."""
        return bool(np.all(np.asarray(self.status) == 0))

    @property
    def failed(self) -> bool | np.ndarray:
        """Which points failed: a bool for one point, a (P,) bool mask for a sweep (their rows
        are NaN from the failure on)."""
        bad = np.asarray(self.status) != 0
        return bool(bad) if bad.ndim == 0 else bad

    @property
    def statuses(self) -> list[DriveStatus]:
        """Every point's :class:`DriveStatus` (one entry for one point)."""
        return [DriveStatus(int(v)) for v in np.atleast_1d(np.asarray(self.status))]

    def write(self, path, card_text: str = "", path_text: str = ""):
        """Write this result as a drive file (``granfab.drive/1``, atomically); returns its
        path. ``card_text`` and ``path_text`` are stored as the ``model_card`` and ``path``
        attributes (default: the path's own text)."""
        from granfab.io import write_drive

        return write_drive(path, self, card_text=card_text, path_text=path_text)

    @property
    def final(self) -> np.ndarray:
        """The final state, (n_state,) or (P, n_state) (each point's own last row; NaN for a
        point that failed)."""
        rows = self.extra.get("n_rows")
        if self.y.ndim == 3 and rows is not None:
            end = self.y[np.arange(len(rows)), np.asarray(rows) - 1]
            end[np.asarray(self.status) != 0] = np.nan  # a failed point has no end state
            return end
        return self.y[..., -1, :]

    def series(self) -> dict[str, np.ndarray]:
        """Named series (run-file names): strain, stress (.., 3), p, q, eta, the law's outputs
        and state variables, n_steps, n_rhs, err_est."""
        y = self.y
        out: dict[str, np.ndarray] = {"strain": y[..., 0:3], "stress": y[..., 3:6]}
        if self.params.ndim == 1:
            derived = self.law.derived(self.params, y)
        else:  # one parameter vector per point: the law's outputs point by point
            per_point = [self.law.derived(self.params[k], y[k]) for k in range(len(y))]
            derived = {name: np.stack([np.asarray(d[name]) for d in per_point])
                       for name in per_point[0]}
        for name, arr in derived.items():
            out[name] = np.asarray(arr)
        for k, v in enumerate(self.law.state_variables):
            out.setdefault(v.name, y[..., 6 + k])
        p = 0.5 * (y[..., 3] + y[..., 4])
        out.setdefault("p", p)
        q = np.hypot(0.5 * (y[..., 3] - y[..., 4]), y[..., 5])
        out.setdefault("q", q)
        with np.errstate(divide="ignore", invalid="ignore"):
            out.setdefault("eta", np.where(p != 0.0, out["q"] / p, np.nan))
        out["n_steps"] = self.n_steps
        out["n_rhs"] = self.n_rhs
        out["err_est"] = self.err_est
        return out
