"""Engine cross-checks: how far each configuration is from a reference solution, and its cost.

    crushbed compare standard --out docs/compare --seeds 3     # the full sweep and charts
    crushbed compare standard --smoke                          # two configurations, one seed

One scene is run on several engine configurations (engine, timestep, solver settings, loading
mode), each over several seeds (packings), to the same simulated time. Each is compared with
the reference solution of its loading mode: the ball engine at a timestep small enough that
halving it changes the results by less than the seed-to-seed spread (the table's convergence
rows show it).
Trajectories of a granular bed are chaotic, so the metrics compare statistics over seeds, not
single runs:

- `force`: the top-wall force against wall displacement before the first break, as the
  geometric mean over seeds at each displacement, on the displacements where the reference's
  mean force is above 1e8 (the loaded phase; below it the force is the global damping's drag)
  and before either's mean first break; the error is the RMS of log10(F / F_ref), in decades.
- `first_break`: the wall displacement at the first break, mean over seeds; relative error.
- `discs`: the number of discs against displacement from the reference's first break to the end,
  mean over seeds; mean |n - n_ref| / n_ref.
- `force_distribution`: contact normal forces at a snapshot cycle (default 20,000), each divided
  by its run's mean, pooled over seeds; the two-sample Kolmogorov-Smirnov distance.
- `near_walls`: the fraction of breaks whose disc centre is within one largest original
  diameter of a wall; absolute difference.

Cost: wall-clock seconds of Simulation.run per simulated second and per cycle, median over
seeds, measured in the same process for every configuration.
"""

from __future__ import annotations

import csv
import json
import math
import time
import warnings
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from crushbed.engines import ENGINES
from crushbed.errors import SimulationError
from crushbed.scenes.scene import load_scene
from crushbed.sim.simulation import Simulation
from crushbed.sim.triggers import Cycles
from crushbed.sim.writers import Snapshots

METRICS = {
    "force": "RMS log10(F/F_ref) of the top-wall force before the first break, decades",
    "first_break": "relative error of the wall displacement at the first break",
    "discs": "mean relative error of the disc count after the reference's first break",
    "force_distribution": "KS distance of contact forces / mean at the snapshot",
    "near_walls": "difference in the fraction of breaks within one diameter of a wall",
}

# Reference: the ball engine at this many integration steps per cycle (FRAC 0.2 / substeps).
REFERENCE_SUBSTEPS = 4


@dataclass(frozen=True)
class Config:
    """One engine configuration: a name, and the scene overrides that make it."""

    name: str
    overrides: dict = field(default_factory=dict)

    @property
    def loading(self) -> str:
        """The platen mode it runs (the standard scene's "auto": the engine's own)."""
        mode = str(self.overrides.get("platen.mode", "auto"))
        return ENGINES[self.engine].loading[0] if mode == "auto" else mode

    @property
    def engine(self) -> str:
        return str(self.overrides.get("scene.engine", "ball"))


def reference(loading: str, substeps: int = REFERENCE_SUBSTEPS) -> Config:
    return Config(f"ball reference ({loading}, {substeps} steps/cycle)",
                  {"scene.engine": "ball", "platen.mode": loading,
                   "engine.ball.substeps": substeps})


def sweep() -> list[Config]:
    """The configurations the charts of docs/compare.md show."""
    out = []
    for loading in ("kinematic", "spring"):
        pm = {"scene.engine": "pymunk", "platen.mode": loading}
        out += [
            Config(f"ball FRAC 0.2 ({loading})", {"scene.engine": "ball", "platen.mode": loading}),
            Config(f"ball FRAC 0.1 ({loading})", {"scene.engine": "ball", "platen.mode": loading,
                                                  "engine.ball.substeps": 2}),
            Config(f"ball FRAC 0.4 ({loading})", {"scene.engine": "ball", "platen.mode": loading,
                                                  "timestep.frac": 0.4,
                                                  "engine.ball.check_step": False}),
            Config(f"pymunk 1 step/cycle ({loading})", {**pm, "engine.pymunk.cycles_per_step": 1}),
            Config(f"pymunk 1 step/2 cycles ({loading})", dict(pm)),
            Config(f"pymunk 1 step/5 cycles ({loading})", {**pm,
                                                          "engine.pymunk.cycles_per_step": 5}),
        ]
        if loading == "spring":
            out += [
                Config("pymunk 5 iterations (spring)", {**pm, "engine.pymunk.iterations": 5}),
                Config("pymunk 20 iterations (spring)", {**pm, "engine.pymunk.iterations": 20}),
                Config("pymunk fast bias (spring)", {**pm,
                                                     "engine.pymunk.collision_bias": 0.7**60}),
                Config("pymunk slow bias (spring)", {**pm,
                                                     "engine.pymunk.collision_bias": 0.97**60}),
                Config("pymunk slop 0.005 (spring)", {**pm,
                                                      "engine.pymunk.collision_slop": 0.005}),
            ]
    return out


