"""How much the ensemble runner saves: N standard-scene runs (23,000 cycles, seeds 0..N-1)
serially, on the local process pool, and on a Dask LocalCluster.

    python benchmarks/bench_ensemble.py            # 16 runs, 3 repeats, medians
    python benchmarks/bench_ensemble.py --runs 8 --repeats 1

Prints wall seconds per backend (median over repeats) and the speed-up over serial; the
results of every backend are checked to be the same numbers.
"""

from __future__ import annotations

import argparse
import os
import statistics
import time

from crushbed.analysis import ensemble
from crushbed.scenes.scene import load_scene
from crushbed.sim.simulation import Simulation


def one(seed: int) -> float:
    """The standard scene for one packing; its top-wall force at the end."""
    sim = Simulation(load_scene("standard", {"scene.seed": seed})).run()
    return float(sim.history()["top_force"][-1])


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__)
    p.add_argument("--runs", type=int, default=16)
    p.add_argument("--repeats", type=int, default=3)
    ns = p.parse_args()
    one(0)  # load the compiled kernel in this process
    seeds = list(range(ns.runs))
    backends = {"serial": {"workers": 1}, "process pool": {}, "dask LocalCluster":
                {"scheduler": "local"}}
    times, results = {}, {}
    for name, kw in backends.items():
        t = []
        for _ in range(ns.repeats):
            start = time.perf_counter()
            results[name] = ensemble.run_many(one, seeds, **kw)
            t.append(time.perf_counter() - start)
        times[name] = statistics.median(t)
    assert all(r == results["serial"] for r in results.values()), "backends disagree"
    print(f"{ns.runs} standard runs, {ns.repeats} repeats, {len(os.sched_getaffinity(0))} cores; "
          "medians, same results from every backend")
    for name, t in times.items():
        print(f"  {name:<18} {t:6.2f} s   x{times['serial'] / t:.2f} against serial")


if __name__ == "__main__":
    main()
