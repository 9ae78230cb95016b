"""Detectors that stop a run going unphysical, the same for every engine (ARCHITECTURE 12).

The engines stop themselves on what only they can see at every step (a NaN, a disc through a
wall, an overlap past the limit: SimulationError kinds "nan", "escape", "overlap"). The run loop
adds, after every stretch of cycles it asks for, the checks that need the whole run's view:

- "energy": the kinetic energy exceeds `energy_factor` times the energy put in so far: the
  initial kinetic energy, the work the walls did on the bed (from the force at the end of each
  stretch, quasi-static), gravity's work, and what a wall can give a disc it strikes (each disc
  at twice the fastest wall speed seen). A dissipative bed cannot exceed that; an explicit
  integrator above its stable step does, exponentially.
- "wall_force": a wall carries more than its contacts could with every one of them compressed
  by a full radius (sum of k_n R over its contacts). A soft contact cannot; a rigid solver's
  position correction in a jammed bed can.

A rigid solver driven kinematically into a jammed bed is not stopped but flagged (a warning in
run.json, see crushbed.engines.pymunk), since that mode is the thesis's and right before jamming.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from crushbed.errors import SimulationError
from crushbed.model import disc_masses
from crushbed.physics.walls import discs_outside

KINDS = {
    "nan": "a position or velocity became NaN or infinite",
    "escape": "a disc passed through a wall",
    "overlap": "an overlap passed the limit (engine option overlap_limit)",
    "energy": "kinetic energy above what the walls and gravity put in (an unstable step)",
    "wall_force": "a wall force above what its contacts could carry at full-radius overlap",
    "step": "the timestep passed the stable limit",
    "options": "engine options that do not fit the run",
}


@dataclass
class Detectors:
    """The run-level checks of one Simulation.

    Args:
        energy_factor: allowed ratio of kinetic energy to the energy put in.
        energy_floor: energy below which nothing is judged (noise of a bed at rest).
    """

    energy_factor: float = 10.0
    energy_floor: float = 1e-12
    work_in: float = 0.0
    ke0: float | None = None
    x0: np.ndarray | None = None
    wall_mid: np.ndarray | None = None
    wall_speed: float = 0.0

    def start(self, sim) -> None:
        d = sim.engine.discs()
        self.x0 = d["x"].copy()
        m = disc_masses(sim.scene.materials, d["r"], d["material"])
        self.ke0 = float(0.5 * np.sum(m * np.sum(d["v"] ** 2, axis=1)))
        self._m = m
        self.wall_mid = _wall_midpoints(sim)

    def rebase(self, sim, before: np.ndarray) -> None:
        """After breakage changes the disc set: bank gravity's work on the discs as they were
        (centres `before`), and re-anchor on the new set."""
        self.work_in += self._gravity_work(sim, before)
        d = sim.engine.discs()
        self.x0 = d["x"].copy()
        self._m = disc_masses(sim.scene.materials, d["r"], d["material"])

    def _gravity_work(self, sim, x: np.ndarray) -> float:
        g = np.asarray(sim.scene.gravity, dtype=float)
        if not np.any(g != 0) or self.x0 is None or len(x) != len(self.x0):
            return 0.0
        return float(np.sum(self._m * ((x - self.x0) @ g)))

    def after(self, sim, report, elapsed: float, contacts: bool = True) -> None:
        """Judge the state after a stretch of `elapsed` time; raise SimulationError. The
        wall-force check reads the contacts, so it runs only when `contacts` (the run loop asks
        for it on breakage-check cycles, where the contacts are read anyway)."""
        if self.ke0 is None:
            raise RuntimeError("Detectors.start must run before the first stretch")
        d = sim.engine.discs()
        out = discs_outside(d["x"], sim.engine.wall_segments(), 4.0 * float(d["r"].max()))
        if out is not None:
            raise SimulationError(
                f"disc {out} left the box (at x = {d['x'][out].round(3).tolist()}), past the "
                "ends of the walls", "escape")
        forces = sim.wall_forces()
        mid = _wall_midpoints(sim)
        # work done on the bed by the walls over the stretch: the bed's force on each wall,
        # against the wall's displacement (from the stretch's last forces: quasi-static)
        self.work_in += max(0.0, float(-np.sum(forces * (mid - self.wall_mid))))
        if elapsed > 0:
            speed = np.hypot(*(mid - self.wall_mid).T) / elapsed if len(mid) else np.zeros(0)
            self.wall_speed = max(self.wall_speed, float(np.max(speed, initial=0.0)))
        self.wall_mid = mid
        impacts = 0.5 * float(np.sum(self._m)) * (2.0 * self.wall_speed) ** 2
        budget = self.ke0 + self.work_in + impacts + max(0.0, self._gravity_work(sim, d["x"]))
        ke = report.kinetic_energy
        if ke > self.energy_floor and ke > self.energy_factor * max(budget, self.energy_floor):
            raise SimulationError(
                f"energy growth: kinetic energy {ke:.3g} is {ke / max(budget, 1e-300):.3g} times "
                f"what the walls and gravity put in ({budget:.3g}): the step is above the "
                "stable limit for these discs (a smaller FRAC or dt), or the bed is driven "
                "faster than it can respond", "energy")
        if not contacts:
            return
        c = sim.contacts()
        if len(c) and np.any(c.is_wall):
            wc = c.select(c.is_wall)
            kn_disc = np.array([m.kn for m in sim.scene.materials])[d["material"]][wc.disc]
            kn_wall = np.array([sim.scene.materials[w.material].kn for w in sim.scene.walls])
            kw = kn_wall[wc.wall]
            cap = np.bincount(wc.wall, weights=kn_disc * kw / (kn_disc + kw) * d["r"][wc.disc],
                              minlength=len(forces))
            normal = sim.wall_normal_forces()
            over = np.flatnonzero(normal > cap * (1 + 1e-9))
            if len(over):
                k = int(over[0])
                raise SimulationError(
                    f"wall {sim.wall_names[k]!r} carries {normal[k]:.3g}, more than its "
                    f"{int(np.sum(wc.wall == k))} contacts could at full-radius overlap "
                    f"({cap[k]:.3g}): the force is a solver artefact (a rigid bed driven "
                    "kinematically, or an unstable step)", "wall_force")


def _wall_midpoints(sim) -> np.ndarray:
    """Each wall's midpoint (W, 2), engine-neutral."""
    return np.array([0.5 * (a + b) for a, b in sim.engine.wall_segments()]).reshape(-1, 2)
