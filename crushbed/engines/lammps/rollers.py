"""Rollers on LAMMPS (model.Roller; thesis Ch. 7: "a large radius roller could be made to roll
across the top of the bed. Or a charge of particles could be fed through a pair of pinch
rollers"; docs/rollers.md).

A roller is a cylinder region (side out) that fix wall/gran/region turns into a wall for the
discs, one fix per roller and disc material with the scene's contact law between the two
materials, as a wall's. The region is moved and turned by internal variables (its displacement
from where it was made and its angle), which the law-of-motion callback (motion.py) sets at
every step: it sums the bed's force and moment on each roller from the wall fixes' per-atom
contact output (the force on each disc and its contact point), moves the roller's free parts
under them, gravity and its prescribed force and moment, and its kinematic parts at their
velocity and spin, as the ball kernel's move_rollers does (central differences, no damping).
LAMMPS takes a region's velocity and spin at a contact from the change of its variables over
the step, which is then the roller's mid-step velocity, as the ball kernel's rim velocity.

A run's set-up recomputes the forces of the step it starts at, so the callback then makes that
step's move again: after each run the rollers are put back where the discs are (`settle`), and
an engine with rollers sets every run up (its cost: one force evaluation a run). The work a
roller does on the bed is -(F . v + M omega) h a step, F and M the bed's force and moment on it,
at the mean of the velocities before and after the step.
"""

from __future__ import annotations

import ctypes

import numpy as np
from numba import njit

from crushbed.model import Material, Roller

# A roller's state (RollerDriver.state's columns)
CX, CY, VX, VY, SPIN, ANGLE = 0, 1, 2, 3, 4, 5
FX, FY, TORQUE = 6, 7, 8  # the bed's force and moment on it at the last step
WORK = 9  # the work it has done on the bed, summed
SIZE = 10
# its settings (RollerDriver.settings' columns)
FREE_MOVE, FREE_TURN, MASS, INERTIA, PUSH_X, PUSH_Y, TWIST = 0, 1, 2, 3, 4, 5, 6
SETTINGS = 7


@njit(cache=True)
def _load(contacts, types, atom_type, cx, cy, out):
    """Add the bed's force and moment on a roller at (cx, cy) from one wall fix's per-atom
    contact output (flag, force on the disc, contact point) over this rank's discs of LAMMPS
    type `atom_type` (the fix's material): -F on the roller at each contact point q."""
    for i in range(contacts.shape[0]):
        if contacts[i, 0] > 0.0 and types[i] == atom_type:
            fx = contacts[i, 1]
            fy = contacts[i, 2]
            out[0] -= fx
            out[1] -= fy
            out[2] -= (contacts[i, 4] - cx) * fy - (contacts[i, 5] - cy) * fx


@njit(cache=True)
def _advance(state, settings, load, h, gx, gy):
    """One step of every roller under the bed's load (K, 3) (motion.py's docstring)."""
    for k in range(state.shape[0]):
        vx0, vy0, w0 = state[k, VX], state[k, VY], state[k, SPIN]
        if settings[k, FREE_MOVE] != 0.0:
            big = settings[k, MASS]
            state[k, VX] += h * (load[k, 0] + settings[k, PUSH_X] + big * gx) / big
            state[k, VY] += h * (load[k, 1] + settings[k, PUSH_Y] + big * gy) / big
        if settings[k, FREE_TURN] != 0.0:
            state[k, SPIN] += h * (load[k, 2] + settings[k, TWIST]) / settings[k, INERTIA]
        state[k, WORK] -= 0.5 * h * (load[k, 0] * (vx0 + state[k, VX])
                                     + load[k, 1] * (vy0 + state[k, VY])
                                     + load[k, 2] * (w0 + state[k, SPIN]))
        state[k, CX] += h * state[k, VX]
        state[k, CY] += h * state[k, VY]
        state[k, ANGLE] += h * state[k, SPIN]
        state[k, FX] = load[k, 0]
        state[k, FY] = load[k, 1]
        state[k, TORQUE] = load[k, 2]


def initial_state(rollers: list[Roller]) -> np.ndarray:
    """The rollers' state at the start of a run (the scene's)."""
    state = np.zeros((len(rollers), SIZE))
    for k, ro in enumerate(rollers):
        state[k, [CX, CY]] = ro.centre
        state[k, [VX, VY]] = ro.velocity
        state[k, SPIN] = ro.spin
    return state


