"""What every study of the thesis's Chapter 5 shares: one consolidated bed per packing, branches
from it, snapshots of the bed along the way, and tables of means and spreads over packings.

The thesis's procedure (5.3): "The bed was then consolidated by bringing down the top wall ...
At this point the program was stopped and the state of the bed was saved for future use. This
was before the stress levels within the bed had built up enough to cause breakage." Every
study here does the same per seed: `consolidate` runs the standard scene (low friction, no
breakage) to the branch cycle and writes a checkpoint; each `Branch` continues it with its own
settings (friction, criterion, velocity cap, ...) to the same wall displacement.

The branch cycle is 12,000, not the 19K of Fig. 5.2: the high-friction bed carries 1e9 from
about 16K cycles (5.3: "~4000 cycles sooner"), so a branch at 19K could not show that. At 12K
the wall has come down 49 units of 250 and the bed still carries only the drag of the global
damping (top-wall force below 1e8 for every seed): nothing is loaded in either friction yet.
"""

from __future__ import annotations

import functools
import math
import tempfile
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from crushbed.engines import ENGINES
from crushbed.errors import SimulationError
from crushbed.model import Scene
from crushbed.scenes.scene import load_scene
from crushbed.sim.operations import Writer
from crushbed.sim.simulation import Simulation
from crushbed.sim.triggers import Cycles
from crushbed.sim.writers import Snapshot, Snapshots

#: Thesis 5.3: friction 0.05 (low) and 1.0 (high), discs and walls alike.
LOW = {"materials.disc.friction": 0.05, "materials.wall.friction": 0.05}
#: High friction. With BALL's explicit dashpots the ball engine needed 2 steps a cycle here (at
#: FRAC 0.2 a small disc with 4 or more stuck contacts spun unstably and the force came out 3x
#: low); its implicit dashpots hold at the thesis's step (docs/stability.md, "Implicit contact
#: dashpots"), so high friction runs at the scene's step like low friction.
HIGH = {"materials.disc.friction": 1.0, "materials.wall.friction": 1.0}


@dataclass(frozen=True)
class Plan:
    """How far a study runs, in cycles of the standard scene's step.

    Attributes:
        branch: cycle of the consolidated checkpoint the branches start from.
        end: last cycle (23,000: the thesis's figures of the bed at 23K).
        name: "full" or "smoke".
    """

    branch: int = 12_000
    end: int = 23_000
    name: str = "full"

    def scaled(self, cycle: float) -> int:
        """A cycle of the full plan mapped onto this one (same fraction of the way from the
        branch to the end), rounded to the sample interval of 100."""
        full = Plan()
        frac = (cycle - full.branch) / (full.end - full.branch)
        return int(round((self.branch + frac * (self.end - self.branch)) / 100.0) * 100)


FULL = Plan()
#: A few hundred cycles: every code path, no physics (nothing loads or breaks). What CI runs.
SMOKE = Plan(branch=400, end=1000, name="smoke")


def ending_at(plan: Plan, end: int) -> Plan:
    """`plan`, run on to `end` for a study that needs more cycles (the smoke plan as it is)."""
    return plan if plan.name == "smoke" else Plan(branch=plan.branch, end=end)


@dataclass(frozen=True)
class Branch:
    """One variant continued from the consolidated bed: a label and scene overrides."""

    name: str
    overrides: Mapping = field(default_factory=dict)


@dataclass
class BranchResult:
    """One branch of one seed. A run stopped by a detector keeps what it did (`status`)."""

    branch: str
    seed: int
    engine: str
    history: dict
    events: list
    snapshots: dict[int, Snapshot]
    status: str
    seconds: float
    top: int
    criterion: str
    #: the scene's size cut-off (discs below it never break; Sec. 4.2.3)
    min_diameter: float = 0.0

    @property
    def ok(self) -> bool:
        return self.status == "completed"

    @property
    def last(self) -> Snapshot:
        return self.snapshots[max(self.snapshots)]


