"""The pinch rolls (thesis Ch. 7; crushbed/data/pinch_rolls.toml): the study, and the animation.

    python -m scenarios.pinch_rolls                  # the study: 10 feeds, both cores
    python -m scenarios.pinch_rolls --animate        # docs/figures/pinch_rolls.gif (seed 0)
    python -m scenarios.pinch_rolls --smoke          # 2 feeds, short runs: the code paths
    python -m scenarios.pinch_rolls --rolling-resistance 0.02 0.05 0.1 0.3   # the gear lock

The study, over `--seeds` feeds (the first charge and the feed's random stream, seeds 0..N-1),
each run 30,000 cycles on the ball engine:

- the rolls' friction, low (0.25) against high (0.5; the discs' own is 0.5, and a contact takes
  the smaller): does friction increase breakage, as the thesis found in the box (5.3)? The nip
  angle of the largest disc (radius 21) at a gap of 24 has tan(alpha) = 0.41: at 0.25 the rolls
  cannot nip it, at 0.5 they can;
- the gap, 16, 24 and 32 (high friction), against the product's size distribution (the
  discharged discs' cumulative area passing) and the throughput.

Writes the table and figures into --out (default docs/rollers) and prints the table.

--rolling-resistance MU_R [MU_R ...] runs the same feeds (gap 24, high friction) without rolling
resistance and with each rolling friction MU_R on every material (EPSD2,
crushbed.engines.ball.rolling; issue 25 item 7): does it stop the gear lock, discs wedged across
the nip turning with their rolls and on each other like gears? A feed counts as locked when its
flow over the last third of the run (area discharged a unit of time) is under half its mean over
the whole run. Writes pinch_rolling_table.md.
"""

from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
R = 100.0  # the rolls' radius
CYCLES = 30_000
GAPS = (16.0, 24.0, 32.0)
FRICTIONS = {"low": 0.25, "high": 0.5}
FRAMES, DPI = 60, 70  # the animation's (about 1 MB)


def overrides(gap: float, roll_friction: float, seed: int, cycles: int,
              rolling: float = 0.0) -> dict:
    """The packaged scene with its rolls `gap` apart (the funnel walls moved to meet them), and
    rolling friction `rolling` on every material (0: none, the packaged scene's)."""
    cx = R + gap / 2
    out = {"scene.seed": seed, "scene.cycles": cycles, "materials.roll.friction": roll_friction,
           "roller.0.centre": [-cx, 0.0], "roller.1.centre": [cx, 0.0]}
    if rolling > 0.0:
        out.update({"materials.disc.rolling_friction": rolling,
                    "materials.roll.rolling_friction": rolling})
    # each funnel wall from the hopper's side (x = -210, y = 110) to 1 from the roll's rim
    dx, dy = -210.0 + cx, 110.0
    d = math.hypot(dx, dy)
    px, py = -cx + (R + 1.0) * dx / d, (R + 1.0) * dy / d
    length = math.hypot(px + 210.0, py - 110.0)
    angle = math.degrees(math.atan2(py - 110.0, px + 210.0))
    out.update({"wall.1.point": [-210.0, 110.0], "wall.1.angle": angle, "wall.1.length": length,
                "wall.2.point": [-px, py], "wall.2.angle": -angle, "wall.2.length": length})
    return out


def run_one(args: tuple) -> dict:
    """One feed through the rolls: what came out, what broke, the rolls' load."""
    seed, gap, mu, cycles, *rolling = args
    from crushbed.scenes.scene import load_scene
    from crushbed.sim.simulation import Simulation

    sim = Simulation(load_scene("pinch_rolls", overrides(gap, mu, seed, cycles, *rolling)))
    status = "done"
    try:
        sim.run()
    except Exception as exc:  # a stopped run keeps what it had: the table says so
        status = f"stopped: {exc}"
    h = sim.history()
    rec = sim.records
    out_r = np.array([e["r"] for e in rec.discharges])
    t = np.array([e["time"] for e in rec.discharges])
    return {"seed": seed, "gap": gap, "mu": mu, "rolling": rolling[0] if rolling else 0.0,
            "status": status,
            "n_broken": rec.n_broken, "n_out": len(out_r), "out_r": out_r, "out_t": t,
            "time": sim.time, "force": float(np.median(np.abs(h["roller_left_roll_fx"]))),
            "power": float(np.median(h["roller_left_roll_power"]
                                     + h["roller_right_roll_power"]))}


