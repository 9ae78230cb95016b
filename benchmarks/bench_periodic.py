"""What the periodic cell costs: seconds per disc-cycle of the same bed in the box (four walls,
the top one moving in) and in a periodic cell (the box's interior as the primary cell, its
height shrinking at the rate the wall starts at), ball engine, one thread, side by side.

    python benchmarks/bench_periodic.py            # 1,000 and 10,000 discs
    python benchmarks/bench_periodic.py --quick    # 1,000 (a smoke run)
    python benchmarks/bench_periodic.py --full     # and 100,000

The beds are bench_scale's (the standard sizes scaled to N, packed to 0.80 by
scenes.dense.pack_discs inside the box, radii grown 0.01 %, so that they press on each other;
packed against walls, no disc overlaps another across the cell's sides). No breakage. Each
figure is the median of 5 stretches of about 0.5 s, taken in turn (box, cell, cell, box, ...)
after a warm-up stretch of each; the cell's extra work (the nearest image of each pair, the
mean field in the relative velocity, the stress sum, the strain of every position and the
wrap) is what the ratio shows.
"""

from __future__ import annotations

import argparse
import dataclasses
import statistics
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from bench_scale import SPEED, pack, scene_of  # noqa: E402


def engines(bed: Path):
    """(box engine, cell engine) on the bed of `bed`."""
    from crushbed.engines import make_engine
    from crushbed.model import Cell

    box = scene_of(bed, "ball", 1)
    top = box.wall_index("top")
    x0, y0 = box.walls[0].point
    x1 = x0 + box.walls[0].length
    y1 = float(box.walls[top].point[1])
    cell = dataclasses.replace(
        box, walls=[], loading=[], platen=dataclasses.replace(box.platen, mode="kinematic"),
        cell=Cell(x0=float(x0), x1=float(x1), y0=float(y0), y1=y1, path="uniaxial",
                  strain_rate=SPEED / (y1 - y0)))
    a = make_engine(box, "ball")
    a.set_wall_motion(top, (0.0, -SPEED), 0.0)
    b = make_engine(cell, "ball")
    b.set_cell_loading(True)
    return a, b


def measure(bed: Path, rounds: int = 5, target: float = 0.5) -> tuple[float, float, int]:
    """(s a disc-cycle in the box, in the cell, discs)."""
    box, cell = engines(bed)
    for e in (box, cell):
        e.step(2)
    t = time.perf_counter()
    box.step(2)
    cycles = max(2, int(target / max((time.perf_counter() - t) / 2, 1e-9)))
    for e in (box, cell):
        e.step(cycles)
    times = {"box": [], "cell": []}
    for k in range(rounds):
        for name in (("box", "cell") if k % 2 == 0 else ("cell", "box")):
            e = box if name == "box" else cell
            t = time.perf_counter()
            e.step(cycles)
            times[name].append((time.perf_counter() - t) / cycles / e.n)
    return statistics.median(times["box"]), statistics.median(times["cell"]), box.n


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="1,000 discs only")
    ap.add_argument("--full", action="store_true", help="add 100,000 discs")
    args = ap.parse_args()
    sizes = [1000] if args.quick else [1000, 10000] + ([100000] if args.full else [])
    print("| discs | box, s a disc-cycle | periodic cell | cell / box |")
    print("|---|---|---|---|")
    with tempfile.TemporaryDirectory() as tmp:
        for n in sizes:
            bed, _ = pack(n, Path(tmp))
            box, cell, n_discs = measure(bed)
            print(f"| {n_discs:,} | {box:.3e} | {cell:.3e} | {cell / box:.2f} |", flush=True)


if __name__ == "__main__":
    main()
