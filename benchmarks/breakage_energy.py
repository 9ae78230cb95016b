"""What each break injects: the elastic energy of the fragments' overlaps against the parent's,
and how deep the fragments start overlapped, for both placements (breakage.placement "inside",
DELB's, and "relaxed"). Prints its figures and writes a histogram; asserts nothing.

    python benchmarks/breakage_energy.py                  # seeds 0-4, both frictions
    python benchmarks/breakage_energy.py --seeds 1 --out runs/breakage_energy

For every break of the standard scene (ball engine; friction 0.05, and friction 1.0 with
engine.ball.substeps = 2, the README's high-friction command), the energy in the springs of
every contact of the parent just before the break (normal k_n d^2 / 2 from the geometry, shear
Fs^2 / (2 k_s) from the contact records) and of every contact of its four fragments just after
(normal only: new contacts start with no shear force). Injected = after - before, summed over
the parents of one check, against the work the top wall did on the bed since the previous check
(from history.csv: force times travel, trapezoidal). Also the largest overlap of the parents
and of the fragments, as a fraction of the smaller radius (the engines stop a run at 1.0). A run
that stops says where, and what was measured up to there is kept.
"""

from __future__ import annotations

import argparse
import tempfile
from pathlib import Path

import numpy as np

from crushbed.errors import SimulationError
from crushbed.physics.breakage import largest_overlap
from crushbed.physics.energy import normal_energy, spring_energy
from crushbed.scenes.scene import load_scene
from crushbed.sim.simulation import Simulation
from crushbed.sim.updaters import Breakage

FRICTIONS = {"0.05": {}, "1.0": {"materials.disc.friction": 1.0,
                                 "materials.wall.friction": 1.0, "engine.ball.substeps": 2}}


class MeasuredBreakage(Breakage):
    """The scene's breakage, with the elastic energy around each break recorded."""

    needs = frozenset({"discs", "contacts", "walls"})

    def __init__(self, scene, rng) -> None:
        super().__init__(scene, rng)
        self.scene = scene
        self.checks: list[dict] = []  # one per check that broke something

    def update(self, state, engine) -> bool:
        old = state.discs
        ids = state.records.disc_id.copy()
        n_events = len(state.records.events)
        changed = super().update(state, engine)
        if not changed:
            return False
        new_events = state.records.events[n_events:]
        where = {int(v): k for k, v in enumerate(ids)}
        parents = np.array([where[e["disc_id"]] for e in new_events])
        walls = state.walls
        wmat = [w.material for w in self.scene.walls]
        mats = self.scene.materials
        before = spring_energy(old, state.contacts, mats, walls, wmat, parents)
        new = engine.discs()
        frags = np.arange(len(new["r"]) - 4 * len(parents), len(new["r"]))
        after = normal_energy(new["x"], new["r"], new["material"], mats, walls, wmat, frags)
        self.checks.append({
            "cycle": state.cycle, "breaks": len(parents), "before": before, "after": after,
            "injected": after - before,
            "parent_overlap": float(largest_overlap(old["x"], old["r"], parents, walls).max()),
            "fragment_overlap": float(largest_overlap(new["x"], new["r"], frags, walls).max())})
        return True


def wall_work(rows: list[dict], dt_rows: np.ndarray) -> np.ndarray:
    """Cumulative work of the top wall on the bed at each history row (trapezoidal F dy)."""
    f = np.array([r["top_force"] for r in rows])
    y = dt_rows
    return np.concatenate([[0.0], np.cumsum(0.5 * (f[1:] + f[:-1]) * -np.diff(y))])


