"""The law of motion of the ball kernel (thesis 3.2, subroutine MOTION, eq. 3.4-3.5; SPEC 3):
each disc's velocity update from its force, with the contact dashpots explicit (BALL's) or
implicit (docs/stability.md), the velocity cap (5.8.3) and the energy budget's shares; then the
walls' and rollers' motion.

The per-disc parts take a range of discs lo..hi - 1 and write only those discs' rows, so the
loop (step.py) runs them over chunks, on one thread or many, with the same results. What sums
over discs (the budget, a wall's force) is summed by the loop in disc order.

The implicit dashpots, as step.advance's docstring derives them: per disc a 3x3 solve
(M (1 + alpha h/2) + h A / 2) dq = h (F - alpha M q(n-1/2)), A the disc's weighted dashpot
matrix (xx, xy, yy, xw, yw, ww) on q = (vx, vy, w); then Jacobi sweeps towards dashpots centred
on both discs' velocities, dq <- dq0 + P^-1 h/2 (D - C) dq.
"""

from __future__ import annotations

import math

from crushbed.engines.ball import jit
from crushbed.engines.ball import roller_kernel as rk
from crushbed.engines.ball.records import D_CN, D_CS, D_NX, D_NY, F_M, F_X, F_Y, S_M, S_X, S_Y


@jit.helper
def add_dashpots(a, i, wgt, c_n, c_s, nx, ny, lever):
    """Add to disc i's dashpot matrix a[i] `wgt` times one contact's dashpots: c_n n n^T on
    translation and c_s g g^T with g = (t, lever) on (v, w), t = (-ny, nx), lever = +R for the
    disc the tangent belongs to and -R for the other one."""
    tx = -ny
    ty = nx
    cn = wgt * c_n
    cs = wgt * c_s
    a[i, 0] += cn * nx * nx + cs * tx * tx
    a[i, 1] += cn * nx * ny + cs * tx * ty
    a[i, 2] += cn * ny * ny + cs * ty * ty
    a[i, 3] += cs * tx * lever
    a[i, 4] += cs * ty * lever
    a[i, 5] += cs * lever * lever


@jit.helper
def add_pair_dashpots(a, i, wgt, c_n, c_s, nx, ny, ri, first):
    """add_dashpots for disc i of a disc-disc contact whose tangent t = (-ny, nx) is the first
    disc's: lever +R_i if i is the first disc, -R_i if the second."""
    xx = c_n * nx * nx + c_s * ny * ny
    xy = (c_n - c_s) * nx * ny
    yy = c_n * ny * ny + c_s * nx * nx
    dsx = -c_s * ny
    dsy = c_s * nx
    a[i, 0] += wgt * xx
    a[i, 1] += wgt * xy
    a[i, 2] += wgt * yy
    if first:
        a[i, 3] += wgt * dsx * ri
        a[i, 4] += wgt * dsy * ri
    else:
        a[i, 3] -= wgt * dsx * ri
        a[i, 4] -= wgt * dsy * ri
    a[i, 5] += wgt * c_s * ri * ri


@jit.helper
def coefficients(s):
    """-> (da, db, ga, hh) of eq. 3.4-3.5 at settings s: 1 - alpha h/2, 1 / (1 + alpha h/2),
    1 + alpha h/2, h/2."""
    return (1.0 - 0.5 * s.alpha * s.h, 1.0 / (1.0 + 0.5 * s.alpha * s.h),
            1.0 + 0.5 * s.alpha * s.h, 0.5 * s.h)


@jit.helper
def invert(a, i, m0, i0, hh, rotation, out):
    """out[i] = the inverse of diag(m0, m0, i0) + hh A_i, A_i = a[i] disc i's dashpot matrix:
    symmetric positive definite, inverted by its cofactors (the translation block alone
    without rotation)."""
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


@jit.helper
def apply_inverse(inv, i, b0, b1, b2):
    """inv[i] (xx, xy, yy, xw, yw, ww of a symmetric 3x3) times (b0, b1, b2)."""
    return (inv[i, 0] * b0 + inv[i, 1] * b1 + inv[i, 3] * b2,
            inv[i, 1] * b0 + inv[i, 2] * b1 + inv[i, 4] * b2,
            inv[i, 3] * b0 + inv[i, 4] * b1 + inv[i, 5] * b2)


