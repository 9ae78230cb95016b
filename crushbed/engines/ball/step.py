"""The ball kernel's loop: `steps` steps of the BALL scheme (thesis Fig. 3.1: FORD over every
contact, then MOTION over every disc), written once and compiled for each contact law twice
(`kernels(law)`): `advance` on one thread and `advance_threads` on numba's threads, which give
the same bits (tests/test_threads.py).

Each part of a step runs over chunks of pairs or discs whose items write only their own rows
(forces.py, motion.py): on one thread the chunks run in turn, on many at once, and what sums
over contacts or discs is then added serially in a fixed order (forces.contact_sums,
motion.budget). Where a part has two forms, the global THREADED picks one: on threads each
pair's results are kept in a row and each disc gathers its own; on one thread each pair's
force is added to its two discs as it is found and each disc moves as its velocity is found,
in the same order, so both give the same bits without one thread paying for the rows
(forces.pair_contacts). The box, the periodic cell and the rollers are data the loop reads, and
`cell` and `rollers` are None in a scene without them: numba then compiles that scene's loop
without their lines (it prunes a branch on an argument that is None), so a box compiles only
what it runs, and the cell's and the rollers' loops on their first use.

Returns the Verlet list (pi, pj, pfs, pfn, pmr), which the call may rebuild; every other array is
updated in place. report.diag receives [code, disc, value, rebuilds, max_overlap_ratio,
kinetic_energy, step]: step is the index of the step under way, the one that stopped the call
when code is not OK (NAN: disc's velocity not finite; ESCAPE: disc behind wall `value`;
OVERLAP: ratio `value` above the limit; CELL: the periodic cell has shrunk below twice the
largest diameter, to `value`, where a disc could touch two images of another). A stop leaves
the state a serial sweep stopped at that point leaves.

The contact dashpots (settings.implicit; docs/stability.md):

- explicit, BALL's (Cundall & Strack 1979): each dashpot acts on the relative velocity of the
  half step before, v(n-1/2), as the springs act on x(n). An explicit dashpot lowers the
  stable step, and the shear dashpots of a disc with n stuck contacts gang up on its spin
  (damping ratio zeta sqrt(2 n)): at FRAC 0.2 such a disc spins unstably from n = 4.
- implicit: in each disc's dashpots its own velocity is taken at the mid-step,
  (v(n-1/2) + v(n+1/2)) / 2, as eq. 3.4-3.5 take it in the global damping, its neighbours' at
  n-1/2; the disc's share of a disc-disc dashpot is weighted by m_i / m* = 1 + m_i / m_j (1
  against a wall). Per disc that is a 3x3 solve, (M (1 + alpha h/2) + h A / 2) dq =
  h (F - alpha M q), A the disc's weighted dashpot blocks on q = (vx, vy, w). Over the bed this
  is central differences with time-centred dashpots C plus an added inertia h (D - C) / 2, D
  the block diagonal of the A's; the weights make D - C positive semi-definite (per dashpot
  c g g^T with g = (g_i, g_j): D - C = c (sqrt(l) g_i, -g_j / sqrt(l))(...)^T, l = m_i / m_j),
  so the dashpots cannot lower the undamped limit omega h < 2, and since D - C vanishes on the
  motion of a single contact about its centre of mass, a two-body impact is exactly the
  centred scheme and conserves momentum. Weight 1 (plain Jacobi) leaves D - C indefinite: its
  limit falls to 0.66 of the FRAC 0.2 rule in a hexagonal lattice. Then `sweeps` Jacobi
  sweeps towards dashpots centred on both discs' velocities, (M (1 + alpha h/2) + h C / 2) dq
  = h (F - alpha M q): each keeps the scheme's inertia at least the centred one's (the partial
  sums of its Neumann series), so the stable step stays the undamped one, and shrinks the
  added inertia (one sweep, the engine's default, brings the trajectories at FRAC 0.2 and low
  friction back to the explicit scheme's accuracy).

Walls with mode 0 move at their velocity (kinematic); mode 1 is a platen on a load cell
(model.Platen, motion.move_walls). Rollers: roller_kernel. The periodic cell: cell_kernel.

The energy budget (crushbed.sim.history.ENERGY_UNITS) is summed into report.energy = [gravity's
work, global damping's loss, the contact dashpots' loss, slip's loss, the velocity cap's cut,
local damping's loss, rolling resistance's loss (rolling.py)] and report.wall_work (W,), the
work each wall does on the bed. Each disc's kinetic energy changes over a step by exactly h
F.q_mid, F the force the update applied (the cap's impulse included) and q_mid the mean of its
velocity before and after (central differences; the disc moves at the capped velocity, so q_mid
is taken with it). F is split into the springs' forces, gravity, global damping (-alpha M times
the mean of the old and the uncapped velocity), local damping, the cap and the dashpots (the
rest: the explicit part and, with implicit dashpots, the solve's), each giving its share of h
F.q_mid. A body contact's forces work at the body's point velocity (its rolling torque at its
spin); slip loses what the law says, an EPSD2 rolling spring what its yield does (in the
springs' part), and a CDT rolling torque its work. springs.stored states the springs' energy
that this work telescopes to.
"""

