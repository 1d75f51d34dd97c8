"""``drive``: follow a load path with a law at one material point or many.

The Python side resolves names (law, card, path, integrator), packs the path into arrays, calls
the compiled per-law module once (:mod:`granfab.driver.codegen`) and turns its status codes into
a :class:`~granfab.driver.result.DriveResult` or an :class:`~granfab.errors.UnstableError` whose
``result`` attribute carries the arrays up to the failure, the step and the state.
"""

from __future__ import annotations

import math
import time
import warnings
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np
from granfab_dem.loadpath import LoadPath

from granfab.compiling import DRIVER_SECONDS, notice_if_cold, wait_for_compile
from granfab.driver import _kernels as kn
from granfab.driver.bounds import error_floors, state_bounds
from granfab.driver.card import DriveCard, bind, for_run, load_card
from granfab.driver.cases import control_dict, step_path, write_case
from granfab.driver.codegen import family, kernels_for
from granfab.driver.integrators import Integrator, Reference, get_integrator
from granfab.driver.packing import pack_path
from granfab.driver.paths import is_run_file, resolve_path
from granfab.driver.records import DriveBuffers, PackedPath
from granfab.driver.result import COUNTER_NAMES, DriveResult, DriveStatus
from granfab.errors import InputError, UnstableError


def _cause(status: int, law, params, y, info, finfo, integ: Integrator, lo, hi) -> str:
    """Why a drive failed, and where the law's range ends if ``y`` (the state the failed step
    reached) is at that end."""
    cause = _failure_cause(status, law, params, y, info, finfo, integ, lo, hi)
    limit = law.range_limit(params, y)
    return f"{cause}; {limit}" if limit and limit not in cause else cause


def _failure_cause(status: int, law, params, y, info, finfo, integ: Integrator, lo,
                   hi) -> str:
    st = DriveStatus(status)
    idx = int(info[kn.I_INDEX])
    if st is DriveStatus.LAW_FAILURE:
        return law.explain(int(info[kn.I_LAW_STATUS]), params, y, np.zeros(3))
    if st is DriveStatus.OUT_OF_BOUNDS:
        name = law.state_names[idx]
        return (f"{name} = {finfo[kn.F_VALUE]:.6g} left its bounds [{lo[idx]:g}, {hi[idx]:g}] "
                f"even with the step cut {integ.max_cutbacks} times (overshoot)")
    if st is DriveStatus.NON_FINITE:
        return f"{law.state_names[idx]} became {finfo[kn.F_VALUE]} (non-finite)"
    if st is DriveStatus.NEWTON_FAILED:
        return f"Newton did not converge in {integ.newton_maxit} iterations"
    if st is DriveStatus.UNCONTROLLABLE:
        return ("loss of controllability: the mixed-control matrix E + S D is singular or its "
                f"determinant changed sign (cond = {finfo[kn.F_COND]:.3g}); the imposed stress "
                "cannot be carried (peak passed)")
    if st is DriveStatus.STEP_TOO_SMALL:
        return _with_law_failure(f"the adaptive substep fell below dt_min = {integ.dt_min:g}",
                                 law, params, y, info)
    if st is DriveStatus.MIXED_NOT_CONVERGED:
        return f"the mixed-control iteration did not converge in {integ.mixed_maxit} iterations"
    if st is DriveStatus.STEP_LIMIT:
        return _with_law_failure(
            f"the adaptive scheme took more than max_tiny_substeps = {integ.max_tiny_substeps} "
            f"substeps shorter than {kn.TINY:g} dt_min = {kn.TINY * integ.dt_min:g} for one path "
            "step: its steps shrank towards dt_min, as they do near a point the control cannot "
            "pass (a limit point of the law)", law, params, y, info)
    return st.name.lower()


def _with_law_failure(msg: str, law, params, y, info) -> str:
    """``msg`` with the law's last failure appended, when the scheme met one on the way."""
    if int(info[kn.I_LAW_STATUS]) != 0:
        msg += ("; the law's last failure: "
                + law.explain(int(info[kn.I_LAW_STATUS]), params, y, np.zeros(3)))
    return msg


def _failure_message(result: DriveResult, step: int, seg: int, cause: str) -> str:
    name = result.path.segments[seg].name if seg < len(result.path.segments) else "?"
    return f"segment {seg + 1} {name!r}: {cause}"


