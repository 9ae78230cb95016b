"""Checks that stop a run going unphysical, the same for every engine (docs/architecture.md).

The engines stop themselves on what only they can see at every step (a NaN, a disc through a
wall, an overlap past the limit: SimulationError kinds "nan", "escape", "overlap"). The run loop
adds these checks, which need the whole run's view. Each gets the scene's constants when it is
made and the `State` at each stop, never the Simulation:

- `EscapeCheck` ("escape"): a disc thrown more than four largest radii past the walls' bounding
  box (past the ends of every wall, where the one-sided wall tests cannot see it).
- `EnergyCheck` ("energy"): the kinetic energy exceeds `factor` times the energy put in so far:
  the initial kinetic energy, the work the walls did on the bed (from the force at the end of
  each stretch, quasi-static), gravity's work, and what a wall can give a disc it strikes (each
  disc at twice the fastest wall speed seen). A dissipative bed cannot exceed that; an explicit
  integrator above its stable step does, exponentially.
- `WallForceCheck` ("wall_force"): a wall carries more than its contacts could with every one of
  them compressed by a full radius (sum of k_n R over its contacts). A soft contact cannot; a
  rigid solver's position correction in a jammed bed can. It reads the contacts, so it runs on
  its own trigger (breakage checks, where the contacts are read anyway, or samples when nothing
  breaks).

A rigid solver driven kinematically into a jammed bed is not stopped but flagged (a warning in
run.json, see crushbed.engines.pymunk), since that mode is the thesis's and right before jamming.
"""

from __future__ import annotations

import math

import numpy as np

from crushbed.errors import SimulationError
from crushbed.model import Scene, disc_masses
from crushbed.physics.contact_laws import law_named
from crushbed.physics.walls import discs_outside, wall_midpoints
from crushbed.sim.operations import Check
from crushbed.sim.state import State
from crushbed.sim.triggers import Trigger

KINDS = {
    "nan": "a position or velocity became NaN or infinite",
    "escape": "a disc passed through a wall",
    "overlap": "an overlap passed the limit (engine option overlap_limit)",
    "energy": "kinetic energy above what the walls and gravity put in (an unstable step)",
    "wall_force": "a wall force above what its contacts could carry at full-radius overlap",
    "step": "the timestep passed the stable limit",
    "options": "engine options that do not fit the run",
}


class EscapeCheck(Check):
    """A disc far outside the walls' bounding box (kind "escape"); at every stop."""

    needs = frozenset({"discs", "walls"})

    def check(self, state: State) -> None:
        d = state.discs
        out = discs_outside(d["x"], state.walls, 4.0 * float(d["r"].max()))
        if out is not None:
            raise SimulationError(
                f"disc {out} left the box (at x = {d['x'][out].round(3).tolist()}), past the "
                "ends of the walls", "escape")


