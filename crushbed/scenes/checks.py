"""Checks of a built scene that no single key can express: where the discs are against the
walls, whether discs overlap, and whether the scene's scales make a run that means anything
(SPEC 1, 3.2). `scenes.scene` and `scenes.builder` run the same functions, so a scene file and a
script get the same errors. Each problem is a `SceneError` naming the disc, the wall or the key;
`scene_warnings` lists what is doubtful but may be meant (an open box).
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from crushbed.errors import SceneError
from crushbed.model import HEXAGONAL, Bed, Cell, Material, Scene, Timestep, Wall, disc_masses
from crushbed.physics import periodic as periodic_mod
from crushbed.physics.contact_laws import DEFAULT, law_named
from crushbed.physics.contacts import overlapping_pairs
from crushbed.physics.timestep import frac_step

__all__ = ["check_bed_in_walls", "check_overlaps", "check_scales", "cycle_length",
           "scene_warnings"]

_DEFAULT_DISC_TOL = 0.01  # explicit beds: overlap allowed, as a fraction of the smaller radius


def _wall_scale(walls: list[Wall]) -> float:
    """The walls' own size (their lengths and coordinates): what decides whether two ends
    meet, whatever the discs' coordinates."""
    return max(*(w.length for w in walls), *(float(np.abs(w.point).max()) for w in walls))


def _closed_loops(walls: list[Wall], tol: float) -> list[list[int]]:
    """Chains of walls, each starting where the previous ends, that close on themselves."""
    ends = [w.point + w.length * w.direction for w in walls]
    loops: list[list[int]] = []
    seen: set[int] = set()
    for start in range(len(walls)):
        if start in seen:
            continue
        chain = [start]
        while True:
            nxt = [j for j, w in enumerate(walls) if np.hypot(*(w.point - ends[chain[-1]])) <= tol]
            if len(nxt) != 1 or nxt[0] in chain[1:]:
                break
            if nxt[0] == start:
                loops.append(chain)
                seen.update(chain)
                break
            chain.append(nxt[0])
    return loops


def check_bed_in_walls(bed: Bed, walls: Sequence[Wall]) -> None:
    """Check that every disc lies inside the walls: inside each closed, counter-clockwise loop
    of walls (a box), and overlapping no wall.

    Raises:
        SceneError: naming the first disc (index, centre, radius) that is outside a box or
            overlaps a wall, and the wall.
    """
    walls = list(walls)
    if not walls:
        return
    x, r = bed.x, bed.r
    # the walls' own scale sets how near two ends must be to join (a disc far away must not
    # loosen it) and how much a disc may touch a wall
    scale = _wall_scale(walls)
    tol = 1e-9 * max(scale, float(r.max()))

    def disc(i: int) -> str:
        return f"disc {i} (x={x[i, 0]:g}, y={x[i, 1]:g}, r={r[i]:g})"

    for loop in _closed_loops(walls, 1e-6 * scale):
        pts = np.array([walls[k].point for k in loop])
        area2 = np.sum(pts[:, 0] * np.roll(pts[:, 1], -1) - np.roll(pts[:, 0], -1) * pts[:, 1])
        if area2 <= 0:  # clockwise: the walls face outwards, an obstacle rather than a box
            inside = np.flatnonzero(_in_polygon(x, pts))
            if len(inside):
                raise SceneError(_clockwise_message(disc(int(inside[0])), len(inside),
                                                    [walls[k] for k in loop]))
            continue
        dirs = [walls[k].direction for k in loop]
        convex = all(
            a[0] * b[1] - a[1] * b[0] >= -1e-9 for a, b in zip(dirs, dirs[1:] + dirs[:1],
                                                               strict=True)
        )
        names = ", ".join(repr(walls[k].name) for k in loop)
        for k in loop:
            w = walls[k]
            rel = x - w.point
            dist = rel @ w.normal
            along = rel @ w.direction
            within = np.ones(len(r), bool) if convex else (along >= 0) & (along <= w.length)
            bad = np.flatnonzero(within & (dist < r - tol))
            if len(bad):
                i = int(bad[0])
                side = "inside it but overlapping" if dist[i] >= 0 else "outside"
                raise SceneError(
                    f"{disc(i)} is not inside the box formed by walls {names}: it is {side} "
                    f"wall {w.name!r} (centre {dist[i]:g} from the wall's line on the inner "
                    f"side, radius {r[i]:g}){'' if len(bad) == 1 else f'; {len(bad)} discs are'}",
                )
    behind = _behind_nearest_wall(x, walls)
    if behind is not None:
        i, w, dist = behind
        raise SceneError(
            f"{disc(i)} is behind wall {w.name!r} ({-dist:g} on its right-hand side): a wall "
            "pushes discs towards its left (SPEC 1), so a disc must be on the left of the wall "
            "nearest to it (a wall runs from `point` along `angle`; turn it by 180 degrees and "
            "start it at its other end to face it the other way)")
    for w in walls:
        rel = x - w.point
        along = np.clip(rel @ w.direction, 0.0, w.length)
        gap = np.hypot(*(rel - along[:, None] * w.direction).T) - r
        bad = np.flatnonzero(gap < -tol)
        if len(bad):
            i = int(bad[0])
            raise SceneError(f"{disc(i)} overlaps wall {w.name!r} by {-gap[i]:g}")