from __future__ import annotations

import math
import types
from typing import Any, NamedTuple

import numpy as np
from numba import njit, prange

from crushbed.engines.ball import cell_kernel as ck
from crushbed.engines.ball import forces, jit, motion, pair_list, rolling, springs
from crushbed.engines.ball.records import (
    PAIR_OUT,
    PAIR_OUT_ROLLING,
    BodyWork,
    DiscWork,
    PairWork,
    Springs,
)
from crushbed.physics.contact_laws import ContactLaw

OK, NAN, ESCAPE, OVERLAP, CELL = 0, 1, 2, 3, 4
CHUNK = 1024  # pairs or discs a thread takes at a time


@jit.helper
def _chunks(n):
    return (n + CHUNK - 1) // CHUNK


@njit(cache=True)
def _pair_work(pairs, n, s, cell, threaded):
    """The per-pair scratch of a Verlet list (records.PairWork): one thread's kernel needs
    only touch and, with sweeps, dash."""
    npair = pairs.pi.shape[0]
    sweeps = s.sweeps if s.implicit else 0
    dashes = npair if sweeps or (threaded and s.implicit) else 0
    rows = npair if threaded else 0
    cells = rows if cell is not None else 0
    if threaded:
        jstart, jlist, istart = pair_list.pair_index(pairs.pi, pairs.pj, n)
    else:
        jstart = jlist = istart = np.zeros(0, np.int64)
    return PairWork(np.zeros(npair, np.int8),
                    np.empty((rows, PAIR_OUT_ROLLING if s.rolling else PAIR_OUT)),
                    np.empty((dashes, 4)), np.empty((rows if sweeps else 0, 4)),
                    np.empty((cells, 5)), jstart, jlist, istart)


@njit(cache=True)
def _disc_work(n, s, xref, threaded):
    """The per-disc scratch of a call (records.DiscWork); xref the caller's. One thread's
    kernel moves each disc as it computes its velocity (motion.moves): no vnew, terms."""
    m = n if s.implicit else 0
    sweeps = s.sweeps if s.implicit else 0
    k = n if threaded else 0
    return DiscWork(np.zeros((n, 6)), np.zeros((n if s.local > 0.0 else 0, 3)),
                    np.zeros(n if s.rolling == rolling.CDT else 0),
                    np.zeros((m, 6)), np.zeros((m, 6)),
                    np.zeros((n if sweeps else 0, 3)), np.zeros((m, 3)),
                    np.zeros((n if sweeps > 1 else 0, 3)), np.zeros((k, 3)), np.zeros((k, 6)),
                    np.zeros(n), xref)


