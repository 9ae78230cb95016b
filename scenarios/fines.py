"""Tracked against explicit fines on the standard scene (thesis 4.3 and chapter 7).

    python -m scenarios.fines                   # seeds 0-9, 23,000 cycles each, ball
    python -m scenarios.fines --seeds 4 --workers 2
    python -m scenarios.fines --smoke           # 2 seeds (the whole run: ~10 s, CI)
    python -m scenarios.fines --set materials.disc.friction=1.0 --set materials.wall.friction=1.0

Each seed's packing is run twice from cycle 0, with breakage.fines = "tracked" (the 5/18 of each
broken disc leaves the scene and is only counted) and "explicit" (it becomes 10 k^2 discs of
R/(6k), physics.breakage.fines_split). Compared: the top-wall force at 20K, 22K and 23K cycles,
the number of discs, the size distribution at the end (cumulative area finer than each
diameter, as a fraction of the bed's initial area: the tracked fines are counted as finer than
every disc, so both curves end at 1), the sub-steps a cycle and the wall time. It prints a
table, writes it with one row per run into OUT/fines.csv, and draws docs/figures/fines.png
(with --smoke: OUT/fines.png). docs/fines.md shows the figure and says what it shows.
"""

from __future__ import annotations

import argparse
import csv
import sys
import time
import warnings
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
FIGURE = ROOT / "docs" / "figures" / "fines.png"
MODES = ("tracked", "explicit")
#: Cycles at which the force is read (the thesis's Fig. 5.5: first breaks near 20K, the
#: 9.5e9 peak at 22K, the end of the standard run at 23K).
AT = (20000, 22000, 23000)
COLOURS = {"tracked": "tab:blue", "explicit": "tab:orange"}


def run_one(task: tuple[int, str, int, dict]) -> dict:
    """One packing (seed) with one fines mode: its history, final radii and cost."""
    from crushbed.engines import warm_up
    from crushbed.errors import SimulationError
    from crushbed.scenes.scene import load_scene
    from crushbed.sim.simulation import Simulation

    seed, mode, cycles, overrides = task
    scene = load_scene("standard", {**overrides, "scene.seed": seed, "scene.cycles": cycles,
                                    "breakage.fines": mode})
    sim = Simulation(scene)
    warm_up(scene, sim.engine.name)  # the kernel's cache load is not the run's cost
    t = time.perf_counter()
    try:
        sim.run()
        stopped = ""
    except SimulationError as exc:  # a detector stopped it: keep what it computed
        stopped = str(exc)
    seconds = time.perf_counter() - t
    h = sim.history()
    return {"seed": seed, "mode": mode, "cycle": h["cycle"], "top_force": h["top_force"],
            "n_discs": h["n_discs"], "r": sim.engine.discs()["r"],
            "fines_area": float(sim.fines_area), "area0": float(sim.initial_area),
            "n_broken": sim.n_broken, "substeps": sim.engine.substeps,
            "max_overlap": float(np.max(h["max_overlap"])), "seconds": seconds,
            "stopped": stopped, "last_cycle": sim.cycle}


def at(res: dict, cycle: int) -> float:
    """The top-wall force at `cycle` (NaN if the run stopped before it)."""
    k = np.flatnonzero(res["cycle"] == cycle)
    return float(res["top_force"][k[0]]) if len(k) else float("nan")


def passing(res: dict, grid: np.ndarray) -> np.ndarray:
    """Cumulative area finer than each diameter of `grid`, as a fraction of the bed's initial
    area; the area lost to tracked fines counts as finer than every disc."""
    d = np.sort(2.0 * res["r"])
    area = np.pi * (d / 2.0) ** 2
    cum = np.concatenate([[0.0], np.cumsum(area)])
    return (res["fines_area"] + cum[np.searchsorted(d, grid, side="right")]) / res["area0"]


def spread(values) -> str:
    """median [min-max] of the finite values."""
    v = np.asarray([x for x in values if np.isfinite(x)], float)
    if not len(v):
        return "-"
    if np.all(v == np.round(v)) and np.abs(v).max() < 1e6:
        fmt = lambda x: f"{x:g}"  # noqa: E731 (counts)
    elif np.abs(v).max() >= 100 or np.abs(v).max() < 0.01:
        fmt = lambda x: f"{x:.3g}"  # noqa: E731
    else:
        fmt = lambda x: f"{x:.2f}"  # noqa: E731
    return f"{fmt(np.median(v))} [{fmt(v.min())}-{fmt(v.max())}]"


