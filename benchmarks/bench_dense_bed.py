"""Cost of dense beds (scenes.dense.pack_discs, `crushbed bed --dense`): prints its figures,
asserts nothing (machines here are noisy).

    python benchmarks/bench_dense_bed.py            # 1,000 / 10,000 / 100,000 / 1,000,000 discs
    python benchmarks/bench_dense_bed.py --quick    # 1,000 / 10,000 / 100,000
    python benchmarks/bench_dense_bed.py --fractions 0.8 --sizes 1000,10000

For each size, the standard size distribution scaled to N discs (5:10:40:45 of radii 21, 19,
15, 10) is packed into the scaled standard box's width (`scaled_box(N)`, 450 x 250 for 100
discs) with the top lowered to each packing fraction, seeds 0, 1, ... . Each size runs in a
fresh process, so that its peak memory (the process's maximum resident set, the interpreter and
numpy, numba and crushbed's imports included) is its own; the compiled code is loaded from
numba's cache before the clock starts. Printed per size and fraction: the median seconds over
the repeats (min-max), FIRE iterations, random starts, the packing fraction reached and the
largest overlap (measured on the result), the contacts a disc (gaps under 1e-3 of the smallest
radius), the peak memory, and the cycles of travel at the standard 0.5 length/time that the
top wall would need to bring the loose AUTO bed (54 %) down to the same height.

Then, on the standard scene itself (ball engine, breakage on, seeds 0-4): the cycle at which the
top-wall force first reaches 1e9 and the first break, for the AUTO bed in the standard box and
for the same 100 discs packed to 0.78 (the box's top lowered to it, as `crushbed bed --dense
0.78` prints).
"""

from __future__ import annotations

import argparse
import json
import statistics
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]

ONE = """
import json, math, resource, sys, time
import numpy as np
from crushbed.scenes import dense
from crushbed.scenes.generate import STANDARD_SIZES, scaled_box
from crushbed.errors import SceneError
n, repeats = int(sys.argv[1]), int(sys.argv[3])
fractions = [float(f) for f in sys.argv[2].split(",")]
base = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
dense.pack_discs([(1.0, 20)], (0.0, 10.0, 0.0, 10.0), 0)  # load the compiled code
sizes = dense.scaled_sizes(STANDARD_SIZES, n)
x0, x1, y0, y1 = scaled_box(n)
out = {"n": n, "base_mb": base / 1024, "runs": []}
for f in fractions:
    region = dense.dense_region(sizes, f, x0, x1, y0)
    for seed in range(repeats):
        t = time.perf_counter()
        try:
            p = dense.pack_discs(sizes, region, seed)
        except SceneError as e:
            out["runs"].append({"fraction": f, "seed": seed, "refused": str(e),
                                "seconds": time.perf_counter() - t})
            continue
        s = time.perf_counter() - t
        r = p.r
        reach = 1e-3 * r.min()
        order, ncx, ncy, start = dense._cell_order(p.x, r, *region, 2.0 * r.max() + reach)
        pi, pj = dense._pairs(p.x[order], r[order], reach, ncx, ncy, start)
        out["runs"].append({"fraction": f, "seed": seed, "seconds": s,
                            "iterations": p.iterations, "attempts": p.attempts,
                            "reached": p.fraction, "max_overlap": p.max_overlap,
                            "contacts": 2 * len(pi) / n, "height": region[3] - region[2]})
out["peak_mb"] = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
out["loose_height"] = y1 - y0
print(json.dumps(out))
"""

DT = 8.187e-3  # the standard scene's cycle
SPEED = 0.5  # the standard top wall's speed


def measure(n: int, fractions: list[float], repeats: int) -> dict:
    done = subprocess.run([sys.executable, "-c", ONE, str(n), ",".join(map(str, fractions)),
                           str(repeats)], check=True, capture_output=True, text=True, cwd=ROOT)
    return json.loads(done.stdout.strip().splitlines()[-1])


