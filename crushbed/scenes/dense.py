"""Dense beds of any size: discs packed to a packing fraction without wall travel (issue 13).

`place_discs` (BALL's AUTO) stops near 0.54 of the box for the standard sizes, and jamming a bed
by moving a wall costs ~18,000 cycles for the standard bed and proportionally more for a taller
one. `pack_discs` puts exactly the requested discs into a region at the packing fraction that
region implies, up to the size distribution's random close packing (for the standard sizes
about 0.83 from 1,000 discs, 0.80 for the 100 of the standard bed), in a few hundred to a few
thousand cheap iterations whatever the number of discs (docs/dense-beds.md).

How (the jamming protocol of O'Hern et al. 2003, minimised with FIRE, Bitzek et al. 2006):
1. The discs, at their final radii, get uniform random centres in the region (seeded), so they
   overlap heavily.
2. The overlaps are relaxed by minimising the frictionless harmonic energy
   E = sum over overlapping pairs and walls of d^2 / 2 (d the overlap) with FIRE, a damped
   dynamics that stops the motion when it runs against the forces and speeds up along them;
   no disc moves more than 0.2 of the smallest radius in one iteration. Neighbours come from a
   Verlet list (a cell grid, a skin of one smallest radius, rebuilt when a disc has moved half
   the skin, the discs re-sorted by cell at each rebuild so that neighbours are near in
   memory), compiled with numba, serial: the same seed gives the same bed.
3. The radii are padded by 2 tol while relaxing, and below the jamming fraction the energy's
   minimum is zero: the iteration stops as soon as no padded disc overlaps another by more
   than tol of the smaller radius, or a wall by tol of its own. The real discs then overlap
   nothing: they end at rest, unloaded, within about 4 tol of a radius of their neighbours.
4. Above the jamming fraction they jam: FIRE ends in a force-balanced packing that still
   overlaps, or creeps towards one without halving its energy in 3,000 iterations. Near the
   limit another random start is tried (3 in all); far above it the fraction is refused, with
   the fraction the discs do reach, found by bisection on the bed (or on a pilot of 2,000 of
   its discs, which also refuses a clearly unreachable fraction of a large bed before the bed
   itself is tried).

Friction plays no part (the minimiser is frictionless); the run's friction applies from its
first cycle, and the first cycles of a wall's travel load the bed.
"""

from __future__ import annotations

import math
import numbers
from dataclasses import dataclass

import numpy as np
from numba import njit

from crushbed.errors import SceneError
from crushbed.scenes.generate import (
    BYTES_PER_DISC,
    HEXAGONAL_PACKING,
    _check_region,
    _check_sizes,
    _memory,
    scaled_sizes,  # the general form of generate.scaled_standard_sizes; in __all__ here too
)

__all__ = ["OVERLAP_TOL", "DensePacking", "dense_region", "pack_box", "pack_discs",
           "scaled_sizes"]

OVERLAP_TOL = 1e-5
"""`pack_discs`'s tol: the overlap its padded discs may keep, as a fraction of the smaller
radius. The real discs overlap nothing; those in contact sit within about 4 tol of a radius
of each other."""

# FIRE's settings (Bitzek et al. 2006), the time in units of sqrt(mass / stiffness) = 1.
_DT0, _DT_MAX = 0.1, 0.5
_N_MIN, _F_INC, _F_DEC, _ALPHA0, _F_ALPHA = 5, 1.1, 0.5, 0.1, 0.99
_PAD = 2.0  # relaxed radii: r (1 + _PAD tol)
_SKIN = 1.0  # Verlet skin, as a fraction of the smallest radius
_MAX_MOVE = 0.2  # the most a disc moves in one iteration, the same
_CHECK = 100  # iterations between two tests for a jammed packing
_BALANCED = 1e-4  # jammed: every net force below this fraction of the mean overlap
_STALL = 30  # ... or the energy not halved over this many tests (creeping, near jamming)
_ATTEMPTS = 3  # random starts tried when the discs jam within _MARGIN of the fraction
_MARGIN = 0.01
_PILOT = 2000  # discs in the pilot packing that refuses clearly unreachable fractions


