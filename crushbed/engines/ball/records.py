"""The records the ball kernel's state travels in: named tuples of arrays, so that every part of
the kernel takes a few of them instead of dozens of positional arrays.

The engine (engine.py) owns the first six and hands them to step.advance; the kernel makes the
last three itself, for the length of one call. Shapes: N discs, W walls, K rollers, B = W + K
bodies, P pairs in the Verlet list, M the law's parameter columns (ContactLaw.columns).
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

# what a disc-disc pair gave (PairWork.out's columns): the total force (ex, ey) and the springs'
# force (sx, sy) on its first disc, the total and the spring's shear force, the slip loss and
# the overlap ratio
P_EX, P_EY, P_SX, P_SY, P_FST, P_FS, P_SLIP, P_RATIO = range(8)
PAIR_OUT = 8
# and with rolling resistance (rolling.py) the rolling torque on its first disc and its loss
P_RM, P_RLOSS = 8, 9
PAIR_OUT_ROLLING = 10
# its dashpots and normal (PairWork.dash's columns), what the implicit dashpots' sweeps read
D_CN, D_CS, D_NX, D_NY = range(4)


class Settings(NamedTuple):
    """What a call holds fixed: the step h, global damping alpha (1/time), the velocity cap
    (0: none), gravity, the overlap ratio that stops a run, the Verlet skin, whether discs
    spin, whether the dashpots are implicit, the implicit dashpots' Jacobi sweeps, local
    damping's coefficient (0: none; motion.local_damping), and the rolling resistance's model
    (rolling.NONE, EPSD2, CDT) with the column of the parameter tables that holds the
    rolling friction."""

    h: float
    alpha: float
    vcap: float
    gx: float
    gy: float
    overlap_limit: float
    skin: float
    rotation: bool
    implicit: bool
    sweeps: int
    local: float
    rolling: int
    roll_col: int


class Discs(NamedTuple):
    """x, v (N, 2); w, r, mass, inertia, inv_m = 1 / mass (N,); params (N, M) the law's."""

    x: np.ndarray
    v: np.ndarray
    w: np.ndarray
    r: np.ndarray
    mass: np.ndarray
    inertia: np.ndarray
    inv_m: np.ndarray
    params: np.ndarray


class Walls(NamedTuple):
    """point, vel (W, 2); angle, length, spin (W,); unit (W, 2) the kernel's scratch for each
    wall's direction in a step; params (W, M). A platen (mode 1, model.Platen): its mass, the
    spring and dashpot of its load cell, and its driver's point and velocity (W, 2)."""

    point: np.ndarray
    angle: np.ndarray
    length: np.ndarray
    vel: np.ndarray
    spin: np.ndarray
    unit: np.ndarray
    params: np.ndarray
    mode: np.ndarray
    mass: np.ndarray
    spring: np.ndarray
    damp: np.ndarray
    drive: np.ndarray
    drive_vel: np.ndarray


class Rollers(NamedTuple):
    """state (K, roller_kernel.SIZE), out (K, roller_kernel.OUT), params (K, M)."""

    state: np.ndarray
    out: np.ndarray
    params: np.ndarray


class Springs(NamedTuple):
    """The contacts' history: the Verlet list (pi, pj) (P,) sorted by i N + j with its springs
    pfs, pfn (P,) and rolling torques pmr (P,), and the disc-body springs bfs, bfn and
    rolling torques bmr (N, B), walls then rollers."""

    pi: np.ndarray
    pj: np.ndarray
    pfs: np.ndarray
    pfn: np.ndarray
    bfs: np.ndarray
    bfn: np.ndarray
    pmr: np.ndarray
    bmr: np.ndarray


class Report(NamedTuple):
    """What a call reports: the positions and wall angles the stored forces were computed at
    (N, 2), (W, 2), (W,); the bed's force on each wall in the last step (W, 2); the energy
    budget's sums (7,) and each wall's work (W,); diag (7,) (step.py)."""

    x_force: np.ndarray
    wp_force: np.ndarray
    wang_force: np.ndarray
    wall_force: np.ndarray
    energy: np.ndarray
    wall_work: np.ndarray
    diag: np.ndarray


class PairWork(NamedTuple):
    """Per pair, what its contact gave in the step: touching (1) or not; out (P or 0,
    PAIR_OUT) a row a pair for the threaded kernel's per-disc sums (the forces on its first
    disc, the slip loss and the overlap ratio: one cache line, which the sums read in the
    order of each disc's pairs, not the list's; the one-thread kernel adds them to its discs
    as it goes, and has none; PAIR_OUT_ROLLING columns with rolling resistance); dash (P or
    0, 4) its dashpots and normal, for the implicit dashpots' sweeps; u (P or 0, 4) the
    threaded sweeps' corrections; cellc (P or 0, 5) its parts of the periodic cell's sums
    (threaded); and where each disc's pairs are (pair_list.pair_index; threaded)."""

    touch: np.ndarray
    out: np.ndarray
    dash: np.ndarray
    u: np.ndarray
    cellc: np.ndarray
    jstart: np.ndarray
    jlist: np.ndarray
    istart: np.ndarray


# a disc's sums over its contacts (DiscWork.force's columns): the force and moment on it, and
# their springs' part (for the energy budget); one row a disc, so that adding a contact to a
# disc touches one cache line
F_X, F_Y, F_M, S_X, S_Y, S_M = range(6)


class DiscWork(NamedTuple):
    """Per disc: the force and moment and their springs' part (N, 6: F_X .. S_M), local
    damping's force and moment in them (N or 0, 3), the CDT rolling torques' moment in them
    (N or 0: a torque that is no spring's, whose work the budget counts as lost), the
    implicit dashpots' matrix, its inverse, the sweeps' correction and dq (and dq0), the new
    velocity and spin, the budget's shares, the squared move since the list was built, and
    where the discs were then (the caller's xref)."""

    force: np.ndarray
    local: np.ndarray
    roll: np.ndarray
    adp: np.ndarray
    pinv: np.ndarray
    corr: np.ndarray
    dq: np.ndarray
    dq0: np.ndarray
    vnew: np.ndarray
    terms: np.ndarray
    far2: np.ndarray
    xref: np.ndarray


class BodyWork(NamedTuple):
    """Per disc and body (walls then rollers): the contact's state (0 apart, 1 touching, 2 the
    disc behind a wall: an escape), what it gave (step.OUT_* columns), and the second buffer
    of the springs and rolling torques (a step reads one and writes the other); per disc
    whether it touches any body, and the list of those that do; the touching contacts in order
    (i B + k, body by body, disc by disc); per body the bed's force (walls (W, 2), rollers
    (K, 3) with the moment)."""

    state: np.ndarray
    out: np.ndarray
    near: np.ndarray
    order: np.ndarray
    hits: np.ndarray
    bfs: np.ndarray
    bfn: np.ndarray
    bmr: np.ndarray
    wf: np.ndarray
    rf: np.ndarray
