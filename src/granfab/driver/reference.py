"""The reference integrator: scipy ``solve_ivp`` (Radau or LSODA) at tight tolerance.

It follows the same path as the compiled schemes (same control rows, same compiled controlled
rate :func:`granfab.driver._kernels.controlled_rate`, same compiled stop quantity
:func:`granfab.driver._kernels.quantity`), one segment at a time, over the pseudo-time ``t`` in
[0, n] (n = the segment's steps), with output at every whole step and the stop events located by
scipy's event finder. It is slow (a Python call per rate) and only meant as the yardstick of
convergence tests and work-precision charts.

A rate the law cannot give (a trial state outside its range, e.g. a Radau stage past a stop
event or a Newton iterate with a negative density) is returned as NaN: scipy's implicit
methods then reject the step and halve it, as the compiled schemes cut back a failed attempt.
The drive fails only when scipy gives up (its step underflows) or the accepted state leaves the
law's bounds.
"""

from __future__ import annotations

import time

import numpy as np
from scipy.integrate import solve_ivp

from granfab.driver import _kernels as kn
from granfab.driver.bounds import error_floors, state_bounds
from granfab.driver.codegen import kernels_for
from granfab.driver.packing import pack_path
from granfab.driver.records import N_COUNTERS, N_CTL, N_FINFO
from granfab.driver.result import COUNTER_NAMES, DriveResult, DriveStatus


def _control_vector(X: np.ndarray, mode: int) -> np.ndarray:
    """A segment's step control in the case-file layout (:data:`N_CTL`: E, S, Rr, gs, mode), the
    same as the compiled ``record_failure`` writes."""
    ctl = np.zeros(N_CTL)
    ctl[0:9] = X[kn.X_E:kn.X_E + 3].ravel()
    ctl[9:18] = X[kn.X_S:kn.X_S + 3].ravel()
    ctl[18:21] = X[kn.X_RR]
    ctl[21:24] = X[kn.X_GS]
    ctl[24] = mode
    return ctl


def _accepted_rows(sol, n: int) -> np.ndarray:
    """The (n, k) states scipy reached at the requested output times (it returns a list, not
    an array, when it reached none of them)."""
    return sol.y if isinstance(sol.y, np.ndarray) and sol.y.size else np.zeros((n, 0))


