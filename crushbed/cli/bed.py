"""`crushbed bed`: write a generated bed as CSV."""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence
from pathlib import Path

from crushbed.cli import common


def parser() -> argparse.ArgumentParser:
    b = argparse.ArgumentParser(prog="crushbed bed",
                                description="Generate a bed as BALL's AUTO does and write it as "
                                            "CSV (x,y,r). Run it with: crushbed run standard "
                                            "--bed FILE")
    b.add_argument("--seed", type=int, default=0, help="placement seed (default 0)")
    b.add_argument("--out", type=Path, required=True, help="CSV file to write")
    b.add_argument("--scene", default="standard", help="scene whose bed to generate")
    return b


def main(argv: Sequence[str] | None = None) -> int:
    """`crushbed bed --out FILE [--seed N] [--scene SCENE]`; 0 done, 2 bad input."""
    return common.guarded(_main, argv)


def _main(argv: Sequence[str] | None) -> int:
    from crushbed.build.scene import load_scene, write_bed_csv

    args = parser().parse_args(argv)
    scene = load_scene(args.scene, {"scene.seed": args.seed})
    write_bed_csv(args.out, scene.bed)
    print(f"crushbed: wrote {scene.bed.n} discs (seed {args.seed}) to {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
