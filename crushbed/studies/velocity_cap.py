"""Thesis 5.8.3, the velocity cap (Fig. 5.17).

BALL clamped every velocity component of every disc to +-5.0 units/s "because without it, the
force/deflection curves exhibited a series of high, narrow, off-scale peaks ... It is believed
the peaks were due to the dynamic impact of recently broken discs on the top wall ... In place
of the narrow peaks [with the cap] are relatively flat plateaus."

The standard bed is consolidated once (low friction, no breakage, to 12K cycles) and crushed to
23K cycles twice with the maximum normal stress criterion: with the cap (5.0, the standard) and
without it (0.0 means no cap, `motion.velocity_cap`). A side pair repeats both without contact
dashpots (`damping.contact` 0), to see whether our dashpots, which the thesis's BALL may not
have had at 0.5 of critical, are what absorbs the impacts.

What is measured, and why not only `measures.spikes`: an impact of a fragment on the top wall
lasts about pi sqrt(m / k) ~ 6 cycles, and the history samples the wall force once every 100
cycles (one step's value, not an average), so a sampled series catches about one impact in
fifteen. `measures.spikes` on the history (runs of <= 2 samples above twice both neighbours)
is therefore reported but is not a fair test. Each branch here also records, every cycle, the
top-wall force, the largest disc velocity component and the largest force any disc could put
on a wall by striking it head on at its present speed (an undamped linear contact gives a peak
v sqrt(m k*)); `measures.peak_ratio` then compares each per-cycle sample with the median of
the samples within 50 cycles either side, and a "narrow peak" is a run of samples above
twice that median.

    python -m scenarios.velocity_cap --seeds 10          (or: crushbed study velocity_cap)
"""

from __future__ import annotations

import tempfile
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from crushbed import plot
from crushbed.analysis import measures
from crushbed.model import disc_masses
from crushbed.sim.operations import Writer
from crushbed.studies import common
from crushbed.studies.common import LOW, Branch, BranchResult, Finding, Plan

TITLE = "Velocity cap (thesis 5.8.3, Fig. 5.17)"

#: Thesis 5.8.3: "A velocity cap of +/- 5.0 units/second was imposed on all discs."
CAP = 5.0
_NORMAL = {"breakage.criterion": "max_normal"}
BRANCHES = [Branch("cap", {**LOW, **_NORMAL, "motion.velocity_cap": CAP}),
            Branch("no_cap", {**LOW, **_NORMAL, "motion.velocity_cap": 0.0})]
#: Side experiment: the same pair with the contact dashpots off (standard: 0.5 of critical).
SIDE = [Branch("cap_undamped", {**LOW, **_NORMAL, "motion.velocity_cap": CAP,
                                "damping.contact": 0.0}),
        Branch("no_cap_undamped", {**LOW, **_NORMAL, "motion.velocity_cap": 0.0,
                                   "damping.contact": 0.0})]
#: Side experiment on the ball engine: the thesis's own timestep after breakage (BALL kept dt
#: fixed; crushbed splits cycles into sub-steps so that fragments keep the FRAC rule), with and
#: without the cap. The build-time step check is off, as BALL had none.
THESIS_STEP = [Branch(f"{name}_fixed_step", {**b.overrides, "timestep.after_breakage": "fixed",
                                             "engine.ball.check_step": False})
               for name, b in (("cap", BRANCHES[0]), ("no_cap", BRANCHES[1]))]
#: Half-width (cycles) of the window whose median a per-cycle force sample is compared with.
HALF = 50
#: A sample above this many times its neighbourhood's median is part of a narrow peak.
RATIO = 2.0