def table(results: list[dict]) -> str:
    """The comparison as a markdown table: medians and ranges over the seeds."""
    rows = [("top-wall force at 20K", lambda r: at(r, 20000)),
            ("top-wall force at 22K", lambda r: at(r, 22000)),
            ("top-wall force at 23K", lambda r: at(r, 23000)),
            ("discs at the end", lambda r: r["n_discs"][-1]),
            ("parents broken", lambda r: r["n_broken"]),
            ("area lost to fines (% of the bed)", lambda r: 100 * r["fines_area"] / r["area0"]),
            ("sub-steps a cycle at the end", lambda r: r["substeps"]),
            ("largest overlap / smaller radius", lambda r: r["max_overlap"]),
            ("wall time, s", lambda r: r["seconds"])]
    by = {m: [r for r in results if r["mode"] == m] for m in MODES}
    out = ["| over " + f"{len(by['tracked'])} seeds | " + " | ".join(MODES) + " |",
           "|---|" + "---|" * len(MODES)]
    for name, fn in rows:
        out.append(f"| {name} | " + " | ".join(spread([fn(r) for r in by[m]]) for m in MODES)
                   + " |")
    done = {m: sum(not r["stopped"] for r in by[m]) for m in MODES}
    out.append("| runs completed | " + " | ".join(f"{done[m]} of {len(by[m])}" for m in MODES)
               + " |")
    return "\n".join(out)


def _band(runs: list[dict], cycles: np.ndarray, value) -> tuple[np.ndarray, ...]:
    """Median, min and max over the runs of value(run, cycle) at each cycle (NaN where every
    run had stopped)."""
    v = np.array([[value(r, k) for k in cycles] for r in runs], float)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        return np.nanmedian(v, 0), np.nanmin(v, 0), np.nanmax(v, 0)


def _count(r: dict, k: int) -> float:
    hit = r["cycle"] == k
    return float(r["n_discs"][hit][0]) if hit.any() else float("nan")


def figure(results: list[dict], path: Path, note: str = "") -> Path:
    from matplotlib.ticker import FixedLocator, NullFormatter

    from crushbed import plot

    fig = plot.new_figure(12.0, 9.0)
    force = fig.add_axes([0.07, 0.57, 0.50, 0.34])
    ratio = fig.add_axes([0.65, 0.57, 0.33, 0.34])
    count = fig.add_axes([0.07, 0.14, 0.33, 0.34])
    sieve = fig.add_axes([0.48, 0.14, 0.50, 0.34])
    seeds = sorted({r["seed"] for r in results})
    end = max(int(r["cycle"][-1]) for r in results)
    start = max(0, min(19000, end - 4000))
    cyc = np.arange(start, end + 1, 100)
    x = cyc / 1e3
    by = {m: sorted((r for r in results if r["mode"] == m), key=lambda r: r["seed"])
          for m in MODES}
    grid = np.geomspace(0.5, 50.0, 600)
    pos = lambda v: np.where(v > 0, v, np.nan)  # noqa: E731 (log axes)
    for mode in MODES:
        runs, c = by[mode], COLOURS[mode]
        med, lo, hi = _band(runs, cyc, at)
        force.fill_between(x, pos(lo), pos(hi), color=c, alpha=0.15, lw=0)
        force.plot(x, pos(med), color=c, lw=1.6, label=f"{mode} fines")
        dots = [[at(r, k) for r in runs] for k in AT]
        force.plot([k / 1e3 for k, v in zip(AT, dots, strict=True) if np.isfinite(v).any()],
                   [np.nanmedian(v) for v in dots if np.isfinite(v).any()],
                   ls="none", marker="o", ms=5, color=c)
        med, lo, hi = _band(runs, cyc, _count)
        count.fill_between(x, lo, hi, color=c, alpha=0.15, lw=0, step="post")
        count.step(x, med, where="post", color=c, lw=1.6, label=mode)
        per = np.array([passing(r, grid) for r in runs])
        sieve.fill_between(grid, pos(per.min(0)), pos(per.max(0)), color=c, alpha=0.15, lw=0,
                           step="post")
        sieve.step(grid, pos(np.median(per, 0)), where="post", color=c, lw=1.6,
                   label=f"{mode} fines" + (": the lost 5/18 counted as finer than every disc"
                                            if mode == "tracked" else
                                            ": discs of R/6 (R/12 of R >= 18)"))
    # the same packing's force, explicit over tracked
    pairs = [(t, e) for t in by["tracked"] for e in by["explicit"] if t["seed"] == e["seed"]]
    med, lo, hi = _band(pairs, cyc, lambda pe, k: at(pe[1], k) / at(pe[0], k)
                        if at(pe[0], k) > 0 else float("nan"))
    ratio.fill_between(x, lo, hi, color=COLOURS["explicit"], alpha=0.15, lw=0)
    ratio.plot(x, med, color=COLOURS["explicit"], lw=1.6)
    ratio.axhline(1.0, color="0.4", lw=0.9)
    for ax in (force, ratio, count):
        ax.set_xlim(start / 1e3, end / 1e3)
        ax.set_xlabel("Calculation cycles (x 10^3)")
        ax.grid(True, which="major", alpha=0.5)
    if any(np.any(r["top_force"][r["cycle"] >= start] > 0) for r in results):
        force.set_yscale("log")
        plot.log_labels(force.yaxis)
        force.grid(True, which="minor", alpha=0.15)
    force.set_ylabel("Top-wall force (force units)")
    force.set_title(f"Top-wall force: median and range of {len(seeds)} packings (dots at "
                    f"{', '.join(f'{k // 1000}K' for k in AT)})", fontsize=10)
    force.legend(loc="upper left", fontsize=8.5, framealpha=0.9)
    ratio.set_title("The same packing's force, explicit / tracked", fontsize=10)
    count.set_title("Number of discs", fontsize=10)
    count.legend(loc="upper left", fontsize=8.5, framealpha=0.9)
    for d, what in ((6.0, "size cut-off (min_diameter 6)"), (20.0, "smallest original disc")):
        sieve.axvline(d, color="0.4", ls=":", lw=1)
        sieve.text(d * 0.96, 0.03, what, rotation=90, ha="right", va="bottom", fontsize=7.5,
                   color="0.35", transform=sieve.get_xaxis_transform())
    sieve.set_xscale("log")
    sieve.set_yscale("log")
    sieve.set_xlim(grid[0], grid[-1])
    sieve.set_ylim(1e-4, 1.5)
    ticks = [0.5, 1, 2, 3, 5, 10, 20, 30, 50]
    sieve.xaxis.set_major_locator(FixedLocator(ticks))
    sieve.set_xticklabels([f"{t:g}" for t in ticks])
    sieve.xaxis.set_minor_formatter(NullFormatter())
    sieve.set_xlabel("Diameter (length units)")
    sieve.set_ylabel("Area finer, share of the bed")
    sieve.set_title(f"Size distribution at {end / 1e3:.0f}K cycles: median and range",
                    fontsize=10)
    sieve.grid(True, which="both", color="0.9", lw=0.5)
    sieve.legend(loc="upper left", fontsize=8, framealpha=0.9)
    fig.text(0.5, 0.985, "The fines kept: tracked against explicit fines on the standard scene",
             ha="center", va="top", fontsize=12)
    fig.text(0.07, 0.065, "Each packing (seed) run from cycle 0 twice: breakage.fines = "
             "'tracked' (the 5/18 of each broken disc that the four-disc cluster does not "
             "hold leaves the scene) and 'explicit' (it becomes 10 k^2 discs of R/(6k), k the "
             "smallest that puts them below the size cut-off: crushbed/physics/breakage.py). "
             "Lines: medians over the packings; shading: their range. Until the first break "
             "the two runs of a packing are the same." + note,
             ha="left", va="top", fontsize=8.5, color=plot.NOTE_COLOUR, wrap=True)
    return plot.save(fig, path, tight=False)


