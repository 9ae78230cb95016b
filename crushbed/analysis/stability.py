"""Stability maps: where each engine stays physical, and which detector stops it where not.

For each engine, a grid over

- `f`, the timestep multiple: the step is pinned at dt = f * frac_step(m_min, k0, 0.2), the
  FRAC rule of the standard scene for the smallest disc at the *unscaled* stiffness k0 (f = 1
  is what `crushbed run` uses);
- `stiffness`, the contact stiffness multiple s: kn = ks = s * k0 for discs and walls, with dt
  still pinned to k0's rule, so a stiffer bed runs at a larger fraction of its own stable step
  (on the ball engine the effective FRAC is 0.2 f sqrt(s));
- `mass_ratio`, m_small / m_large = (r_small / r_large)^2 of a bed of two disc sizes (the
  fragments next to whole discs that breakage makes);
- `wall_speed`, the speed of the top wall into the bed, length/time;
- for pymunk also the loading mode ("kinematic" wall or "spring" platen, docs/loading-modes.md).

Each cell runs one small bed (`BedSpec`: 20 large and 30 small discs) through the ordinary run
loop (`crushbed.sim.simulation.Simulation`), so the detectors are the ones every run uses
(crushbed.sim.checks and the engines' own checks). The scenes are built with
`crushbed.scenes.builder.SceneBuilder`: the bed is placed at random (`bed_from_sizes`, i.e.
`crushbed.scenes.generate.place_discs`) in a box (`box`) and consolidated
once per mass ratio on the ball engine at half the FRAC rule (`consolidated_bed`: the top wall
driven in until a loaded load path spans the bed, then backed off until it carries nothing), so
that every cell of both engines starts from the same jammed bed at rest. In the cell the top
wall then moves into the bed at `wall_speed` until it has travelled `travel` (or half the run),
and stays there for the rest of the `cycles` (ramp and hold): each speed loads the bed by the
same amount, and a step above the stable limit has the whole run to show itself.

A cell's outcome (OUTCOMES) is "physical" (the run completed, nothing flagged), "flagged" (it
completed but the engine put a warning in `engine.warnings`: pymunk's jammed rigid bed under a
kinematic wall), the `SimulationError.kind` that stopped it (`crushbed.sim.checks.KINDS`: "energy",
"overlap", "escape", "nan", "wall_force", ...) with the cycle it stopped at, or "chatter":
completed with no detector firing, but a disc's motion flips sign at every step in the hold (over
the CHATTER_STEPS single cycles before mid-hold and before the end, read by a writer;
`chatter_speed` is the same test on a bare engine), the mark of an unstable mode held in check by
slip or the velocity cap, which the runner's detectors do not see. For the ball engine the
build-time step check is off (engine option check_step = false), so that a step above the stable
limit runs and the run's own detectors name what happens; whether the check would have refused the
step is recorded apart (`refused_at_build`). The velocity cap is off unless `BedSpec.velocity_cap`
sets it (it hides blow-ups: docs/stability.md).

`rotation_limit`, `caged_disc` and `caged_disc_growth` check the known fact that a small
frictional disc with several contacts sits near the edge of the explicit scheme at FRAC 0.2.

    crushbed stability --engine ball --out docs/figures
    (or `python -m crushbed.cli.stability`)
"""

from __future__ import annotations

import csv
import itertools
import math
import multiprocessing as mp
import os
import sys
import time
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from crushbed.engines import ENGINES
from crushbed.errors import SceneError, SimulationError
from crushbed.model import LoadStep, Scene, disc_masses
from crushbed.physics.timestep import critical_step, frac_step, stuck_spin_step
from crushbed.scenes.builder import SceneBuilder
from crushbed.sim.checks import KINDS
from crushbed.sim.operations import Writer
from crushbed.sim.triggers import Cycles

__all__ = [
    "AXES",
    "caged_disc",
    "caged_disc_growth",
    "chatter_speed",
    "DASHPOT_SCHEMES",
    "dashpot_matrices",
    "jammed_standard",
    "lattice",
    "spectral_radius",
    "step_limit",
    "stuck_bed_growth",
    "stuck_contacts",
    "measured_rotation_limit",
    "rotation_limit",
    "OUTCOMES",
    "SMOKE_AXES",
    "BedSpec",
    "consolidated_bed",
    "plot_map",
    "run_cell",
    "run_map",
    "write_csv",
    "write_map",
]

#: The standard scene's stiffness (NORMALSTIFF = SHEARSTIFF 1.5E9), density and FRAC.
K0 = 1.5e9
DENSITY = 2000.0
FRAC = 0.2

#: Every outcome a cell can have: the two for a completed run, then the detector kinds.
OUTCOMES: dict[str, str] = {
    "physical": "completed, nothing flagged",
    "flagged": "completed, flagged by the engine (a rigid bed jammed under a kinematic wall)",
    "chatter": "completed, no detector fired, but a disc's motion flips sign every step "
               "(an unstable mode bounded by slip or the cap; map only)",
    **KINDS,
}

#: A completed run is "chatter" when, at its end, some disc's spin or velocity flips sign at
#: each of CHATTER_STEPS single steps with a speed above CHATTER_FLOOR times the wall speed.
CHATTER_STEPS = 6
CHATTER_FLOOR = 1e-3

#: The full grid (each axis a tuple of values).
AXES: dict[str, tuple] = {
    "f": (0.25, 0.5, 0.75, 1.0, 1.5, 2.0, 3.0, 4.0),
    "stiffness": (0.1, 1.0, 10.0, 100.0),
    "mass_ratio": (1.0, 0.25, 0.04, 0.01),
    "wall_speed": (0.5, 5.0, 50.0),
}

#: A tiny grid for CI (`--smoke`).
SMOKE_AXES: dict[str, tuple] = {
    "f": (1.0, 4.0),
    "stiffness": (1.0,),
    "mass_ratio": (1.0, 0.04),
    "wall_speed": (0.5, 50.0),
}

DEFAULT_MODES = {"ball": ("kinematic",), "pymunk": ("kinematic", "spring"),
                 "lammps": ("kinematic",)}

