"""Consolidate a bed once, save it, and branch it into low and high friction (thesis 5.3).

    python examples/branch_checkpoint.py            # consolidate to 12,000, branch to 23,000
    python examples/branch_checkpoint.py --smoke    # 400 and 1,000 cycles (the tests)
"""

import sys
import tempfile
from pathlib import Path

from crushbed.scenes.scene import load_scene
from crushbed.sim.simulation import Simulation

branch, end = (400, 1000) if "--smoke" in sys.argv else (12000, 23000)
friction = {"low": 0.05, "high": 1.0}

with tempfile.TemporaryDirectory() as tmp:
    sim = Simulation(load_scene("standard", {"breakage.enabled": False}))
    sim.run(branch)
    saved = sim.save_checkpoint(Path(tmp) / "consolidated")
    for name, mu in friction.items():
        # the thesis's step holds at both frictions: the ball engine's contact dashpots are
        # implicit (docs/stability.md)
        scene = load_scene("standard", {"materials.disc.friction": mu,
                                        "materials.wall.friction": mu})
        run = Simulation.from_checkpoint(saved, scene).run(end - branch)
        h = run.history()
        print(f"{name} friction: top-wall force {h['top_force'][-1]:.3g} at cycle {run.cycle}, "
              f"{run.n_broken} discs broken")
