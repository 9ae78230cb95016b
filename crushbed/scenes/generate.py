"""Random beds and boxes: BALL's AUTO and DEFWALL (thesis Appendix C, SPEC 1 and 8).

`place_discs` is AUTO: random sequential placement without overlap. Discs are placed largest
first; each disc tries uniform random centres inside the region (the disc wholly inside) until
one overlaps no disc already placed. Placed discs sit in a uniform cell grid whose cells are at
least one largest diameter wide, so a candidate only has to be tested against the 3 x 3 cells
around it, and candidates are drawn and tested in vectorised batches. A bed of 10,000 discs
takes about a second.

The standard bed (`AUTO 26 474 26 274 100`, SPEC 8) covers 54 % of the 450 x 250 box, near the
random-sequential-packing limit, which is why the order (largest first) matters.
"""

from __future__ import annotations

import math
import numbers
import os

import numpy as np

from crushbed.errors import SceneError
from crushbed.model import Wall

STANDARD_SIZES: list[tuple[float, int]] = [(21.0, 5), (19.0, 10), (15.0, 40), (10.0, 45)]
"""The thesis's standard bed (SPEC 8): (radius, count) pairs, 100 discs."""

STANDARD_REGION: tuple[float, float, float, float] = (26.0, 474.0, 26.0, 274.0)
"""Where AUTO places the standard bed: x_min, x_max, y_min, y_max (`AUTO 26 474 26 274`)."""

STANDARD_BOX: tuple[float, float, float, float] = (25.0, 475.0, 25.0, 275.0)
"""The standard box's walls: x0, x1, y0, y1 (the DEFWALL cards of Appendix C)."""

# The 3 x 3 neighbourhood of a cell.
_DX = np.repeat(np.arange(-1, 2), 3)
_DY = np.tile(np.arange(-1, 2), 3)


HEXAGONAL_PACKING = math.pi / (2.0 * math.sqrt(3.0))  # the densest packing of equal discs
# What a disc costs a run, measured: 1,000,000 loose discs ran in 856 MB on the ball engine.
BYTES_PER_DISC = 1000


def _memory() -> int:
    """This machine's physical memory in bytes (a large number where it cannot be read)."""
    try:
        return os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES")
    except (ValueError, OSError, AttributeError):
        return 2**62


def _is_number(v: object) -> bool:
    return isinstance(v, numbers.Real) and not isinstance(v, bool)


def _check_sizes(sizes) -> list[tuple[float, int]]:
    if isinstance(sizes, (str, bytes, dict)) or not hasattr(sizes, "__iter__"):
        raise SceneError(f"sizes must be a list of (radius, count) pairs, got {sizes!r}")
    out: list[tuple[float, int]] = []
    for k, item in enumerate(sizes):
        try:
            radius, count = item
        except (TypeError, ValueError):
            raise SceneError(
                f"sizes[{k}]: expected a (radius, count) pair, got {item!r}"
            ) from None
        if not (_is_number(radius) and math.isfinite(radius) and radius > 0):
            raise SceneError(f"sizes[{k}]: radius must be a positive number, got {radius!r}")
        if not (isinstance(count, numbers.Integral) and not isinstance(count, bool)):
            raise SceneError(f"sizes[{k}]: count must be an integer, got {count!r}")
        if count <= 0:
            raise SceneError(f"sizes[{k}]: count must be positive, got {count}")
        out.append((float(radius), int(count)))
    if not out:
        raise SceneError("sizes is empty: there are no discs to place")
    return out


def _check_region(region) -> tuple[float, float, float, float]:
    try:
        values = tuple(region)
    except TypeError:
        raise SceneError(
            f"region must be (x_min, x_max, y_min, y_max), got {region!r}"
        ) from None
    if len(values) != 4 or not all(_is_number(v) and math.isfinite(v) for v in values):
        raise SceneError(
            f"region must be 4 finite numbers (x_min, x_max, y_min, y_max), got {region!r}"
        )
    x0, x1, y0, y1 = (float(v) for v in values)
    if not (x1 > x0 and y1 > y0):
        raise SceneError(
            f"region {values} is empty or inverted: need x_min < x_max and y_min < y_max"
        )
    return x0, x1, y0, y1


