"""The energy stored in the ball kernel's contact springs (the energy budget's spring term,
BallEngine._springs), measured as step.advance measures the contacts. Compiled per contact law
by step.kernels.
"""

from __future__ import annotations

import math

from crushbed.engines.ball import geometry as geo
from crushbed.engines.ball import jit, rolling
from crushbed.engines.ball import law as laws
from crushbed.engines.ball import roller_kernel as rk


def stored(law, d, springs, walls, rollers, cell, h, model, col):
    """The energy in the springs of the contacts the last step evaluated, as its steps' work
    telescopes: the law's stored energy of each contact's springs (pfn, pfs; bfn, bfs) at its
    overlap and sliding speed now (through the nearest images, with the cell's mean field, in a
    periodic cell; cell, rollers None: none), and an EPSD2 rolling spring's (pmr, bmr; model,
    col: Settings.rolling, roll_col) at its relative spin now. Pairs in the list's order, then
    body by body, disc by disc."""
    total = 0.0
    x = d.x
    r = d.r
    for p in range(springs.pi.shape[0]):
        fn = springs.pfn[p]
        fs = springs.pfs[p]
        if fn == 0.0 and fs == 0.0:
            continue
        i = springs.pi[p]
        j = springs.pj[p]
        dx, dy = geo.branch(x, i, j, cell)
        dist = math.sqrt(dx * dx + dy * dy)
        if dist == 0.0:
            continue
        vn, vt = geo.pair_motion(d.v, d.w, r, i, j, cell, dx, dy, dx / dist, dy / dist)
        reff = geo.effective_radius(r[i], r[j])
        total += laws.stored(law, d.params, i, d.params, j, fn, fs, r[i] + r[j] - dist, reff,
                             vt, h)
        if model == rolling.EPSD2:
            total += _rolling(law, model, col, d.params, i, d.params, j, springs.pmr[p],
                              r[i] + r[j] - dist, reff, d.w[i] - d.w[j], h)
    nw = walls.point.shape[0]
    for k in range(nw):
        ux = math.cos(walls.angle[k])
        uy = math.sin(walls.angle[k])
        for i in range(x.shape[0]):
            fn = springs.bfn[i, k]
            fs = springs.bfs[i, k]
            if fn == 0.0 and fs == 0.0:
                continue
            _, _, qx, qy = geo.wall_point(x, i, walls.point, k, ux, uy, walls.length[k])
            ddx = qx - x[i, 0]
            ddy = qy - x[i, 1]
            dist = math.sqrt(ddx * ddx + ddy * ddy)
            if dist == 0.0:
                continue
            _, _, _, vt = geo.body_motion(
                walls.vel[k, 0], walls.vel[k, 1], walls.spin[k], walls.point[k, 0],
                walls.point[k, 1], qx, qy, d.v[i, 0], d.v[i, 1], d.w[i], r[i], ddx / dist,
                ddy / dist)
            total += laws.stored(law, d.params, i, walls.params, k, fn, fs, r[i] - dist, r[i],
                                 vt, h)
            if model == rolling.EPSD2:
                total += _rolling(law, model, col, d.params, i, walls.params, k,
                                  springs.bmr[i, k], r[i] - dist, r[i], d.w[i] - walls.spin[k],
                                  h)
    if rollers is None:
        return total
    rol = rollers.state
    for kr in range(rol.shape[0]):
        for i in range(x.shape[0]):
            fn = springs.bfn[i, nw + kr]
            fs = springs.bfs[i, nw + kr]
            if fn == 0.0 and fs == 0.0:
                continue
            _, dx, dy = geo.rim_point(x, i, rol, kr)
            dist = math.sqrt(dx * dx + dy * dy)
            if dist == 0.0:
                continue
            nx = -dx / dist
            ny = -dy / dist
            rad = rol[kr, rk.R]
            qx = rol[kr, rk.CX] - rad * nx
            qy = rol[kr, rk.CY] - rad * ny
            _, _, _, vt = geo.body_motion(rol[kr, rk.VX], rol[kr, rk.VY], rol[kr, rk.SPIN],
                                          rol[kr, rk.CX], rol[kr, rk.CY], qx, qy, d.v[i, 0],
                                          d.v[i, 1], d.w[i], r[i], nx, ny)
            reff = geo.effective_radius(r[i], rad)
            total += laws.stored(law, d.params, i, rollers.params, kr, fn, fs,
                                 rad + r[i] - dist, reff, vt, h)
            if model == rolling.EPSD2:
                total += _rolling(law, model, col, d.params, i, rollers.params, kr,
                                  springs.bmr[i, nw + kr], rad + r[i] - dist, reff,
                                  d.w[i] - rol[kr, rk.SPIN], h)
    return total


@jit.law_part  # takes the law
def _rolling(law, model, col, pa, a, pb, b, m, overlap, reff, w_rel, h):
    """An EPSD2 rolling spring's energy (rolling.stored) at the law's normal stiffness."""
    if m == 0.0:
        return 0.0
    return rolling.stored(model, col, pa, a, pb, b, m,
                          laws.normal_stiffness(law, pa, a, pb, b, overlap, reff), reff, w_rel, h)
