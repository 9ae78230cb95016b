"""The micro-scenes' scenes: a few discs whose behaviour is known in closed form (thesis 5.3,
5.7), built with `crushbed.scenes.builder.SceneBuilder`.

* `three_discs_scene` (thesis 5.3, Fig. 5.7): two discs on the floor, a third in the notch on
  top, a spring platen resting on it; it stands under load only with friction above MU_CRIT.
* `watermelon_seed_scene` (thesis 5.7, Fig. 5.16): a smooth column of three discs whose middle
  disc is offset sideways, squeezed out by a spring platen; SEED holds its values.

crushbed.studies.microscenes runs them (press, crush_three_discs, squeeze_seed), compares them
with a rigid-body model (seed_model) and draws the thesis's figures.

Units are the scenes' own (the thesis's are none): disc radius R = 1, areal density 1, the
driver moving at 1 length per time unit; forces are in the matching force unit.
"""

from __future__ import annotations

import math
from types import MappingProxyType

from crushbed.model import Scene
from crushbed.scenes.builder import SceneBuilder

__all__ = [
    "MU_CRIT",
    "S3",
    "SEED",
    "SEED_TOP",
    "THREE_DISCS_TOP",
    "three_discs_scene",
    "watermelon_seed_scene",
]

S3 = math.sqrt(3.0)
#: Friction the three-disc structure of Fig. 5.7 needs to stand: tan 15 deg = 2 - sqrt 3 = 0.268.
MU_CRIT = math.tan(math.radians(15.0))
#: The watermelon seed of Fig. 5.16: radius, B's initial offset, platen spring and mass, driver
#: speed.
SEED = MappingProxyType({"R": 1.0, "e0": 0.1, "K": 1e4, "M": 1.0, "v": 1.0})

#: Index of the platen among the walls of `three_discs_scene` and of `watermelon_seed_scene`.
THREE_DISCS_TOP = 1
SEED_TOP = 2


def _micro(name: str, kn: float, friction: float) -> SceneBuilder:
    """A micro-scene's settings: material "disc" (kn = ks = `kn`, Coulomb `friction`, no
    cohesion, unit density), no gravity, no global damping, contact damping 0.3 of critical,
    step 0.1 of the critical one, no velocity cap, no breakage; the platen's wall "top" is the
    top wall."""
    return (
        SceneBuilder(name)
        .material("disc", kn, friction=friction, cohesion=0.0, density=1.0)
        .timestep(frac=0.1)
        .damping(global_=0.0, contact=0.3)
        .no_breakage()
        .velocity_cap(0.0)
        .gravity(0.0, 0.0)
        .top_wall("top")
    )


# ---------------------------------------------------------------- thesis 5.3, Fig. 5.7


def three_discs_scene(friction: float = 1.0, top_friction: float | None = None,
                      K: float = 2e3, kn: float = 1e6) -> Scene:
    """The scene of thesis 5.3, Fig. 5.7(a): a structure that stands only with friction.

    Two discs of R = 1 touching on the floor at (-1, 1) and (1, 1), a third in the notch on top
    at (0, 1 + sqrt 3) (the centres an equilateral triangle), and a spring platen (the wall
    "top", index 1: stiffness K, mass 0 = the bed's, critically damped) resting on the top disc.
    No side walls. Material 0 (kn = ks = `kn`, Coulomb `friction`) is the discs' and the walls';
    with `top_friction` the top disc gets its own material 1 with that friction (a pair takes
    the smaller of its two).
    """
    R = 1.0
    b = _micro("three_discs", kn, friction)
    top = "disc"
    if top_friction is not None:
        top = "top_disc"
        b.material(top, kn, friction=top_friction, cohesion=0.0, density=1.0)
    return (
        b.floor(0.0, -50.0, 50.0, material="disc")
        .ceiling(R * (2 + S3), -50.0, 50.0, material="disc")
        .bed([[-R, R], [R, R], [0.0, R * (1 + S3)]], [R] * 3, material=["disc", "disc", top])
        .platen(wall="top", mode="spring", stiffness=K, mass=0.0, damping=1.0)
        .build()
    )


# ---------------------------------------------------------------- thesis 5.7, Fig. 5.16


def watermelon_seed_scene(R: float = SEED["R"], e0: float = SEED["e0"], K: float = SEED["K"],
                          M: float = SEED["M"], kn: float = 1e6) -> Scene:
    """The scene of thesis 5.7, Fig. 5.16: a disc squeezed out of a column.

    Three smooth discs of radius R (areal density 1, kn = ks = `kn`): A in the corner of the
    floor and a left wall at (0, R), C above it against the same wall at (0, R + q0), and B
    between them offset e0 to the right, touching both: (e0, R + q0 / 2) with
    q0 = 2 sqrt(4 R^2 - e0^2). Walls: "floor" (from x = -R), "left" (x = -R) and the platen
    "top" (index 2; a spring of stiffness K, mass M, critically damped) resting on C. Gravity 0.
    """
    q0 = 2 * math.sqrt(4 * R * R - e0 * e0)
    top = 2 * R + q0
    return (
        _micro("watermelon_seed", kn, 0.0)
        .wall("floor", (-R, 0.0), 0.0, 100.0)
        .wall("left", (-R, top + 5), 270.0, top + 5)
        .ceiling(top, -3 * R, 3 * R)
        .bed([[0.0, R], [e0, R + q0 / 2], [0.0, R + q0]], [R] * 3)
        .platen(wall="top", mode="spring", stiffness=K, mass=M, damping=1.0)
        .build()
    )