def _warm(mod, method: int, law, n_params: int, parallel: bool) -> float:
    """Compile (or load from cache) the kernel for these argument types; return the seconds.

    On a cold cache it first says so on stderr (:func:`granfab.compiling.notice_if_cold`), or
    waits for another process that is compiling the same module."""
    wait_for_compile(mod, f"the {law.name} driver")
    notice_if_cold(f"the {law.name} driver", DRIVER_SECONDS,
                   mod.drive_points if parallel else mod.drive_point)
    t0 = time.perf_counter()
    n = law.n_state
    empty, opt, lo, hi = PackedPath.empty(0), np.zeros(kn.N_OPTIONS), np.zeros(n), np.zeros(n)
    out = DriveBuffers.allocate(1, 2, n)
    if parallel:
        mod.drive_points(method, np.zeros((1, n_params)), np.zeros((1, n)), empty, opt,
                         np.ones((1, n)), lo, hi, out, np.zeros(1, np.int64),
                         np.zeros(1, np.int64))
    else:
        mod.drive_point(method, np.zeros(n_params), np.zeros(n), empty, opt, np.ones(n), lo, hi,
                        out.point(0))
    return time.perf_counter() - t0


def warm_module(mod, law, methods: str, parallel: bool = False) -> float:
    """Compile (or load) driver module ``mod`` of ``law`` for integrator family ``methods``,
    as a first drive would; return the seconds."""
    from granfab.driver.methods import Method

    method = int(Method.RK4 if methods == "explicit" else Method.BACKWARD_EULER)
    n_params = len(law.pack_parameters())
    return _warm(mod, method, law, n_params, parallel)


def _points_arrays(card: DriveCard, points: Any) -> tuple[np.ndarray, np.ndarray]:
    """(P, n_params) parameters and (P, n_state) initial states from ``points``.

    ``points`` is an int P (P copies), a mapping of parameter or initial-state names to arrays
    of length P (the rest as in the card), or a dict with ``params`` (P, n_params) and/or ``y0``
    (P, n_state) arrays.
    """
    law = card.law
    if isinstance(points, int | np.integer) and not isinstance(points, bool):
        P = int(points)
        if P < 1:
            raise InputError("must be at least 1", key="points", value=points, allowed=">= 1")
        return np.tile(card.params, (P, 1)), np.tile(card.y0, (P, 1))
    if not isinstance(points, Mapping):
        raise InputError("unknown form", key="points", value=type(points).__name__,
                         allowed="an int, or a mapping of names to arrays")
    pts = dict(points)
    params = pts.pop("params", None)
    y0 = pts.pop("y0", None)
    sizes = {len(np.atleast_1d(v)) for v in pts.values()}
    if params is not None:
        sizes.add(len(params))
    if y0 is not None:
        sizes.add(len(y0))
    if len(sizes) != 1:
        raise InputError("arrays of different lengths", key="points", value=sorted(sizes),
                         allowed="one length P for every array")
    P = sizes.pop()
    Pm = (np.tile(card.params, (P, 1)) if params is None
          else np.array(params, float).reshape(P, len(card.params)))
    pnames = law.parameter_names
    for name in list(pts):
        if name in pnames:
            spec = law.parameters[pnames.index(name)]
            values = np.asarray(pts.pop(name), float).reshape(P)
            bad = ~(np.isfinite(values) & (values >= spec.lower) & (values <= spec.upper))
            if np.any(bad):
                raise InputError("out of range", key=f"points.{name}",
                                 value=float(values[np.argmax(bad)]),
                                 allowed=f"finite, in [{spec.lower:g}, {spec.upper:g}]")
            Pm[:, law.parameter_slot(name)] = values
    for k in {0, P - 1}:  # the law's own multi-parameter checks, on the sweep's ends
        law.check_parameters(Pm[k], "points")
    if y0 is not None:
        Y = np.array(y0, float).reshape(P, law.n_state)
    elif pts:
        unknown = [k for k in pts if k not in law.state_names and k not in card.initial
                   and k not in ("stress", "strain")]
        Y = law.initial_states(Pm, dict(card.initial),
                               {name: np.atleast_1d(v) for name, v in pts.items()})
        if unknown and np.all(Y == Y[0]):
            raise InputError("not a parameter or initial-state name of the law",
                             key=f"points.{unknown[0]}", value="...",
                             allowed=", ".join([*pnames, *law.state_names]))
    else:
        Y = np.tile(card.y0, (P, 1))
        if card.initial:  # does the initial state depend on the swept parameters?
            ends = [law.initial_state(Pm[k], card.initial) for k in (0, P - 1)]
            if not all(np.array_equal(e, card.y0) for e in ends):
                for k in range(P):
                    Y[k] = law.initial_state(Pm[k], card.initial)
    return Pm, Y


def _resolve(law_or_card, params, initial, law_options=None) -> DriveCard:
    is_card = (isinstance(law_or_card, DriveCard) or hasattr(law_or_card, "__fspath__")
               or (isinstance(law_or_card, str) and law_or_card.endswith(".toml")))
    if is_card and law_options:
        raise InputError("law options come from the card's [options] table", key="law_options",
                         value=sorted(law_options), allowed="law_options with a law name or class")
    if isinstance(law_or_card, DriveCard):
        return law_or_card
    if is_card:
        return load_card(law_or_card)
    return bind(law_or_card, params, initial, law_options)


