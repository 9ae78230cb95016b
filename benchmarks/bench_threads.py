"""Where the ball kernel's threads pay: seconds per cycle on 1 and 2 threads, the same engine
stepped in turn on each (the results are the same to the bit, so alternating changes nothing
but the clock), on dense beds in contact and on loose beds, at several sizes. Prints a table,
with the engine option `threads = "auto"` (the default) beside them.

    python benchmarks/bench_threads.py            # 2,000 to 300,000 discs
    python benchmarks/bench_threads.py --full     # and 1,000,000
    python benchmarks/bench_threads.py --quick    # 2,000 and 20,000 (a smoke run)

The dense beds are bench_scale's (the standard sizes scaled to N, packed to 0.80 by
scenes.dense.pack_discs, radii grown 0.01 % so neighbours press); the loose beds are the same
discs placed at random at a packing fraction of 0.30. The top wall moves in at the standard
speed, no breakage. Each figure is the median of 5 stretches of about 0.5 s on each thread
count, taken in turn (1, 2, 2, 1, ...), after a warm-up stretch on each; then threads = "auto"
on a fresh engine on the same bed: 6 stretches for its trials, then the median of 5 more, and
the thread count it chose (kernel_choice.py; below 20,000 discs it is 1, untimed).
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from bench_scale import GROW, SPEED, scene_of  # noqa: E402


def bed_file(n: int, fraction: float, folder: Path) -> Path:
    """N scaled standard discs packed (dense) or placed at random (loose) at `fraction`."""
    from crushbed.scenes.dense import dense_region, pack_discs, scaled_sizes
    from crushbed.scenes.generate import STANDARD_SIZES, scaled_box

    sizes = scaled_sizes(STANDARD_SIZES, n)
    x0, x1, y0, _ = scaled_box(n)
    packed = pack_discs(sizes, dense_region(sizes, fraction, x0, x1, y0), 0)
    path = folder / f"bed_{n}_{fraction}.npz"
    np.savez(path, x=packed.x, r=packed.r, region=np.array(packed.region))
    return path


def measure(path: Path, rounds: int = 5, target: float = 0.5) -> tuple:
    """(s a cycle on 1 thread, on 2 threads, neighbour pairs a disc, s a cycle on "auto" after
    its trials, the threads "auto" chose) on the bed of `path`."""
    from crushbed.engines import make_engine

    scene = scene_of(path, "ball", 1)
    engine = make_engine(scene, "ball")
    engine.set_wall_motion(scene.wall_index("top"), (0.0, -SPEED), 0.0)
    engine.step(2)
    t = time.perf_counter()
    engine.step(2)
    cycles = max(2, int(target / max((time.perf_counter() - t) / 2, 1e-9)))
    times = {1: [], 2: []}
    for threads in (1, 2):  # warm-up of each kernel
        engine._threads_option = threads
        engine.step(cycles)
    for k in range(rounds):
        for threads in ((1, 2) if k % 2 == 0 else (2, 1)):
            engine._threads_option = threads
            t = time.perf_counter()
            engine.step(cycles)
            times[threads].append((time.perf_counter() - t) / cycles)
    pairs = len(engine._pi) / engine.n
    # threads = "auto" on the same bed: its own trials first, then the stretches it chose
    auto = make_engine(scene_of(path, "ball", "auto"), "ball")
    auto.set_wall_motion(scene.wall_index("top"), (0.0, -SPEED), 0.0)
    auto_times = []
    for k in range(6 + rounds):
        t = time.perf_counter()
        auto.step(cycles)
        if k >= 6:
            auto_times.append((time.perf_counter() - t) / cycles)
    return (statistics.median(times[1]), statistics.median(times[2]), pairs,
            statistics.median(auto_times), auto.threads())


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--full", action="store_true", help="add 1,000,000 discs")
    ap.add_argument("--quick", action="store_true", help="2,000 and 20,000 discs only")
    args = ap.parse_args()
    sizes = [2000, 20000] if args.quick else [2000, 5000, 10000, 30000, 100000, 300000]
    if args.full:
        sizes.append(1000000)
    import tempfile

    print(f"radii grown by {GROW} on the dense beds; medians of 5 stretches of ~0.5 s")
    print("| bed | discs | pairs a disc | 1 thread, s a cycle | 2 threads | speed-up "
          "| \"auto\" | its choice |")
    print("|---|---|---|---|---|---|---|---|")
    with tempfile.TemporaryDirectory() as tmp:
        for fraction, label in ((0.80, "dense"), (0.30, "loose")):
            for n in sizes:
                one, two, pairs, auto, chose = measure(bed_file(n, fraction, Path(tmp)))
                print(f"| {label} | {n:,} | {pairs:.2f} | {one:.3e} | {two:.3e} | "
                      f"{one / two:.2f}x | {auto:.3e} | {chose} |", flush=True)


if __name__ == "__main__":
    main()
