"""`crushbed microscenes`: thesis Figs. 5.7 and 5.16 from the few-disc micro-scenes.

    crushbed microscenes OUT_DIR [--engine ball|pymunk]
    python -m crushbed.cli.microscenes OUT_DIR          (the same)

(Before the command line moved into crushbed/cli/ this was
`python -m crushbed.studies.microscenes OUT_DIR`.)
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence

from crushbed.cli import common


def parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog="crushbed microscenes",
        description="Write thesis Figs. 5.7 and 5.16 from the micro-scenes.")
    p.add_argument("out_dir", help="folder for fig_5_7_three_discs.png and "
                                   "fig_5_16_watermelon_seed.png (created)")
    p.add_argument("--engine", default="ball", choices=["ball", "pymunk"],
                   help="engine (default ball)")
    return p


def main(argv: Sequence[str] | None = None) -> int:
    """`crushbed microscenes OUT_DIR [--engine E]`; 0 done, 2 bad input."""
    return common.guarded(_main, argv)


def _main(argv: Sequence[str] | None) -> int:
    from crushbed.studies import microscenes

    args = parser().parse_args(argv)
    for p in microscenes.write_figures(args.out_dir, args.engine):
        print(p)
    return 0


if __name__ == "__main__":
    sys.exit(main())