def drive(
    law_or_card: Any,
    path: LoadPath | str | Any,
    integrator: str | Integrator | type | None = None,
    rtol: float | None = None,
    points: Any = None,
    *,
    params: dict | np.ndarray | None = None,
    initial: dict | np.ndarray | None = None,
    steps: int | None = None,
    record: str | None = None,
    check: bool | None = None,
    case_file: str | None = None,
    law_options: dict[str, Any] | None = None,
    **options: Any,
) -> DriveResult:
    """Follow ``path`` with a law and return the states along it.

    Args:
        law_or_card: a model card (file or :class:`DriveCard`) or a law (name, class, instance)
            with ``params`` (dict or packed vector) and ``initial`` (the law's initial table or
            a state vector).
        path: a :class:`~granfab_dem.loadpath.LoadPath`, a path TOML or CSV file, or a DEM run
            file (its measured path: axial strain and lateral stress imposed).
        integrator: ``forward_euler``, ``heun``, ``rk4``, ``adaptive``, ``backward_euler``,
            ``reference``, or an :class:`Integrator`; ``rtol`` and ``options`` set its fields.
            None: the law's ``default_integrator`` with its ``default_rtol`` unless ``rtol`` is
            given (``rk4``; ``adaptive`` with ``rtol`` 1e-4 for ``loss_gain_cs``).
        points: None (one point), an int P, or a mapping of parameter / initial-state names to
            arrays of length P (a sweep): the path is followed at every point in parallel.
        steps: overrides the number of steps of every segment.
        record: ``"all"`` (a row per step; default for one point) or ``"final"`` (start and end
            only; default for many points, memory O(P x n_state)).
        check: raise :class:`UnstableError` (with ``.result``) when the drive fails; default
            True for one point, False for a sweep (like ``solve_ivp``, a sweep returns every
            point's status: ``result.status``, ``result.failed``, failed rows NaN).
        case_file: where to write a replayable case file when a step fails.
        law_options: the law's structural options (``pdf``, ``closure``, ``bins`` ...) when
            ``law_or_card`` names a law or is a law class.
    """
    card = _resolve(law_or_card, params, initial, law_options)
    if isinstance(path, str | Path) and is_run_file(path):
        card = for_run(card, path)
    if check is None:
        check = points is None
    lp = resolve_path(path)
    if integrator is None:
        integrator = card.law.default_integrator
        rtol = card.law.default_rtol if rtol is None else rtol
    integ = get_integrator(integrator, rtol=rtol, **options)
    record = record or ("all" if points is None else "final")
    if record not in ("all", "final"):
        raise InputError("unknown record mode", key="record", value=record,
                         allowed="all, final")
    if isinstance(integ, Reference):
        if points is not None:
            raise InputError("the reference integrator runs one point at a time", key="points",
                             value=points, allowed="None with integrator='reference'")
        from granfab.driver.reference import drive_reference  # scipy, imported on use

        result = drive_reference(card, lp, integ, steps)
    elif points is None:
        result = _drive_single(card, lp, integ, steps, record == "all")
    else:
        result = _drive_many(card, lp, integ, steps, record == "all", points)
    if result.stiff:
        warnings.warn(result.advice, RuntimeWarning, stacklevel=2)
    if not result.success and case_file and result.failed_state is not None:
        write_case(case_file, card, lp, integ, result)
        result.extra["case_file"] = str(case_file)
    if check and not result.success:
        err = UnstableError(result.message, step=result.failed_step, method=integ.name)
        err.result = result
        raise err
    return result


def _stiff_advice(integ: Integrator, counters: dict) -> tuple[bool, str]:
    run = int(np.max(counters["max_stiff_run"]))
    if math.isfinite(integ.stability_bound) and run >= integ.stiff_run:
        return True, (f"{integ.name}: the path looks stiff: h|lambda| exceeded the stability "
                      f"bound {integ.stability_bound} on {run} consecutive steps "
                      f"({int(np.sum(counters['n_stiff_steps']))} in all); use "
                      f"{integ.suggest_instead}")
    return False, ""


def state_reached(card: DriveCard, integ: Integrator, result: DriveResult, parts: int = 64,
                  levels: int = 3) -> np.ndarray:
    """The last state the failed step of ``result`` reached: the step followed again from its
    start in ``parts`` equal parts up to the part that fails, and that part again, ``levels``
    deep (a step refined to 1/parts**levels). A law's explanation names the limit there, not
    at the step's start (a stiff card may cross its range within one step)."""
    near = np.asarray(result.failed_state, float)
    for _ in range(levels):
        lp = step_path(control_dict(result.failed_control), result.failed_state,
                       int(result.failed_step or 0), result.path.name)
        start = DriveCard(card.law, card.params, np.asarray(result.failed_state, float))
        again = _drive_single(start, lp, integ, parts, True, refollow=False)
        near = again.y[-1]
        if again.success or again.failed_state is None:
            break
        result = again
    return near


