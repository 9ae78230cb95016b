"""Run the standard scene on several packings at once, on all local cores (or a Dask cluster:
`run_many(..., scheduler="tcp://host:8786")`), and summarise over seeds.

    python examples/ensemble.py            # 8 seeds, 23,000 cycles each
    python examples/ensemble.py --smoke    # 2 seeds, 1,000 cycles (the tests)
"""

import sys

from crushbed.analysis.ensemble import fmt_stats, geo_stats, run_many
from crushbed.scenes.scene import load_scene
from crushbed.sim.simulation import Simulation

SMOKE = "--smoke" in sys.argv


def final_force(seed: int) -> float:
    """The top-wall force at the end of one packing's run."""
    scene = load_scene("standard", {"scene.seed": seed, "scene.cycles": 1000 if SMOKE else 23000})
    return float(Simulation(scene).run().history()["top_force"][-1])


if __name__ == "__main__":  # worker processes import this file: run only in the parent
    forces = run_many(final_force, range(2 if SMOKE else 8), workers=2 if SMOKE else None)
    print(f"top-wall force at the end over {len(forces)} seeds: {fmt_stats(geo_stats(forces))}")
