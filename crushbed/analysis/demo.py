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

    from crushbed.build.scene import load_scene
    from crushbed.analysis.demo import make_demo
    info = make_demo(load_scene("standard", {"scene.cycles": 400}), "demo.gif", frames=10)
"""

from __future__ import annotations

import dataclasses
import math
import os
import shutil
import sys
import time
from pathlib import Path

import numpy as np
from matplotlib.collections import EllipseCollection, LineCollection
from matplotlib.figure import Figure
from matplotlib.lines import Line2D
from matplotlib.patches import Patch

from crushbed import plot
from crushbed.build.presets import PHYSICAL_LOADING
from crushbed.engines import ENGINES, warm_up
from crushbed.errors import SimulationError
from crushbed.model import Scene
from crushbed.sim.triggers import Cycles
from crushbed.sim.writers import Snapshot, Snapshots

__all__ = [
    "DEFAULT_FPS",
    "DEFAULT_FRAMES",
    "DEFAULT_OUT",
    "DPI",
    "FIGSIZE",
    "FORMATS",
    "demo_scene",
    "display_backend",
    "frame_schedule",
    "make_demo",
    "output_format",
    "record",
    "snapshot_cycles",
]

DEFAULT_OUT = Path("runs/demo/demo.gif")
DEFAULT_FRAMES = 100
DEFAULT_FPS = 12.0
FORMATS = ("gif", "mp4")
#: Figure size (inches) and resolution of a frame: 1000 x 400 pixels. Drawing and GIF
#: encoding are what a demo costs (the run itself takes under a second), so frames are modest.
FIGSIZE = (10.0, 4.0)
DPI = 100
#: Snapshots recorded per frame asked for, so that frames can be put where things happen.
SNAPSHOTS_PER_FRAME = 3
#: A frame marks (magenta edge) the discs created since this many frames before it.
MARK_FRAMES = 2

# the palette is crushbed.plot's
_DISC_FACE = plot.DISC_FACE
_DISC_EDGE = plot.DISC_EDGE
_FRAGMENT_FACE = plot.FRAGMENT_FACE
_BROKE_EDGE = plot.BROKE_EDGE_ANIMATION
_FORCE_COLOUR = plot.FORCE_COLOUR
_CURVE_COLOUR = plot.CURVE_COLOUR
_COUNT_COLOUR = plot.COUNT_COLOUR


# --------------------------------------------------------------------------------------------
# Recording
# --------------------------------------------------------------------------------------------


def _network(x: np.ndarray, contacts) -> tuple[np.ndarray, np.ndarray]:
    """The contact-force network of a frame: segments (K, 2, 2) and line widths (K,)."""
    from crushbed.plot import MIN_WIDTH, network_segments

    if contacts is None:
        return np.zeros((0, 2, 2)), np.zeros(0)
    segs, widths, _ = network_segments(x, contacts)
    # solid lines only (per-segment dash patterns cost more than the rest of a frame);
    # the thinnest lines are the weak contacts
    return segs, np.maximum(0.5 * widths, MIN_WIDTH)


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
    return snaps.snapshots, None


# --------------------------------------------------------------------------------------------
# Which snapshots become frames
# --------------------------------------------------------------------------------------------


def frame_schedule(cycles: np.ndarray, top_force: np.ndarray, n_broken: np.ndarray,
                   frames: int) -> np.ndarray:
    """Indices of the `frames` snapshots to draw, first and last included, strictly increasing.

    Frames evenly spaced in cycles would spend three quarters of the standard run on a loose
    bed that nothing happens to (the wall only starts to carry load near 17-18K of its 23K
    cycles). Instead, frames are spaced evenly in a "progress" made of three equal shares:
    cycles elapsed, the rise of the (running maximum of the) log top-wall force, from three
    decades below its peak, and discs broken. The loose phase then still moves at a steady
    pace, and the jamming and the breaks are shown in slow motion; the title gives the cycle,
    so the changing pace is visible. A share that does not change (no force, no break) drops
    out. The snapshots limit the resolution: near a break, frames take consecutive snapshots.
    """
    c = np.asarray(cycles, float)
    m = len(c)
    if frames >= m:
        return np.arange(m)
    if frames < 2:
        return np.array([m - 1])
    parts = [np.diff(c) / (c[-1] - c[0])]
    f = np.maximum.accumulate(np.where(np.asarray(top_force, float) > 0, top_force, 0.0))
    if f[-1] > 0:
        lf = np.log10(np.maximum(f, 1e-3 * f[-1]))
        if lf[-1] > lf[0]:
            parts.append(np.diff(lf) / (lf[-1] - lf[0]))
    b = np.diff(np.asarray(n_broken, float))
    if b.sum() > 0:
        parts.append(b / b.sum())
    progress = np.concatenate([[0.0], np.cumsum(np.mean(parts, axis=0))])
    progress /= progress[-1]
    idx = np.searchsorted(progress, np.linspace(0.0, 1.0, frames) - 1e-12, side="left")
    for i in range(frames):  # strictly increasing, and room left for the frames after
        lo = idx[i - 1] + 1 if i else 0
        idx[i] = min(max(idx[i], lo), m - frames + i)
    return idx


# --------------------------------------------------------------------------------------------
# Drawing
# --------------------------------------------------------------------------------------------


class _Painter:
    """Draws frame i of the demo on a figure (an Agg one to write a file, a pyplot one for the
    window). Everything that does not change is drawn once; `draw(i)` updates the rest."""

    def __init__(self, fig: Figure, snaps: list[Snapshot], history: dict[str, np.ndarray],
                 events: list[dict], heading: str) -> None:
        self.fig = fig
        self.snaps = snaps
        self.heading = heading
        self.total = snaps[-1].cycle
        self.ev_cycle = np.array([e["cycle"] for e in events], float)
        self.ev_x = np.array([[e["x"], e["y"]] for e in events], float).reshape(-1, 2)
        self.ev_r = np.array([e["r"] for e in events], float)
        gs = fig.add_gridspec(1, 2, width_ratios=[1.3, 1.0], left=0.01, right=0.925,
                              bottom=0.16, top=0.88, wspace=0.17)
        self.ax_bed = ab = fig.add_subplot(gs[0])
        self.ax_f = af = fig.add_subplot(gs[1])
        self.ax_n = an = af.twinx()

        # --- the bed: fixed limits around everything any frame shows
        pts = [np.concatenate([s.x - s.r[:, None], s.x + s.r[:, None], s.walls.reshape(-1, 2)])
               for s in snaps[:: max(len(snaps) // 20, 1)] + [snaps[-1]]]
        allp = np.concatenate(pts)
        lo, hi = allp.min(axis=0), allp.max(axis=0)
        pad = 0.02 * float((hi - lo).max())
        ab.set_xlim(lo[0] - pad, hi[0] + pad)
        ab.set_ylim(lo[1] - pad, hi[1] + pad)
        ab.set_aspect("equal")
        ab.set_anchor("N")
        ab.set_axis_off()
        n0 = len(snaps[0].r)
        self.edge_w = float(np.clip(0.6 * np.sqrt(300.0 / max(n0, 1)), 0.2, 0.6))
        self.discs: EllipseCollection | None = None
        self.rings: EllipseCollection | None = None
        self.network = LineCollection([], colors=_FORCE_COLOUR, linewidths=1.0, alpha=0.85,
                                      capstyle="butt", zorder=2)
        ab.add_collection(self.network)
        self.walls = LineCollection([], colors="black", linewidths=3.5, capstyle="round",
                                    zorder=3)
        ab.add_collection(self.walls)
        fig.legend(handles=[
            Patch(facecolor=_DISC_FACE, edgecolor=_DISC_EDGE, label="Original disc"),
            Patch(facecolor=_FRAGMENT_FACE, edgecolor=_DISC_EDGE, label="Fragment"),
            Patch(facecolor=_FRAGMENT_FACE, edgecolor=_BROKE_EDGE, lw=2.0,
                  label="Just broke (ringed)"),
            Line2D([], [], color=_FORCE_COLOUR, lw=2.0, label="Contact force (width ~ force)"),
            Line2D([], [], color="black", lw=3.5, label="Wall"),
        ], loc="lower left", bbox_to_anchor=(0.005, 0.0), ncol=5, fontsize=8, frameon=False,
            handlelength=1.5, columnspacing=1.2)

        # --- the curve: fixed axes, the lines grow
        h = history
        self.hc = np.asarray(h["cycle"], float)
        self.hf = np.asarray(h["top_force"], float)
        self.hn = np.asarray(h["n_discs"], float)
        xs = self.hc / 1e3
        self.xs = xs
        fpos = self.hf[self.hf > 0]
        if len(fpos):
            af.set_yscale("log")
            af.set_ylim(fpos.min() / 2.0, fpos.max() * 3.0)
        af.set_xlim(0.0, max(self.total / 1e3, 1e-3))
        af.set_xlabel("Calculation cycles (x 10³)", fontsize=9)
        af.set_ylabel("Top-wall force (force units)", color=_CURVE_COLOUR, fontsize=9)
        af.tick_params(axis="y", colors=_CURVE_COLOUR, which="both", labelsize=8)
        af.tick_params(axis="x", labelsize=8)
        af.grid(True, which="major", alpha=0.4)
        af.grid(True, which="minor", alpha=0.12)
        (self.force_line,) = af.plot([], [], color=_CURVE_COLOUR, lw=1.4)
        (self.head,) = af.plot([], [], "o", color=_CURVE_COLOUR, ms=4)
        (self.count_line,) = an.plot([], [], color=_COUNT_COLOUR, lw=1.4,
                                     drawstyle="steps-post")
        an.set_ylabel("Number of discs", color=_COUNT_COLOUR, fontsize=9)
        an.tick_params(axis="y", colors=_COUNT_COLOUR, labelsize=8)
        an.yaxis.get_major_locator().set_params(integer=True)
        nlo, nhi = self.hn.min(), self.hn.max()
        npad = max(1.0, 0.12 * (nhi - nlo))
        an.set_ylim(nlo - npad, nhi + npad)
        self.break_x = xs[1:][np.diff(self.hn) > 0]
        self.ticks = LineCollection([], colors=_BROKE_EDGE, linewidths=1.6,
                                    transform=af.get_xaxis_transform(), zorder=4)
        af.add_collection(self.ticks)
        self.legend = af.legend(handles=[
            Line2D([], [], color=_CURVE_COLOUR, lw=1.4, label="Top-wall force"),
            Line2D([], [], color=_COUNT_COLOUR, lw=1.4, label="Number of discs"),
            Line2D([], [], color=_BROKE_EDGE, lw=1.6, marker="|", ls="none", ms=8,
                   label="Breaks"),
        ], loc="upper left", fontsize=8, framealpha=0.9)
        self.title = fig.suptitle("", fontsize=10.5)

    def marked(self, i: int) -> np.ndarray:
        """Discs of frame i created by a break within the last MARK_FRAMES frames."""
        s = self.snaps[i]
        if i == 0:
            return np.zeros(len(s.r), bool)
        return s.disc_id >= self.snaps[max(i - MARK_FRAMES, 0)].next_id

    def draw(self, i: int):
        s = self.snaps[i]
        n = len(s.r)
        frag = s.generation > 0
        now = self.marked(i)
        if self.discs is not None:
            self.discs.remove()
        self.discs = EllipseCollection(
            2 * s.r, 2 * s.r, np.zeros(n), units="xy", offsets=s.x,
            offset_transform=self.ax_bed.transData,
            facecolors=np.where(frag, _FRAGMENT_FACE, _DISC_FACE),
            edgecolors=np.where(now, _BROKE_EDGE, _DISC_EDGE),
            linewidths=np.where(now, 1.6, self.edge_w), zorder=1,
        )
        self.ax_bed.add_collection(self.discs)
        # a ring round each disc that broke since the frame the marking starts from: the
        # fragments are small, the ring makes the break visible from afar
        if self.rings is not None:
            self.rings.remove()
            self.rings = None
        since = self.snaps[max(i - MARK_FRAMES, 0)].cycle if i else s.cycle
        ring = (self.ev_cycle > since) & (self.ev_cycle <= s.cycle)
        if ring.any():
            d = 2.0 * 1.7 * self.ev_r[ring]
            self.rings = EllipseCollection(
                d, d, np.zeros(len(d)), units="xy", offsets=self.ev_x[ring],
                offset_transform=self.ax_bed.transData, facecolors="none",
                edgecolors=_BROKE_EDGE, linewidths=1.8, zorder=4,
            )
            self.ax_bed.add_collection(self.rings)
        segments, widths = _network(s.x, s.contacts)
        self.network.set_segments(segments)
        self.network.set_linewidths(widths if len(widths) else [1.0])
        self.walls.set_segments(s.walls)

        k = int(np.searchsorted(self.hc, s.cycle, side="right"))
        xs, f = self.xs[:k], self.hf[:k]
        self.force_line.set_data(xs, np.where(f > 0, f, np.nan))
        self.head.set_data(xs[-1:], np.where(f[-1:] > 0, f[-1:], np.nan))
        self.count_line.set_data(xs, self.hn[:k])
        bx = self.break_x[self.break_x <= s.cycle / 1e3]
        self.ticks.set_segments([[(b, 0.0), (b, 0.05)] for b in bx])
        self.legend.get_texts()[2].set_text(
            f"Breaks ({s.n_broken} disc{'' if s.n_broken == 1 else 's'})")

        just = ""
        if i and s.n_broken > self.snaps[max(i - MARK_FRAMES, 0)].n_broken:
            k = s.n_broken - self.snaps[max(i - MARK_FRAMES, 0)].n_broken
            just = f"  ·  {k} disc{' just broke' if k == 1 else 's just broke'}"
        self.title.set_text(f"{self.heading}: cycle {s.cycle:,} of {self.total:,}  ·  "
                            f"{n} discs, {s.n_broken} broken{just}")
        return [a for a in (self.discs, self.rings, self.network, self.walls, self.force_line,
                            self.head, self.count_line, self.ticks, self.title) if a is not None]


def _heading(scene: Scene, engine: str) -> str:
    name = "Standard bed" if scene.name == "drlik_standard" else scene.name
    return f"{name} (seed {scene.seed}, {engine})"


# --------------------------------------------------------------------------------------------
# Writing, showing
# --------------------------------------------------------------------------------------------


def _ffmpeg() -> str | None:
    from matplotlib import rcParams

    return shutil.which(rcParams["animation.ffmpeg_path"])


def _writer(fmt: str, fps: float):
    from matplotlib import animation

    if fmt == "gif":
        return animation.PillowWriter(fps=fps)
    return animation.FFMpegWriter(fps=fps, codec="h264",
                                  extra_args=["-pix_fmt", "yuv420p"])


def display_backend() -> tuple[str | None, str]:
    """The interactive matplotlib backend a live window would use, or None and why not."""
    if sys.platform not in ("darwin", "win32") and not (
            os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY")):
        return None, "no display (neither DISPLAY nor WAYLAND_DISPLAY is set)"
    try:
        import matplotlib.pyplot as plt

        name = plt.get_backend()
    except Exception as exc:  # a broken GUI toolkit must not spoil the file just written
        return None, f"matplotlib cannot pick a backend ({exc})"
    try:
        from matplotlib.backends import BackendFilter, backend_registry

        interactive = backend_registry.list_builtin(BackendFilter.INTERACTIVE)
    except ImportError:  # matplotlib < 3.9
        from matplotlib import rcsetup

        interactive = rcsetup.interactive_bk
    if name.lower() not in {b.lower() for b in interactive}:
        return None, f"matplotlib's backend {name!r} cannot open a window"
    return name, ""


def _show(snaps, history, events, heading: str, fps: float) -> None:
    import matplotlib.pyplot as plt
    from matplotlib.animation import FuncAnimation

    fig = plt.figure(figsize=FIGSIZE)
    painter = _Painter(fig, snaps, history, events, heading)
    anim = FuncAnimation(fig, painter.draw, frames=len(snaps), interval=1000.0 / fps,
                         repeat=True, repeat_delay=1500)
    try:
        plt.show()
    finally:
        del anim
        plt.close(fig)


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
    if fmt == "mp4" and _ffmpeg() is None:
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
    painter = _Painter(fig, shown, history, sim.events, heading)
    out_path.parent.mkdir(parents=True, exist_ok=True)
    writer = _writer(fmt, fps)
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
                _show(shown, history, sim.events, heading, fps)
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
    seed, cycles and engine replaced where given, and `friction` for every material. An engine
    with a physical loading (PHYSICAL_LOADING: pymunk) gets it, the spring platen, as in the
    studies."""
    from crushbed.build.scene import load_scene

    overrides: dict = {"scene.seed": seed}
    if cycles is not None:
        overrides["scene.cycles"] = cycles
    if engine is not None:
        overrides["scene.engine"] = engine
    if engine is not None and PHYSICAL_LOADING.get(engine):
        overrides.update(PHYSICAL_LOADING[engine])
    out = load_scene(scene, overrides)
    if friction is not None:
        out.materials = [dataclasses.replace(m, friction=friction) for m in out.materials]
    return out


if __name__ == "__main__":
    raise SystemExit("python -m crushbed.analysis.demo is now `crushbed demo` (or python -m "
                     "crushbed.cli.demo)")
