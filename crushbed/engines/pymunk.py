"""The pymunk (Chipmunk2D) engine: rigid discs, impulses read back as contact forces.

Chipmunk is an impulse solver: contacts have no stiffness; each step it finds the impulses that
stop the bodies' approach (sequential impulses, `iterations` passes, warm-started from the last
step) and pushes overlaps apart by a bias velocity. The force a contact carried during a step is
its impulse / step. pymunk objects never leave this file.

Mapping of the scene onto pymunk (every value is written to run.json):
- disc: a Circle on a dynamic Body of mass pi R^2 rho and moment m R^2 / 2.
- wall: a Segment on its own Body, STATIC if it never moves, KINEMATIC if it has a velocity or a
  loading step, and for the spring platen (model.Platen) a DYNAMIC body of infinite moment held
  on a groove along its normal, a DampedSpring to a kinematic driver and a dashpot to ground.
- friction: pymunk multiplies the two shapes' frictions; the BALL law takes the smaller. Each
  shape gets sqrt(mu), which is exact when the two are equal; pairs of unequal materials get a
  pre_solve handler that sets the arbiter's friction to min(mu) every step.
- restitution: e = exp(-pi zeta / sqrt(1 - zeta^2)) of the scene's contact damping zeta (the
  ball engine's dashpot gives that e for a binary impact), each shape sqrt(e).
- global damping: Space.damping = exp(-alpha): velocities decay as exp(-alpha t).
- velocity cap: after each step the discs' velocity components are clamped to +-cap (the ball
  engine clamps before the position update, pymunk after it: one step apart).
- faults: a NaN and a disc centre through a wall are checked after every step, so a run stops
  at that step and names its cycle, as the ball engine does (`_StepGuard`).
- timestep: the same cycle length as the ball engine (dt = FRAC * 2 sqrt(m_min/k), or pinned),
  in `substeps` equal steps (default 1), fixed for the whole run: pymunk scales warm-started
  impulses by dt / previous dt, and a rigid contact has no stiffness limit to follow.
"""

from __future__ import annotations

import math
import sys

import numpy as np
import pymunk
import pymunk.batch as pb

from crushbed.engines import (
    Capabilities,
    Option,
    StepReport,
    check_portable,
    engine_options,
    resolve_loading,
)
from crushbed.errors import SceneError, SimulationError
from crushbed.model import Scene, disc_masses
from crushbed.physics import contacts as contacts_mod
from crushbed.physics.breakage import surviving_order
from crushbed.physics.contact_laws import law_named
from crushbed.physics.state_arrays import MAX_SUBSTEPS, StateArrays, check_discs, whole
from crushbed.physics.timestep import frac_step
from crushbed.physics.walls import discs_behind_walls, platen_settings

OPTIONS = {
    "iterations": Option(10, "solver iterations per step (pymunk's default)", 1, 10000),
    "collision_slop": Option(0.01, "allowed overlap before position correction, as a fraction "
                                   "of the smallest initial radius (pymunk's default 0.1 for "
                                   "the standard bed)", 0.0, 1.0),
    "collision_bias": Option((1.0 - 0.1) ** 60, "fraction of overlap left after 1 time unit "
                                                "of correction (pymunk's default)", 0.0, 1.0,
                             above=True),
    "substeps": Option(1, "pymunk steps per cycle", 1, 1000),
    "rotation": Option(True, "integrate spins; false gives every disc an infinite moment of "
                             "inertia, so that none turns (as the ball engine's option)"),
    "cycles_per_step": Option(1, "cycles one pymunk step covers: a coarser, faster rigid "
                                 "solve (see docs/compare.md); a stretch of cycles it does not "
                                 "divide ends with one shorter step", 1, 1000),
    "overlap_warning": Option(0.01, "mean overlap / diameter above which the run is flagged "
                                    "unphysical", 0.0, 1.0, above=True),
    "threads": Option(1, "threads of Chipmunk's solver (Space(threaded=True) above 1; not on "
                         "Windows). It does not pay up to 10,000 discs on 2 cores, and a "
                         "threaded run does not repeat (benchmarks/bench_pymunk.py)", 1, 64),
}

#: Explicit fines (breakage.fines) are far lighter than their neighbours, more than the
#: sequential impulses hold apart at the default settings (measured, docs/fines.md).
FINES_WARNING = (
    "breakage.fines = 'explicit': the fines are far lighter than their neighbours (down to "
    "1/1500 in the standard scene), more than the rigid solver holds apart at these settings "
    "(the standard scene, 8 seeds: fines sank into their neighbours by up to 1.4 of their "
    "radius, one crossed a wall); "
    "engine.pymunk.iterations = 40, cycles_per_step = 1 and collision_slop = 0.001 kept them "
    "under 0.63 (docs/fines.md)")

_BF = pb.BodyFields
_AF = pb.ArbiterFields
_ARB_FIELDS = (_AF.BODY_A_ID | _AF.BODY_B_ID | _AF.TOTAL_IMPULSE | _AF.NORMAL
               | _AF.CONTACT_COUNT | _AF.DISTANCE_1)
_ARB_LAYOUT = pb.get_arbiter_layout(_ARB_FIELDS)
_AI, _AC, _AJ, _AD = (_ARB_LAYOUT[f][0] for f in (_AF.BODY_A_ID, _AF.CONTACT_COUNT,
                                                  _AF.TOTAL_IMPULSE, _AF.DISTANCE_1))
# one slice each: a's id then b's; the impulse then the normal
assert _ARB_LAYOUT[_AF.BODY_B_ID][0] == _AI + 1 and _ARB_LAYOUT[_AF.NORMAL][0] == _AJ + 2
_WALL_GROUP = 1  # wall shapes never collide with each other
# What the check after every step reads (every body, one call): angle, position, velocity.
_STEP_FIELDS = _BF.ANGLE | _BF.POSITION | _BF.VELOCITY
_STEP_LAYOUT = pb.get_body_layout(_STEP_FIELDS)
_SA, _SP, _SV = (_STEP_LAYOUT[f][0] for f in (_BF.ANGLE, _BF.POSITION, _BF.VELOCITY))
_DISC_FIELDS = _BF.POSITION | _BF.VELOCITY | _BF.ANGULAR_VELOCITY
_DISC_LAYOUT = pb.get_body_layout(_DISC_FIELDS)
_DP, _DV, _DW = (_DISC_LAYOUT[f][0] for f in (_BF.POSITION, _BF.VELOCITY, _BF.ANGULAR_VELOCITY))


def _platen_velocity(body, gravity, damping, dt) -> None:
    pymunk.Body.update_velocity(body, (0.0, 0.0), 1.0, dt)


