"""The scene model: discs, walls, materials, loading and breakage settings (SPEC 1, 8).

Everything here is plain data: numpy arrays in dataclasses, no engine objects. Units are any
consistent set (the thesis uses none); the standard scene is in length units where the box is
450 x 250 and time in seconds.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from crushbed.errors import SceneError


@dataclass(frozen=True)
class Material:
    """A contact material (SPEC 1): one per disc type and one per wall.

    Args:
        name: label used in scene files.
        kn: normal stiffness of the body, force/length. A contact uses the series combination
            of its two bodies' stiffnesses (SPEC 2).
        ks: shear stiffness of the body, force/length.
        friction: Coulomb coefficient; a pair uses the smaller of its two (SPEC 2).
        cohesion: shear strength at zero normal force, force.
        density: areal density, mass/length^2 (unused for walls).
    """

    name: str
    kn: float
    ks: float
    friction: float
    cohesion: float = 0.0
    density: float = 2000.0

    def __post_init__(self) -> None:
        for key in ("kn", "ks", "density"):
            value = getattr(self, key)
            if not (math.isfinite(value) and value > 0):
                raise SceneError(f"material {self.name!r}: {key} must be positive, got {value}")
        for key in ("friction", "cohesion"):
            value = getattr(self, key)
            if not (math.isfinite(value) and value >= 0):
                raise SceneError(f"material {self.name!r}: {key} must be >= 0, got {value}")


def disc_masses(materials: list[Material], r: np.ndarray, material: np.ndarray) -> np.ndarray:
    """Mass of each disc, pi R^2 rho (SPEC 1), shape (N,)."""
    rho = np.array([m.density for m in materials])[np.asarray(material, dtype=np.int64)]
    return np.pi * np.asarray(r, dtype=float) ** 2 * rho


@dataclass
class Wall:
    """A straight wall, as BALL's DEFWALL defines it: a point, an angle and a length (SPEC 1).

    The wall runs from `point` for `length` along the direction `angle` (degrees from +x). The
    bed lies on its left (the inward normal is the direction turned 90 degrees
    counter-clockwise), so the standard box is BOT (25,25) 0, RHS (475,25) 90, TOP (475,275) 180,
    LHS (25,275) 270, each with the interior on its left.

    Args:
        name: label ("top", "bottom", ...); loading steps and outputs refer to it.
        point: start point, shape (2,), length.
        angle: direction, degrees.
        length: length units, > 0.
        material: index into Scene.materials.
        velocity: prescribed velocity, shape (2,), length/time.
        spin: prescribed angular velocity about `point`, rad/time, counter-clockwise positive.
    """

    name: str
    point: np.ndarray
    angle: float
    length: float
    material: int
    velocity: np.ndarray = field(default_factory=lambda: np.zeros(2))
    spin: float = 0.0

    def __post_init__(self) -> None:
        self.point = np.asarray(self.point, dtype=float).reshape(2)
        self.velocity = np.asarray(self.velocity, dtype=float).reshape(2)
        if not (math.isfinite(self.length) and self.length > 0):
            raise SceneError(f"wall {self.name!r}: length must be positive, got {self.length}")

    @property
    def direction(self) -> np.ndarray:
        a = math.radians(self.angle)
        return np.array([math.cos(a), math.sin(a)])

    @property
    def normal(self) -> np.ndarray:
        """Unit normal pointing into the bed."""
        d = self.direction
        return np.array([-d[1], d[0]])


@dataclass
class Bed:
    """The discs (SPEC 1). N discs; all arrays have N rows.

    Attributes:
        x: centres, shape (N, 2), length.
        r: radii, shape (N,), length.
        material: index into Scene.materials for each disc, shape (N,), int.
        v: velocities, shape (N, 2), length/time.
        w: spins, shape (N,), rad/time, counter-clockwise positive.
    """

    x: np.ndarray
    r: np.ndarray
    material: np.ndarray
    v: np.ndarray | None = None
    w: np.ndarray | None = None

    def __post_init__(self) -> None:
        self.x = np.asarray(self.x, dtype=float).reshape(-1, 2)
        self.r = np.asarray(self.r, dtype=float).reshape(-1)
        n = len(self.r)
        self.material = np.broadcast_to(np.asarray(self.material, dtype=np.int64), (n,)).copy()
        self.v = np.zeros((n, 2)) if self.v is None else np.asarray(self.v, float).reshape(n, 2)
        self.w = np.zeros(n) if self.w is None else np.asarray(self.w, float).reshape(n)
        if len(self.x) != n:
            raise SceneError(f"bed has {len(self.x)} centres but {n} radii")
        if n == 0:
            raise SceneError("bed has no discs")
        bad = np.flatnonzero(~(np.isfinite(self.r) & (self.r > 0)))
        if len(bad):
            raise SceneError(f"disc {bad[0]}: radius must be positive, got {self.r[bad[0]]}")
        if not np.all(np.isfinite(self.x)):
            first = np.flatnonzero(~np.isfinite(self.x).all(1))[0]
            raise SceneError(f"disc {first}: centre is not finite")

    @property
    def n(self) -> int:
        return len(self.r)

    def area(self) -> float:
        return float(np.pi * np.sum(self.r**2))


@dataclass(frozen=True)
class LoadStep:
    """From `cycle` on, wall `wall` moves at `velocity` (length/time) and `spin` (rad/time).

    BALL's ALTWALL command (Appendix C: `ALTWALL TOP 0. -0.5`).
    """

    cycle: int
    wall: str
    velocity: tuple[float, float]
    spin: float = 0.0


@dataclass(frozen=True)
class Strength:
    """Per-disc strength, in the units of the criterion's value (stress, or force for
    `contact_force`). Thesis 4.2.3 and 4.3 suggest that strength grows as size falls.

    kind "constant": every disc has `value`.
    kind "weibull": sigma(d) = value * (d / d0) ** (-3 / modulus); with `random`, each disc's
        strength is sigma(d) * (-ln U) ** (1 / modulus) / (ln 2) ** (1 / modulus), U uniform
        (0, 1) from the run's seed, so that sigma(d) is the median strength at size d.
    """

    kind: str = "constant"
    value: float = 3.0e7
    d0: float = 30.0
    modulus: float = 5.0
    random: bool = False

    def __post_init__(self) -> None:
        if self.kind not in ("constant", "weibull"):
            raise SceneError(f"strength kind must be 'constant' or 'weibull', got {self.kind!r}")
        if not self.value > 0:
            raise SceneError(f"strength value must be positive, got {self.value}")
        if self.kind == "weibull" and not (self.d0 > 0 and self.modulus > 0):
            raise SceneError("weibull strength needs d0 > 0 and modulus > 0")

    def sample(self, diameters: np.ndarray, rng: np.random.Generator) -> np.ndarray:
        """Strengths for discs of the given diameters; draws from `rng` only when random."""
        d = np.asarray(diameters, dtype=float)
        if self.kind == "constant":
            return np.full(d.shape, self.value)
        s = self.value * (d / self.d0) ** (-3.0 / self.modulus)
        if self.random:
            u = rng.random(d.shape)
            s = s * (-np.log1p(-u) / math.log(2.0)) ** (1.0 / self.modulus)
        return s


ORIENTATIONS = ("principal", "code", "text")


@dataclass(frozen=True)
class Breakage:
    """When and how discs break (thesis 4.2-4.3, SPEC 6-7).

    Args:
        enabled: False runs the bed without breakage (stress is still available).
        criterion: the name of a failure criterion registered in
            `crushbed.physics.failure.CRITERIA` (thesis 4.2). The model cannot import physics,
            so the name is checked where the registry is: by the scene loader and when a check
            evaluates it (`crushbed.physics.failure.criterion`).
        strength: per-disc strength model.
        interval: cycles between checks (250 standard, thesis 5.8.2).
        start: first cycle at which checks may fire.
        orientation: cluster layout, one of ORIENTATIONS.
        s11_max: "algebraic" (revision of 10/16/86, default) or "absolute" (the older test).
        min_diameter: discs smaller than this never break (thesis 4.2.3).
        hydrostatic_tol: for `contact_force`, a disc is hydrostatic when its Love-Weber maximum
            shear is below this fraction of its mean stress magnitude.
    """

    enabled: bool = True
    criterion: str = "max_normal"
    strength: Strength = Strength()
    interval: int = 250
    start: int = 0
    orientation: str = "principal"
    s11_max: str = "algebraic"
    min_diameter: float = 0.0
    hydrostatic_tol: float = 0.1

    def __post_init__(self) -> None:
        if not isinstance(self.criterion, str):
            raise SceneError(f"criterion must be a criterion's name, got {self.criterion!r}")
        if self.orientation not in ORIENTATIONS:
            raise SceneError(
                f"orientation must be one of {', '.join(ORIENTATIONS)}; got {self.orientation!r}"
            )
        if self.s11_max not in ("algebraic", "absolute"):
            raise SceneError(f"s11_max must be 'algebraic' or 'absolute', got {self.s11_max!r}")
        if self.interval < 1:
            raise SceneError(f"breakage interval must be >= 1 cycle, got {self.interval}")


AFTER_BREAKAGE = ("substep", "shrink", "fixed")


@dataclass(frozen=True)
class Timestep:
    """The integration timestep (thesis 3.2 and 4.2.3, SPEC 3).

    dt = frac * 2 * sqrt(m_min / k) with m_min the smallest disc's mass and k the largest body
    stiffness, unless `dt` pins the cycle length. One cycle always lasts `dt`. Breakage makes
    smaller discs; `after_breakage` says what then happens:
      "substep": each cycle is split into n equal steps, n the smallest that keeps the step under
          the frac rule for the new smallest disc. Cycles keep their length, so triggers and
          histories stay in the thesis's units (default).
      "shrink": dt itself is recomputed; later cycles are shorter.
      "fixed": nothing changes (the thesis's literal behaviour); the run stops with an error if the
          step passes the stable limit.
    """

    frac: float = 0.2
    dt: float | None = None
    after_breakage: str = "substep"

    def __post_init__(self) -> None:
        if not 0 < self.frac <= 1:
            raise SceneError(f"timestep frac must be in (0, 1], got {self.frac}")
        if self.dt is not None and not self.dt > 0:
            raise SceneError(f"timestep dt must be positive, got {self.dt}")
        if self.after_breakage not in AFTER_BREAKAGE:
            raise SceneError(
                f"after_breakage must be one of {', '.join(AFTER_BREAKAGE)}; "
                f"got {self.after_breakage!r}"
            )


@dataclass(frozen=True)
class Damping:
    """Damping (thesis 3, SPEC 2-3). The thesis card `DAMPING 0.5 0.5 0 1` is read as:

    global_: mass-proportional damping alpha, 1/time, on absolute translational and angular
        velocity (eq. 3.4-3.5). 0.5 standard.
    contact: a dashpot in parallel with each normal and shear spring, as a fraction of the
        critical damping of that contact, c = 2 * contact * sqrt(m* k), m* the pair's reduced
        mass (the disc's mass against a wall). 0.5 standard. The shear dashpot is off while the
        contact slips (Cundall & Strack 1979).
    The card's last two fields (0 and 1) are not defined in the thesis and are not used.
    """

    global_: float = 0.5
    contact: float = 0.5

    def __post_init__(self) -> None:
        if not self.global_ >= 0:
            raise SceneError(f"damping.global must be >= 0, got {self.global_}")
        if not 0 <= self.contact < 1:
            raise SceneError(f"damping.contact must be in [0, 1), got {self.contact}")


PLATEN_MODES = ("kinematic", "spring")


@dataclass(frozen=True)
class Platen:
    """How the loading wall is driven (the thesis moves it kinematically, 3.1).

    mode "kinematic": the wall moves at its prescribed velocity whatever the bed pushes back
        with (displacement control, the thesis's way). On a soft-contact engine the force then
        follows from the contact stiffness; on a rigid solver (pymunk) a jammed bed has no
        stiffness and the force depends on the solver's settings, not on the material.
    mode "spring": a load cell. The wall is a body of `mass` that moves only along its normal,
        pulled by a spring of `stiffness` (force/length) whose far end (the driver) moves at the
        prescribed velocity, and held back by a dashpot to ground of `damping` times the critical
        damping 2 sqrt(stiffness * mass). The force on the bed is what the spring can carry, so
        it stays physical in a jammed bed on any engine. The mass is for the platen's dynamics
        only: it has no weight, and global damping does not act on it.

    Args:
        wall: name of the driven wall (its loading steps drive the driver).
        mode: one of PLATEN_MODES.
        stiffness: spring stiffness, force/length.
        mass: platen mass; 0 means the bed's total mass.
        damping: fraction of critical for the dashpot to ground.
    """

    wall: str = "top"
    mode: str = "kinematic"
    stiffness: float = 1.0e9
    mass: float = 0.0
    damping: float = 1.0

    def __post_init__(self) -> None:
        if self.mode not in PLATEN_MODES:
            raise SceneError(f"platen mode must be one of {', '.join(PLATEN_MODES)}; "
                             f"got {self.mode!r}")
        if not self.stiffness > 0:
            raise SceneError(f"platen stiffness must be positive, got {self.stiffness}")
        if not self.mass >= 0:
            raise SceneError(f"platen mass must be >= 0 (0: the bed's mass), got {self.mass}")
        if not self.damping >= 0:
            raise SceneError(f"platen damping must be >= 0, got {self.damping}")


@dataclass
class Scene:
    """Everything needed to build and run a simulation (BALL's command file, Appendix C).

    Args:
        name: label written into run.json.
        bed: the discs.
        walls: the walls; `top` is the one whose force history.csv reports.
        materials: materials, indexed by Bed.material and Wall.material.
        timestep, damping, breakage: see their classes.
        velocity_cap: each velocity component is clamped to +-velocity_cap after each update
            (thesis 5.8.3); 0 or None turns it off. length/time.
        gravity: acceleration, shape (2,), length/time^2 (0 in every thesis run).
        loading: wall velocity changes over time.
        cycles: default run length.
        sample_interval: cycles between history rows (100 standard).
        checkpoint_interval: cycles between checkpoints (0: only at the end).
        seed: the seed the bed was generated from, and of random strengths.
        engine: engine name ("ball" or "pymunk").
        engine_options: engine-specific settings.
        top_wall: name of the wall whose force is reported as top_force.
        platen: how the loading wall is driven (kinematic or through a spring).
    """

    name: str
    bed: Bed
    walls: list[Wall]
    materials: list[Material]
    timestep: Timestep = Timestep()
    damping: Damping = Damping()
    breakage: Breakage = Breakage()
    velocity_cap: float | None = 5.0
    gravity: tuple[float, float] = (0.0, 0.0)
    loading: list[LoadStep] = field(default_factory=list)
    cycles: int = 23000
    sample_interval: int = 100
    checkpoint_interval: int = 0
    seed: int = 0
    engine: str = "ball"
    engine_options: dict = field(default_factory=dict)
    top_wall: str = "top"
    platen: Platen = Platen()

    def __post_init__(self) -> None:
        nm = len(self.materials)
        if nm == 0:
            raise SceneError("scene has no materials")
        if self.bed.material.min() < 0 or self.bed.material.max() >= nm:
            raise SceneError("a disc refers to a material that does not exist")
        names = [w.name for w in self.walls]
        if len(set(names)) != len(names):
            raise SceneError(f"wall names must be unique, got {names}")
        for w in self.walls:
            if not 0 <= w.material < nm:
                raise SceneError(f"wall {w.name!r} refers to a material that does not exist")
        for step in self.loading:
            if step.wall not in names:
                raise SceneError(f"loading refers to wall {step.wall!r}; walls are {names}")
        if self.platen.mode != "kinematic" and self.platen.wall not in names:
            raise SceneError(f"platen wall {self.platen.wall!r} is not a wall; walls are {names}")
        if self.walls and self.top_wall not in names:
            raise SceneError(f"top_wall {self.top_wall!r} is not a wall; walls are {names}")
        if self.sample_interval < 1:
            raise SceneError(f"sample_interval must be >= 1, got {self.sample_interval}")
        if self.cycles < 0:
            raise SceneError(f"cycles must be >= 0, got {self.cycles}")
        if self.velocity_cap is not None and self.velocity_cap < 0:
            raise SceneError(f"velocity_cap must be >= 0, got {self.velocity_cap}")

    def wall_index(self, name: str) -> int:
        return [w.name for w in self.walls].index(name)
