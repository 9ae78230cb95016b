"""The engine protocol and the registry of engines (docs/architecture.md).

An engine owns the discs' motion and the contact forces; everything else (stress, failure,
breakage geometry, triggers, outputs) is shared and lives outside (crushbed.physics,
crushbed.sim). The run loop talks to an engine only through `Engine`, so that "ball" (the
reference BALL law) and "pymunk" are interchangeable. `ENGINES` is the one list of engines:
each entry says where the engine lives and what it can do, so a scene an engine cannot run is
refused by name before anything is built. No engine imports another.

Disc order: `replace_discs` removes the parents and appends the fragments after the surviving
discs, which keep their relative order (`surviving_order`). Everyone that keeps per-disc arrays
(the run loop's strengths, ids, flags) applies the same rule.
"""

from __future__ import annotations

import dataclasses
import math
import numbers
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Protocol

import numpy as np

from crushbed.errors import SceneError
from crushbed.model import Scene
from crushbed.physics.contacts import Contacts
from crushbed.physics.state_arrays import StateArrays, check_discs


@dataclass
class StepReport:
    """What an engine saw while advancing.

    Attributes:
        max_overlap: the largest overlap / smaller radius at the last step.
        kinetic_energy: translational + rotational, at the last step.
        rebuilds: neighbour-list rebuilds during the advance.
    """

    max_overlap: float
    kinetic_energy: float
    rebuilds: int = 0


class Engine(Protocol):
    """What the run loop needs from an engine.

    All positions are in the scene's length unit, forces in its force unit.

    Attributes:
        name: the engine's key in ENGINES.
        warnings: what the engine found doubtful but not fatal (run.json shows them).
        compiled: its kernel is compiled on first use (warm_up pays that before a timed run).
    """

    name: str
    warnings: list[str]
    compiled: bool

    @property
    def substeps(self) -> int:
        """Integration steps per cycle now (may grow after breakage)."""

    @property
    def cycles_per_step(self) -> int:
        """Cycles one engine step covers: `step(cycles)` needs a multiple of it."""

    @property
    def dt(self) -> float:
        """Length of one cycle, time."""

    @property
    def n(self) -> int:
        """Number of discs."""

    def step(self, cycles: int) -> StepReport:
        """Advance `cycles` cycles; raise SimulationError if the state goes unphysical."""

    def discs(self) -> dict[str, np.ndarray]:
        """Current disc state: x (N,2), r (N,), v (N,2), w (N,), material (N,)."""

    def contacts(self) -> Contacts:
        """Contact records (SPEC 4) at the last computed forces."""

    def wall_forces(self) -> np.ndarray:
        """Force the bed exerts on each wall at the last step, shape (W, 2)."""

    def wall_segments(self) -> list[tuple[np.ndarray, np.ndarray]]:
        """Current end points of each wall."""

    def energy(self) -> dict:
        """The energy budget's terms (force x length), those the engine can give:
        "kinetic" and "elastic" (stored in the contact springs) now; and summed since the run
        began (kept in checkpoints): "wall_work" (W,), the work each wall did on the bed;
        "gravity_work"; the losses "global_damping", "contact_damping", "slip" (friction
        force times slip) and "velocity_cap" (what the cap took off). An engine without
        springs or dashpots (pymunk) leaves those out: its solver's losses are the budget's
        residual (crushbed.sim.history)."""

    def set_wall_motion(self, wall: int, velocity: np.ndarray, spin: float) -> None:
        """Prescribe a wall's velocity (length/time) and spin (rad/time)."""

    def replace_discs(self, parents: np.ndarray, x: np.ndarray, r: np.ndarray, v: np.ndarray,
                      w: np.ndarray, material: np.ndarray) -> None:
        """Remove discs `parents` and append new ones (between steps only)."""

    def get_state(self) -> dict[str, np.ndarray]:
        """Everything needed to continue bit for bit, as plain arrays."""

    @staticmethod
    def check_state(state: dict[str, np.ndarray], scene: Scene | None = None,
                    prefix: str = "engine/") -> dict[str, np.ndarray]:
        """`state` (get_state's arrays, from an untrusted checkpoint) checked before any of it
        reaches compiled code: every array set_state reads, with its dtype kind, shape, index
        range and finite values, and with `scene` its walls and materials. Returns the arrays
        as set_state uses them; a SceneError names the first that is wrong
        (crushbed.physics.state_arrays)."""

    def set_state(self, state: dict[str, np.ndarray]) -> None:
        """Restore what get_state returned (check_state first)."""

    def settings(self) -> dict:
        """Every parameter actually used, for run.json."""

    def portable_state(self) -> dict[str, np.ndarray]:
        """The state any engine can start from (PORTABLE keys): discs and walls, no contacts."""

    def load_portable(self, state: dict[str, np.ndarray]) -> None:
        """Start from another engine's portable_state (contact histories start empty); the
        arrays are checked first (`check_portable`)."""

    # the optional capabilities: an engine without them takes `Capabilities`'s answers
    def cell(self) -> dict | None:
        """The periodic cell now (its corner, sides, strain rates, stress, work), or None."""

    def rollers(self) -> list[dict]:
        """Each roller now (centre, velocity, spin, angle, the bed's force and moment on it,
        its work), [] without rollers."""

    def set_cell_loading(self, on: bool) -> None:
        """Start (or stop) the cell's loading path from the next step."""

    def set_roller_motion(self, roller: int, velocity, spin: float = 0.0) -> None:
        """A roller's kinematic parts move at `velocity` and spin at `spin` from now on."""


