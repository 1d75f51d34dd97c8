"""The time-stepping kernel: velocity Verlet in a deforming periodic cell, many steps per call.

One call of :func:`advance` runs up to ``max_steps`` steps entirely in compiled code and returns
a :class:`StepStatus` when Python has to act: the Verlet list needs a rebuild, an output point or
a stop condition is reached, or the run became unstable. Each step is

1. kick + drift (particles, parallel): ``v += dt/2 F/m``, ``omega += dt/2 T/I``,
   ``s += dt H_mid^-1 v``, ``H += dt Hdot``; the largest fluctuating displacement since the last
   rebuild decides whether the list is still valid (Verlet skin criterion, which also accounts
   for the cell deformation ``|H H_ref^-1 - I| * cutoff``);
2. pair forces (contact rows, parallel): geometry, the contact law
   (:func:`granfab_dem.contact.linear_coulomb`) with the relative velocity including the affine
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
count. Each chunk works on views of its rows (or particles) indexed from 0, so that the compiled
loops carry no negative-index fix-up per array access; together with ``ERROR_MODEL`` (no
zero-division test per division) and the cache-line-aligned packed rows ``pp``
(:func:`packed_rows`) this saves about 5-10 % of a step with the same bits.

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

from granfab_dem.contact import linear_coulomb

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
def _kick_drift(k, v, om, frc, tq, inv_m, inv_I, s, s_ref, pp, dt, keep, use_drag,
                m00, m01, m10, m11, Hn00, Hn01, Hn10, Hn11):
    """Half kick, optional drag, drift of particle k; returns (|displacement|^2, drag energy).

    Also refreshes k's row of ``pp`` (the packed copy the pair loop reads).
    """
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
    return ux * ux + uy * uy, edrag


@njit(cache=True, inline="always", fastmath=FASTMATH, error_model=ERROR_MODEL)
def _gather_kick(k, i_start, j_start, j_row, fx, fy, ft, r, frc, tq, v, om, inv_m, inv_I, h):
    """Gather k's net force and torque into ``frc``, ``tq`` and give its velocity and spin the
    half kick of a step ``h`` (the second half of a step, at a call's end or fused with the
    next step's first half)."""
    gx, gy, t = _gather(k, i_start, j_start, j_row, fx, fy, ft, r)
    frc[k, 0] = gx
    frc[k, 1] = gy
    tq[k] = t
    v[k, 0] += 0.5 * h * gx * inv_m[k]
    v[k, 1] += 0.5 * h * gy * inv_m[k]
    om[k] += 0.5 * h * t * inv_I[k]


@njit(cache=True, inline="always")
def _gather(k, i_start, j_start, j_row, fx, fy, ft, r):
    """Net force and torque on particle k: its rows as i (contiguous) and as j (CSR)."""
    gx = 0.0
    gy = 0.0
    t = 0.0
    for p in range(i_start[k], i_start[k + 1]):
        gx -= fx[p]
        gy -= fy[p]
        t += ft[p]
    for a in range(j_start[k], j_start[k + 1]):
        p = j_row[a]
        gx += fx[p]
        gy += fy[p]
        t += ft[p]
    return gx, gy, -r[k] * t


@njit(cache=True, parallel=True, fastmath=FASTMATH, error_model=ERROR_MODEL)
def advance(
    s, v, om, frc, tq, r, inv_m, inv_I, s_ref, pp,
    H, Hdot, H_ref_inv,
    pi, pj, kx, ky, c_n, xi, fn, fn_el, ft, fx, fy, slip, sliding,
    i_start, j_start, j_row,
    params, kinematics, ctrl_mode, ctrl_value, ctrl_gain, ctrl_K, ctrl_rate_max, ctrl_integral,
    acc, istate, part,
    dt, max_steps, skin, cutoff, drag, overlap_limit,
    out_comp, out_next, stop_comp, stop_value, stop_dir,
):
    """Run up to ``max_steps`` steps; returns a StepStatus value (see the module docstring).

    ``kinematics`` (int): KINEMATICS_TOTAL or KINEMATICS_PECULIAR (module docstring).
    ``istate`` (int64): [0] step counter, [1] phase (Phase) on entry and on exit.
    ``part`` (N_CHUNKS, N_PART) float64 scratch for per-chunk partial sums.
    ``pp`` (N, 8) float64 scratch: packed (s_x, s_y, v_x, v_y, omega, r) rows, so that the pair
    loop touches one cache line per particle.
    All arrays are updated in place. Between two steps that stay inside this call, the gather +
    second half kick of one step and the first half kick + drift of the next run in one fused
    parallel loop (two parallel regions per step).
    """
    n = s.shape[0]
    m = pi.shape[0]
    C = part.shape[0]
    keep = 1.0 / (1.0 + drag * dt)
    use_drag = drag > 0.0
    phase = istate[1]
    if phase != 0:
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
        # 1. kick + drift (only at entry; later steps fuse it with the gather)
        Hn00 = H[0, 0] + dt * Hdot[0, 0]
        Hn01 = H[0, 1] + dt * Hdot[0, 1]
        Hn10 = H[1, 0] + dt * Hdot[1, 0]
        Hn11 = H[1, 1] + dt * Hdot[1, 1]
        m00, m01, m10, m11 = _inv2(
            0.5 * (H[0, 0] + Hn00), 0.5 * (H[0, 1] + Hn01),
            0.5 * (H[1, 0] + Hn10), 0.5 * (H[1, 1] + Hn11),
        )
        for c in prange(C):
            lo = c * n // C
            hi = (c + 1) * n // C
            v_c, om_c, frc_c, tq_c, inv_m_c, inv_I_c, s_c, s_ref_c, pp_c = (
                v[lo:hi], om[lo:hi], frc[lo:hi], tq[lo:hi], inv_m[lo:hi], inv_I[lo:hi],
                s[lo:hi], s_ref[lo:hi], pp[lo:hi])
            dmax = 0.0
            edrag = 0.0
            for k in range(hi - lo):
                d2, ed = _kick_drift(k, v_c, om_c, frc_c, tq_c, inv_m_c, inv_I_c, s_c, s_ref_c,
                                     pp_c, dt, keep, use_drag, m00, m01, m10, m11,
                                     Hn00, Hn01, Hn10, Hn11)
                edrag += ed
                if d2 > dmax:
                    dmax = d2
            part[c, 6] = dmax
            part[c, 7] = edrag
        if _cell_and_check(H, Hn00, Hn01, Hn10, Hn11, H_ref_inv, part, acc, skin, cutoff):
            istate[1] = 1
            return 1  # StepStatus.REBUILD
    for it in range(max_steps):
        # 2. pair forces, with L = Hdot H_mid^-1 of the step just drifted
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
        # the affine velocity gradient the contact law sees
        if kinematics == KINEMATICS_PECULIAR:
            a00 = a01 = a10 = a11 = 0.0
        else:
            a00, a01, a10, a11 = L00, L01, L10, L11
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
            # this chunk's rows as views indexed from 0: the compiler then knows every row index
            # is non-negative and drops the negative-index fix-up of each array access
            pi_c, pj_c, kx_c, ky_c = pi[lo:hi], pj[lo:hi], kx[lo:hi], ky[lo:hi]
            c_n_c, xi_c, fn_c, fn_el_c = c_n[lo:hi], xi[lo:hi], fn[lo:hi], fn_el[lo:hi]
            ft_c, fx_c, fy_c = ft[lo:hi], fx[lo:hi], fy[lo:hi]
            slip_c, sliding_c = slip[lo:hi], sliding[lo:hi]
            for p in range(hi - lo):
                i = pi_c[p]
                j = pj_c[p]
                dx = pp[j, 0] + kx_c[p] - pp[i, 0]
                dy = pp[j, 1] + ky_c[p] - pp[i, 1]
                lx = h00 * dx + h01 * dy
                ly = h10 * dx + h11 * dy
                d2 = lx * lx + ly * ly
                ri = pp[i, 5]
                rj = pp[j, 5]
                rs = ri + rj
                if d2 >= rs * rs:
                    if fn_el_c[p] != 0.0:
                        broken += 1.0
                        fn_el_c[p] = 0.0
                        fn_c[p] = 0.0
                        ft_c[p] = 0.0
                        fx_c[p] = 0.0
                        fy_c[p] = 0.0
                        xi_c[p] = 0.0
                        sliding_c[p] = 0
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
                f_el, f_n, f_t, xi_new, sl, dslip = linear_coulomb(
                    params, ov, vn, vt, xi_c[p], dtf, c_n_c[p]
                )
                if fn_el_c[p] == 0.0:
                    made += 1.0
                fn_el_c[p] = f_el
                fn_c[p] = f_n
                ft_c[p] = f_t
                xi_c[p] = xi_new
                edamp -= (f_n - f_el) * vn
                if sl:
                    sliding_c[p] = 1
                    slip_c[p] += dslip
                    efric += abs(f_t) * dslip
                elif sliding_c[p] != 0:
                    sliding_c[p] = 0
                gx = f_n * nx - f_t * ny
                gy = f_n * ny + f_t * nx
                fx_c[p] = gx
                fy_c[p] = gy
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
        # 3. bookkeeping (serial, fixed order) and control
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
        elif omax > overlap_limit:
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
            if out_comp >= 0:
                acc[ACC_OUT_PATH] += abs(acc[ACC_RATE + out_comp]) * dt
            acc[ACC_TIME] += dt
            istate[0] += 1
            _servo(Hdot, h00, h01, h10, h11, ctrl_mode, ctrl_value, ctrl_gain, ctrl_K,
                   ctrl_rate_max, ctrl_integral, acc, dt)
            if stop_comp >= 0 and stop_dir * (acc[ACC_STRAIN + stop_comp] - stop_value) >= 0.0:
                status = 3  # StepStatus.STOP
            elif out_comp >= 0 and acc[ACC_OUT_PATH] >= out_next:
                status = 2  # StepStatus.OUTPUT
            elif it == max_steps - 1:
                status = 0  # StepStatus.STEPS_DONE
        acc[ACC_S_PREV] = Sxx
        acc[ACC_S_PREV + 1] = Sxy
        acc[ACC_S_PREV + 2] = Syx
        acc[ACC_S_PREV + 3] = Syy
        if status >= 0:
            # 4a. gather + second half kick, then return to Python
            for c in prange(C):
                lo = c * n // C
                hi = (c + 1) * n // C
                i_start_c, j_start_c = i_start[lo:hi + 1], j_start[lo:hi + 1]
                r_c, frc_c, tq_c, v_c, om_c, inv_m_c, inv_I_c = (
                    r[lo:hi], frc[lo:hi], tq[lo:hi], v[lo:hi], om[lo:hi], inv_m[lo:hi],
                    inv_I[lo:hi])
                for k in range(hi - lo):
                    _gather_kick(k, i_start_c, j_start_c, j_row, fx, fy, ft, r_c, frc_c, tq_c,
                                 v_c, om_c, inv_m_c, inv_I_c, dtf)
            istate[1] = 0
            return status
        # 4b. fused: gather + second half kick of this step, first half kick + drift of the next
        Hn00 = h00 + dt * Hdot[0, 0]
        Hn01 = h01 + dt * Hdot[0, 1]
        Hn10 = h10 + dt * Hdot[1, 0]
        Hn11 = h11 + dt * Hdot[1, 1]
        m00, m01, m10, m11 = _inv2(0.5 * (h00 + Hn00), 0.5 * (h01 + Hn01),
                                   0.5 * (h10 + Hn10), 0.5 * (h11 + Hn11))
        for c in prange(C):
            lo = c * n // C
            hi = (c + 1) * n // C
            # the chunk's particles as views indexed from 0 (no negative-index fix-ups)
            i_start_c, j_start_c = i_start[lo:hi + 1], j_start[lo:hi + 1]
            r_c, frc_c, tq_c, v_c, om_c, inv_m_c, inv_I_c, s_c, s_ref_c, pp_c = (
                r[lo:hi], frc[lo:hi], tq[lo:hi], v[lo:hi], om[lo:hi], inv_m[lo:hi],
                inv_I[lo:hi], s[lo:hi], s_ref[lo:hi], pp[lo:hi])
            dmax = 0.0
            edrag = 0.0
            for k in range(hi - lo):
                _gather_kick(k, i_start_c, j_start_c, j_row, fx, fy, ft, r_c, frc_c, tq_c, v_c,
                             om_c, inv_m_c, inv_I_c, dt)
                d2, ed = _kick_drift(k, v_c, om_c, frc_c, tq_c, inv_m_c, inv_I_c, s_c, s_ref_c,
                                     pp_c, dt, keep, use_drag, m00, m01, m10, m11,
                                     Hn00, Hn01, Hn10, Hn11)
                edrag += ed
                if d2 > dmax:
                    dmax = d2
            part[c, 6] = dmax
            part[c, 7] = edrag
        phase = 0
        if _cell_and_check(H, Hn00, Hn01, Hn10, Hn11, H_ref_inv, part, acc, skin, cutoff):
            istate[1] = 1
            return 1  # StepStatus.REBUILD
    istate[1] = 0
    return 0


@njit(cache=True, error_model=ERROR_MODEL)
def _cell_and_check(H, Hn00, Hn01, Hn10, Hn11, H_ref_inv, part, acc, skin, cutoff):
    """Commit the new cell, add the drag energy, and apply the Verlet-skin criterion."""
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
def _servo(Hdot, h00, h01, h10, h11, ctrl_mode, ctrl_value, ctrl_gain, ctrl_K, ctrl_rate_max,
           ctrl_integral, acc, dt):
    """Next strain rate per Voigt component (rate or PI stress servo), then Hdot = L H."""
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
