"""The reference engine: the soft-contact BALL law of Cundall & Strack, as Drlik ran it.

Thesis chapter 3 (BALL) and SPEC 2-3: the scene's contact law (crushbed.physics.contact_laws;
BALL's by default: linear normal spring with series stiffness, incremental shear spring with
Coulomb slip and cohesion, a dashpot in parallel with each spring), mass-proportional global
damping, central differences (eq. 3.4-3.5), the velocity cap of 5.8.3 and the automatic timestep
dt = FRAC * 2 * sqrt(m_min / k). The inner loop is compiled (`step.py` and its parts); this
wrapper holds the arrays, the timestep policy and the engine protocol. This engine is the one
every other engine is checked against.

The contact dashpots are integrated implicitly per disc by default (each disc's own velocity at
mid-step, as eq. 3.4-3.5 take it in the global damping; step.py), so that they do not
lower the stable step: with BALL's explicit dashpots a small disc with four or more stuck
contacts spins unstably at FRAC 0.2 (docs/stability.md). `implicit_dashpots = false` runs the
explicit ones.
"""

from __future__ import annotations

import math
import os
import time

import numba
import numpy as np

from crushbed.engines import (
    KERNEL_THREADS_CAP,
    Capabilities,
    Option,
    StepReport,
    check_portable,
    engine_options,
)
from crushbed.engines.ball import cell_kernel, kernel_choice, roller_kernel, rolling, step
from crushbed.engines.ball.kernel_choice import KernelChoice
from crushbed.engines.ball.records import Discs, Report, Rollers, Settings, Springs, Walls
from crushbed.errors import SceneError, SimulationError
from crushbed.model import Scene, disc_masses
from crushbed.physics import contacts as contacts_mod
from crushbed.physics import periodic as periodic_mod
from crushbed.physics.breakage import surviving_order
from crushbed.physics.contact_laws import effective_radius, law_named
from crushbed.physics.state_arrays import MAX_SUBSTEPS, StateArrays, check_discs, whole
from crushbed.physics.timestep import (
    after_breakage,
    critical_step,
    frac_step,
    step_above_limit,
    stuck_spin_warning,
)
from crushbed.physics.walls import platen_settings, segment_offsets

OPTIONS = {
    "skin": Option(0.5, "Verlet skin, as a fraction of the smallest initial radius", 0.0, 10.0,
                   above=True),
    "overlap_limit": Option(1.0, "stop when an overlap exceeds this fraction of the smaller "
                                 "radius", 0.0, 10.0, above=True),
    "substeps": Option(1, "integration steps per cycle from the start: a finer step, same "
                          "cycles", 1, 1000),
    "rotation": Option(True, "integrate spins; false holds every disc's spin at 0"),
    "implicit_dashpots": Option(True, "each disc's contact dashpots on its mid-step velocity, "
                                      "so they do not lower the stable step; false: BALL's "
                                      "explicit dashpots (docs/stability.md)"),
    "dashpot_sweeps": Option(1, "Jacobi sweeps of the implicit dashpots towards dashpots "
                                "centred on both discs' velocities (0: each disc's own solve "
                                "only)", 0, 20),
    "threads": Option("auto", "threads of the kernel: above 1, the loop on numba's threads, which "
                              "gives the same results to the bit; \"auto\": from "
                              "20,000 discs on, whichever of 1 and all of the machine's "
                              "threads times faster (kernel_choice.py, docs/scaling.md)",
                     1, 4096, words=("auto",)),
    "check_step": Option(True, "refuse a step above the stable limit at build; false lets "
                               "stability studies run past it and see the run's own detectors "
                               "fire"),
}

def auto_threads() -> int:
    """The threads "auto" may use here: numba's (NUMBA_NUM_THREADS), no more than the cores
    this process may run on, nor than the variable KERNEL_THREADS_CAP names."""
    threads = min(numba.config.NUMBA_NUM_THREADS, len(os.sched_getaffinity(0))
                  if hasattr(os, "sched_getaffinity") else os.cpu_count() or 1)
    cap = os.environ.get(KERNEL_THREADS_CAP, "").strip()
    if cap.isdigit() and int(cap) >= 1:
        threads = min(threads, int(cap))
    return max(1, threads)