def throughput(res: dict) -> float:
    """Area a unit of time through the rolls, over the run's second half."""
    half = res["time"] / 2
    late = res["out_t"] > half
    return float(np.sum(np.pi * res["out_r"][late] ** 2) / half)


def late_flow_share(res: dict) -> float:
    """The flow (area discharged a unit of time) over the run's last third, as a share of its
    mean over the whole run (NaN: nothing came out); under 0.5 the feed counts as locked."""
    area = np.pi * res["out_r"] ** 2
    if not area.sum():
        return float("nan")
    late = res["out_t"] > 2 * res["time"] / 3
    return float((area[late].sum() / (res["time"] / 3)) / (area.sum() / res["time"]))


def rolling_study(results: list[dict], out: Path) -> str:
    """The gear-lock table: each feed's late flow share, without and with rolling resistance,
    and what the rolls did."""
    by = {}
    for r in results:
        by.setdefault(r["rolling"], []).append(r)
    lines = ["| rolling friction | feeds locked (late flow < 1/2 mean) | late flow share, per "
             "feed (seeds 0..) | discs through | discs broken | throughput (area / time, 2nd "
             "half) | product d50 |", "|---|---|---|---|---|---|---|"]
    for mu_r, rs in sorted(by.items()):
        rs = sorted(rs, key=lambda r: r["seed"])
        share = [late_flow_share(r) for r in rs]
        locked = sum(v < 0.5 for v in share)
        empty = sum(np.isnan(v) for v in share)
        none = f" ({empty} with nothing through)" if empty else ""
        lines.append(f"| {mu_r:g} | {locked} of {len(rs)}{none} | "
                     f"{' '.join(f'{v:.2f}' for v in share)} | "
                     f"{spread([r['n_out'] for r in rs])} | "
                     f"{spread([r['n_broken'] for r in rs])} | "
                     f"{spread([throughput(r) for r in rs])} | "
                     f"{spread([product_d50(r) for r in rs])} |")
    lines += [f"- seed {r['seed']}, rolling friction {r['rolling']:g}: {r['status']}"
              for r in results if r["status"] != "done"]
    text = "\n".join(lines)
    out.mkdir(parents=True, exist_ok=True)
    (out / "pinch_rolling_table.md").write_text(text + "\n")
    return text


def product_d50(res: dict) -> float:
    """The diameter half the product's area is finer than (NaN: no product)."""
    if not len(res["out_r"]):
        return float("nan")
    from crushbed.analysis.measures import size_distribution

    d, passing = size_distribution(res["out_r"])
    return float(d[np.searchsorted(passing, 0.5)])


def spread(values) -> str:
    v = np.asarray(values, float)
    ok = v[np.isfinite(v)]
    if not len(ok):
        return "-"
    text = f"{np.mean(ok):.3g} (sd {np.std(ok):.2g})"
    return text if len(ok) == len(v) else f"{text}, {len(v) - len(ok)} none"


