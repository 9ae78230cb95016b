"""`crushbed compare`: one scene on several engine configurations, speed against accuracy."""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence
from pathlib import Path

from crushbed.analysis import compare
from crushbed.cli import common


def parser() -> argparse.ArgumentParser:
    ap = argparse.ArgumentParser(prog="crushbed compare", description=compare.__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("scene", nargs="?", default="standard",
                    help="'standard' (default) or a scene .toml file")
    ap.add_argument("--out", type=Path, default=Path("runs/compare"),
                    help="folder for the table, CSV, JSON and charts (default runs/compare)")
    ap.add_argument("--seeds", type=int, default=3, help="seeds 0..N-1 (default 3)")
    ap.add_argument("--smoke", action="store_true",
                    help="two configurations, one seed, 2,000 cycles past jamming (CI size)")
    return ap


def main(argv: Sequence[str] | None = None) -> int:
    """`crushbed compare [SCENE] [--seeds N] [--out DIR] [--smoke]`; 0 done, 2 bad input."""
    return common.guarded(_main, argv)


def _main(argv: Sequence[str] | None) -> int:
    ap = parser()
    args = ap.parse_args(argv)
    if args.seeds < 1:  # no seeds: every statistic would be the mean of nothing
        ap.error(f"--seeds must be at least 1, got {args.seeds}")
    if args.smoke:
        result = compare.smoke_compare(args.scene)
    else:
        result = compare.compare(args.scene, seeds=list(range(args.seeds)))
    for p in compare.write_outputs(result, args.out):
        print(f"wrote {p}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
