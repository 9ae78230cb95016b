"""Speed of the pymunk engine beside the ball engine, measured in the same run. Prints figures.

    python benchmarks/bench_pymunk.py            # 3 seeds, beds of 100, 1,000, 10,000
    python benchmarks/bench_pymunk.py --quick    # 1 seed, beds of 100 and 1,000

1. The standard scene with breakage, 23,000 cycles, end to end (Simulation.run), for each
   engine and loading mode (pymunk as the standard scene sets it: one step per 2 cycles), and
   pymunk at one step per cycle with 10 and 5 solver iterations. Median over seeds.
2. Cycles per second for scaled standard beds of 100, 1,000 and 10,000 discs, loose (as
   placed, wall still) and dense (compressed by a third of the box height on the ball engine,
   then the same discs handed to pymunk), the top wall moving at 0.5 units/s.
3. crushbed's pymunk engine against raw pymunk stepping the same bodies (the engine's own
   Space, its platen and friction handler included), on the jammed standard bed and the loose
   beds: the raw steps; the raw steps each followed by the engine's check (the part that is
   paid every step); the engine's step() in stretches of 50 steps (the check, the cap, and
   the stretch-end reads: arbiters, wall forces, the energy budget's work); and raw against
   engine with Chipmunk's threaded solver (Space(threaded=True), 2 threads). The three are
   taken in turn, chunk by chunk, on one engine; medians, in one run, side by side.
"""

from __future__ import annotations

import argparse
import dataclasses
import statistics
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

from bench_ball import compress, scaled_sim  # noqa: E402

from crushbed.engines import make_engine  # noqa: E402
from crushbed.engines.pymunk import _StepGuard  # noqa: E402
from crushbed.scenes.scene import load_scene  # noqa: E402
from crushbed.sim.simulation import Simulation  # noqa: E402

STANDARD = {
    "ball, kinematic": {"scene.engine": "ball", "platen.mode": "kinematic"},
    "ball, spring": {"scene.engine": "ball", "platen.mode": "spring"},
    "pymunk, kinematic": {"scene.engine": "pymunk", "platen.mode": "kinematic"},
    "pymunk, spring (standard: 1 step / 2 cycles)": {"scene.engine": "pymunk",
                                                     "platen.mode": "spring"},
    "pymunk, spring, 1 step / cycle": {"scene.engine": "pymunk", "platen.mode": "spring",
                                       "engine.pymunk.cycles_per_step": 1},
    "pymunk, spring, 1 step / cycle, 5 iterations": {
        "scene.engine": "pymunk", "platen.mode": "spring", "engine.pymunk.cycles_per_step": 1,
        "engine.pymunk.iterations": 5},
}


def standard(overrides: dict, seed: int) -> tuple[float, float, int]:
    sim = Simulation(load_scene("standard", {"scene.seed": seed, **overrides}))
    t = time.perf_counter()
    sim.run(23000)
    h = sim.history()
    return time.perf_counter() - t, float(h["top_force"][-1]), sim.engine.n


def rate(engine, cycles: int, repeats: int, wall: int, speed: float) -> float:
    """Median cycles per second."""
    engine.set_wall_motion(wall, (0.0, -speed), 0.0)
    times = []
    for _ in range(repeats):
        t = time.perf_counter()
        engine.step(cycles)
        times.append(time.perf_counter() - t)
    return cycles / statistics.median(times)


def jammed_standard():
    """The standard scene (no breakage) run on pymunk itself to 20,000 cycles: a jammed bed
    under the spring platen, its overlaps pymunk's own."""
    sim = Simulation(load_scene("standard", {"breakage.enabled": False}), engine="pymunk")
    return sim.run(20000).engine