class Trace(Writer):
    """Every `every` cycles: the top-wall force, the largest |velocity component| of any disc,
    the number of discs with a component above CAP, and the largest head-on impact force of
    any disc on a wall, |v| sqrt(m k*) (k* the series stiffness of disc and wall)."""

    needs = frozenset({"discs", "wall_forces", "walls"})

    def __init__(self, scene, every: int) -> None:
        super().__init__(every)
        self.top = scene.wall_index(scene.top_wall)
        self.materials = scene.materials
        self.wall_kn = scene.materials[scene.walls[self.top].material].kn
        self.rows: list[tuple] = []

    def write(self, state) -> None:
        d = state.discs
        v = d["v"]
        k_disc = np.array([m.kn for m in self.materials])[d["material"]]
        k_star = k_disc * self.wall_kn / (k_disc + self.wall_kn)
        m = disc_masses(self.materials, d["r"], d["material"])
        impact = np.linalg.norm(v, axis=1) * np.sqrt(m * k_star)
        self.rows.append((state.cycle, state.wall_normal_forces[self.top],
                          float(np.abs(v).max()), int(np.sum(np.abs(v).max(axis=1) > CAP)),
                          float(impact.max())))

    def columns(self) -> dict[str, np.ndarray]:
        a = np.array(self.rows, float).reshape(-1, 5)
        return {"cycle": a[:, 0], "top_force": a[:, 1], "vmax": a[:, 2], "n_fast": a[:, 3],
                "impact": a[:, 4]}


def run_traced(checkpoint: Path, seed: int, engine: str, branch: Branch, end: int,
               every: int = 1) -> tuple[BranchResult, dict]:
    """`common.run_branch` (no snapshots but the last) with a `Trace` every `every` cycles."""
    traces = []

    def trace(scene) -> Trace:
        traces.append(Trace(scene, every))
        return traces[-1]

    res = common.run_branch(checkpoint, seed, engine, branch, end, writers=[trace])
    return res, traces[0].columns()


def task(args: tuple) -> dict:
    """One packing: consolidate, then the cap / no-cap pair and the undamped side pair, each
    traced every cycle (every 2 on pymunk, whose standard step covers 2 cycles)."""
    seed, engine, plan = args
    every = 2 if engine == "pymunk" else 1
    branches, traces = {}, {}
    with tempfile.TemporaryDirectory(prefix="crushbed-vcap-") as tmp:
        ckpt, _ = common.consolidate(seed, engine, plan, Path(tmp))
        for b in BRANCHES + SIDE + (THESIS_STEP if engine == "ball" else []):
            branches[b.name], traces[b.name] = run_traced(ckpt, seed, engine, b, plan.end,
                                                          every)
    return {"seed": seed, "engine": engine, "consolidated": None, "branches": branches,
            "traces": traces}


def trace_summary(b: BranchResult, trace: dict, plan: Plan) -> dict:
    """The per-cycle measures of one branch (from the branch point on)."""
    c, f = trace["cycle"], trace["top_force"]
    past = c > plan.branch
    fp = f[past]
    events = sorted({e["cycle"] for e in b.events})
    # Fig. 5.17's peaks are impacts of recently broken discs: look from the first break on
    # (before it both branches are the same run, and the loose bed's force, ~2e7, is noise)
    broken = c[past] >= (events[0] if events else np.inf)
    ratio = np.where(broken, measures.peak_ratio(fp, HALF), np.nan)
    fast = c[past][trace["n_fast"][past] > 0]
    # a fast cycle "after a break" lies within one breakage interval (250) after a check that
    # broke discs
    def after_break(x: float) -> bool:
        return bool(np.any((x >= np.array(events)) & (x <= np.array(events) + 250)))

    after = [after_break(x) for x in fast] if events else [False] * len(fast)
    # the baseline: the share of all cycles from the first break on that are that close
    # after a break (breaks come at most checks late in the run, so it is not small)
    since = c[past][broken]
    base = [after_break(x) for x in since] if events else []
    loaded = fp >= common.SIGNIFICANT  # the loaded bed, where Fig. 5.17's peaks are
    imp = trace["impact"][past][loaded] / fp[loaded]
    return {
        "peak_fine": float(fp.max()) if len(fp) else float("nan"),
        "narrow_peaks": measures.narrow_peaks(fp, HALF, RATIO, where=broken),
        "max_ratio": float(np.nanmax(ratio)) if np.isfinite(ratio).any() else float("nan"),
        "vmax": float(trace["vmax"][past].max()) if past.any() else float("nan"),
        "fast_cycles": int(len(fast)),
        "fast_after_break": float(np.mean(after)) if len(after) else float("nan"),
        "cycles_after_break": float(np.mean(base)) if len(base) else float("nan"),
        "impact_max": float(trace["impact"][past].max()) if past.any() else float("nan"),
        "impact_over_force": float(np.nanmax(imp)) if np.isfinite(imp).any() else float("nan"),
    }


