"""The scene model: discs, walls, materials, loading and breakage settings (SPEC 1, 8).

Everything here is plain data: numpy arrays in dataclasses, no engine objects. Units are any
consistent set (the thesis uses none); the standard scene is in length units where the box is
450 x 250 and time in seconds.

This is the one place defaults and allowed values live. A setting's default is its dataclass
field's default, and its range or choices are in the field's metadata (`setting`); the classes
check them on construction (`check_settings`), and the scene file schema
(`crushbed.build.scene`) reads the same fields for its defaults, ranges and choices, so a scene
file's error names the key with the same rule.
"""

from __future__ import annotations

import math
from collections.abc import Collection
from dataclasses import MISSING, dataclass, field, fields
from typing import Any

import numpy as np

from crushbed.errors import SceneError

# ---------------------------------------------------------------------------------------------
# Settings: a field's default, its allowed values, checked in one way


@dataclass(frozen=True)
class Range:
    """The allowed values of a number: low and high bounds (None: unbounded), each closed
    (>=, <=) or open (>, <); `finite` also rejects inf (nan is never in a range).

    str(Range) is the rule in words, as error messages say it: "positive", ">= 0",
    "in (0, 1]".
    """

    low: float | None = None
    high: float | None = None
    low_open: bool = False
    high_open: bool = False
    finite: bool = False

    def __contains__(self, value: Any) -> bool:
        if self.finite and not math.isfinite(value):
            return False
        if self.low is not None and not (value > self.low if self.low_open
                                         else value >= self.low):
            return False
        if self.high is not None and not (value < self.high if self.high_open
                                          else value <= self.high):
            return False
        return value == value  # nan is in no range

    def __str__(self) -> str:
        lo, hi = self.low, self.high
        if lo is not None and hi is not None:
            return (f"in {'(' if self.low_open else '['}{lo:g}, {hi:g}"
                    f"{')' if self.high_open else ']'}")
        if lo is not None:
            return "positive" if lo == 0 and self.low_open else \
                f"{'>' if self.low_open else '>='} {lo:g}"
        if hi is not None:
            return f"{'<' if self.high_open else '<='} {hi:g}"
        return "finite" if self.finite else "any number"


#: > 0; >= 0; > 0 and finite; >= 0 and finite.
POSITIVE = Range(0.0, low_open=True)
NON_NEGATIVE = Range(0.0)
POSITIVE_FINITE = Range(0.0, low_open=True, finite=True)
NON_NEGATIVE_FINITE = Range(0.0, finite=True)


def at_least(low: float) -> Range:
    """>= low."""
    return Range(float(low))


def setting(default: Any = MISSING, *, factory: Any = MISSING, range: Range | None = None,
            choices: Collection[str] | None = None, note: str = "",
            allow_none: bool = False) -> Any:
    """A dataclass field that is a setting: its default (or `factory`; neither: required), the
    Range a number must lie in or the `choices` a string must be one of, and a `note` that
    error messages add to the rule (e.g. "0: the bed's mass"). None passes the checks when
    `allow_none` or the default is None (Timestep.dt: "auto")."""
    metadata: dict[str, Any] = {}
    if allow_none or default is None:
        metadata["allow_none"] = True
    if range is not None:
        metadata["range"] = range
    if choices is not None:
        metadata["choices"] = tuple(choices)
    if note:
        metadata["note"] = note
    if factory is not MISSING:
        return field(default_factory=factory, metadata=metadata)
    return field(default=default, metadata=metadata)


def setting_problem(f: Any, value: Any) -> str | None:
    """What is wrong with `value` for the setting field `f` ("must be positive, got -1"), or
    None. Values of other types are left to the caller (the scene schema checks types)."""
    md = f.metadata
    note = f" ({md['note']})" if "note" in md else ""
    rng, choices = md.get("range"), md.get("choices")
    if value is None:
        if md.get("allow_none") or (rng is None and choices is None):
            return None
    elif rng is not None and isinstance(value, (int, float, np.number)) \
            and not isinstance(value, bool):
        if value in rng:
            return None
        if rng.finite and math.isinf(value):
            return f"must be a finite number, got {value}"
    elif choices is not None and isinstance(value, str):
        if value in choices:
            return None
    else:
        return None
    if rng is not None:
        return f"must be {rng}{note}, got {value}"
    return f"must be one of {', '.join(choices)}{note}; got {value!r}"