def write_csv(results: list[dict], path: Path) -> Path:
    path.parent.mkdir(parents=True, exist_ok=True)
    cols = ["seed", "mode", "force_20k", "force_22k", "force_23k", "n_discs", "n_broken",
            "fines_area", "substeps", "max_overlap", "seconds", "last_cycle", "stopped"]
    with open(path, "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(cols)
        for r in results:
            w.writerow([r["seed"], r["mode"], *(at(r, k) for k in AT), int(r["n_discs"][-1]),
                        r["n_broken"], r["fines_area"], r["substeps"], r["max_overlap"],
                        f"{r['seconds']:.3f}", r["last_cycle"], r["stopped"]])
    return path


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--seeds", type=int, default=10, help="packings: seeds 0..N-1 (10)")
    p.add_argument("--cycles", type=int, default=23000)
    p.add_argument("--smoke", action="store_true",
                   help="2 seeds (breaks begin near 20K cycles, so the whole run)")
    p.add_argument("--workers", type=int, default=1, help="processes (1)")
    p.add_argument("--out", type=Path, default=Path("runs") / "fines")
    p.add_argument("--figure", type=Path, default=None,
                   help=f"the figure (default {FIGURE.relative_to(ROOT)}; OUT/fines.png with "
                        "--smoke)")
    p.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                   help="override a scene key for both modes (as crushbed run --set)")
    args = p.parse_args(argv)
    from crushbed.cli.common import parse_overrides

    overrides = parse_overrides(args.set)
    seeds, cycles = (2, args.cycles) if args.smoke else (args.seeds, args.cycles)
    fig_path = args.figure or (args.out / "fines.png" if args.smoke else FIGURE)
    tasks = [(s, m, cycles, overrides) for s in range(seeds) for m in MODES]
    if args.workers > 1:
        from multiprocessing import get_context

        with get_context("spawn").Pool(args.workers) as pool:
            results = pool.map(run_one, tasks)
    else:
        results = [run_one(t) for t in tasks]
    for r in results:
        if r["stopped"]:
            print(f"seed {r['seed']} {r['mode']}: stopped at cycle {r['last_cycle']}: "
                  f"{r['stopped']}")
    print(table(results))
    print(f"wrote {write_csv(results, args.out / 'fines.csv')}")
    note = (" Overrides: " + ", ".join(args.set) + ".") if args.set else ""
    print(f"wrote {figure(results, fig_path, note)}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
