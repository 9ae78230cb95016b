"""Wall geometry and the loading wall's settings, engine-neutral (SPEC 1).

Walls are one-sided segments with the bed on their left (BALL's DEFWALL: a point, an angle, a
length).
"""

import numpy as np

from crushbed.model import Scene


def segment_offsets(x: np.ndarray, p0: np.ndarray, p1: np.ndarray) -> np.ndarray:
    """Each point of `x` (N, 2) less its nearest point on the segment p0-p1, (N, 2): its
    length is the point's distance from the segment."""
    p0, e = np.asarray(p0, float), np.asarray(p1, float) - np.asarray(p0, float)
    length = float(np.hypot(*e))
    u = e / length
    rel = np.asarray(x, float).reshape(-1, 2) - p0
    return rel - np.clip(rel @ u, 0.0, length)[:, None] * u


def behind_segment(x: np.ndarray, p0: np.ndarray, p1: np.ndarray) -> np.ndarray:
    """Whether each point of `x` (N, 2) lies behind the wall p0-p1, on the side away from the
    bed (walls are one-sided, the bed on their left) within the wall's span, (N,): there its
    distance from the segment is how far it has gone through, not a gap."""
    p0 = np.asarray(p0, float)
    e = np.asarray(p1, float) - p0
    rel = np.asarray(x, float).reshape(-1, 2) - p0
    along = rel @ e
    side = e[0] * rel[:, 1] - e[1] * rel[:, 0]  # > 0: the bed's side
    return (side < 0) & (along >= 0) & (along <= e @ e)


def discs_outside(x: np.ndarray, segments: list[tuple[np.ndarray, np.ndarray]],
                  margin: float) -> int | None:
    """The first disc whose centre is more than `margin` outside the walls' bounding box (a disc
    thrown past the ends of every wall escapes both one-sided tests), or None."""
    if not segments:
        return None
    pts = np.array([p for seg in segments for p in seg]).reshape(-1, 2)
    lo, hi = pts.min(axis=0) - margin, pts.max(axis=0) + margin
    bad = np.flatnonzero(np.any((x < lo) | (x > hi), axis=1))
    return int(bad[0]) if len(bad) else None


def discs_behind_walls(x: np.ndarray, p0: np.ndarray, angle: np.ndarray,
                       length: np.ndarray) -> tuple[int, int] | None:
    """The first (disc, wall) whose centre has crossed a wall (walls are one-sided, the bed on
    their left), or None."""
    for k in range(len(p0)):
        u = np.array([np.cos(angle[k]), np.sin(angle[k])])
        rel = x - p0[k]
        s = rel @ u
        hgt = rel @ np.array([-u[1], u[0]])
        bad = np.flatnonzero((hgt < 0) & (s >= 0) & (s <= length[k]))
        if len(bad):
            return int(bad[0]), k
    return None


def platen_settings(scene: Scene, masses: np.ndarray, dampers: np.ndarray) -> dict:
    """How the loading wall is driven, for run.json (both engines)."""
    pl = scene.platen
    if pl.mode == "kinematic":
        return {"loading_mode": "kinematic",
                "loading_meaning": "walls move at their prescribed velocities"}
    k = scene.wall_index(pl.wall)
    return {
        "loading_mode": "spring",
        "loading_meaning": f"wall {pl.wall!r} is a platen pulled along its normal by a spring "
                           "whose far end moves at the prescribed velocity, with a dashpot to "
                           "ground",
        "platen_wall": pl.wall,
        "platen_stiffness": pl.stiffness,
        "platen_mass": float(masses[k]),
        "platen_damping_fraction_of_critical": pl.damping,
        "platen_dashpot": float(dampers[k]),
    }


def wall_normal_forces(forces: np.ndarray, segments: list[tuple[np.ndarray, np.ndarray]]
                       ) -> np.ndarray:
    """The force on each wall (`forces`, (W, 2)) along the wall's outward normal, + when the bed
    pushes the wall outwards (compressive), (W,)."""
    out = np.zeros(len(forces))
    for k, (p0, p1) in enumerate(segments):
        u = (p1 - p0) / np.linalg.norm(p1 - p0)
        out[k] = -(forces[k] @ np.array([-u[1], u[0]]))
    return out


def wall_midpoints(segments: list[tuple[np.ndarray, np.ndarray]]) -> np.ndarray:
    """Each wall's midpoint, (W, 2)."""
    return np.array([0.5 * (a + b) for a, b in segments]).reshape(-1, 2)


def roller_power(roller: dict) -> float:
    """The power a roller puts into the bed, -(F.v + torque * spin), from its state as an
    engine reports it (BallEngine.rollers: the bed's force fx, fy and moment on it, its
    velocity and spin), force*length/time."""
    return -(roller["fx"] * roller["vx"] + roller["fy"] * roller["vy"]
             + roller["torque"] * roller["spin"])