#: scene overrides every run of the running study takes before its own (`crushbed study NAME
#: --set KEY=VALUE`: the contact law, rolling resistance, ...); set around each task by
#: with_physics, in whatever process runs it
_PHYSICS: dict = {}


def with_physics(task: Callable, physics: Mapping, args: tuple):
    """`task(args)` with `physics` as the overrides of every scene it loads (scene())."""
    _PHYSICS.clear()
    _PHYSICS.update(physics)
    try:
        return task(args)
    finally:
        _PHYSICS.clear()


def scene(seed: int, engine: str, overrides: Mapping | None = None, name: str = "standard"):
    """The standard scene for one packing, with the study's overrides (after the physics the
    study was asked to run on, with_physics). Its platen.mode "auto" loads each engine
    physically: the kinematic wall on ball, the spring platen on pymunk."""
    return load_scene(name, {"scene.seed": seed, "scene.engine": engine, **_PHYSICS,
                             **(overrides or {})})


def consolidate(seed: int, engine: str, plan: Plan, folder: Path,
                overrides: Mapping | None = None) -> tuple[Path, Snapshot]:
    """Run the standard scene at low friction without breakage to `plan.branch`, write the
    checkpoint into `folder` and return its path and the bed there (thesis 5.3, Fig. 5.2)."""
    sim = Simulation(scene(seed, engine, {**LOW, "breakage.enabled": False, **(overrides or {})}))
    sim.run(plan.branch)
    path = sim.save_checkpoint(Path(folder) / f"consolidated_{seed}")
    return path, sim.snapshot()


def run_branch(checkpoint: Path, seed: int, engine: str, branch: Branch, end: int,
               snapshots: Sequence[int] = (),
               writers: Sequence[Callable[[Scene], Writer]] = ()) -> BranchResult:
    """Continue the consolidated bed with `branch`'s settings to cycle `end`, recording the bed
    and its contacts at each cycle of `snapshots`; the last cycle reached (`end`, or where a
    check stopped the run) is always recorded. `writers` make writers for the branch's scene,
    attached to the run too (a per-cycle trace, say).

    The history has a row at every sample and also at each snapshot cycle and each cycle of the
    writers' triggers (the cycles the studies' tables were measured with)."""
    sc = scene(seed, engine, {**LOW, **branch.overrides})
    # The checkpoint keeps the consolidation's strengths (3.0e7 each); a branch with its own
    # strength model (another criterion's units, Weibull) draws every disc's strength anew.
    sim = Simulation.from_checkpoint(checkpoint, sc, engine=engine, redraw_strengths=True)
    snaps = Snapshots(sc, Cycles({c for c in snapshots if sim.cycle < c <= end} | {end}))
    extra = [make(sc) for make in writers]
    sim.operations.writers += [snaps, *extra]
    history = sim.history_writer
    for op in (snaps, *extra):
        history.trigger = history.trigger | op.trigger
    status = "completed"
    started = time.perf_counter()
    try:
        sim.run(end - sim.cycle)
    except SimulationError as exc:
        status = f"stopped at cycle {sim.cycle} ({exc.kind})"
    if not snaps.snapshots or snaps.snapshots[-1].cycle != sim.cycle:
        snaps.snapshots.append(sim.snapshot())
    return BranchResult(branch.name, seed, sim.engine.name, sim.history(), list(sim.events),
                        {s.cycle: s for s in snaps.snapshots}, status,
                        time.perf_counter() - started, sc.wall_index(sc.top_wall),
                        sc.breakage.criterion, sc.breakage.min_diameter)