class Capabilities:
    """The Engine protocol's optional capabilities as an engine that has none of them answers:
    no cell, no rollers. An engine that runs cells or rollers overrides these; a scene that
    needs what an engine lacks is refused by name before it reaches it (`refusal`), so the run
    loop asks every engine the same way (no hasattr)."""

    name = "?"

    def cell(self) -> dict | None:
        return None

    def rollers(self) -> list[dict]:
        return []

    def set_cell_loading(self, on: bool) -> None:
        """No cell: nothing to load."""

    def set_roller_motion(self, roller: int, velocity, spin: float = 0.0) -> None:
        raise SceneError(f"the {self.name} engine runs no rollers")


# Keys of Engine.portable_state: x (N,2), r, v (N,2), w, mat (N,); wall_p0 (W,2), wall_angle
# (W,) radians, wall_velocity (W,2), wall_spin (W,).
PORTABLE = ("x", "r", "v", "w", "mat", "wall_p0", "wall_angle", "wall_velocity", "wall_spin")
# and, in a scene with rollers, each roller's motion (K of them): roller_x (K,2) its centre,
# roller_angle (K,) how far it has turned, roller_velocity (K,2), roller_spin (K,). Its
# settings (radius, material, mass, drive) are the scene's that continues the run.
ROLLER_PORTABLE = ("roller_x", "roller_angle", "roller_velocity", "roller_spin")


def check_portable(state, scene: Scene | None = None, prefix: str = "engine/portable/",
                   n_discs: int | None = None) -> dict:
    """The PORTABLE arrays checked, as float64 / int64 copies: discs x, r,
    v, w, mat; walls wall_p0 (W,2), wall_angle (W,), wall_velocity (W,2), wall_spin (W,).
    With `scene` (the one that takes them) the walls must be its walls and the material
    indices name its materials; with `n_discs` (the engine arrays'), the discs must be as
    many."""
    sizes = {} if n_discs is None else {"N": n_discs}
    arrays = StateArrays(state, prefix, scene, sizes, {"N": "the engine arrays"})
    out = check_discs(arrays)
    out["wall_p0"] = arrays.get("wall_p0", "f", ("W", 2))
    out["wall_angle"] = arrays.get("wall_angle", "f", ("W",))
    out["wall_velocity"] = arrays.get("wall_velocity", "f", ("W", 2))
    out["wall_spin"] = arrays.get("wall_spin", "f", ("W",))
    # the rollers' motion (absent from checkpoints written before rollers moved between
    # engines: those continue on their own engine, Simulation.from_checkpoint)
    rollers = len(scene.rollers) if scene is not None else None
    if any(arrays.has(k) for k in ROLLER_PORTABLE):
        out["roller_x"] = arrays.get("roller_x", "f", ("K", 2))
        out["roller_angle"] = arrays.get("roller_angle", "f", ("K",))
        out["roller_velocity"] = arrays.get("roller_velocity", "f", ("K", 2))
        out["roller_spin"] = arrays.get("roller_spin", "f", ("K",))
        if rollers is not None and len(out["roller_x"]) != rollers:
            raise SceneError(f"its run had {len(out['roller_x'])} rollers, the scene that "
                             f"continues it {rollers}")
    return out