@jit.part
def solves(lo, hi, d, f, s):
    """The implicit law of motion's per-disc solve for discs lo..hi - 1: dq[i] from the disc's
    force and its dashpot matrix, the matrix's inverse kept in pinv[i]."""
    da, db, ga, hh = coefficients(s)
    h = s.h
    for i in range(lo, hi):
        if f.adp[i, 0] + f.adp[i, 2] == 0.0:
            # no dashpot on this disc: eq. 3.4-3.5 as they stand
            f.dq[i, 0] = (d.v[i, 0] * da + h * f.force[i, F_X] * d.inv_m[i]) * db - d.v[i, 0]
            f.dq[i, 1] = (d.v[i, 1] * da + h * f.force[i, F_Y] * d.inv_m[i]) * db - d.v[i, 1]
            f.dq[i, 2] = ((d.w[i] * da + h * f.force[i, F_M] / d.inertia[i]) * db - d.w[i]
                          if s.rotation else 0.0)
            continue
        invert(f.adp, i, d.mass[i] * ga, d.inertia[i] * ga, hh, s.rotation, f.pinv)
        f.dq[i, 0], f.dq[i, 1], f.dq[i, 2] = apply_inverse(
            f.pinv, i, h * (f.force[i, F_X] - s.alpha * d.mass[i] * d.v[i, 0]),
            h * (f.force[i, F_Y] - s.alpha * d.mass[i] * d.v[i, 1]),
            h * (f.force[i, F_M] - s.alpha * d.inertia[i] * d.w[i]) if s.rotation else 0.0)


@jit.helper
def _sweep_terms(dash, q, i, j, mass, inv_m, r, dq):
    """Pair q's Jacobi corrections, (D - C) dq per side: (normal on i, normal on j, shear on
    i, shear on j). Per dashpot c g g^T (vt = g . q, g = (g_i, g_j)) the weights make D - C =
    c [[l g_i g_i^T, -g_i g_j^T], [-g_j g_i^T, g_j g_j^T / l]], l = m_i / m_j; g_i = (-n, 0),
    g_j = (n, 0) for the normal dashpot and g_i = (-t, -R_i), g_j = (t, -R_j) for the shear
    one."""
    lam = mass[i] * inv_m[j]
    lam_j = mass[j] * inv_m[i]  # 1 / l
    cn, cs, nx, ny = dash[q, D_CN], dash[q, D_CS], dash[q, D_NX], dash[q, D_NY]
    gi = -(nx * dq[i, 0] + ny * dq[i, 1])
    gj = nx * dq[j, 0] + ny * dq[j, 1]
    u0 = cn * (lam * gi - gj)
    u1 = cn * (gj * lam_j - gi)
    u2 = 0.0
    u3 = 0.0
    if cs > 0.0:
        tx = -ny
        ty = nx
        gi = -tx * dq[i, 0] - ty * dq[i, 1] - r[i] * dq[i, 2]
        gj = tx * dq[j, 0] + ty * dq[j, 1] - r[j] * dq[j, 2]
        u2 = cs * (lam * gi - gj)
        u3 = cs * (gj * lam_j - gi)
    return u0, u1, u2, u3


@jit.helper
def _add_sweep(corr, i, first, u_n, u_s, dash, q, ri):
    """Disc i's share of pair q's corrections (u_n, u_s: its normal and shear ones), as the
    first disc of the pair or the second."""
    nx = dash[q, D_NX]
    ny = dash[q, D_NY]
    if first:
        corr[i, 0] -= nx * u_n
        corr[i, 1] -= ny * u_n
        if dash[q, D_CS] > 0.0:
            corr[i, 0] -= -ny * u_s
            corr[i, 1] -= nx * u_s
            corr[i, 2] -= ri * u_s
    else:
        corr[i, 0] += nx * u_n
        corr[i, 1] += ny * u_n
        if dash[q, D_CS] > 0.0:
            corr[i, 0] += -ny * u_s
            corr[i, 1] += nx * u_s
            corr[i, 2] -= ri * u_s


