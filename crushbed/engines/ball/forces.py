"""Force-displacement of the ball kernel (thesis 3.1, subroutine FORD; SPEC 2): every contact's
force by the scene's contact law (law.py), and each disc's sum of them.

Computed per contact, then gathered per disc in a fixed order, so that one thread or many give
the same bits: `pair_contacts` evaluates the disc-disc pairs of a range of the Verlet list;
`gather_pairs` gathers, for a range of discs, each disc's pair forces in the list's order
(pair_list.pair_index), and `body_forces` evaluates its contacts with the walls and then the
rollers, body by body; `contact_sums` then adds what sums over contacts (the energy budget,
each body's force, work and moment, the periodic cell's stress) serially, pairs in the list's
order, then body by body, disc by disc.

Conventions (geometry.py): the force on disc i is -Fn n + Fs t and on the other body the
opposite; both get the moment +Fs R (R their own radius).

A part that runs per range takes the kernel's records and reads their arrays once; a helper
that runs per contact takes arrays and scalars: a call with whole records copies all their
arrays, and LLVM does not inline such a call.
"""

from __future__ import annotations

import math

from crushbed.engines.ball import cell_kernel as ck
from crushbed.engines.ball import geometry as geo
from crushbed.engines.ball import jit, motion, rolling
from crushbed.engines.ball import law as laws
from crushbed.engines.ball import roller_kernel as rk
from crushbed.engines.ball.records import (
    D_CN,
    D_CS,
    D_NX,
    D_NY,
    F_M,
    F_X,
    F_Y,
    P_EX,
    P_EY,
    P_FS,
    P_FST,
    P_RATIO,
    P_RLOSS,
    P_RM,
    P_SLIP,
    P_SX,
    P_SY,
    PAIR_OUT,
    S_M,
    S_X,
    S_Y,
)

# what a disc-body contact gave in the step (BodyWork.out's columns): the force on the disc,
# the body's work on the disc and that work's dashpot part, the slip loss, the overlap ratio,
# the dashpots, the normal and the contact point, the rolling torque on the disc and the
# rolling resistance's loss
OUT_FX, OUT_FY, OUT_WORK, OUT_DASH, OUT_SLIP, OUT_RATIO = 0, 1, 2, 3, 4, 5
OUT_CN, OUT_CS, OUT_NX, OUT_NY, OUT_QX, OUT_QY = 6, 7, 8, 9, 10, 11
OUT_RM, OUT_RLOSS = 12, 13
OUT_SIZE = 14


