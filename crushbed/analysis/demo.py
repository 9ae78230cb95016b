"""`crushbed demo`: the standard thesis scene as an animation, the first thing to run.

    crushbed demo                          runs/demo/demo.gif (about half a minute)
    crushbed demo --seed 3 --friction 1.0 --out high.gif
    crushbed demo --format mp4             needs ffmpeg on PATH

The standard scene (Drlik 1987, Appendix C: 100 discs, the top wall down at 0.5 units/s,
23,000 cycles) is run once, with a snapshot of the bed taken every few dozen cycles; then some
of the snapshots are drawn as the frames of the animation. Left: the bed, original discs grey,
fragments orange, the fragments a break has just made edged in magenta and ringed, the walls
black and the contact-force network in navy (line width ~ normal force). Right: the top-wall
force (log axis) and the disc count, growing frame by frame, breaks ticked in magenta along the
bottom. The run is the same, bit for bit, as `crushbed run standard` with the same options.

Where there is a display (DISPLAY or WAYLAND_DISPLAY set and an interactive matplotlib
backend) the animation is also shown in a window, unless --no-window is given.

From Python:

    from crushbed.scenes.scene import load_scene
    from crushbed.analysis.demo import make_demo
    info = make_demo(load_scene("standard", {"scene.cycles": 400}), "demo.gif", frames=10)
"""

from __future__ import annotations

import dataclasses
import math
import sys
import time
from pathlib import Path

import numpy as np

from crushbed import plot
from crushbed.engines import ENGINES, warm_up
from crushbed.errors import SimulationError
from crushbed.model import Scene
from crushbed.plot.animation import (
    FIGSIZE,
    Painter,
    display_backend,
    ffmpeg,
    frame_schedule,
    movie_writer,
    show,
)
from crushbed.sim.triggers import Cycles
from crushbed.sim.writers import Snapshot, Snapshots

__all__ = [
    "DEFAULT_FPS",
    "DEFAULT_FRAMES",
    "DEFAULT_OUT",
    "DPI",
    "FORMATS",
    "demo_scene",
    "make_demo",
    "output_format",
    "record",
    "snapshot_cycles",
]

DEFAULT_OUT = Path("runs/demo/demo.gif")
DEFAULT_FRAMES = 100
DEFAULT_FPS = 12.0
FORMATS = ("gif", "mp4")
#: Resolution of a frame: FIGSIZE (plot.animation) * DPI = 1000 x 400 pixels. Drawing and GIF
#: encoding are what a demo costs (the run itself takes under a second), so frames are modest.
DPI = 100
#: Snapshots recorded per frame asked for, so that frames can be put where things happen.
SNAPSHOTS_PER_FRAME = 3



# --------------------------------------------------------------------------------------------
# Recording
# --------------------------------------------------------------------------------------------


