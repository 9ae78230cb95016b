"""Micro-scenes: a few discs whose behaviour is known in closed form (thesis 5.3, 5.7).

Two of the thesis's illustrations, built as scenes that both engines run and that the tests
(tests/test_microscenes.py) check against statics and a rigid-body model:

* `three_discs` (thesis 5.3, Fig. 5.7): two discs on the floor, a third in the notch on top,
  a spring platen resting on it. Without friction the bottom discs roll apart and the top disc
  comes down to the floor before any load is carried; with friction above tan 15 = 2 - sqrt 3
  the structure carries load at once. `press` moves the platen's driver.
* `watermelon_seed` (thesis 5.7, Fig. 5.16): a smooth column of three discs whose middle disc
  is offset sideways; the platen's force builds as the middle disc is wedged out and drops
  when it shoots out. `squeeze_seed` runs it; `seed_model` is the one-degree-of-freedom
  rigid-body model it is compared with.

The scenes themselves (`three_discs_scene`, `watermelon_seed_scene` and their constants MU_CRIT,
SEED, THREE_DISCS_TOP, SEED_TOP) are built in crushbed.scenes.microscenes with the public scene
builder; they are imported from there and re-exported here.

`figure_5_7` and `figure_5_16` run these scenes (or take runs already made) and draw the
thesis's figures from the states they reach; `write_figures` writes both. From the shell:
``crushbed microscenes OUT_DIR [--engine ball|pymunk]`` (crushbed/cli/microscenes.py).

Units are the scenes' own (the thesis's are none): disc radius R = 1, areal density 1, the
driver moving at 1 length per time unit; forces are in the matching force unit.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import NamedTuple

import numpy as np
from matplotlib.collections import EllipseCollection, LineCollection

from crushbed import plot
from crushbed.engines import Engine, make_engine
from crushbed.model import Scene
from crushbed.physics.contacts import Contacts
from crushbed.plot import MAX_WIDTH, MIN_WIDTH, network_segments
from crushbed.scenes.microscenes import (
    MU_CRIT,
    S3,
    SEED,
    SEED_TOP,
    THREE_DISCS_TOP,
    three_discs_scene,
    watermelon_seed_scene,
)

__all__ = [
    "MU_CRIT",
    "SEED",
    "SEED_TOP",
    "THREE_DISCS_TOP",
    "Frame",
    "Press",
    "SeedFigure",
    "SeedRun",
    "ThreeDiscsFigure",
    "ThreeDiscsRun",
    "crush_three_discs",
    "figure_5_16",
    "figure_5_7",
    "press",
    "seed_model",
    "squeeze_seed",
    "three_discs",
    "three_discs_scene",
    "watermelon_seed",
    "watermelon_seed_scene",
    "write_figures",
]

# ---------------------------------------------------------------- thesis 5.3, Fig. 5.7


def three_discs(engine: str = "ball", friction: float = 1.0, top_friction: float | None = None,
                K: float = 2e3, kn: float = 1e6) -> Engine:
    """An engine of name `engine` on `three_discs_scene(friction, top_friction, K, kn)`
    (thesis 5.3, Fig. 5.7(a)), at rest, nothing moving yet."""
    return make_engine(three_discs_scene(friction, top_friction, K, kn), engine)


class Press(NamedTuple):
    """What `press` measured: the driver's travel `s` at each sample, the platen force then
    (compressive positive) `force`, the disc centres then `x` (samples, N, 2), and the exact
    total `travel`."""

    s: np.ndarray
    force: np.ndarray
    x: np.ndarray
    travel: float


def press(eng: Engine, wall: int, v: float, travel: float, chunk: int = 50,
          settle: int = 2000) -> Press:
    """Move the driver of platen `wall` (a top wall) down at speed v for `travel`, in whole
    chunks of `chunk` cycles, sampling after each chunk, then hold it still for `settle` cycles.

    The force sampled is the y component of the force the bed puts on the wall, positive when
    the bed pushes the wall up (compressive). The engine is left at the end of the settling.
    """
    n = max(1, round(travel / (v * eng.dt) / chunk)) * chunk
    eng.set_wall_motion(wall, (0.0, -v), 0.0)
    s, f, xs = [], [], []
    for i in range(n // chunk):
        eng.step(chunk)
        s.append((i + 1) * chunk * eng.dt * v)
        f.append(eng.wall_forces()[wall, 1])
        xs.append(eng.discs()["x"])
    eng.set_wall_motion(wall, (0.0, 0.0), 0.0)
    eng.step(settle)
    return Press(np.array(s), np.array(f), np.array(xs), n * eng.dt * v)


class ThreeDiscsRun(NamedTuple):
    """A pressed three-disc structure: the engine (at rest at the end), the friction, the
    platen stiffness and what `press` measured."""

    engine: Engine
    friction: float
    K: float
    press: Press


def crush_three_discs(engine: str = "ball", friction: float = 1.0, travel: float = 2.0,
                      K: float = 2e3, settle: int = 2000) -> ThreeDiscsRun:
    """Thesis 5.3, Fig. 5.7(b, c): press `three_discs(engine, friction, K=K)` by moving the
    platen's driver `travel` down at 1 length per time unit, then let it settle."""
    eng = three_discs(engine, friction, K=K)
    return ThreeDiscsRun(eng, friction, K, press(eng, THREE_DISCS_TOP, 1.0, travel,
                                                 settle=settle))