@jit.law_part  # takes the law
def pair_contacts(lo, hi, law, d, pairs, pw, cell, s, f, energy, sums):
    """FORD for the pairs lo..hi - 1: the law on each pair's overlap, its springs stored in
    pfn, pfs (0 when not touching: a contact that ended drops its shear history), its dashpots
    and normal in pw.dash for the implicit dashpots' sweeps. Then, on numba's threads (f
    None), the rest kept in pw's rows for the per-disc sums (gather_pairs) and contact_sums;
    on one thread, each pair's force added to its two discs' sums in f as it is found (after
    start_sums), its slip loss to energy and its parts of the periodic cell's sums to sums. A
    disc's pairs come in the list's order, which is the order gather_pairs adds them in (its
    pairs as the second disc, i < it, then its own run), so both give the same bits, and one
    thread saves a pass over the rows (issue 24). With rolling resistance (s.rolling), each
    pair's rolling torque (rolling.py) too, kept in pmr, its loss in energy[6]. Returns the
    largest overlap ratio (one thread; 0 on threads)."""
    x, r, mass = d.x, d.r, d.mass
    max_ratio = 0.0
    slip = 0.0  # energy[3] as it grows (a local: a sum in memory waits on its last store)
    rolled = 0.0  # energy[6] likewise
    if energy is not None:
        slip = energy[3]
        rolled = energy[6]
    for p in range(lo, hi):
        i = pairs.pi[p]
        j = pairs.pj[p]
        dx, dy = geo.branch(x, i, j, cell)
        d2 = dx * dx + dy * dy
        reach = r[i] + r[j]
        if d2 >= reach * reach or d2 == 0.0:
            pairs.pfs[p] = 0.0
            pairs.pfn[p] = 0.0
            if s.rolling:
                pairs.pmr[p] = 0.0
            pw.touch[p] = 0
            continue
        dist = math.sqrt(d2)
        overlap = reach - dist
        nx = dx / dist
        ny = dy / dist
        vn, vt = geo.pair_motion(d.v, d.w, r, i, j, cell, dx, dy, nx, ny)
        reff = geo.effective_radius(r[i], r[j])
        fn, fs, fn_t, fs_t, c_n, c_s, loss = laws.contact(
            law, d.params, i, d.params, j, overlap, reff, vn, vt,
            mass[i] * mass[j] / (mass[i] + mass[j]), pairs.pfs[p], pairs.pfn[p], s.h)
        pairs.pfs[p] = fs
        pairs.pfn[p] = fn
        pw.touch[p] = 1
        m_r = 0.0
        loss_r = 0.0
        if s.rolling:
            m_r, loss_r = rolling.torque(
                s.rolling, s.roll_col, d.params, i, d.params, j, fn,
                laws.normal_stiffness(law, d.params, i, d.params, j, overlap, reff), reff,
                d.w[i] - d.w[j], pairs.pmr[p], s.h)
            pairs.pmr[p] = m_r
        ex = -fn_t * nx + fs_t * -ny
        ey = -fn_t * ny + fs_t * nx
        sx = -fn * nx + fs * -ny
        sy = -fn * ny + fs * nx
        ratio = overlap / min(r[i], r[j])
        if pw.dash.shape[0]:
            pw.dash[p, D_CN] = c_n
            pw.dash[p, D_CS] = c_s
            pw.dash[p, D_NX] = nx
            pw.dash[p, D_NY] = ny
        if f is None:
            _set_row(pw.out, p, (ex, ey, sx, sy, fs_t, fs, loss, ratio))
            if s.rolling:
                pw.out[p, P_RM] = m_r
                pw.out[p, P_RLOSS] = loss_r
        else:
            _add_pair(f.force, i, True, ex, ey, sx, sy, fs_t, fs, r[i])
            _add_pair(f.force, j, False, ex, ey, sx, sy, fs_t, fs, r[j])
            if s.rolling:
                _add_rolling(f.force, f.roll, i, m_r, s.rolling)
                _add_rolling(f.force, f.roll, j, -m_r, s.rolling)
                rolled += loss_r
            if s.implicit:
                # each disc's share weighted by m_i / m* = 1 + m_i / m_j (step.py)
                motion.add_pair_dashpots(f.adp, i, 1.0 + mass[i] * d.inv_m[j], c_n, c_s, nx,
                                         ny, r[i], True)
                motion.add_pair_dashpots(f.adp, j, 1.0 + mass[j] * d.inv_m[i], c_n, c_s, nx,
                                         ny, r[j], False)
            slip += loss
            max_ratio = max(max_ratio, ratio)
        if cell is not None:
            # sigma = (1/A) sum f_j (x) d, f_j = -(ex, ey) the force on j: compressive +;
            # the strain's part E d h of the relative motion, against the springs (at the
            # mean of the rates of the half steps before and after: ck.EXX_BEFORE)
            terms = (ex * dx, ey * dy, 0.5 * (ex * dy + ey * dx),
                     laws.normal_stiffness(law, d.params, i, d.params, j, overlap, reff)
                     * nx * nx * dx * dx,
                     0.5 * s.h * (sx * (cell[ck.EXX] + cell[ck.EXX_BEFORE]) * dx
                                  + sy * (cell[ck.EYY] + cell[ck.EYY_BEFORE]) * dy))
            if f is None:
                for q in range(5):
                    pw.cellc[p, q] = terms[q]
            else:
                _add_cell(sums, terms)
    if energy is not None:
        energy[3] = slip
        energy[6] = rolled
    return max_ratio


@jit.part
def start_sums(lo, hi, d, f, s):
    """The sums of discs lo..hi - 1 before their contacts (one thread's pair_contacts adds to
    them)."""
    for i in range(lo, hi):
        _start_sums(f.force, f.adp, f.roll, i, d.mass[i], s.gx, s.gy)


@jit.helper
def _start_sums(force, adp, roll, i, m, gx, gy):
    """Disc i's sums before its contacts (DiscWork.force, .adp, .roll): gravity's force, no
    moment, no dashpot, no CDT torque."""
    force[i, F_X] = m * gx
    force[i, F_Y] = m * gy
    force[i, F_M] = 0.0
    force[i, S_X] = 0.0
    force[i, S_Y] = 0.0
    force[i, S_M] = 0.0
    if adp.shape[0]:
        for q in range(6):
            adp[i, q] = 0.0
    if roll.shape[0]:
        roll[i] = 0.0


