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
loop (`crushbed.run.Simulation`), so the detectors are the ones every run uses
(crushbed.detectors and the engines' own checks). The bed is placed at random
(`crushbed.generate.place_discs`) in a box (`crushbed.generate.box_walls`) and consolidated
once per mass ratio on the ball engine at half the FRAC rule (the top wall driven in until a
load path spans the bed), so that every cell of both engines starts from the same jammed bed at
rest. In the cell the top wall then moves into the bed at `wall_speed` until it has travelled
`travel` (or the run ends), and stays there for the rest of the `cycles` (ramp and hold): each
speed loads the bed by the same amount, and a step above the stable limit has the whole run to
show itself.

A cell's outcome is "physical" (the run completed, nothing flagged), "flagged" (it completed
but the engine put a warning in `engine.warnings`: pymunk's jammed rigid bed under a kinematic
wall), or the `SimulationError.kind` that stopped it (`crushbed.detectors.KINDS`: "energy",
"overlap", "escape", "nan", "wall_force", ...), with the cycle it stopped at. For the ball
engine the build-time step check is off (engine option check_step = false), so that a step
above the stable limit runs and the run's own detectors name what happens; whether the check
would have refused the step is recorded apart (`refused_at_build`).

    python -m crushbed.stability --engine ball --out docs/figures     (or `crushbed stability`)
"""

from __future__ import annotations

import argparse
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

from .detectors import KINDS
from .engines import ENGINES, SimulationError
from .engines.ball import critical_step, frac_step
from .generate import box_walls, place_discs
from .model import (
    Bed,
    Breakage,
    Damping,
    LoadStep,
    Material,
    Platen,
    Scene,
    SceneError,
    Strength,
    Timestep,
)

__all__ = [
    "AXES",
    "OUTCOMES",
    "SMOKE_AXES",
    "BedSpec",
    "consolidated_bed",
    "main",
    "plot_map",
    "run_cell",
    "run_map",
    "write_csv",
]

#: The standard scene's stiffness (NORMALSTIFF = SHEARSTIFF 1.5E9), density and FRAC.
K0 = 1.5e9
DENSITY = 2000.0
FRAC = 0.2

#: Every outcome a cell can have: the two for a completed run, then the detector kinds.
OUTCOMES: dict[str, str] = {
    "physical": "completed, nothing flagged",
    "flagged": "completed, flagged by the engine (a rigid bed jammed under a kinematic wall)",
    **KINDS,
}

#: The full grid (each axis a tuple of values).
AXES: dict[str, tuple] = {
    "f": (0.5, 1.0, 1.25, 1.5, 2.0, 3.0, 4.0),
    "stiffness": (1.0, 10.0, 100.0),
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

DEFAULT_MODES = {"ball": ("kinematic",), "pymunk": ("kinematic", "spring")}

#: Colours of the outcomes in the figures.
COLOURS = {
    "physical": "#4daf4a",
    "flagged": "#ffd92f",
    "energy": "#e41a1c",
    "overlap": "#984ea3",
    "escape": "#377eb8",
    "nan": "#000000",
    "wall_force": "#ff7f00",
    "step": "#a65628",
    "options": "#999999",
    "error": "#f781bf",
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
        velocity_cap: the scene's velocity cap in the cells, length/time (5.0 standard; 0 off).
    """

    n_large: int = 20
    n_small: int = 30
    r_large: float = 15.0
    coverage: float = 0.45
    aspect: float = 1.5
    seed: int = 0
    friction: float = 0.05
    velocity_cap: float = 5.0

    def radii(self, mass_ratio: float) -> tuple[float, float]:
        return self.r_large, self.r_large * math.sqrt(mass_ratio)

    def box(self, mass_ratio: float) -> tuple[float, float, float, float]:
        rl, rs = self.radii(mass_ratio)
        area = math.pi * (self.n_large * rl**2 + self.n_small * rs**2) / self.coverage
        w = math.sqrt(self.aspect * area)
        return 0.0, w, 0.0, area / w


def _materials(kn: float, friction: float) -> list[Material]:
    return [Material("disc", kn, kn, friction, 0.0, DENSITY),
            Material("wall", kn, kn, friction, 0.0, DENSITY)]