# ---------------------------------------------------------------- thesis 5.7, Fig. 5.16


def seed_model(e0: float, K: float, M: float, c: float, v: float, m: float, R: float,
               t_end: float, h: float = 1e-4) -> np.ndarray:
    """The watermelon seed (thesis 5.7, Fig. 5.16) as a rigid-body mechanism of one degree of
    freedom.

    A fixed at (0, R), C at (0, R + q) sliding on the smooth left wall, B touching both at
    (e, R + q/2) with e = sqrt(4R^2 - q^2/4), all of mass m; the platen (mass M) sits on C.
    Lagrange, with the platen's spring K to the driver at p0 - v t and its dashpot c to ground:

        (M + m_q) q'' + m_q'(q) q'^2 / 2 = K (x_d - q - 2R) - c q',
        m_q = m (1 + 1/4 + q^2 / 16 e^2),  m_q' = m R^2 q / 2 e^4,

    and the force between platen and C is F = M q'' - K (x_d - q - 2R) + c q'. Integrated by
    RK4 with step h from rest at e = e0 until F < 0 (C runs ahead of the platen) or t_end.

    Returns:
        rows of (time, F, e), shape (T, 3).
    """
    q = 2 * math.sqrt(4 * R * R - e0 * e0)
    p0 = q + 2 * R

    def accel(t, q, qd):
        e2 = 4 * R * R - q * q / 4
        mq = m * (1.25 + q * q / (16 * e2))
        mqp = m * R * R * q / (2 * e2 * e2)
        xd = p0 - v * t
        return (K * (xd - q - 2 * R) - c * qd - 0.5 * mqp * qd * qd) / (M + mq), xd

    t, qd = 0.0, 0.0
    out = [(0.0, 0.0, e0)]
    while t < t_end:
        k1q, k1v = qd, accel(t, q, qd)[0]
        k2q, k2v = qd + h / 2 * k1v, accel(t + h / 2, q + h / 2 * k1q, qd + h / 2 * k1v)[0]
        k3q, k3v = qd + h / 2 * k2v, accel(t + h / 2, q + h / 2 * k2q, qd + h / 2 * k2v)[0]
        k4q, k4v = qd + h * k3v, accel(t + h, q + h * k3q, qd + h * k3v)[0]
        q += h / 6 * (k1q + 2 * k2q + 2 * k3q + k4q)
        qd += h / 6 * (k1v + 2 * k2v + 2 * k3v + k4v)
        t += h
        a, xd = accel(t, q, qd)
        force = M * a - K * (xd - q - 2 * R) + c * qd
        if force < 0:
            break
        out.append((t, force, math.sqrt(4 * R * R - q * q / 4)))
    return np.array(out)