@jit.helper
def _add_pair(force, i, first, ex, ey, sx, sy, fs_t, fs, ri):
    """A pair's force (ex, ey on its first disc, sx, sy the springs' part) and moments on disc
    i, its first disc or its second."""
    if first:
        force[i, S_X] += sx
        force[i, S_Y] += sy
        force[i, F_X] += ex
        force[i, F_Y] += ey
    else:
        force[i, S_X] -= sx
        force[i, S_Y] -= sy
        force[i, F_X] -= ex
        force[i, F_Y] -= ey
    force[i, S_M] += fs * ri
    force[i, F_M] += fs_t * ri


@jit.helper
def _add_rolling(force, roll, i, m, model):
    """A rolling torque m on disc i: an EPSD2 spring's is a spring's (in the springs' part of
    its moment, S_M), a CDT torque's is kept apart in roll (its work is all lost)."""
    force[i, F_M] += m
    if model == rolling.EPSD2:
        force[i, S_M] += m
    else:
        roll[i] += m


@jit.helper
def _add_cell(sums, terms):
    """A pair's parts of the cell's sums (_cell_terms) into sums (contact_sums's order)."""
    sums[0] -= terms[0]
    sums[1] -= terms[1]
    sums[2] -= terms[2]
    sums[3] += terms[3]
    sums[4] += terms[4]