class PymunkEngine(Capabilities):
    """The scene in a pymunk Space (see the module docstring for the mapping)."""

    name = "pymunk"
    compiled = False

    def __init__(self, scene: Scene) -> None:
        opts = engine_options(scene, self.name, OPTIONS)
        self.scene = scene
        bed = scene.bed
        self._materials = scene.materials
        self._iterations = opts["iterations"]
        self._threads = opts["threads"]
        self._substeps = opts["substeps"]
        self._rotation = opts["rotation"]
        self._cycles_per_step = opts["cycles_per_step"]
        if self._substeps > 1 and self._cycles_per_step > 1:
            raise SceneError("pymunk options substeps and cycles_per_step cannot both be > 1")
        self._overlap_warning = opts["overlap_warning"]
        r_min = float(bed.r.min())
        self._slop = opts["collision_slop"] * r_min
        # _StepGuard: a disc nearer a wall's line gets the exact test; the second term keeps
        # the margin above the rounding of its bound in a scene of large coordinates
        extent = max((float(np.abs(w.point).max()) + w.length for w in scene.walls), default=0.0)
        self._guard_margin = 1e-6 * r_min + 1e-12 * extent
        self._bias = opts["collision_bias"]
        if self._bias == 1.0:
            raise SceneError("engine option engine.pymunk.collision_bias must be < 1 (1 never "
                             "corrects an overlap); got 1.0")
        # a rigid engine takes from the contact law only its restitution (the laws and the
        # damping it cannot run are refused by name: engines.FEATURES)
        self._law = law_named(scene.contact_law)
        self._e = self._law.restitution(scene.damping.contact)
        self._alpha = scene.damping.global_
        self._vcap = float(scene.velocity_cap or 0.0)

        mass = disc_masses(self._materials, bed.r, bed.material)
        k_max = max(max(m.kn, m.ks) for m in (self._materials[i] for i in set(bed.material)))
        ts = scene.timestep
        self._dt = float(ts.dt) if ts.dt is not None else frac_step(float(mass.min()), k_max,
                                                                     ts.frac)
        self._dt_pinned = ts.dt is not None
        self._bed_mass = float(mass.sum())
        self._walls_init = scene.walls
        self._build_space()
        self._add_walls()
        self._add_rollers()
        self._discs: list[tuple[pymunk.Body, pymunk.Circle]] = []
        self._r = np.zeros(0)
        self._mat = np.zeros(0, np.int64)
        self._add_discs(bed.x, bed.r, bed.v, bed.w, bed.material)
        self._index()
        self.warnings: list[str] = []
        if scene.breakage.enabled and scene.breakage.fines == "explicit" and (
                self._iterations < 40 or self._cycles_per_step > 1
                or opts["collision_slop"] > 0.001):
            self.warnings.append(FINES_WARNING)
        self._unphysical_since: int | None = None
        self._steps_done = 0
        self._cycles_done = 0  # (the cycle a warning names)
        self._last_step = self._step_length()  # impulses are read over it
        # the energy budget's inputs, summed since the run began (`energy`)
        self._wall_work = np.zeros(len(self._wall_bodies))
        self._gravity_work = 0.0
        self._force_then = np.zeros((len(self._wall_bodies), 2))
        self._roller_work = np.zeros(len(self._rollers))
        self._roller_then = np.zeros((len(self._rollers), 3))  # force and moment on the bed
        self._mark_energy()

    # ----------------------------------------------------------------- building
    def _build_space(self) -> None:
        sp = pymunk.Space(threaded=self._threads > 1)
        if self._threads > 1:
            sp.threads = self._threads
        sp.iterations = self._iterations
        sp.gravity = tuple(float(g) for g in self.scene.gravity)
        sp.damping = math.exp(-self._alpha)
        sp.collision_slop = self._slop
        sp.collision_bias = self._bias
        self.space = sp
        # BALL takes the smaller friction of a pair; pymunk multiplies the shapes' values.
        mus = [m.friction for m in self._materials]
        for a in range(len(mus)):
            for b in range(a, len(mus)):
                if not math.isclose(math.sqrt(mus[a] * mus[b]), min(mus[a], mus[b]),
                                    rel_tol=1e-12, abs_tol=1e-15):
                    mu = min(mus[a], mus[b])

                    def pre_solve(arbiter, space, data, mu=mu):
                        arbiter.friction = mu

                    sp.on_collision(a, b, pre_solve=pre_solve)

    def _shape_props(self, shape: pymunk.Shape, material: int) -> None:
        shape.friction = math.sqrt(self._materials[material].friction)
        shape.elasticity = math.sqrt(self._e)
        shape.collision_type = int(material)

    def _add_walls(self) -> None:
        sp = self.space
        moving = {s.wall for s in self.scene.loading}
        pl = self.scene.platen
        self._wall_bodies: list[pymunk.Body] = []
        self._wall_angle0 = np.radians([w.angle for w in self._walls_init]).reshape(-1)
        self._wlen = np.array([w.length for w in self._walls_init], dtype=float).reshape(-1)
        self._platen = None
        for k, w in enumerate(self._walls_init):
            spring = pl.mode == "spring" and pl.wall == w.name
            if spring:
                mass = pl.mass if pl.mass > 0 else self._bed_mass
                body = pymunk.Body(mass, float("inf"))
                # The platen's mass is for its dynamics only: no weight, and no global damping
                # (it has its own dashpot), as in the ball engine; Space.damping would otherwise
                # scale the spring's impulse by exp(-alpha h) each step.
                body.velocity_func = _platen_velocity
            elif w.name in moving or np.any(w.velocity != 0) or w.spin != 0:
                body = pymunk.Body(body_type=pymunk.Body.KINEMATIC)
                body.velocity = tuple(w.velocity)
                body.angular_velocity = float(w.spin)
            else:
                body = pymunk.Body(body_type=pymunk.Body.STATIC)
            body.position = tuple(w.point)
            seg = pymunk.Segment(body, (0.0, 0.0), (w.length * math.cos(self._wall_angle0[k]),
                                                    w.length * math.sin(self._wall_angle0[k])),
                                 0.0)
            self._shape_props(seg, w.material)
            seg.filter = pymunk.ShapeFilter(group=_WALL_GROUP)
            sp.add(body, seg)
            self._wall_bodies.append(body)
            if spring:
                self._add_platen(k, body, mass)

    def _add_platen(self, k: int, platen: pymunk.Body, mass: float) -> None:
        """The load cell of model.Platen: a driver moving at the prescribed velocity, a spring
        from it to the platen, a groove that keeps the platen on its normal, a dashpot to ground."""
        pl = self.scene.platen
        n_in = self._walls_init[k].normal
        reach = 10.0 * float(self._wlen.max())  # the spring's rest length, along the normal
        start = np.asarray(platen.position)
        driver = pymunk.Body(body_type=pymunk.Body.KINEMATIC)
        driver.position = tuple(start - reach * n_in)
        driver.velocity = tuple(self._walls_init[k].velocity)
        spring = pymunk.DampedSpring(driver, platen, (0, 0), (0, 0), reach, pl.stiffness, 0.0)
        groove = pymunk.GrooveJoint(driver, platen, (0, 0), tuple(2.0 * reach * n_in), (0, 0))
        c = pl.damping * 2.0 * math.sqrt(pl.stiffness * mass)
        ground = pymunk.Body(body_type=pymunk.Body.STATIC)
        ground.position = tuple(start - reach * n_in)
        dashpot = pymunk.DampedSpring(ground, platen, (0, 0), (0, 0), reach, 0.0, c)
        self.space.add(driver, ground, spring, groove, dashpot)
        self._platen = {"wall": k, "driver": driver, "mass": mass, "dashpot": c}

    def _add_rollers(self) -> None:
        """The scene's rollers (model.Roller) as circle bodies: kinematic where both parts of
        their motion are, else dynamic, their kinematic part held at its prescribed value and
        their prescribed force and torque added in their velocity function (no global
        damping: as in the ball engine, a roller is not damped). They meet discs only."""
        self._rollers: list[pymunk.Body] = []
        self._roller_drive = [[np.asarray(ro.velocity, float).copy(), float(ro.spin)]
                              for ro in self.scene.rollers]
        for k, ro in enumerate(self.scene.rollers):
            if ro.translate == "kinematic" and ro.rotate == "kinematic":
                body = pymunk.Body(body_type=pymunk.Body.KINEMATIC)
            else:
                mass, inertia = ro.body_mass(self._materials)
                body = pymunk.Body(mass, inertia)
                body.velocity_func = self._roller_velocity(k, ro)
            body.position = tuple(ro.centre)
            body.velocity = tuple(ro.velocity)
            body.angular_velocity = float(ro.spin)
            shape = pymunk.Circle(body, float(ro.radius))
            self._shape_props(shape, ro.material)
            shape.filter = pymunk.ShapeFilter(group=_WALL_GROUP)
            self.space.add(body, shape)
            self._rollers.append(body)

    def _roller_velocity(self, k: int, ro):
        drive = self._roller_drive

        def update(body, gravity, damping, dt) -> None:
            body.force = (body.force[0] + ro.force[0], body.force[1] + ro.force[1])
            body.torque = body.torque + ro.torque
            pymunk.Body.update_velocity(body, gravity, 1.0, dt)
            if ro.translate == "kinematic":
                body.velocity = tuple(drive[k][0])
            if ro.rotate == "kinematic":
                body.angular_velocity = drive[k][1]

        return update

    def set_roller_motion(self, roller: int, velocity, spin: float = 0.0) -> None:
        """A roller's kinematic parts move at `velocity` and spin at `spin` from now on."""
        ro, body = self.scene.rollers[roller], self._rollers[roller]
        self._roller_drive[roller] = [np.asarray(velocity, float).copy(), float(spin)]
        if ro.translate == "kinematic":
            body.velocity = tuple(float(c) for c in velocity)
        if ro.rotate == "kinematic":
            body.angular_velocity = float(spin)

    def _roller_loads(self) -> np.ndarray:
        """The bed's force and moment on each roller in the last step, (K, 3): minus the
        impulses the rollers' arbiters put on the discs, over the step, each at the rim point
        on the line to the disc's centre."""
        out = np.zeros((len(self._rollers), 3))
        if not self._rollers:
            return out
        me, other, j, _, cnt, _ = self._arbiters()
        walls = len(self._wall_bodies)
        k = -1 - other - walls
        on = (cnt > 0) & (me >= 0) & (other < 0) & (k >= 0) & (k < len(self._rollers))
        if not on.any():
            return out
        x = self._now("discs")["x"][me[on]]
        c = np.array([tuple(self._rollers[i].position) for i in k[on]])
        rad = np.array([self.scene.rollers[i].radius for i in k[on]])
        arm = contacts_mod.rim_points(x, c, rad) - c
        f = -j[on] / self._last_step
        out[:, 0] = np.bincount(k[on], f[:, 0], len(self._rollers))
        out[:, 1] = np.bincount(k[on], f[:, 1], len(self._rollers))
        out[:, 2] = np.bincount(k[on], arm[:, 0] * f[:, 1] - arm[:, 1] * f[:, 0],
                                len(self._rollers))
        return out

    def rollers(self) -> list[dict]:
        """Each roller now (as BallEngine.rollers)."""
        loads = self._roller_loads()
        return [{"x": float(b.position[0]), "y": float(b.position[1]),
                 "radius": float(ro.radius), "vx": float(b.velocity[0]),
                 "vy": float(b.velocity[1]), "spin": float(b.angular_velocity),
                 "angle": float(b.angle), "fx": float(f[0]), "fy": float(f[1]),
                 "torque": float(f[2]), "work": float(wk)}
                for ro, b, f, wk in zip(self.scene.rollers, self._rollers, loads,
                                        self._roller_work, strict=True)]

    def _add_discs(self, x, r, v, w, material) -> None:
        masses = disc_masses(self._materials, r, material)
        for xi, ri, vi, wi, mi, m in zip(np.asarray(x, float), np.asarray(r, float),
                                         np.asarray(v, float), np.asarray(w, float),
                                         np.asarray(material, np.int64), masses, strict=True):
            m = float(m)
            body = pymunk.Body(m, 0.5 * m * ri * ri if self._rotation else float("inf"))
            body.position = (float(xi[0]), float(xi[1]))
            body.velocity = (float(vi[0]), float(vi[1]))
            body.angular_velocity = float(wi)
            shape = pymunk.Circle(body, float(ri))
            self._shape_props(shape, int(mi))
            self.space.add(body, shape)
            self._discs.append((body, shape))
        self._r = np.concatenate([self._r, np.asarray(r, float)])
        self._mat = np.concatenate([self._mat, np.asarray(material, np.int64)])
        self._m = np.array([b.mass for b, _ in self._discs])

    def _index(self) -> None:
        """Map pymunk's body order (batch rows) and body ids to disc and wall indices."""
        buf = pb.Buffer()
        pb.get_space_bodies(self.space, _BF.BODY_ID, buf)
        ids = np.frombuffer(buf.int_buf(), dtype=np.uintp).astype(np.int64)
        disc_ids = np.array([b.id for b, _ in self._discs], dtype=np.int64)
        wall_ids = np.array([b.id for b in self._wall_bodies], dtype=np.int64)
        roller_ids = np.array([b.id for b in self._rollers], dtype=np.int64)
        # body id -> code: disc index >= 0, wall k -> -1 - k, roller k -> -1 - (walls + k)
        keys = np.concatenate([disc_ids, wall_ids, roller_ids])
        codes = np.concatenate([np.arange(len(disc_ids)), -1 - np.arange(len(wall_ids)),
                                -1 - len(wall_ids) - np.arange(len(roller_ids))])
        order = np.argsort(keys)
        self._id_keys, self._id_codes = keys[order], codes[order]
        self._n_rows = len(ids)
        self._rows = self._lookup(ids, default=-10**9)
        rows = np.full(len(disc_ids), -1, np.int64)
        is_disc = self._rows >= 0
        rows[self._rows[is_disc]] = np.flatnonzero(is_disc)
        is_wall = (self._rows < 0) & (self._rows >= -len(wall_ids))
        wall_rows = np.full(len(wall_ids), -1, np.int64)
        wall_rows[-1 - self._rows[is_wall]] = np.flatnonzero(is_wall)
        self._rows, self._wall_rows = rows, wall_rows
        # Chipmunk keeps the discs together (a removed body's slot takes the last body), so
        # the per-step bounds read them as one slice; a fancy index otherwise.
        lo = int(rows.min()) if len(rows) else 0
        together = len(rows) > 0 and int(rows.max()) - lo + 1 == len(rows)
        self._disc_block = slice(lo, lo + len(rows)) if together else rows
        self._buf = pb.Buffer()
        self._arb_buf = pb.Buffer()
        self._cache: dict = {}

    def _lookup(self, ids: np.ndarray, default: int = -10**9) -> np.ndarray:
        """Codes of body ids (disc index, or -1 - wall index); `default` for other bodies."""
        k = np.searchsorted(self._id_keys, ids)
        k = np.clip(k, 0, len(self._id_keys) - 1)
        found = self._id_keys[k] == ids
        return np.where(found, self._id_codes[k], default)

    # ----------------------------------------------------------------- protocol
    @property
    def n(self) -> int:
        return len(self._discs)

    @property
    def dt(self) -> float:
        return self._dt

    @property
    def substeps(self) -> int:
        return self._substeps

    @property
    def cycles_per_step(self) -> int:
        return self._cycles_per_step

    def step(self, cycles: int) -> StepReport:
        """Advance `cycles` cycles, checked after every pymunk step (`_StepGuard`): a fault
        stops the engine at that step, and the SimulationError's cycle_in_stretch says at the
        end of which cycle (`_cycle_of_step`)."""
        if cycles <= 0:
            return StepReport(0.0, 0.0, 0)
        k = self._cycles_per_step
        # k cycles a step (k = 1 with substeps); a stretch that k does not divide (a sample,
        # check or loading cycle between) ends with one shorter step of the cycles left
        n_steps, rest = divmod(cycles * self._substeps, k)
        h = self._step_length()
        step = self.space.step
        guard = _StepGuard(self)
        clear = guard.clear
        for s in range(n_steps + (rest > 0)):
            self._last_step = h if s < n_steps else rest * self._dt
            step(self._last_step)
            if clear():
                continue
            exc = self._after_step(guard)
            if exc is not None:
                self._steps_done += s + 1
                self._cache = {}
                exc.cycle_in_stretch = self._cycle_of_step(s, cycles)
                self._cycles_done += exc.cycle_in_stretch
                raise exc
        self._steps_done += n_steps + (rest > 0)
        self._cycles_done += cycles
        self._cache = {}
        return self._check()

    def _cycle_of_step(self, s: int, cycles: int) -> int:
        """The cycle of a stretch of `cycles` (1 = its first) at whose end step `s` (0 = its
        first) ends: with substeps, the cycle the step is in (the ball engine's count); with
        cycles_per_step k, the last of the step's k cycles (or the stretch's last, for its
        shorter last step), since Chipmunk has no state inside a step. The stop is exact to
        the step, and the engine's state is that cycle's."""
        return min(((s + 1) * self._cycles_per_step - 1) // self._substeps + 1, cycles)

    def _after_step(self, guard: _StepGuard) -> SimulationError | None:
        """After a step that `_StepGuard.clear` did not pass (a disc within the margin of a
        wall's line or behind it, a value not finite, or a velocity component past the cap):
        the exact test (`_fault`) on the walls concerned, then the cap, which clamps the discs'
        components to +-cap."""
        (_, _, vx0, vy0), (_, _, vx1, vy1) = guard.lo, guard.hi
        exc = self._fault(guard.a, guard.near())
        if exc is not None:
            return exc
        cap = self._vcap
        if cap > 0 and (vx0 < -cap or vy0 < -cap or vx1 > cap or vy1 > cap):
            v = guard.a[:, _SV:_SV + 2].copy()  # every body: the walls' own go back as read
            rows = self._rows
            v[rows] = np.clip(v[rows], -cap, cap)
            up = pb.Buffer()
            up.set_float_buf(v.tobytes())
            pb.set_space_bodies(self.space, _BF.VELOCITY, up)
        return None

    def _fault(self, a: np.ndarray, walls: list[int]) -> SimulationError | None:
        """The exact test on the batch read `a`: a disc's position or velocity not finite, or
        its centre behind one of `walls` within the wall's length
        (physics.walls.discs_behind_walls)."""
        x = a[self._rows, _SP:_SP + 2]
        v = a[self._rows, _SV:_SV + 2]
        bad = ~np.isfinite(x).all(1) | ~np.isfinite(v).all(1)
        if bad.any():
            return SimulationError(f"disc {int(np.flatnonzero(bad)[0])}: position or velocity "
                                   "became NaN or infinite", "nan")
        if not walls:
            return None
        rows = self._wall_rows[walls]
        behind = discs_behind_walls(x, a[rows, _SP:_SP + 2],
                                    self._wall_angle0[walls] + a[rows, _SA], self._wlen[walls])
        if behind is None:
            return None
        i, k = behind[0], walls[behind[1]]
        return SimulationError(
            f"disc {i} passed through wall {self._walls_init[k].name!r} (at x = "
            f"{x[i].round(3).tolist()}): a rigid solver lets a fast small disc cross a thin "
            "wall in one step; use smaller steps (engine substeps) or a velocity cap", "escape")

    def _step_length(self) -> float:
        """One pymunk step: dt / substeps, or cycles_per_step * dt."""
        return self._dt * self._cycles_per_step / self._substeps

    def _mark_energy(self) -> None:
        """Where the discs, walls and rollers are, as the next stretch's work is counted
        from."""
        self._x_then = self._now("discs")["x"]
        self._mid_then = self._midpoints()
        self._roller_pos_then = np.array([[*b.position, b.angle]
                                          for b in self._rollers]).reshape(-1, 3)

    def _midpoints(self) -> np.ndarray:
        """Each wall's midpoint, as physics.walls.wall_midpoints gives it from the segments
        (the same operations, so the same digits)."""
        p0, ang = self._wall_geometry()
        end = p0 + self._wlen[:, None] * np.stack([np.cos(ang), np.sin(ang)], axis=1)
        return 0.5 * (p0 + end)

    def _account_energy(self) -> None:
        """The walls' and gravity's work over the stretch just ended. Chipmunk's contact forces
        are read only at the ends of stretches (reading them every step is what costs,
        benchmarks/bench_optional_work.py), so a wall's work is its mean force at the two
        ends times its midpoint's travel (quasi-static, as checks.EnergyCheck counts it), and
        gravity's is m g times each disc's travel (exact: constant force)."""
        force = -self._now("wall_forces")  # on the bed, from each wall
        mid = self._midpoints()
        self._wall_work += np.sum(0.5 * (force + self._force_then) * (mid - self._mid_then),
                                  axis=1)
        x = self._now("discs")["x"]
        g = np.asarray(self.scene.gravity, dtype=float)
        self._gravity_work += float(np.sum(self._m[:, None] * g * (x - self._x_then)))
        self._force_then = force
        self._x_then, self._mid_then = x, mid
        if self._rollers:  # a roller's work on the bed: its mean load at the ends times its
            # centre's travel and its turn
            load = -self._roller_loads()  # on the bed
            pos = np.array([[*b.position, b.angle] for b in self._rollers])
            self._roller_work += np.sum(0.5 * (load + self._roller_then)
                                        * (pos - self._roller_pos_then), axis=1)
            self._roller_then, self._roller_pos_then = load, pos

    def energy(self) -> dict:
        """Kinetic energy now, and the walls' and gravity's work since the run began; a rigid
        solver has no springs or dashpots to report, so its losses are the budget's
        residual (Engine.energy)."""
        d = self._now("discs")
        ke = 0.5 * float(np.sum(self._m * np.sum(d["v"] ** 2, axis=1))
                         + np.sum(0.5 * self._m * self._r**2 * d["w"] ** 2))
        out = {"kinetic": ke, "wall_work": self._wall_work.copy(),
               "gravity_work": self._gravity_work}
        if self._rollers:
            out["roller_work"] = self._roller_work.copy()
        return out

    def _check(self) -> StepReport:
        """At the end of a stretch (NaN and a disc through a wall are caught after every step,
        `_after_step`): the energy budget's work terms, the report, and a flag on a jammed
        rigid bed under displacement control (overlaps beyond what the solver can hold)."""
        self._account_energy()
        d = self._now("discs")
        ca, cb, _, _, cnt, dist = self._arbiters()
        live = (cnt > 0) & ((ca >= 0) | (cb >= 0))
        ratio = 0.0
        mean_over = 0.0
        if live.any():
            over = np.clip(-dist[live], 0.0, None)
            ra = np.where(ca[live] >= 0, self._r[np.maximum(ca[live], 0)], np.inf)
            rb = np.where(cb[live] >= 0, self._r[np.maximum(cb[live], 0)], np.inf)
            ratio = float(np.max(over / np.minimum(ra, rb)))
            mean_over = float(np.mean(over) / (2.0 * np.mean(self._r)))
        if self._unphysical_since is None:
            why = None
            if mean_over > self._overlap_warning:
                why = (f"mean overlap {100 * mean_over:.2f} % of a diameter (limit "
                       f"{100 * self._overlap_warning:g} %): the rigid solver can no longer "
                       "keep the discs apart")
            elif self._jammed_under_kinematic_wall():
                why = ("a load path spans from a kinematic wall moving into the bed to the "
                       "wall opposite (it carries over half the force, two checks running): "
                       "the rigid bed is jammed under displacement control")
            if why:
                self._unphysical_since = self._cycles_done
                self.warnings.append(
                    f"cycle {self._unphysical_since}: {why}; wall forces now depend on the "
                    "solver's settings (iterations, collision_bias, step), not on the material. "
                    "Use platen.mode = 'spring' (docs/loading-modes.md)."
                )
        ke = 0.5 * float(np.sum(self._m * np.sum(d["v"] ** 2, axis=1))
                         + np.sum(0.5 * self._m * self._r**2 * d["w"] ** 2))
        return StepReport(ratio, ke, 0)

    def _jammed_under_kinematic_wall(self) -> bool:
        """True from the second check in a row at which a kinematic wall moving into the bed
        and the wall facing it both carry force, the far one over half the near one's."""
        p0, ang = self._wall_geometry()
        normals = np.stack([-np.sin(ang), np.cos(ang)], axis=1)
        forces = None
        jammed = False
        for k, body in enumerate(self._wall_bodies):
            if body.body_type != pymunk.Body.KINEMATIC:
                continue
            if np.dot(np.asarray(body.velocity), normals[k]) <= 0:
                continue  # not moving into the bed
            if forces is None:
                forces = self._now("wall_forces")
            facing = normals @ normals[k]
            opp = int(np.argmin(facing))
            if facing[opp] > -0.9:
                continue
            near = -forces[k] @ normals[k]
            far = -forces[opp] @ normals[opp]
            jammed |= bool(near > 0 and far > 0.5 * near)
        self._jam_count = (getattr(self, "_jam_count", 0) + 1) if jammed else 0
        return self._jam_count >= 2

    def _wall_geometry(self) -> tuple[np.ndarray, np.ndarray]:
        """Each wall's start point and direction now (read once between steps)."""
        if self._cache.get("geometry") is None:
            p0 = np.array([tuple(b.position) for b in self._wall_bodies],
                          dtype=float).reshape(-1, 2)
            ang = self._wall_angle0 + np.array([b.angle for b in self._wall_bodies], dtype=float)
            self._cache["geometry"] = p0, ang
        p0, ang = self._cache["geometry"]
        return p0.copy(), ang.copy()

    def discs(self) -> dict[str, np.ndarray]:
        return {k: v.copy() for k, v in self._now("discs").items()}

    def _now(self, what: str):
        """The discs ("discs") or wall forces ("wall_forces") at this moment between steps:
        read once, shared by the stretch-end check, the run's history and checks; the
        engine's own uses take it uncopied."""
        if self._cache.get(what) is None:
            read = self._read_discs if what == "discs" else self._read_wall_forces
            self._cache[what] = read()
        return self._cache[what]

    def _read_discs(self) -> dict[str, np.ndarray]:
        buf = self._buf
        buf.clear()
        pb.get_space_bodies(self.space, _DISC_FIELDS, buf)
        a = np.frombuffer(buf.float_buf(), dtype=np.float64).reshape(self._n_rows, -1)[self._rows]
        return {"x": a[:, _DP:_DP + 2].copy(), "r": self._r.copy(), "v": a[:, _DV:_DV + 2].copy(),
                "w": a[:, _DW].copy(), "material": self._mat.copy()}

    def _arbiters(self):
        """Every arbiter as (disc, other, impulse, normal, contact count, distance), oriented
        from its disc (the smaller index of two; `other` is a disc index or -1 - wall) and
        sorted by (disc, other); read once between steps (the run loop's check, sample and
        figures share it)."""
        if self._cache.get("arbiters") is None:
            self._cache["arbiters"] = self._read_arbiters()
        return self._cache["arbiters"]

    def _read_arbiters(self):
        """pymunk's batch lists the arbiters in the order of Chipmunk's cached-arbiter hash
        set, keyed by the shapes' addresses, so the order changes from run to run. Every sum
        over contacts (wall forces, stresses) would then round differently: sorting by disc
        index makes two runs byte-identical."""
        buf = self._arb_buf
        buf.clear()  # refilled in place: everything returned below is a copy
        pb.get_space_arbiters(self.space, _ARB_FIELDS, buf)
        fl = np.frombuffer(buf.float_buf(), dtype=np.float64).reshape(-1, _ARB_LAYOUT.float_stride)
        # body ids are addresses (below 2**63): read as int64, as _index keys them
        it = np.frombuffer(buf.int_buf(), dtype=np.int64).reshape(-1, _ARB_LAYOUT.int_stride)
        ca, cb = self._lookup(it[:, _AI:_AI + 2]).T
        # The impulse on body a and the normal from a; on b both are negated (exactly).
        flip = (cb >= 0) & ((ca < 0) | (cb < ca))
        me = np.where(flip, cb, ca)
        other = ca + cb - me
        walls = len(self._wall_bodies)
        order = np.argsort(me * (self.n + walls) + (other + walls))  # by (me, other); unique
        me, other, fl = me[order], other[order], fl[order]
        jn = np.where(flip[order], -1.0, 1.0)[:, None] * fl[:, _AJ:_AJ + 4]
        return (me, other, jn[:, 0:2], jn[:, 2:4], it[order, _AC], fl[:, _AD])

    def _contact_lists(self):
        """Disc-disc pairs and disc-wall contacts from the live arbiters, as arrays
        (i, j, fn, fs) and (disc, wall, fn, fs). pymunk also lists pairs that separated in the
        last few steps, with no contact points: those go. Read once between steps."""
        if self._cache.get("lists") is None:
            self._cache["lists"] = self._read_contact_lists()
        return self._cache["lists"]

    def _read_contact_lists(self):
        me, other, j, n, cnt, _ = self._arbiters()
        h = self._last_step
        live = cnt > 0
        t = np.stack([-n[:, 1], n[:, 0]], axis=1)
        fn = -np.einsum("ij,ij->i", j, n) / h
        fs = np.einsum("ij,ij->i", j, t) / h  # the impulses of the last step, over its length
        pair = live & (me >= 0) & (other >= 0)
        # walls, and rollers after them (-1 - (walls + k)): a roller's contacts are a wall's
        wall = live & (me >= 0) & (other < 0) & (other >= -len(self._wall_bodies)
                                                  - len(self._rollers))
        pairs = np.stack([me[pair], other[pair], fn[pair], fs[pair]], axis=1)
        walls = np.stack([me[wall], -1 - other[wall], fn[wall], fs[wall]], axis=1)
        return pairs, walls

    def contacts(self) -> contacts_mod.Contacts:
        pa, wa = self._contact_lists()
        d = self.discs()
        wd, wk = wa[:, 0].astype(np.int64), wa[:, 1].astype(np.int64)
        p0, ang = self._wall_geometry()
        nw = len(self._wall_bodies)
        at_wall = wk < nw
        q = np.zeros((len(wd), 2))
        q[at_wall] = contacts_mod.wall_points(d["x"], wd[at_wall], wk[at_wall], p0, ang,
                                              self._wlen).reshape(-1, 2)
        if len(self._rollers):  # a roller's contact: its rim on the line to the disc
            rk = wk[~at_wall] - nw
            c = np.array([tuple(self._rollers[k].position) for k in rk]).reshape(-1, 2)
            rad = np.array([self.scene.rollers[k].radius for k in rk])
            q[~at_wall] = contacts_mod.rim_points(d["x"][wd[~at_wall]], c, rad)
        bodies = self._law.rows(self._materials, [w.material for w in self._walls_init]
                                + [ro.material for ro in self.scene.rollers])
        return contacts_mod.build(
            d["x"], d["r"], self._law.rows(self._materials, d["material"]),
            pa[:, 0].astype(np.int64), pa[:, 1].astype(np.int64), pa[:, 2], pa[:, 3], wd, wk,
            wa[:, 2], wa[:, 3], q, bodies, law=self._law,
        )

    def wall_forces(self) -> np.ndarray:
        """The force the bed puts on each wall in the last step: minus the sum of the forces
        the walls put on the discs. Read once between steps (the energy budget's work at a
        stretch's end, then the run's history and checks)."""
        return self._now("wall_forces").copy()

    def _read_wall_forces(self) -> np.ndarray:
        """Minus the sum of the walls' impulses on the discs in the last step, over its length
        (the live wall arbiters' total impulses, as Chipmunk applied them)."""
        me, other, j, _, cnt, _ = self._arbiters()
        walls = len(self._wall_bodies)
        on = (cnt > 0) & (me >= 0) & (other < 0) & (other >= -walls)  # walls, not rollers
        if not on.any():
            return np.zeros((walls, 2))  # (bincount's sum of nothing would be integer)
        k = -1 - other[on]
        h = self._last_step
        return -np.stack([np.bincount(k, j[on, 0] / h, walls),
                          np.bincount(k, j[on, 1] / h, walls)], axis=1)

    def wall_segments(self) -> list[tuple[np.ndarray, np.ndarray]]:
        if self._cache.get("segments") is None:  # read once between steps
            p0, ang = self._wall_geometry()
            u = np.stack([np.cos(ang), np.sin(ang)], axis=1)
            self._cache["segments"] = [(p0[k], p0[k] + self._wlen[k] * u[k])
                                       for k in range(len(p0))]
        return [(a.copy(), b.copy()) for a, b in self._cache["segments"]]

    def set_wall_motion(self, wall: int, velocity, spin: float = 0.0) -> None:
        if self._platen is not None and self._platen["wall"] == wall:
            self._platen["driver"].velocity = tuple(float(c) for c in velocity)
            return
        body = self._wall_bodies[wall]
        if body.body_type == pymunk.Body.STATIC:
            raise SceneError(f"wall {self._walls_init[wall].name!r} was built static")
        body.velocity = tuple(float(c) for c in velocity)
        body.angular_velocity = float(spin)

    def replace_discs(self, parents, x, r, v, w, material) -> None:
        """Remove the parents' bodies and add the fragments (between steps, never inside a
        callback: pymunk forbids changing the space during a step)."""
        parents = np.asarray(parents, dtype=np.int64)
        if len(parents) == 0 and len(r) == 0:
            return
        keep = surviving_order(self.n, parents)
        for p in parents:
            body, shape = self._discs[p]
            self.space.remove(body, shape)
        self._discs = [self._discs[i] for i in keep]
        self._r = self._r[keep]
        self._mat = self._mat[keep]
        self._add_discs(x, r, v, w, material)
        self._index()
        self._x_then = self.discs()["x"]  # gravity's work on the fragments counts from here

    # ----------------------------------------------------------------- checkpoints
    def get_state(self) -> dict[str, np.ndarray]:
        """Positions, velocities, angles of every body: set_state gives them back bit for bit,
        and the first step's positions with them. Not what Chipmunk keeps inside: the last
        step's impulses (warm starting; pymunk reaches them only through its private pickling)
        and the broadphase tree, whose shape sets the order the solver visits contacts in and
        which a rebuilt space grows anew. Once discs touch, a restart therefore continues the
        same bed but not the same digits (tests/test_repeatability.py measures it)."""
        d = self.discs()
        ang = np.array([b.angle for b, _ in self._discs])
        wb = self._wall_bodies
        state = {
            "x": d["x"], "r": d["r"], "v": d["v"], "w": d["w"], "mat": d["material"],
            "angle": ang,
            "wall_position": np.array([tuple(b.position) for b in wb]).reshape(-1, 2),
            "wall_velocity": np.array([tuple(b.velocity) for b in wb]).reshape(-1, 2),
            "wall_angle": np.array([b.angle for b in wb]).reshape(-1),
            "wall_spin": np.array([b.angular_velocity for b in wb]).reshape(-1),
            "timestep": np.array([self._dt, self._substeps, self._steps_done], dtype=float),
            "wall_work": self._wall_work.copy(), "gravity_work": np.array([self._gravity_work]),
            "wall_force_then": self._force_then.copy(),
        }
        if self._platen is not None:
            drv = self._platen["driver"]
            state["driver"] = np.array([*drv.position, *drv.velocity])
        if self._rollers:
            state["roller_state"] = np.array([[*b.position, b.angle, *b.velocity,
                                               b.angular_velocity] for b in self._rollers])
            state["roller_drive"] = np.array([[*v, w] for v, w in self._roller_drive])
            state["roller_work"] = self._roller_work.copy()
            state["roller_then"] = self._roller_then.copy()
        state.update({f"portable/{k}": v for k, v in self.portable_state().items()})
        return state

    def portable_state(self) -> dict[str, np.ndarray]:
        d = self.discs()
        p0, ang = self._wall_geometry()
        wb = self._wall_bodies
        out = {"x": d["x"], "r": d["r"], "v": d["v"], "w": d["w"], "mat": d["material"],
               "wall_p0": p0, "wall_angle": ang,
               "wall_velocity": np.array([tuple(b.velocity) for b in wb]).reshape(-1, 2),
               "wall_spin": np.array([b.angular_velocity for b in wb]).reshape(-1)}
        if self._rollers:
            rb = self._rollers
            out.update(roller_x=np.array([tuple(b.position) for b in rb]),
                       roller_angle=np.array([b.angle for b in rb]),
                       roller_velocity=np.array([tuple(b.velocity) for b in rb]),
                       roller_spin=np.array([b.angular_velocity for b in rb]))
        return out

    def load_portable(self, state: dict[str, np.ndarray]) -> None:
        """Start from another engine's state; a platen's spring starts relaxed. The arrays are
        checked first (engines.check_portable): the walls must be the scene's."""
        state = check_portable(state, self.scene)
        mine = {
            "x": state["x"], "r": state["r"], "v": state["v"], "w": state["w"],
            "mat": state["mat"], "angle": np.zeros(len(state["r"])),
            "wall_position": state["wall_p0"], "wall_velocity": state["wall_velocity"],
            "wall_angle": np.asarray(state["wall_angle"]) - self._wall_angle0,
            "wall_spin": state["wall_spin"],
            "timestep": np.array([self._dt, self._substeps, 0.0]),
        }
        if "roller_x" in state:  # the rollers' motion; their sums start at 0 here
            k = len(state["roller_x"])
            mine.update(roller_state=np.column_stack([
                state["roller_x"], state["roller_angle"], state["roller_velocity"],
                state["roller_spin"]]), roller_drive=np.column_stack([
                    state["roller_velocity"], state["roller_spin"]]),
                roller_work=np.zeros(k), roller_then=np.zeros((k, 3)))
        self.set_state(mine)

    @staticmethod
    def check_state(state: dict[str, np.ndarray], scene: Scene | None = None,
                    prefix: str = "engine/") -> dict[str, np.ndarray]:
        """`state` (as get_state wrote it; a checkpoint is untrusted) checked before any of it
        reaches Chipmunk; returns the arrays as float64 / int64 copies. Every array set_state
        reads must be there with its kind and shape (N discs, W walls), finite, radii
        positive, the timestep positive with whole sub-steps and steps. With `scene` (the one
        that continues the run) the walls must be its walls, the material indices name its
        materials and the masses be positive; a "driver" array, where there is one, is read
        where the scene has a spring platen (or without a scene). A SceneError names the first
        array that is not."""
        a = StateArrays(state, prefix, scene)
        out = check_discs(a, angle=True)
        for key, shape in (("wall_position", ("W", 2)), ("wall_velocity", ("W", 2)),
                           ("wall_angle", ("W",)), ("wall_spin", ("W",))):
            out[key] = a.get(key, "f", shape)
        ts = out["timestep"] = a.get("timestep", "f", (3,))
        if not ts[0] > 0:
            a.fail("timestep", f"dt {float(ts[0])!r} must be > 0")
        whole(a, "timestep", ts[1], "substeps", 1, MAX_SUBSTEPS)
        whole(a, "timestep", ts[2], "steps done", 0, 2**53)
        # the platen's driver, where the scene that continues it has a platen (none: the spring
        # starts relaxed, as when a kinematic run or another engine's is continued on it)
        spring = scene is None or resolve_loading(scene, "pymunk").platen.mode == "spring"
        if a.has("driver") and spring:
            out["driver"] = a.get("driver", "f", (4,))
        if any(a.has(k) for k in ("wall_work", "gravity_work", "wall_force_then")):
            # the energy budget (older checkpoints have none: it starts from 0), all or an error
            out["wall_work"] = a.get("wall_work", "f", ("W",))
            out["gravity_work"] = a.get("gravity_work", "f", (1,))
            out["wall_force_then"] = a.get("wall_force_then", "f", ("W", 2))
        if a.has("roller_state") or (scene is not None and scene.rollers):
            for key, shape in (("roller_state", ("K", 6)), ("roller_drive", ("K", 3)),
                               ("roller_work", ("K",)), ("roller_then", ("K", 3))):
                out[key] = a.get(key, "f", shape)
            if scene is not None and len(out["roller_state"]) != len(scene.rollers):
                a.fail("roller_state", f"{len(out['roller_state'])} rollers, where the scene "
                                       f"that continues the run has {len(scene.rollers)}")
        return out

    def set_state(self, state: dict[str, np.ndarray]) -> None:
        state = self.check_state(state, self.scene)
        self._build_space()
        self._add_walls()
        self._add_rollers()
        if "roller_state" in state:
            # the rollers (the continuing scene's settings) moved as the run left them, their
            # kinematic parts at the drive they had reached (in place: the rollers' velocity
            # functions hold this list; a restart applies the scene's drive where it changes
            # it, Simulation.from_checkpoint)
            self._roller_drive[:] = [[row[:2].copy(), float(row[2])]
                                     for row in state["roller_drive"]]
            for b, row in zip(self._rollers, state["roller_state"], strict=True):
                b.position, b.angle = tuple(row[:2]), float(row[2])
                b.velocity, b.angular_velocity = tuple(row[3:5]), float(row[5])
        for k, b in enumerate(self._wall_bodies):
            b.position = tuple(state["wall_position"][k])
            b.angle = float(state["wall_angle"][k])
            if b.body_type != pymunk.Body.STATIC:
                b.velocity = tuple(state["wall_velocity"][k])
                b.angular_velocity = float(state["wall_spin"][k])
        if self._platen is not None:
            drv = self._platen["driver"]
            if "driver" in state:
                drv.position = tuple(state["driver"][:2])
                drv.velocity = tuple(state["driver"][2:])
            else:  # none in the state (another engine's, or a kinematic run's): relaxed
                k = self._platen["wall"]
                reach = 10.0 * float(self._wlen.max())
                drv.position = tuple(np.asarray(state["wall_position"][k])
                                     - reach * self._walls_init[k].normal)
        self._discs = []
        self._r = np.zeros(0)
        self._mat = np.zeros(0, np.int64)
        self._add_discs(state["x"], state["r"], state["v"], state["w"], state["mat"])
        for (b, _), a in zip(self._discs, state["angle"], strict=True):
            b.angle = float(a)
        self.space.reindex_static()
        self._index()
        self._dt = float(state["timestep"][0])
        self._substeps = int(state["timestep"][1])
        self._steps_done = int(state["timestep"][2])
        # as many cycles as those steps are (exact unless a stretch ended with a shorter step;
        # only a warning's cycle number reads it)
        self._cycles_done = self._steps_done * self._cycles_per_step // self._substeps
        self._last_step = self._step_length()
        nw = len(self._wall_bodies)
        self._wall_work = state.get("wall_work", np.zeros(nw)).copy()
        self._gravity_work = float(state.get("gravity_work", [0.0])[0])
        self._force_then = state.get("wall_force_then", np.zeros((nw, 2))).copy()
        nr = len(self._rollers)
        self._roller_work = state.get("roller_work", np.zeros(nr)).copy()
        self._roller_then = state.get("roller_then", np.zeros((nr, 3))).copy()
        self._mark_energy()

    def settings(self) -> dict:
        masses = np.ones(len(self._wall_bodies))
        dampers = np.zeros(len(self._wall_bodies))
        if self._platen is not None:
            masses[self._platen["wall"]] = self._platen["mass"]
            dampers[self._platen["wall"]] = self._platen["dashpot"]
        return {
            "engine": self.name,
            "pymunk_version": pymunk.version,
            "dt": self._dt,
            "dt_rule": "pinned by the scene" if self._dt_pinned
            else f"FRAC * 2 * sqrt(m_min / k), FRAC = {self.scene.timestep.frac}, as the ball "
                 "engine; fixed for the run",
            "substeps": self._substeps,
            "rotation": self._rotation,
            "cycles_per_step": self._cycles_per_step,
            "contact_law": "rigid contacts, sequential impulses (Chipmunk2D); force = impulse / "
                           "step",
            "iterations": self._iterations,
            "threads": self._threads,
            "threads_meaning": "Chipmunk's solver threads; above 1 its order between threads "
                               "varies, so runs do not repeat",
            "collision_slop": self._slop,
            "collision_bias": self._bias,
            "restitution": self._e,
            "restitution_meaning": "exp(-pi zeta / sqrt(1 - zeta^2)) of the scene's contact "
                                   f"damping zeta = {self.scene.damping.contact}; shape "
                                   "elasticity sqrt(e)",
            "friction_meaning": "shape friction sqrt(mu); pairs of unequal mu set to min(mu) "
                                "in pre_solve",
            "global_damping_alpha": self._alpha,
            "space_damping": self.space.damping,
            "global_damping_meaning": "Space.damping = exp(-alpha): v decays as exp(-alpha t)",
            "velocity_cap": self._vcap,
            "velocity_cap_meaning": "each disc velocity component clamped to +-cap after each "
                                    "step",
            "gravity": list(self.scene.gravity),
            "overlap_warning": self._overlap_warning,
            "unphysical_since_cycle": self._unphysical_since,
            **platen_settings(self.scene, masses, dampers),
        }


class _StepGuard:
    """The check after every pymunk step (`clear`), set up for one stretch; a step it does not
    pass goes to PymunkEngine._after_step. It must cost about what the velocity cap's own read
    did (issue 10: runs must not get slower); small numpy calls are most of that, so it makes
    as many as the cap did: one batch read of every body, one copy of the discs' x, y, vx, vy
    into `t` (4, N), their minimum and maximum (the discs' box). No BLAS product: its packing
    measurably slowed Chipmunk's own step.

    From the box, a lower bound of every disc's height above each wall's line, in Python
    floats (exact for a wall along x or y, looser for a slanted one); a step passes when every
    bound is above `margin` (1e-6 of the smallest radius), every component is finite (a NaN
    fails every comparison) and within the cap. A slanted or turning wall gets its discs'
    exact heights from `t` instead.

    The batch read is viewed in place: a pymunk Buffer cleared and refilled with as many values
    keeps its memory (it grows only past its size), which saves a numpy view per step. Two
    reads must land at one address for that (`fixed`); where not, every read makes a view.
    """

    def __init__(self, engine: PymunkEngine) -> None:
        self.space = engine.space
        self.rows = engine._n_rows
        self.margin = margin = engine._guard_margin
        # finite even without a cap, so that an infinite component fails the comparison
        self.cap = engine._vcap if engine._vcap > 0 else sys.float_info.max
        self.angle0 = engine._wall_angle0
        self.discs = engine._disc_block
        #: walls bounded from the box: (index, nx, ny, nx >= 0, ny >= 0, batch row or -1 (a
        #: wall that does not move), offset + margin)
        self.box: list[tuple] = []
        #: walls given exact heights: (index, batch row or -1, turns, nx, ny, offset + margin)
        self.exact: list[tuple] = []
        for k, body in enumerate(engine._wall_bodies):
            ang = float(engine._wall_angle0[k] + body.angle)
            nx, ny = -math.sin(ang), math.cos(ang)
            offset = nx * body.position[0] + ny * body.position[1] + margin
            row = int(engine._wall_rows[k]) if body.body_type != pymunk.Body.STATIC else -1
            turns = body.angular_velocity != 0.0
            if turns or min(abs(nx), abs(ny)) > 1e-9:
                self.exact.append((k, row, turns, nx, ny, offset))
            else:
                self.box.append((k, nx, ny, nx >= 0, ny >= 0, row, offset))
        self.t = np.empty((4, engine.n))
        self.buf = pb.Buffer()
        first = self._view()
        second = self._view()
        self.fixed = first.ctypes.data == second.ctypes.data
        self.a = second
        whole = self.fixed and isinstance(self.discs, slice)
        self.block = second[self.discs, _SP:_SV + 2].T if whole else None
        self.lo = self.hi = (0.0,) * 4
        if not engine.n:
            self.clear = lambda: True  # nothing to check

    def _view(self) -> np.ndarray:
        self.buf.clear()
        pb.get_space_bodies(self.space, _STEP_FIELDS, self.buf)
        return np.frombuffer(self.buf.float_buf(), dtype=np.float64).reshape(self.rows, -1)

    def clear(self) -> bool:
        """After a step: read every body (kept as `a`, the discs' box as `lo`, `hi`) and say
        whether every disc is finite, within the cap and more than the margin inside every
        wall's line."""
        if self.fixed:
            self.buf.clear()
            pb.get_space_bodies(self.space, _STEP_FIELDS, self.buf)
            a, block = self.a, self.block
        else:
            a = self.a = self._view()
            block = None
        t = self.t
        np.copyto(t, a[self.discs, _SP:_SV + 2].T if block is None else block)
        self.lo = x0, y0, vx0, vy0 = t.min(1).tolist()
        self.hi = x1, y1, vx1, vy1 = t.max(1).tolist()
        cap = self.cap
        if not (-cap <= vx0 and vx1 <= cap and -cap <= vy0 and vy1 <= cap
                and -math.inf < x0 and x1 < math.inf and -math.inf < y0 and y1 < math.inf):
            return False
        margin = self.margin
        for _, nx, ny, use_x0, use_y0, row, offset in self.box:
            if row >= 0:
                offset = nx * a.item(row, _SP) + ny * a.item(row, _SP + 1) + margin
            if not nx * (x0 if use_x0 else x1) + ny * (y0 if use_y0 else y1) > offset:
                return False
        return not self.exact or not self._near_exact(a)

    def _near_exact(self, a: np.ndarray) -> list[int]:
        """The slanted or turning walls a disc is within the margin of, from exact heights."""
        out, t = [], self.t
        for k, row, turns, nx, ny, offset in self.exact:
            if turns:
                ang = self.angle0[k] + a.item(row, _SA)
                nx, ny = -math.sin(ang), math.cos(ang)
            if row >= 0:
                offset = nx * a.item(row, _SP) + ny * a.item(row, _SP + 1) + self.margin
            if not (nx * t[0] + ny * t[1]).min() > offset:
                out.append(k)
        return out

    def near(self) -> list[int]:
        """After `clear` failed: every wall a disc may be within the margin of."""
        (x0, y0, _, _), (x1, y1, _, _) = self.lo, self.hi
        a, out = self.a, []
        for k, nx, ny, use_x0, use_y0, row, offset in self.box:
            if row >= 0:
                offset = nx * a.item(row, _SP) + ny * a.item(row, _SP + 1) + self.margin
            if not nx * (x0 if use_x0 else x1) + ny * (y0 if use_y0 else y1) > offset:
                out.append(k)
        return out + self._near_exact(a)