def watermelon_seed(engine: str = "ball", R: float = SEED["R"], e0: float = SEED["e0"],
                    K: float = SEED["K"], M: float = SEED["M"], kn: float = 1e6) -> Engine:
    """An engine of name `engine` on `watermelon_seed_scene(R, e0, K, M, kn)` (thesis 5.7,
    Fig. 5.16), at rest, nothing moving yet."""
    return make_engine(watermelon_seed_scene(R, e0, K, M, kn), engine)


class Frame(NamedTuple):
    """The contacts and the wall end points after one cycle."""

    contacts: Contacts
    walls: list[tuple[np.ndarray, np.ndarray]]


class SeedRun(NamedTuple):
    """A squeezed watermelon seed: the engine (left at t_end), the time after each cycle `t`,
    the platen force then `force` (compressive positive), the disc centres then `x` (T, 3, 2),
    the rigid-body model's history `model` (rows of time, F, e; see `seed_model`), and the
    contacts and walls of every cycle (`frames`, only when asked for)."""

    engine: Engine
    t: np.ndarray
    force: np.ndarray
    x: np.ndarray
    model: np.ndarray
    frames: list[Frame] | None = None


def squeeze_seed(engine: str = "ball", window: int = 20, t_end: float = 0.3,
                 keep_frames: bool = False) -> SeedRun:
    """Run the watermelon seed of thesis 5.7, Fig. 5.16 (`watermelon_seed` with the SEED
    values) for t_end, one cycle at a time, the platen's driver moving down at SEED["v"].

    The number of cycles is a multiple of `window`, so the force can be averaged over windows.
    With `keep_frames` the contacts and walls of every cycle are kept (for `figure_5_16`).
    """
    R, e0, K, M, v = (SEED[k] for k in ("R", "e0", "K", "M", "v"))
    eng = watermelon_seed(engine, R, e0, K, M)
    eng.set_wall_motion(SEED_TOP, (0.0, -v), 0.0)
    n = window * round(t_end / eng.dt / window)
    f = np.zeros(n)
    xs = np.zeros((n, 3, 2))
    frames = [] if keep_frames else None
    for i in range(n):
        eng.step(1)
        f[i] = eng.wall_forces()[SEED_TOP, 1]
        xs[i] = eng.discs()["x"]
        if frames is not None:
            frames.append(Frame(eng.contacts(), eng.wall_segments()))
    t = eng.dt * np.arange(1, n + 1)
    ref = seed_model(e0, K, M, 2 * math.sqrt(K * M), v, math.pi * R * R, R, t[-1])
    return SeedRun(eng, t, f, xs, ref, frames)


# ---------------------------------------------------------------- drawing



def _scene_walls(scene: Scene) -> list[tuple[np.ndarray, np.ndarray]]:
    return [(w.point, w.point + w.length * w.direction) for w in scene.walls]


def _draw_state(ax, x, r, walls, contacts: Contacts | None, fmax: float,
                lim: tuple[tuple[float, float], tuple[float, float]],
                labels: Sequence[str] = ()) -> None:
    """Discs, walls and (with `contacts`) the compressive contact forces on `ax`, the force
    lines MAX_WIDTH * Fn / fmax points wide (at least 2 MIN_WIDTH, to stay visible), within
    the limits `lim`."""
    x = np.asarray(x, float).reshape(-1, 2)
    r = np.asarray(r, float)
    ax.add_collection(EllipseCollection(
        2 * r, 2 * r, np.zeros(len(r)), units="xy", offsets=x, offset_transform=ax.transData,
        facecolors=plot.DISC_FACE, edgecolors=plot.DISC_EDGE, linewidths=0.8, zorder=1))
    segs = np.array([np.stack([np.asarray(a, float), np.asarray(b, float)]) for a, b in walls])
    ax.add_collection(LineCollection(segs, colors=plot.WALL_COLOUR, linewidths=4.0,
                                     capstyle="butt", zorder=3))
    if contacts is not None and len(contacts):
        lines, _, _ = network_segments(x, contacts)
        fn = contacts.fn[contacts.unique() & (contacts.fn > 0)]
        if len(lines):
            widths = np.maximum(MAX_WIDTH * fn / fmax, 2 * MIN_WIDTH)
            ax.add_collection(LineCollection(lines, linewidths=widths, colors=plot.FORCE_COLOUR,
                                             capstyle="butt", zorder=2))
    for xi, label in zip(x, labels, strict=False):
        ax.text(xi[0], xi[1], label, ha="center", va="center", fontsize=11,
                fontweight="bold", color="0.35", zorder=4)
    ax.set_xlim(*lim[0])
    ax.set_ylim(*lim[1])
    ax.set_aspect("equal")
    ax.set_xticks([])
    ax.set_yticks([])


