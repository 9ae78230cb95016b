"""Record the golden outputs that refactors must keep (tests/test_golden.py compares them).

    python tests/golden/record.py          # rewrites the files beside it

Run it only when an issue asks for the physics to change, and say in the commit what moved.
Cases: the standard scene on ball (kinematic top wall and spring platen, seeds 0-2), one
pymunk run (spring platen, seed 0), and the two micro-scenes on both engines.
"""

from __future__ import annotations

import shutil
import sys
from pathlib import Path

import numpy as np

HERE = Path(__file__).parent
FILES = ("history.csv", "events.csv", "bed_final.csv")

#: case name -> `crushbed run` arguments after "standard"
RUNS = {
    **{f"ball_kinematic_s{s}": ["--seed", str(s)] for s in range(3)},
    **{f"ball_spring_s{s}": ["--seed", str(s), "--set", "platen.mode=spring"] for s in range(3)},
    "pymunk_spring_s0": ["--seed", "0", "--engine", "pymunk", "--set", "platen.mode=spring"],
}
ENGINES = ("ball", "pymunk")


def run_case(name: str, out: Path) -> None:
    """Run case `name` of RUNS into folder `out` through the command line."""
    from crushbed.cli import main

    rc = main(["run", "standard", *RUNS[name], "--out", str(out), "--no-figures", "--quiet"])
    if rc != 0:
        raise RuntimeError(f"golden case {name}: crushbed run exited {rc}")


def micro_arrays(engine: str) -> dict[str, np.ndarray]:
    """What the micro-scenes measure on `engine` (thesis Figs. 5.7 and 5.16)."""
    from crushbed.studies.microscenes import crush_three_discs, squeeze_seed

    out = {}
    for mu in (0.0, 1.0):
        p = crush_three_discs(engine, friction=mu).press
        out.update({f"three_{mu}_s": p.s, f"three_{mu}_force": p.force, f"three_{mu}_x": p.x})
    s = squeeze_seed(engine)
    out.update({"seed_t": s.t, "seed_force": s.force, "seed_x": s.x})
    return out


def main() -> int:
    import tempfile

    with tempfile.TemporaryDirectory() as tmp:
        for name in RUNS:
            run_case(name, Path(tmp) / name)
            dest = HERE / name
            dest.mkdir(exist_ok=True)
            for f in FILES:
                shutil.copyfile(Path(tmp) / name / f, dest / f)
            print(f"recorded {name}")
    for engine in ENGINES:
        np.savez_compressed(HERE / f"micro_{engine}.npz", **micro_arrays(engine))
        print(f"recorded micro-scenes on {engine}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
