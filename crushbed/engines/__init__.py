"""The engine protocol and the registry of engines (ARCHITECTURE 5).

An engine owns the discs' motion and the contact forces; everything else (stress, failure,
breakage geometry, triggers, outputs) is shared and lives outside. The run loop talks to an
engine only through this protocol, so that "ball" (the reference BALL law) and "pymunk" are
interchangeable.

Disc order: `replace_discs` removes the parents and appends the fragments after the surviving
discs, which keep their relative order (`surviving_order`). Everyone that keeps per-disc arrays
(the run loop's strengths, ids, flags) applies the same rule.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol

import numpy as np

from crushbed.errors import SceneError
from crushbed.model import Scene
from crushbed.physics.contacts import Contacts


@dataclass
class StepReport:
    """What an engine saw while advancing.

    Attributes:
        max_overlap: the largest overlap / smaller radius at the last step.
        kinetic_energy: translational + rotational, at the last step.
        rebuilds: neighbour-list rebuilds during the advance.
    """

    max_overlap: float
    kinetic_energy: float
    rebuilds: int = 0


class Engine(Protocol):
    """What the run loop needs from an engine.

    All positions are in the scene's length unit, forces in its force unit.
    """

    name: str

    @property
    def dt(self) -> float:
        """Length of one cycle, time."""

    @property
    def n(self) -> int:
        """Number of discs."""

    def step(self, cycles: int) -> StepReport:
        """Advance `cycles` cycles; raise SimulationError if the state goes unphysical."""

    def discs(self) -> dict[str, np.ndarray]:
        """Current disc state: x (N,2), r (N,), v (N,2), w (N,), material (N,)."""

    def contacts(self) -> Contacts:
        """Contact records (SPEC 4) at the last computed forces."""

    def wall_forces(self) -> np.ndarray:
        """Force the bed exerts on each wall at the last step, shape (W, 2)."""

    def wall_segments(self) -> list[tuple[np.ndarray, np.ndarray]]:
        """Current end points of each wall."""

    def set_wall_motion(self, wall: int, velocity: np.ndarray, spin: float) -> None:
        """Prescribe a wall's velocity (length/time) and spin (rad/time)."""

    def replace_discs(self, parents: np.ndarray, x: np.ndarray, r: np.ndarray, v: np.ndarray,
                      w: np.ndarray, material: np.ndarray) -> None:
        """Remove discs `parents` and append new ones (between steps only)."""

    def get_state(self) -> dict[str, np.ndarray]:
        """Everything needed to continue bit for bit, as plain arrays."""

    def set_state(self, state: dict[str, np.ndarray]) -> None:
        """Restore what get_state returned."""

    def settings(self) -> dict:
        """Every parameter actually used, for run.json."""

    def portable_state(self) -> dict[str, np.ndarray]:
        """The state any engine can start from (PORTABLE keys): discs and walls, no contacts."""

    def load_portable(self, state: dict[str, np.ndarray]) -> None:
        """Start from another engine's portable_state (contact histories start empty)."""


# Keys of Engine.portable_state: x (N,2), r, v (N,2), w, mat (N,); wall_p0 (W,2), wall_angle
# (W,) radians, wall_velocity (W,2), wall_spin (W,).
PORTABLE = ("x", "r", "v", "w", "mat", "wall_p0", "wall_angle", "wall_velocity", "wall_spin")


def engine_options(scene: Scene, name: str, known: dict | None = None) -> dict:
    """The options engine `name` reads: the scene's flat [engine] values, overridden by its own
    [engine.<name>] table (the other engines' tables are theirs). With `known` (option ->
    meaning), an unknown option is a SceneError that lists the known ones."""
    opts = {k: v for k, v in scene.engine_options.items() if not isinstance(v, dict)}
    opts.update(scene.engine_options.get(name, {}))
    unknown = set(opts) - set(known or opts)
    if unknown:
        raise SceneError(
            f"unknown {name} engine option(s) {sorted(unknown)}; known: {sorted(known)}"
        )
    return opts


def make_engine(scene: Scene, name: str | None = None) -> Engine:
    """Build the engine named `name` (default: the scene's) for `scene`."""
    name = name or scene.engine
    if name == "ball":
        from crushbed.engines.ball.engine import BallEngine

        return BallEngine(scene)
    if name == "pymunk":
        from crushbed.engines.pymunk import PymunkEngine

        return PymunkEngine(scene)
    raise SceneError(f"unknown engine {name!r}; choose one of: {', '.join(ENGINES)}")


ENGINES = ("ball", "pymunk")

#: Scene overrides that keep each engine's top-wall loading physical: a kinematic wall driving
#: pymunk's jammed rigid bed gives the solver's forces, not the material's (README,
#: docs/loading-modes.md), so the studies and the demo load pymunk through the spring platen.
PHYSICAL_LOADING = {"ball": {}, "pymunk": {"platen.mode": "spring"}}