def _fmax(*contacts: Contacts | None) -> float:
    vals = [c.fn.max() for c in contacts if c is not None and len(c) and c.fn.max() > 0]
    return float(max(vals)) if vals else 1.0


# ---------------------------------------------------------------- Fig. 5.7


@dataclass(frozen=True)
class ThreeDiscsFigure:
    """What `figure_5_7` drew, measured on the runs (forces compressive positive).

    Attributes:
        path: the PNG written.
        engine: the engine's name.
        friction: the frictional case's coefficient (panel c).
        travel: the driver's travel in both runs, length.
        K: the platen's spring stiffness, force/length.
        collapse_force: without friction, the largest platen force sampled while the top disc
            falls (driver past 0.5 R, the top disc still above 1.1 R): ~0, nothing carried.
        smooth_force: without friction, the platen force at the end (driver stopped, platen
            settled), the three discs on the floor: K (travel - sqrt(3) R - overlaps).
        rough_force: with friction, the platen force at the end: ~K travel if it stands.
    """

    path: Path
    engine: str
    friction: float
    travel: float
    K: float
    collapse_force: float
    smooth_force: float
    rough_force: float


def _collapse_force(run: ThreeDiscsRun, R: float = 1.0) -> float:
    p = run.press
    falling = (p.s > 0.5 * R) & (p.x[:, 2, 1] > 1.1 * R)
    return float(p.force[falling].max()) if falling.any() else math.nan


