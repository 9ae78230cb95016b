"""The thesis's standard scene (Drlik 1987, Appendix C and Chapter 5), as a script to copy.

    python scenarios/drlik_standard.py                    # seed 0, 23,000 cycles
    python scenarios/drlik_standard.py --smoke            # a few hundred cycles (what CI runs)
    python scenarios/drlik_standard.py --table --seeds 5  # thesis vs crushbed over seeds 0..4
    python scenarios/drlik_standard.py --table --engines --seeds 5   # ball and pymunk, both
                                                                     # loading modes
    python scenarios/drlik_standard.py --table --defaults --seeds 10 # each engine's defaults,
                                                                     # with and without breakage

The scene itself is scenarios/standard.toml (an editable copy of the packaged one): change it, or
pass --set KEY=VALUE, e.g. --set materials.disc.friction=1.0 --set materials.wall.friction=1.0
for the high-friction case (thesis 5.3).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
SCENE = HERE / "standard.toml"

# What the thesis reports for this scene, low friction, max normal stress (Ch. 5; SPEC 8).
THESIS = {
    "jammed": "near 19K (Fig. 5.2)",
    "force_19k": "-",
    "force_20k": "-",
    "force_22k": "9.5e9 (peak, Fig. 5.5)",
    "force_23k": "-",
    "peak": "near 1e10",
    "first_break": "20K",
    "n_discs_23k": "steps at check cycles",
    "height_23k": "69 % (188 s at 0.5/s gives 62 %)",
}


def run(seed: int = 0, cycles: int | None = None, out: Path | None = None,
        overrides: dict | None = None, quiet: bool = False):
    """Run the standard scene; returns the finished Simulation."""
    from crushbed.errors import SimulationError
    from crushbed.scenes.scene import load_scene
    from crushbed.sim.simulation import Simulation

    scene = load_scene(SCENE, {"scene.seed": seed, **(overrides or {})})
    sim = Simulation(scene, out=out, progress=not quiet, figures=True)
    sim.stopped = None
    try:
        sim.run(cycles)
    except SimulationError as exc:  # a detector stopped it: keep what it computed
        if not quiet:
            raise
        sim.stopped = str(exc)
    return sim


def summarise(sim) -> dict:
    """The quantities the thesis reports, from one run's history and events."""
    h = sim.history()
    c, f = h["cycle"], h["top_force"]

    def at(cycle):
        k = np.searchsorted(c, cycle)
        return float(f[k]) if k < len(c) and c[k] == cycle else float("nan")

    # jammed: the first sample from which the top-wall force stays above 1e8 (before any
    # break; a load-bearing skeleton spans the box)
    above = f >= 1e8
    later_all = np.flip(np.logical_and.accumulate(np.flip(above)))
    jammed = float(c[np.argmax(later_all)]) if later_all.any() else float("nan")
    first = min((e["cycle"] for e in sim.events), default=float("nan"))
    y0 = h["top_wall_y"][0]
    box_bottom = min(w.point[1] for w in sim.scene.walls)
    k23 = np.searchsorted(c, 23000)
    return {
        "jammed": jammed,
        "force_19k": at(19000),
        "force_20k": at(20000),
        "force_22k": at(22000),
        "force_23k": at(23000),
        "peak": float(f[c <= 23000].max()),
        "first_break": first,
        "n_discs_23k": int(h["n_discs"][min(k23, len(c) - 1)]),
        "height_23k": float((h["top_wall_y"][min(k23, len(c) - 1)] - box_bottom)
                            / (y0 - box_bottom)),
        "seconds": sim.wall_seconds,
        "clean": float(not getattr(sim, "stopped", None) and not sim.engine.warnings),
    }


def table(seeds: list[int], overrides: dict | None = None) -> str:
    """A markdown table: the thesis vs each seed, with the mean over seeds."""
    rows = [summarise(run(s, overrides=overrides, quiet=True)) for s in seeds]
    keys = ["jammed", "force_19k", "force_20k", "force_22k", "force_23k", "peak",
            "first_break", "n_discs_23k", "height_23k"]
    names = {"jammed": "force stays > 1e8 from (cycle)", "force_19k": "top force at 19K",
             "force_20k": "top force at 20K", "force_22k": "top force at 22K",
             "force_23k": "top force at 23K", "peak": "peak top force to 23K",
             "first_break": "first break (cycle)", "n_discs_23k": "discs at 23K",
             "height_23k": "bed height at 23K / original"}

    def fmt(k, v):
        if k in ("jammed", "first_break"):
            return "-" if np.isnan(v) else f"{v / 1000:.2f}K"
        if k == "n_discs_23k":
            return f"{v:.0f}"
        if k == "height_23k":
            return f"{100 * v:.1f} %"
        return f"{v:.2g}"

    head = "| quantity | thesis | " + " | ".join(f"seed {s}" for s in seeds) + " | mean |"
    lines = [head, "|" + "---|" * (len(seeds) + 3)]
    for k in keys:
        vals = [r[k] for r in rows]
        finite = [v for v in vals if not np.isnan(v)]
        mean = np.mean(finite) if finite else float("nan")
        if k.startswith("force") or k == "peak":
            mean = float(np.exp(np.mean(np.log(finite)))) if finite else float("nan")
        lines.append(f"| {names[k]} | {THESIS[k]} | " + " | ".join(fmt(k, v) for v in vals)
                     + f" | {fmt(k, mean)} |")
    secs = [r["seconds"] for r in rows]
    lines.append(f"\n(force means are geometric; run time per seed: median "
                 f"{np.median(secs):.2f} s)")
    return "\n".join(lines)