def _in_polygon(x: np.ndarray, pts: np.ndarray) -> np.ndarray:
    """Which points `x` (N, 2) lie inside the polygon `pts` (M, 2) (even-odd crossings)."""
    inside = np.zeros(len(x), bool)
    for a, b in zip(pts, np.roll(pts, -1, axis=0), strict=True):
        if a[1] == b[1]:
            continue
        crosses = (a[1] > x[:, 1]) != (b[1] > x[:, 1])
        t = (x[:, 1] - a[1]) / (b[1] - a[1])
        inside ^= crosses & (x[:, 0] < a[0] + t * (b[0] - a[0]))
    return inside


def _clockwise_message(disc: str, n_inside: int, loop: list[Wall]) -> str:
    names = ", ".join(repr(w.name) for w in loop)
    return (
        f"walls {names} run clockwise around {disc}"
        f"{f' and {n_inside - 1} other discs' if n_inside > 1 else ''}: a wall pushes discs "
        "towards its left (SPEC 1), so a clockwise loop faces outwards and holds nothing in. "
        "List a box's walls anticlockwise (bottom from (x0, y0) at 0 degrees, right from "
        "(x1, y0) at 90, top from (x1, y1) at 180, left from (x0, y1) at 270), or use [box]")


def _behind_nearest_wall(x: np.ndarray, walls: list[Wall]) -> tuple[int, Wall, float] | None:
    """The first disc whose nearest wall, met within its length, has it on its right-hand
    side (index, wall, signed distance < 0), or None. One wall at a time: memory O(N)."""
    best = np.full(len(x), np.inf)
    side = np.zeros(len(x))
    within = np.zeros(len(x), bool)
    which = np.zeros(len(x), np.int64)
    for k, w in enumerate(walls):
        rel = x - w.point
        along = rel @ w.direction
        foot = np.clip(along, 0.0, w.length)
        d = np.hypot(*(rel - foot[:, None] * w.direction).T)
        nearer = d < best
        best[nearer] = d[nearer]
        side[nearer] = (rel @ w.normal)[nearer]
        within[nearer] = ((along > 0) & (along < w.length))[nearer]
        which[nearer] = k
    bad = np.flatnonzero(within & (side < 0))
    if not len(bad):
        return None
    i = int(bad[0])
    return i, walls[int(which[i])], float(side[i])


