"""Geometry in a periodic cell, for the code outside the kernel (thesis Ch. 7, Fig. 7.1).

The kernel sees a contact through the nearest image of the other disc
(crushbed.engines.ball.cell_kernel). Here the same for numpy code: the nearest image of a
separation, positions wrapped into the primary cell, and the images ("ghosts") of the discs
near a periodic side, so that a search written for a box finds the pairs that touch across
a side too.
"""

from __future__ import annotations

import numpy as np

from crushbed.model import Cell


def sides(cell: Cell) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(lower corner (2,), lengths (2,), periodic (2,) bool) of the primary cell."""
    return (np.array([cell.x0, cell.y0]), np.array([cell.x1 - cell.x0, cell.y1 - cell.y0]),
            np.array([cell.x_periodic, cell.y_periodic]))


def geometry(cell: dict) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(lower corner, lengths, periodic) of the cell as an engine reports it now
    (BallEngine.cell(): it moves as the cell strains)."""
    return (np.array([cell["x0"], cell["y0"]]), np.array([cell["lx"], cell["ly"]]),
            np.array([bool(cell["px"]), bool(cell["py"])]))


def with_ghosts(x: np.ndarray, r: np.ndarray, cell: dict | None,
                margin: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The discs and, in a periodic cell, the images of those within `margin` of a side
    after them: (positions, radii, the disc each row is, itself for the first N)."""
    x = np.asarray(x, dtype=float).reshape(-1, 2)
    r = np.asarray(r, dtype=float).reshape(-1)
    own = np.arange(len(r))
    if cell is None:
        return x, r, own
    gx, of = ghosts(x, *geometry(cell), margin)
    return np.concatenate([x, gx]), np.concatenate([r, r[of]]), np.concatenate([own, of])


def nearest_image(d: np.ndarray, lengths: np.ndarray, periodic: np.ndarray) -> np.ndarray:
    """Separations d (..., 2) replaced by their nearest images along the periodic sides."""
    d = np.array(d, dtype=float)
    shift = lengths * np.floor(d / lengths + 0.5)
    return d - np.where(periodic, shift, 0.0)


def wrap(x: np.ndarray, lower: np.ndarray, lengths: np.ndarray,
         periodic: np.ndarray) -> np.ndarray:
    """Positions (N, 2) brought into the primary cell along its periodic sides."""
    x = np.array(x, dtype=float)
    inside = lower + np.mod(x - lower, lengths)
    return np.where(periodic, inside, x)


def ghosts(x: np.ndarray, lower: np.ndarray, lengths: np.ndarray, periodic: np.ndarray,
           margin: float) -> tuple[np.ndarray, np.ndarray]:
    """The images of the discs within `margin` of a periodic side, shifted across it (and the
    corner images, across both): (positions (G, 2), the disc each is an image of (G,))."""
    x = np.asarray(x, dtype=float)
    out, of = [], []
    for sx in (-1, 0, 1):
        for sy in (-1, 0, 1):
            if (sx, sy) == (0, 0) or (sx and not periodic[0]) or (sy and not periodic[1]):
                continue
            keep = np.ones(len(x), bool)
            for axis, s in ((0, sx), (1, sy)):
                if s == 1:  # near the lower side: its image lies beyond the upper one
                    keep &= x[:, axis] < lower[axis] + margin
                elif s == -1:
                    keep &= x[:, axis] >= lower[axis] + lengths[axis] - margin
            idx = np.flatnonzero(keep)
            out.append(x[idx] + np.array([sx, sy]) * lengths)
            of.append(idx)
    if not out:
        return np.zeros((0, 2)), np.zeros(0, np.int64)
    return np.concatenate(out), np.concatenate(of).astype(np.int64)
