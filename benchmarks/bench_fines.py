"""What explicit fines cost on the standard scene, against tracked fines. Prints its figures,
asserts nothing (the machine is shared and noisy: the figures are medians).

    python benchmarks/bench_fines.py                     # 5 rounds, seed 0 (the standard scene)
    python benchmarks/bench_fines.py --rounds 3 --seeds 0 1 2

1. The command a user types, `crushbed run standard --no-figures --quiet --out DIR` (23,000
   cycles, ball), and the same with `--set breakage.fines=explicit`: each a fresh process, timed
   from launch to exit, in rounds (one untimed warm-up round first: numba's on-disk cache and
   the page cache filled), the order alternating from round to round so the machine's drift
   falls on both alike. Medians of the rounds, side by side, and the ratio explicit / tracked
   (the median of the rounds' ratios, and the ratio of the medians).
2. Where the difference goes, in this process (the kernel loaded first, one untimed warm-up
   round, then the same rounds): each run's loop time split into the engine's steps and the
   rest (the breakage checks and updates, history rows, checks), the explicit fines' placement
   (physics.breakage.place_fines) timed on its own, and what sets the kernel's cost: the discs
   and sub-steps a cycle at the end, and the kernel's work summed over the run, discs x
   integration steps (million disc-steps), with the time per disc-step.
"""

from __future__ import annotations

import argparse
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

MODES = ("tracked", "explicit")


def command(mode: str, seed: int, out: Path) -> list[str]:
    cmd = [sys.executable, "-m", "crushbed.cli", "run", "standard", "--no-figures", "--quiet",
           "--seed", str(seed), "--out", str(out)]
    return cmd + (["--set", "breakage.fines=explicit"] if mode == "explicit" else [])


def process_time(mode: str, seed: int, tmp: Path) -> float:
    t = time.perf_counter()
    subprocess.run(command(mode, seed, tmp / f"{mode}_{seed}"), check=True,
                   stdout=subprocess.DEVNULL)
    return time.perf_counter() - t


def in_process(mode: str, seed: int) -> dict:
    """One run in this process, its time split (see the module docstring, 2)."""
    from crushbed.engines import warm_up
    from crushbed.physics import breakage
    from crushbed.scenes.scene import load_scene
    from crushbed.sim.simulation import Simulation

    scene = load_scene("standard", {"scene.seed": seed, "breakage.fines": mode})
    sim = Simulation(scene)
    warm_up(scene, sim.engine.name)
    eng = sim.engine
    spent = {"step": 0.0, "place": 0.0, "disc_steps": 0}
    step, place = eng.step, breakage.place_fines

    def timed_step(cycles):
        spent["disc_steps"] += eng.n * eng.substeps * cycles
        t = time.perf_counter()
        try:
            return step(cycles)
        finally:
            spent["step"] += time.perf_counter() - t

    def timed_place(*a, **k):
        t = time.perf_counter()
        try:
            return place(*a, **k)
        finally:
            spent["place"] += time.perf_counter() - t

    eng.step = timed_step
    breakage.place_fines = timed_place
    try:
        t = time.perf_counter()
        sim.run()
        total = time.perf_counter() - t
    finally:
        breakage.place_fines = place
    return {"total": total, **spent, "n": eng.n, "substeps": eng.substeps,
            "broken": sim.n_broken}


def median(values) -> float:
    return statistics.median(values)


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--rounds", type=int, default=5)
    p.add_argument("--seeds", type=int, nargs="+", default=[0])
    args = p.parse_args(argv)
    print(f"crushbed run standard (23,000 cycles, ball), seeds {args.seeds}, {args.rounds} "
          "rounds (medians; one warm-up round first)\n")
    with tempfile.TemporaryDirectory() as tmpdir:
        tmp = Path(tmpdir)
        for seed in args.seeds:
            for mode in MODES:  # warm-up
                process_time(mode, seed, tmp)
            wall = {m: [] for m in MODES}
            for k in range(args.rounds):
                for mode in (MODES if k % 2 == 0 else MODES[::-1]):
                    wall[mode].append(process_time(mode, seed, tmp))
            ratios = [e / t for t, e in zip(wall["tracked"], wall["explicit"], strict=True)]
            print(f"1. seed {seed}: the whole process, launch to exit, s")
            print(f"   {'tracked':>10} {'explicit':>10} {'explicit / tracked':>20}")
            mt, me = median(wall["tracked"]), median(wall["explicit"])
            print(f"   {mt:10.2f} {me:10.2f} {median(ratios):11.2f} (rounds) "
                  f"{me / mt:.2f} (medians)")
            print("   rounds: " + "; ".join(f"{t:.2f} / {e:.2f}" for t, e in
                                            zip(wall["tracked"], wall["explicit"], strict=True)))
            runs = {m: [] for m in MODES}
            for mode in MODES:  # warm-up: this process's first runs load what they use
                in_process(mode, seed)
            for k in range(args.rounds):
                for mode in (MODES if k % 2 == 0 else MODES[::-1]):
                    runs[mode].append(in_process(mode, seed))
            print(f"2. seed {seed}: in this process, s (medians)")
            cols = ("run", "steps", "rest", "placing fines", "discs", "sub-steps", "Mdisc-steps",
                    "ns/disc-step", "broken")
            print("   " + f"{'':10}" + "".join(f"{c:>14}" for c in cols))
            for mode in MODES:
                rs = runs[mode]
                row = [median(r["total"] for r in rs), median(r["step"] for r in rs),
                       median(r["total"] - r["step"] for r in rs),
                       median(r["place"] for r in rs)]
                text = [f"{v:14.3f}" for v in row]
                text += [f"{rs[0]['n']:14d}", f"{rs[0]['substeps']:14d}",
                         f"{rs[0]['disc_steps'] / 1e6:14.1f}",
                         f"{1e9 * median(r['step'] / r['disc_steps'] for r in rs):14.1f}",
                         f"{rs[0]['broken']:14d}"]
                print(f"   {mode:10}" + "".join(text))
            t, e = (median(r["total"] for r in runs[m]) for m in MODES)
            print(f"   explicit / tracked, the run: {e / t:.2f}\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
