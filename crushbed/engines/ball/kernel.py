"""Compiled inner loop of the ball engine: the BALL law (thesis ch. 3, SPEC 2-3).

One step = force-displacement over all contacts (subroutine FORD), then the law of motion over all
discs (subroutine MOTION), thesis Fig. 3.1. Everything here is numba-compiled and cached on disk;
the Python wrapper is crushbed.engines.ball.engine.

Conventions: for disc i in contact with body j, n is the unit vector from i's centre towards the
contact, t = (-n_y, n_x). Fn > 0 is compressive; Fs is the shear force on i along t. The force on
i is -Fn n + Fs t and on j the opposite; both get the moment +Fs * R (R their own radius).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

# Codes returned in diag[0] when a step goes unphysical.
OK, NAN, ESCAPE, OVERLAP = 0, 1, 2, 3

# How the contact dashpots are integrated (advance's `dashpot`; docs/stability.md).
EXPLICIT, IMPLICIT = 0, 1


@njit(cache=True, inline="always")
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


@njit(cache=True, inline="always")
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


@njit(cache=True, inline="always")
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


@njit(cache=True, inline="always")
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


@njit(cache=True, inline="always")
def _apply(inv, i, b0, b1, b2):
    """inv[i] (xx, xy, yy, xw, yw, ww of a symmetric 3x3) times (b0, b1, b2)."""
    return (inv[i, 0] * b0 + inv[i, 1] * b1 + inv[i, 3] * b2,
            inv[i, 1] * b0 + inv[i, 2] * b1 + inv[i, 4] * b2,
            inv[i, 3] * b0 + inv[i, 4] * b1 + inv[i, 5] * b2)


@njit(cache=True, inline="always")
def _slip_loss(trial, fs, k_s):
    """What slip loses in one step: the Coulomb limit |fs| times the slip (|trial| - |fs|) /
    k_s, where trial is the shear spring before it was held to the limit (0 if it held)."""
    over = abs(trial) - abs(fs)
    return abs(fs) * over / k_s if over > 0.0 and k_s > 0.0 else 0.0


@njit(cache=True)
def stored_spring_energy(x, v, w, r, ks, pi, pj, pfn, pfs, wp, wang, wlen, wvel, wspin, wks,
                         wfn, wfs, h):
    """The energy in the springs of the contacts the last step evaluated, as its steps' work
    telescopes (BallEngine._springs): Fn d / 2 with d the overlap now, and Fs (Fs + k_s vt h)
    / (2 k_s) with vt the sliding speed now, measured as `advance` measures them."""
    total = 0.0
    for p in range(pi.shape[0]):
        fn = pfn[p]
        fs = pfs[p]
        if fn == 0.0 and fs == 0.0:
            continue
        i = pi[p]
        j = pj[p]
        dx = x[j, 0] - x[i, 0]
        dy = x[j, 1] - x[i, 1]
        dist = math.sqrt(dx * dx + dy * dy)
        if dist == 0.0:
            continue
        nx = dx / dist
        ny = dy / dist
        rvx = v[j, 0] - v[i, 0]
        rvy = v[j, 1] - v[i, 1]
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
    return total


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
    order = np.argsort(cid)
    start = np.full(nx * ny + 1, 0, np.int64)
    for i in range(n):
        start[cid[i] + 1] += 1
    for c in range(nx * ny):
        start[c + 1] += start[c]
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
                            cap *= 2
                            pi2 = np.empty(cap, np.int64)
                            pj2 = np.empty(cap, np.int64)
                            pi2[:m] = pi[:m]
                            pj2[:m] = pj[:m]
                            pi = pi2
                            pj = pj2
                        pi[m] = i
                        pj[m] = j
                        m += 1
    key = pi[:m] * n + pj[:m]
    srt = np.argsort(key)
    out_i = pi[:m][srt]
    out_j = pj[:m][srt]
    out_fs = np.zeros(m)
    # Merge: both lists are sorted by key; carry the shear spring of surviving pairs.
    a = 0
    for b in range(m):
        kb = out_i[b] * n + out_j[b]
        while a < old_n and old_i[a] * n + old_j[a] < kb:
            a += 1
        if a < old_n and old_i[a] * n + old_j[a] == kb:
            out_fs[b] = old_fs[a]
    return out_i, out_j, out_fs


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
    x_force, wp_force, wang_force, wall_force, energy, wall_work, diag,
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
    wc_i = np.empty(n * nw if implicit else 0, np.int64)
    wc_k = np.empty(n * nw if implicit else 0, np.int64)
    wc_a = np.empty((n * nw if implicit else 0, 6))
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
    for step in range(steps):
        diag[6] = step
        # Rebuild the Verlet list when any disc has moved more than half the skin.
        far = 0.0
        for i in range(n):
            ddx = x[i, 0] - xref[i, 0]
            ddy = x[i, 1] - xref[i, 1]
            far = max(far, ddx * ddx + ddy * ddy)
        if far > 0.25 * skin * skin:
            pi, pj, pfs = build_pairs(x, r, skin, pi, pj, pfs, pi.shape[0])
            pfn = np.zeros(pi.shape[0])
            if sweeps:
                npair = pi.shape[0]
                a_i, a_j, a_l, a_li, acn, acs, a_nx, a_ny = _pair_buffers(npair)
            xref[:, :] = x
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
        nwc = 0
        nact = 0
        if last:
            x_force[:, :] = x
            wp_force[:, :] = wp
            wang_force[:] = wang
        max_ratio = 0.0
        # --- force-displacement, disc-disc (FORD) ---
        for p in range(pi.shape[0]):
            i = pi[p]
            j = pj[p]
            dx = x[j, 0] - x[i, 0]
            dy = x[j, 1] - x[i, 1]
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
                dq0[:, :] = dq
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
            # the cap, an impulse m (v_capped - v) at the step's end: the disc moves at the
            # capped velocity, so every force's work is at the mid-step velocity between the
            # old and the capped one (see the docstring)
            vxu = vx
            vyu = vy
            if vcap > 0.0:
                vx = min(max(vx, -vcap), vcap)
                vy = min(max(vy, -vcap), vcap)
            mvx = 0.5 * (vxo + vx)
            mvy = 0.5 * (vyo + vy)
            mw = 0.5 * (wo + wi)
            total = (mass[i] * ((vx - vxo) * mvx + (vy - vyo) * mvy)
                     + inertia[i] * (wi - wo) * mw)
            grav = h * mass[i] * (gx * mvx + gy * mvy)
            # global damping's force is -alpha m times the mean of the old and uncapped velocity
            glob = h * alpha * (mass[i] * (0.5 * (vxo + vxu) * mvx + 0.5 * (vyo + vyu) * mvy)
                                + inertia[i] * mw * mw)
            spring = h * (sfx[i] * mvx + sfy[i] * mvy + smz[i] * mw)
            cap = mass[i] * ((vxu - vx) * mvx + (vyu - vy) * mvy)
            energy[0] += grav
            energy[1] += glob
            energy[2] -= total + cap - spring - grav + glob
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
            wf[k, 0] += cx
            wf[k, 1] += cy
            # on the disc -c: its work at the wall's velocity (translation; the wall's spin
            # is left out of this small part)
            wall_work[k] -= h * (cx * wvel[k, 0] + cy * wvel[k, 1])
            energy[2] -= h * (cx * wvel[k, 0] + cy * wvel[k, 1])
        for k in range(nw):
            if wmode[k] == 1:
                # the platen: its normal motion under bed, spring and dashpot (central
                # differences; weightless and free of global damping, as in the pymunk engine)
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
        if last:
            wall_force[:, :] = wf
    ke = 0.0
    for i in range(n):
        ke += 0.5 * mass[i] * (v[i, 0] ** 2 + v[i, 1] ** 2) + 0.5 * inertia[i] * w[i] ** 2
    diag[3] = rebuilds
    diag[4] = max_ratio
    diag[5] = ke
    return pi, pj, pfs, pfn