def drive_reference(card, lp, integ, steps) -> DriveResult:
    law = card.law
    mod = kernels_for(law, "explicit")  # the controlled rate only: no integrator of its own
    packed = pack_path(lp, law, card.y0, steps)
    lo, hi = state_bounds(law)
    opt = integ.options_vector()
    cnt = np.zeros(N_COUNTERS, np.int64)
    finfo = np.zeros(N_FINFO)
    floor = error_floors(law, card.y0)
    y = card.y0.copy()
    rows, segs, nfev = [y.copy()], [0], [0]
    status, message, failed = DriveStatus.SUCCESS, "the path was followed to its end", None
    t_start = time.perf_counter()
    nlu = njev = 0
    gstep = 0
    qbuf = np.zeros(kn.N_OUTPUTS_MAX)
    failed_ctl = None
    for s, seg in enumerate(lp.segments):
        E, S, R = seg.linear_form(y[0:3], y[3:6])
        nst = int(packed.seg_steps[s])
        if packed.seg_inc[s] > 0:
            nst = seg.n_steps(y[0:3], y[3:6], lp.default_steps)
        mode = int(packed.seg_mode[s])
        gs = (np.asarray(seg.given_stress) - y[3:6]) / nst if mode == kn.GIVEN else np.zeros(3)
        X = np.zeros((kn.N_X, 3))  # the control rows in the compiled layout, once a segment
        X[kn.X_E:kn.X_E + 3] = E
        X[kn.X_S:kn.X_S + 3] = S
        X[kn.X_EINV:kn.X_EINV + 3] = np.linalg.inv(E) if mode != kn.MIXED else 0.0
        X[kn.X_RR] = R / nst
        X[kn.X_GS] = gs
        W = np.zeros((kn.N_WORK, law.n_state))
        aux = np.zeros(kn.N_AUX)
        out = np.empty(law.n_state)
        bad = {}

        def fun(t, yy, X=X, mode=mode, W=W, aux=aux, out=out, bad=bad):
            st = mod.controlled_rate(card.params, np.ascontiguousarray(yy), X, mode, out, W, aux,
                                     cnt, opt, finfo)
            if st == kn.OK:
                return out.copy()
            bad["status"] = st  # the latest refusal, named if scipy gives up
            return np.full_like(out, np.nan)

        events = []
        for ev in seg.stop:
            code = int(packed.stop_code[s, lp.segments[s].stop.index(ev)])

            def g(t, yy, code=code, ev=ev):
                value = mod.quantity(code, np.ascontiguousarray(yy), card.params, qbuf)
                return ev.direction * (value - ev.value)

            g.terminal, g.direction = True, 1
            events.append(g)
        if any(e(0.0, y) >= 0.0 for e in events):
            if seg.on_stop == "end":
                break
            continue
        atol = integ.atol * np.maximum(np.abs(y), floor * 1e6)
        try:
            sol = solve_ivp(fun, (0.0, float(nst)), y, method=integ.method, rtol=integ.rtol,
                            atol=atol, t_eval=np.arange(1.0, nst + 1.0), events=events or None)
        except ValueError as exc:  # scipy refuses a non-finite Jacobian in its Newton solve
            status = DriveStatus(kn.NON_FINITE)
            message = (f"step {gstep + 1} (segment {s + 1} {seg.name!r}): scipy "
                       f"{integ.method}: {exc} (a non-finite rate or Jacobian inside the "
                       "implicit solve)")
            failed = y.copy()
            failed_ctl = _control_vector(X, mode)
            break
        cnt[kn.C_RHS] += sol.nfev
        nlu += getattr(sol, "nlu", 0)
        njev += getattr(sol, "njev", 0)
        accepted = _accepted_rows(sol, law.n_state)
        if sol.status < 0:
            # keep the rows scipy did accept, fail at the first step it could not finish
            for k in range(accepted.shape[1]):
                rows.append(accepted[:, k].copy())
                segs.append(s)
                nfev.append(0)
            gstep += accepted.shape[1]
            y = rows[-1].copy()
            status = DriveStatus(bad.get("status", kn.NON_FINITE))
            cause = (law.explain(int(aux[kn.A_LAW_STATUS]), card.params, y, np.zeros(3))
                     if status is DriveStatus.LAW_FAILURE else status.name.lower())
            message = (f"step {gstep} (segment {s + 1} {seg.name!r}): scipy {integ.method}: "
                       f"{sol.message}; the controlled rate's last refusal: {cause}")
            failed = y.copy()
            failed_ctl = _control_vector(X, mode)
            break
        for k in range(accepted.shape[1]):
            rows.append(accepted[:, k].copy())
            segs.append(s)
            nfev.append(0)
        gstep += accepted.shape[1]
        stopped = bool(events) and any(len(te) for te in sol.t_events)
        if stopped:
            yev = next(ye[0] for ye in sol.y_events if len(ye))
            rows.append(yev.copy())
            segs.append(s)
            nfev.append(0)
        y = rows[-1].copy()
        nfev[-1] = sol.nfev
        if np.any(y < lo) or np.any(y > hi):
            status = DriveStatus.OUT_OF_BOUNDS
            message = f"segment {s + 1} {seg.name!r}: the state left its bounds"
            failed = y.copy()
            failed_ctl = _control_vector(X, mode)
            break
        if stopped and seg.on_stop == "end":
            break
    counters = {name: int(cnt[i]) for i, name in COUNTER_NAMES.items()}
    counters["n_rows"] = len(rows)
    counters["n_lu"] = int(nlu)
    counters["n_jac"] = int(njev)
    Y = np.array(rows)
    res = DriveResult(law, card.params, integ, lp, Y, np.array(segs), np.zeros(len(rows),
                      np.int64), np.array(nfev), np.zeros(len(rows)), status, message, counters,
                      run_seconds=time.perf_counter() - t_start)
    if failed is not None:
        res.failed_step = gstep
        res.failed_state = failed
        res.failed_control = failed_ctl
    return res
