"""`crushbed demo`: the standard thesis scene as an animation, the first thing to run."""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence
from pathlib import Path

from crushbed.analysis import demo
from crushbed.cli import common
from crushbed.engines import ENGINES
from crushbed.errors import SceneError
from crushbed.plot.animation import FIGSIZE


def parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog="crushbed demo",
        description="Run the standard thesis scene once and write it as an animation.\n\n"
                    + demo.__doc__.split("\n\n")[2],
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument("--out", type=Path, default=None,
                   help=f"animation file, .gif or .mp4 (default {demo.DEFAULT_OUT}, or .mp4 "
                        "with --format mp4)")
    p.add_argument("--format", choices=demo.FORMATS, default=None,
                   help="gif (default; Pillow) or mp4 (needs ffmpeg on PATH)")
    p.add_argument("--seed", type=common.int_at_least(0), default=0,
                   help="seed of the bed (default 0)")
    p.add_argument("--engine", choices=ENGINES, default=None,
                   help="simulation engine (default: the scene's, ball)")
    p.add_argument("--cycles", type=common.int_at_least(1), default=None,
                   help="cycles to run (default: the scene's; 23,000 for standard)")
    p.add_argument("--frames", type=common.int_at_least(2), default=demo.DEFAULT_FRAMES,
                   help=f"frames in the animation (default {demo.DEFAULT_FRAMES})")
    p.add_argument("--fps", type=common.float_range(0.0, strict=True), default=demo.DEFAULT_FPS,
                   help=f"frames per second (default {demo.DEFAULT_FPS:g})")
    p.add_argument("--friction", type=common.float_range(0.0, strict=False), default=None,
                   help="friction coefficient of every material (thesis: 0.05 low, 1.0 high)")
    p.add_argument("--dpi", type=common.int_at_least(10), default=demo.DPI,
                   help=f"resolution; a frame is {FIGSIZE[0]:g} x {FIGSIZE[1]:g} "
                        f"inches (default {demo.DPI})")
    p.add_argument("--no-network", action="store_true", help="do not draw the contact forces")
    p.add_argument("--no-window", action="store_true",
                   help="only write the file, even where a display could show it")
    p.add_argument("--scene", default="standard",
                   help="'standard' (default) or a scene .toml file")
    return p


def _say(msg: str) -> None:
    print(f"crushbed demo: {msg}", flush=True)


def main(argv: Sequence[str] | None = None) -> int:
    """`crushbed demo [options]`; 0 on success, 2 on a bad argument, 3 if the run stopped."""
    return common.guarded(_main, argv)


def _main(argv: Sequence[str] | None) -> int:
    args = parser().parse_args(argv)
    out = args.out
    if out is None:
        out = demo.DEFAULT_OUT.with_suffix("." + (args.format or "gif"))
    try:
        demo.output_format(out, args.format)  # before the run: a bad name should not cost one
        scene = demo.demo_scene(args.scene, seed=args.seed, cycles=args.cycles,
                                engine=args.engine, friction=args.friction)
        info = demo.make_demo(scene, out, frames=args.frames, fps=args.fps, fmt=args.format,
                              window=not args.no_window, progress=True, dpi=args.dpi,
                              network=not args.no_network)
    except (SceneError, ValueError) as exc:
        return common.error(exc, "crushbed demo")
    w, h = info["size"]
    _say(f"wrote {info['path']} ({info['frames']} frames, {w} x {h} px, {info['fps']:g} fps, "
         f"{info['frames'] / info['fps']:.1f} s long)")
    first = (f", the first at cycle {info['break_cycles'][0]:,}" if info["break_cycles"]
             else "")
    _say(f"cycle {info['cycle']:,}: {info['n_discs']} discs, {info['breaks']} broke{first}")
    _say(f"took {info['seconds']:.1f} s (simulation {info['simulate_seconds']:.1f} s, "
         f"drawing and encoding {info['render_seconds']:.1f} s)")
    for w in info["warnings"]:
        print(f"crushbed demo: warning: {w}", file=sys.stderr)
    if not args.no_window and not info["window"]:
        _say(f"{info['why_no_window']}: wrote the file only; open {info['path']} to watch it")
    if info["status"] != "completed":
        print(f"crushbed demo: the run stopped: {info['status']}; the animation ends there",
              file=sys.stderr)
        return 3
    return 0


if __name__ == "__main__":
    sys.exit(main())
