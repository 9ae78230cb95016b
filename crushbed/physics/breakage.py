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

FRAGMENT_AREA_FRACTION = 13.0 / 18.0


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


def fines_area(r: np.ndarray) -> np.ndarray:
    """Area lost to fines per broken parent, pi R^2 * 5/18 (thesis 4.3: the 28 % not kept)."""
    r = np.asarray(r, dtype=float)
    return np.pi * r**2 * (5.0 / 18.0)


def surviving_order(n: int, parents: np.ndarray) -> np.ndarray:
    """Indices of the discs that survive a replacement, in their new order."""
    keep = np.ones(n, dtype=bool)
    keep[np.asarray(parents, dtype=np.int64)] = False
    return np.flatnonzero(keep)
