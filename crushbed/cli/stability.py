"""`crushbed stability`: map where each engine stays physical."""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence
from pathlib import Path

from crushbed.analysis import stability
from crushbed.analysis.stability import BedSpec
from crushbed.cli import common
from crushbed.engines import ENGINES, core_engines


def parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog="crushbed stability",
        description="Map where each engine stays physical over timestep multiple, contact "
                    "stiffness, mass ratio and wall speed; writes stability_<engine>.png/.csv.")
    p.add_argument("--engine", choices=(*ENGINES, "all"), default="all",
                   help="an engine, or all the core engines (default: all)")
    p.add_argument("--out", type=Path, default=Path("docs/figures"), help="output folder")
    p.add_argument("--smoke", action="store_true", help="a tiny grid (CI)")
    p.add_argument("--processes", type=int, default=None, help="worker processes (all cores)")
    p.add_argument("--cycles", type=int, default=None, help="cycles per cell (3000; smoke 600)")
    p.add_argument("--friction", type=float, default=BedSpec.friction,
                   help="friction of discs and walls (0.05, the standard low friction)")
    p.add_argument("--velocity-cap", type=float, default=BedSpec.velocity_cap,
                   help="velocity cap, length/time (0: off; the standard scene uses 5)")
    p.add_argument("--dt-reference", choices=("smallest", "largest"),
                   default=BedSpec.dt_reference,
                   help="whose FRAC rule f multiplies: the smallest disc (default) or the "
                        "largest (the step pymunk keeps after breakage)")
    p.add_argument("--suffix", default="", help="appended to the file names")
    return p


def main(argv: Sequence[str] | None = None) -> int:
    """`crushbed stability [options]`; 0 done, 2 bad input."""
    return common.guarded(_main, argv)


def _main(argv: Sequence[str] | None) -> int:
    args = parser().parse_args(argv)
    spec = BedSpec(friction=args.friction, velocity_cap=args.velocity_cap,
                   dt_reference=args.dt_reference)
    engines = core_engines() if args.engine == "all" else (args.engine,)
    for engine in engines:
        m = stability.write_map(engine, args.out, smoke=args.smoke, cycles=args.cycles,
                                processes=args.processes, spec=spec, suffix=args.suffix,
                                progress=sys.stderr.isatty())
        print(f"{engine}: {len(m['rows'])} cells in {m['seconds']:.1f} s: "
              + ", ".join(f"{k} {v}" for k, v in m["counts"].items())
              + f"; {m['path']}.png/.csv")
    return 0


if __name__ == "__main__":
    sys.exit(main())