@njit(cache=True)
def _cell_order(x, r, x0, x1, y0, y1, cell):
    """The discs sorted by the cell (`cell` wide at least) of a grid over the region: the order,
    the grid's shape and each cell's first position in that order."""
    n = len(r)
    ncx = max(1, int((x1 - x0) / cell))
    ncy = max(1, int((y1 - y0) / cell))
    cw = (x1 - x0) / ncx
    ch = (y1 - y0) / ncy
    cid = np.empty(n, np.int64)
    start = np.zeros(ncx * ncy + 1, np.int64)
    for i in range(n):
        cx = min(max(int((x[i, 0] - x0) / cw), 0), ncx - 1)
        cy = min(max(int((x[i, 1] - y0) / ch), 0), ncy - 1)
        # snake through the columns: consecutive cells are neighbours
        c = cx * ncy + (cy if cx % 2 == 0 else ncy - 1 - cy)
        cid[i] = c
        start[c + 1] += 1
    for c in range(ncx * ncy):
        start[c + 1] += start[c]
    fill = start[:-1].copy()
    order = np.empty(n, np.int64)
    for i in range(n):
        order[fill[cid[i]]] = i
        fill[cid[i]] += 1
    return order, ncx, ncy, start


@njit(cache=True)
def _pairs(x, r, reach, ncx, ncy, start):
    """Verlet list of the discs (sorted by cell: cell c holds positions start[c] to
    start[c + 1] - 1) whose gap is below `reach`: pairs (pi[k], pj[k]), found over each cell
    and the four neighbours ahead of it (each pair of cells once)."""
    cap = 4 * len(r) + 16
    pi = np.empty(cap, np.int32)
    pj = np.empty(cap, np.int32)
    m = 0
    for cx in range(ncx):
        for cy in range(ncy):
            c = cx * ncy + (cy if cx % 2 == 0 else ncy - 1 - cy)
            for k in range(5):  # the cell itself, then (0, 1), (1, -1), (1, 0), (1, 1)
                ax = cx if k < 2 else cx + 1
                ay = cy + (0 if k == 0 else (1 if k == 1 else k - 3))
                if ax >= ncx or ay < 0 or ay >= ncy:
                    continue
                e = ax * ncy + (ay if ax % 2 == 0 else ncy - 1 - ay)
                for i in range(start[c], start[c + 1]):
                    xi = x[i, 0]
                    yi = x[i, 1]
                    ri = r[i] + reach
                    for j in range(i + 1 if k == 0 else start[e], start[e + 1]):
                        dx = x[j, 0] - xi
                        dy = x[j, 1] - yi
                        lim = ri + r[j]
                        if dx * dx + dy * dy < lim * lim:
                            if m == cap:
                                cap *= 2
                                grown = np.empty(cap, np.int32)
                                grown[:m] = pi[:m]
                                pi = grown
                                grown = np.empty(cap, np.int32)
                                grown[:m] = pj[:m]
                                pj = grown
                            pi[m] = i
                            pj[m] = j
                            m += 1
    return pi[:m], pj[:m]


