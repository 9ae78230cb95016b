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


@njit(cache=True, inline="always")
def contact_law(d, vn, vt, k_n, k_s, mstar, mu, coh, fs_old, h, zeta):
    """One contact of the BALL law (SPEC 2), disc-disc or disc-wall: the normal spring k_n d,
    the shear spring incremented by k_s vt h and held to the Coulomb limit mu fn + coh, and the
    dashpots 2 zeta sqrt(m* k) on the normal and (unless slipping) shear relative velocity.

    Returns (fn, fs, fn_total, fs_total): the springs' forces (stored, and what the contact
    records report) and those plus the dashpots (what moves the bodies).
    """
    fn = k_n * d
    fs = fs_old + k_s * vt * h
    fmax = mu * fn + coh
    slip = False
    if abs(fs) > fmax:
        fs = math.copysign(fmax, fs)
        slip = True
    fn_t = fn - 2.0 * zeta * math.sqrt(mstar * k_n) * vn
    fs_t = fs
    if not slip:
        fs_t += 2.0 * zeta * math.sqrt(mstar * k_s) * vt
    return fn, fs, fn_t, fs_t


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
def advance(
    steps, h, x, v, w, r, mass, inertia, kn, ks, mu, coh,
    wp, wang, wlen, wvel, wspin, wkn, wks, wmu, wcoh,
    wmode, wmass, wspring, wdamp, wdrive, wdrive_vel,
    pi, pj, pfs, pfn, wfs, wfn, xref, skin,
    alpha, zeta, vcap, gx, gy, overlap_limit, rotation,
    x_force, wp_force, wang_force, wall_force, diag,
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

    Walls with wmode 0 move at wvel (kinematic). Walls with wmode 1 are platens on a load
    cell (model.Platen): a body of mass wmass moving along its normal only, pulled by a spring
    wspring towards the driver point wdrive (which moves at wdrive_vel) and slowed by a dashpot
    wdamp to ground; the bed's force on it comes from the contacts of the same step.
    """
    n = x.shape[0]
    nw = wp.shape[0]
    fx = np.zeros(n)
    fy = np.zeros(n)
    mz = np.zeros(n)
    da = 1.0 - 0.5 * alpha * h
    db = 1.0 / (1.0 + 0.5 * alpha * h)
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
            xref[:, :] = x
            rebuilds += 1
        last = step == steps - 1
        for i in range(n):
            fx[i] = mass[i] * gx
            fy[i] = mass[i] * gy
            mz[i] = 0.0
        wf[:, :] = 0.0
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
            fn, fs, fn_t, fs_t = contact_law(
                d, vn, vt, kn[i] * kn[j] / (kn[i] + kn[j]), ks[i] * ks[j] / (ks[i] + ks[j]),
                mass[i] * mass[j] / (mass[i] + mass[j]), min(mu[i], mu[j]),
                min(coh[i], coh[j]), pfs[p], h, zeta)
            pfs[p] = fs
            pfn[p] = fn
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
                fn, fs, fn_t, fs_t = contact_law(
                    d, vn, vt, kn[i] * wkn[k] / (kn[i] + wkn[k]),
                    ks[i] * wks[k] / (ks[i] + wks[k]), mass[i], min(mu[i], wmu[k]),
                    min(coh[i], wcoh[k]), wfs[i, k], h, zeta)
                wfs[i, k] = fs
                wfn[i, k] = fn
                ex = -fn_t * nx + fs_t * tx
                ey = -fn_t * ny + fs_t * ty
                fx[i] += ex
                fy[i] += ey
                mz[i] += fs_t * r[i]
                wf[k, 0] -= ex
                wf[k, 1] -= ey
        if max_ratio > overlap_limit:
            diag[0] = OVERLAP
            diag[2] = max_ratio
            return pi, pj, pfs, pfn
        # --- law of motion (MOTION), eq. 3.4-3.5, then the velocity cap (5.8.3) ---
        for i in range(n):
            vx = (v[i, 0] * da + h * fx[i] / mass[i]) * db
            vy = (v[i, 1] * da + h * fy[i] / mass[i]) * db
            wi = (w[i] * da + h * mz[i] / inertia[i]) * db if rotation else 0.0
            if vcap > 0.0:
                vx = min(max(vx, -vcap), vcap)
                vy = min(max(vy, -vcap), vcap)
            if not (math.isfinite(vx) and math.isfinite(vy) and math.isfinite(wi)):
                diag[0] = NAN
                diag[1] = i
                return pi, pj, pfs, pfn
            v[i, 0] = vx
            v[i, 1] = vy
            w[i] = wi
            x[i, 0] += h * vx
            x[i, 1] += h * vy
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
