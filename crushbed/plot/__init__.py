"""The thesis's figures as PNG files (SPEC 9; Drlik 1987, sections 5.2 and 5.6).

* `force_curve`: top-wall force against calculation cycles with the disc count as a step curve
  (Figs. 5.5, 5.6, 5.10, 5.11, 5.17).
* `bed`: the discs, fragments marked, and optionally the contact-force network, line width by
  normal force and forces under 10 % of the maximum dotted (Figs. 5.1-5.4, 5.8, 5.9, 5.12, 5.13,
  5.15).
* `shear_curve`: shear resultant against the angle of the plane for chosen discs (Fig. 5.14).
* `energy_budget`: where the work put into the bed went, over the run (history.csv's energy
  columns, crushbed.sim.history).

Everything is drawn on a `matplotlib.figure.Figure` with an explicit Agg canvas; pyplot and its
global state are never touched, so the functions work headless and from several threads.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.collections import EllipseCollection, LineCollection
from matplotlib.figure import Figure
from matplotlib.lines import Line2D
from matplotlib.patches import Patch
from matplotlib.ticker import FuncFormatter, LogLocator, NullFormatter

from crushbed.physics.contacts import Contacts

__all__ = [
    "BROKE_EDGE",
    "BROKE_EDGE_ANIMATION",
    "COUNT_COLOUR",
    "CURVE_COLOUR",
    "DISC_EDGE",
    "DISC_FACE",
    "DPI",
    "FORCE_COLOUR",
    "FRAGMENT_FACE",
    "MAX_WIDTH",
    "MIN_WIDTH",
    "NOTE_COLOUR",
    "REFRAGMENT_FACE",
    "ROLLER_FACE",
    "WALL_COLOUR",
    "WEAK_FRACTION",
    "bed",
    "energy_budget",
    "force_curve",
    "network_segments",
    "periodic_cell",
    "place_labels",
    "roller_loads",
    "shear_curve",
    "size_distribution",
]

DPI = 120
#: Line width (points) of the largest contact force in the network plot.
MAX_WIDTH = 4.0
#: Smallest line width (points), so weak contacts stay visible.
MIN_WIDTH = 0.3
#: Forces below this fraction of the maximum are dotted (thesis 5.2: "less than ten percent").
WEAK_FRACTION = 0.1

# The palette of every crushbed figure and animation (crushbed.analysis.demo,
# crushbed.studies import these rather than copy them). Matplotlib colours.
#: Original discs: face and edge.
DISC_FACE = "#d9d9d9"
DISC_EDGE = "#3a3a3a"
#: Fragments (generation >= 1), and fragments of fragments (generation >= 2) where a figure
#: tells them apart.
FRAGMENT_FACE = "#f39c34"
REFRAGMENT_FACE = "#b2182b"
#: Edge of the discs that broke at the cycle shown; the animation's brighter shade.
BROKE_EDGE = "#c0007a"
BROKE_EDGE_ANIMATION = "#d000c0"
#: The contact-force network, and the walls.
FORCE_COLOUR = "#0b1f66"
WALL_COLOUR = "black"
ROLLER_FACE = "#5a6470"
#: The force curve (top-wall force) and the disc count beside it (with its break ticks).
CURVE_COLOUR = "tab:blue"
COUNT_COLOUR = "tab:red"
#: Notes written on a figure.
NOTE_COLOUR = "0.25"
_DOT_ON, _DOT_OFF = 1.5, 1.5  # dotted weak forces: dash and gap, points


def new_figure(width: float, height: float, dpi: float = DPI,
               layout: str | None = None) -> Figure:
    """A figure on its own Agg canvas (no pyplot state), for every crushbed figure."""
    fig = Figure(figsize=(width, height), dpi=dpi, layout=layout)
    FigureCanvasAgg(fig)
    return fig


_SUPERSCRIPT = str.maketrans("-0123456789", "\u207b\u2070\u00b9\u00b2\u00b3\u2074\u2075\u2076"
                             "\u2077\u2078\u2079")


def _power_of_ten(value: float, _pos=None) -> str:
    """A log axis's decade label as plain text, 10 with a superscript exponent: matplotlib's
    own labels are mathtext, whose parser costs a run's figures about 0.3 s to build."""
    if value <= 0:
        return ""
    exponent = round(float(np.log10(value)))
    if not np.isclose(value, 10.0 ** exponent, rtol=1e-9):
        return ""
    return "10" + str(exponent).translate(_SUPERSCRIPT)


def log_labels(axis) -> None:
    """Label a log axis's decades in plain text (`_power_of_ten`); its minor ticks too (as
    2x10⁹) when it shows less than a decade, so that some label is always on it."""

    def minor(value: float, _pos=None) -> str:
        lo, hi = sorted(axis.get_view_interval())
        if value <= 0 or lo <= 0 or hi / lo >= 10.0:
            return ""
        exponent = int(np.floor(np.log10(value)))
        return f"{value / 10.0 ** exponent:.2g}x10" + str(exponent).translate(_SUPERSCRIPT)

    axis.set_major_formatter(FuncFormatter(_power_of_ten))
    axis.set_minor_formatter(FuncFormatter(minor))