def check_overlaps(bed: Bed, tol: float = _DEFAULT_DISC_TOL) -> None:
    """Check that no two discs overlap by more than `tol` times the smaller radius (an explicit
    bed may start with small overlaps, e.g. one saved from a jammed run).

    Raises:
        SceneError: naming the first overlapping pair by index (centres, radii, overlap),
            then the other pairs by index (the first five, and how many more).
    """
    pairs = overlapping_pairs(bed.x, bed.r, tol=tol)
    if len(pairs):
        i, j = (int(v) for v in pairs[0])
        d = float(np.hypot(*(bed.x[j] - bed.x[i])))
        overlap = bed.r[i] + bed.r[j] - d
        others = [f"{a}-{b}" for a, b in pairs[1:6].tolist()]
        if len(pairs) > 6:
            others.append(f"and {len(pairs) - 6} more")
        more = "" if len(pairs) == 1 else (
            f" ({len(pairs) - 1} other {'pair overlaps' if len(pairs) == 2 else 'pairs overlap'}"
            f" too: {', '.join(others)})")
        raise SceneError(
            f"discs {i} (x={bed.x[i, 0]:g}, y={bed.x[i, 1]:g}, r={bed.r[i]:g}) and {j} "
            f"(x={bed.x[j, 0]:g}, y={bed.x[j, 1]:g}, r={bed.r[j]:g}) overlap by {overlap:g}, "
            f"{overlap / min(bed.r[i], bed.r[j]):.1%} of the smaller radius (at most "
            f"{tol:.0%} allowed){more}"
        )



def check_overlaps_across(bed: Bed, cell: Cell, tol: float = _DEFAULT_DISC_TOL) -> None:
    """Check that no two discs overlap through the periodic cell's sides (by more than `tol`
    times the smaller radius): a disc near one side against the image of a disc near the
    opposite one.

    Raises:
        SceneError: naming the first such pair by index, and the side they meet across.
    """
    if len(bed.r) == 0:
        return
    lower, lengths, periodic = periodic_mod.sides(cell)
    gx, of = periodic_mod.ghosts(bed.x, lower, lengths, periodic, 2.0 * float(bed.r.max()))
    n = len(bed.r)
    both = np.concatenate([bed.x, gx])
    pairs = overlapping_pairs(both, np.concatenate([bed.r, bed.r[of]]), tol=tol)
    pairs = pairs[(pairs[:, 0] < n) != (pairs[:, 1] < n)] if len(pairs) else pairs
    if len(pairs) == 0:
        return
    a, b = sorted(int(v) for v in pairs[0])
    i, j = a, int(of[b - n])
    # each pair is found twice, i against j's image and j against i's
    found = {tuple(sorted((int(min(p)), int(of[max(p) - n])))) for p in pairs.tolist()}
    d = float(np.hypot(*(both[b] - both[a])))
    overlap = bed.r[i] + bed.r[j] - d
    across = " and ".join(s for s, k in (("x", 0), ("y", 1))
                          if abs(both[b, k] - bed.x[j, k]) > 0)
    raise SceneError(
        f"discs {i} (x={bed.x[i, 0]:g}, y={bed.x[i, 1]:g}, r={bed.r[i]:g}) and {j} "
        f"(x={bed.x[j, 0]:g}, y={bed.x[j, 1]:g}, r={bed.r[j]:g}) overlap across the periodic "
        f"cell's side {across} by {overlap:g}, {overlap / min(bed.r[i], bed.r[j]):.1%} of the "
        f"smaller radius (at most {tol:.0%} allowed)"
        + (f" ({len(found) - 1} more pairs too)" if len(found) > 1 else ""))


# ---------------------------------------------------------------------------------------------
# Scales


def cycle_length(materials: Sequence[Material], mass: np.ndarray, material: np.ndarray,
                 timestep: Timestep, law: str = DEFAULT,
                 r: np.ndarray | None = None) -> tuple[float, str]:
    """The cycle length dt a bed of discs of `mass` (and `material` indices, radii r) starts
    at, and what sets it: timestep.dt when pinned, else the FRAC rule of the lightest disc and
    the largest body stiffness (thesis 5.2, SPEC 3; the engines' rule, physics.timestep)."""
    if timestep.dt is not None:
        return float(timestep.dt), f"timestep.dt = {timestep.dt:g}"
    lightest = int(np.argmin(mass))
    r_light = float(np.sqrt(mass[lightest] / (np.pi * materials[int(material[lightest])].density))
                    if r is None else r[lightest])
    k = law_named(law).step_stiffness(materials, r_light)
    light = materials[int(material[lightest])]
    with np.errstate(all="ignore"):
        dt = frac_step(float(mass.min()), k, timestep.frac)
    stiff = next((f"materials.{m.name}.{key}" for m in materials for key in ("kn", "ks")
                  if getattr(m, key) == k), f"the {law} contact law's")
    return dt, (f"timestep.frac = {timestep.frac:g}, the lightest disc's mass {mass.min():g} "
                f"(materials.{light.name}.density = {light.density:g}) and the largest "
                f"stiffness {k:g} ({stiff})")