@jit.part
def sweep_pairs(lo, hi, pairs, pw, d, dq, corr):
    """One Jacobi sweep's corrections from the touching pairs lo..hi - 1 (_sweep_terms): on
    numba's threads (corr None) into u, for gather_sweep; on one thread added to the two
    discs' corr as they are found (from zero: the call is over every pair), in the list's
    order, the gather's (forces.pair_contacts)."""
    if corr is not None:
        for i in range(corr.shape[0]):
            corr[i, 0] = corr[i, 1] = corr[i, 2] = 0.0
    for q in range(lo, hi):
        if pw.touch[q] != 1:
            continue
        i = pairs.pi[q]
        j = pairs.pj[q]
        u0, u1, u2, u3 = _sweep_terms(pw.dash, q, i, j, d.mass, d.inv_m, d.r, dq)
        if corr is None:
            pw.u[q, 0], pw.u[q, 1], pw.u[q, 2], pw.u[q, 3] = u0, u1, u2, u3
        else:
            _add_sweep(corr, i, True, u0, u2, pw.dash, q, d.r[i])
            _add_sweep(corr, j, False, u1, u3, pw.dash, q, d.r[j])


@jit.part
def gather_sweep(lo, hi, pw, r, corr):
    """Discs lo..hi - 1 each sum their share of a sweep's corrections, in the pairs' list
    order (pair_list.pair_index; the threaded kernel)."""
    u = pw.u
    for i in range(lo, hi):
        corr[i, 0] = corr[i, 1] = corr[i, 2] = 0.0
        for t in range(pw.jstart[i], pw.jstart[i + 1]):
            q = pw.jlist[t]
            if pw.touch[q] != 0:
                _add_sweep(corr, i, False, u[q, 1], u[q, 3], pw.dash, q, r[i])
        for q in range(pw.istart[i], pw.istart[i + 1]):
            if pw.touch[q] != 0:
                _add_sweep(corr, i, True, u[q, 0], u[q, 2], pw.dash, q, r[i])


@jit.part
def correct(lo, hi, sweep, f, hh):
    """A Jacobi sweep's correction of discs lo..hi - 1: dq <- dq0 + P^-1 h/2 (D - C) dq; sweep 0
    adds to dq, which still holds dq0."""
    for i in range(lo, hi):
        if f.adp[i, 0] + f.adp[i, 2] == 0.0:
            continue  # no dashpot: nothing to correct
        c0, c1, c2 = apply_inverse(f.pinv, i, hh * f.corr[i, 0], hh * f.corr[i, 1],
                                   hh * f.corr[i, 2])
        if sweep == 0:
            f.dq[i, 0] += c0
            f.dq[i, 1] += c1
            f.dq[i, 2] += c2
        else:
            f.dq[i, 0] = f.dq0[i, 0] + c0
            f.dq[i, 1] = f.dq0[i, 1] + c1
            f.dq[i, 2] = f.dq0[i, 2] + c2


@jit.part
def local_damping(lo, hi, d, f, s):
    """Cundall's local (non-viscous) damping (Cundall 1987; PFC's default) on discs lo..hi - 1:
    each component of a disc's force and moment, its contacts' and gravity's, reduced by
    s.local times its magnitude against the disc's velocity or spin of the half step before,
    F_c - local |F_c| sign(v_c); what it took kept in f.local for the energy budget. A disc
    at rest or under no force is not touched."""
    force, v, w = f.force, d.v, d.w
    for i in range(lo, hi):
        fx = -s.local * abs(force[i, F_X]) * _sign(v[i, 0])
        fy = -s.local * abs(force[i, F_Y]) * _sign(v[i, 1])
        fm = -s.local * abs(force[i, F_M]) * _sign(w[i]) if s.rotation else 0.0
        force[i, F_X] += fx
        force[i, F_Y] += fy
        force[i, F_M] += fm
        f.local[i, 0], f.local[i, 1], f.local[i, 2] = fx, fy, fm


@jit.helper
def _sign(x):
    return 1.0 if x > 0.0 else (-1.0 if x < 0.0 else 0.0)


