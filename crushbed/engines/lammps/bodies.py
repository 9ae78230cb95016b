"""The bodies the law-of-motion callback moves at every step on LAMMPS: rollers and the spring
platen.

Rollers (model.Roller; thesis Ch. 7: "a large radius roller could be made to roll across the
top of the bed. Or a charge of particles could be fed through a pair of pinch rollers";
docs/rollers.md).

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

The spring platen (model.Platen, a load cell; docs/loading-modes.md) is its wall's block region
moved by internal variables in the same way: at every step the callback sums the bed's force
on the wall from its wall fixes and moves the platen along the wall's normal under it, its
spring to the driver and its dashpot to ground, as the ball kernel's move_walls does (weightless,
free of global damping; along the wall it follows the driver).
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


class _Driven:
    """What a body the callback moves needs of LAMMPS: its internal variables, the wall fixes'
    per-atom contact output, and a sum over the ranks.

    Attributes:
        state: where the discs are (between runs) or a step ahead (in a run).
        before: the state before the callback's last step.
    """

    def __init__(self, lmp, state: np.ndarray, comm=None) -> None:
        self.state = state.copy()
        self.before = state.copy()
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
        self._views: dict = {}  # fix ID -> (pointer, rows, view) of its per-atom array

    def settle(self) -> None:
        """After a run: the bodies back where the discs are (the next run's set-up takes the
        step again)."""
        self.state[:] = self.before
        self.place()

    def place(self) -> None:
        """Set the regions' variables to the state."""

    def _total(self, load: np.ndarray) -> np.ndarray:
        """`load` summed over the ranks."""
        if self.comm is None:
            return load
        from mpi4py import MPI

        total = np.zeros_like(load)
        self.comm.Allreduce(load, total, op=MPI.SUM)
        return total

    def _contacts(self, fid: bytes, nlocal: int):
        """A wall fix's per-atom contact output on this rank (None: no atoms), its view kept
        while LAMMPS keeps the array where it was."""
        if nlocal == 0:
            return None
        ptr = self._fix(self.handle, fid, 1, 2, 0, 0)  # per-atom array
        if not ptr:
            return None
        rows = ctypes.cast(ptr, ctypes.POINTER(ctypes.c_void_p))[0]
        got = self._views.get(fid)
        if got is None or got[0] != rows or got[1] != nlocal:
            view = np.ctypeslib.as_array(ctypes.cast(rows, ctypes.POINTER(ctypes.c_double)),
                                         shape=(nlocal, 8))
            got = self._views[fid] = (rows, nlocal, view)
        return got[2]


class RollerDriver(_Driven):
    """The rollers of one LAMMPS instance: their state (K, SIZE), the regions' internal
    variables, and the step the callback takes them through.

    Attributes:
        origin: (K, 2), where each roller's region was made (its displacement's zero).
        fixes: (roller, disc material, fix ID) of every roller's wall fix.
    """

    def __init__(self, lmp, state: np.ndarray, settings: np.ndarray, comm=None) -> None:
        super().__init__(lmp, state, comm)
        self.settings = settings
        self.origin = state[:, [CX, CY]].copy()
        self.fixes: list[tuple[int, int, bytes]] = []
        self._names = [tuple(f"{v}{k}".encode() for v in ("rdx", "rdy", "rth"))
                       for k in range(len(state))]
        self._load = np.zeros((len(state), 3))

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
        for k, (nx, ny, nt) in enumerate(self._names):
            s = self.state[k]
            self._set(self.handle, nx, float(s[CX] - self.origin[k, 0]))
            self._set(self.handle, ny, float(s[CY] - self.origin[k, 1]))
            self._set(self.handle, nt, float(s[ANGLE]))

    def step(self, nlocal: int, types: np.ndarray, h: float, gx: float, gy: float) -> None:
        """In the callback: the bed's load on each roller from the wall fixes (summed over the
        ranks), one step of the rollers, and their regions' variables for the next step."""
        load = self._load
        load[:] = 0.0
        for k, m, fid in self.fixes:
            contacts = self._contacts(fid, nlocal)
            if contacts is not None:
                _load(contacts, types, m + 1, self.state[k, CX], self.state[k, CY], load[k])
        load = self._total(load)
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


# The platen's state (PlatenDriver.state)
PX, PY, PVX, PVY, DX, DY, DVX, DVY = range(8)  # its point and velocity, its driver's
PLATEN_SIZE = 8


class PlatenDriver(_Driven):
    """The spring platen on wall `wall` (its point and angle variables wx, wy read the internal
    variables px, py this sets): its state (PLATEN_SIZE,), the point where the wall is and its
    velocity, the driver's point and velocity.

    Attributes:
        fixes: (disc material, fix ID) of the wall's wall fixes.
    """

    def __init__(self, lmp, wall: int, angle: float, mass: float, stiffness: float,
                 dashpot: float, state: np.ndarray, comm=None) -> None:
        super().__init__(lmp, state, comm)
        self.wall = wall
        self.unit = np.array([np.cos(angle), np.sin(angle)])
        self.mass, self.stiffness, self.dashpot = mass, stiffness, dashpot
        self.fixes: list[tuple[int, bytes]] = []
        self._names = (f"px{wall}".encode(), f"py{wall}".encode())
        self._load = np.zeros((1, 3))

    def variables(self) -> str:
        """The LAMMPS commands of the wall's point, read from internal variables."""
        k = self.wall
        return (f"variable px{k} internal 0.0\nvariable py{k} internal 0.0\n"
                f"variable wx{k} equal v_px{k}\nvariable wy{k} equal v_py{k}")

    def place(self) -> None:
        self._set(self.handle, self._names[0], float(self.state[PX]))
        self._set(self.handle, self._names[1], float(self.state[PY]))

    def step(self, nlocal: int, types: np.ndarray, h: float) -> None:
        """In the callback: the bed's force on the wall (summed over the ranks), one step of
        the platen (crushbed.engines.ball.motion.move_walls's), its point for the next step."""
        load = self._load
        load[:] = 0.0
        for m, fid in self.fixes:
            contacts = self._contacts(fid, nlocal)
            if contacts is not None:
                _load(contacts, types, m + 1, 0.0, 0.0, load[0])
        load = self._total(load)
        self.before[:] = self.state
        s, (ux, uy) = self.state, self.unit
        fx = load[0, 0] + self.stiffness * (s[DX] - s[PX]) - self.dashpot * s[PVX]
        fy = load[0, 1] + self.stiffness * (s[DY] - s[PY]) - self.dashpot * s[PVY]
        vn = -s[PVX] * uy + s[PVY] * ux + h * (-fx * uy + fy * ux) / self.mass
        vt = s[DVX] * ux + s[DVY] * uy  # along the wall it follows the driver
        s[PVX], s[PVY] = -vn * uy + vt * ux, vn * ux + vt * uy
        s[DX] += h * s[DVX]
        s[DY] += h * s[DVY]
        s[PX] += h * s[PVX]
        s[PY] += h * s[PVY]
        self.place()