#: the environment variable that caps a compiled kernel's threads = "auto" (the ensemble runner
#: sets it to 1 in its workers, which already run one task per core)
KERNEL_THREADS_CAP = "CRUSHBED_KERNEL_THREADS"


@dataclass(frozen=True)
class Option:
    """One engine option: its default, what it means, and its range (inclusive bounds; `above`
    excludes `low` itself). Its type (bool, int or float) is the default's, or the type of `low`
    where the default is one of `words`, the strings it also takes (e.g. "auto")."""

    default: bool | int | float | str
    meaning: str
    low: float | None = None
    high: float | None = None
    above: bool = False
    words: tuple[str, ...] = ()

    def check(self, key: str, value):
        """`value` as this option's type (or one of its words), or a SceneError naming `key`."""
        if isinstance(value, str) and value in self.words:
            return value
        kind = type(self.low) if isinstance(self.default, str) else type(self.default)
        ok = isinstance(value, bool) if kind is bool else (
            isinstance(value, numbers.Integral) and not isinstance(value, bool) if kind is int
            else isinstance(value, numbers.Real) and not isinstance(value, bool)
            and math.isfinite(value))
        if ok and kind is not bool:
            ok = self.low is None or (value > self.low if self.above else value >= self.low)
            ok = ok and (self.high is None or value <= self.high)
        if not ok:
            what = {bool: "true or false", int: "a whole number",
                    float: "a finite number"}[kind]
            if kind is not bool and self.low is not None:
                what += f" {'>' if self.above else '>='} {self.low:g}"
            if kind is not bool and self.high is not None:
                what += f" and <= {self.high:g}"
            what += "".join(f" or {w!r}" for w in self.words)
            raise SceneError(f"engine option {key} must be {what} ({self.meaning}); "
                             f"got {value!r}")
        return kind(value)


def engine_options(scene: Scene, name: str, known: dict[str, Option]) -> dict:
    """The options engine `name` reads, every one of `known` with its value: the scene's flat
    [engine] values, overridden by its own [engine.<name>] table (the other engines' tables
    are theirs), else the option's default. An unknown option, or a value of the wrong type or
    out of range, is a SceneError that names it."""
    given = {k: v for k, v in scene.engine_options.items() if not isinstance(v, dict)}
    given.update(scene.engine_options.get(name, {}))
    unknown = set(given) - set(known)
    if unknown:
        raise SceneError(
            f"unknown {name} engine option(s) {sorted(unknown)}; known: {sorted(known)}"
        )
    return {k: opt.check(f"engine.{name}.{k}", given[k]) if k in given else opt.default
            for k, opt in known.items()}


@dataclass(frozen=True)
class EngineEntry:
    """One engine of the registry.

    Attributes:
        module, cls: where the engine class lives (imported only when it is used).
        can: the scene features it can run (`FEATURES`).
        about: one line for the command line's help.
        why_not: for a feature it cannot run, why (said when a scene is refused).
        loading: the platen mode that `platen.mode = "auto"` means on this engine, and why
            (`resolve_loading`).
        extra: for an engine that needs an optional package, the pip extra that installs it
            (`crushbed[extra]`), and `requires`, the module it imports: a missing one is a
            one-line refusal that names the extra (`refusal`).
    """

    module: str
    cls: str
    can: frozenset[str]
    about: str
    why_not: dict[str, str] = field(default_factory=dict)
    loading: tuple[str, str] = ("kinematic", "")
    extra: str | None = None
    requires: str | None = None

    def installed(self) -> bool:
        """Whether the optional package the engine needs (if any) can be imported."""
        if self.requires is None:
            return True
        import importlib.util

        return importlib.util.find_spec(self.requires) is not None

    def load(self) -> type:
        import importlib

        return getattr(importlib.import_module(self.module), self.cls)