@njit(cache=True)
def _forces(x, r, x0, x1, y0, y1, pi, pj, f, stats):
    """Harmonic overlap forces (stiffness 1) into f. stats: the largest overlap over the smaller
    radius (pairs) or the disc's radius (walls), the largest wall overlap, the energy, the sum
    of the overlaps and their number (pairs and walls)."""
    n = len(r)
    f[:] = 0.0
    worst = 0.0
    wall = 0.0
    energy = 0.0
    total = 0.0
    count = 0
    for k in range(len(pi)):
        i = pi[k]
        j = pj[k]
        dx = x[j, 0] - x[i, 0]
        dy = x[j, 1] - x[i, 1]
        s = r[i] + r[j]
        d2 = dx * dx + dy * dy
        if d2 >= s * s:
            continue
        dist = math.sqrt(d2)
        d = s - dist
        if dist > 0.0:
            nx = dx / dist
            ny = dy / dist
        else:  # coincident centres: push apart along x
            nx = 1.0
            ny = 0.0
        rel = d / min(r[i], r[j])
        if rel > worst:
            worst = rel
        energy += 0.5 * d * d
        total += d
        count += 1
        f[i, 0] -= d * nx
        f[i, 1] -= d * ny
        f[j, 0] += d * nx
        f[j, 1] += d * ny
    for i in range(n):
        xi = x[i, 0]
        yi = x[i, 1]
        ri = r[i]
        fx = 0.0
        fy = 0.0
        for side in range(4):
            if side == 0:
                d = ri - (xi - x0)
            elif side == 1:
                d = ri - (x1 - xi)
            elif side == 2:
                d = ri - (yi - y0)
            else:
                d = ri - (y1 - yi)
            if d <= 0.0:
                continue
            if d > wall:
                wall = d
            if d / ri > worst:
                worst = d / ri
            energy += 0.5 * d * d
            total += d
            count += 1
            if side == 0:
                fx += d
            elif side == 1:
                fx -= d
            elif side == 2:
                fy += d
            else:
                fy -= d
        f[i, 0] += fx
        f[i, 1] += fy
    stats[0] = worst
    stats[1] = wall
    stats[2] = energy
    stats[3] = total
    stats[4] = count


@njit(cache=True)
def _relax(x, r, x0, x1, y0, y1, tol, max_iter, skin, max_move):
    """FIRE on the overlap energy from centres x (radii r) in the box [x0, x1] x [y0, y1].

    Returns (status, iterations, ids, x, stats): status 0 converged (no overlap above tol of
    the smaller radius, or of the disc's for a wall), 1 jammed (force-balanced with overlaps,
    or the energy creeping down too slowly), 2 out of iterations; ids[k] is the input index of
    the disc whose centre is x[k]; stats as `_forces`'s, stats[5] the Verlet list's builds."""
    n = len(r)
    ids = np.arange(n)
    v = np.zeros((n, 2))
    f = np.zeros((n, 2))
    stats = np.zeros(6)
    energies = np.zeros(_STALL)  # the energy at the last _STALL tests
    rebuilds = 0
    cell = 2.0 * r.max() + skin
    rebuild = True
    xref = x.copy()
    pi = np.empty(0, np.int32)
    pj = np.empty(0, np.int32)
    dt = _DT0
    alpha = _ALPHA0
    npos = 0
    for it in range(max_iter + 1):
        if rebuild:
            order, ncx, ncy, start = _cell_order(x, r, x0, x1, y0, y1, cell)
            x = x[order]
            v = v[order]
            r = r[order]
            ids = ids[order]
            pi, pj = _pairs(x, r, skin, ncx, ncy, start)
            xref = x.copy()
            rebuild = False
            rebuilds += 1
        _forces(x, r, x0, x1, y0, y1, pi, pj, f, stats)
        stats[5] = rebuilds
        if stats[0] <= tol:
            return 0, it, ids, x, stats
        if it == max_iter:
            break
        if it % _CHECK == 0 and stats[4] > 0:
            fmax = 0.0
            for i in range(n):
                fmax = max(fmax, f[i, 0] * f[i, 0] + f[i, 1] * f[i, 1])
            if math.sqrt(fmax) < _BALANCED * stats[3] / stats[4]:
                return 1, it, ids, x, stats
            test = it // _CHECK
            if test >= _STALL and stats[2] > 0.5 * energies[test % _STALL]:
                return 1, it, ids, x, stats
            energies[test % _STALL] = stats[2]
        power = 0.0
        for i in range(n):
            power += f[i, 0] * v[i, 0] + f[i, 1] * v[i, 1]
        if power > 0.0:
            npos += 1
            if npos > _N_MIN:
                dt = min(dt * _F_INC, _DT_MAX)
                alpha *= _F_ALPHA
        else:  # moving uphill: step back half a step and stop
            npos = 0
            dt = max(dt * _F_DEC, 0.02 * _DT0)
            alpha = _ALPHA0
            for i in range(n):
                x[i, 0] -= 0.5 * dt * v[i, 0]
                x[i, 1] -= 0.5 * dt * v[i, 1]
                v[i, 0] = 0.0
                v[i, 1] = 0.0
        vv = 0.0
        ff = 0.0
        for i in range(n):
            v[i, 0] += dt * f[i, 0]
            v[i, 1] += dt * f[i, 1]
            vv += v[i, 0] * v[i, 0] + v[i, 1] * v[i, 1]
            ff += f[i, 0] * f[i, 0] + f[i, 1] * f[i, 1]
        mix = alpha * math.sqrt(vv / ff) if power > 0.0 and ff > 0.0 else 0.0
        keep = 1.0 - alpha if mix > 0.0 else 1.0
        moved = 0.0
        for i in range(n):
            v[i, 0] = keep * v[i, 0] + mix * f[i, 0]
            v[i, 1] = keep * v[i, 1] + mix * f[i, 1]
            sx = dt * v[i, 0]
            sy = dt * v[i, 1]
            step = sx * sx + sy * sy
            if step > max_move * max_move:  # no disc moves more than max_move at once
                scale = max_move / math.sqrt(step)
                sx *= scale
                sy *= scale
            x[i, 0] += sx
            x[i, 1] += sy
            dx = x[i, 0] - xref[i, 0]
            dy = x[i, 1] - xref[i, 1]
            moved = max(moved, dx * dx + dy * dy)
        rebuild = 2.0 * math.sqrt(moved) > skin
    return 2, max_iter, ids, x, stats


