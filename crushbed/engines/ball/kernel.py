"""Compiled inner loop of the ball engine: the BALL law (thesis ch. 3, SPEC 2-3).

One step = force-displacement over all contacts (subroutine FORD), then the law of motion over all
discs (subroutine MOTION), thesis Fig. 3.1. Everything here is numba-compiled and cached on disk;
the Python wrapper is crushbed.engines.ball.engine. `advance` is the serial kernel, the
reference; `advance_threads` runs the same step across threads and gives the same bits
(tests/test_threads.py), at the price of keeping each contact's results for ordered sums.

Conventions: for disc i in contact with body j, n is the unit vector from i's centre towards the
contact, t = (-n_y, n_x). Fn > 0 is compressive; Fs is the shear force on i along t. The force on
i is -Fn n + Fs t and on j the opposite; both get the moment +Fs * R (R their own radius).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit, prange

from crushbed.engines.ball import cell_kernel as ck
from crushbed.engines.ball import pair_list
from crushbed.engines.ball import roller_kernel as rk
from crushbed.engines.ball.cell_kernel import image

# Codes returned in diag[0] when a step goes unphysical (CELL: the periodic cell has shrunk
# below twice the largest diameter, where a disc could touch two images of another).
OK, NAN, ESCAPE, OVERLAP, CELL = 0, 1, 2, 3, 4

# How the contact dashpots are integrated (advance's `dashpot`; docs/stability.md).
EXPLICIT, IMPLICIT = 0, 1


@njit(cache=True)
def contact_law(d, vn, vt, k_n, k_s, mstar, mu, coh, fs_old, h, zeta):
    """One contact of the BALL law (SPEC 2), disc-disc or disc-wall: the normal spring k_n d,
    the shear spring incremented by k_s vt h and held to the Coulomb limit mu fn + coh, and the
    dashpots 2 zeta sqrt(m* k) on the normal and (unless slipping) shear relative velocity.

    Returns (fn, fs, fn_total, fs_total, c_n, c_s): the springs' forces (stored, and what the
    contact records report), those plus the dashpots on the lagged velocities vn, vt (what moves
    the bodies, before the implicit correction of `advance`), and the two dashpot coefficients
    (c_s = 0 while the contact slips).
    """
    fn = k_n * d
    fs = fs_old + k_s * vt * h
    fmax = mu * fn + coh
    slip = False
    if abs(fs) > fmax:
        fs = math.copysign(fmax, fs)
        slip = True
    c_n = 2.0 * zeta * math.sqrt(mstar * k_n)
    c_s = 0.0 if slip else 2.0 * zeta * math.sqrt(mstar * k_s)
    fn_t = fn - c_n * vn
    fs_t = fs + c_s * vt
    return fn, fs, fn_t, fs_t, c_n, c_s


@njit(cache=True)
def _add_dashpots(a, i, wgt, c_n, c_s, nx, ny, tx, ty, lever):
    """Add to disc i's dashpot matrix a[i] (xx, xy, yy, xw, yw, ww) `wgt` times one contact's
    dashpots: c_n n n^T on translation and c_s g g^T with g = (t, lever) on (v, w), lever = +R
    for the disc the tangent t belongs to and -R for the other one (vt = t.(v_j - v_i)
    - w_i R_i - w_j R_j)."""
    cn = wgt * c_n
    cs = wgt * c_s
    a[i, 0] += cn * nx * nx + cs * tx * tx
    a[i, 1] += cn * nx * ny + cs * tx * ty
    a[i, 2] += cn * ny * ny + cs * ty * ty
    a[i, 3] += cs * tx * lever
    a[i, 4] += cs * ty * lever
    a[i, 5] += cs * lever * lever


@njit(cache=True)
def _add_pair_dashpots(a, i, j, wi, wj, c_n, c_s, nx, ny, ri, rj):
    """_add_dashpots for both discs of a disc-disc contact (t = (-ny, nx) is i's tangent:
    lever +R_i for i, -R_j for j), the products shared."""
    xx = c_n * nx * nx + c_s * ny * ny
    xy = (c_n - c_s) * nx * ny
    yy = c_n * ny * ny + c_s * nx * nx
    sx = -c_s * ny
    sy = c_s * nx
    a[i, 0] += wi * xx
    a[i, 1] += wi * xy
    a[i, 2] += wi * yy
    a[i, 3] += wi * sx * ri
    a[i, 4] += wi * sy * ri
    a[i, 5] += wi * c_s * ri * ri
    a[j, 0] += wj * xx
    a[j, 1] += wj * xy
    a[j, 2] += wj * yy
    a[j, 3] -= wj * sx * rj
    a[j, 4] -= wj * sy * rj
    a[j, 5] += wj * c_s * rj * rj


@njit(cache=True)
def _invert(a, i, m0, i0, hh, rotation, out):
    """out[i] = the inverse of diag(m0, m0, i0) + hh A_i (xx, xy, yy, xw, yw, ww), A_i = a[i]
    disc i's dashpot matrix: symmetric positive definite, inverted by its cofactors (the
    translation block alone without rotation)."""
    a00 = m0 + hh * a[i, 0]
    a01 = hh * a[i, 1]
    a11 = m0 + hh * a[i, 2]
    if not rotation:
        rdet = 1.0 / (a00 * a11 - a01 * a01)
        out[i, 0] = a11 * rdet
        out[i, 1] = -a01 * rdet
        out[i, 2] = a00 * rdet
        out[i, 3] = out[i, 4] = out[i, 5] = 0.0
        return
    a02 = hh * a[i, 3]
    a12 = hh * a[i, 4]
    a22 = i0 + hh * a[i, 5]
    c00 = a11 * a22 - a12 * a12
    c01 = a02 * a12 - a01 * a22
    c02 = a01 * a12 - a02 * a11
    rdet = 1.0 / (a00 * c00 + a01 * c01 + a02 * c02)
    out[i, 0] = c00 * rdet
    out[i, 1] = c01 * rdet
    out[i, 2] = (a00 * a22 - a02 * a02) * rdet
    out[i, 3] = c02 * rdet
    out[i, 4] = (a01 * a02 - a00 * a12) * rdet
    out[i, 5] = (a00 * a11 - a01 * a01) * rdet


@njit(cache=True)
def _apply(inv, i, b0, b1, b2):
    """inv[i] (xx, xy, yy, xw, yw, ww of a symmetric 3x3) times (b0, b1, b2)."""
    return (inv[i, 0] * b0 + inv[i, 1] * b1 + inv[i, 3] * b2,
            inv[i, 1] * b0 + inv[i, 2] * b1 + inv[i, 4] * b2,
            inv[i, 3] * b0 + inv[i, 4] * b1 + inv[i, 5] * b2)


@njit(cache=True)
def _slip_loss(trial, fs, k_s):
    """What slip loses in one step: the Coulomb limit |fs| times the slip (|trial| - |fs|) /
    k_s, where trial is the shear spring before it was held to the limit (0 if it held)."""
    over = abs(trial) - abs(fs)
    return abs(fs) * over / k_s if over > 0.0 and k_s > 0.0 else 0.0


@njit(cache=True)
def stored_spring_energy(x, v, w, r, ks, pi, pj, pfn, pfs, wp, wang, wlen, wvel, wspin, wks,
                         wfn, wfs, h, cell, rol, rfn, rfs):
    """The energy in the springs of the contacts the last step evaluated, as its steps' work
    telescopes (BallEngine._springs): Fn d / 2 with d the overlap now, and Fs (Fs + k_s vt h)
    / (2 k_s) with vt the sliding speed now, measured as `advance` measures them (through the
    nearest images, with the cell's mean field, in a periodic cell)."""
    total = 0.0
    periodic = cell[ck.PX] != 0.0 or cell[ck.PY] != 0.0
    for p in range(pi.shape[0]):
        fn = pfn[p]
        fs = pfs[p]
        if fn == 0.0 and fs == 0.0:
            continue
        i = pi[p]
        j = pj[p]
        dx = x[j, 0] - x[i, 0]
        dy = x[j, 1] - x[i, 1]
        if periodic:
            dx = image(dx, cell[ck.LX], cell[ck.PX] != 0.0)
            dy = image(dy, cell[ck.LY], cell[ck.PY] != 0.0)
        dist = math.sqrt(dx * dx + dy * dy)
        if dist == 0.0:
            continue
        nx = dx / dist
        ny = dy / dist
        rvx = v[j, 0] - v[i, 0]
        rvy = v[j, 1] - v[i, 1]
        if periodic:
            rvx += cell[ck.EXX] * dx
            rvy += cell[ck.EYY] * dy
        vt = -rvx * ny + rvy * nx - w[i] * r[i] - w[j] * r[j]
        k_s = ks[i] * ks[j] / (ks[i] + ks[j])
        total += 0.5 * fn * (r[i] + r[j] - dist) + fs * (fs + k_s * vt * h) / (2.0 * k_s)
    for k in range(wp.shape[0]):
        ux = math.cos(wang[k])
        uy = math.sin(wang[k])
        for i in range(x.shape[0]):
            fn = wfn[i, k]
            fs = wfs[i, k]
            if fn == 0.0 and fs == 0.0:
                continue
            s = (x[i, 0] - wp[k, 0]) * ux + (x[i, 1] - wp[k, 1]) * uy
            sc = min(max(s, 0.0), wlen[k])
            qx = wp[k, 0] + sc * ux
            qy = wp[k, 1] + sc * uy
            ddx = qx - x[i, 0]
            ddy = qy - x[i, 1]
            dist = math.sqrt(ddx * ddx + ddy * ddy)
            if dist == 0.0:
                continue
            nx = ddx / dist
            ny = ddy / dist
            rvx = wvel[k, 0] - wspin[k] * (qy - wp[k, 1]) - v[i, 0]
            rvy = wvel[k, 1] + wspin[k] * (qx - wp[k, 0]) - v[i, 1]
            vt = -rvx * ny + rvy * nx - w[i] * r[i]
            k_s = ks[i] * wks[k] / (ks[i] + wks[k])
            total += 0.5 * fn * (r[i] - dist) + fs * (fs + k_s * vt * h) / (2.0 * k_s)
    for k in range(rol.shape[0]):
        rcx = rol[k, rk.CX]
        rcy = rol[k, rk.CY]
        rad = rol[k, rk.R]
        om = rol[k, rk.SPIN]
        for i in range(x.shape[0]):
            fn = rfn[i, k]
            fs = rfs[i, k]
            if fn == 0.0 and fs == 0.0:
                continue
            dx = x[i, 0] - rcx
            dy = x[i, 1] - rcy
            dist = math.sqrt(dx * dx + dy * dy)
            if dist == 0.0:
                continue
            nx = -dx / dist
            ny = -dy / dist
            qx = rcx - rad * nx
            qy = rcy - rad * ny
            rvx = rol[k, rk.VX] - om * (qy - rcy) - v[i, 0]
            rvy = rol[k, rk.VY] + om * (qx - rcx) - v[i, 1]
            vt = -rvx * ny + rvy * nx - w[i] * r[i]
            k_s = ks[i] * rol[k, rk.KS] / (ks[i] + rol[k, rk.KS])
            total += 0.5 * fn * (rad + r[i] - dist) + fs * (fs + k_s * vt * h) / (2.0 * k_s)
    return total


@njit(cache=True)
def _move_walls(h, wf, wp, wang, wvel, wspin, wmode, wmass, wspring, wdamp, wdrive, wdrive_vel):
    """Every wall's motion over a step: a kinematic one at its velocity and spin; a platen
    (wmode 1) along its normal under the bed's force wf, its spring and its dashpot (central
    differences; weightless and free of global damping, as in the pymunk engine)."""
    for k in range(wp.shape[0]):
        if wmode[k] == 1:
            ux = math.cos(wang[k])
            uy = math.sin(wang[k])
            fxk = wf[k, 0] + wspring[k] * (wdrive[k, 0] - wp[k, 0]) - wdamp[k] * wvel[k, 0]
            fyk = wf[k, 1] + wspring[k] * (wdrive[k, 1] - wp[k, 1]) - wdamp[k] * wvel[k, 1]
            vn = -wvel[k, 0] * uy + wvel[k, 1] * ux  # along the normal (-uy, ux)
            vn = vn + h * (-fxk * uy + fyk * ux) / wmass[k]  # no global damping: own dashpot
            vt = wdrive_vel[k, 0] * ux + wdrive_vel[k, 1] * uy  # along the wall: the driver's
            wvel[k, 0] = -vn * uy + vt * ux
            wvel[k, 1] = vn * ux + vt * uy
            wdrive[k, 0] += h * wdrive_vel[k, 0]
            wdrive[k, 1] += h * wdrive_vel[k, 1]
        wp[k, 0] += h * wvel[k, 0]
        wp[k, 1] += h * wvel[k, 1]
        wang[k] += h * wspin[k]


@njit(cache=True)
def build_pairs(x, r, skin, old_i, old_j, old_fs, old_n):
    """Verlet list: all pairs closer than r_i + r_j + skin, from a uniform cell grid (O(N)).

    Returns new (pi, pj, fs) sorted by key i * N + j, with the shear history of pairs that were
    already in the old list (also sorted) carried over by a merge.
    """
    n = x.shape[0]
    rmax = 0.0
    xmin = x[0, 0]
    ymin = x[0, 1]
    xmax = xmin
    ymax = ymin
    for i in range(n):
        rmax = max(rmax, r[i])
        xmin = min(xmin, x[i, 0])
        xmax = max(xmax, x[i, 0])
        ymin = min(ymin, x[i, 1])
        ymax = max(ymax, x[i, 1])
    cell = 2.0 * rmax + skin
    # A disc flung far away must not blow the grid up: keep it to about 16 cells a disc
    # (the run's detectors then stop the run for the escape).
    cell = max(cell, math.sqrt((xmax - xmin) * (ymax - ymin) / (16.0 * n + 16.0)))
    nx = int((xmax - xmin) / cell) + 1
    ny = int((ymax - ymin) / cell) + 1
    cx = np.empty(n, np.int64)
    cy = np.empty(n, np.int64)
    cid = np.empty(n, np.int64)
    for i in range(n):
        cx[i] = int((x[i, 0] - xmin) / cell)
        cy[i] = int((x[i, 1] - ymin) / cell)
        cid[i] = cx[i] * ny + cy[i]
    order, start = pair_list.by_cell(cid, nx * ny)
    cap = 8 * n + 16
    pi = np.empty(cap, np.int64)
    pj = np.empty(cap, np.int64)
    m = 0
    for i in range(n):
        for ax in range(max(cx[i] - 1, 0), min(cx[i] + 2, nx)):
            for ay in range(max(cy[i] - 1, 0), min(cy[i] + 2, ny)):
                c = ax * ny + ay
                for q in range(start[c], start[c + 1]):
                    j = order[q]
                    if j <= i:
                        continue
                    dx = x[j, 0] - x[i, 0]
                    dy = x[j, 1] - x[i, 1]
                    cut = r[i] + r[j] + skin
                    if dx * dx + dy * dy < cut * cut:
                        if m == cap:
                            pi, pj = pair_list.grow(pi, pj, m)
                            cap = pi.shape[0]
                        pi[m] = i
                        pj[m] = j
                        m += 1
    return pair_list.sorted_with_history(pi, pj, m, n, old_i, old_j, old_fs, old_n)


@njit(cache=True)
def pair_index(pi, pj, n):
    """Where each disc's pairs are in the sorted list (pi, pj), for the per-disc sums: its pairs
    as the second disc j (`jlist[jstart[d]:jstart[d + 1]]`, in list order) and as the first
    disc i (the run `istart[d]:istart[d + 1]`: the list is sorted by i). Summing a disc's
    forces over the first and then the second in that order adds them in the list's order,
    as one sweep over the pairs would (the list is sorted by i * N + j, and every pair (i, d)
    with i < d comes before every pair (d, j))."""
    npair = pi.shape[0]
    jstart = np.zeros(n + 1, np.int64)
    istart = np.zeros(n + 1, np.int64)
    for p in range(npair):
        jstart[pj[p] + 1] += 1
        istart[pi[p] + 1] += 1
    for d in range(n):
        jstart[d + 1] += jstart[d]
        istart[d + 1] += istart[d]
    fill = jstart[:n].copy()
    jlist = np.empty(npair, np.int64)
    for p in range(npair):
        d = pj[p]
        jlist[fill[d]] = p
        fill[d] += 1
    return jstart, jlist, istart


@njit(cache=True)
def _pair_arrays(npair, sweeps):
    """Per pair, what its contact gave in the step (kept for the per-disc sums): touching (1)
    or not (0), overlap ratio, slip loss, the total forces fn_t, fs_t, the dashpots c_n, c_s,
    the normal (nx, ny); with sweeps, the Jacobi corrections u (normal, shear; each side)."""
    m = npair if sweeps else 0
    return (np.zeros(npair, np.int8), np.empty(npair), np.empty(npair), np.empty(npair),
            np.empty(npair), np.empty(npair), np.empty(npair), np.empty(npair),
            np.empty(npair), np.empty((m, 4)))


@njit(cache=True)
def _pairs(lo, hi, discs, pairs, h, zeta):
    """FORD for the disc-disc pairs lo to hi - 1: the BALL law (contact_law) on each pair's
    overlap, its springs stored in pfn, pfs (0 when not touching: a contact that ended drops
    its shear history), the rest kept per pair for the per-disc sums (discs, pairs:
    advance_threads's tuples)."""
    x, v, w, r, mass, inertia, kn, ks, mu, coh, inv_m = discs
    pi, pj, pfs, pfn, touch, ratio, slip, fnt, fst, cn, cs, pnx, pny = pairs
    for p in range(lo, hi):
        i = pi[p]
        j = pj[p]
        dx = x[j, 0] - x[i, 0]
        dy = x[j, 1] - x[i, 1]
        d2 = dx * dx + dy * dy
        reach = r[i] + r[j]
        if d2 >= reach * reach or d2 == 0.0:
            pfs[p] = 0.0
            pfn[p] = 0.0
            touch[p] = 0
            continue
        dist = math.sqrt(d2)
        d = reach - dist
        ratio[p] = d / min(r[i], r[j])
        nx = dx / dist
        ny = dy / dist
        tx = -ny
        ty = nx
        rvx = v[j, 0] - v[i, 0]
        rvy = v[j, 1] - v[i, 1]
        vn = rvx * nx + rvy * ny
        vt = rvx * tx + rvy * ty - w[i] * r[i] - w[j] * r[j]
        k_s = ks[i] * ks[j] / (ks[i] + ks[j])
        fs_old = pfs[p]
        fn, fs, fn_t, fs_t, c_n, c_s = contact_law(
            d, vn, vt, kn[i] * kn[j] / (kn[i] + kn[j]), k_s,
            mass[i] * mass[j] / (mass[i] + mass[j]), min(mu[i], mu[j]),
            min(coh[i], coh[j]), fs_old, h, zeta)
        pfs[p] = fs
        pfn[p] = fn
        touch[p] = 1
        slip[p] = _slip_loss(fs_old + k_s * vt * h, fs, k_s)
        fnt[p] = fn_t
        fst[p] = fs_t
        cn[p] = c_n
        cs[p] = c_s
        pnx[p] = nx
        pny[p] = ny


@njit(cache=True)
def _discs(lo, hi, discs, pairs, index, walls, contacts, forces, gx, gy, implicit, adp, h,
           zeta):
    """For discs lo to hi - 1: each disc i's force, moment and dashpot matrix: gravity, then
    its pairs in the list's order (pair_index), then its walls in order; the sums of one
    sweep over the pairs and then the walls, added in the same order, so the same to the bit.
    near[i] says whether the disc is within reach of any wall."""
    x, v, w, r, mass, inertia, kn, ks, mu, coh, inv_m = discs
    pi, pj, pfs, pfn, touch, ratio, slip, fnt, fst, cn, cs, pnx, pny = pairs
    jstart, jlist, istart = index
    wfs_old, wfs, wfn, wtouch, wout, near = contacts
    fx, fy, mz, sfx, sfy, smz = forces
    wp, wlen, wvel, wspin, wkn, wks, wmu, wcoh, wang_u = walls
    nw = wp.shape[0]
    for i in range(lo, hi):
        ax = mass[i] * gx
        ay = mass[i] * gy
        am = 0.0
        bx = 0.0
        by = 0.0
        bm = 0.0
        if implicit:
            for q in range(6):
                adp[i, q] = 0.0
        for t in range(jstart[i], jstart[i + 1]):
            p = jlist[t]
            if touch[p] == 0:
                continue
            o = pi[p]  # i is this pair's second disc
            nx = pnx[p]
            ny = pny[p]
            tx = -ny
            ty = nx
            fn = pfn[p]
            fs = pfs[p]
            sx = -fn * nx + fs * tx
            sy = -fn * ny + fs * ty
            bx -= sx
            by -= sy
            bm += fs * r[i]
            if implicit:
                c_n = cn[p]
                c_s = cs[p]
                wj = 1.0 + mass[i] * inv_m[o]
                xx = c_n * nx * nx + c_s * ny * ny
                xy = (c_n - c_s) * nx * ny
                yy = c_n * ny * ny + c_s * nx * nx
                dsx = -c_s * ny
                dsy = c_s * nx
                adp[i, 0] += wj * xx
                adp[i, 1] += wj * xy
                adp[i, 2] += wj * yy
                adp[i, 3] -= wj * dsx * r[i]
                adp[i, 4] -= wj * dsy * r[i]
                adp[i, 5] += wj * c_s * r[i] * r[i]
            ex = -fnt[p] * nx + fst[p] * tx
            ey = -fnt[p] * ny + fst[p] * ty
            ax -= ex
            ay -= ey
            am += fst[p] * r[i]
        for p in range(istart[i], istart[i + 1]):
            if touch[p] == 0:
                continue
            o = pj[p]  # i is this pair's first disc
            nx = pnx[p]
            ny = pny[p]
            tx = -ny
            ty = nx
            fn = pfn[p]
            fs = pfs[p]
            sx = -fn * nx + fs * tx
            sy = -fn * ny + fs * ty
            bx += sx
            by += sy
            bm += fs * r[i]
            if implicit:
                c_n = cn[p]
                c_s = cs[p]
                wi = 1.0 + mass[i] * inv_m[o]
                xx = c_n * nx * nx + c_s * ny * ny
                xy = (c_n - c_s) * nx * ny
                yy = c_n * ny * ny + c_s * nx * nx
                dsx = -c_s * ny
                dsy = c_s * nx
                adp[i, 0] += wi * xx
                adp[i, 1] += wi * xy
                adp[i, 2] += wi * yy
                adp[i, 3] += wi * dsx * r[i]
                adp[i, 4] += wi * dsy * r[i]
                adp[i, 5] += wi * c_s * r[i] * r[i]
            ex = -fnt[p] * nx + fst[p] * tx
            ey = -fnt[p] * ny + fst[p] * ty
            ax += ex
            ay += ey
            am += fst[p] * r[i]
        near[i] = 0
        # FORD for disc i against each wall k, the BALL law on the overlap. wtouch[i, k] says
        # 0 (apart: the springs dropped), 1 (touching) or 2 (the disc's centre is behind the
        # wall: an escape, which stops the step: advance); a touching contact stores its new
        # springs in wfs, wfn and in wout[i, k] what the sums over contacts need: the force on
        # the disc (ex, ey), the wall's work on the disc this step and that work's dashpot
        # part, the slip loss, the overlap ratio, c_n, c_s, nx, ny.
        for k in range(nw):
            ux = wang_u[k, 0]
            uy = wang_u[k, 1]
            rx = x[i, 0] - wp[k, 0]
            ry = x[i, 1] - wp[k, 1]
            s = rx * ux + ry * uy
            hgt = -rx * uy + ry * ux  # signed distance along the inward normal
            if hgt > r[i] or s < -r[i] or s > wlen[k] + r[i]:
                wfs[i, k] = 0.0
                wfn[i, k] = 0.0
                wtouch[i, k] = 0
                continue
            near[i] = 1
            sc = min(max(s, 0.0), wlen[k])
            qx = wp[k, 0] + sc * ux
            qy = wp[k, 1] + sc * uy
            if hgt < 0.0 and s >= 0.0 and s <= wlen[k]:
                wtouch[i, k] = 2
                break
            ddx = qx - x[i, 0]
            ddy = qy - x[i, 1]
            dist = math.sqrt(ddx * ddx + ddy * ddy)
            d = r[i] - dist
            if d <= 0.0 or dist == 0.0:
                wfs[i, k] = 0.0
                wfn[i, k] = 0.0
                wtouch[i, k] = 0
                continue
            nx = ddx / dist
            ny = ddy / dist
            tx = -ny
            ty = nx
            # velocity of the wall's material point at q
            wvx = wvel[k, 0] - wspin[k] * (qy - wp[k, 1])
            wvy = wvel[k, 1] + wspin[k] * (qx - wp[k, 0])
            rvx = wvx - v[i, 0]
            rvy = wvy - v[i, 1]
            vn = rvx * nx + rvy * ny
            vt = rvx * tx + rvy * ty - w[i] * r[i]
            k_s = ks[i] * wks[k] / (ks[i] + wks[k])
            fs_old = wfs_old[i, k]
            fn, fs, fn_t, fs_t, c_n, c_s = contact_law(
                d, vn, vt, kn[i] * wkn[k] / (kn[i] + wkn[k]), k_s, mass[i],
                min(mu[i], wmu[k]), min(coh[i], wcoh[k]), fs_old, h, zeta)
            wfs[i, k] = fs
            wfn[i, k] = fn
            wtouch[i, k] = 1
            sx = -fn * nx + fs * tx
            sy = -fn * ny + fs * ty
            bx += sx
            by += sy
            bm += fs * r[i]
            if implicit:
                # a wall is not integrated with the discs: its dashpots are the disc's alone
                _add_dashpots(adp, i, 1.0, c_n, c_s, nx, ny, tx, ty, r[i])
            ex = -fn_t * nx + fs_t * tx
            ey = -fn_t * ny + fs_t * ty
            ax += ex
            ay += ey
            am += fs_t * r[i]
            wout[i, k, 0] = ex
            wout[i, k, 1] = ey
            # the wall's work on the bed at its point's velocity; its dashpot's part is also
            # the wall side of that dashpot's loss
            wout[i, k, 2] = h * (ex * wvx + ey * wvy)
            wout[i, k, 3] = h * ((ex - sx) * wvx + (ey - sy) * wvy)
            wout[i, k, 4] = _slip_loss(fs_old + k_s * vt * h, fs, k_s)
            wout[i, k, 5] = d / r[i]
            wout[i, k, 6] = c_n
            wout[i, k, 7] = c_s
            wout[i, k, 8] = nx
            wout[i, k, 9] = ny
        fx[i] = ax
        fy[i] = ay
        mz[i] = am
        sfx[i] = bx
        sfy[i] = by
        smz[i] = bm


@njit(cache=True)
def _sweeps(lo, hi, pairs, r, mass, inv_m, dq, u):
    """One Jacobi sweep's corrections from the touching pairs lo to hi - 1, (D - C) dq per
    side (see advance): u[q] = (normal on i, normal on j, shear on i, shear on j)."""
    pi, pj, pfs, pfn, touch, ratio, slip, fnt, fst, cn, cs, pnx, pny = pairs
    for q in range(lo, hi):
        if touch[q] != 1:
            continue
        i = pi[q]
        j = pj[q]
        lam = mass[i] * inv_m[j]
        lam_j = mass[j] * inv_m[i]  # 1 / l
        nx = pnx[q]
        ny = pny[q]
        gi = -(nx * dq[i, 0] + ny * dq[i, 1])
        gj = nx * dq[j, 0] + ny * dq[j, 1]
        u[q, 0] = cn[q] * (lam * gi - gj)
        u[q, 1] = cn[q] * (gj * lam_j - gi)
        if cs[q] > 0.0:
            tx = -ny
            ty = nx
            gi = -tx * dq[i, 0] - ty * dq[i, 1] - r[i] * dq[i, 2]
            gj = tx * dq[j, 0] + ty * dq[j, 1] - r[j] * dq[j, 2]
            u[q, 2] = cs[q] * (lam * gi - gj)
            u[q, 3] = cs[q] * (gj * lam_j - gi)


@njit(cache=True)
def _gathers(lo, hi, pairs, index, r, u, corr):
    """Discs lo to hi - 1 each sum their share of a sweep's corrections, in the pairs' list
    order (pair_index)."""
    pi, pj, pfs, pfn, touch, ratio, slip, fnt, fst, cn, cs, pnx, pny = pairs
    jstart, jlist, istart = index
    for i in range(lo, hi):
        c0 = 0.0
        c1 = 0.0
        c2 = 0.0
        for t in range(jstart[i], jstart[i + 1]):
            q = jlist[t]
            if touch[q] == 0:
                continue
            nx = pnx[q]
            ny = pny[q]
            c0 += nx * u[q, 1]
            c1 += ny * u[q, 1]
            if cs[q] > 0.0:
                c0 += -ny * u[q, 3]
                c1 += nx * u[q, 3]
                c2 -= r[i] * u[q, 3]
        for q in range(istart[i], istart[i + 1]):
            if touch[q] == 0:
                continue
            nx = pnx[q]
            ny = pny[q]
            c0 -= nx * u[q, 0]
            c1 -= ny * u[q, 0]
            if cs[q] > 0.0:
                c0 -= -ny * u[q, 2]
                c1 -= nx * u[q, 2]
                c2 -= r[i] * u[q, 2]
        corr[i, 0] = c0
        corr[i, 1] = c1
        corr[i, 2] = c2


@njit(cache=True)
def _solves(lo, hi, discs, forces, alpha, h, da, db, ga, rotation, solve):
    """The implicit law of motion's per-disc solve (see advance) for discs lo to hi - 1: dq[i]
    from the disc's force and its dashpot matrix, the matrix's inverse kept in pinv[i]."""
    x, v, w, r, mass, inertia, kn, ks, mu, coh, inv_m = discs
    fx, fy, mz, sfx, sfy, smz = forces
    adp, pinv, corr, dq, dq0, hh = solve
    for i in range(lo, hi):
        if adp[i, 0] + adp[i, 2] == 0.0:
            # no dashpot on this disc: eq. 3.4-3.5 as they stand
            dq[i, 0] = (v[i, 0] * da + h * fx[i] * inv_m[i]) * db - v[i, 0]
            dq[i, 1] = (v[i, 1] * da + h * fy[i] * inv_m[i]) * db - v[i, 1]
            dq[i, 2] = ((w[i] * da + h * mz[i] / inertia[i]) * db - w[i]
                        if rotation else 0.0)
            continue
        _invert(adp, i, mass[i] * ga, inertia[i] * ga, hh, rotation, pinv)
        dq[i, 0], dq[i, 1], dq[i, 2] = _apply(
            pinv, i, h * (fx[i] - alpha * mass[i] * v[i, 0]),
            h * (fy[i] - alpha * mass[i] * v[i, 1]),
            h * (mz[i] - alpha * inertia[i] * w[i]) if rotation else 0.0)


@njit(cache=True)
def _corrects(lo, hi, sweep, solve):
    """A Jacobi sweep's correction of discs lo to hi - 1: dq <- dq0 + P^-1 h/2 (D - C) dq (see
    advance); sweep 0 adds to dq, which still holds dq0."""
    adp, pinv, corr, dq, dq0, hh = solve
    for i in range(lo, hi):
        if adp[i, 0] + adp[i, 2] == 0.0:
            continue  # no dashpot: nothing to correct
        c0, c1, c2 = _apply(pinv, i, hh * corr[i, 0], hh * corr[i, 1], hh * corr[i, 2])
        if sweep == 0:
            dq[i, 0] += c0
            dq[i, 1] += c1
            dq[i, 2] += c2
        else:
            dq[i, 0] = dq0[i, 0] + c0
            dq[i, 1] = dq0[i, 1] + c1
            dq[i, 2] = dq0[i, 2] + c2


@njit(cache=True)
def _cap_and_budget(vxo, vyo, wo, vx, vy, wi, m, inertia, sfx, sfy, smz, h, alpha, gx, gy,
                    vcap):
    """A disc's step after its velocity update (vx, vy, wi) from (vxo, vyo, wo): the velocity
    cap (5.8.3), and the step's shares of the energy budget (see advance). The cap is an
    impulse m (v_capped - v) at the step's end; the disc moves at the capped velocity, so every
    force's work is at the mid-step velocity between the old and the capped one. Returns the
    capped (vx, vy), gravity's work, global damping's loss, the dashpots' part (what the
    disc's kinetic energy change leaves after the springs, gravity, damping and the cap) and
    the cap's cut. Scalars only, so inlining it costs nothing."""
    vxu = vx
    vyu = vy
    if vcap > 0.0:
        vx = min(max(vx, -vcap), vcap)
        vy = min(max(vy, -vcap), vcap)
    mvx = 0.5 * (vxo + vx)
    mvy = 0.5 * (vyo + vy)
    mw = 0.5 * (wo + wi)
    total = m * ((vx - vxo) * mvx + (vy - vyo) * mvy) + inertia * (wi - wo) * mw
    grav = h * m * (gx * mvx + gy * mvy)
    # global damping's force is -alpha m times the mean of the old and uncapped velocity
    glob = h * alpha * (m * (0.5 * (vxo + vxu) * mvx + 0.5 * (vyo + vyu) * mvy)
                        + inertia * mw * mw)
    spring = h * (sfx * mvx + sfy * mvy + smz * mw)
    cap = m * ((vxu - vx) * mvx + (vyu - vy) * mvy)
    return vx, vy, grav, glob, total + cap - spring - grav + glob, cap


@njit(cache=True)
def _moves(lo, hi, discs, forces, h, da, db, alpha, gx, gy, vcap, rotation, implicit, sweeps,
               solve, vnew, terms):
    """MOTION for discs lo to hi - 1, eq. 3.4-3.5 then the velocity cap (5.8.3): each disc's
    new velocity and spin into vnew[i] (not yet applied), and its shares of the energy budget
    into terms[i] (gravity, global damping, the dashpots' part, the cap: see advance)."""
    x, v, w, r, mass, inertia, kn, ks, mu, coh, inv_m = discs
    fx, fy, mz, sfx, sfy, smz = forces
    adp, pinv, corr, dq, dq0, hh = solve
    for i in range(lo, hi):
        vxo = v[i, 0]
        vyo = v[i, 1]
        wo = w[i]
        if implicit:
            if sweeps and adp[i, 0] + adp[i, 2] != 0.0:  # the last sweep's solve
                c0, c1, c2 = _apply(pinv, i, hh * corr[i, 0], hh * corr[i, 1], hh * corr[i, 2])
                if sweeps == 1:
                    dq[i, 0] += c0
                    dq[i, 1] += c1
                    dq[i, 2] += c2
                else:
                    dq[i, 0] = dq0[i, 0] + c0
                    dq[i, 1] = dq0[i, 1] + c1
                    dq[i, 2] = dq0[i, 2] + c2
            vx = v[i, 0] + dq[i, 0]
            vy = v[i, 1] + dq[i, 1]
            wi = w[i] + dq[i, 2] if rotation else 0.0
        else:
            vx = (v[i, 0] * da + h * fx[i] / mass[i]) * db
            vy = (v[i, 1] * da + h * fy[i] / mass[i]) * db
            wi = (w[i] * da + h * mz[i] / inertia[i]) * db if rotation else 0.0
        vx, vy, grav, glob, dash, cap = _cap_and_budget(
            vxo, vyo, wo, vx, vy, wi, mass[i], inertia[i], sfx[i], sfy[i], smz[i], h, alpha,
            gx, gy, vcap)
        terms[i, 0] = grav
        terms[i, 1] = glob
        terms[i, 2] = dash
        terms[i, 3] = cap
        vnew[i, 0] = vx
        vnew[i, 1] = vy
        vnew[i, 2] = wi


# element by element, not dst[:] = src: numba's slice assignment compiles its shape checks
# and their error messages (string formatting), seconds of a first run's compile
@njit(cache=True)
def _copy2(src, dst):
    for i in range(src.shape[0]):
        for k in range(src.shape[1]):
            dst[i, k] = src[i, k]


@njit(cache=True)
def _copy1(src, dst):
    for i in range(src.shape[0]):
        dst[i] = src[i]


# The parts of a step that advance_threads runs across threads: each part's items write only
# their own rows, so what a step gives does not depend on the number of threads or on how the
# items are shared among them.
CHUNK = 1024  # items a thread takes at a time


@njit(cache=True)
def _commits(lo, hi, x, v, w, vnew, h):
    """Discs lo to hi - 1 take their new velocity and spin, and move."""
    for i in range(lo, hi):
        v[i, 0] = vnew[i, 0]
        v[i, 1] = vnew[i, 1]
        w[i] = vnew[i, 2]
        x[i, 0] += h * vnew[i, 0]
        x[i, 1] += h * vnew[i, 1]


@njit(cache=True)
def _fars(lo, hi, x, xref, far2):
    for i in range(lo, hi):
        ddx = x[i, 0] - xref[i, 0]
        ddy = x[i, 1] - xref[i, 1]
        far2[i] = ddx * ddx + ddy * ddy


@njit(cache=True, parallel=True)
def _fars_par(n, x, xref, far2):
    for c in prange((n + CHUNK - 1) // CHUNK):
        _fars(c * CHUNK, min(n, (c + 1) * CHUNK), x, xref, far2)


@njit(cache=True, parallel=True)
def _pairs_par(n, discs, pairs, h, zeta):
    for c in prange((n + CHUNK - 1) // CHUNK):
        _pairs(c * CHUNK, min(n, (c + 1) * CHUNK), discs, pairs, h, zeta)


@njit(cache=True, parallel=True)
def _discs_par(n, discs, pairs, index, walls, contacts, forces, gx, gy, implicit, adp, h, zeta):
    for c in prange((n + CHUNK - 1) // CHUNK):
        _discs(c * CHUNK, min(n, (c + 1) * CHUNK), discs, pairs, index, walls, contacts, forces,
               gx, gy, implicit, adp, h, zeta)


@njit(cache=True, parallel=True)
def _solves_par(n, discs, forces, alpha, h, da, db, ga, rotation, solve):
    for c in prange((n + CHUNK - 1) // CHUNK):
        _solves(c * CHUNK, min(n, (c + 1) * CHUNK), discs, forces, alpha, h, da, db, ga,
                rotation, solve)


@njit(cache=True, parallel=True)
def _sweeps_par(npair, n, pairs, index, r, mass, inv_m, dq, u, corr):
    for c in prange((npair + CHUNK - 1) // CHUNK):
        _sweeps(c * CHUNK, min(npair, (c + 1) * CHUNK), pairs, r, mass, inv_m, dq, u)
    for c in prange((n + CHUNK - 1) // CHUNK):
        _gathers(c * CHUNK, min(n, (c + 1) * CHUNK), pairs, index, r, u, corr)


@njit(cache=True, parallel=True)
def _corrects_par(n, sweep, solve):
    for c in prange((n + CHUNK - 1) // CHUNK):
        _corrects(c * CHUNK, min(n, (c + 1) * CHUNK), sweep, solve)


@njit(cache=True, parallel=True)
def _moves_par(n, discs, forces, h, da, db, alpha, gx, gy, vcap, rotation, implicit, sweeps,
               solve, vnew, terms):
    for c in prange((n + CHUNK - 1) // CHUNK):
        _moves(c * CHUNK, min(n, (c + 1) * CHUNK), discs, forces, h, da, db, alpha, gx, gy,
               vcap, rotation, implicit, sweeps, solve, vnew, terms)


@njit(cache=True, parallel=True)
def _commits_par(n, x, v, w, vnew, h):
    for c in prange((n + CHUNK - 1) // CHUNK):
        _commits(c * CHUNK, min(n, (c + 1) * CHUNK), x, v, w, vnew, h)


@njit(cache=True)
def advance_threads(
    steps, h, x, v, w, r, mass, inertia, kn, ks, mu, coh,
    wp, wang, wlen, wvel, wspin, wkn, wks, wmu, wcoh,
    wmode, wmass, wspring, wdamp, wdrive, wdrive_vel,
    pi, pj, pfs, pfn, wfs, wfn, xref, skin,
    alpha, zeta, vcap, gx, gy, overlap_limit, rotation, dashpot, iterations,
    x_force, wp_force, wang_force, wall_force, energy, wall_work, diag,
):
    """`advance` across threads, to the bit: the same arguments, the same results for any
    number of threads (numba.set_num_threads). Each part of a step runs over chunks of pairs
    or discs that write only their own rows (the *_par functions); what a sweep over the pairs
    and walls adds into one sum (a disc's force and dashpots, a wall's force and work, the
    energy budget) is added in the order `advance` adds it: a disc's from its pairs in the
    list's order (pair_index) and then its walls, the budget's serially. A stop (escape,
    overlap, NaN) leaves the state `advance` leaves."""
    n = x.shape[0]
    nw = wp.shape[0]
    fx = np.zeros(n)
    fy = np.zeros(n)
    mz = np.zeros(n)
    # the springs' part of each disc's force, for the energy budget
    sfx = np.zeros(n)
    sfy = np.zeros(n)
    smz = np.zeros(n)
    da = 1.0 - 0.5 * alpha * h
    db = 1.0 / (1.0 + 0.5 * alpha * h)
    ga = 1.0 + 0.5 * alpha * h
    hh = 0.5 * h
    implicit = dashpot != EXPLICIT
    # per disc: its dashpots' matrix (xx, xy, yy, xw, yw, ww) on (vx, vy, w), for IMPLICIT
    adp = np.zeros((n if implicit else 0, 6))
    dq = np.zeros((n if implicit else 0, 3))
    pinv = np.zeros((n if implicit else 0, 6))
    inv_m = 1.0 / mass
    sweeps = iterations if implicit else 0
    dq0 = np.zeros((n if sweeps > 1 else 0, 3))
    corr = np.zeros((n if sweeps else 0, 3))
    # per disc: the new (vx, vy, w) and the energy budget's shares, applied in disc order
    vnew = np.zeros((n, 3))
    terms = np.zeros((n, 4))
    far2 = np.zeros(n)
    # disc-wall contacts: state (0 apart, 1 touching, 2 escape), what each gave, and a second
    # buffer of the shear and normal springs (the step reads the old, writes the new)
    wtouch = np.zeros((n, nw), np.int8)
    wout = np.empty((n, nw, 10))  # read only where wtouch is 1: pages never written cost nothing
    wfs_in = wfs
    wfn_in = wfn
    in_caller = True  # wfs, wfn are the caller's arrays
    wfs_b = np.empty_like(wfs)
    wfn_b = np.empty_like(wfn)
    near = np.zeros(n, np.int8)  # a disc with any wall state other than apart
    wang_u = np.zeros((nw, 2))
    jstart, jlist, istart = pair_index(pi, pj, n)
    touch, pratio, pslip, fnt, fst, cn, cs, pnx, pny, u = _pair_arrays(pi.shape[0], sweeps)
    # the arrays the per-pair and per-disc parts share, grouped (a call of more than about 30
    # arguments is compiled as a call with *args, which numba cannot inline)
    discs = (x, v, w, r, mass, inertia, kn, ks, mu, coh, inv_m)
    walls = (wp, wlen, wvel, wspin, wkn, wks, wmu, wcoh, wang_u)
    forces = (fx, fy, mz, sfx, sfy, smz)
    solve = (adp, pinv, corr, dq, dq0, hh)
    rebuilds = 0
    max_ratio = 0.0
    wf = np.zeros((nw, 2))
    for step in range(steps):
        diag[6] = step
        # Rebuild the Verlet list when any disc has moved more than half the skin.
        _fars_par(n, x, xref, far2)
        far = 0.0
        for i in range(n):
            far = max(far, far2[i])
        if far > 0.25 * skin * skin:
            pi, pj, pfs = build_pairs(x, r, skin, pi, pj, pfs, pi.shape[0])
            pfn = np.zeros(pi.shape[0])
            jstart, jlist, istart = pair_index(pi, pj, n)
            touch, pratio, pslip, fnt, fst, cn, cs, pnx, pny, u = _pair_arrays(
                pi.shape[0], sweeps)
            for i in range(n):
                xref[i, 0] = x[i, 0]
                xref[i, 1] = x[i, 1]
            rebuilds += 1
        last = step == steps - 1
        for k in range(nw):
            wf[k, 0] = 0.0
            wf[k, 1] = 0.0
            wang_u[k, 0] = math.cos(wang[k])
            wang_u[k, 1] = math.sin(wang[k])
        if last:
            for i in range(n):
                x_force[i, 0] = x[i, 0]
                x_force[i, 1] = x[i, 1]
            for k in range(nw):
                wp_force[k, 0] = wp[k, 0]
                wp_force[k, 1] = wp[k, 1]
                wang_force[k] = wang[k]
        # the springs are read from one buffer and written to the other
        wfs_new = wfs_b if step % 2 == 0 else wfs_in
        wfn_new = wfn_b if step % 2 == 0 else wfn_in
        # --- force-displacement (FORD): each pair, then each disc's sum and its walls ---
        npair = pi.shape[0]
        pairs = (pi, pj, pfs, pfn, touch, pratio, pslip, fnt, fst, cn, cs, pnx, pny)
        index = (jstart, jlist, istart)
        contacts = (wfs, wfs_new, wfn_new, wtouch, wout, near)
        _pairs_par(npair, discs, pairs, h, zeta)
        _discs_par(n, discs, pairs, index, walls, contacts, forces, gx, gy, implicit, adp,
                   h, zeta)
        # The sums over contacts, in the order of one sweep over the pairs and then the walls
        # (wall by wall, disc by disc): the same to the bit for any number of threads.
        max_ratio = 0.0
        for p in range(npair):
            if touch[p] == 1:
                energy[3] += pslip[p]
                if pratio[p] > max_ratio:
                    max_ratio = pratio[p]
        nnear = 0
        for i in range(n):
            nnear += near[i]
        order = np.empty(nnear, np.int64)
        nnear = 0
        for i in range(n):
            if near[i]:
                order[nnear] = i
                nnear += 1
        escape = -1
        for k in range(nw):
            for t in range(nnear):
                i = order[t]
                if wtouch[i, k] == 2:
                    escape = i
                    break
                if wtouch[i, k] != 1:
                    continue
                energy[3] += wout[i, k, 4]
                if wout[i, k, 5] > max_ratio:
                    max_ratio = wout[i, k, 5]
                wf[k, 0] -= wout[i, k, 0]
                wf[k, 1] -= wout[i, k, 1]
                wall_work[k] += wout[i, k, 2]
                energy[2] += wout[i, k, 3]
            if escape >= 0:
                # the springs as a sweep stopped at this contact leaves them: those of the
                # contacts before it (wall by wall, disc by disc) new, the rest as they were
                for kk in range(k + 1):
                    for j in range(n if kk < k else escape):
                        wfs[j, kk] = wfs_new[j, kk]
                        wfn[j, kk] = wfn_new[j, kk]
                if not in_caller:
                    _copy2(wfs, wfs_in)
                    _copy2(wfn, wfn_in)
                diag[0] = ESCAPE
                diag[1] = escape
                diag[2] = k
                return pi, pj, pfs, pfn
        wfs = wfs_new
        wfn = wfn_new
        in_caller = not in_caller
        if max_ratio > overlap_limit:
            diag[0] = OVERLAP
            diag[2] = max_ratio
            if not in_caller:
                _copy2(wfs, wfs_in)
                _copy2(wfn, wfn_in)
            return pi, pj, pfs, pfn
        # --- law of motion (MOTION), eq. 3.4-3.5, then the velocity cap (5.8.3) ---
        if implicit:
            # eq. 3.4-3.5 with each disc's dashpots at its mid-step velocity too:
            # (M (1 + alpha h/2) + h A / 2) dq = h (F - alpha M q(n-1/2)), dq the change of
            # q = (vx, vy, w) over the step, A the disc's weighted dashpot matrix
            _solves_par(n, discs, forces, alpha, h, da, db, ga, rotation, solve)
            # Jacobi sweeps towards time-centred dashpots on both discs' velocities,
            # (M (1 + alpha h/2) + h C / 2) dq = h (F - alpha M q): dq <- dq0 + P^-1 h/2 (D - C) dq
            # with P dq0 = h (F - alpha M q). Each sweep keeps the inertia of the scheme at least
            # the centred one's (the partial sums of its Neumann series), so the stable step
            # stays the undamped one, and it shrinks the added inertia h (D - C) / 2. The last
            # sweep's per-disc solve is done in the update below.
            if sweeps > 1:
                for i in range(n):
                    dq0[i, 0] = dq[i, 0]
                    dq0[i, 1] = dq[i, 1]
                    dq0[i, 2] = dq[i, 2]
            for sweep in range(sweeps):
                # per dashpot c g g^T (vt = g . q, g = (g_i, g_j)), the weights make
                # D - C = c [[l g_i g_i^T, -g_i g_j^T], [-g_j g_i^T, g_j g_j^T / l]],
                # l = m_i / m_j; g_i = (-n, 0), g_j = (n, 0) for the normal dashpot and
                # g_i = (-t, -R_i), g_j = (t, -R_j) for the shear one
                _sweeps_par(npair, n, pairs, index, r, mass, inv_m, dq, u, corr)
                if sweep == sweeps - 1:
                    break
                _corrects_par(n, sweep, solve)
        _moves_par(n, discs, forces, h, da, db, alpha, gx, gy, vcap, rotation, implicit,
                   sweeps, solve, vnew, terms)
        # the budget's sums in disc order; a disc whose velocity is not finite stops the step
        # there, the discs before it moved
        moved = n
        for i in range(n):
            energy[0] += terms[i, 0]
            energy[1] += terms[i, 1]
            energy[2] -= terms[i, 2]
            energy[4] += terms[i, 3]
            if not (math.isfinite(vnew[i, 0]) and math.isfinite(vnew[i, 1])
                    and math.isfinite(vnew[i, 2])):
                moved = i
                break
        _commits_par(moved, x, v, w, vnew, h)
        if moved < n:
            if not in_caller:
                _copy2(wfs, wfs_in)
                _copy2(wfn, wfn_in)
            diag[0] = NAN
            diag[1] = moved
            return pi, pj, pfs, pfn
        # The implicit part of a disc-wall dashpot, -A_c dq / 2 on the disc, is a force
        # between disc and wall: the wall gets the opposite (its load cell and its report).
        if implicit:
            for k in range(nw):
                for t in range(nnear):
                    i = order[t]
                    if wtouch[i, k] != 1:
                        continue
                    c_n = wout[i, k, 6]
                    c_s = wout[i, k, 7]
                    nx = wout[i, k, 8]
                    ny = wout[i, k, 9]
                    tx = -ny
                    ty = nx
                    lever = r[i]
                    # the contact's dashpot matrix as _add_dashpots builds it from zero
                    a0 = 0.0 + (c_n * nx * nx + c_s * tx * tx)
                    a1 = 0.0 + (c_n * nx * ny + c_s * tx * ty)
                    a2 = 0.0 + (c_n * ny * ny + c_s * ty * ty)
                    a3 = 0.0 + c_s * tx * lever
                    a4 = 0.0 + c_s * ty * lever
                    cx = 0.5 * (a0 * dq[i, 0] + a1 * dq[i, 1] + a3 * dq[i, 2])
                    cy = 0.5 * (a1 * dq[i, 0] + a2 * dq[i, 1] + a4 * dq[i, 2])
                    wf[k, 0] += cx
                    wf[k, 1] += cy
                    # on the disc -c: its work at the wall's velocity (translation; the
                    # wall's spin is left out of this small part)
                    wall_work[k] -= h * (cx * wvel[k, 0] + cy * wvel[k, 1])
                    energy[2] -= h * (cx * wvel[k, 0] + cy * wvel[k, 1])
        _move_walls(h, wf, wp, wang, wvel, wspin, wmode, wmass, wspring, wdamp, wdrive,
                    wdrive_vel)
        if last:
            for k in range(nw):
                wall_force[k, 0] = wf[k, 0]
                wall_force[k, 1] = wf[k, 1]
    if not in_caller:
        _copy2(wfs, wfs_in)
        _copy2(wfn, wfn_in)
    ke = 0.0
    for i in range(n):
        ke += 0.5 * mass[i] * (v[i, 0] ** 2 + v[i, 1] ** 2) + 0.5 * inertia[i] * w[i] ** 2
    diag[3] = rebuilds
    diag[4] = max_ratio
    diag[5] = ke
    return pi, pj, pfs, pfn


@njit(cache=True)
def _pair_buffers(npair):
    """Per touching pair, for the dashpot sweeps: i, j, m_i / m_j, m_j / m_i, c_n, c_s, n."""
    return (np.empty(npair, np.int64), np.empty(npair, np.int64), np.empty(npair),
            np.empty(npair), np.empty(npair), np.empty(npair), np.empty(npair),
            np.empty(npair))


@njit(cache=True)
def advance(
    steps, h, x, v, w, r, mass, inertia, kn, ks, mu, coh,
    wp, wang, wlen, wvel, wspin, wkn, wks, wmu, wcoh,
    wmode, wmass, wspring, wdamp, wdrive, wdrive_vel,
    pi, pj, pfs, pfn, wfs, wfn, xref, skin,
    alpha, zeta, vcap, gx, gy, overlap_limit, rotation, dashpot, iterations,
    x_force, wp_force, wang_force, wall_force, energy, wall_work, rol, rol_out, rfs, rfn,
    cell, diag,
):
    """Advance `steps` steps of length h. Arrays are updated in place except the pair list, which
    is returned (it may be rebuilt). diag receives [code, disc, value, rebuilds, max_overlap_ratio,
    kinetic_energy, step]: step is the index of the step under way, the one that stopped the
    advance when code is not OK.

    Shapes: x, v (N,2); w, r, mass, inertia, kn, ks, mu, coh (N,); walls wp, wvel (W,2); wang,
    wlen, wspin, wkn, wks, wmu, wcoh (W,); pairs pi, pj, pfs, pfn (P,); wfs, wfn (N,W);
    xref (N,2) positions at the last list build; x_force (N,2), wp_force (W,2) and wang_force
    (W,) get the positions and wall angles at which the stored forces were computed;
    wall_force (W,2) the force the bed puts on each wall in the last step.

    With rotation False the discs never spin (w stays 0): the cost of rotation can be measured.

    `rol` (K, roller_kernel.SIZE) are the rollers (roller_kernel's docstring), `rol_out`
    (K, roller_kernel.OUT) their report, rfs and rfn (N, K) the disc-roller contacts' shear and
    normal forces; K = 0 without rollers.

    `cell` (cell_kernel.SIZE,) is the periodic cell (cell_kernel's docstring): periodic along
    none, one or both sides (then no walls cross those sides), strained at its rate each step,
    its stress, its stiffness against a strain in x and its work written back; all zeros for a
    scene without one, which then runs exactly as before.

    dashpot chooses how the contact dashpots enter the law of motion (docs/stability.md):

    - EXPLICIT, BALL's (Cundall & Strack 1979): each dashpot acts on the relative velocity of
      the half step before, v(n-1/2), as the springs act on x(n). An explicit dashpot lowers
      the stable step, and the shear dashpots of a disc with n stuck contacts gang up on its
      spin (damping ratio zeta sqrt(2 n)): at FRAC 0.2 such a disc spins unstably from n = 4.
    - IMPLICIT: in each disc's dashpots its own velocity is taken at the mid-step,
      (v(n-1/2) + v(n+1/2)) / 2, as eq. 3.4-3.5 take it in the global damping, its
      neighbours' at n-1/2; the disc's share of a disc-disc dashpot is weighted by
      m_i / m* = 1 + m_i / m_j (1 against a wall). Per disc that is a 3x3 solve,
      (M (1 + alpha h/2) + h A / 2) dq = h (F - alpha M q), A the disc's weighted dashpot
      blocks on q = (vx, vy, w). Over the bed this is central differences with time-centred
      dashpots C plus an added inertia h (D - C) / 2, D the block diagonal of the A's; the
      weights make D - C positive semi-definite (per dashpot c g g^T with g = (g_i, g_j):
      D - C = c (sqrt(l) g_i, -g_j / sqrt(l))(...)^T, l = m_i / m_j), so the dashpots cannot
      lower the undamped limit omega h < 2, and since D - C vanishes on the motion of a
      single contact about its centre of mass, a two-body impact is exactly the centred
      scheme and conserves momentum. Weight 1 (plain Jacobi) leaves D - C indefinite: its
      limit falls to 0.66 of the FRAC 0.2 rule in a hexagonal lattice (docs/stability.md).
      Then `iterations` Jacobi sweeps towards dashpots centred on both discs' velocities,
      (M (1 + alpha h/2) + h C / 2) dq = h (F - alpha M q): each keeps the scheme's inertia at
      least the centred one's, so the stable step stays the undamped one, and shrinks the
      added inertia (one sweep, the engine's default, brings the trajectories at FRAC 0.2 and
      low friction back to the explicit scheme's accuracy).

    Walls with wmode 0 move at wvel (kinematic). Walls with wmode 1 are platens on a load
    cell (model.Platen): a body of mass wmass moving along its normal only, pulled by a spring
    wspring towards the driver point wdrive (which moves at wdrive_vel) and slowed by a dashpot
    wdamp to ground; the bed's force on it comes from the contacts of the same step.

    The energy budget (crushbed.sim.history.ENERGY_UNITS) is summed into energy = [gravity's
    work, global damping's loss, the contact dashpots' loss, slip's loss, the velocity cap's
    cut] and wall_work (W,), the work each wall does on the bed. Each disc's kinetic energy
    changes over a step by exactly h F.q_mid, F the force the update applied (the cap's
    impulse included) and q_mid the mean of its velocity before and after (central
    differences; the disc moves at the capped velocity, so q_mid is taken with it). F is split
    into the springs' forces, gravity, global damping (-alpha M times the mean of the old and
    the uncapped velocity), the cap and the dashpots (the rest: the explicit part and, with
    implicit dashpots, the solve's), each giving its share of h F.q_mid. A wall contact's
    forces work at the wall's point velocity; slip loses the Coulomb limit times the slip
    (|Fs trial| - limit) / k_s. BallEngine._springs states the springs' energy that this
    work telescopes to.
    """
    n = x.shape[0]
    nw = wp.shape[0]
    fx = np.zeros(n)
    fy = np.zeros(n)
    mz = np.zeros(n)
    # the springs' part of each disc's force, for the energy budget
    sfx = np.zeros(n)
    sfy = np.zeros(n)
    smz = np.zeros(n)
    da = 1.0 - 0.5 * alpha * h
    db = 1.0 / (1.0 + 0.5 * alpha * h)
    implicit = dashpot != EXPLICIT
    # per disc: its dashpots' matrix (xx, xy, yy, xw, yw, ww) on (vx, vy, w), for IMPLICIT
    adp = np.zeros((n if implicit else 0, 6))
    # the disc-wall contacts of the step, for the wall's share of the implicit correction:
    # disc, wall, and that contact's weighted dashpot matrix
    # (rollers after the walls: k = nw + roller), and the point the contact is at
    nr = rol.shape[0]
    nb = nw + nr
    wc_i = np.empty(n * nb if implicit else 0, np.int64)
    wc_k = np.empty(n * nb if implicit else 0, np.int64)
    wc_a = np.empty((n * nb if implicit else 0, 6))
    wc_q = np.empty((n * nb if implicit and nr else 0, 2))
    dq = np.zeros((n if implicit else 0, 3))
    pinv = np.zeros((n if implicit else 0, 6))
    inv_m = 1.0 / mass
    # the touching disc-disc contacts of the step and their dashpots, for the iterations
    sweeps = iterations if implicit else 0
    dq0 = np.zeros((n if sweeps > 1 else 0, 3))
    corr = np.zeros((n if sweeps else 0, 3))
    npair = pi.shape[0] if sweeps else 0
    a_i, a_j, a_l, a_li, acn, acs, a_nx, a_ny = _pair_buffers(npair)
    rebuilds = 0
    max_ratio = 0.0
    wf = np.zeros((nw, 2))
    rf = np.zeros((nr, 3))  # the bed's force and moment on each roller in the step
    periodic = cell[ck.PX] != 0.0 or cell[ck.PY] != 0.0
    px = cell[ck.PX] != 0.0
    py = cell[ck.PY] != 0.0
    # how far the Verlet list reaches, 2 r_max + skin (the periodic cell's staleness test)
    list_reach = skin
    for i in range(n):
        list_reach = max(list_reach, 2.0 * r[i] + skin)
    for step in range(steps):
        diag[6] = step
        # Rebuild the Verlet list when any disc has moved more than half the skin.
        if periodic:
            stale = ck.list_is_stale(x, xref, cell, list_reach, skin)
        else:
            far = 0.0
            for i in range(n):
                ddx = x[i, 0] - xref[i, 0]
                ddy = x[i, 1] - xref[i, 1]
                far = max(far, ddx * ddx + ddy * ddy)
            stale = far > 0.25 * skin * skin
        if stale:
            if periodic:
                pi, pj, pfs = ck.build_pairs_cell(x, r, skin, cell, pi, pj, pfs, pi.shape[0])
                cell[ck.LXREF] = cell[ck.LX]
                cell[ck.LYREF] = cell[ck.LY]
            else:
                pi, pj, pfs = build_pairs(x, r, skin, pi, pj, pfs, pi.shape[0])
            pfn = np.zeros(pi.shape[0])
            if sweeps:
                npair = pi.shape[0]
                a_i, a_j, a_l, a_li, acn, acs, a_nx, a_ny = _pair_buffers(npair)
            _copy2(x, xref)
            rebuilds += 1
        last = step == steps - 1
        for i in range(n):
            fx[i] = mass[i] * gx
            fy[i] = mass[i] * gy
            mz[i] = 0.0
            sfx[i] = 0.0
            sfy[i] = 0.0
            smz[i] = 0.0
            if implicit:
                for q in range(6):
                    adp[i, q] = 0.0
        wf[:, :] = 0.0
        rf[:, :] = 0.0
        nwc = 0
        nact = 0
        if last:
            _copy2(x, x_force)
            _copy2(wp, wp_force)
            _copy1(wang, wang_force)
        max_ratio = 0.0
        # the cell's stress (contact part), stiffness against a strain in x, and work
        cxx = cyy = cxy = kxx = cwork = 0.0
        # --- force-displacement, disc-disc (FORD) ---
        for p in range(pi.shape[0]):
            i = pi[p]
            j = pj[p]
            dx = x[j, 0] - x[i, 0]
            dy = x[j, 1] - x[i, 1]
            if periodic:
                dx = image(dx, cell[ck.LX], px)
                dy = image(dy, cell[ck.LY], py)
            d2 = dx * dx + dy * dy
            reach = r[i] + r[j]
            if d2 >= reach * reach or d2 == 0.0:
                pfs[p] = 0.0  # not touching: a contact that ended drops its shear history
                pfn[p] = 0.0
                continue
            dist = math.sqrt(d2)
            d = reach - dist
            ratio = d / min(r[i], r[j])
            if ratio > max_ratio:
                max_ratio = ratio
            nx = dx / dist
            ny = dy / dist
            tx = -ny
            ty = nx
            rvx = v[j, 0] - v[i, 0]
            rvy = v[j, 1] - v[i, 1]
            if periodic:  # the cell's mean field between the two centres
                rvx += cell[ck.EXX] * dx
                rvy += cell[ck.EYY] * dy
            vn = rvx * nx + rvy * ny
            vt = rvx * tx + rvy * ty - w[i] * r[i] - w[j] * r[j]
            k_s = ks[i] * ks[j] / (ks[i] + ks[j])
            fs_old = pfs[p]
            fn, fs, fn_t, fs_t, c_n, c_s = contact_law(
                d, vn, vt, kn[i] * kn[j] / (kn[i] + kn[j]), k_s,
                mass[i] * mass[j] / (mass[i] + mass[j]), min(mu[i], mu[j]),
                min(coh[i], coh[j]), fs_old, h, zeta)
            pfs[p] = fs
            pfn[p] = fn
            energy[3] += _slip_loss(fs_old + k_s * vt * h, fs, k_s)
            sx = -fn * nx + fs * tx
            sy = -fn * ny + fs * ty
            sfx[i] += sx
            sfy[i] += sy
            sfx[j] -= sx
            sfy[j] -= sy
            smz[i] += fs * r[i]
            smz[j] += fs * r[j]
            if implicit:
                # each disc's share weighted by m_i / m* = 1 + m_i / m_j (see the docstring)
                lam = mass[i] * inv_m[j]
                _add_pair_dashpots(adp, i, j, 1.0 + lam, 1.0 + mass[j] * inv_m[i], c_n, c_s,
                                   nx, ny, r[i], r[j])
                if sweeps:
                    a_i[nact] = i
                    a_j[nact] = j
                    a_l[nact] = lam
                    a_li[nact] = mass[j] * inv_m[i]
                    acn[nact] = c_n
                    acs[nact] = c_s
                    a_nx[nact] = nx
                    a_ny[nact] = ny
                    nact += 1
            ex = -fn_t * nx + fs_t * tx
            ey = -fn_t * ny + fs_t * ty
            fx[i] += ex
            fy[i] += ey
            fx[j] -= ex
            fy[j] -= ey
            mz[i] += fs_t * r[i]
            mz[j] += fs_t * r[j]
            if periodic:
                # sigma = (1/A) sum f_j (x) d, f_j = -(ex, ey) the force on j: compressive +
                cxx -= ex * dx
                cyy -= ey * dy
                cxy -= 0.5 * (ex * dy + ey * dx)
                kxx += kn[i] * kn[j] / (kn[i] + kn[j]) * nx * nx * dx * dx
                # the strain's part E d h of the relative motion, against the springs (at
                # the mean of the rates of the half steps before and after: ck.EXX_BEFORE)
                cwork += 0.5 * h * (sx * (cell[ck.EXX] + cell[ck.EXX_BEFORE]) * dx
                                    + sy * (cell[ck.EYY] + cell[ck.EYY_BEFORE]) * dy)
        # --- force-displacement, disc-wall ---
        for k in range(nw):
            ux = math.cos(wang[k])
            uy = math.sin(wang[k])
            for i in range(n):
                rx = x[i, 0] - wp[k, 0]
                ry = x[i, 1] - wp[k, 1]
                s = rx * ux + ry * uy
                hgt = -rx * uy + ry * ux  # signed distance along the inward normal
                if hgt > r[i] or s < -r[i] or s > wlen[k] + r[i]:
                    wfs[i, k] = 0.0
                    wfn[i, k] = 0.0
                    continue
                sc = min(max(s, 0.0), wlen[k])
                qx = wp[k, 0] + sc * ux
                qy = wp[k, 1] + sc * uy
                if hgt < 0.0 and s >= 0.0 and s <= wlen[k]:
                    diag[0] = ESCAPE
                    diag[1] = i
                    diag[2] = k
                    return pi, pj, pfs, pfn
                ddx = qx - x[i, 0]
                ddy = qy - x[i, 1]
                dist = math.sqrt(ddx * ddx + ddy * ddy)
                d = r[i] - dist
                if d <= 0.0 or dist == 0.0:
                    wfs[i, k] = 0.0
                    wfn[i, k] = 0.0
                    continue
                ratio = d / r[i]
                if ratio > max_ratio:
                    max_ratio = ratio
                nx = ddx / dist
                ny = ddy / dist
                tx = -ny
                ty = nx
                # velocity of the wall's material point at q
                wvx = wvel[k, 0] - wspin[k] * (qy - wp[k, 1])
                wvy = wvel[k, 1] + wspin[k] * (qx - wp[k, 0])
                rvx = wvx - v[i, 0]
                rvy = wvy - v[i, 1]
                vn = rvx * nx + rvy * ny
                vt = rvx * tx + rvy * ty - w[i] * r[i]
                k_s = ks[i] * wks[k] / (ks[i] + wks[k])
                fs_old = wfs[i, k]
                fn, fs, fn_t, fs_t, c_n, c_s = contact_law(
                    d, vn, vt, kn[i] * wkn[k] / (kn[i] + wkn[k]), k_s, mass[i],
                    min(mu[i], wmu[k]), min(coh[i], wcoh[k]), fs_old, h, zeta)
                wfs[i, k] = fs
                wfn[i, k] = fn
                energy[3] += _slip_loss(fs_old + k_s * vt * h, fs, k_s)
                sx = -fn * nx + fs * tx
                sy = -fn * ny + fs * ty
                sfx[i] += sx
                sfy[i] += sy
                smz[i] += fs * r[i]
                if implicit:
                    # a wall is not integrated with the discs: its dashpots are the disc's alone
                    _add_dashpots(adp, i, 1.0, c_n, c_s, nx, ny, tx, ty, r[i])
                    wc_i[nwc] = i
                    wc_k[nwc] = k
                    for q in range(6):
                        wc_a[nwc, q] = 0.0
                    _add_dashpots(wc_a, nwc, 1.0, c_n, c_s, nx, ny, tx, ty, r[i])
                    nwc += 1
                ex = -fn_t * nx + fs_t * tx
                ey = -fn_t * ny + fs_t * ty
                fx[i] += ex
                fy[i] += ey
                mz[i] += fs_t * r[i]
                wf[k, 0] -= ex
                wf[k, 1] -= ey
                # the wall's work on the bed at its point's velocity; its dashpot's part is
                # also the wall side of that dashpot's loss
                wall_work[k] += h * (ex * wvx + ey * wvy)
                energy[2] += h * ((ex - sx) * wvx + (ey - sy) * wvy)
                if periodic:  # -(1/A) (q - x_i) (x) F on the disc
                    cxx -= ddx * ex
                    cyy -= ddy * ey
                    cxy -= 0.5 * (ddx * ey + ddy * ex)
        # --- force-displacement, disc-roller: the walls' law at the rim (roller_kernel) ---
        for k in range(nr):
            rcx = rol[k, rk.CX]
            rcy = rol[k, rk.CY]
            rad = rol[k, rk.R]
            om = rol[k, rk.SPIN]
            for i in range(n):
                dx = x[i, 0] - rcx
                dy = x[i, 1] - rcy
                d2 = dx * dx + dy * dy
                touch = rad + r[i]
                if d2 >= touch * touch or d2 == 0.0:
                    rfs[i, k] = 0.0
                    rfn[i, k] = 0.0
                    continue
                dist = math.sqrt(d2)
                d = touch - dist
                ratio = d / r[i]
                if ratio > max_ratio:
                    max_ratio = ratio
                nx = -dx / dist  # from the disc's centre towards the roller's
                ny = -dy / dist
                tx = -ny
                ty = nx
                qx = rcx - rad * nx  # the contact, on the rim
                qy = rcy - rad * ny
                wvx = rol[k, rk.VX] - om * (qy - rcy)
                wvy = rol[k, rk.VY] + om * (qx - rcx)
                rvx = wvx - v[i, 0]
                rvy = wvy - v[i, 1]
                vn = rvx * nx + rvy * ny
                vt = rvx * tx + rvy * ty - w[i] * r[i]
                k_s = ks[i] * rol[k, rk.KS] / (ks[i] + rol[k, rk.KS])
                big = rol[k, rk.MASS]
                mstar = mass[i] if rol[k, rk.FREE_MOVE] == 0.0 else mass[i] * big / (mass[i]
                                                                                     + big)
                fs_old = rfs[i, k]
                fn, fs, fn_t, fs_t, c_n, c_s = contact_law(
                    d, vn, vt, kn[i] * rol[k, rk.KN] / (kn[i] + rol[k, rk.KN]), k_s, mstar,
                    min(mu[i], rol[k, rk.MU]), min(coh[i], rol[k, rk.COH]), fs_old, h, zeta)
                rfs[i, k] = fs
                rfn[i, k] = fn
                energy[3] += _slip_loss(fs_old + k_s * vt * h, fs, k_s)
                sx = -fn * nx + fs * tx
                sy = -fn * ny + fs * ty
                sfx[i] += sx
                sfy[i] += sy
                smz[i] += fs * r[i]
                if implicit:
                    _add_dashpots(adp, i, 1.0, c_n, c_s, nx, ny, tx, ty, r[i])
                    wc_i[nwc] = i
                    wc_k[nwc] = nw + k
                    for q in range(6):
                        wc_a[nwc, q] = 0.0
                    _add_dashpots(wc_a, nwc, 1.0, c_n, c_s, nx, ny, tx, ty, r[i])
                    wc_q[nwc, 0] = qx
                    wc_q[nwc, 1] = qy
                    nwc += 1
                ex = -fn_t * nx + fs_t * tx
                ey = -fn_t * ny + fs_t * ty
                fx[i] += ex
                fy[i] += ey
                mz[i] += fs_t * r[i]
                rf[k, 0] -= ex
                rf[k, 1] -= ey
                rf[k, 2] -= (qx - rcx) * ey - (qy - rcy) * ex
                rol_out[k, rk.OUT_WORK] += h * (ex * wvx + ey * wvy)
                energy[2] += h * ((ex - sx) * wvx + (ey - sy) * wvy)
        if max_ratio > overlap_limit:
            diag[0] = OVERLAP
            diag[2] = max_ratio
            return pi, pj, pfs, pfn
        # --- law of motion (MOTION), eq. 3.4-3.5, then the velocity cap (5.8.3) ---
        if implicit:
            # eq. 3.4-3.5 with each disc's dashpots at its mid-step velocity too:
            # (M (1 + alpha h/2) + h A / 2) dq = h (F - alpha M q(n-1/2)), dq the change of
            # q = (vx, vy, w) over the step, A the disc's weighted dashpot matrix
            hh = 0.5 * h
            ga = 1.0 + 0.5 * alpha * h
            for i in range(n):
                if sweeps:
                    corr[i, 0] = corr[i, 1] = corr[i, 2] = 0.0
                if adp[i, 0] + adp[i, 2] == 0.0:
                    # no dashpot on this disc: eq. 3.4-3.5 as they stand
                    dq[i, 0] = (v[i, 0] * da + h * fx[i] * inv_m[i]) * db - v[i, 0]
                    dq[i, 1] = (v[i, 1] * da + h * fy[i] * inv_m[i]) * db - v[i, 1]
                    dq[i, 2] = ((w[i] * da + h * mz[i] / inertia[i]) * db - w[i]
                                if rotation else 0.0)
                    continue
                _invert(adp, i, mass[i] * ga, inertia[i] * ga, hh, rotation, pinv)
                dq[i, 0], dq[i, 1], dq[i, 2] = _apply(
                    pinv, i, h * (fx[i] - alpha * mass[i] * v[i, 0]),
                    h * (fy[i] - alpha * mass[i] * v[i, 1]),
                    h * (mz[i] - alpha * inertia[i] * w[i]) if rotation else 0.0)
            # Jacobi sweeps towards time-centred dashpots on both discs' velocities,
            # (M (1 + alpha h/2) + h C / 2) dq = h (F - alpha M q): dq <- dq0 + P^-1 h/2 (D - C) dq
            # with P dq0 = h (F - alpha M q). Each sweep keeps the inertia of the scheme at least
            # the centred one's (the partial sums of its Neumann series), so the stable step
            # stays the undamped one, and it shrinks the added inertia h (D - C) / 2. The last
            # sweep's per-disc solve is done in the update below.
            if sweeps > 1:
                _copy2(dq, dq0)
            for sweep in range(sweeps):
                if sweep > 0:
                    corr[:, :] = 0.0
                for q in range(nact):
                    i = a_i[q]
                    j = a_j[q]
                    # per dashpot c g g^T (vt = g . q, g = (g_i, g_j)), the weights make
                    # D - C = c [[l g_i g_i^T, -g_i g_j^T], [-g_j g_i^T, g_j g_j^T / l]],
                    # l = m_i / m_j; g_i = (-n, 0), g_j = (n, 0) for the normal dashpot and
                    # g_i = (-t, -R_i), g_j = (t, -R_j) for the shear one
                    lam = a_l[q]
                    lam_j = a_li[q]  # 1 / l
                    nx = a_nx[q]
                    ny = a_ny[q]
                    gi = -(nx * dq[i, 0] + ny * dq[i, 1])
                    gj = nx * dq[j, 0] + ny * dq[j, 1]
                    ui = acn[q] * (lam * gi - gj)
                    uj = acn[q] * (gj * lam_j - gi)
                    corr[i, 0] -= nx * ui
                    corr[i, 1] -= ny * ui
                    corr[j, 0] += nx * uj
                    corr[j, 1] += ny * uj
                    if acs[q] > 0.0:
                        tx = -ny
                        ty = nx
                        gi = -tx * dq[i, 0] - ty * dq[i, 1] - r[i] * dq[i, 2]
                        gj = tx * dq[j, 0] + ty * dq[j, 1] - r[j] * dq[j, 2]
                        ui = acs[q] * (lam * gi - gj)
                        uj = acs[q] * (gj * lam_j - gi)
                        corr[i, 0] -= tx * ui
                        corr[i, 1] -= ty * ui
                        corr[i, 2] -= r[i] * ui
                        corr[j, 0] += tx * uj
                        corr[j, 1] += ty * uj
                        corr[j, 2] -= r[j] * uj
                if sweep == sweeps - 1:
                    break
                for i in range(n):
                    if adp[i, 0] + adp[i, 2] == 0.0:
                        continue  # no dashpot: nothing to correct
                    c0, c1, c2 = _apply(pinv, i, hh * corr[i, 0], hh * corr[i, 1],
                                        hh * corr[i, 2])
                    if sweep == 0:  # dq is still dq0
                        dq[i, 0] += c0
                        dq[i, 1] += c1
                        dq[i, 2] += c2
                    else:
                        dq[i, 0] = dq0[i, 0] + c0
                        dq[i, 1] = dq0[i, 1] + c1
                        dq[i, 2] = dq0[i, 2] + c2
        for i in range(n):
            vxo = v[i, 0]
            vyo = v[i, 1]
            wo = w[i]
            if implicit:
                if sweeps and adp[i, 0] + adp[i, 2] != 0.0:  # the last sweep's solve
                    c0, c1, c2 = _apply(pinv, i, hh * corr[i, 0], hh * corr[i, 1],
                                        hh * corr[i, 2])
                    if sweeps == 1:
                        dq[i, 0] += c0
                        dq[i, 1] += c1
                        dq[i, 2] += c2
                    else:
                        dq[i, 0] = dq0[i, 0] + c0
                        dq[i, 1] = dq0[i, 1] + c1
                        dq[i, 2] = dq0[i, 2] + c2
                vx = v[i, 0] + dq[i, 0]
                vy = v[i, 1] + dq[i, 1]
                wi = w[i] + dq[i, 2] if rotation else 0.0
            else:
                vx = (v[i, 0] * da + h * fx[i] / mass[i]) * db
                vy = (v[i, 1] * da + h * fy[i] / mass[i]) * db
                wi = (w[i] * da + h * mz[i] / inertia[i]) * db if rotation else 0.0
            vx, vy, grav, glob, dash, cap = _cap_and_budget(
                vxo, vyo, wo, vx, vy, wi, mass[i], inertia[i], sfx[i], sfy[i], smz[i], h, alpha,
                gx, gy, vcap)
            energy[0] += grav
            energy[1] += glob
            energy[2] -= dash
            energy[4] += cap
            if not (math.isfinite(vx) and math.isfinite(vy) and math.isfinite(wi)):
                diag[0] = NAN
                diag[1] = i
                return pi, pj, pfs, pfn
            v[i, 0] = vx
            v[i, 1] = vy
            w[i] = wi
            x[i, 0] += h * vx
            x[i, 1] += h * vy
        # The implicit part of a disc-wall dashpot, -A_c dq / 2 on the disc, is a force
        # between disc and wall: the wall gets the opposite (its load cell and its report).
        for c in range(nwc):
            i = wc_i[c]
            k = wc_k[c]
            cx = 0.5 * (wc_a[c, 0] * dq[i, 0] + wc_a[c, 1] * dq[i, 1] + wc_a[c, 3] * dq[i, 2])
            cy = 0.5 * (wc_a[c, 1] * dq[i, 0] + wc_a[c, 2] * dq[i, 1] + wc_a[c, 4] * dq[i, 2])
            if k >= nw:  # a roller: the force at its rim, its moment, its work at the rim
                kr = k - nw
                lx = wc_q[c, 0] - rol[kr, rk.CX]
                ly = wc_q[c, 1] - rol[kr, rk.CY]
                rf[kr, 0] += cx
                rf[kr, 1] += cy
                rf[kr, 2] += lx * cy - ly * cx
                om = rol[kr, rk.SPIN]
                pw = cx * (rol[kr, rk.VX] - om * ly) + cy * (rol[kr, rk.VY] + om * lx)
                rol_out[kr, rk.OUT_WORK] -= h * pw
                energy[2] -= h * pw
                continue
            wf[k, 0] += cx
            wf[k, 1] += cy
            # on the disc -c: its work at the wall's velocity (translation; the wall's spin
            # is left out of this small part)
            wall_work[k] -= h * (cx * wvel[k, 0] + cy * wvel[k, 1])
            energy[2] -= h * (cx * wvel[k, 0] + cy * wvel[k, 1])
        _move_walls(h, wf, wp, wang, wvel, wspin, wmode, wmass, wspring, wdamp, wdrive,
                    wdrive_vel)
        for k in range(nr):
            # a free part moves under the bed's force and moment (rf), gravity and its own
            # prescribed ones (central differences, as a disc; no damping); a kinematic one at
            # its velocity and spin
            if rol[k, rk.FREE_MOVE] != 0.0:
                big = rol[k, rk.MASS]
                rol[k, rk.VX] += h * (rf[k, 0] + rol[k, rk.FX] + big * gx) / big
                rol[k, rk.VY] += h * (rf[k, 1] + rol[k, rk.FY] + big * gy) / big
            if rol[k, rk.FREE_TURN] != 0.0:
                rol[k, rk.SPIN] += h * (rf[k, 2] + rol[k, rk.TORQUE]) / rol[k, rk.INERTIA]
            rol[k, rk.CX] += h * rol[k, rk.VX]
            rol[k, rk.CY] += h * rol[k, rk.VY]
            rol[k, rk.ANGLE] += h * rol[k, rk.SPIN]
            if last:
                rol_out[k, rk.OUT_FX] = rf[k, 0]
                rol_out[k, rk.OUT_FY] = rf[k, 1]
                rol_out[k, rk.OUT_TORQUE] = rf[k, 2]
        if last:
            _copy2(wf, wall_force)
        if periodic:
            # the cell's stress at this step, the kinetic part sum m v (x) v (of the velocities
            # relative to the mean field) added; then the step's strain, and the servo's rate
            area = cell[ck.LX] * cell[ck.LY]
            for i in range(n):
                cxx += mass[i] * v[i, 0] * v[i, 0]
                cyy += mass[i] * v[i, 1] * v[i, 1]
                cxy += mass[i] * v[i, 0] * v[i, 1]
            cell[ck.SXX] = cxx / area
            cell[ck.SYY] = cyy / area
            cell[ck.SXY] = cxy / area
            cell[ck.STIFF_X] = kxx / area
            cell[ck.WORK] += cwork
            ck.strain_and_wrap(x, cell, h)
            cell[ck.EXX_BEFORE] = cell[ck.EXX]
            cell[ck.EYY_BEFORE] = cell[ck.EYY]
            if cell[ck.SERVO] != 0.0:
                cell[ck.EXX] = ck.servo_rate(cell, h)
            if (px and cell[ck.LX] < cell[ck.LMIN]) or (py and cell[ck.LY] < cell[ck.LMIN]):
                diag[0] = CELL
                diag[2] = min(cell[ck.LX] if px else math.inf, cell[ck.LY] if py else math.inf)
                return pi, pj, pfs, pfn
    ke = 0.0
    for i in range(n):
        ke += 0.5 * mass[i] * (v[i, 0] ** 2 + v[i, 1] ** 2) + 0.5 * inertia[i] * w[i] ** 2
    diag[3] = rebuilds
    diag[4] = max_ratio
    diag[5] = ke
    return pi, pj, pfs, pfn
