"""`crushbed figures`: regenerate every thesis figure into docs/figures/."""

from __future__ import annotations

import argparse
import sys
import time
from collections.abc import Sequence
from pathlib import Path

from crushbed.cli import common
from crushbed.engines import ENGINES
from crushbed.studies import figures


def parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="crushbed figures", description=figures.__doc__,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--out", type=Path, default=Path("docs/figures"),
                   help="folder for the PNGs (default docs/figures)")
    p.add_argument("--engine", choices=ENGINES, default="ball", help="engine (default ball)")
    p.add_argument("--smoke", action="store_true",
                   help="run the studies a few hundred cycles only (checks the code paths)")
    common.add_ensemble_arguments(p)
    return p


def main(argv: Sequence[str] | None = None) -> int:
    """`crushbed figures [options]`; 0 done, 1 a figure missing or the ensemble failed,
    2 bad input."""
    return common.guarded(_main, argv)


def _main(argv: Sequence[str] | None) -> int:
    from crushbed.analysis import ensemble

    p = parser()
    ns = p.parse_args(argv)
    if ns.out.exists() and not ns.out.is_dir():
        p.error(f"--out {ns.out} is a file, not a folder")
    started = time.perf_counter()
    try:
        paths = figures.write_all(ns.out, ns.engine, progress=True, smoke=ns.smoke,
                                  **common.ensemble_kwargs(ns))
    except (ensemble.EnsembleError, ConnectionError, ImportError, ValueError) as exc:
        print(f"crushbed figures: error: {exc}", file=sys.stderr)
        return 1
    missing = [n for n in figures.CAPTIONS if not (ns.out / n).exists()]
    g = figures.gallery(ns.out, paths)
    print(f"crushbed figures: {len(paths)} figures in {ns.out} ({time.perf_counter() - started:.0f}"
          f" s); captions in {g}")
    if missing:
        print(f"crushbed figures: not written: {', '.join(missing)}")
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
