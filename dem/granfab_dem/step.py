"""The time-stepping kernel: velocity Verlet in a deforming periodic cell, many steps per call.

One call of :func:`advance` runs up to ``max_steps`` steps entirely in compiled code and returns
a :class:`StepStatus` when Python has to act: the Verlet list needs a rebuild, an output point or
a stop condition is reached, or the run became unstable. Each step is

1. kick + drift (particles, parallel): ``v += dt/2 F/m``, ``omega += dt/2 T/I``,
   ``s += dt H_mid^-1 v``, ``H += dt Hdot``; the largest fluctuating displacement since the last
   rebuild decides whether the list is still valid (Verlet skin criterion, which also accounts
   for the cell deformation ``|H H_ref^-1 - I| * cutoff``);
2. pair forces (contact rows, parallel): geometry, the contact law (``contact_force``, bound
   per law by :mod:`granfab_dem.lawstep`; this file binds the linear one,
   :func:`granfab_dem.contact.linear_force`) with the relative velocity including the affine
   part ``L branch``, ``L = Hdot H_mid^-1`` (``kinematics = KINEMATICS_TOTAL``), or without it
   (``KINEMATICS_PECULIAR``: the dashpot and the tangential spring see the particles' own
   velocities only, as a code that remaps positions but not velocities does; the overlap still
   follows the cell); per-row forces, per-chunk dissipation, virial and make/break counts;
3. bookkeeping and control (serial): the contact virial gives the stress, the boundary work
   ``W += -dt/2 L:(S_n^T + S_n+1^T)`` (trapezoid), the strain ``eps += D dt`` with
   ``D = -sym(L)``, then the servo sets the next cell rate (:mod:`granfab_dem.control`);
4. gather + second half kick (particles, parallel, race free: each particle sums its own rows,
   :mod:`granfab_dem.table`), fused with step 1 of the next step when the call goes on.

Parallel loops run over a fixed number of chunks (``N_CHUNKS``), each summing its own partials
and reduced serially in a fixed order, so every result is bitwise independent of the thread
count.

Particles carry only the fluctuating velocity; the fictitious forces of the moving frame are
neglected (quasi-static loading, ``|L| dt << 1``), which is what makes the energy balance close
with the contact virial as the boundary power -- with the total kinematics only: with the
peculiar one the dashpots and tangential springs never see the affine motion, so the power
``sum (f - f_el n) . L branch`` of the rest of the contact force is not supplied by the cell.
"""

from __future__ import annotations

import os
from enum import IntEnum

import numpy as np
from numba import njit, prange

from granfab_dem.contact import linear_force as contact_force  # CONTACT-LAW

# Threads that wait at the end of a parallel region spin only briefly, then sleep (unless the
# user chose otherwise): each step has two regions; on a shared, oversubscribed machine threads
# spinning for libgomp's default 300000 rounds made two threads five times slower than one,
# while sleeping at once (OMP_WAIT_POLICY=PASSIVE) costs the wake-up latency at every region.
os.environ.setdefault("GOMP_SPINCOUNT", "30000")

N_CHUNKS = 64
# Reciprocal division and signed zeros only: never 'nnan'/'ninf', so the blow-up checks
# (isfinite) stay. No 'contract' either: whether LLVM fuses a product into an FMA depends on how
# many uses the product has, which differs between the fused kicks of two steps inside one call
# and the kicks at a call's end and the next call's start; without contraction a run split
# anywhere (outputs, servo updates, checkpoints) gives the same bits as an unsplit one.
FASTMATH = {"arcp", "nsz"}
# Float division by zero gives inf/nan (caught by the isfinite checks) instead of a
# ZeroDivisionError test before every division: the compiled pair loop then has no branch per
# division; the results of a finite run are the same bits.
ERROR_MODEL = "numpy"


def packed_rows(n: int, out: np.ndarray | None = None) -> np.ndarray:
    """The (n, 8) float64 scratch ``pp`` of :func:`advance`, each row on one 64-byte cache line.

    NumPy aligns a large buffer to 16 bytes only, so without this every row the pair loop reads
    straddles two cache lines. ``out`` is returned as it is when it already fits. The contents
    need not be kept: :func:`advance` rewrites every row before the pair loop reads it.
    """
    if out is not None and out.shape == (n, 8) and out.ctypes.data % 64 == 0:
        return out
    buf = np.zeros(n * 8 + 8)
    first = (-buf.ctypes.data % 64) // 8
    return buf[first:first + n * 8].reshape(n, 8)