def check_scales(scene: Scene) -> None:
    """Check that the scene's numbers make a run that means something (thesis 3.2, SPEC 3).

    Every disc has a positive, finite mass; the step dt (pinned, or the FRAC rule from the
    smallest mass and the largest stiffness) is positive and finite; no wall and no disc moves
    more than half the smallest radius in one step (the contact tests could not see it pass);
    and something moves at all: a loading step or gravity that acts during the run shifts a
    wall or a disc by at least a millionth of the smallest radius over the run.

    Raises:
        SceneError: naming the disc, the key or the loading step, and the value.
    """
    bed, mats = scene.bed, scene.materials
    if bed.n == 0:
        return
    with np.errstate(all="ignore"):  # an overflow is what is looked for
        mass = disc_masses(mats, bed.r, bed.material)
    bad = np.flatnonzero(~np.isfinite(mass) | (mass <= 0))
    if len(bad):
        i = int(bad[0])
        m = mats[int(bed.material[i])]
        raise SceneError(
            f"disc {i} (r={bed.r[i]:g}): its mass pi r^2 density = {mass[i]:g} is not a "
            f"positive finite number (materials.{m.name}.density = {m.density:g})")
    problem = law_named(scene.contact_law).problem(mats)
    if problem:
        raise SceneError(problem)
    r_min = float(bed.r.min())
    dt, source = cycle_length(mats, mass, bed.material, scene.timestep, scene.contact_law,
                              bed.r)
    if not (math.isfinite(dt) and dt > 0):
        raise SceneError(f"the step dt = {dt:g} is not a positive finite number ({source})")

    # how far the loading moves a point of each wall or roller (a wall's far end, a roller's
    # rim, under its spin)
    reach = {w.name: w.length for w in scene.walls} | {ro.name: ro.radius
                                                       for ro in scene.rollers}
    kind = {w.name: "wall" for w in scene.walls} | {ro.name: "roller" for ro in scene.rollers}
    travel = {}  # wall or roller -> how far it moves during the run
    moves = False
    steps = sorted(scene.loading, key=lambda s: s.cycle)
    for n, step in enumerate(steps):
        speed = math.hypot(*step.velocity) + abs(step.spin) * reach[step.wall]
        what = (f"the loading step of {kind[step.wall]} {step.wall!r} from cycle {step.cycle} "
                f"(velocity {list(step.velocity)}, spin {step.spin:g})")
        if not math.isfinite(speed) or speed * dt > 0.5 * r_min:
            raise SceneError(
                f"{what} moves the {kind[step.wall]} {speed * dt:g} in one step of dt = "
                f"{dt:g}, more than "
                f"half the smallest disc radius ({r_min:g}): discs would pass through it; at "
                f"most {0.5 * r_min / dt:.3g} length/time here")
        until = min([s.cycle for s in steps[n + 1:] if s.wall == step.wall] + [scene.cycles])
        if step.cycle < scene.cycles and speed > 0:
            moves = True
            travel[step.wall] = travel.get(step.wall, 0.0) + speed * dt * (until - step.cycle)
    g = math.hypot(*scene.gravity)
    fall = 0.5 * g * (scene.cycles * dt) ** 2
    moves = moves or g > 0

    speed = np.hypot(*np.asarray(bed.v, float).T)
    if scene.velocity_cap:
        speed = np.minimum(speed, math.sqrt(2.0) * scene.velocity_cap)
    fast = int(np.argmax(speed))
    if not math.isfinite(speed[fast]) or speed[fast] * dt > 0.5 * r_min:
        raise SceneError(
            f"disc {fast} starts at speed {speed[fast]:g}: {speed[fast] * dt:g} in one step of "
            f"dt = {dt:g}, more than half the smallest disc radius ({r_min:g})")

    check_feeds(scene, dt, r_min)

    moved = max([fall, *travel.values()])
    if moves and moved < 1e-6 * r_min:
        raise SceneError(
            f"nothing would move: over the run's {scene.cycles} cycles of dt = {dt:g} the walls "
            f"travel at most {max(travel.values(), default=0.0):g} and gravity moves a disc "
            f"{fall:g}, less than a millionth of the smallest radius ({r_min:g}); dt comes "
            f"from {source}")