def run_seed(seed: int, engine: str, plan: Plan, branches: Sequence[Branch],
             snapshots: Sequence[int] = (), keep_consolidated: bool = True,
             consolidation: Mapping | None = None) -> dict:
    """Consolidate one packing once and run every branch from it. Returns
    {"seed", "consolidated": Snapshot, "branches": {name: BranchResult}}."""
    with tempfile.TemporaryDirectory(prefix="crushbed-study-") as tmp:
        ckpt, snap = consolidate(seed, engine, plan, Path(tmp), consolidation)
        out = {b.name: run_branch(ckpt, seed, engine, b, plan.end, snapshots) for b in branches}
    return {"seed": seed, "engine": engine, "consolidated": snap if keep_consolidated else None,
            "branches": out}


# --------------------------------------------------------------- tables over seeds
def finite(values: Sequence[float]) -> np.ndarray:
    v = np.asarray(list(values), float)
    return v[np.isfinite(v)]


def spread(values: Sequence[float], kind: str = "plain") -> str:
    """'mean ± sd (min-max), n' for a quantity over seeds; kind "cycles" prints thousands of
    cycles, "force" a geometric mean with its range, "percent" a share as %."""
    from crushbed.analysis.ensemble import geo_stats, stats

    v = finite(values)  # infinities count as missing too
    n_all = len(list(values))
    if len(v) == 0:
        return "-"
    miss = "" if len(v) == n_all else f", {n_all - len(v)} of {n_all} missing"
    if kind == "force":
        g = geo_stats(v)
        if g["n"] == 0:
            return "-"
        return f"{g['mean']:.2g} ({g['min']:.2g}-{g['max']:.2g}){miss}"
    unit = {"cycles": 1e-3, "percent": 100.0}.get(kind, 1.0)
    s = stats(v * unit)
    m, sd, lo, hi = s["mean"], s["std"], s["min"], s["max"]
    if kind == "cycles":
        return f"{m:.2f}K ± {sd:.2f}K ({lo:.2f}-{hi:.2f}K){miss}"
    if kind == "percent":
        return f"{m:.0f} % ± {sd:.0f} % ({lo:.0f}-{hi:.0f} %){miss}"
    if kind == "count":
        return f"{m:.1f} ± {sd:.1f} ({lo:.0f}-{hi:.0f}){miss}"
    return f"{m:.3g} ± {sd:.2g} ({lo:.3g}-{hi:.3g}){miss}"


def share(flags: Sequence[bool]) -> float:
    f = [bool(x) for x in flags]
    return sum(f) / len(f) if f else float("nan")


@dataclass
class Finding:
    """One row of a study's table (docs/studies.md): what the thesis found, what crushbed
    measures over seeds, and whether that reproduces it (decided by `verdict`, a rule stated in
    `rule`)."""

    claim: str
    thesis: str
    result: str
    verdict: str
    rule: str


def table(findings: Sequence[Finding], seeds: int, engine: str) -> str:
    # the standard scene's platen.mode "auto": each engine's own loading
    mode = "spring platen" if ENGINES[engine].loading[0] == "spring" else "kinematic wall"
    head = (f"| thesis finding | thesis | crushbed ({engine}, {mode}, {seeds} seeds: mean ± sd "
            "(range)) | reproduced? | rule |")
    lines = [head, "|---|---|---|---|---|"]
    for f in findings:
        lines.append(f"| {f.claim} | {f.thesis} | {f.result} | {f.verdict} | {f.rule} |")
    return "\n".join(lines)


def verdict(ok_share: float, strong: float = 0.8, unit: str = "seeds") -> str:
    """'yes' when the finding holds in at least `strong` of the seeds, 'partly' when in more
    than half, 'no' otherwise."""
    if not math.isfinite(ok_share):
        return "-"
    if ok_share >= strong:
        return f"yes ({100 * ok_share:.0f} % of {unit})"
    if ok_share > 0.5:
        return f"partly ({100 * ok_share:.0f} % of {unit})"
    return f"no ({100 * ok_share:.0f} % of {unit})"