@jit.part
def _stale(d, xref, cell, far2, reach, skin):
    """Whether the Verlet list must be rebuilt: a disc has moved more than half the skin since
    the last build (far2: each disc's squared move, filled by the loop; in a periodic cell,
    cell_kernel.list_is_stale)."""
    if cell is not None:
        return ck.list_is_stale(d.x, xref, cell, reach, skin)
    far = 0.0
    for i in range(far2.shape[0]):
        far = max(far, far2[i])
    return far > 0.25 * skin * skin


@njit(cache=True)
def _rebuild(d, contacts, cell, skin, xref, rolls):
    """The Verlet list built anew, the springs of the pairs that stay carried over (the normal
    one too: a law may read it, contact_laws.ContactLaw.kernel; and the rolling torques, if
    `rolls`)."""
    pi, pj, pfs = contacts.pi, contacts.pj, contacts.pfs
    if cell is not None:
        pi, pj, pfs = ck.build_pairs_cell(d.x, d.r, skin, cell, pi, pj, pfs, pi.shape[0])
        cell[ck.LXREF] = cell[ck.LX]
        cell[ck.LYREF] = cell[ck.LY]
    else:
        pi, pj, pfs = pair_list.build_pairs(d.x, d.r, skin, pi, pj, pfs, pi.shape[0])
    pair_list.copy2(d.x, xref)
    pfn = pair_list.carried(pi, pj, d.x.shape[0], contacts.pi, contacts.pj, contacts.pfn,
                            contacts.pi.shape[0])
    if rolls:
        pmr = pair_list.carried(pi, pj, d.x.shape[0], contacts.pi, contacts.pj, contacts.pmr,
                                contacts.pi.shape[0])
    else:
        pmr = np.zeros(pi.shape[0])
    return Springs(pi, pj, pfs, pfn, contacts.bfs, contacts.bfn, pmr, contacts.bmr)


@jit.part
def _start_step(d, walls, bw, sums, report, last):
    """Each step's fresh sums and wall directions; at the last step, where the forces it
    computes are (report.x_force, wp_force, wang_force)."""
    for k in range(walls.point.shape[0]):
        walls.unit[k, 0] = math.cos(walls.angle[k])
        walls.unit[k, 1] = math.sin(walls.angle[k])
        bw.wf[k, 0] = 0.0
        bw.wf[k, 1] = 0.0
    for k in range(bw.rf.shape[0]):
        bw.rf[k, 0] = bw.rf[k, 1] = bw.rf[k, 2] = 0.0
    for q in range(5):
        sums[q] = 0.0
    if last:
        pair_list.copy2(d.x, report.x_force)
        pair_list.copy2(walls.point, report.wp_force)
        pair_list.copy1(walls.angle, report.wang_force)


@jit.helper
def _buffers(contacts, bw, flip):
    """-> (old fs, old fn, new fs, new fn, old rolling torques, new ones): the disc-body
    springs a step reads and the buffer it writes: the caller's (contacts) and the kernel's
    (bw) in turn, `flip` when the step's old ones are in the kernel's. (A buffer swap by new
    records instead costs a step of the standard scene about 1.8 us of numba's reference
    counts, a third of it.)"""
    if flip:
        return bw.bfs, bw.bfn, contacts.bfs, contacts.bfn, bw.bmr, contacts.bmr
    return contacts.bfs, contacts.bfn, bw.bfs, bw.bfn, contacts.bmr, bw.bmr


@jit.part
def _keep_springs(contacts, bw, flip):
    """The disc-body springs back in the caller's arrays (when they are in the kernel's)."""
    if flip:
        pair_list.copy2(bw.bfs, contacts.bfs)
        pair_list.copy2(bw.bfn, contacts.bfn)
        pair_list.copy2(bw.bmr, contacts.bmr)