#: Colours of the outcomes in the figures.
COLOURS = {
    "physical": "#4daf4a",
    "flagged": "#ffd92f",
    "chatter": "#f781bf",
    "energy": "#e41a1c",
    "overlap": "#984ea3",
    "escape": "#377eb8",
    "nan": "#000000",
    "wall_force": "#ff7f00",
    "step": "#a65628",
    "options": "#cccccc",
    "error": "#999999",
}


@dataclass(frozen=True)
class BedSpec:
    """The test bed: `n_large` discs of radius `r_large` and `n_small` of radius
    r_large * sqrt(mass_ratio) (equal density), placed at random over `coverage` of a box of
    aspect `aspect` (width / height), then consolidated.

    Args:
        n_large, n_small: disc counts.
        r_large: radius of the large discs, length.
        coverage: disc area / box area as placed.
        aspect: box width / height.
        seed: seed of the placement.
        friction: Coulomb coefficient of discs and walls (0.05: the standard low friction).
        velocity_cap: the scene's velocity cap in the cells, length/time (0: off, the default
            here; 5.0 in the standard scene).
        dt_reference: whose FRAC rule f multiplies: "smallest" disc (what the ball engine keeps
            after breakage, by sub-stepping) or "largest" (the bed before breakage: the step
            pymunk keeps for the whole run while fragments appear).
    """

    n_large: int = 20
    n_small: int = 30
    r_large: float = 15.0
    coverage: float = 0.45
    aspect: float = 1.5
    seed: int = 0
    friction: float = 0.05
    velocity_cap: float = 0.0
    dt_reference: str = "smallest"

    def radii(self, mass_ratio: float) -> tuple[float, float]:
        return self.r_large, self.r_large * math.sqrt(mass_ratio)

    def box(self, mass_ratio: float) -> tuple[float, float, float, float]:
        rl, rs = self.radii(mass_ratio)
        area = math.pi * (self.n_large * rl**2 + self.n_small * rs**2) / self.coverage
        w = math.sqrt(self.aspect * area)
        return 0.0, w, 0.0, area / w


def _builder(box, *, kn, friction, dt, loading, velocity_cap, platen="kinematic",
             engine="ball", engine_options=None, check_interval=100, frac=FRAC,
             seed=None) -> SceneBuilder:
    """A cell's scene without its bed: discs ("disc") and walls ("wall") of stiffness kn and
    the standard density, the box's four walls, the step pinned at dt (breakage never changes
    it), damping 0.5 and 0.5. Breakage checks run every `check_interval` cycles on discs that
    cannot break (infinite strength, no disc above min_diameter): the run loop reads the
    contacts at breakage checks only, and its wall-force detector with them."""
    b = (
        SceneBuilder("stability", seed=seed, engine=engine,
                     engine_options=dict(engine_options or {}))
        .material("disc", kn, friction=friction, cohesion=0.0, density=DENSITY)
        .material("wall", kn, friction=friction, cohesion=0.0, density=DENSITY)
        .box(*box, material="wall")
        .timestep(frac=frac, dt=dt, after_breakage="fixed")
        .damping(global_=0.5, contact=0.5)
        .breakage(enabled=True, strength=1e300, interval=check_interval,
                  min_diameter=math.inf)
        .velocity_cap(velocity_cap)
        .cycles(sample_interval=100)
        .top_wall("top")
        .platen(wall="top", mode=platen)
    )
    for step in loading:
        b.move_wall(step.wall, step.velocity, cycle=step.cycle, spin=step.spin)
    return b


def _scene(x, r, box, *, kn, friction, dt, loading, velocity_cap, platen="kinematic",
           engine="ball", engine_options=None, check_interval=100, frac=FRAC) -> Scene:
    """A cell's scene (`_builder`) on the bed of centres x and radii r, all of material
    "disc". The bed is a consolidated one: jammed, its discs press each other and the walls by
    up to about 1e-3 of a radius, so the geometry checks for a scene at rest are skipped."""
    return _builder(box, kn=kn, friction=friction, dt=dt, loading=loading,
                    velocity_cap=velocity_cap, platen=platen, engine=engine,
                    engine_options=engine_options, check_interval=check_interval,
                    frac=frac).bed(x, r, material="disc").build(check_geometry=False)


def consolidated_bed(spec: BedSpec, mass_ratio: float, max_cycles: int = 1_000_000):
    """Place the two-size bed and consolidate it on the ball engine (FRAC 0.1, no velocity
    cap, stiffness k0): the top wall moves in at 5 length/time until a load path first spans
    the bed (the bottom wall carries over half the top wall's force), then at 0.5 until the
    spanning bed carries `jam_force` at two checks running (100 cycles apart), then stops; the
    wall moves back out at 0.5 until it carries no force, the bed relaxes for two time units
    and is returned at rest: jammed, but with (nearly) no overlaps.

    jam_force = 1e-3 k0 r_large per large-disc column of the box (each column's contacts
    compressed by about 0.1 % of a radius): well above the drag of discs pushed ahead of the
    wall, far below the loads of the cells.

    Returns:
        (x (N, 2), r (N,), box (x0, x1, y0, y1)) with the box's top at the wall's final height.
    """
    from crushbed.sim.simulation import Simulation

    rl, rs = spec.radii(mass_ratio)
    box = spec.box(mass_ratio)
    x0, x1, y0, y1 = box
    sizes = [(rl, spec.n_large), (rs, spec.n_small)] if rs < rl else [
        (rl, spec.n_large + spec.n_small)]
    scene = (
        _builder(box, kn=K0, friction=spec.friction, dt=None, frac=0.1,
                 loading=[LoadStep(0, "top", (0.0, -5.0))], velocity_cap=0.0, seed=spec.seed)
        .bed_from_sizes(sizes, (x0 + 0.01, x1 - 0.01, y0 + 0.01, y1 - 0.01), material="disc")
        .no_breakage()
        .cycles(sample_interval=20)
        .build()
    )
    sim = Simulation(scene)
    top = scene.wall_index("top")
    jam_force = 1e-3 * K0 * rl * (x1 - x0) / (2.0 * rl)
    phase, held = 1, 0
    while sim.cycle < max_cycles:
        sim.run(100)
        row = sim.rows[-1]
        spans = row["force_top"] > 0 and row["force_bottom"] > 0.5 * row["force_top"]
        if phase == 1 and spans:
            phase = 2
            sim.engine.set_wall_motion(top, np.array([0.0, -0.5]), 0.0)
        elif phase == 2:
            held = held + 1 if spans and row["force_top"] > jam_force else 0
            if held >= 2:
                break
    else:
        raise RuntimeError(f"bed (mass ratio {mass_ratio}) did not jam in {max_cycles} cycles")
    # back the wall off until it carries nothing, so the bed is handed over jammed but unloaded
    # (its contacts hold no elastic energy that no detector would account for)
    sim.engine.set_wall_motion(top, np.array([0.0, 0.5]), 0.0)
    while sim.cycle < max_cycles:
        sim.run(20)
        if sim.rows[-1]["force_top"] <= 0:
            break
    sim.engine.set_wall_motion(top, np.zeros(2), 0.0)
    sim.run(int(math.ceil(2.0 / sim.engine.dt)))
    d = sim.engine.discs()
    y_top = 0.5 * sum(p[1] for p in sim.engine.wall_segments()[top])
    return d["x"], d["r"], (x0, x1, y0, float(y_top))


