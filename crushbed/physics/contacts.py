"""Contact records as arrays (SPEC 4; thesis Appendix B.1-B.2, subroutines TEST and SORT).

Every engine produces its contacts as two raw lists, disc-disc pairs and disc-wall contacts,
and `build` turns them into the per-disc records that stress, failure and the figures read. A
disc-disc contact is listed under both discs: the second row has beta + 180 and the SAME sign of
Fs (TEST, revision of 10/28/86: the tangent flips with the normal). Unlike BALL's SORT, which kept
at most 7 contacts a disc (ICPP), every contact is kept.

Sign conventions: Fn > 0 is compressive. With n = (cos beta, sin beta) pointing from the disc's
centre to the contact point and t = (-sin beta, cos beta), the force the contact puts on the disc is

    F = -Fn n + Fs t,   i.e.   FX = -Fn cos(beta) - Fs sin(beta),  FY = -Fn sin(beta) + Fs cos(beta)
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from crushbed.physics.contact_laws import ContactLaw, effective_radius
from crushbed.physics.linear_law import LINEAR
from crushbed.physics.periodic import nearest_image


@dataclass(frozen=True)
class Contacts:
    """Per-disc contact records, M rows sorted by `disc` (SORT's order).

    Attributes:
        disc: index of the disc the row belongs to, shape (M,), int.
        other: index of the other disc, or -1 - k for wall k, shape (M,), int (k at or past
            the scene's W walls: roller k - W, whose contacts are a wall's).
        fn: normal force, compressive positive, shape (M,), force.
        fs: shear force along this disc's counter-clockwise tangent, shape (M,), force.
        beta: contact angle from +x, seen from this disc's centre, degrees in (-180, 180].
        point: contact point, shape (M, 2), length.
        indent: this disc's share of the overlap (overlap * k_other / (k_this + k_other)),
            shape (M,), length; the flat-spot size of the Hertz-like criterion uses it.
        n_discs: number of discs in the bed (rows refer to 0..n_discs-1).
    """

    disc: np.ndarray
    other: np.ndarray
    fn: np.ndarray
    fs: np.ndarray
    beta: np.ndarray
    point: np.ndarray
    indent: np.ndarray
    n_discs: int

    def __len__(self) -> int:
        return len(self.disc)

    @property
    def is_wall(self) -> np.ndarray:
        return self.other < 0

    @property
    def wall(self) -> np.ndarray:
        """Wall index of each row (-1 for disc-disc rows)."""
        return np.where(self.other < 0, -1 - self.other, -1)

    def force_on_disc(self) -> np.ndarray:
        """Force each contact puts on its disc, shape (M, 2)."""
        b = np.radians(self.beta)
        c, s = np.cos(b), np.sin(b)
        return np.stack([-self.fn * c - self.fs * s, -self.fn * s + self.fs * c], axis=1)

    def unique(self) -> np.ndarray:
        """Mask of rows that list each physical contact once (wall rows and disc < other)."""
        return (self.other < 0) | (self.disc < self.other)

    def lines(self, x: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The contacts as the force network draws them (thesis 5.2): each physical contact
        once (`unique()` rows), disc-disc from centre to centre, disc-wall (or roller) from the
        disc's centre to the contact point; a pair that meets across a periodic cell's side as
        two segments, each disc's centre to the contact point on its side (its own row), not
        a line across the bed.

        Args:
            x: disc centres, shape (N, 2).

        Returns:
            the rows drawn (mask (M,)), their segments (K, 2, 2) in row order, and which of
            them are half of a pair across a side (K,) bool.
        """
        x = np.asarray(x, float).reshape(-1, 2)
        if not len(self):
            return np.zeros(0, bool), np.zeros((0, 2, 2)), np.zeros(0, bool)
        pair = self.other >= 0
        start = x[self.disc]
        other = x[np.where(pair, self.other, 0)]
        # `build` puts each row's contact point on its own disc's side of a periodic cell: the
        # two rows of a pair across a side have points a cell's side apart (a lattice vector),
        # the two rows of any other pair the same point
        key = np.where(pair, self.disc * self.n_discs + self.other, -1)
        order = np.argsort(key, kind="stable")
        wanted = self.other * self.n_discs + self.disc
        twin = order[np.minimum(np.searchsorted(key[order], wanted), len(key) - 1)]
        across = pair & (key[twin] == wanted) & (
            np.hypot(*(self.point - self.point[twin]).T) > np.hypot(*(self.point - start).T))
        rows = self.unique() | across
        centre = (pair & ~across)[rows, None]
        end = np.where(centre, other[rows], self.point[rows])
        return rows, np.stack([start[rows], end], axis=1), across[rows]

    def resultants(self, r: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The resultant of each disc's contact forces (N, 2) and their moment about its
        centre (N,), + anticlockwise: r times the sum of the shear forces, as BALL's law
        turns a disc (the shear at the rim; the normal force through the centre). The forces
        are the records' (the ball engine's hold the springs, not the dashpots:
        docs/engines.md), so in a bed at rest these are what holds each disc, and in a moving
        one they leave out the contact damping.

        Args:
            r: disc radii (N,).
        """
        disc = self.disc.astype(np.int64)
        f = self.force_on_disc()
        total = [np.bincount(disc, weights=w, minlength=self.n_discs)
                 for w in (f[:, 0], f[:, 1], self.fs)]
        return np.stack(total[:2], axis=1), np.asarray(r, float).reshape(-1) * total[2]

    def of_disc(self, i: int) -> Contacts:
        """The records of disc i only (its SORT entry)."""
        return self.select(self.disc == i)

    def select(self, mask: np.ndarray) -> Contacts:
        return Contacts(
            self.disc[mask], self.other[mask], self.fn[mask], self.fs[mask], self.beta[mask],
            self.point[mask], self.indent[mask], self.n_discs,
        )

    @staticmethod
    def empty(n_discs: int) -> Contacts:
        z = np.zeros(0)
        zi = np.zeros(0, dtype=np.int64)
        return Contacts(zi, zi, z, z, z, np.zeros((0, 2)), z, n_discs)

    @staticmethod
    def from_table(beta, fn, fs, radius: float = 1.0) -> Contacts:
        """Records of one disc (index 0) from a table of beta (deg), Fn, Fs, as in Table 5.1.

        The contact points are put on the rim; the other body is unknown and marked as wall 0.
        """
        beta = np.asarray(beta, float)
        b = np.radians(beta)
        m = len(beta)
        return Contacts(
            np.zeros(m, np.int64), np.full(m, -1, np.int64), np.asarray(fn, float),
            np.asarray(fs, float), wrap_degrees(beta),
            radius * np.stack([np.cos(b), np.sin(b)], axis=1), np.zeros(m), 1,
        )


def wrap_degrees(a: np.ndarray) -> np.ndarray:
    """Angles wrapped to (-180, 180]."""
    a = np.mod(np.asarray(a, dtype=float) + 180.0, 360.0) - 180.0
    return np.where(a == -180.0, 180.0, a)


def wall_points(x: np.ndarray, disc: np.ndarray, wall: np.ndarray, p0: np.ndarray,
                angle: np.ndarray, length: np.ndarray) -> np.ndarray:
    """Where each disc touches each wall: its centre projected on the wall segment, (Q, 2).

    Args:
        x: disc centres (N, 2); disc, wall: the Q contacts' disc and wall indices;
        p0, angle (radians), length: each wall's start point (W, 2), direction and length (W,).
    """
    u = np.stack([np.cos(angle[wall]), np.sin(angle[wall])], axis=1)
    s = np.einsum("ij,ij->i", x[disc] - p0[wall], u)
    s = np.clip(s, 0.0, length[wall])
    return p0[wall] + s[:, None] * u


def rim_points(x: np.ndarray, centre: np.ndarray, radius: np.ndarray) -> np.ndarray:
    """Where discs at x (Q, 2) touch rollers of those centres (Q, 2) and radii (Q,): the rim
    on the line between the centres, (Q, 2)."""
    off = x - centre
    return centre + off * (radius / np.maximum(np.hypot(*off.T), 1e-300))[:, None]


def build(
    x: np.ndarray,
    r: np.ndarray,
    params: np.ndarray,
    pair_i: np.ndarray,
    pair_j: np.ndarray,
    pair_fn: np.ndarray,
    pair_fs: np.ndarray,
    wall_disc: np.ndarray,
    wall_index: np.ndarray,
    wall_fn: np.ndarray,
    wall_fs: np.ndarray,
    wall_point: np.ndarray,
    wall_params: np.ndarray,
    cell: tuple | None = None,
    law: ContactLaw = LINEAR,
) -> Contacts:
    """Per-disc records from an engine's raw contact lists (TEST + SORT).

    Args:
        x, r, params: disc centres (N, 2), radii (N,), the contact law's parameters (N, M):
            law.rows of the discs' materials.
        pair_i, pair_j, pair_fn, pair_fs: P touching disc pairs; Fs is along disc i's tangent.
        wall_disc, wall_index, wall_fn, wall_fs, wall_point: Q disc-wall contacts, the point
            where the disc touches the wall (Q, 2).
        wall_params: the law's parameters of each wall (W, M) (and roller, after the walls).
        cell: in a periodic cell, its (lower corner, lengths, periodic sides)
            (physics.periodic.sides): a pair is seen through the nearest image, and each disc's
            row has the contact point on its own side of the cell.
        law: the contact law, which says where the contact point is (its contact_share).
    """
    n = len(r)
    pi = np.asarray(pair_i, np.int64)
    pj = np.asarray(pair_j, np.int64)
    d = x[pj] - x[pi]
    if cell is not None:
        d = nearest_image(d, cell[1], cell[2])
    dist = np.hypot(d[:, 0], d[:, 1])
    beta_i = np.degrees(np.arctan2(d[:, 1], d[:, 0]))
    # TEST: the contact point divides the centre line in the ratio of the radii.
    point = x[pi] + d * (r[pi] / (r[pi] + r[pj]))[:, None]
    # disc j's row: the same point (in a periodic cell, its image on j's side)
    point_j = point if cell is None else x[pj] - d * (r[pj] / (r[pi] + r[pj]))[:, None]
    overlap = r[pi] + r[pj] - dist
    params = np.asarray(params, float).reshape(n, -1)
    share_i = law.contact_share(params[pi], params[pj], overlap,
                                effective_radius(r[pi], r[pj]))

    wd = np.asarray(wall_disc, np.int64)
    wi = np.asarray(wall_index, np.int64)
    wp = np.asarray(wall_point, float).reshape(-1, 2)
    dw = wp - x[wd]
    beta_w = np.degrees(np.arctan2(dw[:, 1], dw[:, 0]))
    overlap_w = r[wd] - np.hypot(dw[:, 0], dw[:, 1])
    wall_params = np.asarray(wall_params, float).reshape(-1, params.shape[1])
    share_w = law.contact_share(params[wd], wall_params[wi], overlap_w, r[wd]) if len(wi) \
        else np.zeros(0)

    disc = np.concatenate([pi, pj, wd])
    other = np.concatenate([pj, pi, -1 - wi])
    fn = np.concatenate([pair_fn, pair_fn, wall_fn]).astype(float)
    fs = np.concatenate([pair_fs, pair_fs, wall_fs]).astype(float)
    beta = wrap_degrees(np.concatenate([beta_i, beta_i + 180.0, beta_w]))
    pts = np.concatenate([point, point_j, wp]).reshape(-1, 2)
    indent = np.concatenate([overlap * share_i, overlap * (1 - share_i), overlap_w * share_w])
    order = np.argsort(disc, kind="stable")
    return Contacts(
        disc[order], other[order], fn[order], fs[order], beta[order], pts[order],
        indent[order], n,
    )


def overlapping_pairs(x: np.ndarray, r: np.ndarray, tol: float = 1e-9) -> np.ndarray:
    """Pairs of discs that overlap by more than `tol` times the smaller radius.

    Uses a uniform cell grid (cells one largest diameter wide), not all N^2 pairs.

    Returns:
        int array of shape (P, 2), rows (i, j) with i < j, sorted.
    """
    x = np.asarray(x, dtype=float).reshape(-1, 2)
    r = np.asarray(r, dtype=float).reshape(-1)
    n = len(r)
    if n < 2:
        return np.empty((0, 2), dtype=np.int64)
    cell = 2.0 * float(r.max())
    c = np.floor((x - x.min(axis=0)) / cell).astype(np.int64)
    ny = int(c[:, 1].max()) + 3
    key = (c[:, 0] + 1) * ny + (c[:, 1] + 1)
    order = np.argsort(key, kind="stable")
    sorted_key = key[order]
    found = []
    for dx in (-1, 0, 1):
        for dy in (-1, 0, 1):
            nk = key + dx * ny + dy
            first = np.searchsorted(sorted_key, nk, side="left")
            cnt = np.searchsorted(sorted_key, nk, side="right") - first
            total = int(cnt.sum())
            if total == 0:
                continue
            i = np.repeat(np.arange(n), cnt)
            offs = np.arange(total) - np.repeat(np.cumsum(cnt) - cnt, cnt)
            j = order[np.repeat(first, cnt) + offs]
            keep = j > i
            i, j = i[keep], j[keep]
            gap = np.hypot(*(x[j] - x[i]).T) - r[i] - r[j]
            bad = -gap > tol * np.minimum(r[i], r[j])
            found.append(np.stack([i[bad], j[bad]], axis=1))
    pairs = np.concatenate(found) if found else np.empty((0, 2), dtype=np.int64)
    return pairs[np.lexsort((pairs[:, 1], pairs[:, 0]))]


def overlapping_pairs_of(x: np.ndarray, r: np.ndarray, of: np.ndarray) -> np.ndarray:
    """The overlapping pairs (i < j, sorted; any overlap) that involve a disc of `of`
    (indices), found among the discs near them only (`_near`): a few discs' contacts in a
    large bed, as after a break."""
    x, r = np.asarray(x, float).reshape(-1, 2), np.asarray(r, float).reshape(-1)
    of = np.asarray(of, np.int64)
    near = _near(x, r, of)
    pairs = near[overlapping_pairs(x[near], r[near], tol=0.0)]
    inside = np.zeros(len(r), bool)
    inside[of] = True
    return pairs[inside[pairs[:, 0]] | inside[pairs[:, 1]]]


def _near(x: np.ndarray, r: np.ndarray, of: np.ndarray) -> np.ndarray:
    """The discs in the cells (one largest diameter wide) of the discs `of` and their
    neighbouring cells: every disc that can touch one of them (`of` included)."""
    if not len(of):
        return of
    cell = 2.0 * float(r.max())
    c = np.floor((x - x.min(axis=0)) / cell).astype(np.int64)
    ny = int(c[:, 1].max()) + 3
    key = (c[:, 0] + 1) * ny + (c[:, 1] + 1)
    wanted = (key[of][:, None] + (np.array([-1, 0, 1])[:, None] * ny
                                  + np.array([-1, 0, 1])[None, :]).reshape(1, -1)).reshape(-1)
    return np.flatnonzero(np.isin(key, wanted))