def snapshot_cycles(cycles: int, frames: int, granule: int = 1) -> np.ndarray:
    """The cycles at which to take snapshots: 0, every `step` cycles and the last cycle, with
    `step` a multiple of `granule` (the cycles an engine step covers) small enough to give
    SNAPSHOTS_PER_FRAME snapshots per frame."""
    granule = max(int(granule), 1)
    step = max(granule, (cycles // (SNAPSHOTS_PER_FRAME * max(frames - 1, 1))) // granule
               * granule)
    return np.unique(np.concatenate([np.arange(0, cycles, step), [cycles]])).astype(np.int64)


def record(sim, cycles: int, frames: int, network: bool = True,
           progress: bool = False) -> tuple[list[Snapshot], str | None]:
    """Run `sim` for `cycles` cycles with a `Snapshots` writer attached (snapshot_cycles).

    Returns:
        the snapshots (the first at the current cycle), and None, or the message of the
        SimulationError that stopped the run (the snapshots then end where it stopped).
    """
    start = sim.cycle
    snaps = Snapshots(sim.scene, Cycles(start + snapshot_cycles(cycles, frames,
                                                                sim.engine.cycles_per_step)),
                      contacts=network, at_start=True)
    sim.operations.writers.append(snaps)
    history = sim.history_writer
    plain = history.trigger
    history.trigger = plain | snaps.trigger  # a history row at every snapshot too
    t0 = time.perf_counter()
    warm_up(sim.scene, sim.engine.name)
    if progress and time.perf_counter() - t0 > 2.0:
        _say(f"compiled the engine in {time.perf_counter() - t0:.0f} s (cached on disk: "
             "later runs skip it)")
    try:
        sim.run(cycles)
    except SimulationError as exc:
        return snaps.snapshots, str(exc)
    finally:
        sim.operations.writers.remove(snaps)
        history.trigger = plain
    return snaps.snapshots, None


def _heading(scene: Scene, engine: str) -> str:
    name = "Standard bed" if scene.name == "drlik_standard" else scene.name
    return f"{name} (seed {scene.seed}, {engine})"


def _say(msg: str) -> None:
    print(f"crushbed demo: {msg}", flush=True)


def _check_int(name: str, value, low: int) -> int:
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < low:
        raise ValueError(f"{name} must be an integer >= {low}, got {value!r}")
    return int(value)


def output_format(out: str | Path, fmt: str | None) -> str:
    """The format of `out`: `fmt` if given, else from the suffix; they must agree."""
    suffix = Path(out).suffix.lower().lstrip(".")
    if fmt is not None and fmt not in FORMATS:
        raise ValueError(f"format must be one of {', '.join(FORMATS)}, got {fmt!r}")
    if suffix in FORMATS:
        if fmt is not None and fmt != suffix:
            raise ValueError(f"output {out} is a .{suffix} file but the format asked is {fmt}; "
                             f"name it .{fmt} or drop --format")
        return suffix
    if suffix:
        raise ValueError(f"output {out} must end in .gif or .mp4, not .{suffix}")
    return fmt or "gif"


def make_demo(scene: Scene, out_path: str | Path, frames: int = DEFAULT_FRAMES,
              fps: float = DEFAULT_FPS, fmt: str | None = None, engine: str | None = None,
              window: bool = False, progress: bool = False, dpi: int = DPI,
              network: bool = True) -> dict:
    """Run `scene` once and write its animation to `out_path` (GIF, or MP4 with ffmpeg).

    Args:
        scene: the scene; it runs for `scene.cycles` cycles.
        out_path: the .gif or .mp4 file to write (its folder is created).
        frames: frames in the animation, >= 2 (first: the initial bed; last: the final one).
        fps: frames per second, > 0.
        fmt: "gif" or "mp4"; default from out_path's suffix, else gif.
        engine: engine name; default the scene's.
        window: also show the animation in a window, if there is a display.
        progress: print what is happening.
        dpi: frame resolution; a frame is FIGSIZE * dpi pixels.
        network: draw the contact-force network.

    Returns:
        path, format, frames, fps, size (width, height in pixels), cycle (the last),
        n_discs (at the end), breaks (discs broken), break_cycles (check cycles with breaks),
        frame_cycles, break_frames (frames that mark new fragments), bed_pixels (the bed
        panel in a frame: left, top, right, bottom pixels), status ("completed" or the
        message of the error that stopped the run), warnings (the engine's), window (shown or
        not) and why_no_window,
        simulate_seconds, render_seconds, seconds.

    Raises:
        ValueError: a bad argument (named), or mp4 without ffmpeg on PATH.
    """
    started = time.perf_counter()
    frames = _check_int("frames", frames, 2)
    dpi = _check_int("dpi", dpi, 10)
    if isinstance(fps, bool) or not isinstance(fps, (int, float)) or not (
            math.isfinite(fps) and fps > 0):
        raise ValueError(f"fps must be a positive number, got {fps!r}")
    out_path = Path(out_path)
    fmt = output_format(out_path, fmt)
    if fmt == "mp4" and ffmpeg() is None:
        raise ValueError("mp4 output needs ffmpeg, and no ffmpeg is on PATH (matplotlib looks "
                         "for rcParams['animation.ffmpeg_path'] = 'ffmpeg'); install ffmpeg "
                         "or write a GIF (--format gif)")
    if engine is not None and engine not in ENGINES:
        raise ValueError(f"unknown engine {engine!r}; choose one of: {', '.join(ENGINES)}")
    cycles = _check_int("cycles", scene.cycles, 1)

    from crushbed.sim.simulation import Simulation

    sim = Simulation(scene, engine=engine)
    granule = sim.engine.cycles_per_step
    if cycles % granule:
        raise ValueError(f"cycles ({cycles}) must be a multiple of the {sim.engine.name} "
                         f"engine's cycles_per_step ({granule})")
    if frames > cycles // granule + 1:
        raise ValueError(f"frames ({frames}) must be at most the {cycles // granule + 1} "
                         f"distinct states a {cycles}-cycle run has")
    if progress:
        _say(f"running {scene.name}: {sim.engine.n} discs, engine {sim.engine.name}, "
             f"{cycles:,} cycles")
    snaps, failed = record(sim, cycles, frames, network=network, progress=progress)
    simulated = time.perf_counter() - started
    history = sim.history()
    idx = frame_schedule([s.cycle for s in snaps], [s.top_force for s in snaps],
                         [s.n_broken for s in snaps], frames)
    shown = [snaps[i] for i in idx]

    t_render = time.perf_counter()
    fig = plot.new_figure(*FIGSIZE, dpi=dpi)
    heading = _heading(scene, sim.engine.name)
    painter = Painter(fig, shown, history, sim.events, heading)
    out_path.parent.mkdir(parents=True, exist_ok=True)
    writer = movie_writer(fmt, fps)
    tty = progress and sys.stdout.isatty()
    break_frames = []
    with writer.saving(fig, str(out_path), dpi):
        for i in range(len(shown)):
            painter.draw(i)
            if painter.marked(i).any():
                break_frames.append(i)
            writer.grab_frame()
            if tty:
                print(f"\rcrushbed demo: frame {i + 1}/{len(shown)}", end="", flush=True)
    if tty:
        print()
    size = (int(round(FIGSIZE[0] * dpi)), int(round(FIGSIZE[1] * dpi)))
    box = painter.ax_bed.get_window_extent()
    bed_pixels = (int(box.x0), int(size[1] - box.y1), int(np.ceil(box.x1)),
                  int(np.ceil(size[1] - box.y0)))
    rendered = time.perf_counter() - t_render

    shown_window, why = False, "not asked"
    if window:
        backend, why = display_backend()
        if backend is not None:
            if progress:
                _say(f"showing the animation ({backend}); close the window to finish")
            try:
                show(shown, history, sim.events, heading, fps)
                shown_window = True
            except Exception as exc:  # the file is written; a broken GUI toolkit only says so
                why = f"the {backend} window failed ({type(exc).__name__}: {exc})"
    breaks = sorted({int(e["cycle"]) for e in sim.events})
    return {
        "path": out_path,
        "format": fmt,
        "frames": len(shown),
        "fps": float(fps),
        "size": size,
        "cycle": int(sim.cycle),
        "n_discs": int(sim.engine.n),
        "breaks": int(sim.n_broken),
        "break_cycles": breaks,
        "frame_cycles": [s.cycle for s in shown],
        "break_frames": break_frames,
        "bed_pixels": bed_pixels,
        "status": "completed" if failed is None else failed,
        "warnings": list(sim.engine.warnings),
        "window": shown_window,
        "why_no_window": "" if shown_window else why,
        "simulate_seconds": simulated,
        "render_seconds": rendered,
        "seconds": time.perf_counter() - started,
    }


# --------------------------------------------------------------------------------------------
# The scene of `crushbed demo`
# --------------------------------------------------------------------------------------------


def demo_scene(scene: str | Path = "standard", seed: int = 0, cycles: int | None = None,
               engine: str | None = None, friction: float | None = None) -> Scene:
    """The scene `crushbed demo` animates: `scene` ('standard' or a .toml file) with its bed
    seed, cycles and engine replaced where given, and `friction` for every material. The
    scene's platen.mode "auto" gives pymunk the spring platen, as in the studies."""
    from crushbed.scenes.scene import load_scene

    overrides: dict = {"scene.seed": seed}
    if cycles is not None:
        overrides["scene.cycles"] = cycles
    if engine is not None:
        overrides["scene.engine"] = engine
    out = load_scene(scene, overrides)
    if friction is not None:
        out.materials = [dataclasses.replace(m, friction=friction) for m in out.materials]
    return out


if __name__ == "__main__":
    raise SystemExit("python -m crushbed.analysis.demo is now `crushbed demo` (or python -m "
                     "crushbed.cli.demo)")