class StepStatus(IntEnum):
    """Why :func:`advance` returned."""

    STEPS_DONE = 0
    REBUILD = 1
    OUTPUT = 2
    STOP = 3
    UNSTABLE_OVERLAP = 4
    UNSTABLE_NAN = 5


class Phase(IntEnum):
    """Where in a step :func:`advance` starts."""

    FULL = 0  # a normal step
    AFTER_DRIFT = 1  # resume after a rebuild: forces, kick, bookkeeping
    FORCES_ONLY = 2  # initial force evaluation, no time advance


# Indices into the accumulator array ``acc`` (float64).
ACC_TIME = 0
ACC_WORK = 1
ACC_STRAIN = 2  # 2, 3, 4: xx, yy, xy (compression positive, tensor shear)
ACC_OUT_PATH = 5  # integral of |D_c| dt of the output component
ACC_S_PREV = 6  # 6..9: virial Sxx, Sxy, Syx, Syy of the last force evaluation
ACC_DRAG = 10  # energy removed by the background drag (preparation only)
ACC_MAX_OVERLAP = 11  # largest overlap / smaller radius at the last force evaluation
ACC_STRESS = 12  # 12, 13, 14: contact stress xx, yy, xy at the last force evaluation
ACC_RATE = 15  # 15, 16, 17: strain rate D used in the last step
ACC_DAMP = 18  # energy dissipated by the normal dashpots
ACC_FRIC = 19  # energy dissipated by Coulomb sliding
ACC_MADE = 20  # contacts made (overlap became > 0) since the counters were last reset
ACC_BROKEN = 21  # contacts broken (overlap became <= 0)
N_ACC = 22
N_PART = 12  # columns of the per-chunk partial sums

# Relative velocity the contact law sees (``kinematics`` argument of advance).
KINEMATICS_TOTAL = 0  # v_j - v_i + L branch
KINEMATICS_PECULIAR = 1  # v_j - v_i: the affine part is left out

# Control arrays (float64, (3,) each, Voigt): see granfab_dem.control.
MODE_STRAIN_RATE = 0
MODE_STRESS = 1


@njit(cache=True, inline="always", error_model=ERROR_MODEL)
def _inv2(a00, a01, a10, a11):
    det = a00 * a11 - a01 * a10
    return a11 / det, -a01 / det, -a10 / det, a00 / det


@njit(cache=True, inline="always", fastmath=FASTMATH, error_model=ERROR_MODEL)
def _half_kick(k, v, om, frc, tq, inv_m, inv_I, dt, keep, use_drag):
    """First half kick and optional drag of particle k; stores and returns (v_x, v_y, omega)
    and the drag energy."""
    vx = v[k, 0] + 0.5 * dt * frc[k, 0] * inv_m[k]
    vy = v[k, 1] + 0.5 * dt * frc[k, 1] * inv_m[k]
    w = om[k] + 0.5 * dt * tq[k] * inv_I[k]
    edrag = 0.0
    if use_drag:
        e0 = 0.5 * ((vx * vx + vy * vy) / inv_m[k] + w * w / inv_I[k])
        vx *= keep
        vy *= keep
        w *= keep
        edrag = e0 - 0.5 * ((vx * vx + vy * vy) / inv_m[k] + w * w / inv_I[k])
    v[k, 0] = vx
    v[k, 1] = vy
    om[k] = w
    return vx, vy, w, edrag


@njit(cache=True, inline="always", fastmath=FASTMATH, error_model=ERROR_MODEL)
def _drift(k, s, s_ref, pp, vx, vy, w, dt, move):
    """Drift of particle k by ``dt`` (``move``: :func:`_next_cell`), refreshing its row of ``pp``
    (the packed copy the pair loop reads); returns |displacement since the rebuild|^2."""
    m00, m01, m10, m11, Hn00, Hn01, Hn10, Hn11 = move
    sx = s[k, 0] + dt * (m00 * vx + m01 * vy)
    sy = s[k, 1] + dt * (m10 * vx + m11 * vy)
    s[k, 0] = sx
    s[k, 1] = sy
    pp[k, 0] = sx
    pp[k, 1] = sy
    pp[k, 2] = vx
    pp[k, 3] = vy
    pp[k, 4] = w
    dsx = sx - s_ref[k, 0]
    dsy = sy - s_ref[k, 1]
    ux = Hn00 * dsx + Hn01 * dsy
    uy = Hn10 * dsx + Hn11 * dsy
    return ux * ux + uy * uy