@jit.part
def _escaped(contacts, bw, flip, disc, body):
    """The springs as a sweep over the bodies that stopped at disc `disc`'s contact with body
    `body` leaves them, in the step's old buffer: those of the contacts before it (body by
    body, disc by disc) new, the rest as they were."""
    old_fs, old_fn, new_fs, new_fn, old_mr, new_mr = _buffers(contacts, bw, flip)
    n = old_fs.shape[0]
    for k in range(body + 1):
        for j in range(n if k < body else disc):
            old_fs[j, k] = new_fs[j, k]
            old_fn[j, k] = new_fn[j, k]
            old_mr[j, k] = new_mr[j, k]


@jit.part
def _cell_step(d, cell, sums, h):
    """The periodic cell's stress at this step (the contacts' part in sums, the kinetic part
    sum m v (x) v of the velocities relative to the mean field added), its work and stiffness;
    then the step's strain, and the servo's rate. Returns CELL if the cell is now too small."""
    area = cell[ck.LX] * cell[ck.LY]
    cxx, cyy, cxy = sums[0], sums[1], sums[2]
    v = d.v
    for i in range(d.x.shape[0]):
        cxx += d.mass[i] * v[i, 0] * v[i, 0]
        cyy += d.mass[i] * v[i, 1] * v[i, 1]
        cxy += d.mass[i] * v[i, 0] * v[i, 1]
    cell[ck.SXX] = cxx / area
    cell[ck.SYY] = cyy / area
    cell[ck.SXY] = cxy / area
    cell[ck.STIFF_X] = sums[3] / area
    cell[ck.WORK] += sums[4]
    ck.strain_and_wrap(d.x, cell, h)
    cell[ck.EXX_BEFORE] = cell[ck.EXX]
    cell[ck.EYY_BEFORE] = cell[ck.EYY]
    if cell[ck.SERVO] != 0.0:
        cell[ck.EXX] = ck.servo_rate(cell, h)
    px = cell[ck.PX] != 0.0
    py = cell[ck.PY] != 0.0
    if (px and cell[ck.LX] < cell[ck.LMIN]) or (py and cell[ck.LY] < cell[ck.LMIN]):
        return CELL, min(cell[ck.LX] if px else math.inf, cell[ck.LY] if py else math.inf)
    return OK, 0.0


@jit.part
def _finish(d, report, rebuilds, max_ratio):
    ke = 0.0
    for i in range(d.x.shape[0]):
        ke += 0.5 * d.mass[i] * (d.v[i, 0] ** 2 + d.v[i, 1] ** 2) \
            + 0.5 * d.inertia[i] * d.w[i] ** 2
    report.diag[3] = rebuilds
    report.diag[4] = max_ratio
    report.diag[5] = ke