#: Scene features an engine may lack, and how a scene needs them (`needed_features`).
FEATURES = {
    "cohesion": "a material with cohesion > 0",
    "spring_platen": "the spring platen (platen.mode = 'spring')",
    "gravity": "gravity",
    "periodic_cell": "a periodic cell ([cell])",
    "rollers": "rollers ([[roller]])",
    "feed": "inlets or outlets ([[inlet]], [[outlet]])",
    "hertz_mindlin": "the hertz_mindlin contact law (scene.contact_law)",
    "local_damping": "local damping (damping.local > 0)",
    "rolling_resistance": "rolling resistance (a material with rolling_friction > 0)",
    "rolling_cdt": "the constant-torque rolling model (scene.rolling_model = 'cdt')",
    "rolling_hertz": "rolling resistance under the hertz_mindlin contact law",
}

#: The engines, by name: the one place they are listed.
ENGINES: dict[str, EngineEntry] = {
    "ball": EngineEntry("crushbed.engines.ball", "BallEngine", frozenset(FEATURES),
                        "the BALL soft-contact law (Cundall-Strack), compiled: the reference",
                        loading=("kinematic", "the thesis's wall, moved at its velocity: the "
                                 "contacts' stiffness makes the force")),
    "pymunk": EngineEntry("crushbed.engines.pymunk", "PymunkEngine",
                          frozenset({"spring_platen", "gravity", "rollers", "feed"}),
                          "Chipmunk2D rigid bodies, contact impulses read as forces",
                          {"cohesion": "Chipmunk's friction is pure Coulomb",
                           "hertz_mindlin": "rigid bodies have no contact springs: Hertz's "
                                            "normal spring and Mindlin's shear spring, whose "
                                            "stiffness grows with the overlap, have nothing to "
                                            "act on",
                           "local_damping": "Cundall's damping acts on each disc's unbalanced "
                                            "force, which a rigid solver does not form",
                           "rolling_resistance": "not built: a torque of at most mu_r R* F_n "
                                                 "from each arbiter's normal impulse, applied "
                                                 "between Chipmunk's steps, would act a step "
                                                 "late, outside its contact solver",
                           "periodic_cell": "Chipmunk's space has no periodic boundary; image "
                                            "bodies would be separate bodies in its solver, "
                                            "so a contact through a side would not move the "
                                            "disc it images within the step "
                                            "(docs/periodic.md)"},
                          loading=("spring", "a rigid bed has no stiffness of its own: a wall "
                                   "driven kinematically into the jammed bed gives the "
                                   "solver's forces, so the wall is a platen on a spring (a "
                                   "load cell) whose force the material can carry "
                                   "(docs/loading-modes.md)")),
    "lammps": EngineEntry("crushbed.engines.lammps", "LammpsEngine",
                          frozenset({"gravity", "hertz_mindlin", "local_damping",
                                     "rolling_resistance", "periodic_cell", "rollers",
                                     "feed", "spring_platen"}),
                          "LAMMPS's granular package (the BALL law as near as it allows), "
                          "also under mpirun for beds beyond one machine",
                          {"cohesion": "LAMMPS's linear_history friction has no cohesion term",
                           "rolling_cdt": "pair_style granular's rolling model (sds) is a "
                                          "spring: the epsd2 model is its mapping",
                           "rolling_hertz": "rolling sds has one stiffness, where EPSD2's "
                                            "follows the Hertz normal stiffness with the "
                                            "overlap"},
                          loading=("kinematic", "the thesis's wall, moved at its velocity: the "
                                   "contacts' stiffness makes the force"),
                          extra="lammps", requires="lammps"),
}


def core_engines() -> tuple[str, ...]:
    """The engines that need no optional package (the shared tests and `--engine all` run
    these; an engine of an extra has its own tests, skipped where it is not installed)."""
    return tuple(name for name, e in ENGINES.items() if e.extra is None)


def resolve_loading(scene: Scene, name: str | None = None) -> Scene:
    """The scene with `platen.mode = "auto"` made the mode engine `name` (default: the
    scene's) loads with (EngineEntry.loading): kinematic on ball, the spring platen on pymunk.
    A scene whose platen wall is not one of its walls has no platen to drive: kinematic. Any
    other mode is the scene's own choice, kept."""
    pl = scene.platen
    if pl.mode != "auto":
        return scene
    entry = ENGINES.get(name or scene.engine)
    mode = entry.loading[0] if entry else "kinematic"
    if pl.wall not in [w.name for w in scene.walls]:
        mode = "kinematic"
    return dataclasses.replace(scene, platen=dataclasses.replace(pl, mode=mode))