def _measures(res: dict, name: str, plan: Plan) -> dict:

    b = res["branches"][name]
    s = common.summary(b, plan)
    h = b.history
    past = h["cycle"] > plan.branch
    return {**s, "spikes_100": measures.spikes(h["top_force"][past]),
            **trace_summary(b, res["traces"][name], plan)}


def per_seed(results: list[dict], plan: Plan) -> list:
    keys = ("status", "n_breaks", "first_break", "force_23k", "peak", "peak_fine",
            "spikes_100", "narrow_peaks", "max_ratio", "vmax", "fast_cycles",
            "fast_after_break", "cycles_after_break", "impact_max", "impact_over_force")
    rows = []
    for res in results:
        for name in res["branches"]:
            m = _measures(res, name, plan)
            rows.append({"seed": res["seed"], "branch": name, **{k: m[k] for k in keys}})
    return rows


def findings(results: list[dict], plan: Plan) -> list[Finding]:
    cap = [_measures(r, "cap", plan) for r in results]
    no = [_measures(r, "no_cap", plan) for r in results]
    cap_u = [_measures(r, "cap_undamped", plan) for r in results]
    no_u = [_measures(r, "no_cap_undamped", plan) for r in results]
    pairs = list(zip(no, cap, strict=True))

    def both(key, kind="count", a=no, b=cap):
        return (f"{common.spread([x[key] for x in a], kind)} / "
                f"{common.spread([x[key] for x in b], kind)}")

    series = [n["narrow_peaks"] >= 2 and n["narrow_peaks"] > c["narrow_peaks"] for n, c in pairs]
    series_u = [n["narrow_peaks"] >= 2 and n["narrow_peaks"] > c["narrow_peaks"]
                for n, c in zip(no_u, cap_u, strict=True)]
    spiky = [n["spikes_100"] > c["spikes_100"] for n, c in pairs]
    off = [n["peak_fine"] > 2.0 * c["peak_fine"] for n, c in pairs
           if np.isfinite(n["peak_fine"]) and np.isfinite(c["peak_fine"])]
    fast = [n["vmax"] > 2 * CAP for n in no]
    after = [n["fast_after_break"] for n in no]
    recent = [n["fast_after_break"] > n["cycles_after_break"] for n in no
              if np.isfinite(n["fast_after_break"]) and np.isfinite(n["cycles_after_break"])]
    strong = [n["impact_over_force"] > 1.0 for n in no if np.isfinite(n["impact_over_force"])]
    differ = [abs(n["force_23k"] / c["force_23k"] - 1.0) > 0.2 for n, c in pairs
            if np.isfinite(n["force_23k"]) and c["force_23k"] > 0]
    rows = [
        Finding("without the cap the force curve shows a series of high, narrow peaks (runs of "
                f"per-cycle samples above {RATIO:g}x the median within {HALF} cycles, from the "
                "first break on: no cap / cap)", "series / none (Fig. 5.17)", both("narrow_peaks"),
                common.verdict(common.share(series)),
                ">= 2 peaks without the cap and more than with it"),
        Finding("largest per-cycle sample over its +-50-cycle median, from the first "
                "break on: no cap / cap",
                "off-scale / flat plateaus", both("max_ratio", "plain"), "-", "-"),
        Finding("measures.spikes on the 100-cycle history (<= 2 samples above 2x both "
                "neighbours): no cap / cap", "series / none", both("spikes_100"),
                common.verdict(common.share(spiky)), "more spikes without the cap"),
        Finding("peak top-wall force after 12K, read every cycle: no cap / cap",
                "off-scale / -", both("peak_fine", "force"),
                common.verdict(common.share(off)), "no-cap peak > 2x the capped one"),
        Finding("the cap changes the curve (top-wall force at 23K: no cap / cap)",
                "narrow peaks / flat plateaus", both("force_23k", "force"),
                common.verdict(common.share(differ)) if differ else "-",
                "the two differ by more than 20 %"),
        Finding("without the cap discs move faster than 5 (largest absolute velocity component "
                "after 12K: no cap / cap)", "> 5 / <= 5", both("vmax", "plain"),
                common.verdict(common.share(fast)),
                "no cap above 10 (twice the cap); with it a fragment may start above 5 for "
                "one cycle (parent's v + w x r)"),
        Finding("the fast discs are recently broken ones (share of no-cap cycles with a "
                "component above 5 that lie within 250 cycles after a break; share of all "
                "cycles from the first break on that do)", "believed so",
                f"{common.spread(after, 'percent')}; "
                f"{common.spread([n['cycles_after_break'] for n in no], 'percent')}",
                common.verdict(common.share(recent)),
                "fast cycles follow breaks more often than cycles do"),
        Finding("an impact can make an off-scale peak: the largest head-on impact any disc "
                "could make on a wall, speed x sqrt(m k*), over the top-wall force at that cycle, "
                "while it is above 1e9 (no cap)", "> 1 for an off-scale peak",
                common.spread([n["impact_over_force"] for n in no]),
                common.verdict(common.share(strong)) if strong else "-",
                "> 1 (an impact could double the force)"),
        Finding("breaks by 23K: no cap / cap", "-", both("n_breaks"), "-", "-"),
        Finding("side experiment, contact dashpots off (damping.contact 0): narrow peaks "
                "no cap / cap", "-", both("narrow_peaks", a=no_u, b=cap_u),
                common.verdict(common.share(series_u)),
                ">= 2 peaks without the cap and more than with it"),
        Finding("side experiment, dashpots off: largest absolute velocity component, no cap / cap",
                "-", both("vmax", "plain", a=no_u, b=cap_u), "-", "-"),
    ]
    if all("no_cap_fixed_step" in r["branches"] for r in results):
        done = {k: [r["branches"][f"{k}_fixed_step"].ok for r in results]
                for k in ("no_cap", "cap")}
        rows.append(Finding(
            "side experiment, the thesis's step after breakage (fixed dt, no sub-steps): runs "
            "that reach 23K, no cap / cap", "the cap was needed",
            f"{100 * common.share(done['no_cap']):.0f} % / {100 * common.share(done['cap']):.0f} %",
            common.verdict(common.share([c and not n for n, c in zip(
                done["no_cap"], done["cap"], strict=True)])),
            "without the cap the run blows up, with it it completes"))
        stopped = [r["branches"]["no_cap_fixed_step"] for r in results
                   if not r["branches"]["no_cap_fixed_step"].ok]
        kinds = sorted({b.status.rsplit("(", 1)[-1].rstrip(")") for b in stopped})
        at = [b.last.cycle for b in stopped]
        rows.append(Finding(
            "the same: how the uncapped runs end (detector; cycle)", "-",
            f"{', '.join(kinds)}; {common.spread(at, 'cycles')}" if stopped else "-", "-", "-"))
    return rows