def collect(results: Sequence[dict], branch: str, fn: Callable[[BranchResult], float]
            ) -> list[float]:
    """fn applied to one branch of every seed (NaN where it raises on missing data)."""
    out = []
    for res in results:
        b = res["branches"][branch]
        try:
            out.append(float(fn(b)))
        except (KeyError, IndexError, ValueError):
            out.append(float("nan"))
    return out


def statuses(results: Sequence[dict]) -> list[str]:
    """The branches that did not complete, as 'branch seed N: status'."""
    return [f"{name} seed {res['seed']}: {b.status}" for res in results
            for name, b in res["branches"].items() if not b.ok]


# --------------------------------------------------------------- running a study
def run_study(task: Callable, seeds: Sequence[int], engine: str, plan: Plan,
              workers: int | None = None, scheduler: str | None = None,
              progress: bool = False, physics: Mapping | None = None) -> list[dict]:
    """`task((seed, engine, plan))` for every seed, on local cores or a Dask cluster
    (crushbed.analysis.ensemble), every scene with the overrides `physics` (with_physics).
    Each seed is one packing; nothing else differs."""
    from crushbed.analysis import ensemble

    if physics:
        task = functools.partial(with_physics, task, dict(physics))
    return ensemble.run_many(task, [(int(s), engine, plan) for s in seeds], workers=workers,
                             scheduler=scheduler, progress=progress)


def write_outputs(out: Path, title: str, findings: Sequence[Finding], seeds: int, engine: str,
                  per_seed: Sequence[Mapping], notes: Sequence[str] = ()) -> Path:
    """table.md (the study's table, with the runs that stopped) and per_seed.csv."""
    out.mkdir(parents=True, exist_ok=True)
    text = [f"### {title}", "", table(findings, seeds, engine), ""]
    text += [f"- {n}" for n in notes]
    (out / "table.md").write_text("\n".join(text) + "\n")
    if per_seed:
        cols = list(per_seed[0])
        lines = [",".join(cols)]
        for row in per_seed:
            lines.append(",".join(_csv(row.get(c)) for c in cols))
        (out / "per_seed.csv").write_text("\n".join(lines) + "\n")
    return out / "table.md"


def _csv(v) -> str:
    if isinstance(v, float):
        return f"{v:.6g}"
    return str(v)


# --------------------------------------------------------------- what every branch reports
#: Thesis 5.3: forces "build up to significant levels (greater than 1.0 x 10^9)".
SIGNIFICANT = 1e9
#: "Near the walls" (5.4): centre within one diameter of the largest original disc (42) of a
#: wall, as crushbed compare counts it.
NEAR = 42.0


def summary(b: BranchResult, plan: Plan) -> dict:
    """The quantities the thesis reads off each run (Figs. 5.3-5.6, 5.8-5.11), in one dict.

    Forces and counts at cycles the run did not reach are NaN. `at_wall` is the share of
    breaks whose disc touched a wall (rim within 10 % of its radius), `at_wall_discs` the same
    share among all discs of the last bed: the share a break would have if where it happens
    did not matter. `near_wall` and `near_wall_discs` are the same with the centre within
    `NEAR` of a wall."""
    from crushbed.analysis import measures

    h = b.history
    c, f = h["cycle"], h["top_force"]
    n0 = h["n_discs"][0]
    past = (c > plan.branch)
    drops = measures.force_drops(f[past], floor=SIGNIFICANT)
    last = b.last
    gaps = measures.break_positions(b.events, h, last.walls, b.top)
    discs_gaps = measures.wall_gaps(last.x, last.r, last.walls)
    centre = (gaps + 1) * np.array([e["r"] for e in b.events])  # centre to nearest wall
    reached = c[-1] >= plan.end
    return {
        "load_1e8": measures.load_cycle(c[past], f[past], 1e8),
        "load_1e9": measures.load_cycle(c[past], f[past], SIGNIFICANT),
        "force_22k": measures.value_at(c, f, plan.scaled(22_000)),
        "force_23k": measures.value_at(c, f, plan.end),
        "peak": float(f[past].max()) if past.any() else float("nan"),
        "first_break": min((e["cycle"] for e in b.events), default=float("nan")),
        "n_breaks": len(b.events) if reached else float("nan"),
        "n_discs_end": float(h["n_discs"][-1]) if reached else float("nan"),
        "discs_added": float(h["n_discs"][-1] - n0) if reached else float("nan"),
        "max_drop": float(drops.max()) if len(drops) else 0.0,
        "n_drops_25": int(np.sum(drops > 0.25)),
        "at_wall": float(np.mean(gaps <= measures.AT_WALL)) if len(gaps) else float("nan"),
        "at_wall_discs": float(np.mean(discs_gaps <= measures.AT_WALL)),
        "near_wall": float(np.mean(centre <= NEAR)) if len(gaps) else float("nan"),
        "near_wall_discs": float(np.mean((discs_gaps + 1) * last.r <= NEAR)),
        "status": b.status,
    }