@jit.helper
def cap_and_budget(old, new, m, inertia, spring, local, roll, h, alpha, gx, gy, vcap):
    """A disc's step after its velocity update new = (vx, vy, w) from old: the velocity cap
    (5.8.3), and the step's shares of the energy budget. The cap is an impulse m (v_capped - v)
    at the step's end; the disc moves at the capped velocity, so every force's work is at the
    mid-step velocity between the old and the capped one. spring: the springs' force and
    moment on the disc; local: local damping's; roll: the CDT rolling torques' moment
    (rolling.py). Returns the capped (vx, vy), gravity's work, global damping's loss, the
    dashpots' part (what the disc's kinetic energy change leaves after the springs, gravity,
    damping, the cap and the rolling torques), the cap's cut, local damping's loss and the
    CDT torques' (minus their work on the disc)."""
    vxo, vyo, wo = old
    vx, vy, wi = new
    sfx, sfy, smz = spring
    lfx, lfy, lmz = local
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
    work = h * (sfx * mvx + sfy * mvy + smz * mw)
    cap = m * ((vxu - vx) * mvx + (vyu - vy) * mvy)
    dash = total + cap - work - grav + glob
    lost = 0.0
    if lfx != 0.0 or lfy != 0.0 or lmz != 0.0:
        lost = -h * (lfx * mvx + lfy * mvy + lmz * mw)
        dash += lost
    rolled = 0.0
    if roll != 0.0:
        rolled = -h * roll * mw
        dash += rolled
    return vx, vy, grav, glob, dash, cap, lost, rolled


@jit.part
def moves(lo, hi, d, f, s, energy):
    """MOTION for discs lo..hi - 1, eq. 3.4-3.5 then the velocity cap (5.8.3), with the last
    Jacobi sweep's correction (f.corr) applied to dq. The threaded kernel (energy None) puts
    each disc's new velocity and spin in vnew[i] and its shares of the energy budget in
    terms[i] (gravity, global damping, the dashpots' part, the cap, local damping, the CDT
    rolling torques), for
    budget and commit; one thread's kernel adds the shares to energy and moves the disc
    (commit) as it goes, and returns the discs that moved: all, or those before the first
    whose new velocity is not finite, as the threaded kernel leaves them."""
    da, db, ga, hh = coefficients(s)
    h = s.h
    v = d.v
    dq = f.dq
    force = f.force
    sums = (0.0, 0.0, 0.0, 0.0, 0.0, 0.0)  # energy's as they grow (a local: _add_budget)
    if energy is not None:
        sums = _budget_sums(energy)
    for i in range(lo, hi):
        if s.implicit:
            if s.sweeps and f.adp[i, 0] + f.adp[i, 2] != 0.0:  # the last sweep's solve
                c0, c1, c2 = apply_inverse(f.pinv, i, hh * f.corr[i, 0], hh * f.corr[i, 1],
                                           hh * f.corr[i, 2])
                if s.sweeps == 1:
                    dq[i, 0] += c0
                    dq[i, 1] += c1
                    dq[i, 2] += c2
                else:
                    dq[i, 0] = f.dq0[i, 0] + c0
                    dq[i, 1] = f.dq0[i, 1] + c1
                    dq[i, 2] = f.dq0[i, 2] + c2
            vx = v[i, 0] + dq[i, 0]
            vy = v[i, 1] + dq[i, 1]
            wi = d.w[i] + dq[i, 2] if s.rotation else 0.0
        else:
            vx = (v[i, 0] * da + h * force[i, F_X] / d.mass[i]) * db
            vy = (v[i, 1] * da + h * force[i, F_Y] / d.mass[i]) * db
            wi = (d.w[i] * da + h * force[i, F_M] / d.inertia[i]) * db if s.rotation else 0.0
        local = (0.0, 0.0, 0.0)
        if f.local.shape[0]:
            local = (f.local[i, 0], f.local[i, 1], f.local[i, 2])
        roll = f.roll[i] if f.roll.shape[0] else 0.0
        vx, vy, grav, glob, dash, cap, lost, rolled = cap_and_budget(
            (v[i, 0], v[i, 1], d.w[i]), (vx, vy, wi), d.mass[i], d.inertia[i],
            (force[i, S_X], force[i, S_Y], force[i, S_M]), local, roll, h, s.alpha, s.gx,
            s.gy, s.vcap)
        if energy is None:
            f.vnew[i, 0], f.vnew[i, 1], f.vnew[i, 2] = vx, vy, wi
            f.terms[i, 0], f.terms[i, 1], f.terms[i, 2], f.terms[i, 3], f.terms[i, 4], \
                f.terms[i, 5] = grav, glob, dash, cap, lost, rolled
        else:
            sums = _add_budget(sums, (grav, glob, dash, cap, lost, rolled))
            if not _finite((vx, vy, wi)):
                _store_budget(energy, sums)
                return i
            _commit(d.x, v, d.w, f.far2, f.xref, i, vx, vy, wi, h)
    if energy is not None:
        _store_budget(energy, sums)
    return hi