CONFIGS = {
    "ball, kinematic": {"scene.engine": "ball", "platen.mode": "kinematic"},
    "ball, spring": {"scene.engine": "ball", "platen.mode": "spring"},
    "pymunk, kinematic": {"scene.engine": "pymunk", "platen.mode": "kinematic"},
    "pymunk, spring": {"scene.engine": "pymunk", "platen.mode": "spring"},
}
#: Each engine on its defaults (platen.mode "auto": ball's kinematic wall, pymunk's spring
#: platen), with and without breakage: what a newcomer's `crushbed run standard` gives.
DEFAULTS = {
    "ball": {"scene.engine": "ball"},
    "pymunk": {"scene.engine": "pymunk"},
    "ball, no breakage": {"scene.engine": "ball", "breakage.enabled": False},
    "pymunk, no breakage": {"scene.engine": "pymunk", "breakage.enabled": False},
}


def engines_table(seeds: list[int], configs: dict[str, dict] | None = None) -> str:
    """A markdown table: the thesis against each engine and loading mode, as the mean over
    seeds (geometric for forces) with the range in brackets."""
    configs = configs or CONFIGS
    keys = ["jammed", "force_20k", "force_22k", "force_23k", "peak", "first_break",
            "n_discs_23k", "clean", "seconds"]
    names = {"jammed": "force stays > 1e8 from (cycle)", "force_20k": "top force at 20K",
             "force_22k": "top force at 22K", "force_23k": "top force at 23K",
             "peak": "peak top force to 23K", "first_break": "first break (cycle)",
             "n_discs_23k": "discs at 23K",
             "clean": "runs with no detector stop and no warning", "seconds": "run time (s)"}
    results = {c: [summarise(run(s, overrides=o, quiet=True)) for s in seeds]
               for c, o in configs.items()}

    def cell(k, vals):
        v = np.array([x for x in vals if not np.isnan(x)], dtype=float)
        if not len(v):
            return "-"
        if k.startswith("force") or k == "peak":
            m = float(np.exp(np.mean(np.log(v))))
            return f"{m:.2g} ({v.min():.1g}-{v.max():.1g})"
        if k in ("jammed", "first_break"):
            return f"{v.mean() / 1000:.2f}K ({v.min() / 1000:.2f}-{v.max() / 1000:.2f})"
        if k == "seconds":
            return f"{np.median(v):.2f}"
        if k == "clean":
            return f"{int(v.sum())} of {len(vals)}"
        return f"{v.mean():.0f} ({v.min():.0f}-{v.max():.0f})"

    thesis = dict(THESIS, seconds="-", clean="-")
    lines = ["| quantity | thesis | " + " | ".join(configs) + " |",
             "|" + "---|" * (len(configs) + 2)]
    for k in keys:
        lines.append(f"| {names[k]} | {thesis[k]} | "
                     + " | ".join(cell(k, [r[k] for r in results[c]]) for c in configs) + " |")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--cycles", type=int, default=None, help="default: the scene's 23,000")
    ap.add_argument("--out", type=Path, default=Path("runs/drlik_standard"))
    ap.add_argument("--smoke", action="store_true", help="300 cycles, for CI")
    ap.add_argument("--table", action="store_true", help="print thesis vs crushbed")
    ap.add_argument("--engines", action="store_true",
                    help="with --table: the thesis against both engines and loading modes")
    ap.add_argument("--defaults", action="store_true",
                    help="with --table: each engine on its defaults, with and without breakage")
    ap.add_argument("--seeds", type=int, default=3, help="with --table: seeds 0..N-1")
    ap.add_argument("--set", action="append", default=[], metavar="KEY=VALUE")
    args = ap.parse_args(argv)
    from crushbed.cli.common import parse_overrides
    from crushbed.errors import SceneError

    try:
        overrides = parse_overrides(args.set)
    except SceneError as exc:
        ap.error(str(exc))
    if args.table and (args.engines or args.defaults):
        print(engines_table(list(range(args.seeds)), DEFAULTS if args.defaults else CONFIGS))
        return 0
    if args.table:
        print(table(list(range(args.seeds)), overrides))
        return 0
    cycles = 300 if args.smoke else args.cycles
    sim = run(args.seed, cycles, args.out, overrides)
    s = summarise(sim)
    print(f"cycle {sim.cycle}: top-wall force {sim.rows[-1]['top_force']:.3g}, "
          f"{sim.engine.n} discs, first break at "
          f"{s['first_break']}; outputs in {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