@jit.helper
def _wall_shape(x, v, w, r, i, wp, unit, length, vel, spin, k):
    """-> (state, shape): disc i against wall k: 0 apart, 2 behind it (an escape), 1 touching
    with the contact's shape (overlap, nx, ny, vn, vt, px, py, qx, qy): p the wall's point
    velocity at the contact q."""
    s, height, qx, qy = geo.wall_point(x, i, wp, k, unit[k, 0], unit[k, 1], length[k])
    none = (0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
    if height > r[i] or s < -r[i] or s > length[k] + r[i]:
        return 0, none
    if height < 0.0 and s >= 0.0 and s <= length[k]:
        return 2, none
    ddx = qx - x[i, 0]
    ddy = qy - x[i, 1]
    dist = math.sqrt(ddx * ddx + ddy * ddy)
    overlap = r[i] - dist
    if overlap <= 0.0 or dist == 0.0:
        return 0, none
    nx = ddx / dist
    ny = ddy / dist
    px, py, vn, vt = geo.body_motion(vel[k, 0], vel[k, 1], spin[k], wp[k, 0], wp[k, 1], qx, qy,
                                     v[i, 0], v[i, 1], w[i], r[i], nx, ny)
    return 1, (overlap, nx, ny, vn, vt, px, py, qx, qy)


@jit.helper
def _rim_shape(x, v, w, r, i, rol, k):
    """-> (state, shape): disc i against roller k's rim (roller_kernel), as _wall_shape."""
    d2, dx, dy = geo.rim_point(x, i, rol, k)
    reach = rol[k, rk.R] + r[i]
    if d2 >= reach * reach or d2 == 0.0:
        return 0, (0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
    dist = math.sqrt(d2)
    nx = -dx / dist  # from the disc's centre towards the roller's
    ny = -dy / dist
    qx = rol[k, rk.CX] - rol[k, rk.R] * nx  # the contact, on the rim
    qy = rol[k, rk.CY] - rol[k, rk.R] * ny
    px, py, vn, vt = geo.body_motion(rol[k, rk.VX], rol[k, rk.VY], rol[k, rk.SPIN],
                                     rol[k, rk.CX], rol[k, rk.CY], qx, qy, v[i, 0], v[i, 1],
                                     w[i], r[i], nx, ny)
    return 1, (reach - dist, nx, ny, vn, vt, px, py, qx, qy)


@jit.part
def gather_pairs(lo, hi, d, pairs, pw, f, s):
    """For discs lo..hi - 1 (the threaded kernel): each disc's sums over its pairs in the
    list's order, first those it is the second disc of (its jlist), then its own run (it is
    their first disc), from gravity on, into f's forces (the force, the moment, the springs'
    part of them) and its dashpot matrix into f.adp."""
    r, mass, inv_m = d.r, d.mass, d.inv_m
    pi, pj = pairs.pi, pairs.pj
    touch, out, dash = pw.touch, pw.out, pw.dash
    jstart, jlist, istart = pw.jstart, pw.jlist, pw.istart
    force = f.force
    for i in range(lo, hi):
        _start_sums(force, f.adp, f.roll, i, mass[i], s.gx, s.gy)
        for side in range(2):
            first = side == 1
            for t in range(istart[i] if first else jstart[i],
                           istart[i + 1] if first else jstart[i + 1]):
                p = t if first else jlist[t]
                if touch[p] == 0:
                    continue
                o = pj[p] if first else pi[p]
                _add_pair(force, i, first, out[p, P_EX], out[p, P_EY], out[p, P_SX], out[p, P_SY],
                          out[p, P_FST], out[p, P_FS], r[i])
                if s.rolling:
                    _add_rolling(force, f.roll, i, out[p, P_RM] if first else -out[p, P_RM],
                                 s.rolling)
                if s.implicit:
                    # each disc's share weighted by m_i / m* = 1 + m_i / m_j (step.py)
                    motion.add_pair_dashpots(f.adp, i, 1.0 + mass[i] * inv_m[o], dash[p, D_CN],
                                             dash[p, D_CS], dash[p, D_NX], dash[p, D_NY], r[i],
                                             first)


@jit.law_part  # takes the law
def body_forces(lo, hi, law, d, springs, walls, rollers, bw, f, s):
    """For discs lo..hi - 1, after their pairs: each disc's contacts with the walls and then
    the rollers (rollers None: none), body by body: the law on each, its springs (springs:
    the step's old shear and normal springs, and the buffers of its new ones) into the
    buffers, what the sums over contacts need into bw.out, and its force, moment and dashpots
    added to the disc's, as one sweep over the bodies after the pairs would add them. A disc
    behind a wall (an escape) stops its own sweep there (state 2); the loop stops the step.
    With rolling resistance, each contact's rolling torque against the disc's spin relative
    to the body's, in the buffers too; the body's work includes the torque's."""
    x, v, w, r, mass, params = d.x, d.v, d.w, d.r, d.mass, d.params
    old, old_fn, new_fs, new_fn, old_mr, new_mr = springs
    nw = walls.point.shape[0]
    nb = bw.state.shape[1]
    h = s.h
    for i in range(lo, hi):
        ax, ay, am, bx, by, bm = f.force[i, F_X], f.force[i, F_Y], f.force[i, F_M], \
            f.force[i, S_X], f.force[i, S_Y], f.force[i, S_M]
        near = 0
        for k in range(nb):
            if k < nw:
                state, shape = _wall_shape(x, v, w, r, i, walls.point, walls.unit,
                                           walls.length, walls.vel, walls.spin, k)
                bparams = walls.params
                row = k
                mstar = mass[i]
                reff = r[i]
                spin = walls.spin[k]
            else:
                if rollers is None:
                    break
                rol = rollers.state
                row = k - nw
                state, shape = _rim_shape(x, v, w, r, i, rol, row)
                bparams = rollers.params
                reff = geo.effective_radius(r[i], rol[row, rk.R])
                big = rol[row, rk.MASS]
                mstar = mass[i] if rol[row, rk.FREE_MOVE] == 0.0 else \
                    mass[i] * big / (mass[i] + big)
                spin = rol[row, rk.SPIN]
            bw.state[i, k] = state
            if state == 0:
                new_fs[i, k] = 0.0
                new_fn[i, k] = 0.0
                if s.rolling:
                    new_mr[i, k] = 0.0
                continue
            near = 1
            if state == 2:
                break  # the loop stops the step
            overlap, nx, ny, vn, vt, px, py, qx, qy = shape
            fn, fs, fn_t, fs_t, c_n, c_s, loss = laws.contact(
                law, params, i, bparams, row, overlap, reff, vn, vt, mstar, old[i, k],
                old_fn[i, k], h)
            new_fs[i, k] = fs
            new_fn[i, k] = fn
            m_r = 0.0
            loss_r = 0.0
            if s.rolling:
                m_r, loss_r = rolling.torque(
                    s.rolling, s.roll_col, params, i, bparams, row, fn,
                    laws.normal_stiffness(law, params, i, bparams, row, overlap, reff), reff,
                    w[i] - spin, old_mr[i, k], h)
                new_mr[i, k] = m_r
                if s.rolling == rolling.CDT:
                    loss_r = h * m_r * spin  # the body's side (moves takes the disc's)
                am += m_r
                if s.rolling == rolling.EPSD2:
                    bm += m_r
                else:
                    f.roll[i] += m_r
            sx = -fn * nx + fs * -ny
            sy = -fn * ny + fs * nx
            ex = -fn_t * nx + fs_t * -ny
            ey = -fn_t * ny + fs_t * nx
            bx += sx
            by += sy
            bm += fs * r[i]
            if s.implicit:
                # a body is not integrated with the discs: its dashpots are the disc's alone
                motion.add_dashpots(f.adp, i, 1.0, c_n, c_s, nx, ny, r[i])
            ax += ex
            ay += ey
            am += fs_t * r[i]
            _record(bw.out, i, k, (ex, ey, h * (ex * px + ey * py + m_r * spin),
                                   h * ((ex - sx) * px + (ey - sy) * py), loss,
                                   overlap / r[i], c_n, c_s, nx, ny, qx, qy, m_r, loss_r))
        bw.near[i] = near
        _set_sums(f.force, i, (ax, ay, am, bx, by, bm))


@jit.helper
def _set_row(out, p, values):
    """Row p of a pair's out (PAIR_OUT columns) from `values`."""
    for c in range(PAIR_OUT):
        out[p, c] = values[c]


@jit.helper
def _set_sums(force, i, sums):
    """Disc i's force, moment and their springs' part (DiscWork.force) from `sums`."""
    force[i, F_X], force[i, F_Y], force[i, F_M], force[i, S_X], force[i, S_Y], force[i, S_M] \
        = sums


@jit.helper
def _record(out, i, k, values):
    """What a disc-body contact gave, for the sums over contacts (OUT_* columns): the force on
    the disc, the body's work on the bed at its point's velocity and that work's dashpot part
    (also the body's side of that dashpot's loss), the slip loss, the overlap ratio, the
    dashpots, the normal, the contact point, the rolling torque on the disc and the rolling
    resistance's loss."""
    for c in range(OUT_SIZE):
        out[i, k, c] = values[c]


@jit.part
def contact_sums(d, pw, bw, walls, rollers, cell, report, sums):
    """What sums over the step's contacts, serially: the slip loss and the largest overlap
    ratio over the pairs in the list's order (from their rows in pw.out, the threaded
    kernel's: one thread's kernel sums them in pair_contacts and has none), then over the
    disc-body contacts body by body, disc by disc, with each wall's force and work and each
    roller's force, moment and work; in a periodic cell the contacts' part of its stress,
    stiffness and work into sums (5,).
    The touching contacts are listed in bw.hits, in that order. Returns (largest ratio, the
    number listed, the disc and body of the first escape or -1, -1)."""
    energy = report.energy
    max_ratio = 0.0
    rolls = pw.out.shape[1] > P_RM
    for p in range(pw.out.shape[0]):
        if pw.touch[p] == 1:
            energy[3] += pw.out[p, P_SLIP]
            if rolls:
                energy[6] += pw.out[p, P_RLOSS]
            if pw.out[p, P_RATIO] > max_ratio:
                max_ratio = pw.out[p, P_RATIO]
            if cell is not None:
                _add_cell(sums, pw.cellc[p])
    nnear = 0
    for i in range(d.x.shape[0]):
        if bw.near[i]:
            bw.order[nnear] = i
            nnear += 1
    nw = walls.point.shape[0]
    nb = bw.state.shape[1]
    nhits = 0
    for k in range(nb):
        for t in range(nnear):
            i = bw.order[t]
            if bw.state[i, k] == 2:
                return max_ratio, nhits, i, k
            if bw.state[i, k] != 1:
                continue
            bw.hits[nhits] = i * nb + k
            nhits += 1
            o = bw.out[i, k]
            energy[3] += o[OUT_SLIP]
            energy[6] += o[OUT_RLOSS]
            max_ratio = max(max_ratio, o[OUT_RATIO])
            ex = o[OUT_FX]
            ey = o[OUT_FY]
            energy[2] += o[OUT_DASH]
            if k < nw:
                bw.wf[k, 0] -= ex
                bw.wf[k, 1] -= ey
                report.wall_work[k] += o[OUT_WORK]
                if cell is not None:  # -(1/A) (q - x_i) (x) F on the disc
                    ddx = o[OUT_QX] - d.x[i, 0]
                    ddy = o[OUT_QY] - d.x[i, 1]
                    sums[0] -= ddx * ex
                    sums[1] -= ddy * ey
                    sums[2] -= 0.5 * (ddx * ey + ddy * ex)
            elif rollers is not None:
                rol = rollers.state
                kr = k - nw
                bw.rf[kr, 0] -= ex
                bw.rf[kr, 1] -= ey
                bw.rf[kr, 2] -= (o[OUT_QX] - rol[kr, rk.CX]) * ey \
                    - (o[OUT_QY] - rol[kr, rk.CY]) * ex + o[OUT_RM]
                rollers.out[kr, rk.OUT_WORK] += o[OUT_WORK]
    return max_ratio, nhits, -1, -1