@dataclass
class RunResult:
    """What one configuration did on one seed, on the wall-displacement axis. status:
    "completed", or "stopped" at cycle `cycles` by the detector `stopped_by`."""

    config: str
    seed: int
    status: str
    disp: np.ndarray
    force: np.ndarray
    n_discs: np.ndarray
    first_break: float
    near_walls: float
    n_breaks: int
    contact_forces: np.ndarray
    seconds: float
    sim_time: float
    cycles: int
    stopped_by: str = ""  # the detector's kind (crushbed.sim.checks.KINDS) when stopped


def run_one(scene_name: str, cfg: Config, seed: int, end_time: float, snapshot_time: float,
            base_dt: float) -> RunResult:
    """Run `cfg` on one seed to `end_time` (simulated), with a contact snapshot. `base_dt` is
    the scene's own cycle length, which the triggers' intervals are counted in."""
    sim = at_the_same_times(scene_name, {"scene.seed": seed, **cfg.overrides}, base_dt)
    scene = sim.scene
    n_end = whole_stretches(end_time, sim)
    n_snap = whole_stretches(snapshot_time, sim)
    status, stopped_by = "completed", ""
    forces = np.zeros(0)
    snap = Snapshots(scene, Cycles([n_snap]))
    sim.operations.writers.append(snap)
    t = time.perf_counter()
    try:
        sim.run(n_end)
    except SimulationError as exc:
        status, stopped_by = "stopped", exc.kind
    seconds = time.perf_counter() - t
    if snap.snapshots:
        c = snap.snapshots[0].contacts
        forces = c.fn[c.unique()]
        forces = forces[forces > 0]
    h = sim.history()
    disp = h["top_wall_y"][0] - h["top_wall_y"]
    first = float(disp[np.argmax(h["n_discs"] > h["n_discs"][0])]) if np.any(
        h["n_discs"] > h["n_discs"][0]) else float("nan")
    near, n_breaks = _near_walls(sim, h)
    return RunResult(cfg.name, seed, status, disp, h["top_force"], h["n_discs"], first, near,
                     n_breaks, forces / forces.mean() if len(forces) else forces, seconds,
                     sim.time, sim.cycle, stopped_by)


def at_the_same_times(scene_name: str, overrides: dict, base_dt: float) -> Simulation:
    """A Simulation of `scene_name` with `overrides` whose samples and breakage checks come at
    the times they come at the cycle length `base_dt`: a run whose cycle is shorter (stiffer
    contacts, a finer step) gets proportionally longer intervals."""
    sim = Simulation(load_scene(scene_name, overrides))
    if math.isclose(sim.engine.dt, base_dt, rel_tol=1e-9):
        return sim
    ratio = base_dt / sim.engine.dt
    return Simulation(load_scene(scene_name, {
        **overrides,
        "scene.sample_interval": max(1, round(sim.scene.sample_interval * ratio)),
        "breakage.interval": max(1, round(sim.scene.breakage.interval * ratio)),
    }))


def whole_stretches(end_time: float, sim: Simulation) -> int:
    """The cycles nearest `end_time` (simulated) that are whole samples and whole pymunk
    steps (at least one of each)."""
    k = math.lcm(sim.engine.cycles_per_step, sim.scene.sample_interval)
    return max(k, int(round(round(end_time / sim.engine.dt) / k)) * k)