def run(seed: int, friction: str, placement: str, out: Path) -> tuple[list[dict], str]:
    scene = load_scene("standard", {"scene.seed": seed, "breakage.placement": placement,
                                    **FRICTIONS[friction]})
    sim = Simulation(scene, out=out)
    k = next(i for i, op in enumerate(sim.operations.updaters) if isinstance(op, Breakage))
    measured = sim.operations.updaters[k] = MeasuredBreakage(scene, sim.rng)
    status = "completed"
    try:
        sim.run()
    except SimulationError as exc:
        status = f"stopped at cycle {sim.cycle}: {str(exc).split(' (stopped')[0]}"
    rows = sim.history_writer.rows
    cycles = np.array([r["cycle"] for r in rows])
    work = wall_work(rows, np.array([r["top_wall_y"] for r in rows]))
    prev = 0.0
    for ch in measured.checks:
        w = float(np.interp(ch["cycle"], cycles, work))
        ch["wall_work"] = w - prev  # since the previous check that broke something
        prev = w
    return measured.checks, status


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--seeds", type=int, default=5)
    ap.add_argument("--out", type=Path, default=None, help="folder for the histogram")
    args = ap.parse_args()
    table: dict[tuple[str, str], list[dict]] = {}
    stops: dict[tuple[str, str], int] = {}
    with tempfile.TemporaryDirectory() as tmp:
        for placement in ("inside", "relaxed"):
            for friction in FRICTIONS:
                key = (friction, placement)
                table[key], stops[key] = [], 0
                for seed in range(args.seeds):
                    checks, status = run(seed, friction, placement,
                                         Path(tmp) / f"{placement}_{friction}_{seed}")
                    table[key] += checks
                    stops[key] += status != "completed"
                    print(f"{placement} friction {friction} seed {seed}: {status}; "
                          f"{len(checks)} checks broke {sum(c['breaks'] for c in checks)} discs")
    print()
    print(f"{'placement':>9} {'friction':>8} {'stops':>5} {'checks':>6} {'breaks':>6} "
          f"{'after/before med':>16} {'inj/work med':>12} {'inj/work max':>12} "
          f"{'parent ovl max':>14} {'fragment ovl max':>16} {'fragment ovl med':>16}")
    for (friction, placement), checks in table.items():
        if not checks:
            continue
        inj = np.array([c["injected"] for c in checks])
        work = np.array([c["wall_work"] for c in checks])
        ratio = inj / np.where(work > 0, work, np.nan)
        share = np.array([c["after"] / c["before"] for c in checks if c["before"] > 0])
        frag = np.array([c["fragment_overlap"] for c in checks])
        print(f"{placement:>9} {friction:>8} {stops[friction, placement]:5d} {len(checks):6d} "
              f"{sum(c['breaks'] for c in checks):6d} {np.median(share):16.3f} "
              f"{np.nanmedian(ratio):12.3g} {np.nanmax(ratio):12.3g} "
              f"{max(c['parent_overlap'] for c in checks):14.3f} {frag.max():16.3f} "
              f"{np.median(frag):16.3f}")
    if args.out is not None:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt

        args.out.mkdir(parents=True, exist_ok=True)
        fig, axes = plt.subplots(1, 2, figsize=(11, 4))
        for (friction, placement), checks in table.items():
            label = f"{placement}, friction {friction}"
            axes[0].hist([c["injected"] / c["wall_work"] for c in checks if c["wall_work"] > 0],
                         bins=30, histtype="step", lw=1.5, label=label)
            axes[1].hist([c["fragment_overlap"] for c in checks], bins=30, histtype="step",
                         lw=1.5, label=label)
        axes[0].set_xlabel("elastic energy a check's breaks inject / wall work since the last")
        axes[1].set_xlabel("largest fragment overlap / smaller radius, just after a break")
        axes[1].axvline(1.0, color="k", lw=0.8)
        for ax in axes:
            ax.set_ylabel("checks that broke discs")
            ax.legend(fontsize=8)
        fig.tight_layout()
        fig.savefig(args.out / "breakage_energy.png", dpi=120)
        print(f"histogram: {args.out / 'breakage_energy.png'}")


if __name__ == "__main__":
    main()
