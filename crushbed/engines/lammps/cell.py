"""The periodic cell on LAMMPS (thesis Ch. 7, Fig. 7.1; model.Cell; docs/periodic.md).

"Load is applied to the bed by shrinking the primary cell and appropriately scaling down the
positions of discs." LAMMPS's box is the primary cell, periodic along the cell's periodic sides,
and its path is `fix deform ... erate ... remap v`, issued for each LAMMPS run:

- erate: over a run of N steps a side's length goes as L0 (1 + erate t), about the box's
  centre, and erate = ((1 + e h)^N - 1) / (N h) ends the run at the ball kernel's
  L0 (1 + e h)^N, e the path's rate (exx, eyy); in between the two differ by (N e h)^2 / 8 of
  L at most (1e-6 at 100 steps of the periodic scene's rate). erate, not trate: LAMMPS sets an
  erate's box speed in its set-up, where a trate's is still zero, so the set-up's images of the
  discs across a side (and a disc it wraps) would miss the mean field. The mean field's rate at
  step k of the run is erate / (1 + erate k h), the box's speed over its length.
- remap v: the discs' velocities are whole (the mean field u = E (x - c) in them), and a disc's
  image across a straining side carries the side's speed, so that a contact's relative
  velocity holds the mean field's difference E d between the two centres, as the ball
  kernel's does (its dashpots then carry the viscous stress). `remap x` would scale the
  positions instead and leave E d out of the contacts: no viscous stress, so it is not the
  mapping. The law of motion (motion.py) acts on the velocity relative to the mean field, and
  the engine reports that one (as the ball engine stores it).
- the biaxial servo, which the ball kernel runs at every step, acts here between LAMMPS runs
  of `servo_every` cycles (an engine option): each run's rate in x is the one that takes away
  the share of sxx's error that the kernel's servo, `servo_gain` of it a step, would over as
  many steps, 1 - (1 - gain)^steps, read from the contacts' stiffness against a strain in x
  (cell_kernel.servo_rate's rule with the run for the step).

The cell's stress is the Love-Weber sum over the contacts (the whole contact force, springs and
dashpots, as the ball kernel sums it) and the kinetic part of the velocities relative to the mean
field, over the cell's area; the cell's work on the bed is its stress's work over its strain,
taken between the ends of each run (trapezoidal), where the ball kernel sums it step by step.
"""

from __future__ import annotations

import math

import numpy as np

from crushbed.model import Cell

#: The checkpoint's `cell` array: the box (x0, y0, lx, ly), the servo's rate in x, the work, the
#: contact stress at the last run's end (sxx, syy, sxy), the whole stress (sxx, syy, sxy) and
#: the stiffness against a strain in x the servo reads.
STATE_SIZE = 13