@dataclass(frozen=True)
class Cell:
    """One point of the grid."""

    engine: str
    mode: str
    f: float
    stiffness: float
    mass_ratio: float
    wall_speed: float


def _residual_speed(d: dict) -> float:
    """The fastest motion in the bed (discs `d`): max over discs of |v| and |w| r,
    length/time."""
    return float(max(np.max(np.hypot(d["v"][:, 0], d["v"][:, 1])),
                     np.max(np.abs(d["w"]) * d["r"])))


def _surface_speeds(d: dict) -> np.ndarray:
    """Each disc's surface speed w r and velocity components, (N, 3)."""
    return np.column_stack([d["w"] * d["r"], d["v"]])


def _flipping(samples: list[np.ndarray]) -> float:
    """Of `samples` of _surface_speeds after consecutive single steps: the smallest magnitude
    over the steps of the fastest speed that flips sign at every step (0 when none)."""
    a = np.stack(samples)  # (steps + 1, N, 3)
    flips = np.all(a[1:] * a[:-1] < 0, axis=0)
    amp = np.min(np.abs(a), axis=0)
    return float(np.max(np.where(flips, amp, 0.0), initial=0.0))


class _Motion(Writer):
    """What run_cell reads of the motion: the residual speed at `mid` and at `end`, and the
    chatter (`_flipping`) over the `steps` single steps before each."""

    needs = frozenset({"discs"})

    def __init__(self, mid: int, end: int, steps: int) -> None:
        windows = [range(c - steps, c + 1) for c in (mid, end)]
        super().__init__(Cycles(c for w in windows for c in w))
        self.marks = (mid, end)
        self.steps = steps
        self.samples: list[np.ndarray] = []
        self.residual = [math.nan, math.nan]
        self.flipping = math.nan

    def write(self, state) -> None:
        d = state.discs
        self.samples = (self.samples + [_surface_speeds(d)])[-(self.steps + 1):]
        if state.cycle in self.marks:
            self.residual[self.marks.index(state.cycle)] = _residual_speed(d)
            f = _flipping(self.samples)
            self.flipping = f if math.isnan(self.flipping) else max(self.flipping, f)


def chatter_speed(engine, steps: int = CHATTER_STEPS) -> float:
    """The largest speed that flips sign at every one of `steps` single steps.

    Advances `engine` by steps + 1 cycles, one at a time (`steps` changes between them), and follows
    each disc's surface speed w r and velocity components. A mode whose step is above its stable
    limit grows with an eigenvalue below -1 (central differences; also the explicit dashpot of an
    overdamped mode), so it flips sign every step; rattlers, waves and the bed's own motion do not.
    When slip or the velocity cap bounds the growth, nothing else in the run shows it. Returns the
    smallest magnitude over the steps of the fastest such speed (0 when none), length/time.
    """
    hist = []
    for _ in range(steps + 1):
        engine.step(1)
        hist.append(_surface_speeds(engine.discs()))
    return _flipping(hist)