def check_settings(obj: Any, where: str) -> None:
    """Check every setting field of the dataclass `obj` (`setting`); raise SceneError naming
    `where` and the field, e.g. "timestep frac must be in (0, 1], got 1.5"."""
    for f in fields(obj):
        problem = setting_problem(f, getattr(obj, f.name))
        if problem is not None:
            raise SceneError(f"{where}{f.name.rstrip('_')} {problem}")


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
    kn: float = setting(range=POSITIVE_FINITE)
    ks: float = setting(range=POSITIVE_FINITE)
    friction: float = setting(range=NON_NEGATIVE_FINITE)
    cohesion: float = setting(0.0, range=NON_NEGATIVE_FINITE)
    density: float = setting(2000.0, range=POSITIVE_FINITE)

    def __post_init__(self) -> None:
        check_settings(self, f"material {self.name!r}: ")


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
    length: float = setting(range=POSITIVE_FINITE)
    material: int
    velocity: np.ndarray = setting(factory=lambda: np.zeros(2))
    spin: float = 0.0

    def __post_init__(self) -> None:
        self.point = np.asarray(self.point, dtype=float).reshape(2)
        self.velocity = np.asarray(self.velocity, dtype=float).reshape(2)
        check_settings(self, f"wall {self.name!r}: ")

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

    cycle: int = setting(range=NON_NEGATIVE)
    wall: str
    velocity: tuple[float, float]
    spin: float = 0.0

    def __post_init__(self) -> None:
        check_settings(self, f"loading step for wall {self.wall!r}: ")


STRENGTH_KINDS = ("constant", "weibull")


