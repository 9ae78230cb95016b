"""The LAMMPS engine: the scene run by LAMMPS's granular package, the path for beds that outgrow
one machine (`mpirun -np N`, LAMMPS's domain decomposition; README "Beds beyond one machine").

LAMMPS objects never leave this file. The optional extra `crushbed[lammps]` installs the
`lammps` wheel and the `mpich` wheel whose libmpi.so.12 the lammps library links to; that
library sits in the environment's lib folder, where the loader does not look, so it is loaded
first (ctypes, RTLD_GLOBAL) and `import lammps` then finds it (`_lammps`).

Mapping of the scene onto LAMMPS (every value is written to run.json, `settings`):

- discs: 2-D spheres (dimension 2, atom_style sphere) of the thesis's mass pi R^2 rho
  (model.disc_masses: per unit thickness) and moment m R^2 / 2 (fix nve/sphere disc). One atom
  type per material. Disc order is atom-ID order: IDs are never renumbered (delete_atoms
  compress no) and fragments get new, larger IDs, so the survivors keep their order and the
  fragments come after them (engines.__init__).
- contacts: pair_style granular with the scene's contact law's arguments (ContactLaw.lammps;
  `hertz_mindlin`: `hertz/material ... tangential mindlin_rescale/force ...`, physics.
  hertz_law.lammps). The linear law: `hooke kn e damping coeff_restitution tangential
  linear_history ks xt mu` per pair of materials, with BALL's series stiffnesses k_i k_j /
  (k_i + k_j) and the smaller friction. coeff_restitution with e = exp(-pi z / sqrt(1 - z^2))
  gives LAMMPS's normal dashpot 2 z sqrt(m* k_n), exactly BALL's at the scene's contact damping
  z; the shear dashpot is xt times the normal one, and xt = sqrt(k_s / k_n) makes it
  2 z sqrt(m* k_s), BALL's.
- walls: each wall a thin block region (the segment and its two end faces, so a disc meets a
  wall's end as BALL's clamped segment point), side out, moved and turned by equal-style
  variables (region move/rotate: the wall's point and angle as functions of the step), and one
  fix wall/gran/region per wall and disc material with the same law against the wall's
  material. The bed's force on a wall is minus the sum of the forces the wall fix reports on
  the discs (its `contacts` per-atom output).
- law of motion: fix nve/sphere is velocity Verlet; a fix external callback, run after the
  contact and wall forces of each step, replaces each disc's force and torque by the ones that
  make its leapfrog velocity BALL's eq. 3.4-3.5, mass-proportional global damping alpha on
  velocity and spin included, with the velocity cap clamping each component (thesis 5.8.3)
  and gravity. So the integrator is BALL's central differences with explicit dashpots, and the
  velocities this engine reports are BALL's v(n+1/2): LAMMPS's half-kick is taken off at the
  end of each stretch, and put back before the next one when nothing changed between them
  (LAMMPS then continues without a set-up), or made a whole step by the callback after a
  set-up (`step`, `CallbackMotion`).
- timestep: the scene's dt (the FRAC rule or pinned); after breakage sub-steps as the ball
  engine's after_breakage policy says.

What LAMMPS does not match (docs/engines.md "The LAMMPS engine"):

- slip: LAMMPS caps the whole tangential force, spring and dashpot, at mu Fn, and Fn there is
  the normal spring plus its dashpot; BALL caps the spring at mu k_n d and switches the shear
  dashpot off while the contact slips.
- torque arm: a disc-disc contact turns each disc with arm R - d/2 (LAMMPS), BALL uses R.
- the normal LAMMPS uses for a pair's tangent is taken half a step back along the relative
  velocity; BALL uses the current one.
- dashpots are explicit (the velocity of the half step before), BALL's old scheme; the ball
  engine now integrates them implicitly by default.
- no cohesion (LAMMPS's linear_history has no cohesion term), and no rolling resistance
  against a roller (the wall fix does not report the rolling couple it puts on the disc):
  such scenes are refused by name.
- the periodic cell (cell.py): fix deform erate with remap v, the biaxial servo between runs
  of servo_every cycles, the cell's work taken at the ends of runs.
- rollers and the spring platen (bodies.py) are regions the law-of-motion callback moves at
  every step; an engine with them sets up every run (a set-up retakes the run's first step).
- sub-steps "auto" (the default): as many as keep a small disc's spin under stuck contacts
  stable with the explicit dashpots (physics.timestep.stuck_spin_substeps).
- contact records: normal forces are the springs' (k_n d, as ball reports), shear forces are
  LAMMPS's whole tangential force (spring and dashpot), which is what it stores per contact.
- checkpoints: LAMMPS's shear histories are not readable through its library interface, so a
  restart continues the same discs and walls with fresh contacts, not the same digits.
- faults (NaN, a disc through a wall, a runaway overlap, the cell below twice the largest
  diameter) are found at the end of each stretch, not at the step; the box's non-periodic
  sides shrink-wrap (boundary m), so a disc that falls out of an open scene is not lost.

Under `mpirun -np N` every rank runs the same Python (the run loop, breakage, outputs: the
command line writes them on rank 0 only) and issues the same LAMMPS commands; every read is
collective and gives every rank the same arrays, so every rank takes the same decisions. The
contact list is gathered across ranks with mpi4py.
"""

from __future__ import annotations

import ctypes
import math
import os
import sys

import numpy as np

from crushbed.engines import Capabilities, Option, StepReport, check_portable, engine_options
from crushbed.engines.lammps import bodies
from crushbed.engines.lammps.bodies import (
    PlatenDriver,
    RollerDriver,
    initial_state,
    roller_settings,
)
from crushbed.engines.lammps.cell import STATE_SIZE, CellPath, love_weber
from crushbed.engines.lammps.motion import CallbackMotion, compile_first
from crushbed.errors import SceneError, SimulationError
from crushbed.model import Scene, disc_masses
from crushbed.physics import contacts as contacts_mod
from crushbed.physics import linear_law
from crushbed.physics import periodic as periodic_mod
from crushbed.physics.breakage import surviving_order
from crushbed.physics.contact_laws import effective_radius, law_named
from crushbed.physics.state_arrays import MAX_SUBSTEPS, StateArrays, check_discs, whole
from crushbed.physics.timestep import (
    after_breakage,
    critical_step,
    frac_step,
    step_above_limit,
    stuck_spin_substeps,
    stuck_spin_warning,
)
from crushbed.physics.walls import discs_behind_walls, platen_settings

INSTALL = "pip install 'crushbed[lammps]'"

OPTIONS = {
    "skin": Option(0.5, "neighbour skin, as a fraction of the smallest initial radius", 0.0,
                   10.0, above=True),
    "overlap_limit": Option(1.0, "stop when an overlap exceeds this fraction of the smaller "
                                 "radius (checked at the end of each stretch)", 0.0, 10.0,
                            above=True),
    "substeps": Option("auto", "integration steps per cycle from the start: a finer step, "
                               "same cycles; auto: as many as keep a small disc's spin under "
                               "stuck contacts stable with LAMMPS's explicit dashpots (1 at "
                               "friction 0.2 or less)", 1, 1000, words=("auto",)),
    "check_step": Option(True, "refuse a step above the stable limit at build"),
    "rotation": Option(True, "integrate spins; false holds every disc's spin at 0"),
    "servo_every": Option(10, "cycles between the biaxial cell servo's updates (each a LAMMPS "
                              "run of its own)", 1, 100000),
}


def _lammps():
    """The lammps module, with the MPI library its wheel needs loaded first; a missing extra is
    a one-line SceneError."""
    # (also when lammps was imported before: it loads its library only when the first
    # instance is made)
    for lib in ("libmpi.so.12", "libmpi.12.dylib"):
        path = os.path.join(sys.prefix, "lib", lib)
        if os.path.exists(path):
            try:
                ctypes.CDLL(path, mode=ctypes.RTLD_GLOBAL)
            except OSError:
                pass
            break
    try:
        import lammps
    except ImportError as exc:
        raise SceneError(f"the lammps engine needs LAMMPS and MPI ({exc}): {INSTALL}") from None
    return lammps


def _load_library(lmp) -> None:
    """Make sure the library really loads (the import is lazy about it)."""
    try:
        lmp.lib  # noqa: B018
    except OSError as exc:
        raise SceneError(f"the lammps engine cannot load LAMMPS ({exc}): {INSTALL}") from None



def _num(x: float) -> str:
    """A float as LAMMPS reads it back exactly."""
    return repr(float(x))


