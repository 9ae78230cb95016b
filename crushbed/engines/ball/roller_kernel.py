"""The rollers in the ball kernel (model.Roller; thesis Ch. 7; docs/rollers.md).

A roller is a circle of radius R about a centre c that moves at v and spins at omega. A disc i
touches it when |x_i - c| < R + r_i: with n the unit vector from the disc's centre towards the
roller and q = c - R n the contact point on the roller's rim, the contact takes the walls' law
(the scene's contact law, forces.body_forces) on the relative velocity of
the rim's material point, v + omega x (q - c), against the disc. Its forces go to the roller as
a wall's go to the wall; a roller's free parts (translation, rotation) then move under them.

`rol` (K, SIZE) is the rollers' state, laid out by the indices below; `rol_out` (K, OUT) what
the kernel reports: the bed's force and moment on each roller at the last step, and the work
each roller has done on the bed, summed.

numba's cache of the kernels is kept in a folder named by every kernel file's contents
(crushbed.cache), so an edit here compiles the kernels anew: nothing to touch or clear.
"""

from __future__ import annotations

import numpy as np

CX, CY, R, VX, VY, SPIN = 0, 1, 2, 3, 4, 5
KN, KS, MU, COH = 6, 7, 8, 9
FREE_MOVE, FREE_TURN = 10, 11  # 1.0: that part of its motion is free (model.Roller)
MASS, INERTIA = 12, 13
FX, FY, TORQUE = 14, 15, 16  # the prescribed force and moment on its free parts
ANGLE = 17  # how far it has turned, rad
SIZE = 18

# rol_out's columns
OUT_FX, OUT_FY, OUT_TORQUE, OUT_WORK = 0, 1, 2, 3
OUT = 4


def empty() -> tuple[np.ndarray, np.ndarray]:
    """(rol, rol_out) of a scene without rollers."""
    return np.zeros((0, SIZE)), np.zeros((0, OUT))