class CellPath:
    """The scene's cell as the LAMMPS engine drives it: its box now, its path's strain rates,
    the servo, its stress and work."""

    def __init__(self, cell: Cell) -> None:
        self.spec = cell
        self.box = np.array([cell.x0, cell.y0, cell.x1 - cell.x0, cell.y1 - cell.y0])
        self.periodic = np.array([cell.x_periodic, cell.y_periodic])
        self.loading = False
        self.servo_exx = 0.0  # the servo's rate in x (biaxial), d(ln Lx)/dt
        self.work = 0.0
        self.contact_stress = np.zeros(3)  # sxx, syy, sxy of the contacts, at the last read
        self.stress = np.zeros(3)  # and with the kinetic part
        self.stiff_x = 0.0

    @property
    def centre(self) -> np.ndarray:
        """The point the cell strains about (it stays put)."""
        return self.box[:2] + 0.5 * self.box[2:]

    @property
    def area(self) -> float:
        return float(self.box[2] * self.box[3])

    def rates(self, h: float) -> tuple[float, float]:
        """(exx, eyy) of the path now for steps of h, d(ln L)/dt per step as the ball kernel
        takes them (engines.ball.engine._set_cell_rates): 0 while the path is not under way."""
        c = self.spec
        if not self.loading or c.path == "none":
            return 0.0, 0.0
        rate = c.strain_rate
        if c.path == "isotropic":
            return -rate, -rate
        if c.path == "shear":  # (1 + exx h)(1 + eyy h) = 1: the area kept
            return rate / (1.0 - rate * h), -rate
        if c.path == "biaxial":
            return self.servo_exx, -rate
        return 0.0, -rate  # uniaxial

    @property
    def servo_on(self) -> bool:
        return self.loading and self.spec.path == "biaxial"

    @staticmethod
    def erate(e: float, h: float, steps: int) -> float:
        """fix deform's erate that takes a side from L to the ball kernel's L (1 + e h)^steps
        over a run of `steps` steps of h."""
        return math.expm1(steps * math.log1p(e * h)) / (steps * h)

    def erates(self, h: float, steps: int) -> tuple[float, float]:
        """(x, y) erates of the path now over a run of `steps` steps (zeros: the cell held)."""
        return tuple(self.erate(e, h, steps) if e != 0.0 else 0.0 for e in self.rates(h))

    def deform(self, h: float, steps: int) -> str | None:
        """The fix deform command of the path now for a run of `steps` steps (None: the cell
        held)."""
        parts = [f"{axis} erate {rate!r}"
                 for axis, rate in zip("xy", self.erates(h, steps), strict=True) if rate != 0.0]
        return f"fix deform all deform 1 {' '.join(parts)} remap v" if parts else None

    def steps_allowed(self, h: float, steps: int, smallest: float) -> int:
        """How many of `steps` steps of h the cell can take before a periodic side is below
        `smallest` (the step that takes it there included, as the ball kernel stops on it)."""
        allowed = steps
        for axis, e in enumerate(self.rates(h)):
            if not self.periodic[axis] or e >= 0.0:
                continue
            length = float(self.box[2 + axis])
            if length < smallest:
                return 0
            # the first k with length (1 + e h)^k < smallest
            k = math.floor(math.log(smallest / length) / math.log1p(e * h)) + 1
            allowed = min(allowed, max(k, 1))
        return allowed

    def servo(self, h: float, steps: int) -> None:
        """The servo's rate in x for the next run of `steps` steps of h, from the stress now:
        the share 1 - (1 - servo_gain)^steps of sxx's error away over the run (the kernel's
        servo's over as many steps), at most servo_rate_max either way (inwards at most,
        while nothing touches)."""
        c = self.spec
        cap = c.servo_rate_max or 10.0 * c.strain_rate
        err = float(self.stress[0]) - c.lateral_stress
        if self.stiff_x > 0.0:
            share = 1.0 - (1.0 - c.servo_gain) ** steps
            rate = share * err / (self.stiff_x * steps * h)
        else:
            rate = -cap if err < 0.0 else cap
        self.servo_exx = min(max(rate, -cap), cap)

    def add_work(self, contact_stress: np.ndarray, box_before: np.ndarray) -> None:
        """The work of the cell's strain on the bed over the run that took it from
        `box_before` to its box now: minus the contact stress (compressive +; the contacts'
        whole forces, so their dashpots' share too, where the ball kernel counts the springs')
        times the area, at the mean of its two ends, times each side's log strain."""
        strain = np.log(self.box[2:] / box_before[2:])
        area_before = float(box_before[2] * box_before[3])
        mean = 0.5 * (self.contact_stress[:2] * area_before + contact_stress[:2] * self.area)
        self.work -= float(np.sum(mean * strain))

    def report(self, h: float) -> dict:
        """As BallEngine.cell() gives it."""
        exx, eyy = self.rates(h)
        x0, y0, lx, ly = (float(v) for v in self.box)
        return {"x0": x0, "y0": y0, "lx": lx, "ly": ly, "exx": exx, "eyy": eyy,
                "sxx": float(self.stress[0]), "syy": float(self.stress[1]),
                "sxy": float(self.stress[2]), "work": self.work,
                "px": bool(self.periodic[0]), "py": bool(self.periodic[1])}

    def geometry(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(lower corner, lengths, periodic) for physics.periodic."""
        return self.box[:2].copy(), self.box[2:].copy(), self.periodic.copy()

    def state(self) -> np.ndarray:
        return np.array([*self.box, self.servo_exx, self.work, *self.contact_stress,
                         *self.stress, self.stiff_x])

    def set_state(self, state: np.ndarray) -> None:
        self.box = np.array(state[:4], dtype=float)
        self.servo_exx = float(state[4])
        self.work = float(state[5])
        self.contact_stress = np.array(state[6:9], dtype=float)
        self.stress = np.array(state[9:12], dtype=float)
        self.stiff_x = float(state[12])


def love_weber(branch: np.ndarray, force: np.ndarray) -> np.ndarray:
    """(sxx, syy, sxy) of sum branch (x) force over P contacts, compressive positive: each
    contact between bodies a and b, `branch` (P, 2) from a to b, `force` (P, 2) the force on
    b (a repulsion points along the branch)."""
    return np.array([np.sum(branch[:, 0] * force[:, 0]), np.sum(branch[:, 1] * force[:, 1]),
                     0.5 * np.sum(branch[:, 0] * force[:, 1] + branch[:, 1] * force[:, 0])])