@dataclass(frozen=True)
class DensePacking:
    """What `pack_discs` made.

    Attributes:
        x: centres, shape (N, 2); r: radii, shape (N,), largest first (as `place_discs`).
        region: (x_min, x_max, y_min, y_max) the discs lie wholly inside.
        fraction: the discs' area over the region's.
        max_overlap: the largest overlap of two discs (over the smaller radius) or of a disc
            and the region's sides (over its radius), measured on the result: 0, as the discs
            were relaxed with radii padded by 2 tol.
        iterations: FIRE iterations used (by the last random start).
        attempts: random starts tried (more than one when a start jammed near the fraction).
    """

    x: np.ndarray
    r: np.ndarray
    region: tuple[float, float, float, float]
    fraction: float
    max_overlap: float
    iterations: int
    attempts: int


def _radii(sizes: list[tuple[float, int]]) -> np.ndarray:
    order = sorted(range(len(sizes)), key=lambda k: -sizes[k][0])
    return np.concatenate([np.full(sizes[k][1], sizes[k][0]) for k in order])


def _area(sizes: list[tuple[float, int]]) -> float:
    return sum(math.pi * radius * radius * count for radius, count in sizes)


def dense_region(sizes, fraction: float, x0: float, x1: float,
                 y0: float) -> tuple[float, float, float, float]:
    """The region [x0, x1] x [y0, y1] in which the discs of `sizes` cover `fraction` of the
    area: a box of the given width and floor whose top comes down to where a wall would stop
    to compress them to that fraction.

    Raises:
        SceneError: a fraction outside (0, 1), a width narrower than the largest disc, or a
            height below the largest disc's diameter (too few discs to fill the width).
    """
    sizes = _check_sizes(sizes)
    _check_fraction(fraction)
    if not all(isinstance(v, numbers.Real) and math.isfinite(v) for v in (x0, x1, y0)):
        raise SceneError(f"the box's x0, x1, y0 must be finite numbers, got {x0!r}, {x1!r}, "
                         f"{y0!r}")
    width = float(x1 - x0)
    big = 2.0 * max(radius for radius, _ in sizes)
    if width < big:
        raise SceneError(f"the box is {width:g} wide, narrower than the largest disc "
                         f"(diameter {big:g})")
    height = _area(sizes) / (fraction * width)
    if height < big:
        n = sum(c for _, c in sizes)
        raise SceneError(
            f"at a packing fraction of {fraction:g} the discs would stand only {height:.4g} "
            f"high, less than the largest disc's diameter {big:g}: the box ({width:.4g} wide) "
            f"is too wide for {n} disc{'s' if n > 1 else ''}; use more discs or a narrower "
            "box")
    return float(x0), float(x1), float(y0), float(y0 + height)


