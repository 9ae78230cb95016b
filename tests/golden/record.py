"""Record the golden outputs that refactors must keep (tests/test_golden.py compares them).

    python tests/golden/record.py          # rewrites the files beside it

Run it only when an issue asks for the physics to change, and say in the commit what moved.
Cases: the standard scene on ball (kinematic top wall and spring platen, seeds 0-2; BALL's
explicit dashpots; two dashpot sweeps), one pymunk run (spring platen, seed 0), the chapter-7
scenes on ball (the periodic cell, roller_across, and pinch_rolls with its feed and discharge
for 12,000 cycles), and the two micro-scenes on both engines.

    python tests/golden/record.py CASE ...  # only these cases (the micro-scenes not)
"""

from __future__ import annotations

import shutil
import sys
from pathlib import Path

import numpy as np

HERE = Path(__file__).parent
#: the outputs compared, where a run writes them (discharge.csv: a scene with an outlet)
FILES = ("history.csv", "events.csv", "bed_final.csv", "discharge.csv")

#: case name -> `crushbed run` arguments: the scene, then its options
RUNS = {
    **{f"ball_kinematic_s{s}": ["standard", "--seed", str(s)] for s in range(3)},
    **{f"ball_spring_s{s}": ["standard", "--seed", str(s), "--set", "platen.mode=spring"]
       for s in range(3)},
    "ball_explicit_s0": ["standard", "--set", "engine.ball.implicit_dashpots=false"],
    "ball_sweeps2_s0": ["standard", "--set", "engine.ball.dashpot_sweeps=2"],
    "ball_periodic": ["periodic"],
    "ball_roller_across": ["roller_across"],
    "ball_pinch_rolls": ["pinch_rolls", "--cycles", "12000"],
    "pymunk_spring_s0": ["standard", "--seed", "0", "--engine", "pymunk", "--set",
                         "platen.mode=spring"],
}
ENGINES = ("ball", "pymunk")


def run_case(name: str, out: Path) -> None:
    """Run case `name` of RUNS into folder `out` through the command line."""
    from crushbed.cli import main

    rc = main(["run", *RUNS[name], "--out", str(out), "--no-figures", "--quiet"])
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


def main(cases: list[str]) -> int:
    import tempfile

    unknown = sorted(set(cases) - set(RUNS))
    if unknown:
        print(f"record.py: no case {', '.join(unknown)} (cases: {', '.join(RUNS)})")
        return 2
    with tempfile.TemporaryDirectory() as tmp:
        for name in cases or RUNS:
            run_case(name, Path(tmp) / name)
            dest = HERE / name
            dest.mkdir(exist_ok=True)
            for f in FILES:
                if (Path(tmp) / name / f).exists():
                    shutil.copyfile(Path(tmp) / name / f, dest / f)
            print(f"recorded {name}")
    for engine in ENGINES if not cases else ():
        np.savez_compressed(HERE / f"micro_{engine}.npz", **micro_arrays(engine))
        print(f"recorded micro-scenes on {engine}")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
