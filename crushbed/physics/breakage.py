"""The breakage cluster: a broken disc becomes four discs (thesis Sec. 4.3; Appendix B.4 DELB;
SPEC 7).

A parent of centre c and radius R is replaced by two discs of R/2 and two of R/3. With the
orientation phi, u = (cos phi, sin phi) and p = (-sin phi, cos phi):

    R/2 discs at c +- (R/2) p,        R/3 discs at c +- (2R/3) u.

Every fragment touches the parent's rim from inside (R/2 + R/2 = R, 2R/3 + R/3 = R), the two R/2
discs touch each other at c, and each R/2 disc is exactly tangent to each R/3 disc (centre
distance sqrt((R/2)^2 + (2R/3)^2) = 5R/6 = R/2 + R/3), so the cluster starts without overlap.
The four hold 2/4 + 2/9 = 13/18 of the parent's area; the other 5/18 stands for fines that leave
the scene (thesis 4.3).

Layouts (`Breakage.orientation`):
- "code": DELB as listed, R/2 discs above and below (c +- (0, R/2)), R/3 discs left and right
  (c +- (2R/3, 0)): phi = 0.
- "text": Fig. 4.4, R/2 discs left and right (the two halves of an alumina sphere split between
  the loaded poles), R/3 discs top and bottom (the V-shaped zones under a vertical load): phi = 90.
- "principal": phi = the direction of the disc's most compressive principal stress, so the R/3
  V-zone discs sit at the loaded poles whatever the load's direction (text = vertical load).
"""

from __future__ import annotations

import numpy as np

from crushbed.model import ORIENTATIONS
from crushbed.physics.stress import cos_sin_deg
from crushbed.physics.walls import behind_segment, segment_offsets

FRAGMENT_AREA_FRACTION = 13.0 / 18.0
#: The share of a parent's area the cluster leaves to fines (thesis 4.3: "the 28 %").
FINES_AREA_FRACTION = 5.0 / 18.0