@jit.helper
def _budget_sums(energy):
    """The energy budget's sums a disc's shares go to (gravity's work, global damping's loss,
    the dashpots' loss, the cap's cut, local damping's loss, rolling resistance's), taken out
    of `energy` into a tuple: a sum kept in an array waits on its last store at each disc."""
    return energy[0], energy[1], energy[2], energy[4], energy[5], energy[6]


@jit.helper
def _add_budget(sums, terms):
    """A disc's shares of the energy budget (moves) added to the sums (_budget_sums)."""
    return (sums[0] + terms[0], sums[1] + terms[1], sums[2] - terms[2], sums[3] + terms[3],
            sums[4] + terms[4], sums[5] + terms[5])


@jit.helper
def _store_budget(energy, sums):
    energy[0], energy[1], energy[2], energy[4], energy[5], energy[6] = sums


@jit.helper
def _finite(new):
    return math.isfinite(new[0]) and math.isfinite(new[1]) and math.isfinite(new[2])


@jit.part
def budget(f, n, energy):
    """The budget's shares summed in disc order into energy (the threaded kernel); the discs
    that may move: all n, or those before the first whose new velocity is not finite (which
    stops the step)."""
    sums = _budget_sums(energy)
    for i in range(n):
        sums = _add_budget(sums, (f.terms[i, 0], f.terms[i, 1], f.terms[i, 2], f.terms[i, 3],
                                  f.terms[i, 4], f.terms[i, 5]))
        if not _finite(f.vnew[i]):
            _store_budget(energy, sums)
            return i
    _store_budget(energy, sums)
    return n


@jit.part
def commit(lo, hi, d, f, h):
    """Discs lo..hi - 1 take their new velocity and spin, and move (the threaded kernel)."""
    for i in range(lo, hi):
        _commit(d.x, d.v, d.w, f.far2, f.xref, i, f.vnew[i, 0], f.vnew[i, 1], f.vnew[i, 2], h)


@jit.helper
def _commit(x, v, w, far2, xref, i, vx, vy, wi, h):
    """Disc i takes its new velocity and spin, and moves; far2[i] gets how far it now is from
    where the Verlet list was built (the next step's staleness test)."""
    v[i, 0] = vx
    v[i, 1] = vy
    w[i] = wi
    x[i, 0] += h * vx
    x[i, 1] += h * vy
    far2[i] = moved2(x, xref, i)


@jit.helper
def moved2(x, xref, i):
    """The square of disc i's move since the Verlet list was built (xref)."""
    ddx = x[i, 0] - xref[i, 0]
    ddy = x[i, 1] - xref[i, 1]
    return ddx * ddx + ddy * ddy


@jit.helper
def _dashpot_force(o, dq, i, r):
    """-A_c dq / 2 of a disc-body contact (what BodyWork.out holds of it) on disc i: minus the
    force (cx, cy) the implicit part of its dashpots puts on the body, the contact's matrix as
    add_dashpots builds it from zero."""
    c_n = o[6]
    c_s = o[7]
    nx = o[8]
    ny = o[9]
    tx = -ny
    ty = nx
    a0 = 0.0 + (c_n * nx * nx + c_s * tx * tx)
    a1 = 0.0 + (c_n * nx * ny + c_s * tx * ty)
    a2 = 0.0 + (c_n * ny * ny + c_s * ty * ty)
    a3 = 0.0 + c_s * tx * r[i]
    a4 = 0.0 + c_s * ty * r[i]
    return (0.5 * (a0 * dq[i, 0] + a1 * dq[i, 1] + a3 * dq[i, 2]),
            0.5 * (a1 * dq[i, 0] + a2 * dq[i, 1] + a4 * dq[i, 2]))