def roller_settings(rollers: list[Roller], materials: list[Material]) -> np.ndarray:
    out = np.zeros((len(rollers), SETTINGS))
    for k, ro in enumerate(rollers):
        mass, inertia = ro.body_mass(materials)
        out[k] = (float(ro.translate == "free"), float(ro.rotate == "free"), mass, inertia,
                  ro.force[0], ro.force[1], ro.torque)
    return out


class RollerDriver:
    """The rollers of one LAMMPS instance: their state, the regions' internal variables, and
    the step the callback takes them through.

    Attributes:
        state: (K, SIZE), where the discs are (between runs) or a step ahead (in a run).
        before: the state before the callback's last step.
        origin: (K, 2), where each roller's region was made (its displacement's zero).
        fixes: (roller, disc material, fix ID) of every roller's wall fix.
    """

    def __init__(self, lmp, state: np.ndarray, settings: np.ndarray, comm=None) -> None:
        self.state = state.copy()
        self.before = state.copy()
        self.settings = settings
        self.origin = state[:, [CX, CY]].copy()
        self.fixes: list[tuple[int, int, bytes]] = []
        self.comm = comm
        self.handle = lmp.lmp
        lib = ctypes.CDLL(lmp.lib._name)
        self._set = lib.lammps_set_internal_variable
        self._set.argtypes = [ctypes.c_void_p, ctypes.c_char_p, ctypes.c_double]
        self._set.restype = ctypes.c_int
        self._fix = lib.lammps_extract_fix
        self._fix.argtypes = [ctypes.c_void_p, ctypes.c_char_p, ctypes.c_int, ctypes.c_int,
                              ctypes.c_int, ctypes.c_int]
        self._fix.restype = ctypes.c_void_p

    @staticmethod
    def variables(k: int) -> str:
        """The LAMMPS commands of roller k's internal variables (made zero)."""
        return "\n".join(f"variable {v}{k} internal 0.0" for v in ("rdx", "rdy", "rth"))

    def region(self, k: int, radius: float) -> str:
        """Roller k's region, made where the roller is now."""
        cx, cy = (float(v) for v in self.origin[k])
        return (f"region roll{k} cylinder z {cx!r} {cy!r} {radius!r} INF INF side out "
                f"units box move v_rdx{k} v_rdy{k} NULL rotate v_rth{k} {cx!r} {cy!r} 0 0 0 1")

    def place(self) -> None:
        """Set the regions' variables to the rollers' state."""
        for k in range(len(self.state)):
            dx, dy = self.state[k, [CX, CY]] - self.origin[k]
            for name, value in (("rdx", dx), ("rdy", dy), ("rth", self.state[k, ANGLE])):
                self._set(self.handle, f"{name}{k}".encode(), float(value))

    def settle(self) -> None:
        """After a run: the rollers back where the discs are (the next run's set-up takes the
        step again)."""
        self.state[:] = self.before
        self.place()

    def step(self, nlocal: int, types: np.ndarray, h: float, gx: float, gy: float) -> None:
        """In the callback: the bed's load on each roller from the wall fixes (summed over the
        ranks), one step of the rollers, and their regions' variables for the next step."""
        load = np.zeros((len(self.state), 3))
        for k, m, fid in self.fixes:
            if nlocal == 0:
                continue
            ptr = self._fix(self.handle, fid, 1, 2, 0, 0)  # per-atom array
            if not ptr:
                continue
            rows = ctypes.cast(ptr, ctypes.POINTER(ctypes.c_void_p))[0]
            contacts = np.ctypeslib.as_array(ctypes.cast(rows, ctypes.POINTER(ctypes.c_double)),
                                             shape=(nlocal, 8))
            _load(contacts, types, m + 1, self.state[k, CX], self.state[k, CY], load[k])
        if self.comm is not None:
            total = np.zeros_like(load)
            from mpi4py import MPI

            self.comm.Allreduce(load, total, op=MPI.SUM)
            load = total
        self.before[:] = self.state
        _advance(self.state, self.settings, load, h, gx, gy)
        self.place()

    def report(self, radius: list[float]) -> list[dict]:
        """As BallEngine.rollers() gives them."""
        return [{"x": float(s[CX]), "y": float(s[CY]), "radius": float(rad),
                 "vx": float(s[VX]), "vy": float(s[VY]), "spin": float(s[SPIN]),
                 "angle": float(s[ANGLE]), "fx": float(s[FX]), "fy": float(s[FY]),
                 "torque": float(s[TORQUE]), "work": float(s[WORK])}
                for s, rad in zip(self.state, radius, strict=True)]