def _rolling_sds(rows: np.ndarray, col: int) -> str:
    """pair_style granular's `rolling sds` for the ball engine's EPSD2 rolling spring
    (crushbed.engines.ball.rolling) between bodies of rows `rows` of the linear law (column
    `col` their rolling friction). LAMMPS's rolling spring stretches by R* times the relative
    turn and puts R* times its force on the discs as a torque, so its k_roll R*^2 is EPSD2's
    k_r = 2.25 k_n mu_r^2 R*^2; no dashpot, as EPSD2 has none; its cap, mu_roll times the
    elastic normal force on the arm R*, is EPSD2's mu_r R* F_n."""
    mu_r = float(min(rows[0][col], rows[1][col]))
    kn = float(linear_law.series(float(rows[0][linear_law.KN]), float(rows[1][linear_law.KN])))
    return f"rolling sds {2.25 * kn * mu_r * mu_r!r} 0.0 {mu_r!r}"


class LammpsEngine(Capabilities):
    """The scene in a LAMMPS instance (see the module docstring for the mapping)."""

    name = "lammps"
    compiled = True  # the law-of-motion callback is compiled by numba (cached on disk)
    cycles_per_step = 1

    def __init__(self, scene: Scene) -> None:
        opts = engine_options(scene, self.name, OPTIONS)
        self._mod = _lammps()
        self.scene = scene
        self._materials = scene.materials
        self._zeta = scene.damping.contact
        self._alpha = scene.damping.global_
        self._vcap = float(scene.velocity_cap or 0.0)
        self._gravity = np.asarray(scene.gravity, dtype=float)
        self._overlap_limit = opts["overlap_limit"]
        self._skin_frac = opts["skin"]
        self._check_step = opts["check_step"]
        self._substeps = opts["substeps"]
        self._servo_every = opts["servo_every"]
        self._rotation = opts["rotation"]
        self._cell = CellPath(scene.cell) if scene.cell is not None else None
        self._law = law_named(scene.contact_law)
        if self._law.lammps is None:
            raise SceneError(f"scene.contact_law = {self._law.name!r}: the LAMMPS engine has "
                             "no mapping of this law to pair_style granular (ContactLaw.lammps);"
                             " run it on ball")
        self._e = self._law.restitution(self._zeta)
        # rolling resistance: EPSD2 as `rolling sds` (engines.needed_features has refused CDT
        # and the Hertz law's, whose rolling stiffness follows the overlap)
        self._rolling = any(m.rolling_friction > 0 for m in scene.materials)
        for ro in scene.rollers:
            rolls = [m.name for m in scene.materials
                     if min(m.rolling_friction, scene.materials[ro.material].rolling_friction) > 0]
            if rolls:
                raise SceneError(
                    f"roller {ro.name!r}: the LAMMPS engine cannot run rolling resistance "
                    f"between it and material {rolls[0]!r} (the wall fix puts the rolling "
                    "couple on the disc but does not report it, so the roller's moment would "
                    "miss it); set one of their rolling_friction to 0, or run it on ball")
        bed = scene.bed
        walls = scene.walls
        self.wall_names = [w.name for w in walls]
        self._wlen = np.array([w.length for w in walls], dtype=float).reshape(-1)
        self._wmat = np.array([w.material for w in walls], dtype=np.int64).reshape(-1)
        # the bodies a disc meets: the walls, then the rollers (as Contacts numbers them)
        self._bmat = np.concatenate([self._wmat, np.array([ro.material for ro in scene.rollers],
                                                          dtype=np.int64)])
        self._roll_radius = [float(ro.radius) for ro in scene.rollers]
        # the spring platen (model.Platen), moved by the callback (bodies.PlatenDriver)
        pl = scene.platen
        self._platen_wall = scene.wall_index(pl.wall) if pl.mode == "spring" else None
        self._platen_mass = pl.mass if pl.mass > 0 else float(
            np.sum(disc_masses(scene.materials, scene.bed.r, scene.bed.material)))
        self._platen_dashpot = pl.damping * 2.0 * math.sqrt(pl.stiffness * self._platen_mass)
        self._skin = self._skin_frac * float(bed.r.min())
        self._thick = 2.0 * float(bed.r.max())  # the wall blocks' depth behind their line
        mass = disc_masses(self._materials, bed.r, bed.material)
        ts = scene.timestep
        self._frac = ts.frac
        self._policy = ts.after_breakage
        self._k_max = self._stiffest(bed.material, bed.r)
        self._dt = float(ts.dt) if ts.dt is not None else frac_step(float(mass.min()),
                                                                     self._k_max, ts.frac)
        self._dt_pinned = ts.dt is not None
        self.warnings: list[str] = []
        self._auto_substeps = self._substeps == "auto"
        if self._auto_substeps:  # the step LAMMPS's explicit dashpots are stable at
            self._substeps, self._substeps_rule = stuck_spin_substeps(
                max(m.friction for m in self._materials), self._dt, float(mass.min()),
                self._k_max, self._zeta, implicit=False)
        else:
            self._substeps_rule = "the scene's (engine.lammps.substeps)"
        limit = self.stable_step(float(mass.min()))
        if self._dt / self._substeps > limit and self._check_step:
            raise SceneError(
                f"timestep dt = {self._dt:.4g} is above the stable limit {limit:.4g} for the "
                f"smallest disc (mass {float(mass.min()):.4g}, stiffness {self._k_max:.4g}, "
                f"explicit contact damping {self._zeta}); use dt <= {limit:.4g} or dt = 'auto'")
        self._warn_stuck_spin(float(mass.min()))
        self._extent = self._box(bed.x, bed.r, walls, self._cell, self._roller_extent(None))
        self._build({"x": bed.x, "r": bed.r, "v": bed.v, "w": bed.w, "mat": bed.material,
                     "rollers": initial_state(scene.rollers),
                     "wall_position": np.array([w.point for w in walls], float).reshape(-1, 2),
                     "wall_angle": np.radians([w.angle for w in walls]).astype(float).reshape(-1),
                     "wall_velocity": np.array([w.velocity for w in walls],
                                               float).reshape(-1, 2),
                     "wall_spin": np.array([w.spin for w in walls], float).reshape(-1)})
        self._wall_work = np.zeros(len(walls))
        self._gravity_work = 0.0
        self._mark_energy()

    # ----------------------------------------------------------------- building
    def _stiffest(self, material, r) -> float:
        """The step rule's stiffness: the contact law's, of the discs' materials and the
        lightest disc's radius."""
        material = np.asarray(material, np.int64)
        mats = [self._materials[i] for i in set(material.tolist())]
        light = int(np.argmin(disc_masses(self._materials, r, material)))
        return float(self._law.step_stiffness(mats, float(np.asarray(r)[light])))

    def stable_step(self, m_min: float | None = None) -> float:
        """The stable limit of one step for the smallest disc on one spring, with LAMMPS's
        explicit dashpots (which lower it: physics.timestep.critical_step)."""
        if m_min is None:
            m_min = float(self._mass().min())
        return critical_step(m_min, self._k_max, self._zeta, implicit=False)

    def _warn_stuck_spin(self, m_min: float) -> None:
        """As the ball engine with explicit dashpots (LAMMPS's are): say in run.json where
        friction makes a small disc's spin unstable at this step, once."""
        said = stuck_spin_warning(self.name, max(m.friction for m in self._materials),
                                  self._dt, self._substeps, m_min, self._k_max, self._zeta,
                                  implicit=False)
        if said and not self.warnings:
            self.warnings.append(said)

    @staticmethod
    def _box(x, r, walls, cell: CellPath | None,
             rollers=()) -> tuple[float, float, float, float]:
        """LAMMPS's box: the walls, rollers and discs with a wide margin, shrink-wrapped with
        it as a minimum (boundary m: a disc that flies off, falling out of an open scene, takes
        the box with it; one through a wall is found by the checks after each run); along a
        periodic side the cell's."""
        pts = [np.asarray(x, float).reshape(-1, 2)]
        for w in walls:
            a = math.radians(w.angle)
            p = np.asarray(w.point, float)
            pts.append(np.array([p, p + w.length * np.array([math.cos(a), math.sin(a)])]))
        for c, rad in rollers:
            pts.append(np.array([c - rad, c + rad]))
        pts = np.concatenate(pts)
        lo, hi = pts.min(0), pts.max(0)
        margin = 0.5 * float(np.max(hi - lo)) + 10.0 * float(np.max(r))
        lo, hi = lo - margin, hi + margin
        if cell is not None:
            lo = np.where(cell.periodic, cell.box[:2], lo)
            hi = np.where(cell.periodic, cell.box[:2] + cell.box[2:], hi)
        return float(lo[0]), float(hi[0]), float(lo[1]), float(hi[1])

    def _build(self, s: dict) -> None:
        """A fresh LAMMPS instance holding the discs and walls of state `s` (no contacts)."""
        self._close()
        mod = self._mod
        comm = None
        self._mpi = None
        if int(os.environ.get("PMI_SIZE", os.environ.get("OMPI_COMM_WORLD_SIZE", "1"))) > 1:
            try:
                from mpi4py import MPI
            except ImportError:
                raise SceneError("the lammps engine under mpirun needs mpi4py to gather the "
                                 f"contacts across ranks: {INSTALL}") from None
            comm = self._mpi = MPI.COMM_WORLD
        lmp = mod.lammps(cmdargs=["-log", "none", "-screen", "none", "-nocite"], comm=comm)
        _load_library(lmp)
        self._lmp = lmp
        self.version = lmp.version()
        self.ranks = lmp.extract_setting("world_size")
        self.rank = lmp.extract_setting("world_rank")
        if self.ranks > 1 and self._mpi is None:
            from mpi4py import MPI  # the environment did not say: LAMMPS's own count does
            self._mpi = MPI.COMM_WORLD
        if self._mpi is not None:
            compile_first(self._mpi)
        x0, x1, y0, y1 = self._extent
        px, py = ("p" if self._cell is not None and self._cell.periodic[k] else "m"
                  for k in range(2))
        nmat = len(self._materials)
        # the discs' velocities hold no mean field until a run of the cell's path (`_strain`)
        self._stream = np.zeros(4)
        if self._cell is not None:
            self._stream[2:] = self._cell.centre
        self._cmd(f"""
            units lj
            dimension 2
            atom_style sphere
            atom_modify map array
            boundary {px} {py} p
            comm_modify vel yes
            region box block {_num(x0)} {_num(x1)} {_num(y0)} {_num(y1)} -0.5 0.5
            create_box {nmat} box
            pair_style granular
            neighbor {_num(self._skin)} bin
            neigh_modify delay 0 every 1 check yes
            thermo 0
        """)
        for a in range(nmat):
            for b in range(a, nmat):
                self._cmd(f"pair_coeff {a + 1} {b + 1} {self._pair_coeff(a, b)}")
        self._cmd(f"timestep {_num(self._dt / self._substeps)}")
        self._steps = 0  # LAMMPS steps run on this instance
        self._ids = np.zeros(0, np.int64)
        self._r = np.zeros(0)
        self._mat = np.zeros(0, np.int64)
        self._next_id = 1
        self._groups: set[int] = set()
        self._wall_fixes: dict[tuple[int, int], str] = {}
        nw = len(self.wall_names)
        self._wp0 = np.asarray(s["wall_position"], float).reshape(nw, 2).copy()
        self._wang0 = np.asarray(s["wall_angle"], float).reshape(nw).copy()
        self._wvel = np.asarray(s["wall_velocity"], float).reshape(nw, 2).copy()
        self._wspin = np.asarray(s["wall_spin"], float).reshape(nw).copy()
        self._wstep0 = np.zeros(nw, np.int64)
        self._platen = None
        if self._platen_wall is not None:
            k = self._platen_wall
            state = s.get("platen")
            if state is None:  # its spring relaxed: the driver where the wall is
                state = np.array([*self._wp0[k], *self._wvel[k], *self._wp0[k], *self._wvel[k]])
            self._platen = PlatenDriver(lmp, k, float(self._wang0[k]), self._platen_mass,
                                        self.scene.platen.stiffness, self._platen_dashpot,
                                        state, self._mpi)
            self._wp0[k] = state[bodies.PX:bodies.PY + 1]
            self._wvel[k] = state[bodies.DVX:bodies.DVY + 1]  # the driver's: what steps set
            self._wspin[k] = 0.0  # a platen moves along its normal only (as ball's)
            self._cmd(self._platen.variables())
        for k in range(nw):
            self._move_wall(k)
            # a wall across a periodic side (model.Cell: it spans the cell) reaches past it,
            # so that a disc LAMMPS has not yet wrapped back into the box still meets it
            past = self._thick if self._cell is not None and self._cell.periodic.any() else 0.0
            self._cmd(f"region wall{k} block {_num(-past)} {_num(self._wlen[k] + past)} "
                      f"{_num(-self._thick)} 0 "
                      f"INF INF side out units box move v_wx{k} v_wy{k} NULL "
                      f"rotate v_wa{k} 0 0 0 0 0 1")
        if self._platen is not None:
            self._platen.place()
        self._roll = None
        if self.scene.rollers:
            self._roll = RollerDriver(lmp, s.get("rollers", initial_state(self.scene.rollers)),
                                      roller_settings(self.scene.rollers,
                                                                         self._materials),
                                      self._mpi)
            for k, radius in enumerate(self._roll_radius):
                self._cmd(self._roll.variables(k))
                self._cmd(self._roll.region(k, radius))
            self._roll.place()
        self._add_atoms(s["x"], s["r"], s["v"], s["w"], s["mat"])
        self._cmd("fix integrate all nve/sphere disc")
        self._cmd("fix motion all external pf/callback 1 1")
        self._cb = CallbackMotion(lmp)
        self._set_motion()
        self._cmd("fix flat all enforce2d")
        self._cmd("compute pairs all pair/local dist force p1 p2 p10 p11")
        self._cmd("compute pair_ids all property/local patom1 patom2")
        self._fresh = True  # no step yet: no forces
        self._deform: str | None = None  # the cell's fix deform command in force
        self._dirty_atoms = True  # LAMMPS has no lists of the discs until a run
        self._box_before = None if self._cell is None else self._cell.box.copy()
        self._cache: dict = {}

    def _pair_coeff(self, a: int, b: int) -> str:
        """pair_coeff / wall fix arguments of the scene's contact law between materials a and
        b (its ContactLaw.lammps)."""
        rows = self._law.rows(self._materials, [a, b])
        text = self._law.lammps(rows[0], rows[1], self._zeta)
        if self._rolling:
            text += " " + _rolling_sds(rows, self._law.rolling_column)
        return text

    def _cmd(self, text: str, running: bool = False) -> None:
        """LAMMPS commands. A LAMMPS error inside a run is a SimulationError (lost atoms: an
        escape), one while setting up a SceneError; either is one line."""
        if not running:
            self._dirty = True  # the next run sets LAMMPS up anew
        try:
            self._lmp.commands_string(text)
        except Exception as exc:  # LAMMPS raises its own Exception class
            msg = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
            if not running:
                raise SceneError(f"LAMMPS refused the scene: {msg}") from None
            if "Lost atoms" in msg:
                raise SimulationError(f"a disc left LAMMPS's box ({msg}): it passed through a "
                                      "wall", "escape") from None
            if "Out of range atoms" in msg or "nan" in msg.lower():
                raise SimulationError(f"LAMMPS stopped: {msg}", "nan") from None
            raise SimulationError(f"LAMMPS stopped: {msg}") from None

    def _move_wall(self, k: int) -> None:
        """Wall k's point and angle as LAMMPS variables of the step, from where it is now."""
        h = self._dt / self._substeps
        p, a = self._wall_now(k)
        self._wp0[k], self._wang0[k], self._wstep0[k] = p, a, self._steps
        dt = f"(step-{self._steps})*{_num(h)}"
        if k != self._platen_wall:  # the platen's point is the callback's (made in _build)
            self._cmd(f"variable wx{k} equal {_num(p[0])}+{_num(self._wvel[k, 0])}*{dt}\n"
                      f"variable wy{k} equal {_num(p[1])}+{_num(self._wvel[k, 1])}*{dt}")
        self._cmd(f"variable wa{k} equal {_num(a)}+{_num(self._wspin[k])}*{dt}")

    def _wall_now(self, k: int) -> tuple[np.ndarray, float]:
        """Wall k's point and angle at the current step (as LAMMPS's variables give them)."""
        t = (self._steps - self._wstep0[k]) * (self._dt / self._substeps)
        angle = float(self._wang0[k] + self._wspin[k] * t)
        if k == self._platen_wall:
            return self._platen.state[bodies.PX:bodies.PY + 1].copy(), angle
        return self._wp0[k] + self._wvel[k] * t, angle

    def _add_atoms(self, x, r, v, w, mat) -> None:
        """Create discs (IDs after every existing one), their mass, radius and spin, and the
        wall fixes for materials not seen yet. In a periodic cell a disc outside it (a
        fragment laid across a side) is made at its image inside, and its velocity (relative
        to the cell's mean field) is given the mean field the others' hold."""
        x = np.asarray(x, float).reshape(-1, 2)
        r = np.asarray(r, float).reshape(-1)
        v = np.asarray(v, float).reshape(-1, 2)
        if self._cell is not None:
            x = periodic_mod.wrap(x, *self._cell.geometry())
            v = v + self._mean_field(x)
        w = np.asarray(w, float).reshape(-1)
        mat = np.asarray(mat, np.int64).reshape(-1)
        n = len(r)
        if n == 0:
            return
        ids = np.arange(self._next_id, self._next_id + n, dtype=np.int64)
        self._next_id += n
        x3 = np.zeros((n, 3))
        x3[:, :2] = x
        v3 = np.zeros((n, 3))
        v3[:, :2] = v
        lmp = self._lmp
        self._dirty = True
        self._dirty_atoms = True  # LAMMPS has no lists of the new discs until a run
        made = lmp.create_atoms(n, ids.tolist(), (mat + 1).tolist(), x3.ravel().tolist(),
                                v3.ravel().tolist())
        if made != n:
            raise SimulationError(f"LAMMPS created {made} of {n} discs: some lie outside its "
                                  "box", "escape")
        mass = disc_masses(self._materials, r, mat)
        idc = (ctypes.c_int * n)(*ids.tolist())
        lmp.scatter_atoms_subset("radius", 1, 1, n, idc, (ctypes.c_double * n)(*r.tolist()))
        lmp.scatter_atoms_subset("rmass", 1, 1, n, idc, (ctypes.c_double * n)(*mass.tolist()))
        om = np.zeros((n, 3))
        om[:, 2] = w
        lmp.scatter_atoms_subset("omega", 1, 3, n, idc,
                                 (ctypes.c_double * (3 * n))(*om.ravel().tolist()))
        self._ids = np.concatenate([self._ids, ids])
        self._r = np.concatenate([self._r, r])
        self._mat = np.concatenate([self._mat, mat])
        for m in sorted(set(mat.tolist())):
            # a group per material holds its discs (re-issued: adds the new atoms of the type)
            self._cmd(f"group mat{m} type {m + 1}")
            self._groups.add(m)
        nw = len(self.wall_names)
        for m in sorted(self._groups):
            for k in range(len(self._bmat)):
                if (k, m) not in self._wall_fixes:
                    fid = f"wall{k}_{m}"
                    region = f"wall{k}" if k < nw else f"roll{k - nw}"
                    self._cmd(f"fix {fid} mat{m} wall/gran/region granular "
                              f"{self._pair_coeff(m, int(self._bmat[k]))} region {region} "
                              "contacts")
                    self._wall_fixes[(k, m)] = fid
                    if k >= nw:
                        self._roll.fixes.append((k - nw, m, fid.encode()))
                    elif k == self._platen_wall:
                        self._platen.fixes.append((m, fid.encode()))
                    self._reorder_fixes()

    def _reorder_fixes(self) -> None:
        """LAMMPS calls post_force in the order the fixes were defined: the motion callback and
        enforce2d must come after every wall fix."""
        if getattr(self, "_cb", None) is None:
            return
        self._cmd("unfix motion\nunfix flat\nfix motion all external pf/callback 1 1")
        self._cb = CallbackMotion(self._lmp)
        self._set_motion()
        self._cmd("fix flat all enforce2d")

    def _set_motion(self) -> None:
        cb = self._cb
        cb.h = float(self._dt / self._substeps)
        cb.alpha = float(self._alpha)  # floats, as compile_first compiled the kernel for
        cb.local_damping = float(self.scene.damping.local)
        cb.cap = float(self._vcap)
        cb.gx, cb.gy = float(self._gravity[0]), float(self._gravity[1])
        cb.stream = self._stream  # the engine's: a rebuilt callback holds the same field
        cb.rollers = self._roll
        cb.platen = self._platen
        cb.rotation = self._rotation

    def _mean_field(self, x: np.ndarray) -> np.ndarray:
        """The cell's mean field u = E (x - c) that LAMMPS's velocities hold at x (N, 2)."""
        return self._stream[:2] * (x - self._stream[2:])

    def _mass(self) -> np.ndarray:
        return disc_masses(self._materials, self._r, self._mat)

    def _close(self) -> None:
        lmp = getattr(self, "_lmp", None)
        if lmp is not None:
            self._cb = None
            lmp.close()
            self._lmp = None

    def __del__(self):
        try:
            self._close()
        except Exception:
            pass

    # ----------------------------------------------------------------- protocol
    @property
    def n(self) -> int:
        return len(self._r)

    @property
    def dt(self) -> float:
        return self._dt

    @property
    def substeps(self) -> int:
        return self._substeps

    def step(self, cycles: int) -> StepReport:
        """Advance `cycles` cycles (one LAMMPS run; on the biaxial cell path one run per
        `servo_every` cycles, the servo's rate set before each), then check what LAMMPS
        cannot check inside it: finite values, discs behind a wall, the overlap limit, the
        cell's size."""
        if cycles <= 0:
            return StepReport(0.0, 0.0, 0)
        if self._cell is None or not self._cell.servo_on:
            return self._run(cycles)
        done = 0
        while True:
            k = min(self._servo_every, cycles - done)
            self._cell.servo(self._dt / self._substeps, k * self._substeps)
            try:
                report = self._run(k)
            except SimulationError as exc:
                exc.cycle_in_stretch = done + getattr(exc, "cycle_in_stretch", k)
                raise
            done += k
            if done == cycles:
                return report

    def _run(self, cycles: int) -> StepReport:
        """One LAMMPS run of `cycles` cycles and the checks after it."""
        steps = cycles * self._substeps
        allowed = self._strain(steps) if self._cell is not None else steps
        self._set_motion()
        self._cache = {}
        nlocal = self._lmp.extract_global("nlocal")
        if self._dirty:
            # LAMMPS sets up anew and recomputes the forces at the discs' v(n+1/2): the
            # callback then makes its half-kick the whole step
            self._cb.setup = True
            pre = "yes"
        else:
            # nothing changed since the last run: LAMMPS continues where its last step left
            # off (no set-up), so its mid-step velocities are put back first
            self._cb.untick(nlocal, -1.0)
            self._cb.setup = False
            pre = "no"
        if allowed:
            self._cmd(f"run {allowed} pre {pre} post no", running=True)
            # LAMMPS's half-kick off again (the atoms may have moved ranks)
            self._cb.untick(self._lmp.extract_global("nlocal"))
        elif pre == "no":
            self._cb.untick(nlocal)  # nothing ran: take back the half-kick put back above
        for body in (self._roll, self._platen):
            if body is not None:
                body.settle()  # back where the discs are: the next set-up steps it again
        # a straining cell sets up every run (fix deform takes its start from the box then),
        # and so do rollers and the platen (bodies.py)
        self._dirty = self._deform is not None or self._roll is not None or (
            self._platen is not None)
        self._steps += allowed
        self._fresh = False
        self._cache = {}
        self._account_energy()
        if self._cell is not None:
            self._strained()
        report = self._check(cycles)
        if allowed < steps:
            side = min(float(s) for s, p in zip(self._cell.box[2:], self._cell.periodic,
                                                strict=True) if p)
            exc = SimulationError(
                f"the periodic cell shrank to {side:.4g}, below twice the largest disc's "
                f"diameter {4.0 * float(self._r.max()):.4g}: a disc could now touch two images "
                "of another; stop the loading earlier (fewer cycles or a lower strain_rate)",
                "cell")
            exc.cycle_in_stretch = max(1, -(-allowed // self._substeps))
            raise exc
        return report

    # ----------------------------------------------------------------- the periodic cell
    def _strain(self, steps: int) -> int:
        """Set the cell's path up for a run of `steps` steps: the velocities given the mean
        field of its strain rates (the relative ones kept), fix deform for them; returns how
        many of the steps the cell can take before a side is below twice the largest
        diameter (as the ball kernel, the run stops on the step that takes it there)."""
        cell, h = self._cell, self._dt / self._substeps
        allowed = cell.steps_allowed(h, steps, 4.0 * float(self._r.max()))
        rates = list(cell.erates(h, max(allowed, 1)))
        if rates != list(self._stream[:2]):  # the mean field at the run's first step
            self._cb.rebase(self._lmp.extract_global("nlocal"), *rates)
            self._dirty = True
        command = cell.deform(h, max(allowed, 1))
        if self._deform is not None:
            self._cmd("unfix deform")
        if command is not None:  # for this run: its erates end it at the kernel's sides
            self._cmd(command)
        self._deform = command
        self._cb.deform = None if command is None else (*rates, self._steps)
        if command is not None and not self._dirty_atoms:
            # the contact stress at the run's start, for the work over it (after a change of
            # the discs, the last run's end stands for it: LAMMPS has no lists of them yet)
            cell.contact_stress = self._now("stress")["contact"]
        self._box_before = cell.box.copy()
        return allowed

    def _strained(self) -> None:
        """After a run: the cell's box as LAMMPS left it, its stress, and the work of its
        strain over the run."""
        cell = self._cell
        lo, hi = self._lmp.extract_box()[:2]
        # along a periodic side LAMMPS's box is the cell; along a walled one it is the wide,
        # shrink-wrapped box, and the cell stays the scene's
        now = np.array([lo[0], lo[1], hi[0] - lo[0], hi[1] - lo[1]], dtype=float)
        cell.box = np.where(np.tile(cell.periodic, 2), now, cell.box)
        self._dirty_atoms = False
        if self._deform is None and not cell.servo_on:
            return
        s = self._now("stress")
        cell.add_work(s["contact"], self._box_before)
        cell.contact_stress = s["contact"]
        cell.stress, cell.stiff_x = s["total"], s["stiff_x"]

    def cell(self) -> dict | None:
        """The periodic cell now (as BallEngine.cell gives it), None without one."""
        if self._cell is None:
            return None
        if not self._fresh and not self._dirty_atoms:
            s = self._now("stress")
            self._cell.stress, self._cell.stiff_x = s["total"], s["stiff_x"]
        return self._cell.report(self._dt / self._substeps)

    # ----------------------------------------------------------------- rollers
    def rollers(self) -> list[dict]:
        """Each roller now (as BallEngine.rollers gives them): where the discs are, the bed's
        force and moment on it at the last step, its work on the bed."""
        return [] if self._roll is None else self._roll.report(self._roll_radius)

    def set_roller_motion(self, roller: int, velocity, spin: float = 0.0) -> None:
        """A roller's kinematic parts move at `velocity` and spin at `spin` from now on (its
        free parts keep their own motion)."""
        ro, s = self.scene.rollers[roller], self._roll.state
        if ro.translate == "kinematic":
            s[roller, [bodies.VX, bodies.VY]] = np.asarray(velocity, float)
        if ro.rotate == "kinematic":
            s[roller, bodies.SPIN] = float(spin)
        self._roll.before[roller] = s[roller]

    def set_cell_loading(self, on: bool) -> None:
        """Start (or stop) the cell's loading path from the next run."""
        if self._cell is not None:
            self._cell.loading = bool(on)

    def _check(self, cycles: int) -> StepReport:
        d = self._now("discs")
        bad = ~(np.isfinite(d["x"]).all(1) & np.isfinite(d["v"]).all(1) & np.isfinite(d["w"]))
        if bad.any():
            exc = SimulationError(f"disc {int(np.flatnonzero(bad)[0])}: position or velocity "
                                  "became NaN or infinite", "nan")
            exc.cycle_in_stretch = cycles
            raise exc
        p0, ang = self._wall_geometry()
        behind = discs_behind_walls(d["x"], p0, ang, self._wlen)
        if behind is not None:
            i, k = behind
            exc = SimulationError(
                f"disc {i} passed through wall {self.wall_names[k]!r} (at x = "
                f"{d['x'][i].round(3).tolist()}): the step is too large for its speed, or the "
                "wall moves too fast (found at the end of the stretch)", "escape")
            exc.cycle_in_stretch = cycles
            raise exc
        ratio = self._max_overlap(d)
        if ratio > self._overlap_limit:
            exc = SimulationError(
                f"runaway overlap: {ratio:.3f} of the smaller radius (limit "
                f"{self._overlap_limit}); the bed is loaded beyond what the contact stiffness "
                "can carry, or the timestep is unstable", "overlap")
            exc.cycle_in_stretch = cycles
            raise exc
        return StepReport(ratio, self._kinetic(d), 0)

    def _max_overlap(self, d) -> float:
        """The largest overlap / smaller radius over the contacts now."""
        pr = self._now("pairs")
        (wd, _, _, _, q), _ = self._now("walls")
        r = d["r"]
        i, j = pr["a"], pr["b"]
        ratio = 0.0
        if len(i):
            dist = self._distance(d["x"][j] - d["x"][i])
            ratio = float(np.max((r[i] + r[j] - dist) / np.minimum(r[i], r[j])))
        if len(wd):
            dist = np.hypot(*(q - d["x"][wd]).T)
            ratio = max(ratio, float(np.max((r[wd] - dist) / r[wd])))
        return ratio

    def _distance(self, sep: np.ndarray) -> np.ndarray:
        """|sep| of centre separations (P, 2), through the nearest image in a periodic cell."""
        if self._cell is not None:
            _, lengths, periodic = self._cell.geometry()
            sep = periodic_mod.nearest_image(sep, lengths, periodic)
        return np.hypot(*sep.T)

    def _kinetic(self, d) -> float:
        m = self._mass()
        return 0.5 * float(np.sum(m * np.sum(d["v"] ** 2, axis=1))
                           + np.sum(0.5 * m * d["r"] ** 2 * d["w"] ** 2))

    # ----------------------------------------------------------------- reading
    def _now(self, what: str):
        """A read shared until the next change (every read is collective under MPI)."""
        if what not in self._cache:
            self._cache[what] = {"discs": self._read_discs, "pairs": self._read_pairs,
                                 "lists": self._read_lists, "walls": self._read_walls,
                                 "stress": self._read_stress}[what]()
        return self._cache[what]

    def _gather(self, name: str, kind: int, count: int) -> np.ndarray:
        """A per-atom quantity of every disc, in disc order (atom-ID order)."""
        lmp = self._lmp
        n = self.n
        ids = np.ctypeslib.as_array(lmp.gather_concat("id", 0, 1), shape=(n,)).astype(np.int64)
        raw = lmp.gather_concat(name, kind, count)
        a = np.ctypeslib.as_array(raw, shape=(n * count,)).copy()
        a = a.reshape(n, count) if count > 1 else a
        order = np.argsort(ids)
        if not np.array_equal(ids[order], self._ids):
            raise SimulationError(f"LAMMPS holds {len(ids)} discs where crushbed has {n}: a "
                                  "disc was lost", "escape")
        return a[order]

    def _read_discs(self) -> dict[str, np.ndarray]:
        """The discs as the ball engine holds them: in a periodic cell each centre in the
        primary cell (LAMMPS wraps an atom only when it rebuilds its lists) and each velocity
        relative to the cell's mean field (taken at the centre LAMMPS holds)."""
        if self.n == 0:
            z = np.zeros((0, 2))
            return {"x": z, "r": np.zeros(0), "v": z, "w": np.zeros(0),
                    "material": self._mat.copy()}
        x = self._gather("x", 1, 3)[:, :2].copy()
        v = self._gather("v", 1, 3)[:, :2].copy()
        w = self._gather("omega", 1, 3)
        if self._cell is not None:
            v -= self._mean_field(x)
            x = periodic_mod.wrap(x, *self._cell.geometry())
        return {"x": x, "r": self._r.copy(), "v": v, "w": w[:, 2].copy(),
                "material": self._mat.copy()}

    def _local_array(self, cid: str, cols: int) -> np.ndarray:
        """A local compute's rows on this rank, gathered from every rank (rank order)."""
        mod = self._mod
        a = self._lmp.numpy.extract_compute(cid, mod.LMP_STYLE_LOCAL, mod.LMP_TYPE_ARRAY)
        a = np.zeros((0, cols)) if a is None else np.array(a, dtype=float).reshape(-1, cols)
        if self._mpi is not None:
            a = np.concatenate(self._mpi.allgather(a)).reshape(-1, cols)
        return a

    def _read_pairs(self) -> dict[str, np.ndarray]:
        """Touching disc pairs from compute pair/local (its rows and property/local's are the
        same pairs in the same order), each from the smaller index a to b, sorted: their
        distance, the branch from a to b (through the nearest image in a periodic cell, as
        LAMMPS sees it), the whole force on b (springs and dashpots) and the tangential force
        on a along a's tangent."""
        pairs = self._local_array("pairs", 6)   # dist, force, fs x, y, and x_i - x_j
        ids = self._local_array("pair_ids", 2)
        idx = np.searchsorted(self._ids, ids.astype(np.int64))
        idx = np.clip(idx, 0, max(self.n - 1, 0))
        r = self._r
        ok = (len(self._ids) > 0) & (self._ids[idx[:, 0]] == ids[:, 0]) & (
            self._ids[idx[:, 1]] == ids[:, 1]) if len(ids) else np.zeros(0, bool)
        i, j = idx[ok, 0], idx[ok, 1]
        p = pairs[ok]
        touching = p[:, 0] < r[i] + r[j]
        i, j, p = i[touching], j[touching], p[touching]
        # orient from the smaller index: n from a to b is -sgn (x_i - x_j) / dist
        flip = i > j
        sgn = np.where(flip, -1.0, 1.0)
        a, b = np.where(flip, j, i), np.where(flip, i, j)
        dist = p[:, 0]
        n = -sgn[:, None] * p[:, 4:6] / dist[:, None]
        # LAMMPS's forces are on atom I of its row: the normal one along x_i - x_j, the
        # tangential one (fs x, y); on a they are sgn times those, on b minus that
        on_i = p[:, 1:2] * p[:, 4:6] / dist[:, None] + p[:, 2:4]
        fs = sgn * (p[:, 2] * -n[:, 1] + p[:, 3] * n[:, 0])
        order = np.lexsort((b, a))
        return {"a": a[order], "b": b[order], "dist": dist[order],
                "branch": (n * dist[:, None])[order], "force": (-sgn[:, None] * on_i)[order],
                "fs": fs[order]}

    def _read_lists(self):
        """Touching disc pairs (i, j, fn, fs; i < j, sorted), fn the normal spring's force as
        the ball engine reports it (pair/local's `force` is LAMMPS's whole normal force, the
        dashpot's part included)."""
        pr = self._now("pairs")
        a, b = pr["a"], pr["b"]
        r = self._r
        rows = self._law.rows(self._materials, self._mat)
        fn = self._law.normal_force(rows[a], rows[b], r[a] + r[b] - pr["dist"],
                                    effective_radius(r[a], r[b]))
        return a, b, fn, pr["fs"]

    def _read_walls(self):
        """Disc-wall contacts (disc, wall, fn, fs, point) and the force on each wall, from
        the wall fixes' per-atom contact output (flag, force on the disc, contact point). In a
        periodic cell the point is taken to the disc's side of the cell, as the disc is."""
        d = self._now("discs")
        nw = len(self.wall_names)
        force = np.zeros((nw, 2))
        rows = []
        for (k, m), fid in sorted(self._wall_fixes.items()):  # walls, then rollers
            a = self._gather(f"f_{fid}", 1, 8) if self.n else np.zeros((0, 8))
            on = np.flatnonzero((a[:, 0] > 0) & (self._mat == m))
            if not len(on):
                continue
            fxy = a[on, 1:3]
            if k < nw:
                force[k] -= fxy.sum(axis=0)
            off = a[on, 4:6] - d["x"][on]
            if self._cell is not None:
                _, lengths, periodic = self._cell.geometry()
                off = periodic_mod.nearest_image(off, lengths, periodic)
            dist = np.hypot(off[:, 0], off[:, 1])
            n = off / np.where(dist > 0, dist, 1.0)[:, None]
            pa, pb = self._law.rows(self._materials, [m, int(self._bmat[k])])
            # the spring, as the pairs report it
            fn = self._law.normal_force(pa, pb, d["r"][on] - dist,
                                        self._body_radius(np.full(len(on), k), on))
            fs = fxy[:, 1] * n[:, 0] - fxy[:, 0] * n[:, 1]  # along t = (-n_y, n_x)
            rows.append((on, np.full(len(on), k), fn, fs, d["x"][on] + off, fxy))
        if rows:
            disc, wall, fn, fs, q, fxy = (np.concatenate(c) for c in zip(*rows, strict=True))
            order = np.lexsort((wall, disc))
            disc, wall, fn, fs, q = disc[order], wall[order], fn[order], fs[order], q[order]
            fxy = fxy[order]
        else:
            disc = wall = np.zeros(0, np.int64)
            fn = fs = np.zeros(0)
            q = fxy = np.zeros((0, 2))
        self._cache["wall_pull"] = fxy.reshape(-1, 2)  # the whole force on each disc
        return (disc.astype(np.int64), wall.astype(np.int64), fn, fs, q.reshape(-1, 2)), force

    def _roller_extent(self, state) -> list:
        """(centre, radius) of each roller of a state (K, SIZE) for the box; None: the
        scene's."""
        if state is None:
            return [(ro.centre, ro.radius) for ro in self.scene.rollers]
        return [(s[[bodies.CX, bodies.CY]], rad)
                for s, rad in zip(state, self._roll_radius, strict=True)]

    def _body_radius(self, body: np.ndarray, disc: np.ndarray) -> np.ndarray:
        """The effective radius of each disc `disc` against its body `body` (walls, then
        rollers), as LAMMPS's contact law takes it: a wall's, the disc's; a roller's (a
        cylinder region), r 2R / (r + 2R), where the ball engine takes r R / (r + R)
        (measured: a disc at rest on two rolls under Hertz's law balances its weight at that
        radius; docs/engines.md)."""
        r = self._r[disc]
        body = np.asarray(body, np.int64)
        roll = body >= len(self.wall_names)
        radius = np.zeros(len(body))
        radius[roll] = np.asarray(self._roll_radius)[body[roll] - len(self.wall_names)]
        return np.where(roll, effective_radius(r, 2.0 * radius), r)

    def _read_stress(self) -> dict:
        """The periodic cell's stress now, compressive positive (cell.py): the contacts' part
        (pairs and walls, each contact's whole force) over the cell's area, and with the
        kinetic part of the velocities relative to the mean field; and the contacts'
        stiffness against a strain in x, sum k_n n_x^2 d_x^2 / A (the servo's)."""
        cell = self._cell
        pr = self._now("pairs")
        (wd, _, _, _, q), _ = self._now("walls")
        d = self._now("discs")
        contact = love_weber(pr["branch"], pr["force"])
        if len(wd):
            contact += love_weber(q - d["x"][wd], -self._cache["wall_pull"])
        m, v = self._mass(), d["v"]
        kinetic = np.array([np.sum(m * v[:, 0] ** 2), np.sum(m * v[:, 1] ** 2),
                            np.sum(m * v[:, 0] * v[:, 1])])
        a, b, r = pr["a"], pr["b"], self._r
        rows = self._law.rows(self._materials, self._mat)
        k = self._law.normal_stiffness(rows[a], rows[b], r[a] + r[b] - pr["dist"],
                                       effective_radius(r[a], r[b]))
        nx = pr["branch"][:, 0] / np.where(pr["dist"] > 0, pr["dist"], 1.0)
        area = cell.area
        return {"contact": contact / area, "total": (contact + kinetic) / area,
                "stiff_x": float(np.sum(k * nx**2 * pr["branch"][:, 0] ** 2)) / area}

    def discs(self) -> dict[str, np.ndarray]:
        return {k: v.copy() for k, v in self._now("discs").items()}

    def contacts(self) -> contacts_mod.Contacts:
        d = self._now("discs")
        params = self._law.rows(self._materials, d["material"])
        walls = self._law.rows(self._materials, self._bmat)
        if self._fresh:  # no step yet, so no forces (the ball engine reports none either)
            e, z = np.zeros(0, np.int64), np.zeros(0)
            return contacts_mod.build(d["x"], d["r"], params, e, e, z, z, e, e, z, z,
                                      np.zeros((0, 2)), walls, law=self._law)
        i, j, fn, fs = self._now("lists")
        (wd, wk, wfn, wfs, q), _ = self._now("walls")
        return contacts_mod.build(d["x"], d["r"], params, i, j, fn, fs, wd, wk, wfn, wfs, q,
                                  walls, law=self._law,
                                  cell=None if self._cell is None else self._cell.geometry())

    def wall_forces(self) -> np.ndarray:
        if self._fresh:
            return np.zeros((len(self.wall_names), 2))
        return self._now("walls")[1].copy()

    def _wall_geometry(self) -> tuple[np.ndarray, np.ndarray]:
        nw = len(self.wall_names)
        p0 = np.zeros((nw, 2))
        ang = np.zeros(nw)
        for k in range(nw):
            p0[k], ang[k] = self._wall_now(k)
        return p0, ang

    def wall_segments(self) -> list[tuple[np.ndarray, np.ndarray]]:
        p0, ang = self._wall_geometry()
        u = np.stack([np.cos(ang), np.sin(ang)], axis=1)
        return [(p0[k].copy(), p0[k] + self._wlen[k] * u[k]) for k in range(len(p0))]

    def set_wall_motion(self, wall: int, velocity, spin: float = 0.0) -> None:
        p, a = self._wall_now(wall)  # where the old motion has brought it
        self._wp0[wall], self._wang0[wall], self._wstep0[wall] = p, a, self._steps
        self._wvel[wall] = np.asarray(velocity, dtype=float)
        self._wspin[wall] = float(spin)
        if wall == self._platen_wall:  # the platen's driver moves so; the platen never turns
            self._wspin[wall] = 0.0
            for s in (self._platen.state, self._platen.before):
                s[bodies.DVX:bodies.DVY + 1] = self._wvel[wall]
        self._move_wall(wall)

    # ----------------------------------------------------------------- breakage
    def replace_discs(self, parents, x, r, v, w, material) -> None:
        """Delete the parents' atoms (their contacts and shear histories go with them; the
        other atoms keep theirs) and create the new discs after every other disc: a break's
        fragments, a feed's discs (no parents), or none (an outlet's discharge)."""
        parents = np.asarray(parents, dtype=np.int64)
        if len(parents) == 0 and len(np.asarray(r).reshape(-1)) == 0:
            return
        keep = surviving_order(self.n, parents)
        self._dirty_atoms = True  # LAMMPS has no lists of the changed discs until a run
        if len(parents):
            gone = " ".join(str(int(i)) for i in self._ids[parents])
            self._cmd(f"group gone id {gone}\ndelete_atoms group gone compress no\n"
                      "group gone delete")
        self._ids = self._ids[keep]
        self._r = self._r[keep]
        self._mat = self._mat[keep]
        self._add_atoms(x, r, v, w, material)
        self._cache = {}
        self._x_then = np.concatenate([self._x_then[keep], np.asarray(x, float).reshape(-1, 2)])
        self._adapt_timestep()

    def _adapt_timestep(self) -> None:
        """Thesis 4.2.3, as the ball engine: the scene's after_breakage policy for the lighter
        fragments (sub-steps or a shorter cycle), and with sub-steps "auto" as many more as
        keep their spins stable under stuck contacts; the walls' variables are re-anchored to
        the new step."""
        m_min = float(self._mass().min())
        self._k_max = max(self._k_max, self._stiffest(self._mat, self._r))
        h_need = frac_step(m_min, self._k_max, self._frac)
        old = self._dt / self._substeps
        walls = [self._wall_now(k) for k in range(len(self.wall_names))]  # at the old step
        self._dt, self._substeps = after_breakage(self._policy, self._dt, self._substeps,
                                                  h_need)
        if self._auto_substeps:
            n, rule = stuck_spin_substeps(max(m.friction for m in self._materials), self._dt,
                                          m_min, self._k_max, self._zeta, implicit=False)
            if n > self._substeps:
                self._substeps, self._substeps_rule = n, rule + " (after breakage)"
        h = self._dt / self._substeps
        if h != old:
            for k, (p, a) in enumerate(walls):
                self._wp0[k], self._wang0[k], self._wstep0[k] = p, a, self._steps
            self._cmd(f"timestep {_num(h)}")
            for k in range(len(self.wall_names)):
                self._move_wall(k)
        self._warn_stuck_spin(m_min)
        said = step_above_limit(h, self.stable_step(m_min), float(self._r.min()))
        if said and self._check_step:
            raise SimulationError(said, "step")

    # ----------------------------------------------------------------- energy
    def _mark_energy(self) -> None:
        self._x_then = self._now("discs")["x"].copy()
        self._mid_then = self._midpoints()
        self._force_then = np.zeros((len(self.wall_names), 2))

    def _midpoints(self) -> np.ndarray:
        segs = self.wall_segments()
        return np.array([0.5 * (a + b) for a, b in segs]).reshape(-1, 2)

    def _account_energy(self) -> None:
        """The walls' and gravity's work over the stretch just ended, from its two ends (the
        forces are read only there): a wall's mean force times its midpoint's travel, gravity's
        m g times each disc's travel."""
        force = -self.wall_forces()
        mid = self._midpoints()
        self._wall_work += np.sum(0.5 * (force + self._force_then) * (mid - self._mid_then),
                                  axis=1)
        x = self._now("discs")["x"]
        travel = x - self._x_then
        if self._cell is not None:  # a disc wrapped across a side has not travelled the side
            _, lengths, periodic = self._cell.geometry()
            travel = periodic_mod.nearest_image(travel, lengths, periodic)
        self._gravity_work += float(np.sum(self._mass()[:, None] * self._gravity * travel))
        self._force_then, self._mid_then, self._x_then = force, mid, x.copy()

    def energy(self) -> dict:
        """Kinetic energy, the springs' energy (k_n d^2 / 2 and Fs^2 / (2 k_s) per contact,
        Fs LAMMPS's tangential force), and the walls' and gravity's work since the run began;
        the losses are the budget's residual."""
        d = self._now("discs")
        elastic = 0.0 if self._fresh else self._spring_energy()
        out = {"kinetic": self._kinetic(d), "elastic": elastic,
               "wall_work": self._wall_work.copy(), "gravity_work": self._gravity_work}
        if self._cell is not None:
            out["cell_work"] = self._cell.work
        if self._roll is not None:
            out["roller_work"] = np.array([ro["work"] for ro in self.rollers()])
        return out

    def _spring_energy(self) -> float:
        """The contact law's energy of the springs at the overlaps now: the normal spring's,
        and the shear force's fs^2 / (2 k_s) at the law's shear stiffness (none where the law
        gives none: then its share is the budget's residual)."""
        i, j, _, fs = self._now("lists")
        (wd, wk, _, wfs, q), _ = self._now("walls")
        d = self._now("discs")
        law, x, r = self._law, d["x"], d["r"]
        rows = law.rows(self._materials, self._mat)
        wrows = law.rows(self._materials, self._bmat)
        pair_d = r[i] + r[j] - self._distance(x[j] - x[i])
        wall_d = r[wd] - np.hypot(*(q - x[wd]).T)
        wall_r = self._body_radius(wk, wd)
        total = 0.0
        for pa, pb, overlap, r_eff, shear in (
                (rows[i], rows[j], pair_d, effective_radius(r[i], r[j]), fs),
                (rows[wd], wrows[wk], wall_d, wall_r, wfs)):
            total += np.sum(law.normal_energy(pa, pb, overlap, r_eff))
            if law.shear_stiffness is not None and len(overlap):
                total += np.sum(shear**2 / (2.0 * law.shear_stiffness(pa, pb, overlap, r_eff)))
        return float(total)

    # ----------------------------------------------------------------- checkpoints
    def get_state(self) -> dict[str, np.ndarray]:
        """Discs, walls, the step and the energy sums. Not LAMMPS's shear histories, which its
        library interface does not give as arrays: a restart has fresh contacts."""
        d = self.discs()
        p0, ang = self._wall_geometry()
        state = {"x": d["x"], "r": d["r"], "v": d["v"], "w": d["w"], "mat": d["material"],
                 "wall_position": p0, "wall_angle": ang, "wall_velocity": self._wvel.copy(),
                 "wall_spin": self._wspin.copy(),
                 "timestep": np.array([self._dt, self._substeps], dtype=float),
                 "wall_work": self._wall_work.copy(),
                 "gravity_work": np.array([self._gravity_work]),
                 "wall_force_then": self._force_then.copy()}
        if self._cell is not None:
            state["cell"] = self._cell.state()
        if self._roll is not None:
            state["rollers"] = self._roll.state.copy()
        if self._platen is not None:
            state["platen"] = self._platen.state.copy()
        state.update({f"portable/{k}": v for k, v in self.portable_state().items()})
        return state

    @staticmethod
    def check_state(state: dict[str, np.ndarray], scene: Scene | None = None,
                    prefix: str = "engine/") -> dict[str, np.ndarray]:
        """`state` (as get_state wrote it; a checkpoint is untrusted) checked before any of it
        reaches LAMMPS: the disc arrays, the walls (W of the scene's), a positive dt with whole
        sub-steps, and the energy sums (all or none). A SceneError names the first array that
        is wrong."""
        a = StateArrays(state, prefix, scene)
        out = check_discs(a)
        for key, shape in (("wall_position", ("W", 2)), ("wall_velocity", ("W", 2)),
                           ("wall_angle", ("W",)), ("wall_spin", ("W",))):
            out[key] = a.get(key, "f", shape)
        ts = out["timestep"] = a.get("timestep", "f", (2,))
        if not ts[0] > 0:
            a.fail("timestep", f"dt {float(ts[0])!r} must be > 0")
        whole(a, "timestep", ts[1], "substeps", 1, MAX_SUBSTEPS)
        if a.has("cell") or (scene is not None and scene.cell is not None):
            c = out["cell"] = a.get("cell", "f", (STATE_SIZE,))
            if not (c[2] > 0 and c[3] > 0):
                a.fail("cell", f"its sides {float(c[2])!r}, {float(c[3])!r} must be > 0")
        if a.has("rollers") or (scene is not None and scene.rollers):
            ro = out["rollers"] = a.get("rollers", "f", ("K", bodies.SIZE))
            if scene is not None and len(ro) != len(scene.rollers):
                a.fail("rollers", f"it holds {len(ro)} rollers, the scene "
                                  f"{len(scene.rollers)}")
        if a.has("platen") or (scene is not None and scene.platen.mode == "spring"):
            out["platen"] = a.get("platen", "f", (bodies.PLATEN_SIZE,))
        if any(a.has(k) for k in ("wall_work", "gravity_work", "wall_force_then")):
            out["wall_work"] = a.get("wall_work", "f", ("W",))
            out["gravity_work"] = a.get("gravity_work", "f", (1,))
            out["wall_force_then"] = a.get("wall_force_then", "f", ("W", 2))
        return out

    def set_state(self, state: dict[str, np.ndarray]) -> None:
        state = self.check_state(state, self.scene)
        self._dt = float(state["timestep"][0])
        if int(state["timestep"][1]) > self._substeps:
            self._substeps = int(state["timestep"][1])
            self._substeps_rule += f"; {self._substeps} as the checkpoint's run had reached"
        self._k_max = self._stiffest(state["mat"], state["r"])
        if self._cell is not None:  # the cell where the run left it
            self._cell.set_state(state["cell"])
        self._extent = self._box(state["x"], state["r"], self.scene.walls, self._cell,
                                 self._roller_extent(state.get("rollers")))
        self._build(state)
        nw = len(self.wall_names)
        self._wall_work = state.get("wall_work", np.zeros(nw)).copy()
        self._gravity_work = float(state.get("gravity_work", [0.0])[0])
        self._mark_energy()
        self._force_then = state.get("wall_force_then", np.zeros((nw, 2))).copy()
        self._warn_stuck_spin(float(self._mass().min()))

    def portable_state(self) -> dict[str, np.ndarray]:
        d = self.discs()
        p0, ang = self._wall_geometry()
        velocity = self._wvel.copy()
        if self._platen is not None:  # the platen's own velocity, as ball's portable state
            velocity[self._platen_wall] = self._platen.state[bodies.PVX:bodies.PVY + 1]
        out = {"x": d["x"], "r": d["r"], "v": d["v"], "w": d["w"], "mat": d["material"],
               "wall_p0": p0, "wall_angle": ang, "wall_velocity": velocity,
               "wall_spin": self._wspin.copy()}
        if self._roll is not None:
            s = self._roll.state
            out.update(roller_x=s[:, [bodies.CX, bodies.CY]].copy(),
                       roller_angle=s[:, bodies.ANGLE].copy(),
                       roller_velocity=s[:, [bodies.VX, bodies.VY]].copy(),
                       roller_spin=s[:, bodies.SPIN].copy())
        return out

    def load_portable(self, state: dict[str, np.ndarray]) -> None:
        """Start from another engine's state, with fresh contacts; the arrays are checked
        first (engines.check_portable): the walls must be the scene's."""
        s = check_portable(state, self.scene)
        self._k_max = self._stiffest(s["mat"], s["r"])
        rollers = initial_state(self.scene.rollers)
        if "roller_x" in s:  # where the other engine left them
            rollers[:, [bodies.CX, bodies.CY]] = s["roller_x"]
            rollers[:, bodies.ANGLE] = s["roller_angle"]
            rollers[:, [bodies.VX, bodies.VY]] = s["roller_velocity"]
            rollers[:, bodies.SPIN] = s["roller_spin"]
        self._extent = self._box(s["x"], s["r"], self.scene.walls, self._cell,
                                 self._roller_extent(rollers))
        self._build({"x": s["x"], "r": s["r"], "v": s["v"], "w": s["w"], "mat": s["mat"],
                     "rollers": rollers,
                     "wall_position": s["wall_p0"], "wall_angle": s["wall_angle"],
                     "wall_velocity": s["wall_velocity"], "wall_spin": s["wall_spin"]})
        self._mark_energy()
        self._adapt_timestep()

    def settings(self) -> dict:
        nmat = len(self._materials)
        return {
            "engine": self.name,
            "lammps_version": self.version,
            "mpi_ranks": self.ranks,
            "dt": self._dt,
            "dt_rule": "pinned by the scene" if self._dt_pinned
            else f"FRAC * 2 * sqrt(m_min / k), FRAC = {self._frac}",
            "substeps": self._substeps,
            "substeps_rule": self._substeps_rule,
            "after_breakage": self._policy,
            "stable_step_limit": self.stable_step(),
            "pair_style": "granular",
            "pair_coeff": {f"{self._materials[a].name}-{self._materials[b].name}":
                           self._pair_coeff(a, b) for a in range(nmat) for b in range(a, nmat)},
            "contact_law": "hooke normal spring (series stiffness) with coeff_restitution "
                           "dashpot; linear_history tangential spring, Coulomb limit on the "
                           "whole tangential force (spring and dashpot) at min(mu) * |normal "
                           "spring + dashpot|",
            "contact_damping_fraction_of_critical": self._zeta,
            "restitution": self._e,
            "restitution_meaning": "e = exp(-pi zeta / sqrt(1 - zeta^2)): LAMMPS's hooke "
                                   "coeff_restitution dashpot is then 2 zeta sqrt(m* k_n); "
                                   "the shear one xt = sqrt(k_s / k_n) times it",
            "walls": "block regions (segment and end faces, side out) moved by equal-style "
                     "variables; fix wall/gran/region per wall and disc material",
            "integrator": "fix nve/sphere disc (I = m R^2 / 2) with a fix external callback "
                          "that makes each step BALL's central differences (eq. 3.4-3.5) with "
                          "explicit dashpots",
            "rotation": self._rotation,
            "global_damping_alpha": self._alpha,
            "global_damping_meaning": "mass-proportional, on velocity and spin, as eq. 3.4-3.5 "
                                      "(in the callback)",
            "velocity_cap": self._vcap,
            "velocity_cap_meaning": "each velocity component clamped to +-cap after the update "
                                    "(in the callback)",
            "gravity": self._gravity.tolist(),
            "skin": self._skin,
            "overlap_limit": self._overlap_limit,
            "check_step": self._check_step,
            "checks": "NaN, discs behind a wall and the overlap limit at the end of each "
                      "stretch; the box's non-periodic sides shrink-wrap (boundary m)",
            "not_matched": "slip caps spring + dashpot (BALL: spring, dashpot off); torque arm "
                           "R - d/2; explicit dashpots; no cohesion, no rolling resistance "
                           "against a roller; a restart starts with fresh contacts",
            **({} if self._cell is None else {
                "cell": "LAMMPS's box periodic along the cell's periodic sides; the path by "
                        "fix deform erate for each run, ending it at the ball kernel's sides "
                        "(1 + e h)^N, with remap v (whole velocities: the contacts see the "
                        "mean field E d; the law of motion acts on the velocity relative to "
                        "it)",
                "cell_servo_every": self._servo_every,
                "cell_servo_meaning": "the biaxial servo's rate in x set between LAMMPS runs "
                                      "of servo_every cycles: servo_gain of sxx's error over "
                                      "a run (the ball kernel: at every step)",
                "cell_work": "the contact stress's work over the strain (the contacts' whole "
                             "forces, dashpots included), trapezoidal between the ends of "
                             "each run"}),
            **platen_settings(self.scene, np.full(len(self.wall_names), self._platen_mass),
                              np.full(len(self.wall_names), self._platen_dashpot)),
        }