def place_labels(ax, xy: Sequence[tuple[float, float]], labels: Sequence[str],
                 fontsize: float = 6.0, color: str = "0.25") -> list:
    """Label points (data coordinates) so that no label overlaps another label or a point:
    each label goes to the nearest free place on rings around its point (right, left, above,
    below, then further out, to 8 rings), one off the first ring joined to its point by a thin
    line; where no place is free, the least crowded. Call it when the axes' scales, limits and
    layout are final: the places are measured on the canvas. Returns the annotations."""
    fig = ax.figure
    renderer = fig.canvas.get_renderer()
    box = ax.get_window_extent(renderer)
    px = fig.dpi / 72.0  # pixels a point
    data = np.asarray(xy, float).reshape(-1, 2)
    with np.errstate(all="ignore"):
        pts = ax.transData.transform(data)
    mark = 4.0 * px  # a marker's half-size
    taken = [(x - mark, y - mark, x + mark, y + mark) for x, y in pts if np.isfinite([x, y]).all()]
    angles = np.radians([20, -20, 160, -160, 60, -60, 120, -120, 90, -90, 0, 180])

    def crowding(b) -> float:
        if b[0] < box.x0 or b[2] > box.x1 or b[1] < box.y0 or b[3] > box.y1:
            return np.inf
        return sum(max(0.0, min(b[2], t[2]) - max(b[0], t[0]))
                   * max(0.0, min(b[3], t[3]) - max(b[1], t[1])) for t in taken)

    out = []
    for (x, y), point, label in zip(pts, data, labels, strict=True):
        if not np.isfinite([x, y]).all():
            continue
        probe = ax.text(0, 0, label, fontsize=fontsize)
        ext = probe.get_window_extent(renderer)
        probe.remove()
        w, h = ext.width + 2.0 * px, ext.height + 2.0 * px
        best = None
        for ring in range(8):
            r = (5.0 + 9.0 * ring) * px
            for a in angles:
                c, s = np.cos(a), np.sin(a)
                cx = x + r * c + np.sign(np.round(c, 6)) * w / 2.0
                cy = y + r * s + np.sign(np.round(s, 6)) * h / 2.0
                b = (cx - w / 2.0, cy - h / 2.0, cx + w / 2.0, cy + h / 2.0)
                score = crowding(b)
                if best is None or score < best[0]:
                    best = (score, ring, cx, cy, b)
                if score == 0.0:
                    break
            if best[0] == 0.0:
                break
        _, ring, cx, cy, b = best
        taken.append(b)
        line = {"arrowstyle": "-", "color": "0.6", "lw": 0.5, "shrinkA": 0, "shrinkB": 2}
        an = ax.annotate(label, tuple(point), xytext=((cx - x) / px, (cy - y) / px),
                         textcoords="offset points", fontsize=fontsize, color=color,
                         ha="center", va="center", arrowprops=line if ring else None)
        an.set_in_layout(False)
        out.append(an)
    return out


