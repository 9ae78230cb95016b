"""Shared fixtures: small scenes built in code, and the engine parameter.

Every physics test that the engines share takes the `engine` fixture, so it runs on each
registered engine (ARCHITECTURE 9).
"""

from __future__ import annotations

import numpy as np
import pytest

from crushbed.engines import ENGINES
from crushbed.model import Bed, Breakage, Damping, Material, Scene, Timestep, Wall


@pytest.fixture(params=list(ENGINES))
def engine(request) -> str:
    return request.param


def material(kn=1e6, ks=None, friction=0.5, cohesion=0.0, density=1.0, name="disc"):
    return Material(name, kn, kn if ks is None else ks, friction, cohesion, density)


def make_scene(x, r, v=None, w=None, walls=(), materials=None, zeta=0.0, alpha=0.0,
               frac=0.05, dt=None, vcap=0.0, gravity=(0.0, 0.0), breakage=None,
               **kw) -> Scene:
    """A scene with discs of material 0 and walls of the last material."""
    materials = materials or [material()]
    bed = Bed(x=np.asarray(x, float), r=np.asarray(r, float), material=0, v=v, w=w)
    top = kw.pop("top_wall", walls[0].name if walls else "top")
    return Scene(
        name="test", bed=bed, walls=list(walls), materials=list(materials),
        timestep=Timestep(frac=frac, dt=dt), damping=Damping(alpha, zeta),
        breakage=breakage or Breakage(enabled=False), velocity_cap=vcap, gravity=gravity,
        top_wall=top, **kw,
    )


def run_until_apart(eng, max_cycles=20000):
    """Step one cycle at a time until the bodies have touched and parted; return the number of
    cycles in which a contact carried a force."""
    loaded = 0
    started = False
    for _ in range(max_cycles):
        eng.step(1)
        c = eng.contacts()
        loaded += bool(len(c) and np.any(c.fn > 0))
        started |= len(c) > 0
        if started and len(c) == 0:
            return loaded
    raise AssertionError("the bodies never separated")


def floor(y=0.0, x0=-100.0, length=200.0, mat=0, name="floor") -> Wall:
    """A wall along y = const with the bed above it."""
    return Wall(name, np.array([x0, y]), 0.0, length, mat)


def ceiling(y, x1=100.0, length=200.0, mat=0, name="ceiling") -> Wall:
    """A wall along y = const with the bed below it (runs from x1 towards -x)."""
    return Wall(name, np.array([x1, y]), 180.0, length, mat)
