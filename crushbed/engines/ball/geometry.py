"""Contact geometry of the ball kernel (thesis 3.1, subroutine FORD; SPEC 2): where two bodies
touch, along which normal, and how fast they move there.

Conventions (SPEC 2): for disc i in contact with body j, n is the unit vector from i's centre
towards the contact and t = (-n_y, n_x); vn and vt are the relative normal and tangential
velocities of j's material point at the contact against i's, vt = t . (v_j - v_i) - w_i R_i
- w_j R_j (a wall or roller: its point's velocity, and no spin term of its own). In a periodic
cell (cell_kernel) a pair is seen through the nearest image and its relative velocity includes
the cell's mean field E d between the two centres; in a box the kernel's `cell` is None, and
numba compiles the box's kernel without the cell's lines.

Each function takes the kernel's arrays and indices and returns scalars, so that LLVM inlines
it where it is used; the forces (step.py), the springs' energy (springs.py) and the cell's
servo measure a contact through the same lines.
"""

from __future__ import annotations

from crushbed.engines.ball import cell_kernel as ck
from crushbed.engines.ball import jit
from crushbed.engines.ball import roller_kernel as rk


@jit.helper
def branch(x, i, j, cell):
    """-> (dx, dy): the branch vector from disc i's centre to disc j's (nearest image; cell
    None in a box)."""
    dx = x[j, 0] - x[i, 0]
    dy = x[j, 1] - x[i, 1]
    if cell is not None:
        dx = ck.image(dx, cell[ck.LX], cell[ck.PX] != 0.0)
        dy = ck.image(dy, cell[ck.LY], cell[ck.PY] != 0.0)
    return dx, dy


@jit.helper
def effective_radius(ra, rb):
    """r_a r_b / (r_a + r_b): the radius of the contact of two discs (or a disc and a roller's
    rim) a contact law's Hertz-type formulas take; a flat wall's is the disc's own."""
    return ra * rb / (ra + rb)


@jit.helper
def pair_motion(v, w, r, i, j, cell, dx, dy, nx, ny):
    """-> (vn, vt) of disc j against disc i along the normal (nx, ny), branch (dx, dy)."""
    rvx = v[j, 0] - v[i, 0]
    rvy = v[j, 1] - v[i, 1]
    if cell is not None:  # the cell's mean field between the two centres
        rvx += cell[ck.EXX] * dx
        rvy += cell[ck.EYY] * dy
    vn = rvx * nx + rvy * ny
    vt = rvx * -ny + rvy * nx - w[i] * r[i] - w[j] * r[j]
    return vn, vt


@jit.helper
def wall_point(x, i, wp, k, ux, uy, length):
    """-> (s, height, qx, qy): disc i's centre along wall k (unit (ux, uy) from its point wp[k])
    and its signed distance along the inward normal (-uy, ux); q the wall's nearest point."""
    rx = x[i, 0] - wp[k, 0]
    ry = x[i, 1] - wp[k, 1]
    s = rx * ux + ry * uy
    height = -rx * uy + ry * ux
    sc = min(max(s, 0.0), length)
    return s, height, wp[k, 0] + sc * ux, wp[k, 1] + sc * uy


@jit.helper
def rim_point(x, i, rol, k):
    """-> (d2, dx, dy): disc i's centre from roller k's, and its square."""
    dx = x[i, 0] - rol[k, rk.CX]
    dy = x[i, 1] - rol[k, rk.CY]
    return dx * dx + dy * dy, dx, dy


@jit.helper
def body_motion(bvx, bvy, spin, ox, oy, qx, qy, vx, vy, wi, ri, nx, ny):
    """-> (px, py, vn, vt): the velocity of a rigid body's material point at q (the body moving
    at (bvx, bvy) and spinning about (ox, oy)), and its vn, vt against a disc of velocity
    (vx, vy), spin wi and radius ri."""
    px = bvx - spin * (qy - oy)
    py = bvy + spin * (qx - ox)
    rvx = px - vx
    rvy = py - vy
    return px, py, rvx * nx + rvy * ny, rvx * -ny + rvy * nx - wi * ri
