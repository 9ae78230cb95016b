"""The standard bed in the thesis's box against the same bed in a periodic cell (thesis Ch. 7).

    python -m scenarios.periodic_vs_box                # 10 packings (seeds 0-9), both cores
    python -m scenarios.periodic_vs_box --seeds 20 --out runs/periodic
    python -m scenarios.periodic_vs_box --smoke        # 2 seeds, short runs: the code paths

For each seed the same 100 discs (the standard scene's AUTO bed of that seed) are crushed
twice, with breakage (maximum normal stress, 3.0e7, every 250 cycles), friction 0.05:

- in the box (crushbed/data/standard.toml): the top wall comes down at 0.5, 23,000 cycles;
- in a periodic cell, the box's interior (crushbed/data/periodic.toml): its height shrinks at
  the rate the wall starts at, its width held (the box's strain path), until it carries the
  stress the box ended with (the mean of the box's last 1,000 cycles), at most 34,000 cycles:
  the bed jams later without walls (below), so the two are compared at equal stress.

Compared: the stress against the packing fraction (box: the top wall's force over its length;
cell: its syy), the packing fraction and cycle at which each first carries 1e6 and 1e7, where
the breaks happen (the broken discs' height in the bed, as a fraction of the bed's height at
the break: walls at 0 and 1 in the box), how many discs broke by the time each first carries
1.5e7, and the product's size distribution (cumulative area passing) at the end. Writes
docs-style figures and a table to --out (default docs/periodic) and prints the table.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
BOX_CYCLES, CELL_CYCLES = 23_000, 34_000
LEVELS = (1e6, 1e7)
BREAKS_AT = 1.5e7  # the stress at which the broken discs are counted
STRETCH = 500  # the cell runs in stretches of this many cycles until it carries the box's end


def run_pair(args: tuple) -> dict:
    """The box and the cell runs of one seed: their curves, breaks and final radii."""
    seed, smoke = args
    from crushbed.scenes.scene import load_scene
    from crushbed.sim.simulation import Simulation

    out = {"seed": seed}
    for kind, name, cycles in (("box", "standard", BOX_CYCLES), ("cell", "periodic",
                                                                  CELL_CYCLES)):
        if smoke:
            cycles = 600
        scene = load_scene(name, {"scene.seed": seed, "scene.cycles": cycles})
        sim = Simulation(scene)
        status = "done"
        try:
            if kind == "box":
                sim.run()
            else:  # to the stress the box ended at (its last 1,000 cycles' mean), at most
                while sim.cycle < cycles:  # `cycles`
                    sim.run(min(STRETCH, cycles - sim.cycle))
                    if np.mean(sim.history()["cell_syy"][-10:]) >= out["box_end_stress"]:
                        break
        except Exception as exc:  # a stopped run keeps what it had: say so in the table
            status = f"stopped: {exc}"
        h = sim.history()
        area0 = float(np.pi * np.sum(scene.bed.r ** 2))
        if kind == "box":
            height = h["top_wall_y"] - 25.0
            stress = h["top_force"] / 450.0
            packing = area0 / (450.0 * height)
            bottom = np.full_like(height, 25.0)
        else:
            height = h["cell_ly"]
            stress = h["cell_syy"]
            packing = area0 / (h["cell_lx"] * h["cell_ly"])
            bottom = 150.0 - 0.5 * h["cell_ly"]  # the cell shrinks about its centre, y = 150
        cyc = h["cycle"]
        where = []
        for e in sim.events:
            k = min(int(np.searchsorted(cyc, e["cycle"])), len(cyc) - 1)
            where.append((e["y"] - bottom[k]) / height[k])
        if kind == "box":
            out["box_end_stress"] = float(np.mean(stress[-10:]))
        out[kind] = {"cycle": cyc, "stress": stress, "packing": packing,
                     "breaks": np.array([e["cycle"] for e in sim.events]),
                     "where": np.array(where), "r": sim.engine.discs()["r"], "status": status}
    return out


def first(values: np.ndarray, of: np.ndarray, level: float) -> float:
    """of[k] at the first row k where values reaches level (NaN: never)."""
    k = np.flatnonzero(values >= level)
    return float(of[k[0]]) if len(k) else float("nan")


def summary(res: dict) -> dict:
    out = {}
    for kind in ("box", "cell"):
        r = res[kind]
        for level in LEVELS:
            out[f"{kind}_packing_{level:.0e}"] = first(r["stress"], r["packing"], level)
            out[f"{kind}_cycle_{level:.0e}"] = first(r["stress"], r["cycle"], level)
        at = first(r["stress"], r["cycle"], BREAKS_AT)
        out[f"{kind}_breaks_at"] = float(np.sum(r["breaks"] <= at)) if np.isfinite(at) \
            else float("nan")
        out[f"{kind}_breaks"] = float(len(r["breaks"]))
        w = r["where"]
        out[f"{kind}_edge_share"] = float(np.mean((w < 0.15) | (w > 0.85))) if len(w) \
            else float("nan")
        d = 2.0 * r["r"]
        out[f"{kind}_fine_share"] = float(np.sum(d[d < 20.0] ** 2) / np.sum(d ** 2))
    return out


def figures(results: list[dict], out: Path) -> list[Path]:
    from crushbed import plot
    from crushbed.analysis.measures import size_distribution

    colours = {"box": "tab:red", "cell": "tab:blue"}
    labels = {"box": "box (walls)", "cell": "periodic cell"}
    paths = []
    fig = plot.new_figure(8.0, 5.0)
    ax = fig.add_subplot()
    for res in results:
        for kind in ("box", "cell"):
            r = res[kind]
            ok = r["stress"] > 0
            ax.plot(r["packing"][ok], r["stress"][ok], color=colours[kind], lw=0.8, alpha=0.6,
                    label=labels[kind] if res is results[0] else None)
    ax.set_yscale("log")
    plot.log_labels(ax.yaxis)
    ax.set_xlabel("Packing fraction (discs' area / the box's or the cell's)")
    ax.set_ylabel("Stress syy (force/length)")
    ax.set_title(f"The same beds in the box and in a periodic cell ({len(results)} packings)")
    ax.grid(True, alpha=0.4)
    ax.legend(loc="upper left")
    fig.subplots_adjust(left=0.12, right=0.97, bottom=0.12, top=0.9)
    paths.append(plot.save(fig, out / "stress_packing.png", tight=False))

    fig = plot.new_figure(8.0, 4.5)
    ax = fig.add_subplot()
    bins = np.linspace(0.0, 1.0, 11)
    where = {k: np.concatenate([res[k]["where"] for res in results]) for k in ("box", "cell")}
    kinds = [k for k in ("box", "cell") if len(where[k])]
    if kinds:
        ax.hist([where[k] for k in kinds], bins=bins, color=[colours[k] for k in kinds],
                density=True, label=[f"{labels[k]} ({len(where[k])} breaks)" for k in kinds])
    ax.axhline(1.0, color="0.3", lw=0.8, ls="--", label="uniform")
    ax.set_xlabel("Height of the broken disc in the bed, as a fraction of the bed's (box: 0 "
                  "the bottom wall, 1 the top; cell: its sides)", fontsize=9)
    ax.set_ylabel("Breaks (density)")
    ax.set_title("Where the discs break")
    ax.legend(loc="upper center", fontsize=9)
    fig.subplots_adjust(left=0.1, right=0.97, bottom=0.14, top=0.9)
    paths.append(plot.save(fig, out / "break_height.png", tight=False))

    fig = plot.new_figure(8.0, 4.5)
    ax = fig.add_subplot()
    for res in results:
        for kind in ("box", "cell"):
            d, passing = size_distribution(res[kind]["r"])
            ax.step(d, passing, where="post", color=colours[kind], lw=0.8, alpha=0.6,
                    label=labels[kind] if res is results[0] else None)
    ax.set_xscale("log")
    ax.set_xlabel("Diameter (length units)")
    ax.set_ylabel("Cumulative area passing")
    ax.set_title(f"Product size at the end (box: {BOX_CYCLES:,} cycles; cell: the box's final "
                 "stress)")
    ax.grid(True, alpha=0.4)
    ax.legend(loc="upper left")
    fig.subplots_adjust(left=0.1, right=0.97, bottom=0.14, top=0.9)
    paths.append(plot.save(fig, out / "size_distribution.png", tight=False))
    return paths


def table(rows: list[dict], results: list[dict]) -> str:
    def spread(key):
        v = np.array([r[key] for r in rows], float)
        ok = v[np.isfinite(v)]
        if not len(ok):
            return "never"
        text = f"{np.mean(ok):.3g} (sd {np.std(ok):.2g})"
        return text if len(ok) == len(v) else f"{text}, {len(v) - len(ok)} never"
    lines = ["| measure (mean over packings) | box | periodic cell |", "|---|---|---|"]
    for level in LEVELS:
        lines.append(f"| packing fraction at stress {level:.0e} | "
                     f"{spread(f'box_packing_{level:.0e}')} | "
                     f"{spread(f'cell_packing_{level:.0e}')} |")
        lines.append(f"| cycle at stress {level:.0e} | {spread(f'box_cycle_{level:.0e}')} | "
                     f"{spread(f'cell_cycle_{level:.0e}')} |")
    lines.append(f"| discs broken by the first {BREAKS_AT:.1e} | {spread('box_breaks_at')} | "
                 f"{spread('cell_breaks_at')} |")
    lines.append(f"| discs broken by the end | {spread('box_breaks')} | "
                 f"{spread('cell_breaks')} |")
    lines.append(f"| share of breaks within 0.15 of the bed's height of its bottom or top | "
                 f"{spread('box_edge_share')} | {spread('cell_edge_share')} |")
    lines.append(f"| area in discs under 20 across at the end | {spread('box_fine_share')} | "
                 f"{spread('cell_fine_share')} |")
    stopped = [f"seed {r['seed']} {k}: {r[k]['status']}" for r in results for k in ("box", "cell")
               if r[k]["status"] != "done"]
    if stopped:
        lines.append("")
        lines += [f"- {s}" for s in stopped]
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, default=10, help="packings (seeds 0..N-1), default 10")
    ap.add_argument("--out", type=Path, default=ROOT / "docs" / "periodic",
                    help="folder of the figures and the table (default docs/periodic)")
    ap.add_argument("--workers", type=int, default=None, help="processes (default: cores)")
    ap.add_argument("--smoke", action="store_true", help="2 seeds of 600 cycles")
    args = ap.parse_args(argv)
    from crushbed.analysis.ensemble import run_many

    seeds = 2 if args.smoke else args.seeds
    if seeds < 1:
        ap.error("--seeds must be at least 1")
    results = run_many(run_pair, [(s, args.smoke) for s in range(seeds)], workers=args.workers)
    rows = [summary(r) for r in results]
    args.out.mkdir(parents=True, exist_ok=True)
    text = table(rows, results)
    (args.out / "table.md").write_text(text + "\n")
    paths = figures(results, args.out)
    print(text)
    print("wrote " + ", ".join(str(p) for p in [args.out / "table.md", *paths]))
    return 0


if __name__ == "__main__":
    sys.exit(main())
