"""The named records :func:`granfab_dem.step.advance` takes, instead of fifty arrays and scalars.

Plain NamedTuples of arrays (numba types them field by field, so the compiled step reads
``pt.v`` as it read ``v``); the contact table is :class:`granfab_dem.table.ContactTable`. They
live in their own module so that every per-law copy of the step (:mod:`granfab_dem.lawstep`)
takes the same record types. Units and layouts: :class:`granfab_dem.simulation.Simulation`.

The parallel stages unpack a record into local arrays *before* their ``prange`` loop: reading a
record's field inside a ``prange`` body (through an inlined helper) compiled to wrong forces
with numba 0.68.1 (plain Python and the serial build gave the right ones).
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np


class Particles(NamedTuple):
    """Per-particle arrays: reduced positions ``s`` (N, 2), fluctuating velocities ``v`` (N, 2)
    and spins ``om`` (N,), net force ``frc`` (N, 2) and torque ``tq`` (N,), radii ``r``,
    ``inv_m``, ``inv_I``, positions at the last rebuild ``s_ref`` (N, 2), and ``pp`` (N, 8), the
    packed (s_x, s_y, v_x, v_y, omega, r) rows the pair loop reads (one cache line each)."""

    s: np.ndarray
    v: np.ndarray
    om: np.ndarray
    frc: np.ndarray
    tq: np.ndarray
    r: np.ndarray
    inv_m: np.ndarray
    inv_I: np.ndarray
    s_ref: np.ndarray
    pp: np.ndarray


class Cell(NamedTuple):
    """The cell matrix ``H``, its rate ``Hdot`` and ``H_ref_inv`` of the last rebuild (2, 2)."""

    H: np.ndarray
    Hdot: np.ndarray
    H_ref_inv: np.ndarray


class Servo(NamedTuple):
    """Control arrays, Voigt (3,) each (:mod:`granfab_dem.control`): ``mode`` (int64),
    ``value``, ``gain`` (2,) proportional and integral, ``K`` affine stiffness, ``rate_max``,
    ``integral`` (the PI state)."""

    mode: np.ndarray
    value: np.ndarray
    gain: np.ndarray
    K: np.ndarray
    rate_max: np.ndarray
    integral: np.ndarray


class Counters(NamedTuple):
    """Where the loop is: ``acc`` (N_ACC,) accumulators (time, work, strain, ...), ``istate``
    (2,) int64 step counter and phase, ``part`` (N_CHUNKS, N_PART) per-chunk partial sums."""

    acc: np.ndarray
    istate: np.ndarray
    part: np.ndarray


class StepOptions(NamedTuple):
    """Scalars of one call: time step [s], steps at most, Verlet skin and cutoff [m], drag
    [1/s], overlap limit [-], contact kinematics, the output component and its next path
    value (-1: none), the stop component (-1: none), strain and direction."""

    dt: float
    max_steps: int
    skin: float
    cutoff: float
    drag: float
    overlap_limit: float
    kinematics: int
    out_comp: int
    out_next: float
    stop_comp: int
    stop_value: float
    stop_dir: float