def _near_walls(sim: Simulation, h: dict) -> tuple[float, int]:
    """Fraction of breaks within one largest original diameter of a wall (the top wall where it
    was at the break)."""
    if not sim.events:
        return float("nan"), 0
    reach = 2.0 * float(sim.scene.bed.r.max())
    walls = sim.scene.walls
    top = sim.scene.wall_index(sim.scene.top_wall)
    near = 0
    for e in sim.events:
        p = np.array([e["x"], e["y"]])
        dmin = np.inf
        for k, w in enumerate(walls):
            p0 = w.point.copy()
            if k == top:
                p0[1] = np.interp(e["cycle"], h["cycle"], h["top_wall_y"])
            dmin = min(dmin, abs(float((p - p0) @ w.normal)))
        near += dmin <= reach
    return near / len(sim.events), len(sim.events)


# ----------------------------------------------------------------------------- statistics
def ks_distance(a: np.ndarray, b: np.ndarray) -> float:
    """Two-sample Kolmogorov-Smirnov statistic: the largest gap between the two ECDFs."""
    a, b = np.sort(np.asarray(a, float)), np.sort(np.asarray(b, float))
    if not len(a) or not len(b):
        return float("nan")
    grid = np.concatenate([a, b])
    fa = np.searchsorted(a, grid, side="right") / len(a)
    fb = np.searchsorted(b, grid, side="right") / len(b)
    return float(np.max(np.abs(fa - fb)))


def _mean_curve(runs: list[RunResult], grid: np.ndarray, attr: str, log: bool) -> np.ndarray:
    curves = []
    for r in runs:
        y = getattr(r, attr).astype(float)
        order = np.argsort(r.disp, kind="stable")
        d, y = r.disp[order], y[order]
        if log:
            y = np.log10(np.clip(y, 1.0, None))
        curves.append(np.interp(grid, d, y, left=np.nan, right=np.nan))
    return np.nanmean(np.array(curves), axis=0)


def metrics(runs: list[RunResult], ref: list[RunResult], force_floor: float = 1e8) -> dict:
    """The five metrics of `runs` against `ref` (both lists over the same seeds)."""
    ok = [r for r in runs if r.status == "completed"]
    if not ok:
        return {m: float("nan") for m in METRICS}
    with np.errstate(all="ignore"), warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        return _metrics(ok, ref, force_floor)


def _metrics(ok: list[RunResult], ref: list[RunResult], force_floor: float) -> dict:
    fb = np.nanmean([r.first_break for r in ok])
    fb_ref = np.nanmean([r.first_break for r in ref])
    d_end = min(min(r.disp.max() for r in ok), min(r.disp.max() for r in ref))
    grid = np.linspace(0.0, d_end, 400)
    logf_ref = _mean_curve(ref, grid, "force", log=True)
    logf = _mean_curve(ok, grid, "force", log=True)
    loaded = logf_ref >= math.log10(force_floor)
    first = np.nanmin([fb, fb_ref])
    before = grid < first if np.isfinite(first) else np.ones_like(grid, dtype=bool)
    sel = loaded & before & np.isfinite(logf) & np.isfinite(logf_ref)
    force_err = float(np.sqrt(np.mean((logf[sel] - logf_ref[sel]) ** 2))) if sel.any() \
        else float("nan")
    after = grid >= fb_ref
    n_ref = _mean_curve(ref, grid, "n_discs", log=False)
    n = _mean_curve(ok, grid, "n_discs", log=False)
    sel_n = after & np.isfinite(n) & np.isfinite(n_ref)
    discs_err = float(np.mean(np.abs(n[sel_n] - n_ref[sel_n]) / n_ref[sel_n])) if sel_n.any() \
        else float("nan")
    pooled = np.concatenate([r.contact_forces for r in ok])
    pooled_ref = np.concatenate([r.contact_forces for r in ref])
    near = np.nanmean([r.near_walls for r in ok]) if any(r.n_breaks for r in ok) else np.nan
    near_ref = np.nanmean([r.near_walls for r in ref])
    return {
        "force": force_err,
        "first_break": float(abs(fb - fb_ref) / fb_ref) if np.isfinite(fb) else float("nan"),
        "discs": discs_err,
        "force_distribution": ks_distance(pooled, pooled_ref),
        "near_walls": float(abs(near - near_ref)),
    }