def _step(law, s, d, walls, rollers, cell, contacts, pw, f, bw, report, sums, last, flip):
    """One step: FORD over every contact, then MOTION over every disc, the bodies' motion and
    the cell's strain; the disc-body springs read from one buffer and written to the other
    (_buffers). Returns (code, disc
    or body, value, the largest overlap ratio): OK, or the stop (the module's docstring). The
    prange loops here run on numba's threads in the threaded kernel; every record they read
    is an argument (numba's threads rebuild a record in their own code from its definition)."""
    n = d.x.shape[0]
    npair = contacts.pi.shape[0]
    _start_step(d, walls, bw, sums, report, last)
    # --- force-displacement (FORD): each pair, then each disc's sum and its bodies ---
    max_ratio = 0.0
    if THREADED:
        for c in prange(_chunks(npair)):
            forces.pair_contacts(c * CHUNK, min(npair, (c + 1) * CHUNK), law, d, contacts, pw,
                                 cell, s, None, None, None)
    else:
        forces.start_sums(0, n, d, f, s)
        max_ratio = forces.pair_contacts(0, npair, law, d, contacts, pw, cell, s, f,
                                         report.energy, sums)
    # (each disc's implicit solve with them: it needs only the disc's own sums; the solve of
    # a step that then stops is not used)
    for c in prange(_chunks(n)):
        lo, hi = c * CHUNK, min(n, (c + 1) * CHUNK)
        if THREADED:
            forces.gather_pairs(lo, hi, d, contacts, pw, f, s)
        forces.body_forces(lo, hi, law, d, _buffers(contacts, bw, flip), walls, rollers, bw,
                           f, s)
        if s.local > 0.0:
            motion.local_damping(lo, hi, d, f, s)
        if s.implicit:
            motion.solves(lo, hi, d, f, s)
    ratio, nhits, esc_disc, esc_body = forces.contact_sums(d, pw, bw, walls, rollers, cell,
                                                           report, sums)
    max_ratio = max(max_ratio, ratio)
    if esc_disc >= 0:
        return ESCAPE, esc_disc, float(esc_body), max_ratio
    if max_ratio > s.overlap_limit:
        return OVERLAP, 0, max_ratio, max_ratio
    # --- law of motion (MOTION), eq. 3.4-3.5, then the velocity cap (5.8.3) ---
    sweeps = s.sweeps if s.implicit else 0
    if sweeps > 1:
        pair_list.copy2(f.dq, f.dq0)
    for sweep in range(sweeps):
        if not THREADED:
            motion.sweep_pairs(0, npair, contacts, pw, d, f.dq, f.corr)
            if sweep < sweeps - 1:
                motion.correct(0, n, sweep, f, 0.5 * s.h)
            continue
        for c in prange(_chunks(npair)):
            motion.sweep_pairs(c * CHUNK, min(npair, (c + 1) * CHUNK), contacts, pw, d, f.dq,
                               None)
        if sweep == sweeps - 1:
            break  # the last sweep's gather and solve are with motion.moves
        for c in prange(_chunks(n)):
            lo, hi = c * CHUNK, min(n, (c + 1) * CHUNK)
            motion.gather_sweep(lo, hi, pw, d.r, f.corr)
            motion.correct(lo, hi, sweep, f, 0.5 * s.h)
    if THREADED:
        for c in prange(_chunks(n)):
            lo, hi = c * CHUNK, min(n, (c + 1) * CHUNK)
            if sweeps:
                motion.gather_sweep(lo, hi, pw, d.r, f.corr)
            motion.moves(lo, hi, d, f, s, None)
        moved = motion.budget(f, n, report.energy)
        for c in prange(_chunks(moved)):
            motion.commit(c * CHUNK, min(moved, (c + 1) * CHUNK), d, f, s.h)
    else:
        moved = motion.moves(0, n, d, f, s, report.energy)
    if moved < n:
        return NAN, moved, 0.0, max_ratio
    if s.implicit:
        motion.body_dashpots(bw, nhits, d.r, f.dq, walls, rollers, report, s.h)
    motion.move_walls(walls, bw.wf, s.h)
    if rollers is not None:
        motion.move_rollers(rollers, bw.rf, s.gx, s.gy, s.h, last)
    if last:
        pair_list.copy2(bw.wf, report.wall_force)
    if cell is not None:
        code, value = _cell_step(d, cell, sums, s.h)
        return code, 0, value, max_ratio
    return OK, 0, 0.0, max_ratio