class BallEngine(Capabilities):
    """The BALL law on numpy arrays, advanced by a compiled kernel.

    Args:
        scene: the scene; its bed, walls, materials, damping, timestep, velocity cap and gravity
            are used, and `scene.engine_options` may set the keys of OPTIONS.
    """

    name = "ball"
    compiled = True
    cycles_per_step = 1

    def __init__(self, scene: Scene) -> None:
        opts = engine_options(scene, self.name, OPTIONS)
        self.scene = scene
        bed = scene.bed
        self._materials = scene.materials
        self._zeta = scene.damping.contact
        self._alpha = scene.damping.global_
        self._vcap = float(scene.velocity_cap or 0.0)
        self._gravity = np.asarray(scene.gravity, dtype=float)
        self._overlap_limit = opts["overlap_limit"]
        self._skin = opts["skin"] * float(bed.r.min())
        self._rotation = opts["rotation"]
        self._threads_option = opts["threads"]
        self._choice = KernelChoice(auto_threads()) if self._threads_option == "auto" else None
        if self._threads_option != "auto" and \
                self._threads_option > numba.config.NUMBA_NUM_THREADS:
            raise SceneError(
                f"engine option ball.threads = {self._threads_option} is more than the "
                f"{numba.config.NUMBA_NUM_THREADS} threads numba has here (NUMBA_NUM_THREADS)")
        self._implicit = bool(opts["implicit_dashpots"])
        self._law = law_named(scene.contact_law)
        problem = self._law.problem(scene.materials)
        if problem:
            raise SceneError(problem)
        self._law_settings = self._law.make_settings(scene.damping)
        self._sweeps = opts["dashpot_sweeps"]
        self._check_step = opts["check_step"]

        self._set_discs(bed.x, bed.r, bed.v, bed.w, bed.material)
        walls = scene.walls
        self.wall_names = [wl.name for wl in walls]
        self._wp = np.array([wl.point for wl in walls], dtype=float).reshape(-1, 2)
        self._wang = np.radians([wl.angle for wl in walls]).astype(float).reshape(-1)
        self._wlen = np.array([wl.length for wl in walls], dtype=float).reshape(-1)
        self._wvel = np.array([wl.velocity for wl in walls], dtype=float).reshape(-1, 2)
        self._wspin = np.array([wl.spin for wl in walls], dtype=float).reshape(-1)
        self._wparams = self._law.rows(self._materials, [wl.material for wl in walls])
        self._wunit = np.zeros((len(walls), 2))  # the kernel's scratch: each wall's direction
        nw = len(walls)
        # The platen on a load cell (model.Platen), if the scene drives a wall that way.
        pl = scene.platen
        self._wmode = np.zeros(nw, np.int64)
        self._wmass = np.ones(nw)
        self._wspring = np.zeros(nw)
        self._wdamp = np.zeros(nw)
        self._wdrive = self._wp.copy()
        self._wdrive_vel = self._wvel.copy()
        if pl.mode == "spring":
            k = scene.wall_index(pl.wall)
            mass = pl.mass if pl.mass > 0 else float(self._mass.sum())
            self._wmode[k] = 1
            self._wmass[k] = mass
            self._wspring[k] = pl.stiffness
            self._wdamp[k] = pl.damping * 2.0 * math.sqrt(pl.stiffness * mass)
        self._pi = np.zeros(0, np.int64)
        self._pj = np.zeros(0, np.int64)
        self._pfs = np.zeros(0)
        self._pfn = np.zeros(0)
        self._pmr = np.zeros(0)
        self._wfs = np.zeros((self.n, nw))
        self._wfn = np.zeros((self.n, nw))
        self._wmr = np.zeros((self.n, nw))
        self._xref = np.full_like(self._x, np.inf)  # forces a list build on the first step
        self._cell = self._make_cell(scene.cell)
        self._rol, self._rol_out = self._make_rollers(scene)
        self._rparams = self._law.rows(self._materials, [ro.material for ro in scene.rollers])
        self._rfs = np.zeros((self.n, len(scene.rollers)))
        self._rfn = np.zeros((self.n, len(scene.rollers)))
        self._rmr = np.zeros((self.n, len(scene.rollers)))
        # rolling resistance (rolling.py): where a material has a rolling friction
        self._rolling = rolling.MODELS[scene.rolling_model] if any(
            m.rolling_friction > 0 for m in scene.materials) else rolling.NONE
        self._cell_loading = False  # the cell's path under way (set_cell_loading)
        self._x_force = self._x.copy()
        self._wp_force = self._wp.copy()
        self._wang_force = self._wang.copy()
        self._wall_force = np.zeros((nw, 2))
        # the energy budget's sums since the run began (step.py): gravity's work, global
        # damping, dashpots, slip, velocity cap, local damping, rolling resistance (checkpoints
        # keep the first five as "energy", the others as "energy_local", "energy_rolling"),
        # and each wall's work
        self._energy = np.zeros(7)
        self._wall_work = np.zeros(nw)
        # discs whose contacts the kernel has not evaluated yet (all at the start, the
        # fragments after a break): energy() takes their springs from the geometry
        self._unevaluated = np.arange(len(self._r))

        ts = scene.timestep
        self._frac = ts.frac
        self._policy = ts.after_breakage
        h_auto = frac_step(self._m_min(), self._k_max(), ts.frac)
        self._dt = float(ts.dt) if ts.dt is not None else h_auto
        self._dt_pinned = ts.dt is not None
        self._substeps = opts["substeps"]
        self.warnings: list[str] = []
        self._warn_stuck_spin()
        limit = self.stable_step()
        if self._dt / self._substeps > limit and self._check_step:
            raise SceneError(
                f"timestep dt = {self._dt:.4g} is above the stable limit {limit:.4g} for the "
                f"smallest disc (mass {self._m_min():.4g}, stiffness {self._k_max():.4g}, "
                f"contact damping {self._zeta}); use dt <= {limit:.4g} or dt = 'auto'"
            )

    # ----------------------------------------------------------------- the periodic cell
    def _make_cell(self, cell) -> np.ndarray:
        """The kernel's `cell` array (cell_kernel) for the scene's Cell, held still."""
        out = cell_kernel.empty()
        if cell is None:
            return out
        out[cell_kernel.PX] = float(cell.x_periodic)
        out[cell_kernel.PY] = float(cell.y_periodic)
        out[cell_kernel.X0], out[cell_kernel.Y0] = cell.x0, cell.y0
        out[cell_kernel.LX] = out[cell_kernel.LXREF] = cell.x1 - cell.x0
        out[cell_kernel.LY] = out[cell_kernel.LYREF] = cell.y1 - cell.y0
        out[cell_kernel.TARGET] = cell.lateral_stress
        out[cell_kernel.GAIN] = cell.servo_gain
        out[cell_kernel.RATE_MAX] = cell.servo_rate_max or 10.0 * cell.strain_rate
        return out

    def set_cell_loading(self, on: bool) -> None:
        """Start (or stop) the cell's loading path (model.Cell.path) from the next step."""
        self._cell_loading = bool(on) and self.scene.cell is not None

    def _set_cell_rates(self, h: float) -> None:
        """The strain rates of the cell's path for steps of length h (the servo, on the
        biaxial path, sets exx itself in the kernel)."""
        cell, c = self.scene.cell, self._cell
        if cell is None:
            return
        rate = cell.strain_rate if self._cell_loading else 0.0
        path = cell.path if self._cell_loading else "none"
        c[cell_kernel.SERVO] = float(path == "biaxial")
        c[cell_kernel.EYY] = -rate if path != "none" else 0.0
        if path == "isotropic":
            c[cell_kernel.EXX] = -rate
        elif path == "shear":  # (1 + exx h)(1 + eyy h) = 1: the area kept to the bit's worth
            c[cell_kernel.EXX] = rate / (1.0 - rate * h)
        elif path in ("none", "uniaxial"):
            c[cell_kernel.EXX] = 0.0
        # twice the largest diameter, now (breaks only make discs smaller)
        c[cell_kernel.LMIN] = 4.0 * float(self._r.max())

    def cell(self) -> dict | None:
        """The periodic cell now: its corner and sides, strain rates, stress (compressive
        positive, the contacts' and the kinetic part over the cell's area) and the work its
        strain has done on the contact springs; None without a cell."""
        if self.scene.cell is None:
            return None
        c = self._cell
        return {"x0": float(c[cell_kernel.X0]), "y0": float(c[cell_kernel.Y0]),
                "lx": float(c[cell_kernel.LX]), "ly": float(c[cell_kernel.LY]),
                "exx": float(c[cell_kernel.EXX]), "eyy": float(c[cell_kernel.EYY]),
                "sxx": float(c[cell_kernel.SXX]), "syy": float(c[cell_kernel.SYY]),
                "sxy": float(c[cell_kernel.SXY]), "work": float(c[cell_kernel.WORK]),
                "px": bool(c[cell_kernel.PX]), "py": bool(c[cell_kernel.PY])}

    def _cell_geometry(self):
        """(lower corner, lengths, periodic) of the cell now, for physics.periodic; None."""
        if self.scene.cell is None:
            return None
        c = self._cell
        return (np.array([c[cell_kernel.X0], c[cell_kernel.Y0]]),
                np.array([c[cell_kernel.LX], c[cell_kernel.LY]]),
                np.array([c[cell_kernel.PX] != 0.0, c[cell_kernel.PY] != 0.0]))

    # ----------------------------------------------------------------- rollers
    def _make_rollers(self, scene: Scene) -> tuple[np.ndarray, np.ndarray]:
        """The kernel's `rol` and `rol_out` (roller_kernel) for the scene's rollers."""
        rol, out = roller_kernel.empty()
        if not scene.rollers:
            return rol, out
        rol = np.zeros((len(scene.rollers), roller_kernel.SIZE))
        for k, ro in enumerate(scene.rollers):
            m = self._materials[ro.material]
            mass, inertia = ro.body_mass(self._materials)
            rol[k, [roller_kernel.CX, roller_kernel.CY]] = ro.centre
            rol[k, roller_kernel.R] = ro.radius
            rol[k, [roller_kernel.VX, roller_kernel.VY]] = ro.velocity
            rol[k, roller_kernel.SPIN] = ro.spin
            rol[k, roller_kernel.KN], rol[k, roller_kernel.KS] = m.kn, m.ks
            rol[k, roller_kernel.MU], rol[k, roller_kernel.COH] = m.friction, m.cohesion
            rol[k, roller_kernel.FREE_MOVE] = float(ro.translate == "free")
            rol[k, roller_kernel.FREE_TURN] = float(ro.rotate == "free")
            rol[k, roller_kernel.MASS], rol[k, roller_kernel.INERTIA] = mass, inertia
            rol[k, [roller_kernel.FX, roller_kernel.FY]] = ro.force
            rol[k, roller_kernel.TORQUE] = ro.torque
        return rol, np.zeros((len(scene.rollers), roller_kernel.OUT))

    def set_roller_motion(self, roller: int, velocity, spin: float = 0.0) -> None:
        """A roller's kinematic parts move at `velocity` and spin at `spin` from now on (its
        free parts keep their own motion)."""
        ro = self.scene.rollers[roller]
        if ro.translate == "kinematic":
            self._rol[roller, [roller_kernel.VX, roller_kernel.VY]] = np.asarray(velocity, float)
        if ro.rotate == "kinematic":
            self._rol[roller, roller_kernel.SPIN] = float(spin)

    def rollers(self) -> list[dict]:
        """Each roller now: its centre, velocity, spin and angle turned, the bed's force and
        moment on it at the last step, and the work it has done on the bed."""
        rk = roller_kernel
        return [{"x": float(a[rk.CX]), "y": float(a[rk.CY]), "radius": float(a[rk.R]),
                 "vx": float(a[rk.VX]), "vy": float(a[rk.VY]), "spin": float(a[rk.SPIN]),
                 "angle": float(a[rk.ANGLE]), "fx": float(b[rk.OUT_FX]),
                 "fy": float(b[rk.OUT_FY]), "torque": float(b[rk.OUT_TORQUE]),
                 "work": float(b[rk.OUT_WORK])} for a, b in zip(self._rol, self._rol_out,
                                                               strict=True)]

    # ----------------------------------------------------------------- disc arrays
    def _set_discs(self, x, r, v, w, material) -> None:
        mats = self._materials
        material = np.asarray(material, dtype=np.int64)
        self._x = np.ascontiguousarray(x, dtype=float).reshape(-1, 2).copy()
        self._r = np.ascontiguousarray(r, dtype=float).reshape(-1).copy()
        self._v = np.ascontiguousarray(v, dtype=float).reshape(-1, 2).copy()
        self._w = np.ascontiguousarray(w, dtype=float).reshape(-1).copy()
        self._mat = material.copy()
        self._mass = disc_masses(mats, self._r, material)
        self._inertia = 0.5 * self._mass * self._r**2
        self._params = self._law.rows(mats, material)  # the contact law's, a row a disc

    def _warn_stuck_spin(self) -> None:
        """Say in run.json where friction makes a small disc's spin unstable at this step
        (physics.timestep.stuck_spin_warning), once."""
        said = stuck_spin_warning(self.name, max(m.friction for m in self._materials),
                                  self._dt, self._substeps, self._m_min(), self._k_max(),
                                  self._zeta, self._implicit)
        if said and not self.warnings:
            self.warnings.append(said)

    def _m_min(self) -> float:
        return float(self._mass.min())

    def _k_max(self) -> float:
        """The step rule's stiffness: the law's, of the materials the discs are made of."""
        return self._law.step_stiffness([self._materials[m] for m in np.unique(self._mat)],
                                        float(self._r[int(np.argmin(self._mass))]))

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

    def stable_step(self) -> float:
        """The stable limit of one integration step for the current smallest disc on one
        spring (the implicit dashpots do not lower it; BALL's explicit ones do)."""
        return critical_step(self._m_min(), self._k_max(), self._zeta, self._implicit)

    def step(self, cycles: int) -> StepReport:
        if cycles <= 0:
            return StepReport(0.0, 0.0, 0)
        h = self._dt / self._substeps
        self._set_cell_rates(h)
        threads = self.threads()
        if threads > 1:
            numba.set_num_threads(threads)
        kernels = step.kernels(self._law)
        advance = kernels.advance_threads if threads > 1 else kernels.advance
        report = Report(self._x_force, self._wp_force, self._wang_force, self._wall_force,
                        self._energy, self._wall_work, np.zeros(7))
        contacts = self._springs_record()
        n, started = self.n, time.perf_counter()
        self._pi, self._pj, self._pfs, self._pfn, self._pmr = advance(
            cycles * self._substeps, self._law_settings, self._settings_record(h),
            self._discs_record(), self._walls_record(), self._rollers_record(),
            self._periodic_cell(), contacts, report, self._xref)
        self._keep_body_springs(contacts)
        if self._choice is not None:
            self._choice.record(threads, time.perf_counter() - started, cycles, n)
        self._unevaluated = np.zeros(0, np.int64)
        diag = report.diag
        code = int(diag[0])
        if code != step.OK:
            exc = self._error(code, diag)
            exc.cycle_in_stretch = int(diag[6]) // self._substeps + 1
            raise exc
        return StepReport(float(diag[4]), float(diag[5]), int(diag[3]))

    # The kernel's records (records.py) of the engine's arrays: views, not copies.
    def _settings_record(self, h: float) -> Settings:
        return Settings(float(h), float(self._alpha), float(self._vcap),
                        float(self._gravity[0]), float(self._gravity[1]),
                        float(self._overlap_limit), float(self._skin), bool(self._rotation),
                        self._implicit, int(self._sweeps), float(self.scene.damping.local),
                        int(self._rolling), int(self._law.rolling_column))

    def _discs_record(self) -> Discs:
        return Discs(self._x, self._v, self._w, self._r, self._mass, self._inertia,
                     1.0 / self._mass, self._params)

    def _walls_record(self) -> Walls:
        return Walls(self._wp, self._wang, self._wlen, self._wvel, self._wspin, self._wunit,
                     self._wparams, self._wmode, self._wmass, self._wspring, self._wdamp,
                     self._wdrive, self._wdrive_vel)

    def _rollers_record(self) -> Rollers | None:
        """The rollers; None without (the kernel is then compiled without them)."""
        return Rollers(self._rol, self._rol_out, self._rparams) if len(self._rol) else None

    def _periodic_cell(self) -> np.ndarray | None:
        """The cell array in a periodic cell; None in a box (the kernel is then compiled
        without the cell)."""
        c = self._cell
        return c if c[cell_kernel.PX] != 0.0 or c[cell_kernel.PY] != 0.0 else None

    def _springs_record(self) -> Springs:
        """The contacts' springs; the disc-body ones as one (N, walls + rollers) table, which
        is the walls' own array when there are no rollers."""
        if len(self._rol) == 0:
            return Springs(self._pi, self._pj, self._pfs, self._pfn, self._wfs, self._wfn,
                           self._pmr, self._wmr)
        return Springs(self._pi, self._pj, self._pfs, self._pfn,
                       np.concatenate([self._wfs, self._rfs], axis=1),
                       np.concatenate([self._wfn, self._rfn], axis=1), self._pmr,
                       np.concatenate([self._wmr, self._rmr], axis=1))

    def _keep_body_springs(self, contacts: Springs) -> None:
        """The disc-body springs the kernel left in `contacts` back into the walls' and the
        rollers' arrays."""
        if len(self._rol):
            nw = len(self._wp)
            self._wfs, self._rfs = contacts.bfs[:, :nw].copy(), contacts.bfs[:, nw:].copy()
            self._wfn, self._rfn = contacts.bfn[:, :nw].copy(), contacts.bfn[:, nw:].copy()
            self._wmr, self._rmr = contacts.bmr[:, :nw].copy(), contacts.bmr[:, nw:].copy()

    def threads(self) -> int:
        """The kernel's threads for the next stretch (engine option threads; "auto": the
        choice of kernel_choice.KernelChoice)."""
        if self._choice is not None:
            return self._choice.pick(self.n)
        return 1 if self._threads_option == "auto" else self._threads_option

    def _error(self, code: int, diag: np.ndarray) -> SimulationError:
        """The SimulationError of kernel code `code` (diag: the kernel's diagnostics)."""
        if code == step.NAN:
            return SimulationError(f"disc {int(diag[1])}: velocity became NaN or infinite",
                                   "nan")
        if code == step.CELL:
            return SimulationError(
                f"the periodic cell shrank to {diag[2]:.4g}, below twice the largest disc's "
                f"diameter {self._cell[cell_kernel.LMIN]:.4g}: a disc could now touch two "
                "images of another; stop the loading earlier (fewer cycles or a lower "
                "strain_rate)", "cell")
        if code == step.ESCAPE:
            return SimulationError(
                f"disc {int(diag[1])} passed through wall {self.wall_names[int(diag[2])]!r} "
                f"(at x = {self._x[int(diag[1])].round(3).tolist()}): the step is too large for "
                "its speed, or the wall moves too fast", "escape"
            )
        return SimulationError(  # step.OVERLAP
            f"runaway overlap: {diag[2]:.3f} of the smaller radius (limit "
            f"{self._overlap_limit}); the bed is loaded beyond what the contact stiffness "
            "can carry, or the timestep is unstable", "overlap"
        )

    def discs(self) -> dict[str, np.ndarray]:
        return {"x": self._x.copy(), "r": self._r.copy(), "v": self._v.copy(),
                "w": self._w.copy(), "material": self._mat.copy()}

    def contacts(self) -> contacts_mod.Contacts:
        live = self._pfn > 0
        wd, wk = np.nonzero(self._wfn > 0)
        x = self._x_force
        q = contacts_mod.wall_points(x, wd, wk, self._wp_force, self._wang_force, self._wlen)
        wfn, wfs, body = self._wfn[wd, wk], self._wfs[wd, wk], self._wparams
        if len(self._rol):  # a roller's contacts as a wall's, k = walls + roller
            rd, rr = np.nonzero(self._rfn > 0)
            rim = contacts_mod.rim_points(
                x[rd], self._rol[rr][:, [roller_kernel.CX, roller_kernel.CY]],
                self._rol[rr, roller_kernel.R])
            wd, wk = np.concatenate([wd, rd]), np.concatenate([wk, len(self._wp) + rr])
            q = np.concatenate([q.reshape(-1, 2), rim])
            wfn = np.concatenate([wfn, self._rfn[rd, rr]])
            wfs = np.concatenate([wfs, self._rfs[rd, rr]])
            body = np.concatenate([body, self._rparams])
        return contacts_mod.build(
            x, self._r, self._params, self._pi[live], self._pj[live], self._pfn[live],
            self._pfs[live], wd, wk, wfn, wfs, q, body, cell=self._cell_geometry(), law=self._law,
        )

    def wall_forces(self) -> np.ndarray:
        return self._wall_force.copy()

    def wall_segments(self) -> list[tuple[np.ndarray, np.ndarray]]:
        u = np.stack([np.cos(self._wang), np.sin(self._wang)], axis=1)
        return [(self._wp[k].copy(), self._wp[k] + self._wlen[k] * u[k])
                for k in range(len(self._wp))]

    def set_wall_motion(self, wall: int, velocity, spin: float = 0.0) -> None:
        """A kinematic wall moves at `velocity`; a platen's driver does."""
        self._wdrive_vel[wall] = np.asarray(velocity, dtype=float)
        if self._wmode[wall] == 0:
            self._wvel[wall] = np.asarray(velocity, dtype=float)
            self._wspin[wall] = float(spin)

    def replace_discs(self, parents, x, r, v, w, material) -> None:
        parents = np.asarray(parents, dtype=np.int64)
        if len(parents) == 0 and len(r) == 0:
            return
        n_old = self.n
        keep = surviving_order(n_old, parents)
        geometry = self._cell_geometry()
        if geometry is not None:  # a fragment laid across a periodic side: its image inside
            x = periodic_mod.wrap(x, *geometry)
        new_index = np.full(n_old, -1, np.int64)
        new_index[keep] = np.arange(len(keep))
        self._set_discs(
            np.concatenate([self._x[keep], x]), np.concatenate([self._r[keep], r]),
            np.concatenate([self._v[keep], v]), np.concatenate([self._w[keep], w]),
            np.concatenate([self._mat[keep], material]),
        )
        # The parents' contacts and shear histories go (SPEC 7); the others keep theirs. The
        # survivors keep their relative order, so the pair list stays sorted.
        # Until the next step, contacts() reports the survivors' last forces.
        ok = (new_index[self._pi] >= 0) & (new_index[self._pj] >= 0)
        self._pi = new_index[self._pi[ok]]
        self._pj = new_index[self._pj[ok]]
        self._pfs = self._pfs[ok]
        self._pfn = self._pfn[ok]
        self._pmr = self._pmr[ok]
        nf = len(r)
        pad = np.zeros((nf, self._wfs.shape[1]))
        self._wfs = np.concatenate([self._wfs[keep], pad])
        self._wfn = np.concatenate([self._wfn[keep], pad])
        self._wmr = np.concatenate([self._wmr[keep], pad])
        pad = np.zeros((nf, self._rfs.shape[1]))
        self._rfs = np.concatenate([self._rfs[keep], pad])
        self._rfn = np.concatenate([self._rfn[keep], pad])
        self._rmr = np.concatenate([self._rmr[keep], pad])
        self._xref = np.full_like(self._x, np.inf)
        self._x_force = np.concatenate([self._x_force[keep], x])
        self._unevaluated = np.arange(len(keep), self.n)
        self._adapt_timestep()

    def _adapt_timestep(self) -> None:
        """Thesis 4.2.3: fragments are lighter, so the step the bed started with may now be too
        large. Apply the scene's after_breakage policy (see model.Timestep)."""
        self._dt, self._substeps = after_breakage(
            self._policy, self._dt, self._substeps,
            frac_step(self._m_min(), self._k_max(), self._frac))
        self._warn_stuck_spin()
        said = step_above_limit(self._dt / self._substeps, self.stable_step(),
                                float(self._r.min()))
        if said and self._check_step:
            raise SimulationError(said, "step")

    # ----------------------------------------------------------------- checkpoints
    _STATE = ("_x", "_r", "_v", "_w", "_mat", "_pi", "_pj", "_pfs", "_pfn", "_wfs", "_wfn",
              "_xref", "_x_force", "_wp", "_wang", "_wvel", "_wspin", "_wp_force",
              "_wang_force", "_wall_force", "_wdrive", "_wdrive_vel")

    def get_state(self) -> dict[str, np.ndarray]:
        state = {name.lstrip("_"): getattr(self, name).copy() for name in self._STATE}
        state.update({f"portable/{k}": v for k, v in self.portable_state().items()})
        state["timestep"] = np.array([self._dt, self._substeps], dtype=float)
        state["energy"] = self._energy[:5].copy()
        state["energy_local"] = self._energy[5:6].copy()
        if self._rolling:  # (as the rolling torques: a scene without keeps no such arrays)
            state["energy_rolling"] = self._energy[6:].copy()
            for key in ("pmr", "wmr"):
                state[key] = getattr(self, f"_{key}").copy()
        state["wall_work"] = self._wall_work.copy()
        if self.scene.cell is not None:
            state["cell"] = self._cell.copy()
        if self.scene.rollers:
            for key in ("rol", "rol_out", "rfs", "rfn"):
                state[key] = getattr(self, f"_{key}").copy()
            if self._rolling:
                state["rmr"] = self._rmr.copy()
        return state

    @staticmethod
    def check_state(state: dict[str, np.ndarray], scene: Scene | None = None,
                    prefix: str = "engine/") -> dict[str, np.ndarray]:
        """`state` (as get_state wrote it; a checkpoint is untrusted) checked before any of it
        reaches the kernel, which reads without bounds checks; returns the arrays as the
        kernel's dtypes (float64, int64), contiguous copies. Every array set_state reads must
        be there with its kind and shape (N discs, P pairs, W walls), the pairs sorted with
        0 <= i < j < N, the floats finite (xref may hold inf: a list build is due), radii
        positive, the timestep positive with whole sub-steps. With `scene` (the one that
        continues the run) the walls must be its walls, the material indices name its
        materials and the masses be positive. A SceneError names the first array that is
        not."""
        a = StateArrays(state, prefix, scene)
        out = check_discs(a)
        n = a.size("N")
        pi = out["pi"] = a.index("pi", ("P",), "N", "pair index")
        pj = out["pj"] = a.index("pj", ("P",), "N", "pair index")
        if np.any(pi >= pj):
            k = int(np.flatnonzero(pi >= pj)[0])
            a.fail("pj", f"pair {k} is ({pi[k]}, {pj[k]}): the first index must be smaller")
        if np.any(np.diff(pi * n + pj) <= 0):
            k = int(np.flatnonzero(np.diff(pi * n + pj) <= 0)[0]) + 1
            a.fail("pi", f"pair {k} ({pi[k]}, {pj[k]}) is out of order or repeated (the kernel "
                         "merges sorted lists)")
        for key in ("pfs", "pfn"):
            out[key] = a.get(key, "f", ("P",))
        for key in ("wfs", "wfn"):
            out[key] = a.get(key, "f", ("N", "W"))
        out["xref"] = a.get("xref", "f", ("N", 2), finite=False)
        out["x_force"] = a.get("x_force", "f", ("N", 2))
        for key, shape in (("wp", ("W", 2)), ("wang", ("W",)), ("wvel", ("W", 2)),
                           ("wspin", ("W",)), ("wp_force", ("W", 2)), ("wang_force", ("W",)),
                           ("wall_force", ("W", 2)), ("wdrive", ("W", 2)),
                           ("wdrive_vel", ("W", 2))):
            out[key] = a.get(key, "f", shape)
        ts = out["timestep"] = a.get("timestep", "f", (2,))
        if not ts[0] > 0:
            a.fail("timestep", f"dt {float(ts[0])!r} must be > 0")
        whole(a, "timestep", ts[1], "substeps", 1, MAX_SUBSTEPS)
        if a.has("energy") or a.has("wall_work"):  # the energy budget (older checkpoints
            # have neither: it starts from 0), both or a one-line error
            out["energy"] = a.get("energy", "f", (5,))
            if a.has("energy_local"):  # (older checkpoints have no local damping)
                out["energy_local"] = a.get("energy_local", "f", (1,))
            if a.has("energy_rolling"):  # (nor rolling resistance)
                out["energy_rolling"] = a.get("energy_rolling", "f", (1,))
            out["wall_work"] = a.get("wall_work", "f", ("W",))
        # the rolling torques (a checkpoint of a run without rolling resistance has none)
        if a.has("pmr"):
            out["pmr"] = a.get("pmr", "f", ("P",))
        if a.has("wmr"):
            out["wmr"] = a.get("wmr", "f", ("N", "W"))
        if a.has("cell") or (scene is not None and scene.cell is not None):
            c = out["cell"] = a.get("cell", "f", (cell_kernel.SIZE,))
            for k in (cell_kernel.LX, cell_kernel.LY, cell_kernel.LXREF, cell_kernel.LYREF):
                if not c[k] > 0:
                    a.fail("cell", f"entry {k} (a side of the cell) is {float(c[k])!r}, "
                                   "not > 0")
            if scene is not None and scene.cell is not None and (
                    bool(c[cell_kernel.PX]) != scene.cell.x_periodic
                    or bool(c[cell_kernel.PY]) != scene.cell.y_periodic):
                a.fail("cell", "its periodic sides are not the scene's cell's "
                               f"({scene.cell.periodic!r})")
            # the kernel wraps every centre into the cell along a periodic side each step
            for axis, (px, x0, lx) in enumerate(((cell_kernel.PX, cell_kernel.X0, cell_kernel.LX),
                                                 (cell_kernel.PY, cell_kernel.Y0, cell_kernel.LY))):
                if c[px]:
                    lo, hi = float(c[x0]), float(c[x0] + c[lx])
                    out_of = np.flatnonzero((out["x"][:, axis] < lo - 1e-9 * c[lx])
                                            | (out["x"][:, axis] > hi + 1e-9 * c[lx]))
                    if len(out_of):
                        i = int(out_of[0])
                        a.fail("x", f"disc {i} at {'xy'[axis]} = {float(out['x'][i, axis])!r} is "
                                    f"outside the periodic cell [{lo!r}, {hi!r}]")
        if a.has("rol") or (scene is not None and scene.rollers):
            out["rol"] = a.get("rol", "f", ("K", roller_kernel.SIZE))
            out["rol_out"] = a.get("rol_out", "f", ("K", roller_kernel.OUT))
            for key in ("rfs", "rfn"):
                out[key] = a.get(key, "f", ("N", "K"))
            if a.has("rmr"):
                out["rmr"] = a.get("rmr", "f", ("N", "K"))
            rol, rk = out["rol"], roller_kernel
            if scene is not None and len(rol) != len(scene.rollers):
                a.fail("rol", f"{len(rol)} rollers, where the scene that continues the run has "
                              f"{len(scene.rollers)}")
            for col, what in ((rk.R, "radius"), (rk.KN, "kn"), (rk.KS, "ks"),
                              (rk.MASS, "mass"), (rk.INERTIA, "moment of inertia")):
                bad = np.flatnonzero(~(rol[:, col] > 0))
                if len(bad):
                    a.fail("rol", f"roller {int(bad[0])}'s {what} is {float(rol[bad[0], col])!r}"
                                  ", not > 0")
            for col, what in ((rk.MU, "friction"), (rk.COH, "cohesion")):
                bad = np.flatnonzero(~(rol[:, col] >= 0))
                if len(bad):
                    a.fail("rol", f"roller {int(bad[0])}'s {what} is {float(rol[bad[0], col])!r}"
                                  ", not >= 0")
            for col, what in ((rk.FREE_MOVE, "translate"), (rk.FREE_TURN, "rotate")):
                bad = np.flatnonzero(~np.isin(rol[:, col], (0.0, 1.0)))
                if len(bad):
                    a.fail("rol", f"roller {int(bad[0])}'s {what} flag is "
                                  f"{float(rol[bad[0], col])!r}, not 0 (kinematic) or 1 (free)")
        return out

    def set_state(self, state: dict[str, np.ndarray]) -> None:
        state = self.check_state(state, self.scene)
        self._set_discs(state["x"], state["r"], state["v"], state["w"], state["mat"])
        for name in self._STATE[5:]:
            setattr(self, name, state[name.lstrip("_")])
        self._dt = float(state["timestep"][0])
        # the checkpoint's sub-steps (raised by breakage) or more, if the scene that continues
        # it asks for more (a branch at higher friction: docs/stability.md)
        self._substeps = max(int(state["timestep"][1]), self._substeps)
        self._unevaluated = np.zeros(0, np.int64)  # the checkpoint's springs are stored
        self._energy = np.concatenate([state.get("energy", np.zeros(5)),
                                       state.get("energy_local", np.zeros(1)),
                                       state.get("energy_rolling", np.zeros(1))])
        self._pmr = state["pmr"].copy() if "pmr" in state else np.zeros(len(self._pi))
        self._wmr = state["wmr"].copy() if "wmr" in state else np.zeros_like(self._wfs)
        self._wall_work = state.get("wall_work", np.zeros(len(self._wp))).copy()
        if "cell" in state:
            # the cell where the run left it, its servo set as the continuing scene says (its
            # path and strain rate are the scene's at every step: _set_cell_rates)
            settings = self._make_cell(self.scene.cell)
            self._cell = state["cell"].copy()
            for k in (cell_kernel.TARGET, cell_kernel.GAIN, cell_kernel.RATE_MAX):
                self._cell[k] = settings[k]
        if "rol" in state:
            # where the run left the rollers, with the settings of the scene that continues it
            # (a restart with another spin or radius takes them: run.json's restarted_from)
            rk, ck = roller_kernel, state["rol"]
            self._rol = self._roller_motion(
                self._make_rollers(self.scene)[0], ck[:, [rk.CX, rk.CY]], ck[:, rk.ANGLE],
                ck[:, [rk.VX, rk.VY]], ck[:, rk.SPIN])
            for key in ("rol_out", "rfs", "rfn"):
                setattr(self, f"_{key}", state[key].copy())
        else:  # no rollers: their contact arrays follow the checkpoint's discs
            self._rfs = np.zeros((self.n, len(self._rol)))
            self._rfn = np.zeros((self.n, len(self._rol)))
        self._rmr = state["rmr"].copy() if "rmr" in state else np.zeros_like(self._rfs)
        self._warn_stuck_spin()

    def energy(self) -> dict:
        """The energy budget's terms (Engine.energy), kinetic at the stored velocities and the
        springs' as the kernel's central-difference steps count their work (`_springs`)."""
        kin = 0.5 * float(np.sum(self._mass * np.sum(self._v**2, axis=1))
                          + np.sum(self._inertia * self._w**2))
        g, glob, dash, slip, cap, local, rolled = (float(v) for v in self._energy)
        out = {"kinetic": kin, "elastic": self._springs(), "wall_work": self._wall_work.copy(),
               "gravity_work": g, "global_damping": glob, "contact_damping": dash,
               "slip": slip, "velocity_cap": cap}
        if self.scene.damping.local > 0.0 or local != 0.0:
            out["local_damping"] = local
        if self._rolling or rolled != 0.0:
            out["rolling"] = rolled
        if self.scene.cell is not None:
            out["cell_work"] = float(self._cell[cell_kernel.WORK])
        if self.scene.rollers:
            out["roller_work"] = self._rol_out[:, roller_kernel.OUT_WORK].copy()
        return out

    def _springs(self) -> float:
        """The energy in the contact springs, such that its change is exactly the work the
        kernel's steps take from the springs (step.advance: h F.q_mid, q_mid the mean of the
        velocities before and after the step). A contact whose force the last step found from
        the overlap d_n, at positions one step older than the stored ones, holds k d_n d_{n+1}
        / 2 with d_{n+1} the overlap now: the steps' sum of k d_m (d_{m+1} - d_{m-1}) / 2
        telescopes to it. Its shear spring likewise holds Fs (Fs + k_s vt h) / (2 k_s), vt
        the sliding speed now. A contact the kernel has not evaluated yet (at the start, the
        fragments' after a break) holds F(d) (d + vn h) / 2, F the contact law's normal force and
        d_{-1} taken back along the velocity now. What is left is the error of a contact's first
        and last step, at most about k (vn h)^2 / 8 each (tests/test_energy.py)."""
        h = self._dt / self._substeps
        total = step.kernels(self._law).stored(
            self._law_settings, self._discs_record(), self._springs_record(),
            self._walls_record(), self._rollers_record(), self._periodic_cell(), h,
            int(self._rolling), int(self._law.rolling_column))
        new = self._unevaluated
        if len(new):
            def approach(pa, pb, d, vn, r_eff):  # d_{-1} = d + vn h
                if self._law.approach_energy is None:
                    return self._law.normal_energy(pa, pb, d, r_eff)
                return self._law.approach_energy(pa, pb, d, d + vn * h, r_eff)

            rows, r = self._params, self._r
            # in a periodic cell, the images of the discs near a side too (each pair once:
            # an image's own disc is the one the pair counts)
            xa, ra, own = periodic_mod.with_ghosts(self._x, self._r, self.cell(),
                                                   2.0 * float(self._r.max()))
            i, j = contacts_mod.overlapping_pairs_of(xa, ra, new).T
            if len(xa) > self.n:  # a pair met twice (directly or across a side): once
                pairs = np.unique(np.sort(np.stack([own[i], own[j]], 1), axis=1), axis=0,
                                  return_index=True)[1]
                i, j = i[pairs], j[pairs]
            d, vn = self._pair_approach(i, j, xa, own)
            total += np.sum(approach(rows[own[i]], rows[own[j]], d, vn,
                                     effective_radius(r[own[i]], r[own[j]])))
            for k in range(len(self._wp)):
                d, vn = self._wall_approach(k, new)
                total += np.sum(np.where(d > 0, approach(rows[new], self._wparams[k], d, vn,
                                                         r[new]), 0.0))
            for k in range(len(self._rol)):
                d, vn = self._roller_approach(k, new)
                rim = effective_radius(r[new], self._rol[k, roller_kernel.R])
                total += np.sum(np.where(d > 0, approach(rows[new], self._rparams[k], d, vn,
                                                         rim), 0.0))
        return float(total)

    def _roller_approach(self, k: int, i: np.ndarray):
        """Discs' overlap now with roller k and their normal speed (+ separating) against its
        rim."""
        rk = roller_kernel
        c = self._rol[k, [rk.CX, rk.CY]]
        off = self._x[i] - c
        dist = np.hypot(off[:, 0], off[:, 1])
        n = -off / np.where(dist > 0, dist, 1.0)[:, None]  # from the disc towards the roller
        q = c - self._rol[k, rk.R] * n
        om = self._rol[k, rk.SPIN]
        wv = self._rol[k, [rk.VX, rk.VY]] + om * np.stack([-(q[:, 1] - c[1]), q[:, 0] - c[0]], 1)
        return self._rol[k, rk.R] + self._r[i] - dist, np.sum((wv - self._v[i]) * n, axis=1)

    def _pair_approach(self, i: np.ndarray, j: np.ndarray, x: np.ndarray, own: np.ndarray):
        """Disc pairs' overlap now and their normal speed (+ separating), i and j rows of the
        positions x whose discs are own[i], own[j] (x: the discs and their images near a
        side, physics.periodic.with_ghosts)."""
        dx = x[j] - x[i]
        dist = np.hypot(dx[:, 0], dx[:, 1])
        n = dx / np.where(dist > 0, dist, 1.0)[:, None]
        dv = self._v[own[j]] - self._v[own[i]]
        c = self.cell()
        if c is not None:  # the cell's mean field between the two centres
            dv = dv + dx * np.array([c["exx"], c["eyy"]])
        vn = np.sum(dv * n, axis=1)
        return self._r[own[i]] + self._r[own[j]] - dist, vn

    def _wall_approach(self, k: int, i: np.ndarray):
        """Discs' overlap now with wall k and their normal speed (+ separating) against the
        wall's material point."""
        p0 = self._wp[k]
        p1 = p0 + self._wlen[k] * np.array([np.cos(self._wang[k]), np.sin(self._wang[k])])
        off = segment_offsets(self._x[i], p0, p1)  # the disc less its nearest wall point q
        dist = np.hypot(off[:, 0], off[:, 1])
        n = -off / np.where(dist > 0, dist, 1.0)[:, None]
        q = self._x[i] - off
        wv = self._wvel[k] + self._wspin[k] * np.stack([-(q[:, 1] - p0[1]), q[:, 0] - p0[0]], 1)
        return self._r[i] - dist, np.sum((wv - self._v[i]) * n, axis=1)

    def portable_state(self) -> dict[str, np.ndarray]:
        rk, rol = roller_kernel, self._rol
        out = {"x": self._x.copy(), "r": self._r.copy(), "v": self._v.copy(),
               "w": self._w.copy(), "mat": self._mat.copy(), "wall_p0": self._wp.copy(),
               "wall_angle": self._wang.copy(), "wall_velocity": self._wvel.copy(),
               "wall_spin": self._wspin.copy()}
        if len(rol):
            out.update(roller_x=rol[:, [rk.CX, rk.CY]].copy(), roller_angle=rol[:, rk.ANGLE].copy(),
                       roller_velocity=rol[:, [rk.VX, rk.VY]].copy(),
                       roller_spin=rol[:, rk.SPIN].copy())
        return out

    def _roller_motion(self, rol: np.ndarray, x, angle, velocity, spin) -> np.ndarray:
        """The scene's rollers (`rol`: its settings, from _make_rollers) moved as a run left
        them: centre, angle turned, velocity and spin (a kinematic part's: the drive it had
        reached; a restart applies the scene's where it changes them,
        Simulation.from_checkpoint)."""
        rk = roller_kernel
        rol[:, [rk.CX, rk.CY]] = x
        rol[:, rk.ANGLE] = angle
        rol[:, [rk.VX, rk.VY]] = velocity
        rol[:, rk.SPIN] = spin
        return rol

    def load_portable(self, state: dict[str, np.ndarray]) -> None:
        """Start from another engine's state: no contacts yet (the first step finds them, with
        zero shear history); a platen's spring starts relaxed. The arrays are checked first
        (engines.check_portable): the walls must be the scene's."""
        state = check_portable(state, self.scene)
        self._set_discs(state["x"], state["r"], state["v"], state["w"], state["mat"])
        self._wp = state["wall_p0"]
        self._wang = state["wall_angle"]
        self._wvel = state["wall_velocity"]
        self._wspin = state["wall_spin"]
        self._wdrive = self._wp.copy()
        self._pi = np.zeros(0, np.int64)
        self._pj = np.zeros(0, np.int64)
        self._pfs = np.zeros(0)
        self._pfn = np.zeros(0)
        self._pmr = np.zeros(0)
        self._unevaluated = np.arange(self.n)
        self._wfs = np.zeros((self.n, len(self._wp)))
        self._wfn = np.zeros((self.n, len(self._wp)))
        self._wmr = np.zeros((self.n, len(self._wp)))
        if "roller_x" in state:
            self._rol = self._roller_motion(
                self._make_rollers(self.scene)[0], state["roller_x"], state["roller_angle"],
                state["roller_velocity"], state["roller_spin"])
        self._rfs = np.zeros((self.n, len(self._rol)))
        self._rfn = np.zeros((self.n, len(self._rol)))
        self._rmr = np.zeros((self.n, len(self._rol)))
        self._xref = np.full_like(self._x, np.inf)
        self._x_force = self._x.copy()
        self._wp_force = self._wp.copy()
        self._wang_force = self._wang.copy()
        self._adapt_timestep()

    def settings(self) -> dict:
        return {
            "engine": self.name,
            "dt": self._dt,
            "dt_rule": "pinned by the scene" if self._dt_pinned
            else f"FRAC * 2 * sqrt(m_min / k), FRAC = {self._frac}",
            "substeps": self._substeps,
            "after_breakage": self._policy,
            "stable_step_limit": self.stable_step(),
            "contact_law": self._law.name,
            "contact_law_meaning": self._law.description,
            "contact_damping_fraction_of_critical": self._zeta,
            "contact_damping_meaning": "dashpots 2*zeta*sqrt(m* k) in parallel with the normal "
                                       "and shear springs; the shear one is off while slipping",
            "contact_dashpots": "implicit: each disc's own velocity at mid-step (v(n-1/2) + "
                                "v(n+1/2)) / 2 in its dashpots, its share of a disc-disc one "
                                "weighted by m_i/m*, neighbours' velocities at n-1/2, then "
                                f"{self._sweeps} Jacobi sweep(s) towards dashpots centred on "
                                "both discs"
            if self._implicit else
            "explicit (BALL's): the relative velocity at n-1/2",
            "global_damping_alpha": self._alpha,
            "global_damping_meaning": "mass-proportional, on absolute velocity and spin, "
                                      "1/time (eq. 3.4-3.5)",
            "velocity_cap": self._vcap,
            "velocity_cap_meaning": "each translational velocity component clamped to +-cap",
            "gravity": self._gravity.tolist(),
            "skin": self._skin,
            "overlap_limit": self._overlap_limit,
            "rotation": self._rotation,
            "threads": self._threads_option,
            "threads_now": self.threads(),
            **({"threads_timed": self._choice.summary()} if self._choice else {}),
            "threads_meaning": "the kernel's threads (\"auto\": from "
                               f"{kernel_choice.FLOOR} discs on, whichever of 1 and "
                               f"{auto_threads()} times faster, threads_timed; threads_now: "
                               "for the next stretch when this was written); the results do "
                               "not depend on them",
            "check_step": self._check_step,
            **platen_settings(self.scene, self._wmass, self._wdamp),
        }