def _check_fraction(fraction) -> float:
    if not (isinstance(fraction, numbers.Real) and not isinstance(fraction, bool)
            and math.isfinite(fraction)):
        raise SceneError(f"the packing fraction must be a finite number, got {fraction!r}")
    if not 0.0 < fraction < 1.0:
        raise SceneError(f"the packing fraction must be in (0, 1) (the discs' area over the "
                         f"box's), got {fraction:g}")
    return float(fraction)


def _run(radii, region, seed, attempt, tol, max_iterations):
    """One random start, relaxed: (status, iterations, centres, stats) as `_relax`'s, stats
    those of the padded radii."""
    x0, x1, y0, y1 = region
    rng = np.random.default_rng(seed if attempt == 0 else [seed, attempt])
    lo = np.array([x0, y0]) + radii[:, None]
    span = np.array([x1 - x0, y1 - y0]) - 2.0 * radii[:, None]
    start = lo + rng.random((len(radii), 2)) * span
    # relaxed with radii padded by 2 tol, until those overlap by at most tol: the real discs
    # then keep a gap to each other and to the walls
    padded = radii * (1.0 + _PAD * tol)
    status, iterations, ids, x, stats = _relax(
        start, padded, x0, x1, y0, y1, tol, max_iterations, _SKIN * float(radii.min()),
        _MAX_MOVE * float(radii.min()))
    centres = np.empty_like(x)
    centres[ids] = x
    return status, iterations, centres, stats


def _overlap(x, r, region) -> tuple[float, float]:
    """The largest overlap of two discs over the smaller radius, and the largest reach of a
    disc into the region's sides (0: none)."""
    x0, x1, y0, y1 = region
    order, ncx, ncy, start = _cell_order(x, r, x0, x1, y0, y1, 2.0 * float(r.max()))
    xs, rs = x[order], r[order]
    pi, pj = _pairs(xs, rs, 0.0, ncx, ncy, start)
    stats = np.zeros(6)
    _forces(xs, rs, x0, x1, y0, y1, pi, pj, np.zeros_like(xs), stats)
    return float(stats[0]), float(stats[1])