def place_discs(
    sizes: list[tuple[float, int]],
    region: tuple[float, float, float, float],
    seed: int,
    max_attempts: int = 20000,
) -> tuple[np.ndarray, np.ndarray]:
    """Place discs at random without overlap (BALL's AUTO), largest first.

    Args:
        sizes: (radius, count) pairs, e.g. STANDARD_SIZES.
        region: (x_min, x_max, y_min, y_max); every disc lies wholly inside it.
        seed: seed of `np.random.default_rng`; the same seed gives the same bed.
        max_attempts: random candidate centres tried for one disc before giving up.

    Returns:
        centres, shape (N, 2), and radii, shape (N,), in placement order (largest first; equal
        radii keep the order of `sizes`). Discs never overlap; they may touch.

    Raises:
        SceneError: bad sizes or region, a disc larger than the region, or a disc that found
            no room after `max_attempts` tries (the message says which, and how full the region
            was).
    """
    sizes = _check_sizes(sizes)
    x0, x1, y0, y1 = _check_region(region)
    if not (isinstance(max_attempts, numbers.Integral) and max_attempts >= 1):
        raise SceneError(f"max_attempts must be a positive integer, got {max_attempts!r}")
    width, height = x1 - x0, y1 - y0
    for radius, _ in sizes:
        if 2 * radius > width or 2 * radius > height:
            raise SceneError(
                f"a disc of radius {radius:g} (diameter {2 * radius:g}) does not fit in the "
                f"region {width:g} x {height:g}"
            )
    # Refused before anything is allocated: more disc area than the densest packing of discs
    # (pi / (2 sqrt 3) of the area) cannot be placed, and more discs than memory cannot be held.
    n_all = sum(count for _, count in sizes)
    area = sum(math.pi * radius * radius * count for radius, count in sizes)
    if area > HEXAGONAL_PACKING * width * height:
        raise SceneError(
            f"the {n_all:g} discs cover {area:.4g}, {area / (width * height):.3g} times the "
            f"region's area {width * height:.4g}: no placement holds more than "
            f"{HEXAGONAL_PACKING:.3f} of it (random placement stops near 0.55)")
    if n_all * BYTES_PER_DISC > _memory():
        raise SceneError(
            f"{n_all:g} discs need about {n_all * BYTES_PER_DISC / 2**30:.3g} GiB (about "
            f"{BYTES_PER_DISC} bytes a disc), more than this machine's "
            f"{_memory() / 2**30:.3g} GiB of memory")

    order = sorted(range(len(sizes)), key=lambda k: -sizes[k][0])
    radii = np.concatenate([np.full(sizes[k][1], sizes[k][0]) for k in order])
    n = len(radii)
    rng = np.random.default_rng(seed)

    # Cells at least one largest diameter wide: a disc that overlaps a candidate has its centre
    # within r + R <= 2 R_max of it, so in the candidate's cell or one of its 8 neighbours.
    cell = 2.0 * float(radii[0])
    ncx = max(1, int(width // cell))
    ncy = max(1, int(height // cell))
    cw, ch = width / ncx, height / ncy
    # Each cell holds up to `cap` discs (grown when needed); an empty slot is a disc of radius 0
    # infinitely far away.
    cap = 4
    gx = np.full((ncx + 2, ncy + 2, cap), np.inf)  # padded by one cell on each side
    gy = np.full_like(gx, np.inf)
    gr = np.zeros_like(gx)
    counts = np.zeros((ncx + 2, ncy + 2), dtype=np.int64)
    centres = np.empty((n, 2))

    region_area = width * height
    placed_area = 0.0
    batch = 8
    for i in range(n):
        r = float(radii[i])
        lo = np.array([x0 + r, y0 + r])
        span = np.array([width - 2 * r, height - 2 * r])
        attempts = 0
        while attempts < max_attempts:
            b = min(batch, max_attempts - attempts)
            pts = lo + rng.random((b, 2)) * span
            ix = np.minimum(((pts[:, 0] - x0) / cw).astype(np.int64), ncx - 1) + 1
            iy = np.minimum(((pts[:, 1] - y0) / ch).astype(np.int64), ncy - 1) + 1
            cx = ix[:, None] + _DX
            cy = iy[:, None] + _DY
            dx = gx[cx, cy] - pts[:, 0, None, None]
            dy = gy[cx, cy] - pts[:, 1, None, None]
            lim = r + gr[cx, cy]
            free = ~(dx * dx + dy * dy < lim * lim).reshape(b, -1).any(axis=1)
            hits = np.flatnonzero(free)
            if hits.size:
                k = int(hits[0])
                attempts += k + 1
                break
            attempts += b
            batch = min(2 * batch, 2048)
        else:
            same = int(np.sum(radii[:i] == r))
            total_same = int(np.sum(radii == r))
            raise SceneError(
                f"cannot place disc {i} (radius {r:g}) after {max_attempts} random attempts: "
                f"{same} of the {total_same} discs of radius {r:g} and {i} of {n} discs in all "
                f"were placed, covering {placed_area / region_area:.1%} of the region "
                f"{width:g} x {height:g}. Use a bigger region, fewer discs or another seed "
                f"(or raise max_attempts)"
            )
        # Next disc's first batch: about as many candidates as this one needed.
        batch = int(min(2048, max(8, 1 << (attempts - 1).bit_length())))
        cx, cy = int(ix[k]), int(iy[k])
        if counts[cx, cy] == cap:
            gx, gy = (np.concatenate([g, np.full_like(g, np.inf)], axis=2) for g in (gx, gy))
            gr = np.concatenate([gr, np.zeros_like(gr)], axis=2)
            cap *= 2
        slot = counts[cx, cy]
        gx[cx, cy, slot], gy[cx, cy, slot] = pts[k]
        gr[cx, cy, slot] = r
        counts[cx, cy] += 1
        centres[i] = pts[k]
        placed_area += math.pi * r * r
    return centres, radii


def box_walls(x0: float, x1: float, y0: float, y1: float, material: int) -> list[Wall]:
    """The four walls of the box [x0, x1] x [y0, y1], as DEFWALL defines them (SPEC 1).

    Each wall has the interior on its left: "bottom" from (x0, y0) at 0 degrees, "right" from
    (x1, y0) at 90, "top" from (x1, y1) at 180, "left" from (x0, y1) at 270 (Appendix C's BOT,
    RHS, TOP and LHS).
    """
    values = (x0, x1, y0, y1)
    if not all(_is_number(v) and math.isfinite(v) for v in values):
        raise SceneError(f"box must be 4 finite numbers x0, x1, y0, y1, got {values}")
    if not (x1 > x0 and y1 > y0):
        raise SceneError(f"box {values} is empty or inverted: need x0 < x1 and y0 < y1")
    w, h = float(x1 - x0), float(y1 - y0)
    return [
        Wall("bottom", np.array([x0, y0], float), 0.0, w, material),
        Wall("right", np.array([x1, y0], float), 90.0, h, material),
        Wall("top", np.array([x1, y1], float), 180.0, w, material),
        Wall("left", np.array([x0, y1], float), 270.0, h, material),
    ]


def scaled_sizes(sizes, n_discs: int) -> list[tuple[float, int]]:
    """The size distribution `sizes` ((radius, count) pairs) scaled to `n_discs` discs: the same
    radii, counts in the same proportions rounded by largest remainder so that they add up to
    `n_discs`; sizes whose count rounds to zero are left out."""
    sizes = _check_sizes(sizes)
    if not (isinstance(n_discs, numbers.Integral) and not isinstance(n_discs, bool)):
        raise SceneError(f"the number of discs must be an integer, got {n_discs!r}")
    if n_discs < 1:
        raise SceneError(f"the number of discs must be positive, got {n_discs}")
    total = sum(c for _, c in sizes)
    exact = [c * n_discs / total for _, c in sizes]
    counts = [math.floor(e) for e in exact]
    short = n_discs - sum(counts)
    for k in sorted(range(len(exact)), key=lambda k: counts[k] - exact[k])[:short]:
        counts[k] += 1
    return [(r, c) for (r, _), c in zip(sizes, counts, strict=True) if c > 0]


def scaled_standard_sizes(n_discs: int) -> list[tuple[float, int]]:
    """The standard size distribution (5:10:40:45 per 100) scaled to `n_discs` discs
    (`scaled_sizes`)."""
    return scaled_sizes(STANDARD_SIZES, n_discs)


def _scale(n_discs: int) -> float:
    area = sum(r * r * c for r, c in scaled_standard_sizes(n_discs))
    return math.sqrt(area / sum(r * r * c for r, c in STANDARD_SIZES))


def scaled_box(n_discs: int) -> tuple[float, float, float, float]:
    """The box (x0, x1, y0, y1) for `scaled_standard_sizes(n_discs)`: aspect 450:250, corner at
    (25, 25), sized so the discs cover the same fraction of it as the standard bed of its box.
    `scaled_box(100)` is STANDARD_BOX."""
    s = _scale(n_discs)
    x0, _, y0, _ = STANDARD_BOX
    return (x0, x0 + 450.0 * s, y0, y0 + 250.0 * s)


def scaled_region(n_discs: int) -> tuple[float, float, float, float]:
    """The placement region for `scaled_standard_sizes(n_discs)`: `scaled_box` inset by 1 on
    each side, as AUTO 26 474 26 274 is inset from the standard box. `scaled_region(100)` is
    STANDARD_REGION."""
    x0, x1, y0, y1 = scaled_box(n_discs)
    return (x0 + 1.0, x1 - 1.0, y0 + 1.0, y1 - 1.0)