def cost(runs: list[RunResult]) -> dict:
    ok = [r for r in runs if r.sim_time > 0]
    return {
        "seconds_per_sim_second": float(np.median([r.seconds / r.sim_time for r in ok])),
        "seconds_per_cycle": float(np.median([r.seconds / max(r.cycles, 1) for r in ok])),
        "failed": sum(r.status != "completed" for r in runs),
        "status": seeds_status(runs),
    }


def seeds_status(runs: list[RunResult]) -> str:
    """What one configuration's runs did, as one statement over its seeds: completed on all
    of them; completed on some, and which seeds stopped where and why (the metrics are the
    completed seeds', `metrics`); or stopped on every one (no metrics)."""
    stops = [r for r in runs if r.status != "completed"]
    where = ", ".join(f"seed {r.seed} at cycle {r.cycles} ({r.stopped_by or 'stopped'})"
                      for r in stops)
    n, done = len(runs), len(runs) - len(stops)
    if not stops:
        return "completed on every seed" if n > 1 else f"completed (seed {runs[0].seed})"
    if not done:
        return f"stopped on every seed by a detector: {where}; no metrics"
    return (f"completed on {done} of {n} seeds, whose metrics these are; stopped by a "
            f"detector: {where}")


# ----------------------------------------------------------------------------- the study
def compare(scene_name: str = "standard", configs: list[Config] | None = None,
            seeds: list[int] | None = None, end_time: float | None = None,
            snapshot_time: float | None = None, convergence_steps: tuple[int, ...] = (1, 2, 4, 8),
            log=print) -> dict:
    """Run the sweep; returns {"rows": [...], "convergence": [...], "runs": {...}}."""
    seeds = seeds if seeds is not None else [0, 1, 2]
    configs = configs if configs is not None else sweep()
    base = load_scene(scene_name)
    dt0 = Simulation(base).engine.dt
    end_time = end_time if end_time is not None else base.cycles * dt0
    snapshot_time = snapshot_time if snapshot_time is not None else min(20000 * dt0, end_time)
    runs: dict[str, list[RunResult]] = {}
    for name in sorted({c.engine for c in configs} | {"ball"}):  # load kernels before timing
        Simulation(load_scene(scene_name, {"scene.engine": name})).run(
            2 * base.sample_interval)

    def do(cfg: Config) -> list[RunResult]:
        if cfg.name not in runs:
            runs[cfg.name] = [run_one(scene_name, cfg, s, end_time, snapshot_time, dt0)
                              for s in seeds]
            c = cost(runs[cfg.name])
            log(f"  {cfg.name:<44} {c['seconds_per_sim_second'] * 1e3:8.2f} ms/sim-s  "
                f"{c['status']}")
        return runs[cfg.name]

    conv = []
    loadings = sorted({c.loading for c in configs})
    for loading in loadings:
        steps = [s for s in convergence_steps]
        prev = None
        for k in steps:
            cur = do(reference(loading, k))
            if prev is not None:
                conv.append({"loading": loading, "substeps": f"{prev[0]} vs {k}",
                             **metrics(prev[1], cur)})
            prev = (k, cur)
    # seed-to-seed spread of the reference: each seed against the others
    rows = []
    for cfg in configs:
        res = do(cfg)
        ref = do(reference(cfg.loading))
        rows.append({"config": cfg.name, "engine": cfg.engine, "loading": cfg.loading,
                     **metrics(res, ref), **cost(res)})
    return {"rows": rows, "convergence": conv, "runs": runs, "seeds": seeds,
            "end_time": end_time, "snapshot_time": snapshot_time}


def pareto(points: list[tuple[float, float]]) -> list[int]:
    """Indices of the points not beaten on both cost and error (lower is better)."""
    idx = []
    for i, (c, e) in enumerate(points):
        if not (np.isfinite(c) and np.isfinite(e)):
            continue
        beaten = any(
            (c2 <= c and e2 <= e and (c2 < c or e2 < e))
            for j, (c2, e2) in enumerate(points) if j != i and np.isfinite(c2) and np.isfinite(e2)
        )
        if not beaten:
            idx.append(i)
    return idx