def pack_discs(sizes, region, seed: int, *, tol: float = OVERLAP_TOL,
               max_iterations: int = 10000) -> DensePacking:
    """Pack exactly the discs of `sizes` into `region` at random, without overlap beyond `tol`.

    The packing fraction is the discs' area over the region's; anything below the size
    distribution's random close packing is reached (for the standard sizes: 0.82 from 1,000
    discs, 0.78 for the 100 of the standard bed, whose walls hold a larger share of them). Use
    `dense_region` for the region of a fraction.

    Args:
        sizes: (radius, count) pairs.
        region: (x_min, x_max, y_min, y_max), the box the discs lie wholly inside (they touch
            its sides: it is the walls' box, not AUTO's inset region).
        seed: seed of the random start; the same seed gives the same bed.
        tol: how tight the packing is: the discs are relaxed with radii padded by 2 tol until
            these overlap by at most tol of the smaller radius, so that the real discs overlap
            nothing and sit within about 4 tol of a radius of the neighbours they touch.
        max_iterations: FIRE iterations of one random start before giving up.

    Raises:
        SceneError: bad sizes, region or settings; a disc larger than the region; a fraction of
            1 or more, or above what the discs reach (they jam first: the message says at
            about which fraction), or one not reached in `max_iterations`.
    """
    sizes = _check_sizes(sizes)
    region = _check_region(region)
    if not (isinstance(seed, numbers.Integral) and not isinstance(seed, bool) and seed >= 0):
        raise SceneError(f"seed must be a non-negative integer, got {seed!r}")
    if not (isinstance(tol, numbers.Real) and 1e-9 <= tol <= 0.01):
        raise SceneError(f"tol must be a number in [1e-9, 0.01] (a fraction of a radius), "
                         f"got {tol!r}")
    if not (isinstance(max_iterations, numbers.Integral) and max_iterations >= 1):
        raise SceneError(f"max_iterations must be a positive integer, got {max_iterations!r}")
    x0, x1, y0, y1 = region
    width, height = x1 - x0, y1 - y0
    big = max(radius for radius, _ in sizes)
    if 2 * big > width or 2 * big > height:
        raise SceneError(f"a disc of radius {big:g} (diameter {2 * big:g}) does not fit in the "
                         f"region {width:g} x {height:g}")
    n = sum(count for _, count in sizes)
    fraction = _area(sizes) / (width * height)
    if fraction >= 1.0:
        raise SceneError(f"the {n} discs cover {fraction:.3g} times the region's area "
                         f"{width * height:.4g}: no packing holds them")
    if len(sizes) == 1 and fraction > HEXAGONAL_PACKING:
        raise SceneError(f"equal discs cannot cover {fraction:.4g} of a region: their densest "
                         f"packing (hexagonal) covers {HEXAGONAL_PACKING:.4f}")
    if n * BYTES_PER_DISC > _memory():
        raise SceneError(f"{n:g} discs need about {n * BYTES_PER_DISC / 2**30:.3g} GiB, more "
                         f"than this machine's {_memory() / 2**30:.3g} GiB of memory")
    radii = _radii(sizes)
    # a bed of many discs is first packed as a pilot of _PILOT of them, in a box of the same
    # shape at the same fraction: the bed is tried only if the pilot packs (a larger bed jams
    # a little higher, fewer of its discs being at the walls), so that a fraction they do not
    # reach is refused in seconds rather than after minutes of iterations
    few = radii if n <= 2 * _PILOT else _radii(scaled_sizes(sizes, _PILOT))
    if n > 2 * _PILOT:
        side = math.sqrt(math.pi * np.sum(few**2) / (fraction * width * height))
        pilot = (x0, x0 + width * side, y0, y0 + height * side)
        status, attempt, *_ = _starts(few, pilot, fraction, seed, tol, max_iterations)
        if status != 0:
            how = _how(status, attempt, max_iterations)
            raise _refusal(n, fraction, few, width / height, seed, tol,
                           f"a pilot of {len(few)} of them: {how}")
    status, attempt, iterations, x, _ = _starts(radii, region, fraction, seed, tol,
                                                max_iterations)
    if status != 0:
        raise _refusal(n, fraction, few, width / height, seed, tol,
                       _how(status, attempt, max_iterations))
    pair, wall = _overlap(x, radii, region)
    order = spatial_order(x, 2.0 * big)
    return DensePacking(x[order], radii[order], region, fraction, max(pair, wall),
                        int(iterations), attempt + 1)


def pack_box(sizes, fraction: float, x0: float, x1: float, y0: float, seed: int, *,
             discs: int | None = None) -> DensePacking:
    """The discs of `sizes` packed to `fraction` in a box of floor y0 and sides x0, x1, its
    top lowered to where they cover that fraction (`dense_region`): what `crushbed bed --dense`
    and `SceneBuilder.dense` make. The packing's region is the box to run it in.

    discs: N discs in the proportions of `sizes` instead (`scaled_sizes`), the box widened with
        the square root of their area over that of `sizes` (a box 30x larger for 30x the
        discs, as the scaled beds of the benchmarks).
    """
    if discs is not None:
        scaled = scaled_sizes(sizes, discs)
        ratio = sum(r * r * c for r, c in scaled) / sum(r * r * c for r, c in sizes)
        sizes, x1 = scaled, x0 + (x1 - x0) * math.sqrt(ratio)
    return pack_discs(sizes, dense_region(sizes, fraction, x0, x1, y0), seed)