@njit(cache=True, inline="always", fastmath=FASTMATH, error_model=ERROR_MODEL)
def _kick(k, frc, tq, v, om, inv_m, inv_I, gx, gy, t, h):
    """Store k's gathered force and torque and give it the half kick of a step ``h`` (the second
    half of a step, at a call's end or fused with the next step's first half)."""
    frc[k, 0] = gx
    frc[k, 1] = gy
    tq[k] = t
    v[k, 0] += 0.5 * h * gx * inv_m[k]
    v[k, 1] += 0.5 * h * gy * inv_m[k]
    om[k] += 0.5 * h * t * inv_I[k]


@njit(cache=True, inline="always", error_model=ERROR_MODEL)
def _gather(k, i_start, j_start, fx, fy, ft, fj, r):
    """Net force and torque on particle k: its rows as i (contiguous) and as j (the CSR, whose
    forces ``fj`` the pair loop stores in CSR order: contiguous too)."""
    gx = 0.0
    gy = 0.0
    t = 0.0
    for p in range(i_start[k], i_start[k + 1]):
        gx -= fx[p]
        gy -= fy[p]
        t += ft[p]
    for a in range(j_start[k], j_start[k + 1]):
        gx += fj[a, 0]
        gy += fj[a, 1]
        t += fj[a, 2]
    return gx, gy, -r[k] * t


@njit(cache=True, fastmath=FASTMATH, error_model=ERROR_MODEL)
def advance(pt, cell, table, params, servo, counters, opt):
    """Run up to ``opt.max_steps`` steps; returns a StepStatus value (see the module docstring).

    The records (:mod:`granfab_dem.steprecords`): ``pt`` :class:`Particles`, ``cell``
    :class:`Cell`, ``table`` the :class:`granfab_dem.table.ContactTable` (its ``pair`` and
    ``hist`` are the contact law's, :mod:`granfab_dem.contactlaw`), ``params`` the law's tuple,
    ``servo`` :class:`Servo`, ``counters`` :class:`Counters` (``istate`` [0] step counter, [1]
    phase (Phase) on entry and on exit; ``part`` per-chunk partial sums) and ``opt``
    :class:`StepOptions` (``kinematics``: KINEMATICS_TOTAL or KINEMATICS_PECULIAR).
    All arrays are updated in place. Between two steps that stay inside this call, the gather +
    second half kick of one step and the first half kick + drift of the next run in one fused
    parallel loop (two parallel regions per step).
    """
    H, Hdot, H_ref_inv = cell.H, cell.Hdot, cell.H_ref_inv
    acc, istate, part = counters.acc, counters.istate, counters.part
    dt = opt.dt
    C = part.shape[0]
    keep = 1.0 / (1.0 + opt.drag * dt)
    use_drag = opt.drag > 0.0
    phase = istate[1]
    if phase != 0:  # np.bool_: a literal would compile _pack_rows once per value
        _pack_rows(pt, C, np.bool_(True))
    else:
        _pack_rows(pt, C, np.bool_(False))
        # 1. kick + drift (only at entry; later steps fuse it with the gather)
        move = _next_cell(H, Hdot, dt)
        _kick_drift_all(pt, part, dt, keep, use_drag, move)
        if _cell_and_check(H, move, H_ref_inv, part, acc, opt.skin, opt.cutoff):
            istate[1] = 1
            return 1  # StepStatus.REBUILD
    for it in range(opt.max_steps):
        # 2. pair forces, with L = Hdot H_mid^-1 of the step just drifted
        h, L, dtf = _velocity_gradient(H, Hdot, dt, phase)
        # the affine velocity gradient the contact law sees
        if opt.kinematics == KINEMATICS_PECULIAR:
            a = (0.0, 0.0, 0.0, 0.0)
        else:
            a = L
        _pair_forces(pt.pp, table, params, part, h, a, dtf)
        # 3. bookkeeping (serial, fixed order) and control
        status = _bookkeeping(cell, servo, counters, opt, h, L, phase, it)
        if status >= 0:
            # 4a. gather + second half kick, then return to Python
            _gather_kick_all(pt, table, C, dtf)
            istate[1] = 0
            return status
        # 4b. fused: gather + second half kick of this step, first half kick + drift of the next
        move = _next_cell(H, Hdot, dt)
        _gather_kick_drift_all(pt, table, part, dt, keep, use_drag, move)
        phase = 0
        if _cell_and_check(H, move, H_ref_inv, part, acc, opt.skin, opt.cutoff):
            istate[1] = 1
            return 1  # StepStatus.REBUILD
    istate[1] = 0
    return 0