def write_outputs(result: dict, out: Path) -> list[Path]:
    """One CSV of every configuration's metrics and cost, the convergence CSV, and one chart
    (PNG) per metric: error against cost, the Pareto front marked."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    rows = result["rows"]
    written = []
    cols = ["config", "engine", "loading", *METRICS, "seconds_per_sim_second",
            "seconds_per_cycle", "failed", "status"]
    with open(out / "compare.csv", "w", newline="") as f:
        w = csv.DictWriter(f, cols)
        w.writeheader()
        for r in rows:
            w.writerow({k: r[k] for k in cols})
    written.append(out / "compare.csv")
    if result["convergence"]:
        with open(out / "convergence.csv", "w", newline="") as f:
            w = csv.DictWriter(f, ["loading", "substeps", *METRICS])
            w.writeheader()
            for r in result["convergence"]:
                w.writerow(r)
        written.append(out / "convergence.csv")
    (out / "compare.json").write_text(json.dumps(
        {"seeds": result["seeds"], "end_time": result["end_time"],
         "snapshot_time": result["snapshot_time"], "metrics": METRICS}, indent=2))
    colours = {"ball": "tab:blue", "pymunk": "tab:orange"}
    markers = {"kinematic": "s", "spring": "o"}
    for metric, meaning in METRICS.items():
        path = out / f"compare_{metric}.png"
        _chart(rows, metric, meaning, result["seeds"], colours, markers).savefig(path)
        written.append(path)
    return written


def _chart(rows: list[dict], metric: str, meaning: str, seeds, colours: dict, markers: dict):
    """Error against cost for one metric, on log axes, the Pareto front marked. An error of
    exactly 0 has no place on a log axis: it is drawn on the axis floor (a decade below the
    smallest error measured) with its own marker, and said so."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure
    from matplotlib.lines import Line2D
    from matplotlib.ticker import (
        FixedLocator,
        FuncFormatter,
        LogLocator,
        NullFormatter,
        NullLocator,
    )

    from crushbed.plot import place_labels

    fig = Figure(figsize=(9.0, 6.0), dpi=110)
    FigureCanvasAgg(fig)
    ax = fig.add_subplot(111)
    # cost in ms per simulated second (as docs/compare.md's table), so that its ticks read
    pts = [(1e3 * r["seconds_per_sim_second"], r[metric]) for r in rows]
    measured = [e for _, e in pts if np.isfinite(e) and e > 0]
    if not any(np.isfinite(e) for _, e in pts):
        ax.text(0.5, 0.5, "no configuration gave this metric (no breaks, or all failed)",
                transform=ax.transAxes, ha="center")
        return fig
    floor = 10.0 ** (math.floor(math.log10(min(measured))) - 1) if measured else 1e-4
    shown = [(c, floor if e == 0.0 else e) for c, e in pts]  # nan stays nan: not drawn
    front = set(pareto(pts))
    for i, (r, (c, y)) in enumerate(zip(rows, shown, strict=True)):
        exact = pts[i][1] == 0.0
        if r["failed"] > 0:
            style = {"marker": "x"}
        elif exact:
            style = {"marker": "v", "facecolors": "none", "edgecolors": colours[r["engine"]]}
        else:
            style = {"marker": markers[r["loading"]],
                     "edgecolors": "black" if i in front else "none"}
        ax.scatter([c], [y], s=70 if i in front else 35, linewidths=1.2, zorder=3,
                   **({"color": colours[r["engine"]]} if "facecolors" not in style else {}),
                   **style)
    fr = sorted((shown[i] for i in front), key=lambda p: p[0])
    if fr:
        ax.plot([p[0] for p in fr], [p[1] for p in fr], color="0.3", lw=1, ls="--", zorder=2)
    ax.set_xscale("log")
    ax.set_yscale("log")
    finite = [y for _, y in shown if np.isfinite(y)]
    zeros = any(e == 0.0 for _, e in pts)
    lo = math.log10(floor / 2.0 if zeros else min(measured) / 3.0)
    hi = math.log10(max(finite) * 2.0)
    hi += 0.06 * (hi - lo)  # room above the highest point for its number
    ax.set_ylim(10.0 ** lo, 10.0 ** hi)
    top = math.ceil(hi)
    low = round(math.log10(floor)) if zeros else math.floor(lo)
    step = max(1, math.ceil((top - low) / 8))
    ax.yaxis.set_major_locator(FixedLocator([10.0 ** k for k in range(low, top + 1, step)]))
    ax.yaxis.set_minor_locator(NullLocator() if step > 1 else LogLocator(subs="auto"))
    if zeros:
        # the floor's tick says what is drawn there: no error at all, not 10^low
        ax.axhline(floor, color="0.6", lw=0.8, ls=":", zorder=1)
        decade = ax.yaxis.get_major_formatter()
        ax.yaxis.set_major_formatter(FuncFormatter(
            lambda v, pos: "0 (exact)" if math.isclose(v, floor) else decade(v, pos)))
    costs = [c for c, _ in pts if np.isfinite(c) and c > 0]
    ax.set_xlim(min(costs) / 1.15, max(costs) * 1.15)
    nice = [m * 10.0 ** k for k in range(-3, 7) for m in (1, 1.5, 2, 3, 5, 7)]
    ax.xaxis.set_major_locator(FixedLocator([v for v in nice
                                             if min(costs) / 1.15 <= v <= max(costs) * 1.15]))
    ax.xaxis.set_major_formatter(FuncFormatter(lambda v, pos: f"{v:g}"))
    ax.xaxis.set_minor_formatter(NullFormatter())
    ax.set_xlabel("cost: wall-clock ms per simulated second (log)")
    ax.set_ylabel(f"error: {meaning} (log)", fontsize=8)
    ax.set_title(f"speed against accuracy: {metric} (seeds {seeds})", fontsize=10)
    handles = [Line2D([], [], color=colours[e], marker="o", ls="none", label=e)
               for e in colours]
    handles += [Line2D([], [], color="0.4", marker=markers[m], ls="none", label=m)
                for m in markers]
    if zeros:
        handles.append(Line2D([], [], color="0.4", marker="v", mfc="none", ls="none",
                              label="error 0 (exact), on the axis floor"))
    if any(r["failed"] > 0 for r in rows):
        handles.append(Line2D([], [], color="0.4", marker="x", ls="none",
                              label="a seed stopped by a detector\n(the others' metrics)"))
    handles.append(Line2D([], [], color="0.3", ls="--", label="Pareto front (outlined)"))
    legend = ax.legend(handles=handles, fontsize=7, loc="upper left",
                       bbox_to_anchor=(1.01, 1.0), borderaxespad=0.0)
    # the points are numbered and the numbers keyed beside the plot: the configurations
    # cluster (pymunk's variants differ little), and names at the points would overlap
    key = "\n".join(f"{i + 1:>2}  {r['config']}" + ("" if np.isfinite(shown[i][1]) else
                                                     "  (no value)")
                     for i, r in enumerate(rows))
    ax.annotate(key, (0, 0), xycoords=legend, xytext=(0, -8), textcoords="offset points",
                va="top", ha="left", fontsize=6.5, family="monospace", color="0.2")
    ax.grid(True, which="both", alpha=0.3)
    fig.tight_layout()  # makes room for the legend and the key beside the axes
    place_labels(ax, shown, [str(i + 1) for i in range(len(rows))], fontsize=7)
    return fig


def smoke_compare(scene_name: str = "standard", log=print) -> dict:
    """The CI-size sweep (`crushbed compare --smoke`): two configurations (ball and pymunk, both
    with the spring platen), seed 0, to 1,000 cycles past the snapshot at 20,000."""
    base = load_scene(scene_name)
    dt0 = Simulation(base).engine.dt
    return compare(scene_name, configs=[
        Config("ball FRAC 0.2 (spring)", {"scene.engine": "ball", "platen.mode": "spring"}),
        Config("pymunk 1 step/2 cycles (spring)", {"scene.engine": "pymunk",
                                                   "platen.mode": "spring"}),
    ], seeds=[0], end_time=21000 * dt0, snapshot_time=20000 * dt0, convergence_steps=(1, 2),
        log=log)