def _drive_single(card, lp, integ, steps, record_all, rows=None,
                  refollow=True) -> DriveResult:
    law = card.law
    mod = kernels_for(law, family(integ.method_id))
    packed = pack_path(lp, law, card.y0, steps)
    K = (rows or packed.n_rows) if record_all else 2
    compile_s = _warm(mod, int(integ.method_id), law, len(card.params), False)
    lo, hi = state_bounds(law)
    out = DriveBuffers.allocate(1, K, law.n_state).point(0)
    t0 = time.perf_counter()
    st, nrow = mod.drive_point(int(integ.method_id), card.params, card.y0, packed,
                               integ.options_vector(), error_floors(law, card.y0), lo, hi, out)
    run_s = time.perf_counter() - t0
    if st == kn.BUFFER_FULL:
        return _drive_single(card, lp, integ, steps, record_all, rows=2 * K, refollow=refollow)
    counters = {name: int(out.cnt[i]) for i, name in COUNTER_NAMES.items()}
    stiff, advice = _stiff_advice(integ, counters)
    res = DriveResult(law, card.params, integ, lp, *out.rows(nrow), DriveStatus(st), "", counters,
                      stiff=stiff, advice=advice, compile_seconds=compile_s, run_seconds=run_s)
    if st != kn.OK:
        res.failed_step = int(out.info[kn.I_STEP])
        res.failed_state = out.fail_y.copy()
        res.failed_control = out.fail_ctl.copy()
        near = state_reached(card, integ, res) if refollow else out.fail_y
        cause = _cause(st, law, card.params, near, out.info, out.finfo, integ, lo, hi)
        if stiff:
            cause += f"; {advice}"
        res.message = _failure_message(res, res.failed_step, int(out.info[kn.I_SEGMENT]), cause)
    else:
        res.message = "the path was followed to its end" + (f"; {advice}" if stiff else "")
    return res


def _blank_after_failure(y: np.ndarray, status: np.ndarray, nrows: np.ndarray) -> None:
    """NaN in every row that holds no state: a failed point's rows from its failure on (with
    two rows, its end row: the point has no end state), every point's unused rows."""
    K = y.shape[1]
    for k in range(y.shape[0]):
        first = int(nrows[k]) if K > 2 else (1 if status[k] != kn.OK else 2)
        y[k, first:] = np.nan


def _drive_many(card, lp, integ, steps, record_all, points, rows=None) -> DriveResult:
    law = card.law
    mod = kernels_for(law, family(integ.method_id))
    Pm, Y = _points_arrays(card, points)
    P = len(Pm)
    packed = pack_path(lp, law, Y[0], steps)
    K = (rows or packed.n_rows) if record_all else 2
    compile_s = _warm(mod, int(integ.method_id), law, Pm.shape[1], True)
    lo, hi = state_bounds(law)
    out = DriveBuffers.allocate(P, K, law.n_state)
    status = np.zeros(P, np.int64)
    nrows = np.zeros(P, np.int64)
    t0 = time.perf_counter()
    mod.drive_points(int(integ.method_id), Pm, Y, packed, integ.options_vector(),
                     error_floors(law, Y), lo, hi, out, status, nrows)
    run_s = time.perf_counter() - t0
    if np.any(status == kn.BUFFER_FULL):
        return _drive_many(card, lp, integ, steps, record_all, points, rows=2 * K)
    counters = {name: out.cnt[:, i].copy() for i, name in COUNTER_NAMES.items()}
    stiff, advice = _stiff_advice(integ, counters)
    kmax = int(nrows.max())
    res = DriveResult(law, Pm, integ, lp, *out.rows(kmax), status, "", counters, stiff=stiff,
                      advice=advice, compile_seconds=compile_s, run_seconds=run_s,
                      extra={"n_rows": nrows})
    _blank_after_failure(res.y, status, nrows)
    bad = np.flatnonzero(status != kn.OK)
    if len(bad):
        k = int(bad[0])
        res.failed_step = int(out.info[k, kn.I_STEP])
        res.failed_state = out.fail_y[k].copy()
        res.failed_control = out.fail_ctl[k].copy()
        res.extra["failed_point"] = k
        near = state_reached(DriveCard(law, Pm[k], Y[k]), integ, res)
        cause = _cause(int(status[k]), law, Pm[k], near, out.info[k], out.finfo[k], integ, lo, hi)
        res.message = (f"{len(bad)} of {P} points failed; first, point {k}: "
                       + _failure_message(res, res.failed_step, int(out.info[k, kn.I_SEGMENT]),
                                          cause))
    else:
        res.message = f"the path was followed to its end at all {P} points"
    return res
