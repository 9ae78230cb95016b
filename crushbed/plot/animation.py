"""Animations of a run: a painter that draws the bed and the force curve growing frame by
frame (`crushbed demo`, crushbed.analysis.demo), the choice of frames, and the movie writers.

The painter takes snapshots of the bed (crushbed.sim.writers.Snapshot: cycle, x, r,
generation, disc_id, next_id, walls, contacts, top_force, n_broken), the run's history columns
and its break events; it draws them with crushbed.plot's palette.
"""

from __future__ import annotations

import os
import shutil
import sys

import numpy as np
from matplotlib.collections import EllipseCollection, LineCollection
from matplotlib.figure import Figure
from matplotlib.lines import Line2D
from matplotlib.patches import Patch

from crushbed import plot

#: Figure size of a frame, inches.
FIGSIZE = (10.0, 4.0)
#: A frame marks (magenta edge) the discs created since this many frames before it.
MARK_FRAMES = 2


def _network(x: np.ndarray, contacts) -> tuple[np.ndarray, np.ndarray]:
    """The contact-force network of a frame: segments (K, 2, 2) and line widths (K,)."""
    from crushbed.plot import MIN_WIDTH, network_segments

    if contacts is None:
        return np.zeros((0, 2, 2)), np.zeros(0)
    segs, widths, _ = network_segments(x, contacts)
    # solid lines only (per-segment dash patterns cost more than the rest of a frame);
    # the thinnest lines are the weak contacts
    return segs, np.maximum(0.5 * widths, MIN_WIDTH)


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


class Painter:
    """Draws frame i of the demo on a figure (an Agg one to write a file, a pyplot one for the
    window). Everything that does not change is drawn once; `draw(i)` updates the rest."""

    def __init__(self, fig: Figure, snaps: list, history: dict[str, np.ndarray],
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
        self.network = LineCollection([], colors=plot.FORCE_COLOUR, linewidths=1.0, alpha=0.85,
                                      capstyle="butt", zorder=2)
        ab.add_collection(self.network)
        self.walls = LineCollection([], colors="black", linewidths=3.5, capstyle="round",
                                    zorder=3)
        ab.add_collection(self.walls)
        fig.legend(handles=[
            Patch(facecolor=plot.DISC_FACE, edgecolor=plot.DISC_EDGE, label="Original disc"),
            Patch(facecolor=plot.FRAGMENT_FACE, edgecolor=plot.DISC_EDGE, label="Fragment"),
            Patch(facecolor=plot.FRAGMENT_FACE, edgecolor=plot.BROKE_EDGE_ANIMATION, lw=2.0,
                  label="Just broke (ringed)"),
            Line2D([], [], color=plot.FORCE_COLOUR, lw=2.0, label="Contact force (width ~ force)"),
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
        af.set_ylabel("Top-wall force (force units)", color=plot.CURVE_COLOUR, fontsize=9)
        af.tick_params(axis="y", colors=plot.CURVE_COLOUR, which="both", labelsize=8)
        af.tick_params(axis="x", labelsize=8)
        af.grid(True, which="major", alpha=0.4)
        af.grid(True, which="minor", alpha=0.12)
        (self.force_line,) = af.plot([], [], color=plot.CURVE_COLOUR, lw=1.4)
        (self.head,) = af.plot([], [], "o", color=plot.CURVE_COLOUR, ms=4)
        (self.count_line,) = an.plot([], [], color=plot.COUNT_COLOUR, lw=1.4,
                                     drawstyle="steps-post")
        an.set_ylabel("Number of discs", color=plot.COUNT_COLOUR, fontsize=9)
        an.tick_params(axis="y", colors=plot.COUNT_COLOUR, labelsize=8)
        an.yaxis.get_major_locator().set_params(integer=True)
        nlo, nhi = self.hn.min(), self.hn.max()
        npad = max(1.0, 0.12 * (nhi - nlo))
        an.set_ylim(nlo - npad, nhi + npad)
        self.break_x = xs[1:][np.diff(self.hn) > 0]
        self.ticks = LineCollection([], colors=plot.BROKE_EDGE_ANIMATION, linewidths=1.6,
                                    transform=af.get_xaxis_transform(), zorder=4)
        af.add_collection(self.ticks)
        self.legend = af.legend(handles=[
            Line2D([], [], color=plot.CURVE_COLOUR, lw=1.4, label="Top-wall force"),
            Line2D([], [], color=plot.COUNT_COLOUR, lw=1.4, label="Number of discs"),
            Line2D([], [], color=plot.BROKE_EDGE_ANIMATION, lw=1.6, marker="|", ls="none", ms=8,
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
            facecolors=np.where(frag, plot.FRAGMENT_FACE, plot.DISC_FACE),
            edgecolors=np.where(now, plot.BROKE_EDGE_ANIMATION, plot.DISC_EDGE),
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
                edgecolors=plot.BROKE_EDGE_ANIMATION, linewidths=1.8, zorder=4,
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


# --------------------------------------------------------------------------------------------
# Writing, showing
# --------------------------------------------------------------------------------------------


def ffmpeg() -> str | None:
    from matplotlib import rcParams

    return shutil.which(rcParams["animation.ffmpeg_path"])


def movie_writer(fmt: str, fps: float):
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


def show(snaps, history, events, heading: str, fps: float) -> None:
    import matplotlib.pyplot as plt
    from matplotlib.animation import FuncAnimation

    fig = plt.figure(figsize=FIGSIZE)
    painter = Painter(fig, snaps, history, events, heading)
    anim = FuncAnimation(fig, painter.draw, frames=len(snaps), interval=1000.0 / fps,
                         repeat=True, repeat_delay=1500)
    try:
        plt.show()
    finally:
        del anim
        plt.close(fig)