def study(results: list[dict], out: Path) -> str:
    from crushbed import plot
    from crushbed.analysis.measures import size_distribution

    by = {}
    for r in results:
        by.setdefault((r["gap"], r["mu"]), []).append(r)
    lines = ["| rolls | discs broken | discs through | throughput (area / time, 2nd half) | "
             "product d50 | separating force (median) |", "|---|---|---|---|---|---|"]
    for (gap, mu), rs in sorted(by.items()):
        lines.append(f"| gap {gap:g}, friction {mu:g} | {spread([r['n_broken'] for r in rs])} | "
                     f"{spread([r['n_out'] for r in rs])} | "
                     f"{spread([throughput(r) for r in rs])} | "
                     f"{spread([product_d50(r) for r in rs])} | "
                     f"{spread([r['force'] for r in rs])} |")
    low, high = by.get((24.0, FRICTIONS["low"]), []), by.get((24.0, FRICTIONS["high"]), [])
    more = [h["n_broken"] > lo["n_broken"] for lo, h in zip(low, high, strict=True)]
    lines += ["", f"High friction broke more than low in {sum(more)} of {len(more)} feeds "
              "(the same feed, gap 24)."]
    stopped = [f"- seed {r['seed']}, gap {r['gap']:g}, friction {r['mu']:g}: {r['status']}"
               for r in results if r["status"] != "done"]
    lines += stopped
    out.mkdir(parents=True, exist_ok=True)
    colours = {16.0: "tab:blue", 24.0: "tab:green", 32.0: "tab:red"}
    fig = plot.new_figure(8.0, 4.6)
    ax = fig.add_subplot()
    for gap in GAPS:
        rs = by.get((gap, FRICTIONS["high"]), [])
        for k, r in enumerate(rs):
            if len(r["out_r"]):
                d, passing = size_distribution(r["out_r"])
                ax.step(d, passing, where="post", color=colours[gap], lw=0.8, alpha=0.6,
                        label=f"gap {gap:g}" if k == 0 else None)
        ax.axvline(gap, color=colours[gap], lw=0.8, ls=":")
    ax.set_xscale("log")
    ax.set_xlabel("Diameter of the discharged discs (length units; dotted: the gap)")
    ax.set_ylabel("Cumulative area passing")
    ax.set_title(f"The product against the gap ({len(results) // 4} feeds each, friction 0.5)")
    ax.grid(True, alpha=0.4)
    if ax.get_legend_handles_labels()[0]:
        ax.legend(loc="upper left")
    fig.subplots_adjust(left=0.1, right=0.97, bottom=0.13, top=0.9)
    plot.save(fig, out / "pinch_gap_product.png", tight=False)

    fig = plot.new_figure(8.0, 4.2)
    ax = fig.add_subplot()
    for name, mu in FRICTIONS.items():
        rs = by.get((24.0, mu), [])
        ax.scatter([r["n_broken"] for r in rs], [throughput(r) for r in rs],
                   label=f"{name} roll friction ({mu:g})", s=25)
    ax.set_xlabel("Discs broken in 30,000 cycles")
    ax.set_ylabel("Throughput (area / time)")
    ax.set_title("Roll friction: breakage and throughput (gap 24, each point a feed)")
    ax.grid(True, alpha=0.4)
    ax.legend()
    fig.subplots_adjust(left=0.1, right=0.97, bottom=0.13, top=0.9)
    plot.save(fig, out / "pinch_friction.png", tight=False)
    text = "\n".join(lines)
    (out / "pinch_table.md").write_text(text + "\n")
    return text


