"""The rigid limit (issue 12 item 1): the soft-contact engine, stiffened, gives the rigid engine's
answer. benchmarks/rigid_limit.py measures it on the standard bed; this is the small scene whose
answer can be written down.

A column of N = 3 discs (R = 1) stands on the floor of a box 1e-4 R wider than a diameter on
each side (frictionless, so the side walls carry no load); the top wall is the spring platen
(K, mass M, its driver moving down). The compressed column buckles into the gap on the ball
engine (a zigzag of +-gap): a gap of 1e-2 R shortened it by 2e-4, more than its compression at
kn x1000; 1e-4 R by 1e-8. The driver travels D and stops; at rest the platen force is

    P = K (D - u),   u = C P   (u: the platen's travel, the column's compression),

C the column's compliance: its N + 1 contacts (floor, N - 1 between discs, platen) in series,
each of the two bodies' kn in series, kn / 2, so C = 2 (N + 1) / kn and

    P = K D / (1 + K C)   (ball),        P -> K D as kn grows (rigid: pymunk).

K = 1 / C at kn = 1e6 (x1) halves the force there (P = K D / 2); at kn x1000 the column takes
0.1 % of the travel. pymunk's rigid column shortens only by what its solver lets the contacts
overlap, collision_slop per contact: slop = 1e-4 R here (u <= 4e-4, 0.08 % of D; the engine's
default 1e-2 R would take 8 %, a rigid compliance of its own, which on the standard bed's ~10
contacts of a force chain is 0.1 length of the ~19 the driver travels after jamming). So ball at
kn x1000 must come within TOL = 0.5 % of pymunk (K C = 0.1 %, the slop's 0.08 % and what
settling leaves; measured 3e-5), and ball at kn x100 (K C = 1 %) and x1 (50 %) must not: the
tolerance separates the soft answers from the rigid one. Runs in about 2 s.
"""

from __future__ import annotations

import numpy as np
import pytest
from conftest import make_scene, material

from crushbed.engines import make_engine
from crushbed.model import LoadStep, Platen
from crushbed.scenes.generate import box_walls

N, R, KN1 = 3, 1.0, 1e6
C1 = 2.0 * (N + 1) / KN1  # the column's compliance at kn x1
K = 1.0 / C1
D, V = 0.5, 2.0  # the driver's travel and speed
SLOP = 1e-4
TOL = 5e-3
TOP = 2  # box_walls: bottom, right, top, left


def column_force(engine: str, factor: float) -> tuple[float, float]:
    """The top wall's force at rest and the platen's travel, kn = KN1 x factor."""
    walls = box_walls(-(1 + 1e-4) * R, (1 + 1e-4) * R, 0.0, 2.0 * N * R, 0)
    x = [[0.0, (2 * i + 1) * R] for i in range(N)]
    kn = KN1 * factor
    dt = None
    if engine == "pymunk":  # rigid: kn enters only its default step; pin it at kn x1's
        dt = 0.1 * 2.0 * np.sqrt(np.pi / KN1)
    scene = make_scene(x, [R] * N, walls=walls, materials=[material(kn=kn, friction=0.0)],
                       zeta=0.5, alpha=1.0, frac=0.1, dt=dt, top_wall="top",
                       platen=Platen("top", "spring", K, np.pi, 1.0),
                       loading=[LoadStep(0, "top", (0.0, -V))],
                       engine_options={"pymunk": {"collision_slop": SLOP}})
    eng = make_engine(scene, engine)
    eng.set_wall_motion(TOP, (0.0, -V), 0.0)
    n = round(D / (V * eng.dt))
    eng.step(n)
    eng.set_wall_motion(TOP, (0.0, 0.0), 0.0)
    eng.step(round(0.3 / eng.dt))  # ~50 periods of the slowest (platen) mode at kn x1
    travel = n * eng.dt * V
    assert travel == pytest.approx(D, rel=1e-3)
    u = 2.0 * N * R - eng.wall_segments()[TOP][0][1]
    return float(eng.wall_forces()[TOP][1]), float(u)


def test_a_stiffened_column_gives_the_rigid_engines_force():
    p_rigid, u_rigid = column_force("pymunk", 1)
    assert p_rigid == pytest.approx(K * D, rel=2e-3)  # rigid: the spring takes all the travel
    assert u_rigid == pytest.approx(0.0, abs=2 * (N + 1) * SLOP * R)
    for factor, expect_close in ((1000, True), (100, False), (1, False)):
        p, u = column_force("ball", factor)
        c = C1 / factor
        assert p == pytest.approx(K * D / (1.0 + K * c), rel=2e-3)  # the series law
        assert u == pytest.approx(c * p, rel=1e-2)  # the column's compression
        close = abs(p - p_rigid) / p_rigid < TOL
        assert close == expect_close, (factor, p, p_rigid)
