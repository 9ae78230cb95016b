"""Speed of the ball engine: prints its figures, asserts nothing (machines here are noisy).

    python benchmarks/bench_ball.py            # full: 5 repeats, beds of 100, 1,000, 10,000
    python benchmarks/bench_ball.py --quick    # 1 repeat, beds of 100 and 1,000

1. The standard scene (thesis Appendix C, low friction, max normal stress, breakage every 250
   cycles) run 23,000 cycles end to end in this process: median and spread of the run time, and
   the first-run times of a fresh process with the compiled kernel cached and with an empty
   cache (numba compiles the kernel once and caches it on disk).
2. Cost per disc-cycle for scaled standard beds of 100, 1,000 and 10,000 discs (same size
   distribution and packing fraction, box scaled), no breakage, in two states: as placed
   (loose, the wall still) and after the top wall has been driven in by 33 % of the box height
   at 2 units/s with no global damping (which would otherwise load the top of a large bed by
   drag before its bottom is reached), then timed with the wall at the standard 0.5 units/s
   (dense: jammed through the whole height, about 3 contacts a disc).
3. The contact dashpots' integration on the same states (the loose and dense beds of 2, each
   restored before each timing): BALL's explicit dashpots (engine option implicit_dashpots =
   false), the implicit ones without the Jacobi sweep (dashpot_sweeps = 0) and with the
   default one sweep; seconds per disc-cycle and the ratio to the explicit ones
   (docs/stability.md, "Implicit contact dashpots").
"""

from __future__ import annotations

import argparse
import dataclasses
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from crushbed.engines import make_engine
from crushbed.model import Bed, Breakage, LoadStep, Scene
from crushbed.scenes.generate import place_discs, scaled_box, scaled_region, scaled_standard_sizes
from crushbed.scenes.scene import load_scene
from crushbed.sim.simulation import Simulation

ROOT = Path(__file__).resolve().parents[1]
FIRST_RUN = """
import time; t = time.perf_counter()
from crushbed.scenes.scene import load_scene
from crushbed.sim.simulation import Simulation
Simulation(load_scene("standard")).run(23000)
print(time.perf_counter() - t)
"""


def standard_run(seed: int) -> tuple[float, int]:
    scene = load_scene("standard", {"scene.seed": seed})
    sim = Simulation(scene)
    t = time.perf_counter()
    sim.run(23000)
    return time.perf_counter() - t, sim.engine.n


def first_run(cache_dir: str | None) -> float:
    env = dict(os.environ)
    if cache_dir is not None:
        env["NUMBA_CACHE_DIR"] = cache_dir
    t = time.perf_counter()
    subprocess.run([sys.executable, "-c", FIRST_RUN], check=True, env=env, cwd=ROOT,
                   capture_output=True)
    return time.perf_counter() - t


def scaled_sim(n_discs: int, seed: int = 0) -> Simulation:
    """A scaled standard bed whose top wall moves down at 2 units/s."""
    std = load_scene("standard")
    x0, x1, y0, y1 = scaled_box(n_discs)
    from crushbed.scenes.generate import box_walls

    x, r = place_discs(scaled_standard_sizes(n_discs), scaled_region(n_discs), seed)
    scene = Scene(
        name=f"scaled_{n_discs}", bed=Bed(x, r, 0), walls=box_walls(x0, x1, y0, y1, 1),
        materials=std.materials, timestep=std.timestep,
        damping=dataclasses.replace(std.damping, global_=0.0),
        breakage=Breakage(enabled=False), velocity_cap=std.velocity_cap,
        loading=[LoadStep(0, "top", (0.0, -2.0))], sample_interval=500,
    )
    return Simulation(scene)


def timed(sim: Simulation, cycles: int, repeats: int, speed: float) -> tuple[float, float]:
    """Median seconds per disc-cycle and mean contacts per disc over `repeats` timings, with
    the top wall moving down at `speed`."""
    top = sim.scene.wall_index("top")
    sim.engine.set_wall_motion(top, (0.0, -speed), 0.0)
    times = []
    for _ in range(repeats):
        t = time.perf_counter()
        sim.engine.step(cycles)
        times.append(time.perf_counter() - t)
    c = sim.engine.contacts()
    sim.engine.set_wall_motion(top, (0.0, -2.0), 0.0)
    return statistics.median(times) / (cycles * sim.engine.n), len(c) / sim.engine.n