def animate(out: Path, cycles: int, every: int) -> Path:
    """The pinch rolls of seed 0 as a GIF: the machine and, beside it, what has come through."""
    from matplotlib.collections import EllipseCollection, LineCollection
    from matplotlib.patches import Rectangle

    from crushbed import plot
    from crushbed.plot.animation import movie_writer
    from crushbed.scenes.scene import load_scene
    from crushbed.sim.simulation import Simulation

    scene = load_scene("pinch_rolls", {"scene.cycles": cycles})
    sim = Simulation(scene)
    frames = []
    for _ in range(cycles // every):
        sim.run(every)
        d = sim.engine.discs()
        frames.append((sim.cycle, d["x"], d["r"], sim.records.generation > 0,
                       sim.engine.rollers(), sim.records.n_discharged,
                       float(sum(np.pi * e["r"] ** 2 for e in sim.records.discharges)),
                       sim.records.n_broken))
    walls = np.array([np.stack(s) for s in sim.engine.wall_segments()])
    fig = plot.new_figure(9.0, 5.4, dpi=DPI)
    ab = fig.add_axes([0.0, 0.0, 0.55, 0.93])
    ac = fig.add_axes([0.64, 0.14, 0.33, 0.72])
    ab.set_xlim(-330, 330)
    ab.set_ylim(-330, 530)
    ab.set_aspect("equal")
    ab.set_axis_off()
    ab.add_collection(LineCollection(walls, colors="black", linewidths=3.0))
    for o in scene.outlets:
        x0, x1, y0, y1 = o.region
        ab.add_patch(Rectangle((x0, y0), x1 - x0, y1 - y0, color="0.92", zorder=0))
        ab.text(0.5 * (x0 + x1), y0 + 8, "outlet", ha="center", fontsize=8, color="0.4")
    t = np.array([f[0] for f in frames]) * sim.engine.dt
    area = np.array([f[6] for f in frames])
    (curve,) = ac.plot([], [], color=plot.CURVE_COLOUR)
    ac.set_xlim(0, t[-1])
    ac.set_ylim(0, max(area.max() * 1.1, 1.0))
    ac.set_xlabel("time")
    ac.set_ylabel("area through the rolls")
    ac.grid(True, alpha=0.4)
    title = fig.suptitle("", fontsize=10)
    state = {"discs": None, "rolls": None, "spokes": None}
    path = out / "pinch_rolls.gif"
    out.mkdir(parents=True, exist_ok=True)
    writer = movie_writer("gif", 10)
    with writer.saving(fig, str(path), DPI):
        for k, (cycle, x, r, frag, rolls, n_out, _, n_broken) in enumerate(frames):
            for key in state:
                if state[key] is not None:
                    state[key].remove()
            state["discs"] = EllipseCollection(
                2 * r, 2 * r, np.zeros(len(r)), units="xy", offsets=x,
                offset_transform=ab.transData,
                facecolors=np.where(frag, plot.FRAGMENT_FACE, plot.DISC_FACE),
                edgecolors=plot.DISC_EDGE, linewidths=0.4)
            c = np.array([[ro["x"], ro["y"]] for ro in rolls])
            rad = np.array([ro["radius"] for ro in rolls])
            ang = np.array([ro["angle"] for ro in rolls])
            state["rolls"] = EllipseCollection(
                2 * rad, 2 * rad, np.zeros(len(rad)), units="xy", offsets=c,
                offset_transform=ab.transData, facecolors=plot.ROLLER_FACE, edgecolors="black")
            state["spokes"] = LineCollection(
                [[p, p + q * np.array([np.cos(a), np.sin(a)])] for p, q, a in zip(c, rad, ang,
                                                                                  strict=True)],
                colors="white", linewidths=1.5)
            for key in state:
                ab.add_collection(state[key])
            curve.set_data(t[:k + 1], area[:k + 1])
            title.set_text(f"Pinch rolls: cycle {cycle:,}, {len(r)} discs in the machine, "
                           f"{n_broken} broken, {n_out} through")
            writer.grab_frame()
    return path


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, default=10, help="feeds (seeds 0..N-1), default 10")
    ap.add_argument("--out", type=Path, default=ROOT / "docs" / "rollers",
                    help="folder of the table and figures (default docs/rollers)")
    ap.add_argument("--workers", type=int, default=None, help="processes (default: cores)")
    ap.add_argument("--smoke", action="store_true", help="2 feeds of 1,500 cycles")
    ap.add_argument("--animate", action="store_true",
                    help="the animation of seed 0 instead (into docs/figures/)")
    ap.add_argument("--rolling-resistance", type=float, metavar="MU_R", nargs="+",
                    default=None,
                    help="the gear-lock study instead: the feeds at gap 24 without and with "
                         "each rolling friction MU_R (e.g. 0.1) on every material")
    args = ap.parse_args(argv)
    for mu_r in args.rolling_resistance or ():
        if not 0.0 < mu_r < 10.0:
            ap.error(f"--rolling-resistance must be rolling frictions in (0, 10), got {mu_r:g}")
    if args.animate:
        cycles = 1500 if args.smoke else 40_000
        out = args.out if args.out != ROOT / "docs" / "rollers" else ROOT / "docs" / "figures"
        print(f"wrote {animate(out, cycles, max(cycles // FRAMES, 50))}")
        return 0
    from crushbed.analysis.ensemble import run_many

    seeds = 2 if args.smoke else args.seeds
    if seeds < 1:
        ap.error("--seeds must be at least 1")
    cycles = 1500 if args.smoke else CYCLES
    if args.rolling_resistance is not None:
        tasks = [(s, 24.0, FRICTIONS["high"], cycles, mu_r) for s in range(seeds)
                 for mu_r in (0.0, *args.rolling_resistance)]
        print(rolling_study(run_many(run_one, tasks, workers=args.workers), args.out))
        print(f"wrote {args.out / 'pinch_rolling_table.md'}")
        return 0
    tasks = [(s, 24.0, mu, cycles) for s in range(seeds) for mu in FRICTIONS.values()]
    tasks += [(s, gap, FRICTIONS["high"], cycles) for s in range(seeds) for gap in GAPS
              if gap != 24.0]
    results = run_many(run_one, tasks, workers=args.workers)
    print(study(results, args.out))
    print(f"wrote {args.out / 'pinch_table.md'}, pinch_gap_product.png, pinch_friction.png")
    return 0


if __name__ == "__main__":
    sys.exit(main())