# --------------------------------------------------------------- figures
def plot_fig_5_17(runs: Sequence[tuple[str, dict, dict, str]], path: Path, title: str = "",
                  start: float | None = None, note: str = "") -> Path:
    """Fig. 5.17: the top-wall force of each run (per-cycle trace) on one log axis against
    cycles (x 10^3), each run's disc count as a step curve on a twin axis.

    Args:
        runs: (label, trace, history, colour) per run; the trace gives the force curve, the
            history (100-cycle rows) the disc count. The first run is drawn wide and pale
            under the others, so that curves that coincide stay visible.
        path: PNG to write.
        start: first cycle shown (default: the first of the traces).
        note: text in the lower middle (e.g. the measured numbers).
    """

    fig = plot.new_figure(9.0, 5.6)
    ax = fig.add_subplot()
    ax2 = ax.twinx()
    handles = []
    lo_n, hi_n = np.inf, -np.inf
    for k, (label, trace, hist, colour) in enumerate(runs):
        c = np.asarray(trace["cycle"], float)
        keep = c >= (start if start is not None else c.min())
        f = np.asarray(trace["top_force"], float)[keep]
        handles.append(ax.plot(c[keep] / 1e3, np.where(f > 0, f, np.nan), color=colour,
                               lw=2.4 if k == 0 else 0.8, alpha=0.5 if k == 0 else 1.0,
                               label=f"Top-wall force, {label}")[0])
        hc = np.asarray(hist["cycle"], float)
        hk = hc >= (start if start is not None else c.min())
        n = np.asarray(hist["n_discs"], float)[hk]
        handles.append(ax2.step(hc[hk] / 1e3, n, where="post", color=colour, lw=1.6, ls="--",
                                label=f"Number of discs, {label}")[0])
        if len(n):
            lo_n, hi_n = min(lo_n, n.min()), max(hi_n, n.max())
    ax.set_yscale("log")
    ax.set_xlabel("Calculation cycles (x 10^3)")
    ax.set_ylabel("Top-wall force (force units)")
    ax2.set_ylabel("Number of discs")
    ax2.yaxis.get_major_locator().set_params(integer=True)
    if np.isfinite(lo_n):
        pad = max(2.0, 0.1 * (hi_n - lo_n))
        ax2.set_ylim(lo_n - pad, hi_n + 4 * pad)
    ax.grid(True, which="major", alpha=0.5)
    ax.grid(True, which="minor", alpha=0.15)
    ax.legend(handles=handles, loc="upper left", fontsize=8, framealpha=0.9)
    if note:
        ax.text(0.42, 0.09, note, transform=ax.transAxes, ha="left", va="bottom", fontsize=8,
                bbox={"boxstyle": "round", "facecolor": "white", "alpha": 0.9})
    if title:
        ax.set_title(title, fontsize=10)
    return plot.save(fig, path)