def loading_choice(scene: Scene, name: str | None = None) -> dict | None:
    """For run.json: what `platen.mode = "auto"` chose on engine `name`, and why (None when
    the scene names its mode)."""
    if scene.platen.mode != "auto":
        return None
    mode = resolve_loading(scene, name).platen.mode
    entry = ENGINES.get(name or scene.engine)
    why = entry.loading[1] if entry and mode == entry.loading[0] else (
        f"the platen wall {scene.platen.wall!r} is not a wall of the scene")
    return {"requested": "auto", "used": mode, "why": why}


def needed_features(scene: Scene) -> set[str]:
    """The FEATURES `scene` uses."""
    need = set()
    if any(m.cohesion > 0 for m in scene.materials):
        need.add("cohesion")
    if scene.platen.mode == "spring":
        need.add("spring_platen")
    if any(g != 0 for g in scene.gravity):
        need.add("gravity")
    if scene.cell is not None:
        need.add("periodic_cell")
    if scene.rollers:
        need.add("rollers")
    if scene.inlets or scene.outlets:
        need.add("feed")
    if scene.contact_law == "hertz_mindlin":
        need.add("hertz_mindlin")
    if scene.damping.local > 0:
        need.add("local_damping")
    if any(m.rolling_friction > 0 for m in scene.materials):
        need.add("rolling_resistance")
        if scene.rolling_model == "cdt":
            need.add("rolling_cdt")
        if scene.contact_law == "hertz_mindlin":
            need.add("rolling_hertz")
    return need


def refusal(scene: Scene, name: str) -> str | None:
    """Why engine `name` cannot run `scene` (None: it can)."""
    if name not in ENGINES:
        return f"unknown engine {name!r}; choose one of: {', '.join(ENGINES)}"
    if not ENGINES[name].installed():
        return (f"the {name} engine needs the optional package {ENGINES[name].requires!r}, "
                f"which is not installed: pip install 'crushbed[{ENGINES[name].extra}]'")
    missing = sorted(needed_features(resolve_loading(scene, name)) - ENGINES[name].can)
    if not missing:
        return None
    entry = ENGINES[name]
    what = "; ".join(FEATURES[f] + (f" ({entry.why_not[f]})" if f in entry.why_not else "")
                     for f in missing)
    others = [e for e, other in ENGINES.items() if set(missing) <= other.can]
    hint = f"; use the {' or '.join(others)} engine, or a scene without it" if others else ""
    return f"the {name} engine cannot run scene {scene.name!r}: it cannot run {what}{hint}"


def make_engine(scene: Scene, name: str | None = None) -> Engine:
    """Build the engine named `name` (default: the scene's) for `scene`; a scene it cannot run
    is a SceneError that says why."""
    name = name or scene.engine
    why = refusal(scene, name)
    if why:
        raise SceneError(why)
    return ENGINES[name].load()(resolve_loading(scene, name))


#: What compiling the ball engine's kernel for a kind of scene takes on a 2-core machine (the
#: box, the periodic cell, rollers, threads and each contact law compile on their first use;
#: benchmarks/bench_compile.py: 17-30 s), for the announcement.
COMPILE_SECONDS = 25


def warm_up(scene: Scene, name: str, announce: Callable[[], None] | None = None) -> None:
    """Load (or, the first time, compile) engine `name`'s kernel for this scene's array types,
    on a throwaway engine, so a run's own timing is the run's. `announce` is called first when
    the engine's kernels were not compiled before (crushbed.cache), so a caller can say that
    the next half minute is a compile, not a hang."""
    from crushbed import cache

    cls = ENGINES[name].load()
    if not cls.compiled:
        return
    # one compile serves every scene (a box or a cell, rollers or not: the same signatures)
    if announce is not None and not cache.compiled_before(name):
        announce()
    engine = make_engine(scene, name)
    engine.step(1)
    # what a run's first stop reads, compiled apart from the step (the springs' energy)
    engine.energy()
    engine.contacts()
    cache.mark_compiled(name)