def run_cell(cell: Cell, bed, spec: BedSpec, cycles: int, travel: float) -> dict:
    """Run one cell from the consolidated `bed` (x, r, box); return its row (see run_map).

    The wall moves in for n_ramp = travel / (wall_speed dt) cycles, at most half the run, and
    is held for the rest. The residual motion (`_residual_speed`) is read half way through the
    hold and at the end: a completed run whose motion has not decayed ("chatter") has a mode
    the step cannot integrate, held in check by slip or the velocity cap, which the run's
    detectors do not see."""
    from crushbed.sim.simulation import Simulation

    x, r, box = bed
    kn = cell.stiffness * K0
    m = math.pi * np.asarray(r) ** 2 * DENSITY
    m_min = float(m.min())
    m_ref = m_min if spec.dt_reference == "smallest" else float(m.max())
    auto_dt = frac_step(m_ref, K0, FRAC)
    dt = cell.f * auto_dt
    crit = critical_step(m_min, kn, 0.5)
    n_ramp = max(1, min(cycles // 2, int(math.ceil(travel / (cell.wall_speed * dt)))))
    loading = [LoadStep(0, "top", (0.0, -cell.wall_speed)), LoadStep(n_ramp, "top", (0.0, 0.0))]
    opts = {"check_step": False} if cell.engine in ("ball", "lammps") else {}
    scene = _scene(x, r, box, kn=kn, friction=spec.friction, dt=dt, loading=loading,
                   velocity_cap=spec.velocity_cap, platen=cell.mode, engine=cell.engine,
                   engine_options=opts)
    row = {
        "engine": cell.engine, "mode": cell.mode, "f": cell.f, "stiffness": cell.stiffness,
        "kn": kn, "mass_ratio": cell.mass_ratio, "wall_speed": cell.wall_speed,
        "friction": spec.friction, "velocity_cap": spec.velocity_cap,
        "dt_reference": spec.dt_reference,
        "n_discs": len(r), "r_small": float(np.min(r)), "r_large": float(np.max(r)),
        "dt": dt, "auto_dt": auto_dt, "critical_dt": crit, "dt_over_critical": dt / crit,
        "refused_at_build": bool(cell.engine == "ball" and dt > crit),
        "cycles": cycles, "ramp_cycles": n_ramp, "travel": cell.wall_speed * dt * n_ramp,
    }
    t0 = time.perf_counter()
    sim = None
    mid = n_ramp + (cycles - n_ramp) // 2
    # the wall is at rest in the hold, where both windows of single steps lie
    motion = _Motion(mid, cycles, max(1, min(CHATTER_STEPS, (cycles - n_ramp) // 2 - 1)))
    try:
        sim = Simulation(scene)
        sim.operations.writers.append(motion)
        # a history row half way through the hold too, as when the run was made in two calls
        sim.history_writer.trigger = sim.history_writer.trigger | Cycles([mid])
        sim.run(cycles)
        warnings = list(sim.engine.warnings)
        flipping = motion.flipping
        if warnings:
            outcome, message = "flagged", warnings[0]
        elif flipping > CHATTER_FLOOR * cell.wall_speed:
            outcome = "chatter"
            message = (f"a disc's speed ({flipping:.3g} length/time) flips sign at every step "
                       "at the end of the run: a mode above its stable step, bounded by slip or "
                       "the velocity cap")
        else:
            outcome, message = "physical", ""
    except SimulationError as exc:
        outcome, message = exc.kind, str(exc)
    except (SceneError, FloatingPointError, ValueError) as exc:
        outcome, message = "error", f"{type(exc).__name__}: {exc}"
    row["seconds"] = time.perf_counter() - t0
    row["outcome"] = outcome
    failed = outcome not in ("physical", "flagged", "chatter")
    row["stopped_at"] = sim.cycle if sim is not None and failed else ""
    settings = sim.engine.settings() if sim is not None else {}
    flagged = settings.get("unphysical_since_cycle")
    row["flagged_at"] = "" if flagged is None else int(flagged)
    rows = sim.rows if sim is not None else []
    row["peak_top_force"] = max((rw["top_force"] for rw in rows), default=0.0)
    row["final_top_force"] = rows[-1]["top_force"] if rows and not failed else math.nan
    row["max_overlap"] = max((rw["max_overlap"] for rw in rows), default=0.0)
    row["residual_mid"], row["residual_end"] = motion.residual
    row["flipping_speed"] = motion.flipping
    row["message"] = message.replace("\n", " ")
    return row


def _cells(engine: str, axes: dict, modes: Sequence[str]) -> list[Cell]:
    return [Cell(engine, mode, f, s, mr, v) for mode, mr, f, s, v in itertools.product(
        modes, axes["mass_ratio"], axes["f"], axes["stiffness"], axes["wall_speed"])]


def _work(args):
    cell, bed, spec, cycles, travel = args
    return run_cell(cell, bed, spec, cycles, travel)


def run_map(engine: str, f: Iterable[float] = AXES["f"],
            stiffness: Iterable[float] = AXES["stiffness"],
            mass_ratio: Iterable[float] = AXES["mass_ratio"],
            wall_speed: Iterable[float] = AXES["wall_speed"],
            modes: Sequence[str] | None = None, cycles: int = 3000, travel: float = 2.0,
            processes: int | None = None, spec: BedSpec = BedSpec(),
            progress: bool = False) -> list[dict]:
    """Run every cell of the grid for `engine` and return one row per cell.

    Args:
        engine: "ball" or "pymunk".
        f: timestep multiples of the FRAC 0.2 rule for the smallest disc at stiffness k0.
        stiffness: multiples of k0 = 1.5e9 for kn = ks (discs and walls); dt stays k0's.
        mass_ratio: m_small / m_large of the two disc sizes (1 = one size).
        wall_speed: speed of the top wall into the bed, length/time.
        modes: loading modes (default: kinematic for ball, kinematic and spring for pymunk).
        cycles: cycles per cell.
        travel: how far the top wall moves into the consolidated bed, length, then it stops.
        processes: worker processes (default: all cores; 1 runs in this process).
        spec: the test bed.

    Returns:
        rows (dicts) with the cell's axes, dt, auto_dt (the FRAC rule), critical_dt (the ball
        engine's stable limit for the smallest disc, contact damping 0.5), refused_at_build,
        outcome (OUTCOMES), stopped_at (cycle, failed runs), flagged_at (cycle), seconds,
        peak_top_force, max_overlap (of the smaller radius) and the message.
    """
    if engine not in ENGINES:
        raise ValueError(f"unknown engine {engine!r}; choose one of {', '.join(ENGINES)}")
    modes = tuple(modes or DEFAULT_MODES[engine])
    axes = {"f": tuple(f), "stiffness": tuple(stiffness), "mass_ratio": tuple(mass_ratio),
            "wall_speed": tuple(wall_speed)}
    beds = {mr: consolidated_bed(spec, mr) for mr in axes["mass_ratio"]}
    cells = _cells(engine, axes, modes)
    tasks = [(c, beds[c.mass_ratio], spec, cycles, travel) for c in cells]
    processes = processes or os.cpu_count() or 1
    rows = []
    if processes == 1:
        for k, t in enumerate(tasks):
            rows.append(_work(t))
            if progress:
                print(f"\r{k + 1}/{len(tasks)}", end="", file=sys.stderr)
    else:
        methods = mp.get_all_start_methods()
        ctx = mp.get_context("fork" if "fork" in methods else None)
        with ctx.Pool(processes) as pool:
            for k, row in enumerate(pool.imap_unordered(_work, tasks)):
                rows.append(row)
                if progress:
                    print(f"\r{k + 1}/{len(tasks)}", end="", file=sys.stderr)
    if progress:
        print(file=sys.stderr)
    order = {c: k for k, c in enumerate(cells)}
    rows.sort(key=lambda rw: order[Cell(rw["engine"], rw["mode"], rw["f"], rw["stiffness"],
                                        rw["mass_ratio"], rw["wall_speed"])])
    return rows


COLUMNS = ("engine", "mode", "f", "stiffness", "kn", "mass_ratio", "wall_speed", "friction",
           "velocity_cap", "dt_reference", "n_discs", "r_small", "r_large", "dt", "auto_dt",
           "critical_dt", "dt_over_critical", "refused_at_build", "cycles", "ramp_cycles",
           "travel", "outcome",
           "stopped_at", "flagged_at", "seconds", "peak_top_force", "final_top_force",
           "max_overlap", "residual_mid", "residual_end", "flipping_speed", "message")

UNITS = {"f": "dt / FRAC-0.2 rule", "stiffness": "kn / 1.5e9", "kn": "force/length",
         "wall_speed": "length/time", "r_small": "length", "r_large": "length", "dt": "time",
         "auto_dt": "time", "critical_dt": "time", "travel": "length", "stopped_at": "cycle",
         "flagged_at": "cycle", "seconds": "s (wall clock)", "peak_top_force": "force",
         "max_overlap": "of the smaller radius", "final_top_force": "force",
         "residual_mid": "length/time", "residual_end": "length/time",
         "flipping_speed": "length/time",
         "velocity_cap": "length/time (0: off)"}


def write_csv(rows: Sequence[dict], path: str | Path) -> Path:
    """Write the rows as CSV; the first line (starting '#') gives the units."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    with path.open("w", newline="") as fh:
        fh.write("# units: " + "; ".join(f"{k} = {v}" for k, v in UNITS.items()) + "\n")
        w = csv.DictWriter(fh, fieldnames=COLUMNS, extrasaction="ignore")
        w.writeheader()
        for row in rows:
            w.writerow({k: (f"{v:.6g}" if isinstance(v, float) else v) for k, v in row.items()})
    return path


_TEXT = ("engine", "mode", "dt_reference", "outcome", "message")
_INT = ("n_discs", "cycles", "ramp_cycles")


def read_csv(path: str | Path) -> list[dict]:
    """Rows written by write_csv: numbers as floats (counts as ints; stopped_at and flagged_at
    ints or ""), refused_at_build as bool."""
    with Path(path).open() as fh:
        lines = [ln for ln in fh if not ln.startswith("#")]
    out = []
    for row in csv.DictReader(lines):
        for k, v in row.items():
            if k in _TEXT:
                continue
            if k == "refused_at_build":
                row[k] = v == "True"
            elif k in ("stopped_at", "flagged_at"):
                row[k] = int(v) if v != "" else ""
            elif k in _INT:
                row[k] = int(v)
            else:
                row[k] = float(v) if v != "" else math.nan
        out.append(row)
    return out


def _fmt(v: float) -> str:
    return f"{v:g}"


def plot_map(rows: Sequence[dict], path: str | Path) -> Path:
    """Draw the map: one panel per (loading mode, mass ratio, wall speed), the timestep multiple
    f across and the stiffness multiple up, each cell coloured by its outcome and labelled with
    the cycle at which it stopped (or was flagged; within the 100 cycles that follow). Cells
    above the ball engine's build-time stable step are hatched. Loading modes are stacked."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure
    from matplotlib.patches import Patch, Rectangle

    rows = list(rows)
    r0 = rows[0]
    engine = r0["engine"]
    modes = list(dict.fromkeys(r["mode"] for r in rows))
    mrs = sorted({r["mass_ratio"] for r in rows}, reverse=True)
    speeds = sorted({r["wall_speed"] for r in rows})
    fs = sorted({r["f"] for r in rows})
    ss = sorted({r["stiffness"] for r in rows})
    ncol, nrow = len(speeds), len(modes) * len(mrs)
    pw = max(0.46 * len(fs) + 0.35, 2.6)
    ph = max(0.32 * len(ss) + 0.55, 1.3)
    hatched = any(r["refused_at_build"] for r in rows)
    n_legend = len({r["outcome"] for r in rows}) + hatched
    left, right = 1.35, 0.15
    width = max(left + right + ncol * pw, 8.5)
    left = max(left, 0.5 * (width - ncol * pw))
    legend_cols = 2 if width >= 12 else 1
    top = 0.95 + (0.3 if len(modes) > 1 else 0.0)
    bottom = 0.55 + 0.19 * math.ceil(n_legend / legend_cols)
    gap_mode = 0.45 if len(modes) > 1 else 0.0
    height = top + bottom + nrow * ph + gap_mode * (len(modes) - 1)
    fig = Figure(figsize=(width, height), dpi=110)
    FigureCanvasAgg(fig)
    index = {(r["mode"], r["mass_ratio"], r["wall_speed"], r["f"], r["stiffness"]): r
             for r in rows}
    seen = set()
    dark = {"nan", "energy", "escape", "overlap", "step"}
    for mi, mode in enumerate(modes):
        for i, mr in enumerate(mrs):
            row_top = top + (mi * len(mrs) + i) * ph + mi * gap_mode
            for j, v in enumerate(speeds):
                ax = fig.add_axes(((left + j * pw) / width,
                                   1 - (row_top + ph - 0.42) / height,
                                   (pw - 0.12) / width, (ph - 0.42) / height))
                for a, fv in enumerate(fs):
                    for b, sv in enumerate(ss):
                        r = index.get((mode, mr, v, fv, sv))
                        if r is None:
                            continue
                        out = r["outcome"]
                        seen.add(out)
                        ax.add_patch(Rectangle(
                            (a, b), 1, 1, facecolor=COLOURS.get(out, COLOURS["error"]),
                            edgecolor="white", linewidth=0.8,
                            hatch="////" if r["refused_at_build"] else None))
                        at = r["stopped_at"] if out not in ("physical", "flagged",
                                                            "chatter") else (
                            r["flagged_at"] if out == "flagged" else "")
                        if at not in ("", None):
                            at = int(at)
                            txt = f"{at / 1000:.1f}k" if at >= 1000 else str(at)
                            ax.text(a + 0.5, b + 0.5, txt, ha="center", va="center",
                                    fontsize=6, color="white" if out in dark else "black")
                ax.set_xlim(0, len(fs))
                ax.set_ylim(0, len(ss))
                ax.set_xticks(np.arange(len(fs)) + 0.5)
                ax.set_yticks(np.arange(len(ss)) + 0.5)
                ax.tick_params(length=0, labelsize=7, pad=2)
                last = i == len(mrs) - 1
                ax.set_xticklabels([_fmt(x) for x in fs] if last else [])
                ax.set_yticklabels([_fmt(y) for y in ss] if j == 0 else [])
                if i == 0:
                    ax.set_title(f"wall speed {_fmt(v)} length/time", fontsize=8, pad=3)
                if j == 0:
                    rl = r0["r_large"]
                    ax.set_ylabel(f"m_s/m_l = {_fmt(mr)}\n(r {rl * math.sqrt(mr):.3g}, "
                                  f"{rl:g})\nkn / 1.5e9", fontsize=7)
                if last:
                    ax.set_xlabel("timestep f (dt / FRAC-0.2 rule)", fontsize=7, labelpad=1)
            if len(modes) > 1 and i == 0:
                fig.text(0.01, 1 - (row_top - 0.3) / height,
                         f"loading mode: {mode}" + (" wall" if mode == "kinematic" else
                                                    " platen (load cell)"),
                         fontsize=9, fontweight="bold", va="bottom")
    handles = [Patch(facecolor=COLOURS[k], label=f"{k}: {OUTCOMES[k]}")
               for k in OUTCOMES if k in seen]
    handles += [Patch(facecolor=COLOURS["error"], label=f"{o}: not a detector kind")
                for o in sorted(seen - set(OUTCOMES))]
    if hatched:
        handles.append(Patch(facecolor="white", edgecolor="black", hatch="////",
                             label="dt above the ball engine's build-time stable step "
                                   "(refused unless check_step = false)"))
    fig.legend(handles=handles, loc="lower center", ncol=legend_cols, fontsize=7,
               frameon=False, bbox_to_anchor=(0.5, 0.0))
    ref = "smallest" if r0.get("dt_reference", "smallest") == "smallest" else "largest"
    cap = float(r0.get("velocity_cap", 0) or 0)
    fig.suptitle(
        f"{engine}: stability map. {r0['n_discs']} discs, {r0['cycles']} cycles, friction "
        f"{_fmt(float(r0.get('friction', 0.05)))}, velocity cap "
        f"{_fmt(cap) + ' length/time' if cap > 0 else 'off'}\n"
        f"dt = f x FRAC-0.2 rule of the {ref} disc at stiffness 1.5e9; top wall in by "
        "2 length (at most half the run), then held.\nNumber in a cell: the last cycle "
        "completed before the run stopped (it failed within the next 100), or the cycle it was "
        "flagged at", fontsize=8, y=1 - 0.08 / height, va="top")
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path)
    return path


def rotation_limit(n: int, zeta: float = 0.5, frac: float = FRAC, implicit: bool = True,
                   caged: bool = True) -> float:
    """The timestep multiple f above which the spin of a disc held by `n` >= 2 evenly spaced
    contacts that do not slip grows, on central differences (all bodies of one stiffness k,
    so each contact's springs are k/2 in series; h = f frac 2 sqrt(m / k)).

    caged (the default: `caged_disc`, immovable neighbours): the spin mode has
    omega^2 = n k_s R^2 / I = n k / m and a damping ratio zeta sqrt(2 n) (the n shear dashpots
    2 zeta sqrt(m k_s) act on one inertia m R^2 / 2). With the engine's implicit dashpots the
    damping does not lower the limit omega h < 2: f = 1 / (frac sqrt(n)), 2.5 at n = 4 and
    2.04 at n = 6. With BALL's explicit dashpots (dashpot on the lagged velocity) the limit is
    omega h < 2 (sqrt(1 + zeta_m^2) - zeta_m): f = (sqrt(1 + 2 n zeta^2) - zeta sqrt(2 n)) /
    (frac sqrt(n)), 0.795 at n = 4.
    not caged: neighbours of the disc's mass turning with it (timestep.stuck_spin_step):
    f = 1 / (frac sqrt(2 n)) implicit, 1.44 at n = 6.
    """
    if n < 2:
        raise ValueError("rotation_limit needs n >= 2 contacts around the disc (one contact "
                         "couples spin and translation)")
    # the engine's own limit, as a multiple of the FRAC rule (mass and stiffness cancel)
    return stuck_spin_step(1.0, 1.0, zeta, n, implicit, caged) / frac_step(1.0, 1.0, frac)


def caged_disc(n: int, f: float, zeta: float = 0.5, friction: float = 1.0,
               cohesion: float = 1e30, radius: float = 10.0, overlap: float = 2e-3,
               spin: float = 1e-3, implicit: bool = True):
    """A ball engine holding one disc (index 0, spinning at `spin` rad/time) in a cage of `n`
    evenly spaced, immovable (density 1e12) equal discs pressed on it by `overlap` of a
    diameter, inside a box; dt = f * FRAC-0.2 rule of the caged disc, no global damping,
    contact damping `zeta` (implicit dashpots, or BALL's explicit ones), check_step off. With a
    huge `cohesion` the contacts never slip."""
    from crushbed.engines import make_engine

    k, rho = K0, DENSITY
    ang = np.arange(n) * 2.0 * np.pi / n
    x = np.vstack([[0.0, 0.0],
                   np.c_[np.cos(ang), np.sin(ang)] * 2.0 * radius * (1.0 - overlap)])
    w = np.zeros(n + 1)
    w[0] = spin
    m = math.pi * radius**2 * rho
    half = 4.0 * radius
    scene = (
        SceneBuilder("cage", engine_options={"check_step": False,
                                             "implicit_dashpots": implicit})
        .material("disc", k, friction=friction, cohesion=cohesion, density=rho)
        .material("cage", k, friction=friction, cohesion=cohesion, density=1e12)
        .box(-half, half, -half, half, material="cage")
        .bed(x, np.full(n + 1, radius), w=w, material=["disc"] + ["cage"] * n)
        .timestep(frac=FRAC, dt=f * frac_step(m, k, FRAC))
        .damping(global_=0.0, contact=zeta)
        .no_breakage()
        .velocity_cap(0.0)
        .build()
    )
    return make_engine(scene, "ball")


def caged_disc_growth(n: int, f: float, zeta: float = 0.5, friction: float = 1.0,
                      cohesion: float = 1e30, cycles: int = 800, implicit: bool = True) -> float:
    """|w| of the caged disc (`caged_disc`) after `cycles` over its initial 0.001 rad/time:
    > 1 is growth. A disc thrown out of its cage stops the run at a wall: inf."""
    eng = caged_disc(n, f, zeta, friction, cohesion, implicit=implicit)
    growth = 1.0
    for _ in range(0, cycles, 20):
        # short stretches: a disc thrown far out within one long stretch makes the engine's
        # neighbour grid as large as its flight (docs/stability.md)
        try:
            eng.step(20)
        except (SimulationError, MemoryError):
            return math.inf
        growth = float(abs(eng.discs()["w"][0]) / 1e-3)
        if growth > 1e6:
            return growth
    return growth


def measured_rotation_limit(n: int, zeta: float = 0.5, lo: float = 0.1, hi: float = 4.0,
                            tol: float = 0.01, implicit: bool = True) -> float:
    """The f at which a caged disc's spin (no slip) starts to grow: bisection on
    caged_disc_growth."""
    if caged_disc_growth(n, hi, zeta, implicit=implicit) <= 1.0:
        return math.inf
    while hi - lo > tol:
        mid = 0.5 * (lo + hi)
        if caged_disc_growth(n, mid, zeta, implicit=implicit) > 1.0:
            hi = mid
        else:
            lo = mid
    return 0.5 * (lo + hi)


# ------------------------------------------------------------- the dashpot schemes, linearised

#: How the contact dashpots can enter the law of motion (thesis eq. 3.4-3.5 with the dashpots of
#: SPEC 2), for `step_limit`: the ball engine runs the first two (engine option
#: implicit_dashpots); the others are the alternatives docs/stability.md measured them against.
DASHPOT_SCHEMES: dict[str, str] = {
    "explicit": "BALL's: every dashpot on the relative velocity of the half step before",
    "implicit": "the engine's: each disc's own velocity at mid-step in its dashpots, "
                "neighbours' lagged, its share of a disc-disc dashpot weighted by m_i / m*, "
                "then `sweeps` Jacobi sweeps towards \"centred\" (engine option "
                "dashpot_sweeps, 1)",
    "jacobi": "the same with weight 1 (each disc's plain share of its dashpots)",
    "double": "the same with weight 2 on disc-disc dashpots",
    "centred": "every dashpot on the mid-step velocities of both bodies (a linear solve over "
               "the whole bed each step)",
}


def stuck_contacts(engine) -> tuple[np.ndarray, np.ndarray, np.ndarray, list]:
    """An engine's discs and its touching contacts now, for `step_limit`: (mass, inertia,
    radius, contacts), each contact (i, j, nx, ny) with j = -1 for a wall and n the unit
    vector from i's centre to the contact. Every contact is taken as stuck (the worst case)."""
    d = engine.discs()
    r = d["r"]
    mass = disc_masses(engine.scene.materials, r, d["material"])
    c = engine.contacts()
    keep = c.unique() & (c.fn > 0)
    b = np.radians(c.beta[keep])
    other = np.where(c.other[keep] < 0, -1, c.other[keep])
    contacts = [(int(i), int(j), float(np.cos(a)), float(np.sin(a)))
                for i, j, a in zip(c.disc[keep], other, b, strict=True)]
    return mass, 0.5 * mass * r**2, r, contacts


def lattice(kind: str, nx: int, ny: int) -> list:
    """The contacts of a periodic lattice of nx * ny equal discs (for `step_limit`): "hex"
    (six contacts a disc) or "square" (four)."""
    def idx(a, b):
        return (a % nx) + nx * (b % ny)
    links = {"hex": ((1, 0, 0.0), (0, 1, 60.0), (-1, 1, 120.0)),
             "square": ((1, 0, 0.0), (0, 1, 90.0))}[kind]
    return [(idx(a, b), idx(a + da, b + db), math.cos(math.radians(t)), math.sin(math.radians(t)))
            for b in range(ny) for a in range(nx) for da, db, t in links]


def dashpot_matrices(mass, inertia, r, contacts, k: float = K0, zeta: float = 0.5):
    """The linearised bed with every contact stuck, on q = (vx, vy, w) per disc: the mass M,
    the stiffness K and dashpot C matrices (SPEC 2: series springs k/2 between bodies of
    stiffness k, dashpots 2 zeta sqrt(m* k/2)), and for each name of DASHPOT_SCHEMES the matrix
    D whose h D / 2 the disc's law of motion adds to its mass (block diagonal; C for "centred").
    Per dashpot the force on the bodies is c g g^T q with g = (-n, 0 | n, 0) (normal) or
    (-t, -R_i | t, -R_j) (shear)."""
    n = len(mass)
    big = np.zeros((3 * n, 3 * n))
    K, C = big.copy(), big.copy()
    D = {s: big.copy() for s in ("jacobi", "double", "implicit")}
    ks = kn = 0.5 * k
    for i, j, nx, ny in contacts:
        nv, tv = np.array([nx, ny]), np.array([-ny, nx])
        mstar = mass[i] if j < 0 else mass[i] * mass[j] / (mass[i] + mass[j])
        for kk, gi, gj in ((kn, np.r_[-nv, 0.0], np.r_[nv, 0.0]),
                           (ks, np.r_[-tv, -r[i]], np.r_[tv, -r[j] if j >= 0 else 0.0])):
            c = 2.0 * zeta * math.sqrt(mstar * kk)
            g = np.zeros(3 * n)
            g[3 * i:3 * i + 3] = gi
            if j >= 0:
                g[3 * j:3 * j + 3] = gj
            K += kk * np.outer(g, g)
            C += c * np.outer(g, g)
            for b, gb, w in ((i, gi, {"jacobi": 1.0, "double": 2.0 if j >= 0 else 1.0,
                                     "implicit": 1.0 + (mass[i] / mass[j] if j >= 0 else 0.0)}),
                             (j, gj, {"jacobi": 1.0, "double": 2.0,
                                     "implicit": 1.0 + (mass[j] / mass[i])})):
                if b < 0:
                    continue
                blk = slice(3 * b, 3 * b + 3)
                for s_, wv in w.items():
                    D[s_][blk, blk] += wv * c * np.outer(gb, gb)
    M = np.diag(np.column_stack([mass, mass, inertia]).ravel())
    D["explicit"] = np.zeros_like(C)
    D["centred"] = C
    return M, K, C, D


def spectral_radius(M, K, C, D, h: float, alpha: float = 0.0, sweeps: int = 0) -> float:
    """The largest |eigenvalue| of one step (x(n), v(n-1/2)) -> (x(n+1), v(n+1/2)) of
    P (v(n+1/2) - v(n-1/2)) = h (-K x - C v(n-1/2) - alpha M v(n-1/2)),
    P = M (1 + alpha h/2) + h D / 2, x(n+1) = x(n) + h v(n+1/2): the ball kernel's law of
    motion linearised (D from `dashpot_matrices`). With `sweeps` the velocity change dq is
    then refined as the kernel does, dq <- dq0 + P^-1 (h/2) (D - C) dq. Above 1 is
    unstable."""
    n = M.shape[0]
    p_inv = np.linalg.inv(M * (1.0 + 0.5 * alpha * h) + 0.5 * h * D)
    a_inv, term = p_inv, p_inv
    for _ in range(sweeps):
        term = p_inv @ (0.5 * h * (D - C)) @ term
        a_inv = a_inv + term
    bx = -h * a_inv @ K
    bv = np.eye(n) - h * a_inv @ (C + alpha * M)
    step = np.block([[np.eye(n) + h * bx, h * bv], [bx, bv]])
    return float(np.max(np.abs(np.linalg.eigvals(step))))


def step_limit(mass, inertia, r, contacts, scheme: str = "implicit", k: float = K0,
               zeta: float = 0.5, alpha: float = 0.0, frac: float = FRAC, lo: float = 0.05,
               hi: float = 8.0, tol: float = 1e-3, sweeps: int = 1) -> float:
    """The step multiple f (of the FRAC-0.2 rule of the lightest disc) above which the bed of
    `contacts` with every contact stuck grows under dashpot `scheme` (DASHPOT_SCHEMES; the
    "implicit" one with `sweeps`, the engine's dashpot_sweeps): bisection on
    `spectral_radius`. Zero-frequency modes (a free rattler, a periodic lattice's drift) sit
    at |eigenvalue| 1 and are tolerated to 1e-6."""
    M, K, C, D = dashpot_matrices(mass, inertia, r, contacts, k, zeta)
    h0 = frac_step(float(np.min(mass)), k, frac)
    n_sweeps = sweeps if scheme == "implicit" else 0

    def stable(f):
        return spectral_radius(M, K, C, D[scheme], f * h0, alpha, n_sweeps) <= 1.0 + 1e-6

    if stable(hi):
        return math.inf
    if not stable(lo):
        return 0.0
    while hi - lo > tol:
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if stable(mid) else (lo, mid)
    return 0.5 * (lo + hi)


def jammed_standard(friction: float = 1.0, seed: int = 0, cycles: int = 19500,
                    implicit: bool = True, overrides: dict | None = None):
    """The standard scene without breakage at `friction` (discs and walls), run `cycles` at
    FRAC 0.2 (jammed from about 18.4K), with scene `overrides` (e.g. {"bed.sizes":
    [[10.0, 170]]}, a bed of one size): (scene, the engine's state) for `stuck_bed_growth`."""
    from crushbed.scenes.scene import load_scene
    from crushbed.sim.simulation import Simulation

    scene = load_scene("standard", {"breakage.enabled": False, "scene.seed": seed,
                                    "materials.disc.friction": friction,
                                    "materials.wall.friction": friction,
                                    "engine.ball.implicit_dashpots": implicit,
                                    **(overrides or {})})
    sim = Simulation(scene).run(cycles)
    return scene, sim.engine.get_state()


def stuck_bed_growth(scene: Scene, state: dict, f: float, implicit: bool = True,
                     cycles: int = 3000, spin: float = 1e-3, seed: int = 0,
                     sweeps: int = 1) -> float:
    """A jammed bed (`jammed_standard`) with its top wall stopped and every contact made unable
    to slip (cohesion 1e30 on every material), the step set to f times the FRAC-0.2 rule of the
    lightest disc and a random spin of about `spin` rad/time added to each disc: the fastest
    surface or centre speed after `cycles` over that after cycles / 3 (> 1: a mode grows; inf:
    a detector stopped it). The dense-bed counterpart of `caged_disc_growth`: every disc's
    neighbours move too."""
    import dataclasses

    from crushbed.engines import make_engine

    mats = [dataclasses.replace(m, cohesion=1e30) for m in scene.materials]
    opts = dict(scene.engine_options)
    opts["ball"] = {**opts.get("ball", {}), "check_step": False, "implicit_dashpots": implicit,
                    "dashpot_sweeps": sweeps}
    stuck = dataclasses.replace(scene, materials=mats, engine_options=opts)
    eng = make_engine(stuck, "ball")
    st = {k: np.array(v, copy=True) for k, v in state.items()}
    m_min = float(np.min(disc_masses(mats, st["r"], st["mat"])))
    st["timestep"] = np.array([f * frac_step(m_min, K0, FRAC), 1.0])
    rng = np.random.default_rng(seed)
    st["w"] = st["w"] + spin * rng.standard_normal(len(st["w"]))
    eng.set_state(st)
    eng.set_wall_motion(scene.wall_index(scene.top_wall), np.zeros(2), 0.0)

    def fastest():
        d = eng.discs()
        return max(np.max(np.abs(d["w"] * d["r"])), np.max(np.abs(d["v"])))

    try:
        eng.step(cycles // 3)
        first = fastest()
        eng.step(cycles - cycles // 3)
        return float(fastest() / first)
    except (SimulationError, MemoryError):
        return math.inf


def write_map(engine: str, out: str | Path, *, smoke: bool = False, cycles: int | None = None,
              processes: int | None = None, spec: BedSpec = BedSpec(), suffix: str = "",
              progress: bool = False) -> dict:
    """One engine's map at the sizes `crushbed stability` runs (AXES, or SMOKE_AXES if `smoke`;
    `cycles` per cell, default 3000 or 600 for smoke), written to
    `out`/stability_<engine><suffix>.csv and .png.

    Returns:
        {"rows": the rows of run_map, "counts": outcome -> cells, "seconds": wall seconds,
        "path": `out`/stability_<engine><suffix> without a suffix}.
    """
    axes = SMOKE_AXES if smoke else AXES
    cycles = cycles or (600 if smoke else 3000)
    out = Path(out)
    t0 = time.perf_counter()
    rows = run_map(engine, **axes, cycles=cycles, processes=processes, spec=spec,
                   progress=progress)
    name = f"stability_{engine}{suffix}"
    write_csv(rows, out / f"{name}.csv")
    plot_map(rows, out / f"{name}.png")
    counts: dict[str, int] = {}
    for r in rows:
        counts[r["outcome"]] = counts.get(r["outcome"], 0) + 1
    return {"rows": rows, "counts": counts, "seconds": time.perf_counter() - t0,
            "path": out / name}


if __name__ == "__main__":
    raise SystemExit("python -m crushbed.analysis.stability is now `crushbed stability` (or "
                     "python -m crushbed.cli.stability)")