def _advance(steps, law, s, d, walls, rollers, cell, contacts, report, xref):
    """`steps` steps of length s.h (the module's docstring); law: the contact law's settings
    (contact_laws.ContactLaw.settings), s: records.Settings, the rest records.* and xref
    (N, 2), the positions at the last list build. Each step is `_step`, on one thread or on
    many (kernels)."""
    n = d.x.shape[0]
    nw = walls.point.shape[0]
    nr = 0
    if rollers is not None:
        nr = rollers.state.shape[0]
    diag = report.diag
    f = _disc_work(n, s, xref, THREADED)
    bw = BodyWork(np.zeros((n, nw + nr), np.int8), np.empty((n, nw + nr, forces.OUT_SIZE)),
                  np.zeros(n, np.int8), np.zeros(n, np.int64), np.empty(n * (nw + nr), np.int64),
                  np.empty_like(contacts.bfs), np.empty_like(contacts.bfn),
                  np.zeros_like(contacts.bmr), np.zeros((nw, 2)), np.zeros((nr, 3)))
    flip = False  # whether the disc-body springs are in bw's buffer (_buffers)
    pw = _pair_work(contacts, n, s, cell, THREADED)
    sums = np.zeros(5)
    reach = s.skin
    for i in range(n):
        reach = max(reach, 2.0 * d.r[i] + s.skin)
    rebuilds = 0
    max_ratio = 0.0
    if cell is None:  # the staleness test of the first step (motion.commit's for the others)
        for i in range(n):
            f.far2[i] = motion.moved2(d.x, xref, i)
    for step in range(steps):
        diag[6] = step
        if _stale(d, xref, cell, f.far2, reach, s.skin):
            contacts = _rebuild(d, contacts, cell, s.skin, xref, s.rolling != rolling.NONE)
            pw = _pair_work(contacts, n, s, cell, THREADED)
            rebuilds += 1
        code, which, value, max_ratio = _step_kernel(law, s, d, walls, rollers, cell, contacts,
                                                     pw, f, bw, report, sums,
                                                     step == steps - 1, flip)
        if code == ESCAPE:
            _escaped(contacts, bw, flip, which, int(value))
        else:  # the step's new disc-body springs are the next step's old ones
            flip = not flip
        if code != OK:
            _keep_springs(contacts, bw, flip)
            diag[0] = code
            diag[1] = which
            diag[2] = value
            return contacts.pi, contacts.pj, contacts.pfs, contacts.pfn, contacts.pmr
    _keep_springs(contacts, bw, flip)
    _finish(d, report, rebuilds, max_ratio)
    return contacts.pi, contacts.pj, contacts.pfs, contacts.pfn, contacts.pmr


#: the step each law's loop calls, and whether it is the threaded one: kernels() binds both
#: in each twin (numba compiles a global as a constant, and prunes the other branch)
_step_kernel = None
THREADED = False


def _twin(fn, name, **bound):
    """fn under another name (and with the globals `bound` set to other values): numba caches
    a function by its qualified name, so each compile of the same source (serial, parallel,
    each law) needs its own, else one loads another's."""
    twin = types.FunctionType(fn.__code__, {**fn.__globals__, **bound}, name, fn.__defaults__,
                              fn.__closure__)
    twin.__qualname__ = name
    twin.__doc__ = fn.__doc__
    return twin


class Kernels(NamedTuple):
    """One contact law's compiled kernel: `advance` (one thread), `advance_threads` (numba's
    threads; the same results to the bit) and `stored` (springs.stored)."""

    law: ContactLaw
    advance: Any
    advance_threads: Any
    stored: Any


_KERNELS: dict[str, Kernels] = {}


def kernels(law: ContactLaw) -> Kernels:
    """The kernel of `law`, made on first use. Each law's functions have names of their own
    (advance_linear, ...), so numba keeps a cache index a law: an index holds the types of the
    law's settings, and one of a law registered by a script or a test must not stand in the
    way of another process's (numba cannot read an index whose types it cannot import). Each
    is compiled on its first call (the threaded one only where threads run) and then cached
    on disk (crushbed.cache)."""
    made = _KERNELS.get(law.name)
    if made is None or made.law is not law:
        name = law.name
        one = njit(cache=True, _nrt=False)(_twin(_step, f"step_{name}"))
        many = njit(cache=True, parallel=True)(_twin(_step, f"step_threads_{name}",
                                                     THREADED=True))
        made = _KERNELS[name] = Kernels(
            law, njit(cache=True)(_twin(_advance, f"advance_{name}", _step_kernel=one)),
            njit(cache=True)(_twin(_advance, f"advance_threads_{name}", _step_kernel=many,
                                   THREADED=True)),
            njit(cache=True, _nrt=False)(_twin(springs.stored, f"stored_{name}")))
    return made