def _scene(x, r, box, *, kn, friction, dt, loading, velocity_cap, platen="kinematic",
           engine="ball", engine_options=None, check_interval=100, frac=FRAC) -> Scene:
    """A cell's scene. Breakage checks run every `check_interval` cycles on discs that cannot
    break (infinite strength, no disc above min_diameter): the run loop reads the contacts at
    breakage checks only, and its wall-force detector with them."""
    walls = box_walls(*box, material=1)
    return Scene(
        name="stability", bed=Bed(x=x, r=r, material=0), walls=walls,
        materials=_materials(kn, friction),
        timestep=Timestep(frac=frac, dt=dt, after_breakage="fixed"),
        damping=Damping(0.5, 0.5),
        breakage=Breakage(enabled=True, strength=Strength(value=1e300),
                          interval=check_interval, min_diameter=math.inf),
        velocity_cap=velocity_cap, loading=list(loading), sample_interval=100,
        engine=engine, engine_options=dict(engine_options or {}), top_wall="top",
        platen=Platen(wall="top", mode=platen),
    )


def consolidated_bed(spec: BedSpec, mass_ratio: float, max_cycles: int = 1_000_000):
    """Place the two-size bed and consolidate it on the ball engine (FRAC 0.1, no velocity
    cap, stiffness k0): the top wall moves in at 5 length/time until a load path first spans
    the bed (the bottom wall carries over half the top wall's force), then at 0.5 until the
    spanning bed carries `jam_force` at two checks running (100 cycles apart), then stops; the
    bed relaxes for two time units and is returned at rest.

    jam_force = 1e-3 k0 r_large per large-disc column of the box (each column's contacts
    compressed by about 0.1 % of a radius): well above the drag of discs pushed ahead of the
    wall, far below the loads of the cells.

    Returns:
        (x (N, 2), r (N,), box (x0, x1, y0, y1)) with the box's top at the wall's final height.
    """
    from .run import Simulation

    rl, rs = spec.radii(mass_ratio)
    box = spec.box(mass_ratio)
    x0, x1, y0, y1 = box
    sizes = [(rl, spec.n_large), (rs, spec.n_small)] if rs < rl else [
        (rl, spec.n_large + spec.n_small)]
    x, r = place_discs(sizes, (x0 + 0.01, x1 - 0.01, y0 + 0.01, y1 - 0.01), spec.seed)
    scene = _scene(x, r, box, kn=K0, friction=spec.friction, dt=None, frac=0.1,
                   loading=[LoadStep(0, "top", (0.0, -5.0))], velocity_cap=0.0)
    scene.breakage = Breakage(enabled=False)
    scene.sample_interval = 100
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


def run_cell(cell: Cell, bed, spec: BedSpec, cycles: int, travel: float) -> dict:
    """Run one cell from the consolidated `bed` (x, r, box); return its row (see run_map)."""
    from .run import Simulation

    x, r, box = bed
    kn = cell.stiffness * K0
    m = math.pi * np.asarray(r) ** 2 * DENSITY
    m_min = float(m.min())
    auto_dt = frac_step(m_min, K0, FRAC)
    dt = cell.f * auto_dt
    crit = critical_step(m_min, kn, 0.5)
    n_ramp = max(1, min(cycles, int(math.ceil(travel / (cell.wall_speed * dt)))))
    loading = [LoadStep(0, "top", (0.0, -cell.wall_speed))]
    if n_ramp < cycles:
        loading.append(LoadStep(n_ramp, "top", (0.0, 0.0)))
    opts = {"check_step": False} if cell.engine == "ball" else {}
    scene = _scene(x, r, box, kn=kn, friction=spec.friction, dt=dt, loading=loading,
                   velocity_cap=spec.velocity_cap, platen=cell.mode, engine=cell.engine,
                   engine_options=opts)
    row = {
        "engine": cell.engine, "mode": cell.mode, "f": cell.f, "stiffness": cell.stiffness,
        "kn": kn, "mass_ratio": cell.mass_ratio, "wall_speed": cell.wall_speed,
        "n_discs": len(r), "r_small": float(np.min(r)), "r_large": float(np.max(r)),
        "dt": dt, "auto_dt": auto_dt, "critical_dt": crit, "dt_over_critical": dt / crit,
        "refused_at_build": bool(cell.engine == "ball" and dt > crit),
        "cycles": cycles, "ramp_cycles": n_ramp,
        "travel": min(travel, cell.wall_speed * dt * n_ramp),
    }
    t0 = time.perf_counter()
    sim = None
    try:
        sim = Simulation(scene)
        sim.run(cycles)
        warnings = list(getattr(sim.engine, "warnings", []))
        outcome, message = ("flagged", warnings[0]) if warnings else ("physical", "")
    except SimulationError as exc:
        outcome, message = exc.kind, str(exc)
    except (SceneError, FloatingPointError, ValueError) as exc:
        outcome, message = "error", f"{type(exc).__name__}: {exc}"
    row["seconds"] = time.perf_counter() - t0
    row["outcome"] = outcome
    row["stopped_at"] = sim.cycle if sim is not None and outcome not in ("physical",
                                                                         "flagged") else ""
    settings = sim.engine.settings() if sim is not None else {}
    flagged = settings.get("unphysical_since_cycle")
    row["flagged_at"] = "" if flagged is None else int(flagged)
    rows = sim.rows if sim is not None else []
    row["peak_top_force"] = max((rw["top_force"] for rw in rows), default=0.0)
    row["max_overlap"] = max((rw["max_overlap"] for rw in rows), default=0.0)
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