def save(fig: Figure, path: str | Path, tight: bool = True) -> Path:
    """Write `fig` as a PNG, creating the folder; `tight` crops to what is drawn."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=fig.dpi, bbox_inches="tight" if tight else None)
    return path


# --------------------------------------------------------------------------------------------
# Fig. 5.5: force / deflection curve with the disc count
# --------------------------------------------------------------------------------------------


def break_cycles(x: np.ndarray, n_discs: np.ndarray) -> np.ndarray:
    """The x values (first rows) at which the disc count goes up, i.e. where discs broke."""
    x = np.asarray(x, float)
    n = np.asarray(n_discs, float)
    if len(n) < 2:
        return np.zeros(0)
    return x[1:][np.diff(n) > 0]


#: Axis labels of the columns a force curve may be drawn against, besides cycles.
X_LABELS = {"volumetric_strain": "Volumetric strain 1 - A / A0 (the cell's area A)",
            "time": "Time (time units)"}


def force_curve(
    history: Mapping[str, np.ndarray],
    path: str | Path,
    title: str = "",
    x: str = "cycle",
    wall_y0: float | None = None,
    y: str = "top_force",
    label: str | None = None,
    breaks: Sequence[int] | None = None,
) -> Path:
    """Top-wall force against calculation cycles, with the disc count (thesis Fig. 5.5).

    With y = "cell_syy" (a periodic cell without walls) the cell's stress syy is drawn instead;
    any other column with `label` naming it ("Force on wall 'bottom' (force units)").

    The force (`top_force`, compressive positive) is drawn on a log axis, skipping non-positive
    samples (a linear axis is used if no sample is positive). The number of discs (`n_discs`) is
    drawn as a step curve on a twin right axis, and each break event (a row where the count goes
    up; breakage is tested only at discrete intervals, thesis 5.2) is marked with a small tick
    at the bottom of the plot; `breaks` gives those cycles instead (events.csv's, which a
    count that also rises with a feed cannot tell). When `x` is "cycle" the axis is in
    thousands of cycles, as in the thesis. If the history has `top_wall_y` and the wall moves
    monotonically, a secondary top axis gives the wall displacement (initial minus current
    `top_wall_y`).

    Args:
        history: columns of the run's history (history.csv), each a 1-D array of equal length.
        path: PNG file to write; its parent directory is created.
        title: figure title.
        x: column for the horizontal axis.
        wall_y0: the top wall's height the displacement is counted from (default: the first
            row's; give the run's start when the history is a window of a longer run).

    Returns:
        The path written.
    """
    for key in (x, y):
        if key not in history:
            raise KeyError(f"history has no column {key!r}; columns are {sorted(history)}")
    xv = np.asarray(history[x], float)
    force = np.asarray(history[y], float)
    what, unit = (("Top-wall force", "force units") if y == "top_force" else
                  ("Cell stress syy", "force/length") if y == "cell_syy" else (y, "-"))
    if label is not None:
        what, unit = label.rsplit(" (", 1) if " (" in label else (label, "-)")
        unit = unit[:-1]
    scale = 1e3 if x == "cycle" else 1.0
    xs = xv / scale

    fig = new_figure(8.0, 5.0)
    ax = fig.add_subplot()
    positive = force > 0
    use_log = bool(positive.any())
    shown = np.where(positive, force, np.nan) if use_log else force
    handles = [ax.plot(xs, shown, color=CURVE_COLOUR, lw=1.4, label=what)[0]]
    if use_log:
        ax.set_yscale("log")
        log_labels(ax.yaxis)
    ax.set_xlabel("Calculation cycles (x 10^3)" if x == "cycle" else
                  X_LABELS.get(x, x))
    ax.set_ylabel(f"{what} ({unit})", color=CURVE_COLOUR)
    ax.tick_params(axis="y", colors=CURVE_COLOUR, which="both")
    ax.grid(True, which="major", alpha=0.5)
    ax.grid(True, which="minor", alpha=0.15)
    if len(xs):
        ax.set_xlim(xs.min(), xs.max() if xs.max() > xs.min() else xs.min() + 1.0)

    if "n_discs" in history:
        n = np.asarray(history["n_discs"], float)
        ax2 = ax.twinx()
        handles.append(
            ax2.step(xs, n, where="post", color=COUNT_COLOUR, lw=1.6, label="Number of discs")[0]
        )
        ax2.set_ylabel("Number of discs", color=COUNT_COLOUR)
        ax2.tick_params(axis="y", colors=COUNT_COLOUR)
        ax2.yaxis.get_major_locator().set_params(integer=True)
        if len(n):
            lo, hi = n.min(), n.max()
            pad = max(1.0, 0.08 * (hi - lo))
            ax2.set_ylim(lo - pad, hi + pad)
        if breaks is None:
            breaks = break_cycles(xs, n)
        else:  # cycles, on this axis
            cyc = np.asarray(history["cycle"], float)
            breaks = np.interp(np.unique(np.asarray(breaks, float)), cyc, xv) / scale
        if len(breaks):
            ax.vlines(breaks, 0.0, 0.035, transform=ax.get_xaxis_transform(),
                      color=COUNT_COLOUR, lw=1.2)
            handles.append(Line2D([], [], color=COUNT_COLOUR, lw=1.2, marker="|", ls="none",
                                  markersize=8, label=f"Checks with breaks ({len(breaks)})"))

    if x == "cycle" and "top_wall_y" in history and len(xs) > 1:
        y0 = float(history["top_wall_y"][0]) if wall_y0 is None else float(wall_y0)
        disp = y0 - np.asarray(history["top_wall_y"], float)
        if np.all(np.diff(xs) > 0) and np.all(np.diff(disp) > 0):
            top = ax.secondary_xaxis(
                "top",
                functions=(lambda c: _interp_linear(c, xs, disp),
                           lambda d: _interp_linear(d, disp, xs)),
            )
            top.set_xlabel("Top-wall displacement (length units)", fontsize=9, color="0.35")
            top.tick_params(labelsize=8, colors="0.35")

    ax.legend(handles=handles, loc="upper left", fontsize=9, framealpha=0.9)
    if title:
        ax.set_title(title)
    # fixed margins that hold this layout (the top one leaves room for the displacement axis
    # and the title): no second draw to crop it (bbox "tight")
    fig.subplots_adjust(left=0.11, right=0.89, bottom=0.11, top=0.83)
    return save(fig, path, tight=False)


#: The energy budget's sinks, bottom to top: history column (or how to make it) and label.
ENERGY_SINKS = (
    ("energy_elastic", "elastic (contact springs)", "#4c72b0"),
    ("energy_kinetic", "kinetic", "#dd8452"),
    ("loss_global_damping", "global damping", "#55a868"),
    ("loss_contact_damping", "contact dashpots", "#8172b3"),
    ("loss_slip", "friction (slip)", "#937860"),
    ("loss_velocity_cap", "velocity cap", "#da8bc3"),
    ("released_by_breaks", "released by breaks (springs and fines)", "#8c8c8c"),
)


def _inputs_named(cols: dict) -> str:
    """What put the work in, of the history's work columns that moved: the walls and rollers
    (work_<name>), the periodic cell (work_cell), gravity."""
    def moved(keys):
        return any(np.any(cols[k] != cols[k][0]) for k in keys)

    bodies = [k for k in cols if k.startswith("work_") and k != "work_cell"]
    parts = [what for what, keys in (("walls and rollers", bodies), ("the cell", ["work_cell"]),
                                     ("gravity", ["gravity_work"]))
             if all(k in cols for k in keys) and keys and moved(keys)]
    return ", ".join(parts) or "none"


def energy_budget(history: Mapping[str, np.ndarray], path: str | Path, title: str = "") -> Path:
    """Where the work put into the bed went: the budget's sinks stacked over cycles, the work
    put in (by the walls, rollers, cell and gravity: the legend names those that moved) as a
    line over them, and what is not accounted for (the residual) below (SPEC 2-3;
    crushbed.sim.history's energy columns). Sinks an engine does not report are left out; then
    the residual is their sum, and the legend says so.

    Everything is measured from the first row: the stored energy at its cycle is the zero.
    """
    cols = {k: np.asarray(v, float) for k, v in history.items()}
    if "energy_kinetic" not in cols:
        raise KeyError("history has no energy columns (energy_kinetic, ...): run it again with "
                       "this version of crushbed")
    xs = cols["cycle"] / 1e3
    inputs = sum((v - v[0] for k, v in cols.items()
                  if k.startswith("work_") or k == "gravity_work"), np.zeros(len(xs)))
    released = np.zeros(len(xs))
    for key in ("energy_breakage", "energy_fines"):
        if key in cols:
            released -= cols[key] - cols[key][0]
    cols["released_by_breaks"] = released
    fig = new_figure(8.0, 6.0)
    ax, res = fig.subplots(2, 1, sharex=True, height_ratios=(3, 1))
    bottom = np.zeros(len(xs))
    for key, label, colour in ENERGY_SINKS:
        if key not in cols:
            continue
        part = cols[key] - cols[key][0]
        ax.fill_between(xs, bottom, bottom + part, color=colour, lw=0, label=label, step=None)
        bottom = bottom + part
    ax.plot(xs, inputs, color="black", lw=1.4, label=f"work put in ({_inputs_named(cols)})")
    ax.set_ylabel("Energy since the first row (force x length)")
    ax.grid(True, alpha=0.4)
    ax.legend(loc="upper left", fontsize=8, framealpha=0.9)
    if "energy_residual" in cols:
        resid = cols["energy_residual"] - cols["energy_residual"][0]
        scale = max(float(np.abs(inputs).max()), 1e-300)
        known = all(k in cols for k, _, _ in ENERGY_SINKS[:6])
        res.plot(xs, 100.0 * resid / scale, color=NOTE_COLOUR, lw=1.2)
        res.set_ylabel("residual, % of\nwork put in" if known else
                       "not accounted for\n(the solver's own\nlosses), % of work in",
                       fontsize=8)
        res.grid(True, alpha=0.4)
    res.set_xlabel("Calculation cycles (x 10^3)")
    if title:
        ax.set_title(title)
    return save(fig, path, tight=False)  # the default margins hold it (force_curve)


def _interp_linear(v, xp, fp):
    """np.interp, but continued linearly past both ends (np.interp clamps there, which puts
    secondary-axis ticks at the wrong place)."""
    v = np.asarray(v, float)
    out = np.interp(v, xp, fp)
    lo_slope = (fp[1] - fp[0]) / (xp[1] - xp[0])
    hi_slope = (fp[-1] - fp[-2]) / (xp[-1] - xp[-2])
    out = np.where(v < xp[0], fp[0] + (v - xp[0]) * lo_slope, out)
    return np.where(v > xp[-1], fp[-1] + (v - xp[-1]) * hi_slope, out)


# --------------------------------------------------------------------------------------------
# Figs. 5.1-5.4, 5.12-5.13: the bed and its contact-force network
# --------------------------------------------------------------------------------------------


def network_segments(
    x: np.ndarray, contacts: Contacts
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Line segments, widths and dotted mask of the contact-force network (thesis 5.2).

    The contacts' lines (`Contacts.lines`: one per physical contact, a pair that meets across
    a periodic cell's side as two half segments) that carry a compressive normal force
    (Fn > 0). The width is proportional to Fn / max Fn, `MAX_WIDTH` points at the maximum and
    at least `MIN_WIDTH`; contacts under `WEAK_FRACTION` of the maximum are dotted.

    Args:
        x: disc centres, shape (N, 2).
        contacts: the bed's contact records.

    Returns:
        segments (K, 2, 2), widths (K,) in points, dotted (K,) bool.
    """
    rows, segments, _ = contacts.lines(x)
    fn = contacts.fn[rows]
    segments, fn = segments[fn > 0], fn[fn > 0]
    if len(fn) == 0:
        return np.zeros((0, 2, 2)), np.zeros(0), np.zeros(0, bool)
    ratio = fn / fn.max()
    widths = np.maximum(MAX_WIDTH * ratio, MIN_WIDTH)
    dotted = ratio < WEAK_FRACTION
    return segments, widths, dotted


def _mask(m: np.ndarray | None, n: int) -> np.ndarray:
    if m is None:
        return np.zeros(n, bool)
    m = np.asarray(m, bool)
    if m.shape != (n,):
        raise ValueError(f"mask has shape {m.shape}, expected ({n},)")
    return m


def bed(
    x: np.ndarray,
    r: np.ndarray,
    walls: Sequence[tuple[np.ndarray, np.ndarray]],
    path: str | Path,
    contacts: Contacts | None = None,
    fragment: np.ndarray | None = None,
    broke_now: np.ndarray | None = None,
    title: str = "",
    marked_label: str = "Broke this step",
    labels: Mapping[int, str] | None = None,
    rollers: Sequence[Mapping[str, float]] = (),
) -> Path:
    """The bed at one moment, optionally with its contact-force network.

    Thesis Figs. 5.1-5.4 (the bed, fragments marked) and 5.12-5.13, 5.15 (the contact forces
    superimposed on the bed: "the thicker the line, the greater the force ... The dotted lines
    indicate forces less than ten percent of the maximum", section 5.2).

    Original discs are light grey with a dark edge, fragments orange, discs that broke at this
    step get a thick magenta edge. Walls are thick black segments. Contact forces are navy
    lines on top of the discs (see `network_segments`).

    Args:
        x: disc centres (N, 2).
        r: radii (N,).
        walls: each wall as its two end points.
        path: PNG file to write; its parent directory is created.
        contacts: contact records; when given, the force network is drawn.
        fragment: (N,) bool, discs that are fragments of a broken disc.
        broke_now: (N,) bool, discs that broke (or were just created) at this step.
        title: figure title.
        marked_label: legend text for the `broke_now` discs (e.g. "Discs A, B, C").
        labels: disc index -> text written on the disc (e.g. the thesis's "A", "B", "C").
        rollers: each roller's x, y, radius and angle (BallEngine.rollers()), drawn dark with
            a spoke that shows how far it has turned.

    Returns:
        The path written.
    """
    x = np.asarray(x, float).reshape(-1, 2)
    r = np.asarray(r, float).reshape(-1)
    n = len(r)
    rolls = np.array([[ro["x"], ro["y"], ro["radius"], ro.get("angle", 0.0)]
                      for ro in rollers]).reshape(-1, 4)
    frag = _mask(fragment, n)
    now = _mask(broke_now, n)
    wall_segs = np.array([np.stack([np.asarray(a, float), np.asarray(b, float)])
                          for a, b in walls]).reshape(-1, 2, 2)

    # Extent of the scene, for the limits (collections do not autoscale) and the figure shape.
    pts = [x - r[:, None], x + r[:, None], wall_segs.reshape(-1, 2),
           rolls[:, :2] - rolls[:, 2:3], rolls[:, :2] + rolls[:, 2:3]]
    allp = np.concatenate([p for p in pts if len(p)]) if n or len(wall_segs) or len(rolls) \
        else np.zeros((1, 2))
    lo, hi = allp.min(axis=0), allp.max(axis=0)
    span = np.maximum(hi - lo, 1e-9)
    pad = 0.03 * span.max()
    lo, hi = lo - pad, hi + pad
    aspect = (hi[1] - lo[1]) / (hi[0] - lo[0])
    width = 8.0
    height = float(np.clip(width * aspect, 3.0, 11.0))
    if width * aspect > 11.0:
        width = float(max(11.0 / aspect, 3.0))

    fig = new_figure(width, height + 0.9)
    ax = fig.add_subplot()
    ax.set_aspect("equal")
    ax.set_xlim(lo[0], hi[0])
    ax.set_ylim(lo[1], hi[1])

    legend: list = []
    if n:
        face = np.where(frag, FRAGMENT_FACE, DISC_FACE)
        edge = np.where(now, BROKE_EDGE, DISC_EDGE)
        edge_w = float(np.clip(0.6 * np.sqrt(300.0 / n), 0.15, 0.6))  # thinner in big beds
        lw = np.where(now, max(1.6, 3 * edge_w), edge_w)
        discs = EllipseCollection(
            2 * r, 2 * r, np.zeros(n), units="xy", offsets=x, offset_transform=ax.transData,
            facecolors=face, edgecolors=edge, linewidths=lw, zorder=1,
        )
        ax.add_collection(discs)
        legend.append(Patch(facecolor=DISC_FACE, edgecolor=DISC_EDGE,
                            label=f"Original disc ({int((~frag).sum())})"))
        if frag.any():
            legend.append(Patch(facecolor=FRAGMENT_FACE, edgecolor=DISC_EDGE,
                                label=f"Fragment ({int(frag.sum())})"))
        if now.any():
            legend.append(Patch(facecolor="white", edgecolor=BROKE_EDGE, lw=1.6,
                                label=f"{marked_label} ({int(now.sum())})"))
        for i, text in (labels or {}).items():
            ax.text(x[i, 0], x[i, 1], text, ha="center", va="center", fontsize=11,
                    fontweight="bold", color=BROKE_EDGE, zorder=4)

    if len(wall_segs):
        ax.add_collection(LineCollection(wall_segs, colors=WALL_COLOUR, linewidths=4.0,
                                         capstyle="round", zorder=3))
        legend.append(Line2D([], [], color=WALL_COLOUR, lw=4.0, label="Wall"))
    if len(rolls):
        ax.add_collection(EllipseCollection(
            2 * rolls[:, 2], 2 * rolls[:, 2], np.zeros(len(rolls)), units="xy",
            offsets=rolls[:, :2], offset_transform=ax.transData, facecolors=ROLLER_FACE,
            edgecolors=WALL_COLOUR, linewidths=1.5, zorder=3))
        spokes = np.stack([rolls[:, :2], rolls[:, :2] + rolls[:, 2:3] * np.stack(
            [np.cos(rolls[:, 3]), np.sin(rolls[:, 3])], axis=1)], axis=1)
        ax.add_collection(LineCollection(spokes, colors="white", linewidths=1.5, zorder=4))
        legend.append(Patch(facecolor=ROLLER_FACE, edgecolor=WALL_COLOUR,
                            label=f"Roller ({len(rolls)})"))

    if contacts is not None:
        segs, widths, dotted = network_segments(x, contacts)
        if len(segs):
            fmax = float(contacts.fn[contacts.unique()].max())
            if (~dotted).any():
                ax.add_collection(LineCollection(
                    segs[~dotted], linewidths=widths[~dotted], colors=FORCE_COLOUR,
                    linestyles="solid", capstyle="butt", zorder=2,
                ))
            if dotted.any():
                # Matplotlib scales dash patterns by the line width, which at ~0.3 pt would
                # merge the dots into a faint solid line; give the pattern in absolute points.
                w = widths[dotted]
                ax.add_collection(LineCollection(
                    segs[dotted], linewidths=w, colors=FORCE_COLOUR, capstyle="butt",
                    linestyles=[(0.0, (_DOT_ON / wk, _DOT_OFF / wk)) for wk in w], zorder=2,
                ))
            legend.append(Line2D([], [], color=FORCE_COLOUR, lw=2.5,
                                 label=f"Normal force (max = {fmax:.4g})"))
            legend.append(Line2D([], [], color=FORCE_COLOUR, lw=0.8,
                                 ls=(0, (_DOT_ON / 0.8, _DOT_OFF / 0.8)),
                                 label=f"< {100 * WEAK_FRACTION:.0f} % of max (dotted)"))
            ax.text(0.0, -0.01, "line width ~ normal force; "
                    f"dotted < {100 * WEAK_FRACTION:.0f} % of max "
                    f"(max = {fmax:.4g}); {len(segs)} contacts",
                    transform=ax.transAxes, ha="left", va="top", fontsize=8, color="0.25")
        else:
            ax.text(0.0, -0.01, "no compressive contacts", transform=ax.transAxes,
                    ha="left", va="top", fontsize=8, color="0.25")

    ax.set_xticks([])
    ax.set_yticks([])
    if legend:
        below = -0.05 if contacts is not None else -0.01  # leave room for the note
        ax.legend(handles=legend, loc="upper center", bbox_to_anchor=(0.5, below),
                  ncol=min(len(legend), 3), fontsize=8, frameon=False)
    if title:
        ax.set_title(title)
    return save(fig, path)


# --------------------------------------------------------------------------------------------
# Fig. 5.14: shear resultant against plane angle
# --------------------------------------------------------------------------------------------


def shear_curve(
    angles_deg: np.ndarray,
    curves: Mapping[str, np.ndarray],
    path: str | Path,
    title: str = "",
) -> Path:
    """Shear resultant on a plane through the disc against the plane's angle (thesis Fig. 5.14).

    Each curve (one per chosen disc, keyed by its label, e.g. "Disc A") is drawn against the
    angle of the plane from the horizontal; the angle of the largest |shear| is marked and
    quoted in the legend (thesis 5.5: "maximum shear planes are located at 86 and 93").

    Args:
        angles_deg: plane angles, degrees, shape (A,).
        curves: label -> shear resultant at each angle, shape (A,).
        path: PNG file to write; its parent directory is created.
        title: figure title.

    Returns:
        The path written.
    """
    a = np.asarray(angles_deg, float)
    fig = new_figure(8.0, 5.0)
    ax = fig.add_subplot()
    styles = ["-", "--", "-.", ":"]
    for k, (label, v) in enumerate(curves.items()):
        v = np.asarray(v, float)
        if v.shape != a.shape:
            raise ValueError(f"curve {label!r} has shape {v.shape}, angles have {a.shape}")
        line = ax.plot(a, v, ls=styles[k % len(styles)], lw=1.6)[0]
        if len(v) and np.isfinite(v).any():
            i = int(np.nanargmax(np.abs(v)))
            ax.plot(a[i], v[i], "o", color=line.get_color(), ms=5)
            line.set_label(f"{label} (max |shear| {abs(v[i]):.3g} at {a[i]:.0f}°)")
        else:
            line.set_label(str(label))
    ax.axhline(0.0, color="0.3", lw=0.8)
    if len(a):
        ax.set_xlim(a.min(), a.max())
        span = a.max() - a.min()
        step = 30.0 if span > 90 else 15.0
        ax.set_xticks(np.arange(np.ceil(a.min() / step) * step, a.max() + 1e-9, step))
    ax.set_xlabel("Angle of plane from horizontal (degrees)")
    ax.set_ylabel("Shear resultant (force units)")
    ax.grid(True, alpha=0.4)
    if curves:
        ax.legend(fontsize=9, loc="best")
    if title:
        ax.set_title(title)
    return save(fig, path)


def periodic_cell(
    x: np.ndarray,
    r: np.ndarray,
    cell: Mapping[str, float],
    path: str | Path,
    fragment: np.ndarray | None = None,
    title: str = "",
) -> Path:
    """The thesis's Fig. 7.1 from a run: the real (primary) cell and its eight images.

    "Imagine a square (referred to henceforth as the real cell) containing a number of discs.
    Surrounding the real cell are eight identical cells containing the same discs in the same
    relative positions" (thesis Ch. 7). The real cell's discs are drawn as `bed` draws them
    (fragments orange), the images paler, the cells' borders as lines (the real cell's thick).

    Args:
        x, r: the discs (N, 2), (N,), their centres in the real cell.
        cell: the cell now, as BallEngine.cell() gives it (x0, y0, lx, ly).
        path: PNG file to write.
        fragment: (N,) bool, discs that are fragments.
        title: figure title.
    """
    x = np.asarray(x, float).reshape(-1, 2)
    r = np.asarray(r, float).reshape(-1)
    frag = _mask(fragment, len(r))
    x0, y0, lx, ly = (float(cell[k]) for k in ("x0", "y0", "lx", "ly"))
    width = 8.0
    height = float(np.clip(width * ly / lx, 3.0, 11.0))
    fig = new_figure(width, height + 0.6)
    ax = fig.add_subplot()
    ax.set_aspect("equal")
    pad = 0.04 * max(lx, ly)
    ax.set_xlim(x0 - lx - pad, x0 + 2 * lx + pad)
    ax.set_ylim(y0 - ly - pad, y0 + 2 * ly + pad)
    face = np.where(frag, FRAGMENT_FACE, DISC_FACE)
    for i in (-1, 0, 1):
        for j in (-1, 0, 1):
            real = i == 0 and j == 0
            ax.add_collection(EllipseCollection(
                2 * r, 2 * r, np.zeros(len(r)), units="xy", offsets=x + [i * lx, j * ly],
                offset_transform=ax.transData, facecolors=face, edgecolors=DISC_EDGE,
                linewidths=0.4, alpha=1.0 if real else 0.35, zorder=2 if real else 1))
            ax.plot([x0 + i * lx + a for a in (0, lx, lx, 0, 0)],
                    [y0 + j * ly + b for b in (0, 0, ly, ly, 0)],
                    color=WALL_COLOUR if real else "0.45", lw=2.0 if real else 0.8,
                    ls="-" if real else "--", zorder=3)
            ax.text(x0 + (i + 0.5) * lx, y0 + (j + 1) * ly - 0.04 * ly,
                    "real cell" if real else "image", ha="center", va="top", fontsize=9,
                    color=WALL_COLOUR if real else "0.35", zorder=4,
                    fontweight="bold" if real else "normal",
                    bbox={"facecolor": "white", "alpha": 0.8, "edgecolor": "none",
                          "pad": 1.5})
    ax.set_xticks([])
    ax.set_yticks([])
    legend = [Patch(facecolor=DISC_FACE, edgecolor=DISC_EDGE,
                    label=f"Original disc ({int((~frag).sum())})")]
    if frag.any():
        legend.append(Patch(facecolor=FRAGMENT_FACE, edgecolor=DISC_EDGE,
                            label=f"Fragment ({int(frag.sum())})"))
    fig.legend(handles=legend, loc="lower center", ncol=2, fontsize=9, frameon=False)
    if title:
        ax.set_title(title)
    fig.subplots_adjust(left=0.02, right=0.98, bottom=0.08, top=0.94 if title else 0.99)
    return save(fig, path, tight=False)


# --------------------------------------------------------------------------------------------
# Rollers and feeds: what loads a roll press
# --------------------------------------------------------------------------------------------


def roller_loads(history: Mapping[str, np.ndarray], rollers: Sequence[str], path: str | Path,
                 title: str = "", breaks: Sequence[int] | None = None,
                 feed: bool = False) -> Path:
    """Each roller's load over the run: the bed's force on it (magnitude), its torque and the
    power it puts into the bed, and with `feed` the throughput (discs and area discharged
    against time), with the break checks that broke discs (`breaks`, cycles) ticked on every
    panel. Columns: history.csv's roller_<name>_fx, _fy, _torque, _power, n_discharged and
    discharged_area."""
    t = np.asarray(history["time"], float)
    cyc = np.asarray(history["cycle"], float)
    panels = [("Force on the roll\n(force units)", "force"), ("Torque\n(force*length)", "torque"),
              ("Power into the bed\n(force*length/time)", "power")]
    if feed:
        panels.append(("Discharged area\n(length^2)", "discharged"))
    fig = new_figure(8.0, 2.0 + 1.6 * len(panels))
    axes = fig.subplots(len(panels), 1, sharex=True)
    colours = ["tab:blue", "tab:orange", "tab:green", "tab:purple"]
    for ax, (label, what) in zip(axes, panels, strict=True):
        if what == "discharged":
            ax.plot(t, history["discharged_area"], color=CURVE_COLOUR, lw=1.4)
            ax2 = ax.twinx()
            ax2.step(t, history["n_discharged"], where="post", color=COUNT_COLOUR, lw=1.2)
            ax2.set_ylabel("Discs\ndischarged", color=COUNT_COLOUR, fontsize=9)
            ax2.tick_params(axis="y", colors=COUNT_COLOUR, labelsize=8)
        else:
            for k, name in enumerate(rollers):
                col = f"roller_{name}_"
                v = (np.hypot(history[col + "fx"], history[col + "fy"]) if what == "force"
                     else np.asarray(history[col + what], float))
                ax.plot(t, v, color=colours[k % len(colours)], lw=1.3, label=name)
        ax.set_ylabel(label, fontsize=9)
        ax.tick_params(labelsize=8)
        ax.grid(True, alpha=0.4)
        if breaks is not None and len(breaks):
            ax.vlines(np.interp(np.unique(np.asarray(breaks, float)), cyc, t), 0.0, 0.06,
                      transform=ax.get_xaxis_transform(), color=COUNT_COLOUR, lw=1.0)
    axes[0].legend(handles=[*axes[0].get_legend_handles_labels()[0],
                            Line2D([], [], color=COUNT_COLOUR, marker="|", ls="none",
                                   markersize=8, label=f"Checks with breaks "
                                                       f"({len(np.unique(breaks or []))})")],
                   fontsize=8, loc="upper left", framealpha=0.9)
    axes[-1].set_xlabel("Time (time units)")
    if title:
        axes[0].set_title(title)
    fig.align_ylabels(axes)
    return save(fig, path)


def log_size_axis(ax, axis: str = "x") -> None:
    """A log size axis labelled as plain numbers at 1, 2 and 5 per decade (the default labels
    of minor ticks crowd)."""
    target = ax.xaxis if axis == "x" else ax.yaxis
    (ax.set_xscale if axis == "x" else ax.set_yscale)("log")
    target.set_major_locator(LogLocator(subs=(1.0, 2.0, 5.0)))
    target.set_major_formatter(FuncFormatter(lambda v, _pos: f"{v:g}"))
    target.set_minor_formatter(NullFormatter())


def size_distribution(curves: Sequence[tuple[str, np.ndarray, np.ndarray]], path: str | Path,
                      title: str = "") -> Path:
    """Cumulative % passing (by area, a 2-D bed's mass) against size on a log axis, the
    mineral-processing convention; `curves` are (label, sizes, % passing at each size), the
    sizes the upper bounds of the size classes (crushbed.sim.psd)."""
    fig = new_figure(7.0, 4.6)
    ax = fig.add_subplot()
    styles = {"feed (the bed at the start)": dict(color="0.45", ls="--"),
              "bed at the end": dict(color=CURVE_COLOUR, ls="-"),
              "discharged product": dict(color=COUNT_COLOUR, ls="-")}
    for label, size, passing in curves:
        ax.plot(size, passing, marker="o", ms=3, lw=1.5, label=label,
                **styles.get(label, {}))
    log_size_axis(ax)
    ax.set_ylim(0.0, 102.0)
    ax.set_xlabel("Size: disc diameter (length units), size classes a factor sqrt 2 apart")
    ax.set_ylabel("Cumulative area passing (%)")
    ax.grid(True, which="both", alpha=0.35)
    ax.legend(fontsize=9, loc="upper left")
    if title:
        ax.set_title(title)
    return save(fig, path)