#: The most discs one feed may add at once (placing each costs up to 200 tries).
MAX_FEED = 100_000


def check_feeds(scene: Scene, dt: float, r_min: float) -> None:
    """What can be known of each inlet before the run (issue 23): a rate whose feed asks for
    more disc area than the region holds at the densest packing, or a feed of more than
    MAX_FEED discs at once, is refused (the run would try to place discs that cannot fit); so
    are a region outside the walls' extent (its discs would leave the box) or reached into by
    a roller, and a velocity that carries a fed disc more than half the smallest radius in a
    step (as for loading steps)."""
    walls = scene.walls
    ends = (np.array([p for w in walls for p in (w.point, w.point + w.length * w.direction)])
            if walls else None)
    for inlet in scene.inlets:
        name = f"inlet {inlet.name!r}"
        x0, x1, y0, y1 = inlet.region
        mean, area = inlet.mean_disc_area(), inlet.area()
        if inlet.rate > 0:
            per = inlet.rate * inlet.interval * dt
            most = inlet.most_discs() * float(np.pi * inlet.radii().min() ** 2) / mean
            if per > most:
                raise SceneError(
                    f"{name}: its rate of {inlet.rate:g} discs per unit time asks for {per:.3g} "
                    f"discs at each feed (every {inlet.interval} cycles of dt = {dt:.4g}), "
                    f"{per * mean:.3g} of disc area where its region holds {HEXAGONAL * area:.3g}"
                    f" at the densest packing: at most {most / (inlet.interval * dt):.3g} "
                    "discs per unit time")
        else:
            per = inlet.fill * area / mean
        if per > MAX_FEED:
            raise SceneError(
                f"{name}: a feed would add {per:.3g} discs at once (region {x1 - x0:g} x "
                f"{y1 - y0:g}, mean disc area {mean:.3g}); at most {MAX_FEED:,}: larger sizes, "
                "a smaller region or a lower rate")
        speed = math.hypot(*inlet.velocity)
        smallest = min(r_min, float(inlet.radii().min()))
        if speed * dt > 0.5 * smallest:
            raise SceneError(
                f"{name}: its velocity {inlet.velocity.tolist()} carries a fed disc "
                f"{speed * dt:g} in one step of dt = {dt:.4g}, more than half the smallest "
                f"radius ({smallest:g}): at most {0.5 * smallest / dt:.3g} length/time")
        if ends is not None:
            lo, hi = ends.min(axis=0), ends.max(axis=0)
            if x0 < lo[0] or x1 > hi[0] or y0 < lo[1] or y1 > hi[1]:
                raise SceneError(
                    f"{name}: its region [{x0:g}, {x1:g}] x [{y0:g}, {y1:g}] is not inside "
                    f"the walls' extent [{lo[0]:g}, {hi[0]:g}] x [{lo[1]:g}, {hi[1]:g}]: its "
                    "discs would leave the box")
        for ro in scene.rollers:
            near = np.clip(ro.centre, [x0, y0], [x1, y1])
            if math.hypot(*(near - ro.centre)) < ro.radius:
                raise SceneError(f"{name}: roller {ro.name!r} reaches into its region: keep "
                                 "the region clear of the rollers")


# ---------------------------------------------------------------------------------------------
# Warnings


def scene_warnings(scene: Scene) -> list[str]:
    """What is doubtful in the scene but may be meant; run.json records these and `crushbed
    run` prints them before the run: walls that leave the bed open (a box with a side
    missing), named by the gap a disc can see out through, unless the scene says it is open on
    purpose (scene.open); an outlet that overlaps an inlet."""
    gap = None if scene.open else open_gap(scene.walls, scene.bed.x)
    said = [] if gap is None else [gap]
    for outlet in scene.outlets:  # a product taken out where the charge comes in
        for inlet in scene.inlets:
            (a0, a1, b0, b1), (c0, c1, d0, d1) = outlet.region, inlet.region
            if a0 < c1 and c0 < a1 and b0 < d1 and d0 < b1:
                said.append(f"outlet {outlet.name!r} overlaps inlet {inlet.name!r}: what is "
                            "fed there can be taken out before it reaches the bed")
    return said


