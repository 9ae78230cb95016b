"""`crushbed study NAME`: one of the thesis's Chapter 5 studies over many packings.

`python -m scenarios.NAME [options]` is the same command (`main([NAME, *options])`).
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence
from pathlib import Path

from crushbed.cli import common

USAGE = ("usage: crushbed study NAME [--seeds N] [--engine E] [--set KEY=VALUE] [--smoke] "
         "[--out DIR] [--workers N] [--scheduler ADDRESS]")


def parser(name: str, description: str | None) -> argparse.ArgumentParser:
    """The command line every study shares: seeds, engine, size, output, where to run."""
    from crushbed.engines import ENGINES
    from crushbed.studies.common import SMOKE

    p = argparse.ArgumentParser(prog=f"crushbed study {name}", description=description,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--seeds", type=int, default=10,
                   help="number of packings (seeds first-seed ... first-seed + N - 1; "
                        "default 10)")
    p.add_argument("--first-seed", type=int, default=0, help="first seed (default 0)")
    p.add_argument("--engine", choices=ENGINES, default="ball", help="engine (default ball)")
    p.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                   help="a scene key every run of the study takes, e.g. --set "
                        "scene.contact_law=hertz_mindlin --set materials.disc.young=2.2e8, or "
                        "--set materials.disc.rolling_friction=0.1 (the study's own settings, "
                        "its frictions and criteria, still apply over it)")
    p.add_argument("--smoke", action="store_true",
                   help=f"a few hundred cycles ({SMOKE.branch} + {SMOKE.end - SMOKE.branch}): "
                        "checks the code paths, measures nothing")
    p.add_argument("--out", type=Path, default=None,
                   help="output folder for the table, per-seed CSV and figures "
                        "(default runs/study_<name>)")
    p.add_argument("--no-figures", action="store_true", help="write the table and CSV only")
    common.add_ensemble_arguments(p)
    return p


def main(argv: Sequence[str] | None = None) -> int:
    """`crushbed study NAME [options]` (no NAME, or --help: the list of studies); 0 done,
    1 the ensemble failed, 2 bad input."""
    return common.guarded(_main, argv)


def _main(argv: Sequence[str] | None) -> int:
    from crushbed import studies

    argv = list(sys.argv[1:] if argv is None else argv)
    if not argv or argv[0] in ("-h", "--help"):
        print(USAGE + "\n\nstudies:")
        for k, v in studies.STUDIES.items():
            print(f"  {k:<24} {v}")
        return 0
    return run(argv[0], argv[1:])


def run(name: str, argv: Sequence[str]) -> int:
    """Study `name` with the options `argv`."""
    from crushbed import studies
    from crushbed.analysis import ensemble
    from crushbed.studies import common as study_common

    study = studies.load(name)  # ValueError naming the studies if unknown
    p = parser(name, study.__doc__)
    ns = p.parse_args(argv)
    if ns.seeds < 1:
        p.error(f"--seeds must be at least 1, got {ns.seeds}")
    if ns.first_seed < 0:
        p.error(f"--first-seed must be 0 or more, got {ns.first_seed}")
    # a study with its own length maps these in task()
    plan = study_common.SMOKE if ns.smoke else study_common.FULL
    physics = common.parse_overrides(ns.set)
    if physics:  # a bad key or value is one line here, not an error in every worker
        from crushbed.scenes.scene import load_scene

        load_scene("standard", physics)
    seeds = list(range(ns.first_seed, ns.first_seed + ns.seeds))
    out = ns.out or Path("runs") / f"study_{name}"
    if out.exists() and not out.is_dir():
        p.error(f"--out {out} is a file, not a folder")
    try:
        done = study_common.run_and_write(study, seeds, out, engine=ns.engine, plan=plan,
                                          figures=not ns.no_figures, progress=True,
                                          physics=physics, **common.ensemble_kwargs(ns))
    except (ensemble.EnsembleError, ConnectionError, ImportError, ValueError) as exc:
        # a cluster that cannot be reached, or seeds that failed: say which, without a trace
        print(f"crushbed study {name}: error: {exc}", file=sys.stderr)
        return 1
    path = done["table"]
    print(path.read_text())
    print(f"wrote {path}, {done['per_seed']} and {len(done['figures'])} figures in {out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
