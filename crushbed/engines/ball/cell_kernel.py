"""The periodic cell in the ball kernel (thesis Ch. 7, Fig. 7.1; docs/periodic.md).

"Load is applied to the bed by shrinking the primary cell and appropriately scaling down the
positions of discs." The cell is the rectangle [x0, x0 + Lx) x [y0, y0 + Ly), periodic in x, y
or both. A disc's stored velocity is its velocity relative to the cell's mean field
u(x) = E (x - c) (E = diag(exx, eyy), the cell's strain rate, c its centre, which stays put),
so that the bed's mean motion is the cell's: each step the discs move by their own velocity,
then every position is scaled about c with the cell, as periodic-cell DEM codes do. A contact
between discs i and j is seen through the nearest image of j (the cell is at least twice the
largest diameter wide, so there is only one), and its relative velocity includes the mean
field's difference between the two centres, E d, d the branch vector from i to j.

`cell` is one float64 array, laid out by the indices below, that the engine hands the kernel:
the geometry and strain rate in, the stress and the cell's work out (and its geometry, as the
step moves it). Everything here takes and returns scalars or whole arrays the caller owns.

numba's cache of the kernels is kept in a folder named by every kernel file's contents
(crushbed.cache), so an edit here compiles the kernels anew: nothing to touch or clear.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from crushbed.engines.ball import jit, pair_list

# The layout of the `cell` array.
PX, PY = 0, 1  # periodic in x, in y (1.0 or 0.0)
X0, Y0, LX, LY = 2, 3, 4, 5  # the primary cell's lower-left corner and its sides
EXX, EYY = 6, 7  # the strain rate of each side, d(ln L)/dt (negative: shrinking)
SERVO, TARGET, GAIN, RATE_MAX = 8, 9, 10, 11  # a servo on exx holding sxx at TARGET (SERVO 1)
SXX, SYY, SXY = 12, 13, 14  # the cell's stress at the last step, compressive positive
WORK = 15  # the work the cell's strain has done on the contact springs, summed
LXREF, LYREF = 16, 17  # the sides at the last neighbour-list build
LMIN = 18  # the smallest side allowed: twice the largest diameter (out: a stop below it)
STIFF_X = 19  # the contacts' stiffness against a strain in x, sum k_n n_x^2 d_x^2 / A
# the strain rates of the step before: the cell's work on a spring is taken at the mean of the
# rates before and after the spring's force (v(n-1/2) and v(n+1/2)), as central differences
# take a disc's work, so that it telescopes to the springs' energy as theirs does
EXX_BEFORE, EYY_BEFORE = 20, 21
SIZE = 22


def empty() -> np.ndarray:
    """The `cell` of a scene without a periodic cell: nothing periodic, nothing strained."""
    return np.zeros(SIZE)


@jit.helper
def image(d, length, on):
    """The nearest image of a separation d along a periodic side of `length` (`on` false: d).
    Two centres in the primary cell are less than a side apart, so one shift at most does
    (cheaper than a floor); a separation farther off (a list's stale reference) gets the
    floor."""
    if not on:
        return d
    half = 0.5 * length
    if d > half:
        d -= length
        if d > half:
            return d - length * math.floor(d / length + 0.5)
    elif d < -half:
        d += length
        if d < -half:
            return d - length * math.floor(d / length + 0.5)
    return d


@jit.helper
def _strained(cell, axis, h):
    """-> (factor, centre, length, start) of one side over a step of its strain rate."""
    f = 1.0 + cell[EXX + axis] * h
    centre = cell[X0 + axis] + 0.5 * cell[LX + axis]
    strained = cell[EXX + axis] != 0.0
    length = cell[LX + axis] * f if strained else cell[LX + axis]
    start = centre - 0.5 * length if strained else cell[X0 + axis]
    return f, centre, length, start


@jit.part
def strain_and_wrap(x, cell, h):
    """Scale the cell's sides and every position about the cell's centre by one step of the
    strain rate, then bring each position back into the primary cell along its periodic
    sides (one pass over the discs)."""
    sides = (_strained(cell, 0, h), _strained(cell, 1, h))
    for i in range(x.shape[0]):
        for axis in range(2):
            f, centre, length, start = sides[axis]
            v = x[i, axis]
            if cell[EXX + axis] != 0.0:
                v = centre + (v - centre) * f
            if cell[PX + axis] != 0.0:
                s = v - start
                if s < 0.0 or s >= length:
                    v = start + s - length * math.floor(s / length)
            x[i, axis] = v
    for axis in range(2):
        cell[LX + axis] = sides[axis][2]
        cell[X0 + axis] = sides[axis][3]


@jit.part
def list_is_stale(x, xref, cell, reach, skin):
    """Whether the Verlet list of the last build may miss a pair now: a disc has moved more
    than half the skin from where the cell's strain alone would have carried it, counting the
    strain's own change of the separations within reach (2 r_max + skin)."""
    cxc = cell[X0] + 0.5 * cell[LX]
    cyc = cell[Y0] + 0.5 * cell[LY]
    fx = cell[LX] / cell[LXREF]
    fy = cell[LY] / cell[LYREF]
    far = 0.0
    for i in range(x.shape[0]):
        dx = image(x[i, 0] - (cxc + (xref[i, 0] - cxc) * fx), cell[LX], cell[PX] != 0.0)
        dy = image(x[i, 1] - (cyc + (xref[i, 1] - cyc) * fy), cell[LY], cell[PY] != 0.0)
        if not (math.isfinite(dx) and math.isfinite(dy)):
            return True  # no list yet (the engine marks xref infinite)
        far = max(far, dx * dx + dy * dy)
    strained = max(abs(cell[LX] / cell[LXREF] - 1.0), abs(cell[LY] / cell[LYREF] - 1.0))
    return math.sqrt(far) + reach * strained > 0.5 * skin


@njit(cache=True)
def build_pairs_cell(x, r, skin, cell, old_i, old_j, old_fs, old_n):
    """kernel.build_pairs in the periodic cell: every pair whose nearest images are closer than
    r_i + r_j + skin, from a grid of the primary cell that wraps along its periodic sides (each
    pair once, i < j), sorted by i * N + j, the shear history of surviving pairs carried over
    (pair_list, shared with kernel.build_pairs)."""
    n = x.shape[0]
    rmax = 0.0
    for i in range(n):
        rmax = max(rmax, r[i])
    size = 2.0 * rmax + skin
    per = (cell[PX] != 0.0, cell[PY] != 0.0)
    lo = np.empty(2)
    span = np.empty(2)
    for axis in range(2):
        if per[axis]:
            lo[axis] = cell[X0 + axis]
            span[axis] = cell[LX + axis]
        else:  # a walled side: the discs' own extent
            lo[axis] = x[0, axis]
            hi = x[0, axis]
            for i in range(n):
                lo[axis] = min(lo[axis], x[i, axis])
                hi = max(hi, x[i, axis])
            span[axis] = hi - lo[axis] + 1e-9 * size
    ncx = max(1, int(span[0] / size))
    ncy = max(1, int(span[1] / size))
    cx = np.empty(n, np.int64)
    cy = np.empty(n, np.int64)
    cid = np.empty(n, np.int64)
    for i in range(n):
        cx[i] = min(max(int((x[i, 0] - lo[0]) / span[0] * ncx), 0), ncx - 1)
        cy[i] = min(max(int((x[i, 1] - lo[1]) / span[1] * ncy), 0), ncy - 1)
        cid[i] = cx[i] * ncy + cy[i]
    order, start = pair_list.by_cell(cid, ncx * ncy)
    cap = 8 * n + 16
    pi = np.empty(cap, np.int64)
    pj = np.empty(cap, np.int64)
    m = 0
    # the neighbour cells of a cell along each side: all of them when there are fewer than 3
    # (else a wrapped neighbour would be visited twice), else the 3 around it
    nbx = np.empty(3, np.int64)
    nby = np.empty(3, np.int64)
    for i in range(n):
        kx = _neighbours(cx[i], ncx, per[0], nbx)
        ky = _neighbours(cy[i], ncy, per[1], nby)
        for a in range(kx):
            for b in range(ky):
                c = nbx[a] * ncy + nby[b]
                for q in range(start[c], start[c + 1]):
                    j = order[q]
                    if j <= i:
                        continue
                    dx = image(x[j, 0] - x[i, 0], cell[LX], per[0])
                    dy = image(x[j, 1] - x[i, 1], cell[LY], per[1])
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
def _neighbours(c, nc, periodic, out):
    """The cells next to cell c (itself included) along a side of nc cells, into `out`; their
    number."""
    if periodic and nc < 3:
        for k in range(nc):
            out[k] = k
        return nc
    k = 0
    for dc in range(-1, 2):
        cc = c + dc
        if periodic:
            cc %= nc
        elif cc < 0 or cc >= nc:
            continue
        out[k] = cc
        k += 1
    return k


@jit.part
def servo_rate(cell, h):
    """The strain rate in x that brings the cell's sxx to TARGET in about 1 / GAIN steps: the
    contacts' stiffness against a strain in x, STIFF_X (sum k_n n_x^2 d_x^2 / A), is the
    change of sxx per unit strain (a strain de shortens each contact's overlap by -n_x d_x de),
    so de = GAIN (sxx - target) / STIFF_X; at most RATE_MAX either way (and RATE_MAX inwards
    while nothing touches)."""
    err = cell[SXX] - cell[TARGET]
    cap = cell[RATE_MAX]
    if cell[STIFF_X] > 0.0:
        rate = cell[GAIN] * err / (cell[STIFF_X] * h)
    else:
        rate = -cap if err < 0.0 else cap
    return min(max(rate, -cap), cap)