def plot_speeds(runs: Sequence[tuple[str, dict, str, float]], path: Path, title: str = "",
                start: float | None = None) -> Path:
    """The largest |velocity component| of any disc, every cycle, per run (label, trace,
    colour, opacity; drawn in that order), with the cap."""

    fig = plot.new_figure(9.0, 4.2)
    ax = fig.add_subplot()
    for label, trace, colour, alpha in runs:
        c = np.asarray(trace["cycle"], float)
        keep = c >= (start if start is not None else c.min())
        ax.plot(c[keep] / 1e3, np.maximum(trace["vmax"][keep], 1e-6), color=colour, lw=0.8,
                alpha=alpha, label=label)
    ax.axhline(CAP, color="black", lw=1.0, ls=":", label=f"cap +-{CAP:g}")
    ax.set_yscale("log")
    ax.set_xlabel("Calculation cycles (x 10^3)")
    ax.set_ylabel("Largest disc velocity component (length units / s)")
    ax.grid(True, which="major", alpha=0.5)
    ax.legend(loc="upper left", fontsize=8, framealpha=0.9)
    if title:
        ax.set_title(title, fontsize=10)
    return plot.save(fig, path)


def figures(results: list[dict], plan: Plan, out: Path) -> list[Path]:
    """Fig. 5.17 and the disc speeds, from the first seed."""
    res = results[0]
    s = res["seed"]
    br, tr = res["branches"], res["traces"]
    start = plan.scaled(16_000)
    runs = [("without velocity cap", tr["no_cap"], br["no_cap"].history, "tab:red"),
            ("with velocity cap (+-5)", tr["cap"], br["cap"].history, "tab:blue")]
    m_no, m_cap = _measures(res, "no_cap", plan), _measures(res, "cap", plan)
    note = (f"without cap / with cap:\nfastest disc after 12K: {m_no['vmax']:.0f} / "
            f"{m_cap['vmax']:.1f}\nnarrow peaks after the first break\n"
            f"  (> {RATIO:g}x the +-{HALF}-cycle median): {m_no['narrow_peaks']} / "
            f"{m_cap['narrow_peaks']}\nbreaks: {len(br['no_cap'].events)} / "
            f"{len(br['cap'].events)}")
    paths = [plot_fig_5_17(runs, Path(out) / "fig_5_17_velocity_cap.png", start=start,
                           note=note,
                           title="Thesis Fig. 5.17: effect of velocity cap on the "
                                 f"force/deflection curve\n(seed {s}; low friction, max normal "
                                 "stress; force read every cycle)")]
    paths.append(plot_speeds(
        [("without cap, no contact dashpots (side experiment)", tr["no_cap_undamped"],
          "tab:orange", 0.5),
         ("with velocity cap", tr["cap"], "tab:blue", 1.0),
         ("without velocity cap", tr["no_cap"], "tab:red", 1.0)],
        Path(out) / "velocity_cap_speeds.png", start=start,
        title=f"Thesis 5.8.3: fastest disc, every cycle (seed {s}; low friction, max normal "
              "stress)"))
    return paths
