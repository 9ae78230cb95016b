"""Attach a writer of your own to a run: the peak top-wall force and the number of contacts
that carry more than 1e8, every 100 cycles.

    python examples/attach_writer.py            # the standard scene, 23,000 cycles
    python examples/attach_writer.py --smoke    # 2,000 cycles (what the tests run)
"""

import sys

import numpy as np

from crushbed.scenes.scene import load_scene
from crushbed.sim.operations import Writer
from crushbed.sim.simulation import Simulation


class StrongContacts(Writer):
    """Every `trigger` cycles: the top-wall force and the contacts above 1e8."""

    needs = {"contacts", "wall_forces", "walls"}  # fetched once with what the others need

    def __init__(self, trigger, top):
        super().__init__(trigger)
        self.top = top  # the top wall's index
        self.rows = []

    def write(self, state):
        c = state.contacts
        strong = int(np.sum(c.fn[c.unique()] > 1e8))
        self.rows.append((state.cycle, float(state.wall_normal_forces[self.top]), strong))


cycles = 2000 if "--smoke" in sys.argv else 23000
scene = load_scene("standard")
sim = Simulation(scene)
writer = StrongContacts(trigger=100, top=scene.wall_index(scene.top_wall))
sim.operations.writers.append(writer)
sim.run(cycles)
cycle, force, strong = max(writer.rows, key=lambda row: row[1])
print(f"peak top-wall force {force:.3g} at cycle {cycle}, with {strong} contacts above 1e8; "
      f"{sim.n_broken} discs broke")
