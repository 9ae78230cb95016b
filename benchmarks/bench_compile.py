"""What compiling the ball engine costs a first run (issue 24 item 5: at most 15 s on this
machine for the first `crushbed run standard`; today every variant compiles at once).

    python benchmarks/bench_compile.py              # 1 round
    python benchmarks/bench_compile.py --rounds 3   # medians of 3

Each round starts from an empty cache folder (CRUSHBED_CACHE_DIR set to a new temporary
folder) and runs, each in a fresh process and in this order, the warm-up of
(a) the standard scene (the box), then in the same cache (b) the periodic cell, (c) the
rollers (roller_across), (d) the standard scene on 2 threads, and (e) the standard scene again
(a warm cache: what every later run pays). A warm-up is `crushbed.engines.warm_up`: a
throwaway engine stepped once and its energy and contacts read, which compiles (or loads)
everything a run's first stop uses. Each process is timed from launch to exit, and the
warm-up alone inside it. Prints a table; asserts nothing (the machine is shared and noisy).
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))

CHILD = """
import json, sys, time
t0 = time.perf_counter()
from crushbed.scenes.scene import load_scene
from crushbed.engines import warm_up
scene = load_scene(sys.argv[1], json.loads(sys.argv[2]))
t1 = time.perf_counter()
warm_up(scene, "ball")
print(json.dumps({"warm_up": time.perf_counter() - t1, "imports": t1 - t0}))
"""

CASES = [
    ("a", "standard", {}, "the standard scene (box), empty cache"),
    ("b", "periodic", {}, "the periodic cell, after (a)"),
    ("c", "roller_across", {}, "rollers, after (a)-(b)"),
    ("d", "standard", {"engine.ball.threads": 2}, "the standard scene on 2 threads, after (a)-(c)"),
    ("e", "standard", {}, "the standard scene again: a warm cache"),
]


def one(scene: str, overrides: dict, cache: str) -> tuple[float, dict]:
    env = dict(os.environ, CRUSHBED_CACHE_DIR=cache,
               PYTHONPATH=os.pathsep.join([ROOT, os.environ.get("PYTHONPATH", "")]))
    env.pop("NUMBA_CACHE_DIR", None)
    env.pop("CRUSHBED_NUMBA_CACHE", None)
    t = time.perf_counter()
    out = subprocess.run([sys.executable, "-c", CHILD, scene, json.dumps(overrides)], env=env,
                         capture_output=True, text=True, check=True).stdout
    return time.perf_counter() - t, json.loads(out.strip().splitlines()[-1])


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--rounds", type=int, default=1)
    ns = ap.parse_args()
    wall: dict[str, list[float]] = {k: [] for k, *_ in CASES}
    warm: dict[str, list[float]] = {k: [] for k, *_ in CASES}
    for r in range(ns.rounds):
        with tempfile.TemporaryDirectory(prefix="bench_compile_") as cache:
            for key, scene, overrides, _ in CASES:
                w, inside = one(scene, overrides, cache)
                wall[key].append(w)
                warm[key].append(inside["warm_up"])
        print(f"  round {r + 1}: " + "  ".join(f"({k}) {wall[k][-1]:.1f} s" for k in wall),
              flush=True)
    print(f"\nbench_compile: {os.cpu_count()} cores, medians of {ns.rounds} round(s), each "
          "from an empty cache\n")
    print("| case | whole process (s) | of which the warm-up (s) |")
    print("|---|---|---|")
    for key, _, _, what in CASES:
        print(f"| ({key}) {what} | {statistics.median(wall[key]):.1f} | "
              f"{statistics.median(warm[key]):.1f} |")


if __name__ == "__main__":
    main()