_RAYS = 16  # directions looked along from each disc
_SAMPLE = 256  # discs looked out from, spread over the bed


def open_gap(walls: Sequence[Wall], x: np.ndarray) -> str | None:
    """Where the walls leave the bed open, or None if every disc is walled in.

    A disc is walled in when a ray from its centre meets a wall in each of 16 directions. If one
    does not, the gap it sees out through is named by the loose wall ends either side (an end
    that touches no other wall), or by the direction when it passes no loose end.
    """
    walls = list(walls)
    if not walls or not len(x):
        return None
    pick = np.unique(np.linspace(0, len(x) - 1, min(len(x), _SAMPLE)).astype(np.int64))
    angles = np.arange(_RAYS) * (2 * math.pi / _RAYS)
    rays = np.stack([np.cos(angles), np.sin(angles)], axis=1)
    p = np.array([w.point for w in walls])  # (W, 2)
    e = np.array([w.length * w.direction for w in walls])
    c = x[pick][:, None, None, :]  # (S, 1, 1, 2): c + t d meets p + s e, t > 0, 0 <= s <= 1
    d = rays[None, :, None, :]  # (1, R, 1, 2)
    q = p[None, None] - c
    den = d[..., 0] * e[:, 1] - d[..., 1] * e[:, 0]
    with np.errstate(divide="ignore", invalid="ignore"):
        t = (q[..., 0] * e[:, 1] - q[..., 1] * e[:, 0]) / den
        s = (q[..., 0] * d[..., 1] - q[..., 1] * d[..., 0]) / den
    # a little past each end, so that a ray through a corner meets one of its two walls
    meets = ((den != 0) & (t > 0) & (s >= -1e-9) & (s <= 1 + 1e-9)).any(axis=2)  # (S, R)
    out = np.argwhere(~meets)
    if not len(out):
        return None
    a, b = (int(v) for v in out[0])
    return _gap_message(walls, int(pick[a]), x[pick[a]], rays[b])


def _loose_ends(walls: list[Wall]) -> list[tuple[str, np.ndarray]]:
    """Wall ends that touch no other wall: ('wall 'top' end', point)."""
    tol = 1e-6 * _wall_scale(walls)
    out = []
    for k, w in enumerate(walls):
        for label, pt in (("start", w.point), ("end", w.point + w.length * w.direction)):
            touches = False
            for j, v in enumerate(walls):
                if j == k:
                    continue
                along = np.clip((pt - v.point) @ v.direction, 0.0, v.length)
                touches |= bool(np.hypot(*(pt - v.point - along * v.direction)) <= tol)
            if not touches:
                out.append((f"wall {w.name!r} {label} ({pt[0]:g}, {pt[1]:g})", pt))
    return out


def _gap_message(walls: list[Wall], i: int, c: np.ndarray, d: np.ndarray) -> str:
    heading = f"{math.degrees(math.atan2(d[1], d[0])) % 360:.0f} degrees"
    ends = _loose_ends(walls)
    # the pair of loose ends whose span the ray crosses, nearest first
    best = None
    for a in range(len(ends)):
        for b in range(a + 1, len(ends)):
            pa, pb = ends[a][1], ends[b][1]
            e = pb - pa
            den = d[0] * e[1] - d[1] * e[0]
            if den == 0:
                continue
            q = pa - c
            t = (q[0] * e[1] - q[1] * e[0]) / den
            s = (q[0] * d[1] - q[1] * d[0]) / den
            if t > 0 and 0 <= s <= 1 and (best is None or t < best[0]):
                best = (t, a, b)
    where = (f"towards {heading}" if best is None else
             f"through the gap of {np.hypot(*(ends[best[2]][1] - ends[best[1]][1])):g} between "
             f"{ends[best[1]][0]} and {ends[best[2]][0]}")
    return (f"the walls do not enclose the bed: disc {i} at ({c[0]:g}, {c[1]:g}) sees out "
            f"{where}; discs that get there leave the walls (and stop the run when they are "
            "four radii past their ends)")