@njit(cache=True, parallel=True, fastmath=FASTMATH, error_model=ERROR_MODEL)
def _pack_rows(pt, C, full):
    """Fill the packed rows ``pp`` the pair loop reads: (s, v, omega, r) when ``full`` (a call
    that starts after a drift), else the radii only (the kick + drift writes the rest)."""
    s, v, om, r, pp = pt.s, pt.v, pt.om, pt.r, pt.pp
    n = s.shape[0]
    if full:
        for c in prange(C):
            for k in range(c * n // C, (c + 1) * n // C):
                pp[k, 0] = s[k, 0]
                pp[k, 1] = s[k, 1]
                pp[k, 2] = v[k, 0]
                pp[k, 3] = v[k, 1]
                pp[k, 4] = om[k]
                pp[k, 5] = r[k]
    else:
        for c in prange(C):
            for k in range(c * n // C, (c + 1) * n // C):
                pp[k, 5] = r[k]


@njit(cache=True, inline="always", fastmath=FASTMATH, error_model=ERROR_MODEL)
def _next_cell(H, Hdot, dt):
    """``(H_mid^-1, H_new)`` of a drift by ``dt``: ``H_new = H + dt Hdot``, H_mid the mean."""
    Hn00 = H[0, 0] + dt * Hdot[0, 0]
    Hn01 = H[0, 1] + dt * Hdot[0, 1]
    Hn10 = H[1, 0] + dt * Hdot[1, 0]
    Hn11 = H[1, 1] + dt * Hdot[1, 1]
    m00, m01, m10, m11 = _inv2(
        0.5 * (H[0, 0] + Hn00), 0.5 * (H[0, 1] + Hn01),
        0.5 * (H[1, 0] + Hn10), 0.5 * (H[1, 1] + Hn11),
    )
    return m00, m01, m10, m11, Hn00, Hn01, Hn10, Hn11


@njit(cache=True, parallel=True, fastmath=FASTMATH, error_model=ERROR_MODEL)
def _kick_drift_all(pt, part, dt, keep, use_drag, move):
    """Stage 1: half kick + drift of every particle; per chunk, the largest displacement since
    the last rebuild and the drag energy into ``part[:, 6:8]``."""
    s, v, om, frc, tq, inv_m, inv_I, s_ref, pp = (pt.s, pt.v, pt.om, pt.frc, pt.tq, pt.inv_m,
                                                  pt.inv_I, pt.s_ref, pt.pp)
    n = s.shape[0]
    C = part.shape[0]
    for c in prange(C):
        lo = c * n // C
        hi = (c + 1) * n // C
        dmax = 0.0
        edrag = 0.0
        for k in range(lo, hi):
            vx, vy, w, ed = _half_kick(k, v, om, frc, tq, inv_m, inv_I, dt, keep, use_drag)
            d2 = _drift(k, s, s_ref, pp, vx, vy, w, dt, move)
            edrag += ed
            if d2 > dmax:
                dmax = d2
        part[c, 6] = dmax
        part[c, 7] = edrag


@njit(cache=True, parallel=True, fastmath=FASTMATH, error_model=ERROR_MODEL)
def _gather_kick_drift_all(pt, table, part, dt, keep, use_drag, move):
    """Stage 4b: gather + second half kick of this step fused with stage 1 of the next."""
    s, v, om, frc, tq, r, inv_m, inv_I, s_ref, pp = pt
    i_start, j_start, fx, fy, ft, fj = (table.i_start, table.j_start, table.fx, table.fy,
                                        table.ft, table.fj)
    n = s.shape[0]
    C = part.shape[0]
    for c in prange(C):
        lo = c * n // C
        hi = (c + 1) * n // C
        dmax = 0.0
        edrag = 0.0
        for k in range(lo, hi):
            gx, gy, t = _gather(k, i_start, j_start, fx, fy, ft, fj, r)
            _kick(k, frc, tq, v, om, inv_m, inv_I, gx, gy, t, dt)
            vx, vy, w, ed = _half_kick(k, v, om, frc, tq, inv_m, inv_I, dt, keep, use_drag)
            d2 = _drift(k, s, s_ref, pp, vx, vy, w, dt, move)
            edrag += ed
            if d2 > dmax:
                dmax = d2
        part[c, 6] = dmax
        part[c, 7] = edrag


@njit(cache=True, parallel=True, fastmath=FASTMATH, error_model=ERROR_MODEL)
def _gather_kick_all(pt, table, C, h):
    """Stage 4a: gather + second half kick of a step ``h`` (the call returns after it)."""
    s, v, om, frc, tq, r, inv_m, inv_I, s_ref, pp = pt
    i_start, j_start, fx, fy, ft, fj = (table.i_start, table.j_start, table.fx, table.fy,
                                        table.ft, table.fj)
    n = s.shape[0]
    for c in prange(C):
        lo = c * n // C
        hi = (c + 1) * n // C
        for k in range(lo, hi):
            gx, gy, t = _gather(k, i_start, j_start, fx, fy, ft, fj, r)
            _kick(k, frc, tq, v, om, inv_m, inv_I, gx, gy, t, h)


@njit(cache=True, inline="always", fastmath=FASTMATH, error_model=ERROR_MODEL)
def _velocity_gradient(H, Hdot, dt, phase):
    """``(H, L, dt_force)`` for the pair forces: the cell now, ``L = Hdot H_mid^-1`` of the step
    just drifted, and the step the contact law integrates over (0 for a force evaluation)."""
    h00, h01, h10, h11 = H[0, 0], H[0, 1], H[1, 0], H[1, 1]
    q00, q01, q10, q11 = _inv2(
        h00 - 0.5 * dt * Hdot[0, 0], h01 - 0.5 * dt * Hdot[0, 1],
        h10 - 0.5 * dt * Hdot[1, 0], h11 - 0.5 * dt * Hdot[1, 1],
    )
    if phase == 2:
        L00 = L01 = L10 = L11 = 0.0
        dtf = 0.0
    else:
        L00 = Hdot[0, 0] * q00 + Hdot[0, 1] * q10
        L01 = Hdot[0, 0] * q01 + Hdot[0, 1] * q11
        L10 = Hdot[1, 0] * q00 + Hdot[1, 1] * q10
        L11 = Hdot[1, 0] * q01 + Hdot[1, 1] * q11
        dtf = dt
    return (h00, h01, h10, h11), (L00, L01, L10, L11), dtf


@njit(cache=True, parallel=True, fastmath=FASTMATH, error_model=ERROR_MODEL)
def _pair_forces(pp, table, params, part, h, a, dtf):
    """Stage 2: geometry and the contact law of every row; per chunk, the virial, the largest
    overlap, a non-finite flag, dissipation and make/break counts into ``part``.

    ``h``: the cell (H00, H01, H10, H11); ``a``: the velocity gradient the law sees.
    """
    pi, pj, kx, ky, pair, hist = table.pi, table.pj, table.kx, table.ky, table.pair, table.hist
    fn, fn_el, ft, fx, fy = table.fn, table.fn_el, table.ft, table.fx, table.fy
    slip, sliding, j_pos, fj = table.slip, table.sliding, table.j_pos, table.fj
    m = pi.shape[0]
    C = part.shape[0]
    h00, h01, h10, h11 = h
    a00, a01, a10, a11 = a
    for c in prange(C):
        lo = c * m // C
        hi = (c + 1) * m // C
        sxx = 0.0
        sxy = 0.0
        syx = 0.0
        syy = 0.0
        omax = 0.0
        bad = 0.0
        edamp = 0.0
        efric = 0.0
        made = 0.0
        broken = 0.0
        for p in range(lo, hi):
            i = pi[p]
            j = pj[p]
            dx = pp[j, 0] + kx[p] - pp[i, 0]
            dy = pp[j, 1] + ky[p] - pp[i, 1]
            lx = h00 * dx + h01 * dy
            ly = h10 * dx + h11 * dy
            d2 = lx * lx + ly * ly
            ri = pp[i, 5]
            rj = pp[j, 5]
            rs = ri + rj
            if d2 >= rs * rs:
                if fn_el[p] != 0.0:
                    broken += 1.0
                    fn_el[p] = 0.0
                    fn[p] = 0.0
                    ft[p] = 0.0
                    fx[p] = 0.0
                    fy[p] = 0.0
                    q = j_pos[p]
                    fj[q, 0] = 0.0
                    fj[q, 1] = 0.0
                    fj[q, 2] = 0.0
                    for h in range(hist.shape[1]):
                        hist[p, h] = 0.0
                    sliding[p] = 0
                continue
            d = np.sqrt(d2)
            inv_d = 1.0 / d
            nx = lx * inv_d
            ny = ly * inv_d
            ov = rs - d
            rmin = ri if ri < rj else rj
            if ov > omax * rmin:
                omax = ov / rmin
            vrx = pp[j, 2] - pp[i, 2] + a00 * lx + a01 * ly
            vry = pp[j, 3] - pp[i, 3] + a10 * lx + a11 * ly
            vn = vrx * nx + vry * ny
            vt = -vrx * ny + vry * nx - ri * pp[i, 4] - rj * pp[j, 4]
            f_el, f_n, f_t, sl, dslip, dfric = contact_force(params, pair, hist, p, ov, vn, vt,
                                                             dtf)
            if fn_el[p] == 0.0:
                made += 1.0
            fn_el[p] = f_el
            fn[p] = f_n
            ft[p] = f_t
            edamp -= (f_n - f_el) * vn
            sliding[p] = sl
            if sl:
                slip[p] += dslip
                efric += dfric
            gx = f_n * nx - f_t * ny
            gy = f_n * ny + f_t * nx
            fx[p] = gx
            fy[p] = gy
            q = j_pos[p]
            fj[q, 0] = gx
            fj[q, 1] = gy
            fj[q, 2] = f_t
            sxx += lx * gx
            sxy += lx * gy
            syx += ly * gx
            syy += ly * gy
        if not np.isfinite(sxx + sxy + syx + syy):
            bad = 1.0
        part[c, 0] = sxx
        part[c, 1] = sxy
        part[c, 2] = syx
        part[c, 3] = syy
        part[c, 4] = omax
        part[c, 5] = bad
        part[c, 8] = edamp * dtf
        part[c, 9] = efric
        part[c, 10] = made
        part[c, 11] = broken


@njit(cache=True, fastmath=FASTMATH, error_model=ERROR_MODEL)
def _bookkeeping(cell, servo, counters, opt, h, L, phase, it):
    """Stage 3 (serial, fixed order): reduce the chunks, stress, stability checks, boundary
    work, strain, the servo's next rate; returns the StepStatus to return with, or -1."""
    acc, istate, part = counters.acc, counters.istate, counters.part
    dt = opt.dt
    C = part.shape[0]
    h00, h01, h10, h11 = h
    L00, L01, L10, L11 = L
    Sxx = 0.0
    Sxy = 0.0
    Syx = 0.0
    Syy = 0.0
    omax = 0.0
    bad = 0.0
    for c in range(C):
        Sxx += part[c, 0]
        Sxy += part[c, 1]
        Syx += part[c, 2]
        Syy += part[c, 3]
        if part[c, 4] > omax:
            omax = part[c, 4]
        bad += part[c, 5]
        acc[ACC_DAMP] += part[c, 8]
        acc[ACC_FRIC] += part[c, 9]
        acc[ACC_MADE] += part[c, 10]
        acc[ACC_BROKEN] += part[c, 11]
    acc[ACC_MAX_OVERLAP] = omax
    area = h00 * h11 - h01 * h10
    acc[ACC_STRESS] = Sxx / area
    acc[ACC_STRESS + 1] = Syy / area
    acc[ACC_STRESS + 2] = 0.5 * (Sxy + Syx) / area
    status = -1
    if bad > 0.0 or not np.isfinite(Sxx + Sxy + Syx + Syy):
        status = 5  # StepStatus.UNSTABLE_NAN
    elif omax > opt.overlap_limit:
        status = 4  # StepStatus.UNSTABLE_OVERLAP
    elif phase == 2:
        status = 0
    else:
        # boundary power -sum_ab L_ab S_ba, trapezoid over the step
        p_old = -(L00 * acc[ACC_S_PREV] + L01 * acc[ACC_S_PREV + 2]
                  + L10 * acc[ACC_S_PREV + 1] + L11 * acc[ACC_S_PREV + 3])
        p_new = -(L00 * Sxx + L01 * Syx + L10 * Sxy + L11 * Syy)
        acc[ACC_WORK] += 0.5 * dt * (p_old + p_new)
        D0 = -L00
        D1 = -L11
        D2 = -0.5 * (L01 + L10)
        acc[ACC_RATE] = D0
        acc[ACC_RATE + 1] = D1
        acc[ACC_RATE + 2] = D2
        acc[ACC_STRAIN] += D0 * dt
        acc[ACC_STRAIN + 1] += D1 * dt
        acc[ACC_STRAIN + 2] += D2 * dt
        if opt.out_comp >= 0:
            acc[ACC_OUT_PATH] += abs(acc[ACC_RATE + opt.out_comp]) * dt
        acc[ACC_TIME] += dt
        istate[0] += 1
        _servo(cell.Hdot, h, servo, acc, dt)
        if opt.stop_comp >= 0 and opt.stop_dir * (acc[ACC_STRAIN + opt.stop_comp]
                                                  - opt.stop_value) >= 0.0:
            status = 3  # StepStatus.STOP
        elif opt.out_comp >= 0 and acc[ACC_OUT_PATH] >= opt.out_next:
            status = 2  # StepStatus.OUTPUT
        elif it == opt.max_steps - 1:
            status = 0  # StepStatus.STEPS_DONE
    acc[ACC_S_PREV] = Sxx
    acc[ACC_S_PREV + 1] = Sxy
    acc[ACC_S_PREV + 2] = Syx
    acc[ACC_S_PREV + 3] = Syy
    return status


@njit(cache=True, error_model=ERROR_MODEL)
def _cell_and_check(H, move, H_ref_inv, part, acc, skin, cutoff):
    """Commit the new cell (``move[4:8]``, :func:`_next_cell`), add the drag energy, and apply
    the Verlet-skin criterion."""
    Hn00, Hn01, Hn10, Hn11 = move[4], move[5], move[6], move[7]
    dmax = 0.0
    for c in range(part.shape[0]):
        if part[c, 6] > dmax:
            dmax = part[c, 6]
        acc[ACC_DRAG] += part[c, 7]
    H[0, 0] = Hn00
    H[0, 1] = Hn01
    H[1, 0] = Hn10
    H[1, 1] = Hn11
    e00 = Hn00 * H_ref_inv[0, 0] + Hn01 * H_ref_inv[1, 0] - 1.0
    e01 = Hn00 * H_ref_inv[0, 1] + Hn01 * H_ref_inv[1, 1]
    e10 = Hn10 * H_ref_inv[0, 0] + Hn11 * H_ref_inv[1, 0]
    e11 = Hn10 * H_ref_inv[0, 1] + Hn11 * H_ref_inv[1, 1] - 1.0
    enorm = np.sqrt(e00 * e00 + e01 * e01 + e10 * e10 + e11 * e11)
    return 2.0 * np.sqrt(dmax) + enorm * cutoff >= skin


@njit(cache=True, error_model=ERROR_MODEL)
def _servo(Hdot, h, servo, acc, dt):
    """Next strain rate per Voigt component (rate or PI stress servo), then Hdot = L H."""
    h00, h01, h10, h11 = h
    ctrl_mode, ctrl_value, ctrl_gain, ctrl_K = servo.mode, servo.value, servo.gain, servo.K
    ctrl_rate_max, ctrl_integral = servo.rate_max, servo.integral
    D0 = 0.0
    D1 = 0.0
    D2 = 0.0
    for comp in range(3):
        if ctrl_mode[comp] == 0:
            rate = ctrl_value[comp]
        else:
            e = (ctrl_value[comp] - acc[ACC_STRESS + comp]) / ctrl_K[comp]
            integ = ctrl_integral[comp] + e
            rate = (ctrl_gain[0] * e + ctrl_gain[1] * integ) / dt
            cap = ctrl_rate_max[comp]
            if rate > cap:
                rate = cap
            elif rate < -cap:
                rate = -cap
            else:
                ctrl_integral[comp] = integ  # anti-windup: integrate only when unsaturated
        if comp == 0:
            D0 = rate
        elif comp == 1:
            D1 = rate
        else:
            D2 = rate
    Hdot[0, 0] = -(D0 * h00 + D2 * h10)
    Hdot[0, 1] = -(D0 * h01 + D2 * h11)
    Hdot[1, 0] = -(D2 * h00 + D1 * h10)
    Hdot[1, 1] = -(D2 * h01 + D1 * h11)
