"""The pinch-roll scene's cost on each engine: wall-clock seconds per unit of simulated time,
side by side in one run (issue 15).

    python benchmarks/bench_pinch.py            # 3 rounds of 10,000 cycles after 4,000
    python benchmarks/bench_pinch.py --quick    # 1 round of 2,000 cycles (a smoke run)

Each engine runs the packaged scene (crushbed/data/pinch_rolls.toml: two rolls, a hopper kept
filled, breakage on, an outlet) in this process: 4,000 cycles first (the kernel's compile or
cache load, the hopper filled and the first discs at the nip), then timed stretches of 10,000
cycles, in turn (ball, pymunk, pymunk, ball, ...), on engines that go on from where they were.
Prints the medians and their ratio, the discs in the machine and how many went through.
"""

from __future__ import annotations

import argparse
import statistics
import time

from crushbed.scenes.scene import load_scene
from crushbed.sim.simulation import Simulation


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="one round of 2,000 cycles")
    args = ap.parse_args()
    rounds, stretch, first = (1, 2000, 1000) if args.quick else (3, 10000, 4000)
    sims = {e: Simulation(load_scene("pinch_rolls"), engine=e) for e in ("ball", "pymunk")}
    for sim in sims.values():
        sim.run(first)
    times = {e: [] for e in sims}
    for k in range(rounds):
        for e in (("ball", "pymunk") if k % 2 == 0 else ("pymunk", "ball")):
            sim = sims[e]
            t0, s0 = time.perf_counter(), sim.time
            sim.run(stretch)
            times[e].append((time.perf_counter() - t0) / (sim.time - s0))
    print("| engine | s per unit of simulated time (median) | discs now | through the rolls | "
          "broken |")
    print("|---|---|---|---|---|")
    for e, sim in sims.items():
        print(f"| {e} | {statistics.median(times[e]):.3g} | {sim.engine.n} | "
              f"{sim.records.n_discharged} | {sim.records.n_broken} |")
    ratio = statistics.median(times["pymunk"]) / statistics.median(times["ball"])
    print(f"pymunk / ball: {ratio:.2f} (cycles of dt = {sims['ball'].engine.dt:.4g}; pymunk one "
          "step a cycle here)")


if __name__ == "__main__":
    main()