def overhead(source, steps: int, threaded: bool) -> tuple[float, float, float]:
    """Seconds per pymunk step on `source`'s discs and walls (an engine) handed to a new pymunk
    engine, three ways taken in turn on that one engine, chunk by chunk (`steps` steps a
    chunk, 30 rounds; medians), so that the machine's drift falls on all three alike: raw
    Space.step on the engine's own space; the same followed by the engine's check after
    every step (_StepGuard.clear); and engine.step over the chunk (the check, the cap, and
    the stretch-end reads: arbiters, wall forces, the energy budget's work)."""
    scene = dataclasses.replace(
        source.scene, engine_options={**source.scene.engine_options,
                                      "pymunk": {**source.scene.engine_options.get("pymunk", {}),
                                                 "threads": 2 if threaded else 1}})
    pm = make_engine(scene, "pymunk")
    pm.load_portable(source.portable_state())
    h, step = pm._step_length(), pm.space.step

    def raw():
        t = time.perf_counter()
        for _ in range(steps):
            step(h)
        return (time.perf_counter() - t) / steps

    def checked():
        clear = _StepGuard(pm).clear
        t = time.perf_counter()
        for _ in range(steps):
            step(h)
            clear()
        return (time.perf_counter() - t) / steps

    def engine():
        t = time.perf_counter()
        pm.step(steps * pm.cycles_per_step)
        return (time.perf_counter() - t) / steps

    times: dict = {raw: [], checked: [], engine: []}
    for _ in range(30):
        for f, out in times.items():
            out.append(f())
    return tuple(statistics.median(v) for v in times.values())


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--quick", action="store_true")
    args = ap.parse_args()
    seeds = [0] if args.quick else [0, 1, 2]
    standard({}, 0)  # load the compiled ball kernel

    print("standard scene with breakage, 23,000 cycles, Simulation.run (median over seeds "
          f"{seeds})")
    for name, ov in STANDARD.items():
        runs = [standard(ov, s) for s in seeds]
        med = statistics.median(r[0] for r in runs)
        forces = ", ".join(f"{r[1]:.2g}" for r in runs)
        print(f"  {name:<46} {med:6.2f} s   top force at 23K: {forces}")

    sizes = [100, 1000] if args.quick else [100, 1000, 10000]
    print("\ncycles per second, scaled standard beds (median of 3 timings)")
    print(f"  {'discs':>7} {'ball loose':>11} {'pymunk loose':>13} {'ball dense':>11} "
          f"{'pymunk dense':>13}")
    for n in sizes:
        cycles = max(20, int(2e4 / n))
        ball = scaled_sim(n)
        top = ball.scene.wall_index("top")
        pm = make_engine(ball.scene, "pymunk")
        pm.load_portable(ball.engine.portable_state())
        loose_b = rate(ball.engine, cycles * 5, 3, top, 0.0)
        loose_p = rate(pm, cycles, 3, top, 0.0)
        compress(ball, n)
        pm = make_engine(ball.scene, "pymunk")
        pm.load_portable(ball.engine.portable_state())
        dense_b = rate(ball.engine, cycles * 5, 3, top, 0.5)
        dense_p = rate(pm, cycles, 3, top, 0.5)
        print(f"  {n:>7} {loose_b:>11.0f} {loose_p:>13.0f} {dense_b:>11.0f} {dense_p:>13.0f}")

    print("\nraw pymunk against crushbed's pymunk engine, s per pymunk step (medians, the three "
          "taken in turn on one engine)")
    print(f"  {'bed':>24} {'raw':>9} {'+ check':>9} {'engine':>9} {'ratio':>6}   "
          f"{'2 threads: raw':>15} {'engine':>9} {'ratio':>6}")
    beds = [("standard, jammed (20K)", jammed_standard())]
    beds += [(f"{n} discs, loose", scaled_sim(n).engine) for n in sizes]
    for name, source in beds:
        steps = max(10, min(50, int(5e4 / source.n)))
        raw, chk, eng = overhead(source, steps, False)
        raw2, _, eng2 = overhead(source, steps, True)
        print(f"  {name:>24} {raw:>9.3g} {chk:>9.3g} {eng:>9.3g} {eng / raw:>6.2f}   "
              f"{raw2:>15.3g} {eng2:>9.3g} {eng2 / raw2:>6.2f}")


if __name__ == "__main__":
    main()