def spatial_order(x: np.ndarray, row: float) -> np.ndarray:
    """The order of the discs at centres `x` that keeps neighbours near each other in memory:
    rows `row` high from the bottom, each row by x, the rows alternately left to right and
    right to left (a snake). A kernel that reads both discs of each contact then reads memory
    it has just read; in random order, from about 30,000 discs on, it waits on memory
    instead (the ball kernel: 1.7x faster at 30,000 discs, 2-3x at 300,000 to 1,000,000,
    benchmarks/bench_threads.py, docs/scaling.md)."""
    x = np.asarray(x, dtype=float)
    if len(x) == 0:
        return np.zeros(0, np.int64)
    rows = np.floor((x[:, 1] - x[:, 1].min()) / row).astype(np.int64)
    along = np.where(rows % 2 == 0, x[:, 0], -x[:, 0])
    return np.lexsort((along, rows))


def _starts(radii, region, fraction, seed, tol, max_iterations):
    """Random starts until one packs (_ATTEMPTS at most; one when the first jams far above
    `fraction`): (status, attempt, iterations, centres, stats) of the last."""
    for attempt in range(_ATTEMPTS):
        status, iterations, x, stats = _run(radii, region, seed, attempt, tol, max_iterations)
        if status == 0:
            break
        if status == 1 and _jammed_fraction(fraction, stats, radii) < fraction - _MARGIN:
            break  # far above where they jam: another start will not do
    return status, attempt, iterations, x, stats


def _how(status: int, attempt: int, max_iterations: int) -> str:
    """How the random starts of `_starts` failed, in words."""
    how = f"{attempt + 1} random starts" if attempt else "a random start"
    if status == 2:
        return f"{how} did not converge in {max_iterations} iterations"
    return f"{how} jammed"


def _jammed_fraction(fraction: float, stats: np.ndarray, radii: np.ndarray) -> float:
    """About where a jammed packing at `fraction` would just touch: each overlap taken off two
    radii of the mean size (an overestimate the further above jamming it is)."""
    mean = stats[3] / max(stats[4], 1.0)
    return fraction * (1.0 - mean / (2.0 * float(radii.mean()))) ** 2


def _reachable(radii: np.ndarray, aspect: float, seed: int, tol: float,
               upper: float) -> float | None:
    """The highest fraction below `upper`, to 0.0025, that `radii` pack to from one random
    start in a box of width / height `aspect` (None: not even 0.3)."""
    area = math.pi * float(np.sum(radii**2))

    def packs(f: float) -> bool:
        height = math.sqrt(area / (f * aspect))
        if 2.0 * float(radii.max()) > min(height, aspect * height):
            return False
        return _run(radii, (0.0, aspect * height, 0.0, height), seed, 0, tol, 5000)[0] == 0

    bad, f = upper, upper - 0.01
    while f > 0.3 and not packs(f):
        bad, f = f, f - 0.01
    if f <= 0.3:
        return None
    for _ in range(2):
        mid = 0.5 * (f + bad)
        f, bad = (mid, bad) if packs(mid) else (f, mid)
    return f


def _refusal(n: int, fraction: float, few: np.ndarray, aspect: float, seed: int, tol: float,
             how: str) -> SceneError:
    """The error for a fraction the discs do not reach, with the one they do (tried on `few`,
    the bed or its pilot)."""
    what = f"cannot pack {n} discs to {fraction:.4g} of the region"
    if how:
        what += f" ({how})"
    reach = _reachable(few, aspect, seed, tol, fraction)
    if reach is None:
        return SceneError(f"{what}: they jam first")
    tried = (f"tried with {len(few)} of them; the {n} reach a little more" if len(few) < n
             else "")
    return SceneError(
        f"{what}: they jam first; these sizes pack to about {reach:.3f} of a box of this shape "
        f"(their random close packing{', ' + tried if tried else ''}); ask for less")