def figure_5_7(path: str | Path, engine: str = "ball", friction: float = 1.0,
               runs: tuple[ThreeDiscsRun, ThreeDiscsRun] | None = None,
               dpi: float = plot.DPI) -> ThreeDiscsFigure:
    """Thesis 5.3, Fig. 5.7: "Demonstration that friction enables a structure to sustain load
    immediately without collapsing", as a PNG.

    Panels: (a) the initial configuration (`three_discs_scene`); (b) without friction and
    (c) with `friction` (above MU_CRIT = 2 - sqrt 3 to stand), each at the end of
    `crush_three_discs` (the driver moved 2 R down and stopped, the platen settled), with the
    contact forces drawn and the measured platen force in the panel's caption; (d) the platen
    force against the driver's travel for both. Without friction the bottom discs roll apart
    and the top disc comes down to the floor carrying nothing; only once the three lie on the
    floor does the force build. With friction the structure stands and the force follows the
    driver from the start.

    Args:
        path: PNG file to write; its parent directory is created.
        engine: "ball" or "pymunk".
        friction: the frictional case's coefficient.
        runs: (frictionless, frictional) runs from `crush_three_discs(engine, 0.0)` and
            `crush_three_discs(engine, friction)`, to draw runs already made (their engine
            and friction then stand); run when None. Only read, never stepped.
        dpi: resolution of the PNG, dots per inch.

    Returns:
        The path and the forces the captions quote.
    """
    if runs is None:
        runs = (crush_three_discs(engine, 0.0), crush_three_discs(engine, friction))
    smooth, rough = runs
    engine, friction = rough.engine.name, rough.friction
    R, K = 1.0, rough.K
    travel = rough.press.travel
    scene0 = three_discs_scene(friction, K=K)
    states = []
    for run in runs:
        eng = run.engine
        states.append((eng.discs(), eng.contacts(), eng.wall_segments(),
                       float(eng.wall_forces()[THREE_DISCS_TOP, 1])))
    collapse = _collapse_force(smooth, R)
    result = ThreeDiscsFigure(Path(path), engine, friction, travel, K, collapse,
                              states[0][3], states[1][3])

    xmax = max(2.6 * R, max(float(np.abs(s[0]["x"][:, 0]).max()) + 1.4 * R for s in states))
    lim = ((-xmax, xmax), (-0.35 * R, R * (2 + S3) + 0.45 * R))
    fmax = _fmax(states[0][1], states[1][1])

    down = np.flatnonzero(smooth.press.x[:, 2, 1] < 1.01 * R)  # the top disc on the floor
    s_floor = float(smooth.press.s[down[0]]) if len(down) else math.nan

    fig = plot.new_figure(13.5, 9.0, dpi, layout="constrained")
    grid = fig.add_gridspec(3, 2, width_ratios=[1.3, 1.0])
    ax = fig.add_subplot(grid[0, 0])
    _draw_state(ax, scene0.bed.x, scene0.bed.r, _scene_walls(scene0), None, fmax, lim)
    top0 = R * (2 + S3)
    ax.annotate("", xy=(0.0, top0 + 0.05), xytext=(0.0, top0 + 0.42),
                arrowprops={"arrowstyle": "-|>", "color": "tab:red", "lw": 2})
    ax.text(lim[0][0] + 0.2 * R, top0 - 0.2 * R,
            f"platen: a spring (K = {K:.4g})\nto a driver moving down", color="tab:red",
            fontsize=8.5, va="top")
    ax.set_title("(a) initial configuration", loc="left", fontsize=11)
    ax.set_xlabel("R = 1; the discs just touch; no load", loc="left", fontsize=9,
                  color=plot.NOTE_COLOUR)

    captions = [
        ("(b) without friction (μ = 0): the structure collapses",
         f"platen force while the top disc falls: max {collapse:.3g}\n"
         f"at the end, the discs lined up on the floor: F = {states[0][3]:.4g}"),
        (f"(c) with friction (μ = {friction:g} {'>' if friction > MU_CRIT else '<'} 2 - √3 = "
         f"{MU_CRIT:.3f}): "
         + ("it carries load" if states[1][3] > 0.5 * K * travel else "it collapses too"),
         f"platen force at the end: F = {states[1][3]:.4g} (K × travel = {K * travel:.4g})"),
    ]
    for row, (d, c, walls, _), (title, note) in zip((1, 2), states, captions, strict=True):
        ax = fig.add_subplot(grid[row, 0])
        _draw_state(ax, d["x"], d["r"], walls, c, fmax, lim)
        ax.set_title(title, loc="left", fontsize=11)
        ax.set_xlabel(note, loc="left", fontsize=9, color=plot.NOTE_COLOUR)

    ax = fig.add_subplot(grid[:, 1])
    for run, colour, label in ((smooth, "tab:red", "μ = 0"),
                               (rough, "tab:blue", f"μ = {friction:g}")):
        p = run.press
        ax.plot(np.r_[0.0, p.s], np.r_[0.0, p.force], color=colour, lw=1.8,
                label=f"{label}: measured while pressing")
        ax.plot([p.travel], [run.engine.wall_forces()[THREE_DISCS_TOP, 1]], "o", color=colour,
                ms=7, label=f"{label}: at the end, settled")
    s = np.linspace(0.0, travel, 50)
    ax.plot(s, K * s, ":", color="0.3", lw=1.2, label="K s: a rigid structure, settled")
    s2 = s[s >= S3 * R]
    ax.plot(s2, K * (s2 - S3 * R), "--", color="0.3", lw=1.2,
            label="K (s - √3 R): the discs lined up, settled")
    if math.isfinite(s_floor):
        ax.axvline(s_floor, color="tab:red", lw=0.8, ls=":")
        ax.text(s_floor, 0.45, "top disc on\nthe floor ", transform=ax.get_xaxis_transform(),
                fontsize=8.5, ha="right", va="center", color="tab:red")
    ax.set_xlabel("driver travel s (length units; R = 1; 1 per time unit)")
    ax.set_ylabel(f"platen force (force units; K = {K:.4g} per length unit)")
    ax.set_title("(d) platen force against driver travel", loc="left", fontsize=11)
    ax.set_xlim(0.0, travel * 1.03)
    ax.set_ylim(-0.03 * K * travel, 1.08 * K * travel)
    ax.grid(True, alpha=0.4)
    ax.legend(fontsize=8.5, loc="upper left")
    ax.text(0.98, 0.3, "without friction the top disc runs ahead of the platen,\n"
            "which its dashpot holds back behind the driver:\n"
            "the force builds once the platen reaches the lined-up discs",
            transform=ax.transAxes, ha="right", va="center", fontsize=8.5, color=plot.NOTE_COLOUR)

    fig.suptitle("Thesis Fig. 5.7: Demonstration that friction enables a structure to sustain "
                 "load immediately without collapsing", fontsize=12.5)
    fig.supxlabel(
        f"Engine {engine}. Three discs, R = 1, kn = ks = 1e6, density 1, no gravity. The "
        f"platen's driver moves {travel:.2f} down at 1 per time unit, stops, and the discs "
        "settle for 2000 cycles\n(without friction the bottom discs keep sliding apart). "
        f"Contact forces: line width ∝ normal force, {MAX_WIDTH:g} pt = {fmax:.4g}.\n"
        "Forces, lengths and times are the scene's units (the thesis gives none).",
        fontsize=9, color=plot.NOTE_COLOUR)
    plot.save(fig, path, tight=False)
    return result