class EnergyCheck(Check):
    """Kinetic energy against the energy put in (kind "energy"); at every stop.

    Args:
        scene: gives the materials (disc masses) and gravity.
        factor: allowed ratio of kinetic energy to the energy put in.
        floor: energy below which nothing is judged (noise of a bed at rest).
    """

    needs = frozenset({"discs", "walls", "wall_forces", "cell", "rollers"})

    def __init__(self, scene: Scene, factor: float = 10.0, floor: float = 1e-12) -> None:
        super().__init__(None)
        self.cell_speed = 0.0  # the fastest the periodic cell's strain has moved an image
        self.materials = scene.materials
        self.gravity = np.asarray(scene.gravity, dtype=float)
        self.factor = factor
        self.floor = floor
        self.work_in = 0.0
        self.ke0: float | None = None
        self.x0: np.ndarray | None = None
        self.wall_mid: np.ndarray | None = None
        self.wall_speed = 0.0

    def start(self, state: State) -> None:
        if self.ke0 is not None:  # a later run() call continues the same budget
            return
        d = state.discs
        self._anchor(d)
        # translation and rotation (a disc's moment of inertia m r^2 / 2)
        self.ke0 = float(0.5 * np.sum(self._m * np.sum(d["v"] ** 2, axis=1))
                         + 0.25 * np.sum(self._m * d["r"] ** 2 * d["w"] ** 2))
        self.wall_mid = wall_midpoints(state.walls)

    def _anchor(self, d: dict) -> None:
        self.x0 = d["x"].copy()
        self._m = disc_masses(self.materials, d["r"], d["material"])

    def bed_changed(self, state: State, before: dict) -> None:
        """Bank gravity's work on the discs as they were, and re-anchor on the new set."""
        self.work_in += self._gravity_work(before["x"])
        self._anchor(state.discs)

    def _gravity_work(self, x: np.ndarray) -> float:
        if not np.any(self.gravity != 0) or self.x0 is None or len(x) != len(self.x0):
            return 0.0
        return float(np.sum(self._m * ((x - self.x0) @ self.gravity)))

    def check(self, state: State) -> None:
        forces = state.wall_forces
        mid = wall_midpoints(state.walls)
        # work done on the bed by the walls over the stretch: the bed's force on each wall,
        # against the wall's displacement (from the stretch's last forces: quasi-static)
        self.work_in += max(0.0, float(-np.sum(forces * (mid - self.wall_mid))))
        if state.elapsed > 0:
            speed = (np.hypot(*(mid - self.wall_mid).T) / state.elapsed if len(mid)
                     else np.zeros(0))
            self.wall_speed = max(self.wall_speed, float(np.max(speed, initial=0.0)))
        self.wall_mid = mid
        # a periodic cell's strain works on the springs (its sum since the start), and moves
        # the images of a disc as fast as the strain rate times the cell's side
        cell = state.cell
        cell_work = max(0.0, cell["work"]) if cell else 0.0
        if cell:
            self.cell_speed = max(self.cell_speed, abs(cell["exx"]) * cell["lx"],
                                  abs(cell["eyy"]) * cell["ly"])
        # a roller's work on the bed (summed by the engine), and its rim's speed for impacts
        rollers = state.rollers
        roller_work = sum(max(0.0, ro["work"]) for ro in rollers)
        for ro in rollers:
            self.wall_speed = max(self.wall_speed, math.hypot(ro["vx"], ro["vy"])
                                  + abs(ro["spin"]) * ro["radius"])
        impacts = 0.5 * float(np.sum(self._m)) * (
            (2.0 * self.wall_speed) ** 2 + self.cell_speed ** 2)
        budget = (self.ke0 + self.work_in + impacts + cell_work + roller_work
                  + max(0.0, self._gravity_work(state.discs["x"])))
        ke = state.report.kinetic_energy
        if ke > self.floor and ke > self.factor * max(budget, self.floor):
            raise SimulationError(
                f"energy growth: kinetic energy {ke:.3g} is {ke / max(budget, 1e-300):.3g} times "
                f"what the walls, rollers, cell and gravity put in ({budget:.3g}): the step is "
                "above the stable limit for these discs (a smaller FRAC or dt), or the bed is "
                "driven faster than it can respond", "energy")


class WallForceCheck(Check):
    """A wall force above what its contacts could carry (kind "wall_force").

    Args:
        scene: gives the disc and wall stiffnesses and the wall names.
        trigger: when to judge (it reads the contacts).
    """

    needs = frozenset({"discs", "contacts", "walls", "wall_forces"})

    def __init__(self, scene: Scene, trigger: Trigger | int) -> None:
        super().__init__(trigger)
        self.law = law_named(scene.contact_law)
        self.disc_rows = self.law.rows(scene.materials, range(len(scene.materials)))
        self.wall_rows = self.law.rows(scene.materials, [w.material for w in scene.walls])
        self.names = [w.name for w in scene.walls]

    def check(self, state: State) -> None:
        c = state.contacts
        if not (len(c) and np.any(c.is_wall)):
            return
        d = state.discs
        wc = c.select(c.is_wall & (c.wall < len(self.names)))  # walls, not rollers
        if len(wc) == 0:
            return
        r = d["r"][wc.disc]
        full = self.law.normal_force(self.disc_rows[d["material"]][wc.disc],
                                     self.wall_rows[wc.wall], r, r)
        cap = np.bincount(wc.wall, weights=full, minlength=len(state.wall_forces))
        normal = state.wall_normal_forces
        over = np.flatnonzero(normal > cap * (1 + 1e-9))
        if len(over):
            k = int(over[0])
            raise SimulationError(
                f"wall {self.names[k]!r} carries {normal[k]:.3g}, more than its "
                f"{int(np.sum(wc.wall == k))} contacts could at full-radius overlap "
                f"({cap[k]:.3g}): the force is a solver artefact (a rigid bed driven "
                "kinematically, or an unstable step)", "wall_force")