def cluster(
    x: np.ndarray, r: np.ndarray, angle_deg: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Fragment centres and radii of B broken parents (thesis 4.3, DELB).

    Args:
        x: parent centres, shape (B, 2).
        r: parent radii, shape (B,).
        angle_deg: orientation phi of each cluster, degrees, shape (B,).

    Returns:
        centres (B, 4, 2) and radii (B, 4), in the order [R/2 (+p), R/2 (-p), R/3 (+u), R/3 (-u)].
    """
    x = np.asarray(x, dtype=float).reshape(-1, 2)
    r = np.asarray(r, dtype=float).reshape(-1)
    phi = np.broadcast_to(np.asarray(angle_deg, dtype=float), r.shape)
    # Exact trig at multiples of 90 keeps the code layout exactly at (0, +-R/2), (+-2R/3, 0).
    c, s = cos_sin_deg(phi)
    u = np.stack([c, s], axis=1)
    p = np.stack([-s, c], axis=1)
    half = (r / 2.0)[:, None]
    third_off = (2.0 * r / 3.0)[:, None]
    offsets = np.stack([half * p, -half * p, third_off * u, -third_off * u], axis=1)
    centres = x[:, None, :] + offsets
    radii = np.stack([r / 2.0, r / 2.0, r / 3.0, r / 3.0], axis=1)
    return centres, radii


def relax_fragments(
    centres: np.ndarray, radii: np.ndarray, limit: np.ndarray, x: np.ndarray, r: np.ndarray,
    walls: list[tuple[np.ndarray, np.ndarray]], max_iterations: int = 400,
) -> np.ndarray:
    """Move freshly laid fragments out of their neighbours until none is more overlapped than
    its parent was (placement "relaxed"; SPEC 7).

    DELB lays the cluster inside the parent's outline (`cluster`). A neighbour that presses
    into the parent by a good part of the parent's radius then overlaps an R/3 fragment by
    more than the fragment's own radius (measured on the standard scene at friction 1.0: parents
    at 0.43-0.51 of their radius give fragments at 1.15-1.28, and the run stops there as a
    runaway overlap). The springs' energy is not the trouble: the fragments store 40-90 % of
    what the parent's contacts held (benchmarks/breakage_energy.py). So the radii, masses and
    areas stay exactly as DELB makes them, and only the fragments' centres move: gradient
    descent on the overlaps' elastic energy sum d^2 / 2 (one stiffness; the neighbours and
    walls held still), which can only lower the stored energy, stopping as soon as every
    overlap of a fragment is within its cluster's `limit` (overlap / smaller radius).

    Args:
        centres: fragment centres (B, 4, 2), as `cluster` lays them.
        radii: fragment radii (B, 4).
        limit: per cluster, the largest overlap ratio allowed (the parent's own largest).
        x, r: the discs that stay (centres (N, 2), radii (N,)).
        walls: wall segments (p0, p1).
        max_iterations: at most this many descent steps (the best placement found is kept).

    Returns:
        the fragment centres (B, 4, 2).
    """
    c = np.asarray(centres, dtype=float).reshape(-1, 2).copy()
    fr = np.asarray(radii, dtype=float).reshape(-1)
    lim = np.repeat(np.asarray(limit, dtype=float).reshape(-1), radii.shape[1])
    x = np.asarray(x, dtype=float).reshape(-1, 2)
    r = np.asarray(r, dtype=float).reshape(-1)
    nf = len(fr)
    # the discs a cluster's fragments could reach, found cluster by cluster (memory O(N))
    margin = 2.0 * float(r.max(initial=0.0)) + 3.0 * float(fr.max())
    near_any = np.zeros(len(r), bool)
    for k in range(0, nf, radii.shape[1]):
        lo = c[k:k + radii.shape[1]].min(axis=0) - margin
        hi = c[k:k + radii.shape[1]].max(axis=0) + margin
        near_any |= np.all((x >= lo) & (x <= hi), axis=1)
    near = np.flatnonzero(near_any)
    xo, ro = x[near], r[near]
    seg = [(np.asarray(p0, float), np.asarray(p1, float)) for p0, p1 in walls]
    best, best_excess = c.copy(), np.inf
    for _ in range(max_iterations):
        push = np.zeros_like(c)
        count = np.zeros(nf)
        excess = np.zeros(nf)
        # fragments against the discs that stay
        rel = c[:, None, :] - xo[None, :, :]
        dist = np.hypot(rel[..., 0], rel[..., 1])
        d = fr[:, None] + ro[None, :] - dist
        hit = (d > 0) & (dist > 0)
        n = np.where(hit[..., None], rel / np.where(dist > 0, dist, 1.0)[..., None], 0.0)
        push += np.sum(np.where(hit, d, 0.0)[..., None] * n, axis=1)
        count += hit.sum(axis=1)
        excess = np.maximum(excess, np.max(np.where(hit, d / np.minimum(fr[:, None], ro), 0.0),
                                           axis=1, initial=0.0))
        # fragments against each other (both move: half each)
        rel = c[:, None, :] - c[None, :, :]
        dist = np.hypot(rel[..., 0], rel[..., 1])
        d = fr[:, None] + fr[None, :] - dist
        hit = (d > 1e-12 * fr.max()) & (dist > 0)
        n = np.where(hit[..., None], rel / np.where(dist > 0, dist, 1.0)[..., None], 0.0)
        push += np.sum(np.where(hit, 0.5 * d, 0.0)[..., None] * n, axis=1)
        count += hit.sum(axis=1)
        excess = np.maximum(excess, np.max(np.where(hit, d / np.minimum(fr[:, None], fr), 0.0),
                                           axis=1, initial=0.0))
        # fragments against the walls
        for p0, p1 in seg:
            off = segment_offsets(c, p0, p1)
            dist = np.hypot(*off.T)
            # a fragment laid with its centre through the wall (its parent pressed far into
            # it; a soft Hertz contact lets a small disc sink by a third of its radius) is in
            # by its radius plus that distance, and goes back towards the bed
            through = behind_segment(c, p0, p1)
            d = np.where(through, fr + dist, fr - dist)
            off = np.where(through[:, None], -off, off)
            hit = (d > 0) & (dist > 0)
            push[hit] += (d[hit] / dist[hit])[:, None] * off[hit]
            count += hit
            excess = np.maximum(excess, np.where(hit, d / fr, 0.0))
        worst = float(np.max(excess - lim))
        if worst < best_excess:
            best, best_excess = c.copy(), worst
        if worst <= 0.0:
            break
        # a step of half the mean push: converges on a cage of contacts without overshoot
        c += 0.5 * push / np.maximum(count, 1.0)[:, None]
    return best.reshape(centres.shape)


def largest_overlap(x: np.ndarray, r: np.ndarray, of: np.ndarray,
                    walls: list[tuple[np.ndarray, np.ndarray]]) -> np.ndarray:
    """Each disc of `of`'s largest overlap with another disc or a wall, as a fraction of the
    smaller radius (what the engines' runaway-overlap limit measures), shape (len(of),)."""
    x = np.asarray(x, dtype=float).reshape(-1, 2)
    r = np.asarray(r, dtype=float).reshape(-1)
    out = np.zeros(len(of))
    for k, i in enumerate(np.asarray(of, dtype=np.int64)):
        d = r[i] + r - np.hypot(*(x - x[i]).T)
        d[i] = 0.0
        ratio = np.where(d > 0, d / np.minimum(r[i], r), 0.0)
        out[k] = ratio.max(initial=0.0)
        for p0, p1 in walls:
            dist = float(np.hypot(*segment_offsets(x[i], p0, p1)[0]))
            gap = r[i] + dist if behind_segment(x[i], p0, p1)[0] else r[i] - dist
            out[k] = max(out[k], gap / r[i])
    return out


def orientation_angles(mode: str, n: int, angle_major: np.ndarray | None = None) -> np.ndarray:
    """Cluster orientation phi (degrees) for n parents under a layout (thesis 4.3; SPEC 7).

    Args:
        mode: "code" (DELB, phi = 0), "text" (Fig. 4.4, phi = 90) or "principal"
            (phi = angle_major).
        n: number of parents.
        angle_major: direction of each parent's most compressive principal stress, degrees,
            shape (n,) (`LoveWeber.angle_major`); needed for "principal" only.
    """
    if mode not in ORIENTATIONS:
        raise ValueError(f"orientation must be one of {', '.join(ORIENTATIONS)}; got {mode!r}")
    if mode == "code":
        return np.zeros(n)
    if mode == "text":
        return np.full(n, 90.0)
    if angle_major is None:
        raise ValueError("orientation 'principal' needs the parents' angle_major")
    a = np.asarray(angle_major, dtype=float).reshape(-1)
    if len(a) != n:
        raise ValueError(f"angle_major has {len(a)} entries for {n} parents")
    return a.copy()


def fragments_velocity(
    v: np.ndarray, w: np.ndarray, x_parent: np.ndarray, x_frag: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Rigid-body velocities of the fragments (SPEC 7: fragments inherit the parent's motion).

    Each fragment moves with the parent's velocity at its centre, v + w x (x_frag - x_parent),
    w x r = w (-r_y, r_x) in 2-D, and keeps the parent's spin, so breaking neither creates nor
    destroys momentum of the kept mass.

    Args:
        v: parent velocities, shape (B, 2).
        w: parent spins, shape (B,), counter-clockwise positive.
        x_parent: parent centres, shape (B, 2).
        x_frag: fragment centres, shape (B, F, 2) (F = 4 for `cluster`).

    Returns:
        velocities (B, F, 2) and spins (B, F).
    """
    v = np.asarray(v, dtype=float).reshape(-1, 2)
    w = np.asarray(w, dtype=float).reshape(-1)
    rel = np.asarray(x_frag, dtype=float) - np.asarray(x_parent, dtype=float)[:, None, :]
    vel = v[:, None, :] + w[:, None, None] * np.stack([-rel[..., 1], rel[..., 0]], axis=-1)
    spins = np.broadcast_to(w[:, None], rel.shape[:2]).copy()
    return vel, spins


#: At most this many fines a break (k <= 10): a size cut-off far below the bed's discs would
#: make millions; the updater refuses such a scene before the run (sim.updaters.Breakage).
MAX_FINES_PER_BREAK = 1000


def fines_split(r: np.ndarray, min_diameter: float) -> tuple[np.ndarray, np.ndarray]:
    """How many fines a parent of radius R makes, and their radius (breakage.fines =
    "explicit"; thesis 4.3, chapter 7).

    10 k^2 equal discs of radius R/(6k): together 10 k^2 pi R^2 / (36 k^2) = 5/18 pi R^2,
    exactly the area the cluster leaves (FINES_AREA_FRACTION), whatever k. k is the smallest
    whole number that makes a fine's diameter R/(3k) less than `min_diameter`, so a fine is
    below the size cut-off and never breaks (failure: a disc breaks only if 2r >= min_diameter):
    k = 1 (10 fines of R/6) while R < 3 min_diameter, k = 2 (40 of R/12) while R <
    6 min_diameter, and so on. R/6 is the radius of the circle inscribed in each of the
    cluster's four outer gaps (Descartes' theorem on the rim, an R/2 and an R/3 disc:
    curvatures -1, 2, 3 give 6), so k = 1 fines fit those gaps exactly.

    Args:
        r: parent radii, shape (B,).
        min_diameter: the size cut-off, > 0 (breakage.min_diameter).

    Returns:
        the number of fines (B,) (int) and their radius (B,).
    """
    r = np.asarray(r, dtype=float).reshape(-1)
    if not min_diameter > 0:
        raise ValueError(f"explicit fines need min_diameter > 0, got {min_diameter}")
    k = np.floor(r / (3.0 * min_diameter)).astype(np.int64) + 1  # an infinite cut-off: 1
    while np.any(too_big := 2.0 * (r / (6.0 * k)) >= min_diameter):  # rounding at the edge
        k = k + too_big
    return 10 * k * k, r / (6.0 * k)


def gap_sites(x: np.ndarray, r: np.ndarray, angle_deg: np.ndarray) -> np.ndarray:
    """The centres of the circles inscribed in the cluster's six gaps (`cluster`'s frame:
    u = (cos phi, sin phi) towards an R/3 disc, p = (-sin phi, cos phi) towards an R/2 disc).

    Outer gaps (rim, R/2, R/3): radius R/6 at c + (+-2R/3) u + (+-R/2) p, which is 5R/6 from c,
    2R/3 from the R/2 centre and R/2 from the R/3 centre. Inner gaps (both R/2 discs and an R/3
    disc): radius R/15 at c +- (4R/15) u, 17R/30 from each R/2 centre and 2R/5 from the R/3
    centre. Shape (B, 6, 2): the four outer ones, then the two inner ones.
    """
    x = np.asarray(x, dtype=float).reshape(-1, 2)
    r = np.asarray(r, dtype=float).reshape(-1)
    c, s = cos_sin_deg(np.broadcast_to(np.asarray(angle_deg, dtype=float), r.shape))
    u = np.stack([c, s], axis=1)
    p = np.stack([-s, c], axis=1)
    a, b, q = (2.0 * r / 3.0)[:, None], (r / 2.0)[:, None], (4.0 * r / 15.0)[:, None]
    offsets = np.stack([a * u + b * p, a * u - b * p, -a * u + b * p, -a * u - b * p,
                        q * u, -q * u], axis=1)
    return x[:, None, :] + offsets


#: A fine may overlap what it lands on by this fraction of its radius and still count as
#: touching: the gap sites are tangent to three bodies, exact only to rounding.
FINES_TOUCH = 1e-9
#: The search for free space around a parent reaches out to these multiples of its radius.
FINES_REACH = (1.5, 3.0, 6.0)


def place_fines(
    x_parent: np.ndarray, r_parent: np.ndarray, angle_deg: np.ndarray, counts: np.ndarray,
    radii: np.ndarray, x_frag: np.ndarray, r_frag: np.ndarray, x: np.ndarray, r: np.ndarray,
    walls: list[tuple[np.ndarray, np.ndarray]],
) -> tuple[np.ndarray, int]:
    """Centres of the explicit fines (breakage.fines = "explicit"), parent by parent.

    The fines hold exactly the area of the cluster's gaps (5/18 pi R^2), and discs that do not
    overlap cannot fill a region (equal ones at most 0.907 of it, hexagonally packed), so they
    cannot all lie inside the parent's outline without overlapping: k = 1 fines (R/6) fit only
    the four outer gaps, 4 of the 10. So each fine goes, one after the other, to the free place
    nearest the parent's centre: a place where it overlaps nothing (no fragment, no other fine,
    no disc that stays, no wall, to FINES_TOUCH of its radius). The gaps of the cluster come
    first, the rest go into the nearest free space around it, as the thesis's fines "quickly
    disperse themselves in the spaces between the larger particles" (4.3). The places tried
    are the gaps' inscribed centres (`gap_sites`) and a square grid of a quarter of the fine's
    radius in the cluster's frame, out to FINES_REACH times the parent's radius (further only
    when nearer is full). Where even the furthest reach has no free place left, a fine goes
    where it overlaps least (`crowded` counts them).

    Args:
        x_parent, r_parent, angle_deg: the B parents' centres (B, 2), radii and cluster
            orientations (degrees).
        counts, radii: each parent's number of fines and their radius (`fines_split`).
        x_frag, r_frag: every fragment of this check, (F, 2) and (F,), where they now are
            (after relax_fragments with placement "relaxed").
        x, r: the discs that stay, (N, 2) and (N,).
        walls: wall segments (p0, p1), the bed on each one's left.

    Returns:
        the fines' centres, (sum counts, 2), parent by parent; and how many are crowded.
    """
    xp = np.asarray(x_parent, dtype=float).reshape(-1, 2)
    rp = np.asarray(r_parent, dtype=float).reshape(-1)
    phi = np.broadcast_to(np.asarray(angle_deg, dtype=float), rp.shape)
    counts = np.asarray(counts, dtype=np.int64).reshape(-1)
    radii = np.asarray(radii, dtype=float).reshape(-1)
    # obstacles: the discs that stay and the fragments; each placed fine joins them
    ox = np.concatenate([np.asarray(x, float).reshape(-1, 2),
                         np.asarray(x_frag, float).reshape(-1, 2)])
    orad = np.concatenate([np.asarray(r, float).reshape(-1), np.asarray(r_frag, float).reshape(-1)])
    seg = [(np.asarray(p0, float), np.asarray(p1, float)) for p0, p1 in walls]
    out: list[np.ndarray] = []
    placed = np.zeros((0, 2))
    placed_r = np.zeros(0)
    crowded = 0
    for b in range(len(rp)):
        c, s = cos_sin_deg(phi[b])
        frame = np.array([[c, s], [-s, c]])  # rows u, p
        rf, need = radii[b], int(counts[b])
        mine: list[np.ndarray] = []
        for reach in FINES_REACH:
            cand, dist, clr = _candidates(xp[b], rp[b], rf, reach, frame,
                                          np.concatenate([ox, placed]),
                                          np.concatenate([orad, placed_r]), seg)
            for q in mine:  # this parent's fines placed at a shorter reach
                clr = np.minimum(clr, np.hypot(*(cand - q).T) - rf)
            free = clr >= rf * (1.0 - FINES_TOUCH)
            while len(mine) < need and free.any():
                k = int(np.flatnonzero(free)[np.argmin(dist[free])])
                q = cand[k].copy()
                mine.append(q)
                clr = np.minimum(clr, np.hypot(*(cand - q).T) - rf)
                free &= clr >= rf * (1.0 - FINES_TOUCH)
            if len(mine) == need:
                break
        while len(mine) < need:  # no free place within reach: the least overlapped one
            k = int(np.argmax(clr))
            q = cand[k].copy()
            mine.append(q)
            clr = np.minimum(clr, np.hypot(*(cand - q).T) - rf)
            crowded += 1
        mine_a = np.array(mine).reshape(-1, 2)
        out.append(mine_a)
        placed = np.concatenate([placed, mine_a])
        placed_r = np.concatenate([placed_r, np.full(len(mine_a), rf)])
    return (np.concatenate(out) if out else np.zeros((0, 2))), crowded


def _candidates(c: np.ndarray, rp: float, rf: float, reach: float, frame: np.ndarray,
                ox: np.ndarray, orad: np.ndarray, seg: list[tuple[np.ndarray, np.ndarray]]
                ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The places a fine of radius rf may go around a parent (centre c, radius rp), out to
    reach * rp: the gap sites and a square grid of rf/4, both in the cluster's frame (rows of
    `frame`: u, p); each one's distance from c, taken in that frame, so that a turned cluster
    ranks its places as the unturned one does; and each one's clearance: the distance to the
    nearest obstacle's surface, negative inside one, behind a wall (as the engines judge an
    escape, walls.discs_behind_walls) or past one as seen from c (a place the parent's fines
    could reach only through a wall, such as outside a box's corner)."""
    h = 0.25 * rf
    m = int(np.ceil(reach * rp / h))
    g = np.arange(-m, m + 1) * h
    gu, gp = np.meshgrid(g, g, indexing="ij")
    grid = np.stack([gu.ravel(), gp.ravel()], axis=1)
    local = np.concatenate([gap_sites(np.zeros((1, 2)), np.array([rp]), np.zeros(1))[0],
                            grid[np.hypot(*grid.T) <= reach * rp]])
    dist = np.hypot(*local.T)
    cand = c + local @ frame
    near = np.all(np.abs(ox - c) <= reach * rp + orad[:, None] + rf, axis=1)
    clr = np.full(len(cand), np.inf)
    for k in np.flatnonzero(near):  # one obstacle at a time: memory O(candidates)
        clr = np.minimum(clr, np.hypot(*(cand - ox[k]).T) - orad[k])
    for p0, p1 in seg:
        d = np.hypot(*segment_offsets(cand, p0, p1).T)
        e, rel = p1 - p0, cand - p0
        along = rel @ e
        side = e[0] * rel[:, 1] - e[1] * rel[:, 0]  # > 0: the bed's side
        behind = (side < 0) & (along >= 0) & (along <= e @ e)
        # the path from c crosses the wall: c and the place on opposite sides of its line,
        # and the wall's ends on opposite sides of the path (or on it)
        side_c = e[0] * (c[1] - p0[1]) - e[1] * (c[0] - p0[0])
        path = cand - c
        s0 = path[:, 0] * (p0[1] - c[1]) - path[:, 1] * (p0[0] - c[0])
        s1 = path[:, 0] * (p1[1] - c[1]) - path[:, 1] * (p1[0] - c[0])
        crosses = (side * side_c < 0) & (s0 * s1 <= 0)
        clr = np.minimum(clr, np.where(behind | crosses, -d, d))
    return cand, dist, clr


def fines_velocity(
    v: np.ndarray, w: np.ndarray, x_parent: np.ndarray, x_frag: np.ndarray, r_frag: np.ndarray,
    counts: np.ndarray, radii: np.ndarray,
) -> tuple[np.ndarray, np.ndarray]:
    """The velocity and spin of each explicit fine: the parent's momentum, less what its four
    fragments carry (`fragments_velocity`), shared by its fines.

    The fragments move with the parent's rigid motion at their centres, so together they carry
    m_frag v + w x S, S = sum m (x_frag - x_parent). Each fine gets u = v - (w x S) / m_fines
    and the parent's spin w, so the pieces carry exactly the parent's momentum M v (their area
    is the parent's, so is their mass). While the fragments lie symmetrically about the parent's
    centre, as DELB lays them, S = 0 and every fine moves at the parent's velocity v; the
    relaxed placement moves them a little off it. (The fines carry no share of the parent's
    rotation about its centre: they land where the parent's rigid motion would give them
    speeds it never had, up to w times their distance from the centre.)

    Args:
        v, w: the B parents' velocities (B, 2) and spins (B,).
        x_parent: their centres (B, 2).
        x_frag, r_frag: their fragments' centres (B, 4, 2) and radii (B, 4).
        counts, radii: each parent's number of fines and their radius (`fines_split`).

    Returns:
        velocities (sum counts, 2) and spins (sum counts,), parent by parent.
    """
    v = np.asarray(v, dtype=float).reshape(-1, 2)
    w = np.asarray(w, dtype=float).reshape(-1)
    rel = np.asarray(x_frag, dtype=float) - np.asarray(x_parent, dtype=float)[:, None, :]
    # S / m_fines from areas (one material, so one density): sum r^2 rel / (n r_fine^2)
    s = np.sum(np.asarray(r_frag, dtype=float)[..., None] ** 2 * rel, axis=1) \
        / (np.asarray(counts, dtype=float) * np.asarray(radii, dtype=float) ** 2)[:, None]
    u = v - w[:, None] * np.stack([-s[:, 1], s[:, 0]], axis=1)
    counts = np.asarray(counts, dtype=np.int64)
    return np.repeat(u, counts, axis=0), np.repeat(w, counts)


def fines_area(r: np.ndarray) -> np.ndarray:
    """The fines' area per broken parent, pi R^2 * 5/18 (thesis 4.3: the 28 % the cluster does
    not keep): lost with breakage.fines = "tracked", made into discs with "explicit"."""
    r = np.asarray(r, dtype=float)
    return np.pi * r**2 * FINES_AREA_FRACTION


def surviving_order(n: int, parents: np.ndarray) -> np.ndarray:
    """Indices of the discs that survive a replacement, in their new order."""
    keep = np.ones(n, dtype=bool)
    keep[np.asarray(parents, dtype=np.int64)] = False
    return np.flatnonzero(keep)
