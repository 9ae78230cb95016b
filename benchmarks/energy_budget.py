"""How well the energy budget closes on the standard scene, and where the work goes.
Prints its figures, asserts nothing (tests/test_energy.py holds the bounds).

    python benchmarks/energy_budget.py                 # seeds 0-4, both frictions, ball
    python benchmarks/energy_budget.py --seeds 1 --engine pymunk

For each run: the walls' work by 23K, each sink's share of it at 23K (elastic, kinetic, global
damping, contact dashpots, slip, velocity cap, released by breaks) and the largest residual
over the run as a share of the walls' work by the end (docs/energy.md).
"""

from __future__ import annotations

import argparse

import numpy as np

from crushbed.scenes.scene import load_scene
from crushbed.sim.simulation import Simulation

SINKS = [("energy_elastic", "elastic"), ("energy_kinetic", "kinetic"),
         ("loss_global_damping", "global"), ("loss_contact_damping", "dashpots"),
         ("loss_slip", "slip"), ("loss_velocity_cap", "cap")]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, default=5)
    ap.add_argument("--engine", default="ball")
    ap.add_argument("--frictions", type=float, nargs="+", default=[0.05, 1.0])
    args = ap.parse_args()
    head = " ".join(f"{label:>8}" for _, label in SINKS)
    print(f"engine {args.engine}; shares of the walls' work at 23K, %")
    print(f"{'friction':>8} {'seed':>4} {'breaks':>6} {'wall work':>10} {head} {'breaks':>8}"
          f" {'max|residual|':>13}")
    for f in args.frictions:
        worst = []
        for seed in range(args.seeds):
            scene = load_scene("standard", {"materials.disc.friction": f,
                                            "materials.wall.friction": f, "scene.seed": seed})
            sim = Simulation(scene, engine=args.engine).run()
            h = {k: np.asarray(v, float) - float(v[0]) for k, v in sim.history().items()}
            work = sum(v for k, v in h.items() if k.startswith("work_"))
            w = float(work[-1])
            shares = " ".join(f"{100 * h[k][-1] / w:8.2f}" if k in h else f"{'-':>8}"
                              for k, _ in SINKS)
            released = -(h["energy_breakage"][-1] + h["energy_fines"][-1])
            res = float(np.abs(h["energy_residual"]).max()) / w
            worst.append(res)
            print(f"{f:8.2f} {seed:4d} {sim.n_broken:6d} {w:10.3e} {shares} "
                  f"{100 * released / w:8.2f} {100 * res:12.4f}%")
        print(f"{'':8} worst max|residual| at friction {f}: {100 * max(worst):.4f} % of the "
              "walls' work")


if __name__ == "__main__":
    main()