@dataclass(frozen=True)
class Strength:
    """Per-disc strength, in the units of the criterion's value (stress, or force for
    `contact_force`). Thesis 4.2.3 and 4.3 suggest that strength grows as size falls.

    kind "constant": every disc has `value`.
    kind "weibull": sigma(d) = value * (d / d0) ** (-3 / modulus); with `random`, each disc's
        strength is sigma(d) * (-ln U) ** (1 / modulus) / (ln 2) ** (1 / modulus), U uniform
        (0, 1) from the run's seed, so that sigma(d) is the median strength at size d.
    """

    kind: str = setting("constant", choices=STRENGTH_KINDS)
    value: float = setting(3.0e7, range=POSITIVE)
    d0: float = setting(30.0, range=POSITIVE)
    modulus: float = setting(5.0, range=POSITIVE)
    random: bool = False

    def __post_init__(self) -> None:
        check_settings(self, "strength ")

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
PLACEMENTS = ("relaxed", "inside")
FINES = ("tracked", "explicit")
S11_MAX = ("algebraic", "absolute")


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
        placement: "relaxed" (default): the fragments, laid as DELB lays them, are then moved
            out of their neighbours until none overlaps anything by more of its radius than
            its parent did (physics.breakage.relax_fragments); "inside": exactly where DELB
            lays them, inside the parent's outline (the thesis's code), however deep the
            parent's neighbours press into it.
        fines: what becomes of the 5/18 of a broken disc's area the cluster does not hold
            (thesis 4.3 and chapter 7). "tracked" (default): it leaves the scene and is only
            counted (history's fines_area). "explicit": it becomes discs, 10 k^2 fines of
            radius R/(6k) each (together exactly 5/18 pi R^2), k the smallest whole number that
            makes their diameter R/(3k) less than `min_diameter`, so that a fine never breaks;
            they go into the cluster's gaps first and then into the nearest free space around
            it, and move with the parent (physics.breakage.fines_split, place_fines). Needs
            min_diameter > 0.
        s11_max: "algebraic" (revision of 10/16/86, default) or "absolute" (the older test).
        min_diameter: discs smaller than this never break (thesis 4.2.3).
        hydrostatic_tol: for `contact_force`, a disc is hydrostatic when its Love-Weber maximum
            shear is below this fraction of its mean stress magnitude.
    """

    enabled: bool = True
    criterion: str = "max_normal"
    strength: Strength = Strength()
    interval: int = setting(250, range=at_least(1))
    start: int = setting(0, range=NON_NEGATIVE)
    orientation: str = setting("principal", choices=ORIENTATIONS)
    placement: str = setting("relaxed", choices=PLACEMENTS)
    fines: str = setting("tracked", choices=FINES)
    s11_max: str = setting("algebraic", choices=S11_MAX)
    min_diameter: float = setting(0.0, range=NON_NEGATIVE)
    hydrostatic_tol: float = setting(0.1, range=NON_NEGATIVE)

    def __post_init__(self) -> None:
        if not isinstance(self.criterion, str):
            raise SceneError(f"breakage criterion must be a criterion's name, got "
                             f"{self.criterion!r}")
        check_settings(self, "breakage ")
        if self.fines == "explicit" and not self.min_diameter > 0:
            raise SceneError("breakage.fines = 'explicit' needs breakage.min_diameter > 0 (got "
                             f"{self.min_diameter:g}): the fines are made smaller than the size "
                             "cut-off so that they never break")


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

    frac: float = setting(0.2, range=Range(0.0, 1.0, low_open=True))
    dt: float | None = setting(None, range=POSITIVE)
    after_breakage: str = setting("substep", choices=AFTER_BREAKAGE)

    def __post_init__(self) -> None:
        check_settings(self, "timestep ")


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

    global_: float = setting(0.5, range=NON_NEGATIVE)
    contact: float = setting(0.5, range=Range(0.0, 1.0, high_open=True))

    def __post_init__(self) -> None:
        check_settings(self, "damping ")


PLATEN_MODES = ("auto", "kinematic", "spring")


@dataclass(frozen=True)
class Platen:
    """How the loading wall is driven (the thesis moves it kinematically, 3.1).

    mode "auto" (the default): the mode that makes the engine's force physical, kinematic on
        the ball engine and spring on pymunk (crushbed.engines.resolve_loading; run.json says
        which was used and why). A scene without its platen wall is kinematic.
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
    mode: str = setting("auto", choices=PLATEN_MODES)
    stiffness: float = setting(1.0e9, range=POSITIVE)
    mass: float = setting(0.0, range=NON_NEGATIVE, note="0: the bed's mass")
    damping: float = setting(1.0, range=NON_NEGATIVE)

    def __post_init__(self) -> None:
        check_settings(self, "platen ")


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
    velocity_cap: float | None = setting(5.0, range=NON_NEGATIVE, note="0: no cap",
                                         allow_none=True)
    gravity: tuple[float, float] = (0.0, 0.0)
    loading: list[LoadStep] = field(default_factory=list)
    cycles: int = setting(23000, range=NON_NEGATIVE)
    sample_interval: int = setting(100, range=at_least(1))
    checkpoint_interval: int = setting(0, range=NON_NEGATIVE, note="0: only at the end")
    seed: int = setting(0, range=NON_NEGATIVE)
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
        if self.platen.mode == "spring" and self.platen.wall not in names:
            raise SceneError(f"platen wall {self.platen.wall!r} is not a wall; walls are {names}")
        if self.walls and self.top_wall not in names:
            raise SceneError(f"top_wall {self.top_wall!r} is not a wall; walls are {names}")
        check_settings(self, "")

    def wall_index(self, name: str) -> int:
        return [w.name for w in self.walls].index(name)

    @property
    def top_index(self) -> int | None:
        """Index of the top wall (the one whose force the history reports); None without
        walls."""
        return self.wall_index(self.top_wall) if self.walls else None