def compress(sim: Simulation, n_discs: int) -> None:
    """Drive the top wall in by a third of the box height at 2 units/s: the dense state."""
    x0, x1, y0, y1 = scaled_box(n_discs)
    sim.engine.set_wall_motion(sim.scene.wall_index("top"), (0.0, -2.0), 0.0)
    sim.run(int(0.33 * (y1 - y0) / (2.0 * sim.engine.dt)))


def per_disc_cycle(n_discs: int, cycles: int, repeats: int) -> tuple[tuple, tuple]:
    sim = scaled_sim(n_discs)
    loose = timed(sim, cycles, repeats, 0.0)
    compress(sim, n_discs)
    return loose, timed(sim, cycles, repeats, 0.5)


#: the dashpot integrations compared in section 3: name -> ball engine options
DASHPOTS = {"explicit": {"implicit_dashpots": False},
            "implicit, 0 sweeps": {"dashpot_sweeps": 0},
            "implicit, 1 sweep": {}}


def dashpot_costs(n_discs: int, cycles: int, repeats: int) -> dict:
    """Section 3: {(state, dashpot name): median s/disc-cycle} on the loose and dense states of
    a scaled bed, each engine restored to the same state before each timing, interleaved."""
    sim = scaled_sim(n_discs)
    states = {"loose": sim.engine.get_state()}
    compress(sim, n_discs)
    states["dense"] = sim.engine.get_state()
    top = sim.scene.wall_index("top")
    engines = {k: make_engine(dataclasses.replace(sim.scene, engine_options={"ball": o}))
               for k, o in DASHPOTS.items()}
    times = {(s, k): [] for s in states for k in engines}
    for _ in range(repeats):
        for s, state in states.items():
            for k, eng in engines.items():
                eng.set_state(state)
                eng.set_wall_motion(top, (0.0, -0.5 if s == "dense" else 0.0), 0.0)
                t = time.perf_counter()
                eng.step(cycles)
                times[(s, k)].append((time.perf_counter() - t) / (cycles * n_discs))
    return {key: statistics.median(v) for key, v in times.items()}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--quick", action="store_true", help="one repeat, no 10,000-disc bed")
    args = ap.parse_args()
    repeats = 1 if args.quick else 5

    standard_run(0)  # warm up: load the compiled kernel
    print("standard scene, 23,000 cycles with breakage (ball engine, this process)")
    times = []
    for seed in range(repeats):
        t, n = standard_run(seed)
        times.append(t)
        print(f"  seed {seed}: {t:.3f} s, {n} discs at the end")
    print(f"  median {statistics.median(times):.3f} s  (min {min(times):.3f}, "
          f"max {max(times):.3f})")
    print(f"  first run in a fresh process, kernel cached: {first_run(None):.2f} s")
    with tempfile.TemporaryDirectory() as empty:
        print(f"  first run in a fresh process, empty cache (compiles): {first_run(empty):.2f} s")

    sizes = [100, 1000] if args.quick else [100, 1000, 10000]
    print("\ncost per disc-cycle, scaled standard bed, no breakage (median of the repeats)")
    print(f"  {'discs':>7} {'loose s/disc-cycle':>19} {'contacts/disc':>14} "
          f"{'dense s/disc-cycle':>19} {'contacts/disc':>14}")
    for n in sizes:
        cycles = max(100, int(1e5 / n))
        (lp, lc), (dp, dc) = per_disc_cycle(n, cycles, repeats)
        print(f"  {n:>7} {lp:>19.3g} {lc:>14.2f} {dp:>19.3g} {dc:>14.2f}")

    print("\ncontact dashpots, same states: s/disc-cycle (ratio to explicit), median of the "
          "repeats")
    print(f"  {'discs':>7} {'state':>6} " + " ".join(f"{k:>24}" for k in DASHPOTS))
    for n in sizes:
        cost = dashpot_costs(n, max(100, int(1e5 / n)), repeats)
        for s in ("loose", "dense"):
            base = cost[(s, "explicit")]
            cells = " ".join(f"{f'{cost[(s, k)]:.3g} ({cost[(s, k)] / base:.2f})':>24}"
                             for k in DASHPOTS)
            print(f"  {n:>7} {s:>6} {cells}")


if __name__ == "__main__":
    main()