def standard_scene_cycles(fraction: float, seed: int, dense: bool) -> tuple[int, int]:
    """(first cycle with a top-wall force >= 1e9, first cycle with a break) on the standard
    scene, its bed loose (AUTO) or packed to `fraction`; -1: not within 23,000 cycles."""
    import tempfile

    from crushbed.model import Bed
    from crushbed.scenes.dense import dense_region, pack_discs
    from crushbed.scenes.generate import STANDARD_SIZES
    from crushbed.scenes.scene import load_scene, write_bed_csv
    from crushbed.sim.simulation import Simulation

    with tempfile.TemporaryDirectory() as tmp:
        overrides = {"scene.seed": seed}
        if dense:
            region = dense_region(STANDARD_SIZES, fraction, 25.0, 475.0, 25.0)
            p = pack_discs(STANDARD_SIZES, region, seed)
            bed = Path(tmp) / "bed.csv"
            write_bed_csv(bed, Bed(p.x, p.r, 0))
            overrides.update({"bed.region": None, "bed.sizes": None, "bed.file": str(bed),
                              "box.y1": region[3]})
        sim = Simulation(load_scene("standard", overrides))
        top = sim.scene.wall_index("top")
        loaded = broken = -1
        for cycle in range(100, 23001, 100):
            sim.run(100)
            if loaded < 0 and sim.engine.wall_forces()[top][1] >= 1e9:
                loaded = cycle
            if broken < 0 and sim.engine.n > 100:
                broken = cycle
            if loaded >= 0 and broken >= 0:
                break
    return loaded, broken


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--quick", action="store_true", help="no 1,000,000-disc bed")
    ap.add_argument("--sizes", default=None, help="comma-separated disc counts")
    ap.add_argument("--fractions", default="0.8,0.82", help="comma-separated packing fractions")
    args = ap.parse_args()
    sizes = ([int(s) for s in args.sizes.split(",")] if args.sizes
             else [1000, 10000, 100000] + ([] if args.quick else [1000000]))
    fractions = [float(f) for f in args.fractions.split(",")]
    measure(100, [0.5], 1)  # compile into numba's cache, if it is not there yet

    print("dense beds: scaled standard sizes in the scaled box's width (scenes.dense.pack_discs)")
    print(f"  {'discs':>9} {'fraction':>8} {'seconds (median, min-max)':>27} {'iterations':>10} "
          f"{'starts':>6} {'reached':>8} {'overlap':>7} {'contacts':>8} {'peak MB':>8} "
          f"{'wall travel saved':>18}")
    for n in sizes:
        repeats = 5 if n <= 10000 else (3 if n <= 100000 else 1)
        m = measure(n, fractions, repeats)
        for f in fractions:
            runs = [r for r in m["runs"] if r["fraction"] == f and "refused" not in r]
            refused = [r for r in m["runs"] if r["fraction"] == f and "refused" in r]
            for r in refused:
                print(f"  {n:>9,} {f:>8.3f} seed {r['seed']} refused in {r['seconds']:.3g} s: "
                      f"{r['refused']}")
            if not runs:
                continue
            secs = [r["seconds"] for r in runs]
            spread = f"{statistics.median(secs):.3g} ({min(secs):.3g}-{max(secs):.3g})"
            its = int(statistics.median(r["iterations"] for r in runs))
            starts = max(r["attempts"] for r in runs)
            contacts = statistics.median(r["contacts"] for r in runs)
            overlap = max(r["max_overlap"] for r in runs)
            # the loose bed covers 54 %: the wall comes down from its height to the dense one
            travel = m["loose_height"] - runs[0]["height"]
            cycles = travel / (SPEED * DT)
            print(f"  {n:>9,} {f:>8.3f} {spread:>27} {its:>10} {starts:>6} "
                  f"{runs[0]['reached']:>8.4f} {overlap:>7.2g} {contacts:>8.2f} "
                  f"{m['peak_mb']:>8.0f} {f'{cycles:,.0f} cycles':>18}")
        print(f"  {'':>9} (the process before packing: {m['base_mb']:.0f} MB; "
              f"{repeats} seed{'s' if repeats > 1 else ''})")
    print("  the fractions reached are exact (the box is cut to them); overlap is the largest "
          "measured on the result (0: none)")

    seeds = range(2 if args.quick else 5)
    print("\nthe standard scene (ball, breakage on): first cycle with a top-wall force >= 1e9, "
          "first break")
    for label, is_dense in (("AUTO bed (0.54)", False), ("packed to 0.78", True)):
        got = [standard_scene_cycles(0.78, seed, is_dense) for seed in seeds]
        loaded = [g[0] for g in got]
        broken = [g[1] for g in got]
        print(f"  {label:>16}: force 1e9 at {loaded} (median {statistics.median(loaded):,.0f}),"
              f" first break at {broken} (median {statistics.median(broken):,.0f})")


if __name__ == "__main__":
    main()