# ---------------------------------------------------------------- Fig. 5.16


@dataclass(frozen=True)
class SeedFigure:
    """What `figure_5_16` drew, measured on the run and the rigid-body model (times in the
    scene's time unit, forces compressive positive).

    Attributes:
        path: the PNG written.
        engine: the engine's name.
        peak_force, peak_time: the largest platen force averaged over windows of `window`
            cycles, and the window's middle time.
        drop_time: the time after which the platen carries nothing (the first cycle of the
            last force-free stretch).
        final_force: the platen force at the end of the run.
        model_peak_force, model_peak_time, model_drop_time: the same from `seed_model`.
        snapshot_times: the times of the snapshots drawn.
    """

    path: Path
    engine: str
    peak_force: float
    peak_time: float
    drop_time: float
    final_force: float
    model_peak_force: float
    model_peak_time: float
    model_drop_time: float
    snapshot_times: tuple[float, ...]


def figure_5_16(path: str | Path, engine: str = "ball", run: SeedRun | None = None,
                window: int = 20, dpi: float = plot.DPI) -> SeedFigure:
    """Thesis 5.7, Fig. 5.16: "Collapse of a force structure within a bed" (the watermelon
    seed), as a PNG.

    Top: the three discs with their contact forces at the start, at the peak platen force,
    just before the force drops and at the end of the run (B shot out). Bottom: the platen's
    force against time, per cycle and averaged over windows of `window` cycles, with the
    rigid-body model's curve (`seed_model`) beside it.

    Args:
        path: PNG file to write; its parent directory is created.
        engine: "ball" or "pymunk".
        run: a run from `squeeze_seed(engine, keep_frames=True)` to draw; run when None. Only
            its arrays and frames are read.
        window: cycles per averaging window (the run's length must be a multiple).
        dpi: resolution of the PNG, dots per inch.

    Returns:
        The path and the times and forces the figure quotes.
    """
    if run is None:
        run = squeeze_seed(engine, window, keep_frames=True)
    if run.frames is None:
        raise ValueError("figure_5_16 needs a run made with squeeze_seed(..., keep_frames=True)")
    engine = run.engine.name
    R = SEED["R"]
    t, f, xs, ref = run.t, run.force, run.x, run.model
    dt = float(t[0])
    fw = f.reshape(-1, window).mean(axis=1)
    tw = t.reshape(-1, window).mean(axis=1)
    k = int(np.argmax(fw))
    live = np.flatnonzero(f)
    last = int(live[-1]) if len(live) else 0
    drop_time = float(t[last + 1]) if last + 1 < len(t) else math.nan
    m = int(np.argmax(ref[:, 1]))

    # snapshots: the start, then the windows of the peak, of the last force above 30 % of the
    # peak, and the last window; each drawn at its middle cycle with the contact forces and the
    # platen force averaged over the window (pymunk's per-cycle impulses jitter)
    falling = np.flatnonzero(fw[k:] < 0.3 * fw[k])
    wins = [k, k + int(falling[0]) - 1 if len(falling) else last // window, len(fw) - 1]
    picks = [j * window + window // 2 for j in wins]
    shown = [_mean_contacts([fr.contacts for fr in run.frames[j * window:(j + 1) * window]])
             for j in wins]
    scene0 = watermelon_seed_scene()
    result = SeedFigure(Path(path), engine, float(fw[k]), float(tw[k]), drop_time,
                        float(f[-1]), float(ref[m, 1]), float(ref[m, 0]), float(ref[-1, 0]),
                        (0.0, *(float(t[i]) for i in picks)))

    fig = plot.new_figure(13.0, 9.6, dpi, layout="constrained")
    grid = fig.add_gridspec(2, 4, height_ratios=[1.25, 1.0])
    fmax = _fmax(*shown)
    xmax = max(2.2 * R, float(xs[picks, :, 0].max()) + 1.3 * R)
    ytop = float(scene0.bed.x[2, 1]) + 1.5 * R
    lim = ((-1.45 * R, xmax), (-0.3 * R, ytop))
    states = [(scene0.bed.x, None, _scene_walls(scene0), 0.0)]
    states += [(xs[i], c, run.frames[i].walls, fw[j])
               for i, j, c in zip(picks, wins, shown, strict=True)]
    titles = ["(a) start: the platen rests on C",
              "(b) the peak force: B wedged out",
              "(c) the force falling: B slips out",
              "(d) after the drop: B shot out"]
    for j, ((x, c, walls, fj), title, ts) in enumerate(zip(states, titles,
                                                             result.snapshot_times,
                                                             strict=True)):
        ax = fig.add_subplot(grid[0, j])
        _draw_state(ax, x, scene0.bed.r, walls, c, fmax, lim, labels="ABC")
        ax.set_title(title, loc="left", fontsize=10)
        ax.set_xlabel(f"t = {ts:.3f}; B's offset e = {x[1, 0]:.2f} R\n"
                      f"platen force (window mean): {fj:.4g}", loc="left", fontsize=9,
                      color=plot.NOTE_COLOUR)

    ax = fig.add_subplot(grid[1, :])
    ax.plot(t, f, color="tab:blue", lw=0.6, alpha=0.45, label=f"{engine}: each cycle")
    ax.plot(tw, fw, color="tab:blue", lw=2.0, marker="o", ms=3,
            label=f"{engine}: mean over {window} cycles (peak {fw[k]:.4g} at t = {tw[k]:.3f}; "
                  f"zero from t = {drop_time:.3f})")
    ax.plot(np.r_[ref[:, 0], ref[-1, 0], t[-1]], np.r_[ref[:, 1], 0.0, 0.0], "--",
            color="black", lw=1.6,
            label=f"rigid-body model (peak {ref[m, 1]:.4g} at t = {ref[m, 0]:.3f}; "
                  f"zero from t = {ref[-1, 0]:.3f})")
    for label, ts in zip("abcd", result.snapshot_times, strict=True):
        ax.axvline(ts, color="0.55", lw=0.8, ls=":")
        ax.text(ts, 0.985, f" ({label})", transform=ax.get_xaxis_transform(),
                ha="right" if label == "d" else "left", va="top", fontsize=9, color="0.35")
    # per-cycle pymunk impulses jitter far above the mean; keep the curves readable
    top = 1.35 * max(float(fw.max()), float(ref[:, 1].max()))
    ax.set_ylim(-0.03 * top, top)
    if f.max() > top:
        ax.text(0.99, 0.06, f"per-cycle values reach {f.max():.4g} (clipped)",
                transform=ax.transAxes, ha="right", va="bottom", fontsize=8, color="tab:blue")
    ax.set_xlim(0.0, t[-1] + dt)
    ax.set_xlabel(f"time (time units; the driver moves at {SEED['v']:g} R per time unit; "
                  f"one cycle = {dt:.3g})")
    ax.set_ylabel("platen force (force units)")
    ax.set_title("(e) platen force against time", loc="left", fontsize=10)
    ax.grid(True, alpha=0.4)
    ax.legend(fontsize=8.5, loc="upper right", bbox_to_anchor=(1.0, 0.9))

    fig.suptitle("Thesis Fig. 5.16: Collapse of a force structure within a bed "
                 "(the watermelon seed)", fontsize=12.5)
    fig.supxlabel(
        f"Engine {engine}. Smooth discs A, B, C (R = 1, kn = 1e6, density 1), no gravity; "
        f"B starts {SEED['e0']:g} R off the A-C line; platen spring K = {SEED['K']:g}, "
        f"mass {SEED['M']:g}, critically damped, driver moving down at {SEED['v']:g}.\n"
        f"Snapshots (b)-(d): the middle cycle of a window of {window} cycles, contact "
        f"forces averaged over the window; line width ∝ normal force, {MAX_WIDTH:g} pt = "
        f"{fmax:.4g}.\nForces, lengths and times are the scene's units (the thesis gives "
        "none).", fontsize=9, color=plot.NOTE_COLOUR)
    plot.save(fig, path, tight=False)
    return result


def _mean_contacts(frames: Sequence[Contacts]) -> Contacts:
    """Each contact (disc, other) of `frames`, its normal and shear forces averaged over all
    the frames (0 where it was absent), its point, angle and indent from its last frame."""
    rows: dict[tuple[int, int], list] = {}
    for c in frames:
        for i in range(len(c)):
            key = (int(c.disc[i]), int(c.other[i]))
            row = rows.setdefault(key, [0.0, 0.0, 0.0, None, 0.0])
            row[0] += c.fn[i]
            row[1] += c.fs[i]
            row[2:] = [c.beta[i], c.point[i], c.indent[i]]
    n = max(len(frames), 1)
    keys = sorted(rows)
    vals = [rows[key] for key in keys]
    return Contacts(
        np.array([key[0] for key in keys], np.int64), np.array([key[1] for key in keys],
                                                               np.int64),
        np.array([v[0] / n for v in vals]), np.array([v[1] / n for v in vals]),
        np.array([v[2] for v in vals]), np.array([v[3] for v in vals]).reshape(-1, 2),
        np.array([v[4] for v in vals]), frames[0].n_discs if frames else 0)


# ---------------------------------------------------------------- both


def write_figures(out_dir: str | Path, engine: str = "ball") -> list[Path]:
    """Run both micro-scenes on `engine` and write fig_5_7_three_discs.png and
    fig_5_16_watermelon_seed.png into `out_dir` (created). Returns the paths."""
    out = Path(out_dir)
    return [figure_5_7(out / "fig_5_7_three_discs.png", engine).path,
            figure_5_16(out / "fig_5_16_watermelon_seed.png", engine).path]


if __name__ == "__main__":
    raise SystemExit("python -m crushbed.studies.microscenes is now `crushbed microscenes "
                     "OUT_DIR [--engine ball|pymunk]` (or python -m crushbed.cli.microscenes)")