def initial_bed(seed: int, engine: str) -> Snapshot:
    """The bed as placed, before any cycle (thesis Fig. 5.1)."""
    return Simulation(scene(seed, engine, LOW)).snapshot()


def crop(history: Mapping[str, np.ndarray], start: float) -> dict:
    """The history rows from cycle `start` on (the figures' window, as the thesis's start at
    16K-20K cycles)."""
    keep = np.asarray(history["cycle"]) >= start
    return {k: np.asarray(v)[keep] for k, v in history.items()}


def run_and_write(study, seeds: Sequence[int], out: Path, engine: str = "ball",
                  plan: Plan = FULL, figures: bool = True, workers: int | None = None,
                  scheduler: str | None = None, progress: bool = True,
                  physics: Mapping | None = None) -> dict:
    """Run `study` (a module with TITLE, task, findings, per_seed, figures, and optionally
    notes(results, plan, engine) -> lines for the table) over `seeds` (`crushbed study NAME`):
    the study table into OUT/table.md, per-seed numbers into OUT/per_seed.csv, the figures of
    the first seed into OUT (unless not `figures`). `physics`: scene overrides every run
    takes (run_study).

    Returns:
        {"table": OUT/table.md, "per_seed": OUT/per_seed.csv, "figures": the figure paths,
        "seconds": wall seconds of the runs}.

    Raises:
        what run_study raises: EnsembleError (seeds that failed), ConnectionError,
        ImportError (a Dask scheduler without Dask), ValueError.
    """
    name = study.__name__.rsplit(".", 1)[-1]
    seeds = list(seeds)
    if not seeds:
        raise ValueError(f"study {name}: no seeds to run")
    started = time.perf_counter()
    results = run_study(study.task, seeds, engine, plan, workers=workers, scheduler=scheduler,
                        progress=progress, physics=physics)
    seconds = time.perf_counter() - started
    notes = [f"run stopped by a detector: {s}" for s in statuses(results)]
    if hasattr(study, "notes"):  # what the study itself must say (e.g. its calibration)
        notes += study.notes(results, plan, engine)
    keys = [f"{k}={v}" for k, v in (physics or {}).items()]
    sets = "".join(f" --set {kv}" for kv in keys)
    if keys:
        notes.append(f"every scene with {', '.join(keys)}")
    notes.append(f"{len(seeds)} seeds ({seeds[0]}-{seeds[-1]}), {plan.name} size, "
                 f"{seconds:.0f} s; reproduce: crushbed study {name} --seeds {len(seeds)}"
                 + (f" --engine {engine}" if engine != "ball" else "") + sets)
    path = write_outputs(out, study.TITLE, study.findings(results, plan), len(seeds),
                         engine, study.per_seed(results, plan), notes)
    figs = with_physics(lambda a: study.figures(*a), physics or {}, (results, plan, out)) \
        if figures else []
    return {"table": path, "per_seed": out / "per_seed.csv", "figures": figs,
            "seconds": seconds}
