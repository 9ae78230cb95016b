"""The ball kernel's loop, this checkout against another, back to back (issue 24's figures).

    git worktree add /tmp/before ad2ce6b
    python benchmarks/bench_kernel_ab.py --before /tmp/before              # the scenes
    python benchmarks/bench_kernel_ab.py --before /tmp/before --beds 30000  # and dense beds

1. The packaged scenes (standard with and without breakage, periodic, roller_across): each run
   in a fresh process, once on each checkout in turn (the order alternating from round to
   round, so the machine's drift falls on both), timing `engine.step` inside
   `Simulation.run` (the kernel's loop alone; a first untimed step loads the compiled kernel).
2. With --beds, bench_threads' dense beds of those sizes: seconds a disc-cycle on one thread
   for both checkouts and on two threads for this one (medians of 5 stretches of about
   0.5 s after a warm-up).

Prints medians and ratios; asserts nothing (the machine is shared and noisy). Each checkout
compiles into its own cache folder (crushbed.cache names it by the kernel sources).
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent

OLD_NAMES = """
import importlib, os, sys
import crushbed
# a checkout from before crushbed/build/ became crushbed/scenes/ (issue 24; test the folder:
# an editable install of another checkout would lend its crushbed.scenes)
if not os.path.isdir(os.path.join(os.path.dirname(crushbed.__file__), "scenes")):
    import crushbed.build
    sys.modules["crushbed.scenes"] = crushbed.build
    for m in ("scene", "generate", "dense", "builder", "checks"):
        sys.modules["crushbed.scenes." + m] = importlib.import_module("crushbed.build." + m)
"""

SCENE_CHILD = OLD_NAMES + """
import json, sys, time
from crushbed.scenes.scene import load_scene
from crushbed.sim.simulation import Simulation
import crushbed.engines.ball.engine as be
spent = [0.0]
step = be.BallEngine.step
def timed(self, cycles):
    t = time.perf_counter()
    try:
        return step(self, cycles)
    finally:
        spent[0] += time.perf_counter() - t
be.BallEngine.step = timed
sim = Simulation(load_scene(sys.argv[1], {"breakage.enabled": sys.argv[2] == "1"}))
sim.engine.step(1)
spent[0] = 0.0
sim.run()
print(json.dumps({"loop": spent[0]}))
"""

BED_CHILD = OLD_NAMES + """
import json, statistics, sys, time
from pathlib import Path
sys.path.insert(0, sys.argv[3])
from bench_scale import SPEED, scene_of
from crushbed.engines import make_engine
scene = scene_of(Path(sys.argv[1]), "ball", int(sys.argv[2]))
e = make_engine(scene, "ball")
e.set_wall_motion(scene.wall_index("top"), (0.0, -SPEED), 0.0)
e.step(2)
t = time.perf_counter(); e.step(2); per = (time.perf_counter() - t) / 2
cycles = max(2, int(0.5 / per))
times = []
for _ in range(5):
    t = time.perf_counter(); e.step(cycles); times.append((time.perf_counter() - t) / cycles / e.n)
print(json.dumps({"per_disc_cycle": statistics.median(times)}))
"""

SCENES = [("standard", "0"), ("standard", "1"), ("periodic", "1"), ("roller_across", "1")]


def child(code: str, args: list[str], checkout: Path) -> dict:
    env = dict(os.environ, PYTHONPATH=str(checkout))
    out = subprocess.run([sys.executable, "-c", code, *args], env=env, capture_output=True,
                         text=True, cwd="/", check=True).stdout
    return json.loads(out.strip().splitlines()[-1])


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--before", type=Path, required=True, help="the other checkout's root")
    ap.add_argument("--rounds", type=int, default=5)
    ap.add_argument("--beds", default="", help="dense bed sizes, e.g. 30000,100000")
    args = ap.parse_args()
    pair = [("before", args.before.resolve()), ("after", ROOT)]
    got: dict = {}
    for k in range(args.rounds):
        for scene in SCENES:
            for name, root in pair if k % 2 == 0 else pair[::-1]:
                got.setdefault((scene, name), []).append(
                    child(SCENE_CHILD, list(scene), root)["loop"])
    print(f"kernel loop (s, medians of {args.rounds} rounds)")
    print("| scene | breakage | before | after | after / before |")
    print("|---|---|---|---|---|")
    for scene in SCENES:
        b, a = (statistics.median(got[(scene, n)]) for n in ("before", "after"))
        print(f"| {scene[0]} | {'yes' if scene[1] == '1' else 'no'} | {b:.3f} | {a:.3f} | "
              f"{a / b:.2f}x |")
    if not args.beds:
        return
    sys.path.insert(0, str(HERE))
    import tempfile

    from bench_threads import bed_file

    print("\ndense beds (s a disc-cycle)")
    print("| discs | before, 1 thread | after, 1 thread | after, 2 threads | 2 threads' speed-up |")
    print("|---|---|---|---|---|")
    with tempfile.TemporaryDirectory() as tmp:
        for n in (int(s) for s in args.beds.split(",")):
            path = str(bed_file(n, 0.80, Path(tmp)))
            b = child(BED_CHILD, [path, "1", str(HERE)], pair[0][1])["per_disc_cycle"]
            a1 = child(BED_CHILD, [path, "1", str(HERE)], ROOT)["per_disc_cycle"]
            a2 = child(BED_CHILD, [path, "2", str(HERE)], ROOT)["per_disc_cycle"]
            print(f"| {n:,} | {b:.3e} | {a1:.3e} | {a2:.3e} | {a1 / a2:.2f}x |", flush=True)


if __name__ == "__main__":
    main()
