"""A scene of your own in code: a narrow box of two disc sizes, pressed by a spring platen,
discs breaking by the maximum shear stress criterion (thesis 4.2, eq. 4.6).

    python examples/own_scene.py            # 20,000 cycles
    python examples/own_scene.py --smoke    # 2,000 cycles (what the tests run)
"""

import sys

from crushbed.scenes.builder import SceneBuilder
from crushbed.sim.simulation import Simulation

scene = (
    SceneBuilder("narrow_box", seed=7)
    .material("glass", kn=1e9, friction=0.3, density=2500.0)
    .box(0.0, 200.0, 0.0, 300.0, material="glass")
    .bed_from_sizes([(12.0, 20), (8.0, 40)], (2.0, 198.0, 2.0, 298.0), material="glass")
    .move_wall("top", (0.0, -1.0))
    .platen(mode="spring", stiffness=5e8)
    .breakage(criterion="max_shear", strength=1e6)
    .cycles(2000 if "--smoke" in sys.argv else 20000)
    .build()
)
sim = Simulation(scene).run()
h = sim.history()
print(f"{scene.name}: {scene.bed.n} discs, top-wall force {h['top_force'][-1]:.3g} at cycle "
      f"{sim.cycle}, {sim.n_broken} discs broken")
