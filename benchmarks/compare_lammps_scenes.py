"""Ball against LAMMPS on the chapter-7 scenes (issue 28 item 6): the periodic cell, the roller
across the bed, and the pinch rolls' feed and discharge, each on the packaged scene's defaults.

Each packing (seed) runs four ways: ball; ball with its bed moved up by 1e-6 of each disc's
radius (the chaos floor: how far one model's runs of one packing part); lammps; lammps moved.
Prints each packing's measure, the floors (moved / unmoved on each engine), each packing's
lammps / ball ratio, and the mean of those ratios with its standard error (the packings are
paired: one bed on two engines). Asserts nothing: tests/test_lammps.py holds the smoke-size
bounds, which these runs set.

    python benchmarks/compare_lammps_scenes.py --measure periodic --seeds 20   # 1 minute
    python benchmarks/compare_lammps_scenes.py --measure roller_across --seeds 8  # 3 minutes
    python benchmarks/compare_lammps_scenes.py --measure pinch_load --seeds 6     # 4 minutes

Measures (the means over a stretch of samples, where one sample would be one contact's
noise):
- periodic: the cell's syy over its last 3,000 cycles (at 69-70 % of its height);
- roller_across: the bed's upward force on the roller while it is drawn across (from cycle
  8,000 on);
- pinch_rolls: the area discharged per unit time from cycle 10,000 on;
- pinch_load: the pinch rolls' upward force on the charge (both rolls) from cycle 5,000 on.
"""

from __future__ import annotations

import argparse
import dataclasses
import time
from concurrent.futures import ProcessPoolExecutor

import numpy as np

from crushbed.model import Bed
from crushbed.scenes.scene import load_scene
from crushbed.sim.simulation import Simulation


def _periodic(sim: Simulation) -> float:
    h = sim.history()
    late = h["cycle"] > h["cycle"][-1] - 3000
    return float(np.mean(h["cell_syy"][late]))


def _roller_across(sim: Simulation) -> float:
    h = sim.history()
    on = h["cycle"] >= 8000
    return float(np.mean(h["roller_roller_fy"][on]))


def _pinch_load(sim: Simulation) -> float:
    h = sim.history()
    on = h["cycle"] >= 5000  # the first charge has settled on the rolls
    return float(np.mean(h["roller_left_roll_fy"][on] + h["roller_right_roll_fy"][on]))


def _pinch_rolls(sim: Simulation) -> float:
    t0 = 10000 * sim.engine.dt  # the first discs reach the outlet at about 8,000 cycles
    out = [np.pi * e["r"] ** 2 for e in sim.records.discharges if e["cycle"] >= 10000]
    return float(np.sum(out) / (sim.time - t0))


#: measure -> (its scene, what is measured, its function, the default cycles)
MEASURES = {
    "periodic": ("periodic", "cell syy, last 3,000 cycles", _periodic, 23000),
    "roller_across": ("roller_across", "roller fy from cycle 8,000", _roller_across, 23000),
    "pinch_rolls": ("pinch_rolls", "discharge area / time from cycle 10,000", _pinch_rolls,
                    40000),
    "pinch_load": ("pinch_rolls", "the rolls' fy (both) from cycle 5,000", _pinch_load, 20000),
}


def run(measure: str, engine: str, seed: int, moved: bool, cycles: int,
        substeps: int) -> tuple[float, float]:
    """One packing of a measure's scene on one engine: (the measure, the run's seconds)."""
    more = {f"engine.{engine}.substeps": substeps} if substeps else {}
    scene = load_scene(MEASURES[measure][0], {"scene.seed": seed, "scene.engine": engine,
                                              "scene.cycles": cycles, **more})
    if moved:
        b = scene.bed
        scene = dataclasses.replace(scene, bed=Bed(b.x + 1e-6 * b.r[:, None] * [0.0, 1.0],
                                                   b.r, b.material, v=b.v, w=b.w))
    t = time.perf_counter()
    sim = Simulation(scene).run()
    return MEASURES[measure][2](sim), time.perf_counter() - t


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--measure", choices=sorted(MEASURES), default="periodic")
    ap.add_argument("--seeds", type=int, default=10, help="packings 0..N-1 (10)")
    ap.add_argument("--cycles", type=int, default=0, help="0: the measure's default")
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--lammps-substeps", type=int, default=0,
                    help="LAMMPS's sub-steps a cycle (0: its default)")
    args = ap.parse_args()
    scene, what, _, cycles = MEASURES[args.measure]
    cycles = args.cycles or cycles
    ways = [("ball", False), ("ball", True), ("lammps", False), ("lammps", True)]
    jobs = [(args.measure, e, s, m, cycles, args.lammps_substeps if e == "lammps" else 0)
            for s in range(args.seeds) for e, m in ways]
    with ProcessPoolExecutor(args.workers) as pool:
        got = list(pool.map(run, *zip(*jobs, strict=True)))
    value = np.array([g[0] for g in got]).reshape(args.seeds, 4)
    seconds = np.array([g[1] for g in got]).reshape(args.seeds, 4)
    sub = f", lammps at {args.lammps_substeps} sub-steps" if args.lammps_substeps else ""
    print(f"{scene}, {cycles} cycles, seeds 0-{args.seeds - 1}{sub}: {what}\n")
    print("| seed | ball | ball moved | lammps | lammps moved | ball floor | lammps floor "
          "| lammps / ball |")
    print("|---|---|---|---|---|---|---|---|")
    for s in range(args.seeds):
        b, bm, lm, lmm = value[s]
        print(f"| {s} | {b:.4g} | {bm:.4g} | {lm:.4g} | {lmm:.4g} | {bm / b:.3f} | "
              f"{lmm / lm:.3f} | {lm / b:.3f} |")
    b, lm = value[:, 0], value[:, 2]
    floor = np.concatenate([value[:, 1] / b, value[:, 3] / lm]) - 1.0
    ratio = lm / b
    # the packings are paired (one bed, two engines): the mean of their ratios and its
    # standard error
    se = ratio.std(ddof=1) / np.sqrt(args.seeds)
    print(f"\nchaos floor (moved / unmoved - 1, both engines): rms {np.sqrt(np.mean(floor**2)):.3f}"
          f", largest {np.max(np.abs(floor)):.3f}")
    print(f"per packing lammps / ball: {ratio.min():.3f}-{ratio.max():.3f}, spread of the "
          f"packings (cv): ball {b.std(ddof=1) / b.mean():.3f}, lammps "
          f"{lm.std(ddof=1) / lm.mean():.3f}")
    print(f"means: ball {b.mean():.4g}, lammps {lm.mean():.4g} ({lm.mean() / b.mean():.3f} of "
          f"ball's); the packings' ratio {ratio.mean():.3f} +- {se:.3f} (one standard error), "
          f"sd {ratio.std(ddof=1):.3f}")
    print(f"run time (median s): ball {np.median(seconds[:, 0]):.2f}, lammps "
          f"{np.median(seconds[:, 2]):.2f}")


if __name__ == "__main__":
    main()