COLUMNS = ("engine", "mode", "f", "stiffness", "kn", "mass_ratio", "wall_speed", "n_discs",
           "r_small", "r_large", "dt", "auto_dt", "critical_dt", "dt_over_critical",
           "refused_at_build", "cycles", "ramp_cycles", "travel", "outcome", "stopped_at",
           "flagged_at", "seconds", "peak_top_force", "max_overlap", "message")

UNITS = {"f": "dt / FRAC-0.2 rule", "stiffness": "kn / 1.5e9", "kn": "force/length",
         "wall_speed": "length/time", "r_small": "length", "r_large": "length", "dt": "time",
         "auto_dt": "time", "critical_dt": "time", "travel": "length", "stopped_at": "cycle",
         "flagged_at": "cycle", "seconds": "s (wall clock)", "peak_top_force": "force",
         "max_overlap": "of the smaller radius"}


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


def read_csv(path: str | Path) -> list[dict]:
    """Rows written by write_csv, with numbers as floats."""
    with Path(path).open() as fh:
        lines = [ln for ln in fh if not ln.startswith("#")]
    out = []
    for row in csv.DictReader(lines):
        for k in ("f", "stiffness", "kn", "mass_ratio", "wall_speed", "dt", "auto_dt",
                  "critical_dt", "dt_over_critical", "travel", "seconds", "peak_top_force",
                  "max_overlap"):
            row[k] = float(row[k])
        for k in ("n_discs", "cycles", "ramp_cycles"):
            row[k] = int(row[k])
        row["refused_at_build"] = row["refused_at_build"] == "True"
        out.append(row)
    return out


def _fmt(v: float) -> str:
    return f"{v:g}"