@jit.part
def body_dashpots(bw, nhits, r, dq, walls, rollers, report, h):
    """The implicit part of a disc-body dashpot, -A_c dq / 2 on the disc, is a force between
    disc and body: the body gets the opposite (a wall's load cell and report; a roller's force,
    moment and work at its rim), body by body, disc by disc (bw.hits; rollers None: none)."""
    energy = report.energy
    nw = walls.point.shape[0]
    nb = bw.state.shape[1]
    for c in range(nhits):
        i = bw.hits[c] // nb
        k = bw.hits[c] % nb
        o = bw.out[i, k]
        cx, cy = _dashpot_force(o, dq, i, r)
        if k < nw:
            bw.wf[k, 0] += cx
            bw.wf[k, 1] += cy
            # on the disc -c: its work at the wall's velocity (translation; the wall's spin is
            # left out of this small part)
            report.wall_work[k] -= h * (cx * walls.vel[k, 0] + cy * walls.vel[k, 1])
            energy[2] -= h * (cx * walls.vel[k, 0] + cy * walls.vel[k, 1])
        elif rollers is not None:
            rol = rollers.state
            kr = k - nw
            lx = o[10] - rol[kr, rk.CX]
            ly = o[11] - rol[kr, rk.CY]
            bw.rf[kr, 0] += cx
            bw.rf[kr, 1] += cy
            bw.rf[kr, 2] += lx * cy - ly * cx
            om = rol[kr, rk.SPIN]
            pw = cx * (rol[kr, rk.VX] - om * ly) + cy * (rol[kr, rk.VY] + om * lx)
            rollers.out[kr, rk.OUT_WORK] -= h * pw
            energy[2] -= h * pw


@jit.part
def move_walls(walls, wf, h):
    """Every wall's motion over a step: a kinematic one at its velocity and spin; a platen
    (mode 1) along its normal under the bed's force wf, its spring and its dashpot (central
    differences; weightless and free of global damping, as in the pymunk engine)."""
    wp = walls.point
    wvel = walls.vel
    for k in range(wp.shape[0]):
        if walls.mode[k] == 1:
            ux = math.cos(walls.angle[k])
            uy = math.sin(walls.angle[k])
            drive = walls.drive
            fxk = wf[k, 0] + walls.spring[k] * (drive[k, 0] - wp[k, 0]) \
                - walls.damp[k] * wvel[k, 0]
            fyk = wf[k, 1] + walls.spring[k] * (drive[k, 1] - wp[k, 1]) \
                - walls.damp[k] * wvel[k, 1]
            vn = -wvel[k, 0] * uy + wvel[k, 1] * ux  # along the normal (-uy, ux)
            vn = vn + h * (-fxk * uy + fyk * ux) / walls.mass[k]  # no global damping
            vt = walls.drive_vel[k, 0] * ux + walls.drive_vel[k, 1] * uy  # the driver's
            wvel[k, 0] = -vn * uy + vt * ux
            wvel[k, 1] = vn * ux + vt * uy
            drive[k, 0] += h * walls.drive_vel[k, 0]
            drive[k, 1] += h * walls.drive_vel[k, 1]
        wp[k, 0] += h * wvel[k, 0]
        wp[k, 1] += h * wvel[k, 1]
        walls.angle[k] += h * walls.spin[k]


@jit.part
def move_rollers(rollers, rf, gx, gy, h, last):
    """A roller's free parts move under the bed's force and moment rf, gravity and their own
    prescribed ones (central differences, as a disc; no damping); a kinematic part at its
    velocity and spin. At the last step the bed's force and moment go to the report."""
    rol = rollers.state
    for k in range(rol.shape[0]):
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
            rollers.out[k, rk.OUT_FX] = rf[k, 0]
            rollers.out[k, rk.OUT_FY] = rf[k, 1]
            rollers.out[k, rk.OUT_TORQUE] = rf[k, 2]
