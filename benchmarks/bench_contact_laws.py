"""What the contact physics of issue 25 costs against the thesis's linear law, on one dense bed
on one thread: seconds per disc-cycle of the ball kernel under each variant, and the ratio to
the linear law's. Prints a table, asserts nothing.

    python benchmarks/bench_contact_laws.py            # a dense bed of 20,000 discs
    python benchmarks/bench_contact_laws.py --quick    # 5,000 discs, 3 rounds

The bed is bench_threads' dense bed (the standard sizes scaled to N, packed to 0.80, radii
grown 0.01 % so neighbours press), the standard scene's materials, step and damping, the top
wall moving in, no breakage. Variants: the linear law (BALL's); local damping 0.7 instead of
global damping; rolling resistance 0.1 on discs and walls, EPSD2 and CDT; Hertz-Mindlin
(E = 2.2e8, the linear law's FRAC step on the standard scene), alone and with EPSD2. Each
variant is its own engine on the same bed, compiled and warmed first; then, in each of the
rounds, each variant steps for about 0.5 s in turn, and each figure is the median over the
rounds.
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
from bench_scale import SPEED, scene_of  # noqa: E402
from bench_threads import bed_file  # noqa: E402

YOUNG = 2.2e8


def variants(base) -> dict:
    """The scenes to time, by name, from the linear law's `base`."""
    from crushbed.model import Damping

    def mats(**fields):
        return tuple(dataclasses.replace(m, **fields) for m in base.materials)

    rolling = mats(rolling_friction=0.1)
    hertz = {"contact_law": "hertz_mindlin", "materials": mats(young=YOUNG)}
    return {
        "linear": base,
        "linear, local damping 0.7": dataclasses.replace(
            base, damping=Damping(0.0, base.damping.contact, 0.7)),
        "linear, rolling EPSD2 0.1": dataclasses.replace(base, materials=rolling),
        "linear, rolling CDT 0.1": dataclasses.replace(base, materials=rolling,
                                                       rolling_model="cdt"),
        "hertz_mindlin": dataclasses.replace(base, **hertz),
        "hertz_mindlin, rolling EPSD2 0.1": dataclasses.replace(
            base, contact_law="hertz_mindlin", materials=mats(young=YOUNG, rolling_friction=0.1)),
    }


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="5,000 discs, 3 rounds")
    ap.add_argument("--discs", type=int, default=None, help="bed size (20,000)")
    args = ap.parse_args()
    from crushbed.engines import make_engine

    n = args.discs or (5000 if args.quick else 20000)
    rounds = 3 if args.quick else 5
    with tempfile.TemporaryDirectory() as tmp:
        path = bed_file(n, 0.80, Path(tmp))
        base = scene_of(path, "ball", 1)
        engines, cycles = {}, {}
        for name, scene in variants(base).items():
            engine = make_engine(scene, "ball")
            engine.set_wall_motion(scene.wall_index("top"), (0.0, -SPEED), 0.0)
            engine.step(2)  # compile, first lists
            t = time.perf_counter()
            engine.step(5)
            cycles[name] = max(5, int(0.5 / max((time.perf_counter() - t) / 5, 1e-9)))
            engines[name] = engine
        times: dict[str, list[float]] = {name: [] for name in engines}
        for _ in range(rounds):
            for name, engine in engines.items():
                t = time.perf_counter()
                engine.step(cycles[name])
                times[name].append((time.perf_counter() - t) / (cycles[name] * engine.n))
    per = {name: statistics.median(v) for name, v in times.items()}
    print(f"Dense bed of {n} discs, one thread, median of {rounds} rounds "
          "(s a disc-cycle; ratio to the linear law's)\n")
    print("| variant | s a disc-cycle | ratio |")
    print("|---|---|---|")
    for name, v in per.items():
        print(f"| {name} | {v:.3g} | {v / per['linear']:.2f} |")


if __name__ == "__main__":
    main()