def plot_map(rows: Sequence[dict], path: str | Path) -> Path:
    """Draw the map: one panel per (loading mode, mass ratio, wall speed), timestep multiple
    across and stiffness up, each cell coloured by its outcome and labelled with the cycle at
    which it stopped (or was flagged); cells the ball engine's build-time check would refuse
    are hatched."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure
    from matplotlib.patches import Patch, Rectangle

    rows = list(rows)
    engine = rows[0]["engine"]
    modes = list(dict.fromkeys(r["mode"] for r in rows))
    mrs = sorted({r["mass_ratio"] for r in rows}, reverse=True)
    speeds = sorted({r["wall_speed"] for r in rows})
    fs = sorted({r["f"] for r in rows})
    ss = sorted({r["stiffness"] for r in rows})
    ncol = len(modes) * len(speeds)
    nrow = len(mrs)
    pw, ph = 0.55 * len(fs) + 0.6, 0.42 * len(ss) + 0.7
    fig = Figure(figsize=(ncol * pw + 1.6, nrow * ph + 2.4), dpi=110)
    FigureCanvasAgg(fig)
    gs = fig.add_gridspec(nrow, ncol, left=1.1 / (ncol * pw + 1.6), right=0.99,
                          top=1 - 0.75 / (nrow * ph + 2.4), bottom=1.6 / (nrow * ph + 2.4),
                          wspace=0.12, hspace=0.35)
    index = {(r["mode"], r["mass_ratio"], r["wall_speed"], r["f"], r["stiffness"]): r
             for r in rows}
    seen = set()
    for i, mr in enumerate(mrs):
        for j, (mode, v) in enumerate(itertools.product(modes, speeds)):
            ax = fig.add_subplot(gs[i, j])
            for a, fv in enumerate(fs):
                for b, sv in enumerate(ss):
                    r = index.get((mode, mr, v, fv, sv))
                    if r is None:
                        continue
                    out = r["outcome"]
                    seen.add(out)
                    ax.add_patch(Rectangle((a, b), 1, 1, facecolor=COLOURS.get(out, "white"),
                                           edgecolor="white", linewidth=1.0,
                                           hatch="///" if r["refused_at_build"] else None))
                    at = r["stopped_at"] if out not in ("physical", "flagged") else (
                        r["flagged_at"] if out == "flagged" else "")
                    if at not in ("", None):
                        at = int(at)
                        txt = f"{at / 1000:.1f}k" if at >= 1000 else str(at)
                        ax.text(a + 0.5, b + 0.5, txt, ha="center", va="center", fontsize=6,
                                color="white" if out in ("nan", "energy", "escape", "overlap")
                                else "black")
            ax.set_xlim(0, len(fs))
            ax.set_ylim(0, len(ss))
            ax.set_xticks(np.arange(len(fs)) + 0.5)
            ax.set_yticks(np.arange(len(ss)) + 0.5)
            ax.tick_params(length=0, labelsize=7)
            ax.set_xticklabels([_fmt(x) for x in fs] if i == nrow - 1 else [])
            ax.set_yticklabels([_fmt(y) for y in ss] if j == 0 else [])
            if i == 0:
                title = f"wall {_fmt(v)} length/time"
                if len(modes) > 1:
                    title = f"{mode}\n" + title
                ax.set_title(title, fontsize=8)
            if j == 0:
                rl = rows[0]["r_large"]
                ax.set_ylabel(f"m_s/m_l = {_fmt(mr)}\n(r {rl * math.sqrt(mr):.3g} / "
                              f"{rl:g})\nstiffness x 1.5e9", fontsize=7)
            if i == nrow - 1:
                ax.set_xlabel("timestep f (x FRAC 0.2 rule)", fontsize=7)
    handles = [Patch(facecolor=COLOURS[k], label=f"{k}: {OUTCOMES[k]}")
               for k in OUTCOMES if k in seen]
    handles += [Patch(facecolor=COLOURS["error"], label=f"error: {o}")
                for o in sorted(seen - set(OUTCOMES))]
    if engine == "ball":
        handles.append(Patch(facecolor="white", edgecolor="black", hatch="///",
                             label="above the ball engine's stable step (refused at build "
                                   "unless check_step = false)"))
    fig.legend(handles=handles, loc="lower center", ncol=2, fontsize=7, frameon=False)
    r0 = rows[0]
    fig.suptitle(f"{engine}: stability map, {r0['n_discs']} discs, {r0['cycles']} cycles, "
                 f"wall in by {r0['travel']:g} then held; numbers: cycle stopped (flagged)",
                 fontsize=9)
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path)
    return path


def _parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog="crushbed stability",
        description="Map where each engine stays physical over timestep multiple, contact "
                    "stiffness, mass ratio and wall speed; writes stability_<engine>.png/.csv.")
    p.add_argument("--engine", choices=ENGINES + ("all",), default="all")
    p.add_argument("--out", type=Path, default=Path("docs/figures"), help="output folder")
    p.add_argument("--smoke", action="store_true", help="a tiny grid (CI)")
    p.add_argument("--processes", type=int, default=None, help="worker processes (all cores)")
    p.add_argument("--cycles", type=int, default=None, help="cycles per cell (3000; smoke 600)")
    p.add_argument("--friction", type=float, default=BedSpec.friction)
    p.add_argument("--velocity-cap", type=float, default=BedSpec.velocity_cap)
    p.add_argument("--suffix", default="", help="appended to the file names")
    return p


def main(argv: list[str] | None = None) -> int:
    args = _parser().parse_args(argv)
    axes = SMOKE_AXES if args.smoke else AXES
    cycles = args.cycles or (600 if args.smoke else 3000)
    spec = BedSpec(friction=args.friction, velocity_cap=args.velocity_cap)
    engines = ENGINES if args.engine == "all" else (args.engine,)
    for engine in engines:
        t0 = time.perf_counter()
        rows = run_map(engine, **axes, cycles=cycles, processes=args.processes, spec=spec,
                       progress=sys.stderr.isatty())
        name = f"stability_{engine}{args.suffix}"
        write_csv(rows, args.out / f"{name}.csv")
        plot_map(rows, args.out / f"{name}.png")
        counts = {}
        for r in rows:
            counts[r["outcome"]] = counts.get(r["outcome"], 0) + 1
        print(f"{engine}: {len(rows)} cells in {time.perf_counter() - t0:.1f} s: "
              + ", ".join(f"{k} {v}" for k, v in counts.items())
              + f"; {args.out / name}.png/.csv")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
