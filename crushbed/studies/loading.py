"""Thesis 5.8.1 and 5.8.2: speed of loading and breakage interval.

BALL was "a dynamic simulator [forced] to behave quasistatically"; two of its constraints are
the subject here.

- 5.8.1, speed of loading: "the slower the wall speed, the closer the approximation to
  quasistatic conditions". At the standard 0.5 units/s "typical contact forces were found to
  be on the order of 10^7 - 10^8. The out-of-balance forces on the discs were usually
  10^5 - 10^6, indicating that the bed was fairly close to equilibrium."
- 5.8.2, breakage interval: the failure test runs every 250 cycles. Too often, and discs break
  before they "re-equilibriate" ("a tendency for them to 'fly away'"); too seldom, and "the
  stress levels within the bed ... become artificially high", with peaks made of "the breakage
  of many discs which would have broken long ago"; "several breakage intervals ... within the
  span of a typical peak of the force/deflection curve".

The standard bed is consolidated once (low friction, no breakage, to 12K cycles). From it the
wall is driven at 0.25, 0.5, 1.0 and 2.0 units/s, each run to the same wall displacement as
0.5 units/s reaches at 23K cycles (the end cycle scales with 1/speed: 34K at 0.25, 14.75K at
2.0); and at 0.5 units/s the failure test runs every 50, 100, 250, 500 and 1000 cycles. The
breakage interval stays 250 cycles at every speed (STRESS 249 is in cycles), so at 2.0 units/s
the checks are four times sparser per unit of displacement. Cycles of other speeds are
reported as "cycles at 0.5 units/s" (the same wall displacement), so that every branch shares
the thesis's axis.

The out-of-balance force of a disc is the vector sum of its contacts' spring forces (what the
contact records hold; dashpot and global damping forces are not contact forces), its ratio
`measures.out_of_balance` that sum over the mean magnitude of its contact forces. Both are
read at the displacement of 20K cycles, before any disc breaks, over the loaded discs (two or
more compressive contacts: a disc with one contact is a rattler whose ratio is 1 by
definition).

    python -m scenarios.loading --seeds 10          (or: crushbed study loading)
"""

from __future__ import annotations

import tempfile
import warnings
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from crushbed import plot
from crushbed.analysis import measures
from crushbed.studies import common
from crushbed.studies.common import LOW, Branch, BranchResult, Finding, Plan, Snapshot

TITLE = "Speed of loading and breakage interval (thesis 5.8.1-5.8.2)"

#: Thesis 5.8.1: "The standard speed of loading ... was 0.5 units/second."
STANDARD_SPEED = 0.5
#: Thesis 5.8.2: "A breakage interval of 250 cycles was selected as the standard".
STANDARD_INTERVAL = 250
SPEEDS = (0.25, 0.5, 1.0, 2.0)
# Even intervals only: pymunk takes one step per 2 cycles in the standard scene and refuses a
# check at an odd cycle (125 would put one at 12,125).
INTERVALS = (50, 100, 250, 500, 1000)


def _branch(name: str, speed: float, interval: int) -> Branch:
    return Branch(name, {**LOW, "breakage.criterion": "max_normal",
                         "loading.0.velocity": [0.0, -float(speed)],
                         "breakage.interval": int(interval)})


def _speed_name(v: float) -> str:
    return "standard" if v == STANDARD_SPEED else f"speed_{v:g}"


def _interval_name(n: int) -> str:
    return "standard" if n == STANDARD_INTERVAL else f"interval_{n}"


#: Branch names by wall speed (at the standard interval) and by interval (at 0.5 units/s);
#: "standard" (0.5 units/s, 250 cycles) belongs to both.
SPEED_BRANCHES = {v: _speed_name(v) for v in SPEEDS}
INTERVAL_BRANCHES = {n: _interval_name(n) for n in INTERVALS}
BRANCHES = ([_branch(SPEED_BRANCHES[v], v, STANDARD_INTERVAL) for v in SPEEDS]
            + [_branch(INTERVAL_BRANCHES[n], STANDARD_SPEED, n) for n in INTERVALS
               if n != STANDARD_INTERVAL])


def speed_of(branch: Branch) -> float:
    return -float(branch.overrides.get("loading.0.velocity", [0.0, -STANDARD_SPEED])[1])


def _by_name(name: str) -> Branch:
    return next(b for b in BRANCHES if b.name == name)


# --------------------------------------------------------------- cycles and displacements
#: Cycles (at 0.5 units/s, full plan) of the window of snapshots whose out-of-balance ratios
#: are pooled: the bed loaded (top-wall force ~1e8-1e9) and before the first break (20.5K at
#: the earliest over ten seeds).
WINDOW = tuple(range(18_600, 20_001, 200))


def _even(x: float) -> int:
    # even cycles: pymunk's standard step covers 2 cycles and must divide every stretch
    return int(round(x / 2.0)) * 2


def at_displacement(plan: Plan, speed: float, cycle: float) -> int:
    """The cycle at which a wall at `speed` after the branch point has come down as far as the
    standard wall (0.5 units/s) has at `cycle` of the full plan (rounded to an even cycle)."""
    full = plan.scaled(cycle)
    return _even(plan.branch + (full - plan.branch) * STANDARD_SPEED / speed)


def end_cycle(plan: Plan, speed: float) -> int:
    """The branch's last cycle: the displacement of `plan.end` at 0.5 units/s."""
    return _even(plan.branch + (plan.end - plan.branch) * STANDARD_SPEED / speed)


def window(plan: Plan, speed: float) -> list[int]:
    """The snapshot cycles of `WINDOW` for a wall at `speed`."""
    return sorted({at_displacement(plan, speed, c) for c in WINDOW})


def equivalent(plan: Plan, speed: float, cycle: float) -> float:
    """A cycle of a run at `speed` as the cycle at 0.5 units/s with the same displacement."""
    return float(plan.branch + (cycle - plan.branch) * speed / STANDARD_SPEED)


def task(args: tuple) -> dict:
    """One packing: consolidate, then every branch to its own end cycle (same displacement),
    with snapshots at the displacements of 20K cycles and of `WINDOW`."""
    seed, engine, plan = args
    out = {}
    with tempfile.TemporaryDirectory(prefix="crushbed-loading-") as tmp:
        ckpt, _ = common.consolidate(seed, engine, plan, Path(tmp))
        for b in BRANCHES:
            v = speed_of(b)
            snaps = {at_displacement(plan, v, 20_000), *window(plan, v)}
            out[b.name] = common.run_branch(ckpt, seed, engine, b, end_cycle(plan, v),
                                            snapshots=sorted(snaps))
    return {"seed": seed, "engine": engine, "consolidated": None, "branches": out}


# --------------------------------------------------------------- measures
def balance(snap: Snapshot) -> dict:
    """Thesis 5.8.1 at one moment: the median compressive contact force (each physical contact
    once), and over the loaded discs (>= 2 compressive contacts) the median out-of-balance
    force and the median `measures.out_of_balance` ratio."""

    c = snap.contacts
    fn = c.fn[c.unique() & (c.fn > 0)]
    net = measures.net_contact_force(c)
    count = np.bincount(c.disc, (c.fn > 0).astype(float), minlength=c.n_discs)
    loaded = count >= 2
    ratio = measures.out_of_balance(c)
    nan = float("nan")
    return {
        "contact_force": float(np.median(fn)) if len(fn) else nan,
        "net_force": float(np.median(net[loaded])) if loaded.any() else nan,
        "ratio": float(np.nanmedian(ratio[loaded])) if loaded.any() else nan,
        "loaded_discs": int(loaded.sum()),
    }


def fragment_ages(events: Sequence[dict], n0: int) -> np.ndarray:
    """For each break of a fragment (generation >= 1), the cycles since the fragment was made.

    Fragment ids are handed out in order, four per broken disc, at each check (Simulation:
    next_id), starting at `n0` (the number of discs in the bed as generated), so the check
    that made each id can be rebuilt from the event list."""
    made: dict[int, int] = {}
    next_id = n0
    for e in events:  # in order of cycle, then of disc within a check
        for k in range(4):
            made[next_id + k] = int(e["cycle"])
        next_id += 4
    return np.array([e["cycle"] - made[int(e["disc_id"])] for e in events
                     if int(e["generation"]) >= 1 and int(e["disc_id"]) in made], float)


def branch_summary(b: BranchResult, plan: Plan, speed: float) -> dict:
    """The measures of one branch, cycles given as cycles at 0.5 units/s."""

    h = b.history
    c, f = h["cycle"], h["top_force"]
    end = end_cycle(plan, speed)
    c20 = at_displacement(plan, speed, 20_000)
    past = c > plan.branch
    reached = c[-1] >= end
    events = b.events
    per_check = np.unique([e["cycle"] for e in events], return_counts=True)[1]
    ages = fragment_ages(events, int(h["n_discs"][0]))
    snap = b.snapshots.get(c20)
    bal = balance(snap) if snap is not None else {
        "contact_force": np.nan, "net_force": np.nan, "ratio": np.nan, "loaded_discs": 0}
    first = min((e["cycle"] for e in events), default=float("nan"))
    pooled = [balance(b.snapshots[k]) for k in window(plan, speed)
              if k in b.snapshots and not (k >= first)]
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)  # no snapshot: NaN
        w_ratio = float(np.nanmedian([p["ratio"] for p in pooled])) if pooled else np.nan
        w_net = float(np.nanmedian([p["net_force"] for p in pooled])) if pooled else np.nan
        w_fc = float(np.nanmedian([p["contact_force"] for p in pooled])) if pooled else np.nan
    load = measures.load_cycle(c[past], f[past], common.SIGNIFICANT)
    return {
        "speed": speed,
        "interval": _interval(b),
        "end_cycle": end,
        "force_20k": measures.value_at(c, f, c20),
        "force_end": measures.value_at(c, f, end),
        "peak": float(f[past].max()) if past.any() else float("nan"),
        "load_1e9": equivalent(plan, speed, load),
        "first_break": equivalent(plan, speed, first),
        "n_breaks": len(events) if reached else float("nan"),
        "max_per_check": int(per_check.max()) if len(per_check) else 0,
        "fragment_breaks": int(len(ages)),
        "young_breaks": int(np.sum(ages < STANDARD_INTERVAL)),
        **bal,
        "window_ratio": w_ratio,
        "window_net_force": w_net,
        "window_contact_force": w_fc,
        "status": b.status,
    }


def _interval(b: BranchResult) -> int:
    return int(_by_name(b.branch).overrides["breakage.interval"])


def _all(results: list[dict], plan: Plan) -> list[dict]:
    """{branch name: summary} per seed."""
    return [{name: branch_summary(b, plan, speed_of(_by_name(name)))
             for name, b in r["branches"].items()} for r in results]


def per_seed(results: list[dict], plan: Plan) -> list:
    rows = []
    for res, s in zip(results, _all(results, plan), strict=True):
        for name, m in s.items():
            rows.append({"seed": res["seed"], "branch": name, **m})
    return rows


def _spread_by(summaries, names, key, kind) -> str:
    return " / ".join(common.spread([s[n][key] for s in summaries], kind) for n in names)


def findings(results: list[dict], plan: Plan) -> list[Finding]:
    S = _all(results, plan)
    std = [s["standard"] for s in S]
    vnames = [SPEED_BRANCHES[v] for v in SPEEDS]
    inames = [INTERVAL_BRANCHES[n] for n in INTERVALS]
    vlab = "/".join(f"{v:g}" for v in SPEEDS)
    ilab = "/".join(str(n) for n in INTERVALS)

    def ok(values):
        return [bool(x) for x in values if x is not None]

    def rule(fn):
        out = []
        for s in S:
            try:
                r = fn(s)
            except (KeyError, ValueError, ZeroDivisionError):
                r = None
            if r is not None and not (isinstance(r, float) and np.isnan(r)):
                out.append(bool(r))
        return out

    def fin(*xs):
        return all(np.isfinite(x) for x in xs)

    in_contact = [1e7 <= m["contact_force"] <= 1e8 for m in std if np.isfinite(m["contact_force"])]
    in_net = [1e5 <= m["net_force"] <= 1e6 for m in std if np.isfinite(m["net_force"])]
    close = [m["ratio"] < 0.1 for m in std if np.isfinite(m["ratio"])]
    def rises(key):
        return rule(lambda s: all(np.diff([s[n][key] for n in vnames]) > 0)
                    if fin(*[s[n][key] for n in vnames]) else None)

    falls, falls_w, falls_net = rises("ratio"), rises("window_ratio"), rises("window_net_force")
    slow, fast = SPEED_BRANCHES[SPEEDS[0]], SPEED_BRANCHES[SPEEDS[-1]]
    ends = [s[fast]["window_ratio"] / s[slow]["window_ratio"] for s in S
            if s[slow]["window_ratio"] > 0 and np.isfinite(s[fast]["window_ratio"])]
    nw = len(WINDOW)
    wlab = f"{WINDOW[0] / 1e3:g}K-{WINDOW[-1] / 1e3:g}K"
    quasi = rule(lambda s: abs(s["standard"]["force_20k"] / s[SPEED_BRANCHES[0.25]]["force_20k"]
                               - 1) < 0.2
                 if fin(s["standard"]["force_20k"], s[SPEED_BRANCHES[0.25]]["force_20k"])
                 and s[SPEED_BRANCHES[0.25]]["force_20k"] > 0 else None)
    i_short, i_long = INTERVAL_BRANCHES[INTERVALS[0]], INTERVAL_BRANCHES[INTERVALS[-1]]
    # fragments re-broken by the end: a count both intervals can have (a fragment's first check
    # comes `interval` cycles after it was made, so "younger than 250" is 0 by construction
    # at 250 and is shown for information only)
    young = rule(lambda s: s[i_short]["fragment_breaks"] > s["standard"]["fragment_breaks"])
    high = rule(lambda s: s[i_long]["peak"] > s["standard"]["peak"])
    bunch = rule(lambda s: s[i_long]["max_per_check"] > s["standard"]["max_per_check"])
    fine = INTERVAL_BRANCHES[INTERVALS[1]]
    conv = rule(lambda s: abs(s["standard"]["peak"] / s[fine]["peak"] - 1) < 0.2
                if s[fine]["peak"] > 0 else None)
    return [
        Finding("5.8.1: typical contact force at 0.5 units/s (median compressive contact force "
                "at the displacement of 20K cycles)", "1e7-1e8",
                common.spread([m["contact_force"] for m in std], "force"),
                common.verdict(common.share(ok(in_contact))), "median in 1e7-1e8"),
        Finding("5.8.1: out-of-balance force on the discs at 0.5 units/s (median magnitude of the "
                "net contact force on each loaded disc, 20K)", "1e5-1e6",
                common.spread([m["net_force"] for m in std], "force"),
                common.verdict(common.share(ok(in_net))), "median in 1e5-1e6"),
        Finding("5.8.1: the bed is fairly close to equilibrium (median out-of-balance ratio "
                "net force / mean contact force magnitude, loaded discs, 20K, 0.5 units/s)",
                "~1e-2 (1e5-1e6 against 1e7-1e8)",
                common.spread([m["ratio"] for m in std]),
                common.verdict(common.share(ok(close))), "ratio < 0.1"),
        Finding(f"5.8.1: slower is closer to quasistatic (out-of-balance ratio at the "
                f"displacement of 20K, {vlab} units/s)", "falls as the wall slows",
                _spread_by(S, vnames, "ratio", "plain"),
                common.verdict(common.share(falls)), "rises with every step up in speed"),
        Finding(f"5.8.1: the same, pooled: median ratio of {nw} snapshots at the displacements "
                f"{wlab} ({vlab} units/s)", "falls as the wall slows",
                _spread_by(S, vnames, "window_ratio", "plain"),
                common.verdict(common.share(falls_w)), "rises with every step up in speed"),
        Finding(f"5.8.1: the same, end to end: pooled ratio at {SPEEDS[-1]:g} over that at "
                f"{SPEEDS[0]:g} units/s", "> 1", common.spread(ends),
                common.verdict(common.share([e > 1 for e in ends])), "> 1"),
        Finding(f"5.8.1: out-of-balance force, pooled over the same {nw} snapshots ({vlab} "
                "units/s)", "falls as the wall slows",
                _spread_by(S, vnames, "window_net_force", "force"),
                common.verdict(common.share(falls_net)), "rises with every step up in speed"),
        Finding(f"typical contact force, pooled over the same snapshots ({vlab} units/s)", "-",
                _spread_by(S, vnames, "window_contact_force", "force"), "-", "-"),
        Finding(f"top-wall force at the displacement of 20K cycles, {vlab} units/s", "-",
                _spread_by(S, vnames, "force_20k", "force"), "-", "-"),
        Finding("5.8.1: 0.5 units/s is near enough quasistatic (force at the displacement of "
                "20K: 0.5 against 0.25 units/s)", "close to equilibrium",
                f"{common.spread([s['standard']['force_20k'] for s in S], 'force')} / "
                f"{common.spread([s[SPEED_BRANCHES[0.25]]['force_20k'] for s in S], 'force')}",
                common.verdict(common.share(quasi)), "within 20 %"),
        Finding(f"top-wall force at the end displacement (23K at 0.5), {vlab} units/s", "-",
                _spread_by(S, vnames, "force_end", "force"), "-", "-"),
        Finding(f"first break (cycles at 0.5 units/s), {vlab} units/s", "-",
                _spread_by(S, vnames, "first_break", "cycles"), "-", "-"),
        Finding(f"breaks by the end displacement, {vlab} units/s", "-",
                _spread_by(S, vnames, "n_breaks", "count"), "-", "-"),
        Finding("5.8.2: too frequent a test breaks discs before they re-equilibrate (breaks of "
                f"fragments, i.e. re-breaks, by the end, interval {ilab})",
                "discs 'fly away'", _spread_by(S, inames, "fragment_breaks", "count"),
                common.verdict(common.share(young)),
                f"more at {INTERVALS[0]} than at {STANDARD_INTERVAL}"),
        Finding("the same: breaks of fragments younger than "
                f"{STANDARD_INTERVAL} cycles (none possible at intervals >= "
                f"{STANDARD_INTERVAL}: a fragment's first check is an interval after it was made)",
                "-", _spread_by(S, inames, "young_breaks", "count"), "-", "-"),
        Finding(f"5.8.2: too seldom a test makes stresses artificially high (peak top-wall force, "
                f"interval {ilab})", "higher peaks at long intervals",
                _spread_by(S, inames, "peak", "force"), common.verdict(common.share(high)),
                f"peak at {INTERVALS[-1]} above {STANDARD_INTERVAL}"),
        Finding("5.8.2: ... and breaks come in bunches of discs that 'would have broken long "
                f"ago' (most breaks at one check, interval {ilab})", "-",
                _spread_by(S, inames, "max_per_check", "count"),
                common.verdict(common.share(bunch)),
                f"more at {INTERVALS[-1]} than at {STANDARD_INTERVAL}"),
        Finding(f"5.8.2: 250 cycles is often enough (peak force at {STANDARD_INTERVAL} against "
                f"{INTERVALS[1]} cycles)", "250 chosen as the standard",
                f"{common.spread([s['standard']['peak'] for s in S], 'force')} / "
                f"{common.spread([s[fine]['peak'] for s in S], 'force')}",
                common.verdict(common.share(conv)), "within 20 %"),
        Finding(f"first break (cycles), interval {ilab}", "-",
                _spread_by(S, inames, "first_break", "cycles"), "-", "-"),
        Finding(f"breaks by 23K, interval {ilab}", "-",
                _spread_by(S, inames, "n_breaks", "count"), "-", "-"),
    ]


# --------------------------------------------------------------- figures
def _log_if_positive(ax, *arrays) -> None:
    """A log y axis when some drawn value is positive (a smoke run may have none)."""
    if any(np.any(np.asarray(a, float)[np.isfinite(np.asarray(a, float))] > 0)
           for a in arrays):
        ax.set_yscale("log")


def plot_summary(S: list[dict], path: Path, title: str = "") -> Path:
    """Two panels: (a) the out-of-balance ratio and the typical contact and out-of-balance
    forces against wall speed, pooled over the `WINDOW` snapshots (the ratio at the single
    20K snapshot dotted); (b) breaks and peak force against the breakage interval. Each seed a
    faint line, the geometric mean (forces, ratio) or mean (breaks) bold."""
    from matplotlib.patches import Patch
    from matplotlib.ticker import NullFormatter, NullLocator

    fig = plot.new_figure(13.0, 5.6)
    ax, bx = fig.add_subplot(1, 2, 1), fig.add_subplot(1, 2, 2)
    v = np.array(SPEEDS)

    def gmean(a):
        a = np.asarray(a, float)
        with np.errstate(invalid="ignore", divide="ignore"), warnings.catch_warnings():
            warnings.simplefilter("ignore", RuntimeWarning)  # a column without data: NaN
            return np.exp(np.nanmean(np.log(np.where(a > 0, a, np.nan)), axis=0))

    def grid(names, values, key):
        return np.array([[s[names[x]][key] for x in values] for s in S], float)

    def xaxis(a, values, label):
        a.set_xscale("log")
        a.xaxis.set_minor_locator(NullLocator())
        a.xaxis.set_minor_formatter(NullFormatter())
        a.set_xticks(values)
        a.set_xticklabels([f"{x:g}" for x in values])
        a.set_xlabel(label)

    ratio = grid(SPEED_BRANCHES, SPEEDS, "window_ratio")
    for row in ratio:
        ax.plot(v, row, color="tab:blue", alpha=0.2, lw=0.8)
    ax.plot(v, gmean(ratio), "o-", color="tab:blue", lw=2.2,
            label=f"out-of-balance ratio |net| / mean |contact force|, {len(WINDOW)} snapshots")
    ax.plot(v, gmean(grid(SPEED_BRANCHES, SPEEDS, "ratio")), "o:", color="tab:blue", lw=1.2,
            label="the same ratio, single snapshot at 20K")
    _log_if_positive(ax, ratio)
    xaxis(ax, v, "Top-wall speed after 12K cycles (length units / s)")
    ax.set_ylabel("Out-of-balance ratio (median over loaded discs)", color="tab:blue")
    ax.tick_params(axis="y", colors="tab:blue", which="both")
    ax.grid(True, which="both", alpha=0.3)
    a2 = ax.twinx()
    for key, colour, label in (("window_contact_force", "tab:green", "median contact force"),
                               ("window_net_force", "tab:red",
                                "median out-of-balance force |net|")):
        a2.plot(v, gmean(grid(SPEED_BRANCHES, SPEEDS, key)), "s--", color=colour, lw=1.6,
                label=label)
    a2.axhspan(1e7, 1e8, color="tab:green", alpha=0.1)
    a2.axhspan(1e5, 1e6, color="tab:red", alpha=0.1)
    a2.set_yscale("log")
    a2.set_ylim(3e4, 1e9)
    a2.set_ylabel("Force (force units)")
    h1, l1 = ax.get_legend_handles_labels()
    h2, l2 = a2.get_legend_handles_labels()
    extra = [Patch(color="tab:green", alpha=0.25, label="thesis 5.8.1: contact forces 1e7-1e8"),
             Patch(color="tab:red", alpha=0.25, label="thesis 5.8.1: out-of-balance 1e5-1e6")]
    ax.legend(h1 + h2 + extra, l1 + l2 + [p.get_label() for p in extra], loc="upper center",
              bbox_to_anchor=(0.5, -0.14), ncol=2, fontsize=8, framealpha=0.9)
    ax.set_title(f"(a) 5.8.1: pooled over the displacements {WINDOW[0] / 1e3:g}K-"
                 f"{WINDOW[-1] / 1e3:g}K cycles (interval 250)", fontsize=10)

    n = np.array(INTERVALS, float)
    breaks = grid(INTERVAL_BRANCHES, INTERVALS, "n_breaks")
    for row in breaks:
        bx.plot(n, row, color="tab:purple", alpha=0.2, lw=0.8)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        bx.plot(n, np.nanmean(breaks, axis=0), "o-", color="tab:purple", lw=2.2,
                label="breaks by 23K (mean)")
        bx.plot(n, np.nanmean(grid(INTERVAL_BRANCHES, INTERVALS, "max_per_check"), axis=0),
                "^:", color="tab:purple", lw=1.6, label="most breaks at one check (mean)")
    xaxis(bx, n, "Breakage interval (cycles between failure tests; 0.5 units/s)")
    bx.set_ylabel("Number of breaks", color="tab:purple")
    bx.tick_params(axis="y", colors="tab:purple")
    bx.set_ylim(bottom=0)
    bx.grid(True, which="both", alpha=0.3)
    b2 = bx.twinx()
    peak = grid(INTERVAL_BRANCHES, INTERVALS, "peak")
    for row in peak:
        b2.plot(n, row, color="tab:orange", alpha=0.2, lw=0.8)
    b2.plot(n, gmean(peak), "s-", color="tab:orange", lw=2.2,
            label="peak top-wall force after 12K (geometric mean)")
    _log_if_positive(b2, peak)
    b2.set_ylabel("Peak top-wall force (force units)", color="tab:orange")
    b2.tick_params(axis="y", colors="tab:orange", which="both")
    h1, l1 = bx.get_legend_handles_labels()
    h2, l2 = b2.get_legend_handles_labels()
    bx.legend(h1 + h2, l1 + l2, loc="upper center", bbox_to_anchor=(0.5, -0.14), ncol=2,
              fontsize=8, framealpha=0.9)
    bx.set_title("(b) 5.8.2: breakage interval", fontsize=10)
    if title:
        fig.suptitle(title, fontsize=11)
    fig.tight_layout()
    return plot.save(fig, path)


def plot_curves(res: dict, plan: Plan, path: Path, title: str = "") -> Path:
    """Force/deflection curves of one seed against cycles at 0.5 units/s (the same wall
    displacement): (a) each wall speed from 16K, (b) each breakage interval from 20K (before
    that the runs are the same), breaks marked."""

    fig = plot.new_figure(12.0, 4.8)
    panels = [("(a) wall speed (interval 250 cycles)",
               [(SPEED_BRANCHES[v], f"{v:g} units/s") for v in SPEEDS], plan.scaled(16_000)),
              ("(b) breakage interval (0.5 units/s), from 20K",
               [(INTERVAL_BRANCHES[n], f"every {n} cycles") for n in INTERVALS],
               plan.scaled(20_000))]
    for k, (head, runs, start) in enumerate(panels):
        ax = fig.add_subplot(1, 2, k + 1)
        colours = ["tab:blue", "tab:orange", "tab:green", "tab:red", "tab:purple"]
        for (name, label), colour in zip(runs, colours, strict=False):
            b = res["branches"][name]
            v = speed_of(_by_name(name))
            c = np.array([equivalent(plan, v, x) for x in b.history["cycle"]])
            f = np.asarray(b.history["top_force"], float)
            keep = c >= start
            ax.plot(c[keep] / 1e3, np.where(f[keep] > 0, f[keep], np.nan), color=colour,
                    lw=1.2, label=f"{label} ({len(b.events)} breaks)")
            br = sorted({equivalent(plan, v, e["cycle"]) for e in b.events})
            ax.plot(np.array(br) / 1e3, np.interp(br, c, f), "|", color=colour, ms=10)
        _log_if_positive(ax, *[res["branches"][name].history["top_force"] for name, _ in runs])
        ax.set_xlabel("Calculation cycles at 0.5 units/s, same wall displacement (x 10^3)")
        ax.set_ylabel("Top-wall force (force units)")
        ax.grid(True, which="major", alpha=0.5)
        ax.grid(True, which="minor", alpha=0.15)
        ax.legend(loc="upper left", fontsize=8, framealpha=0.9)
        ax.set_title(head + "; ticks: break checks that broke discs", fontsize=10)
    if title:
        fig.suptitle(title, fontsize=11)
    fig.tight_layout()
    return plot.save(fig, path)


def figures(results: list[dict], plan: Plan, out: Path) -> list[Path]:
    """The summary over seeds and the force curves of the first seed."""
    S = _all(results, plan)
    seeds = [r["seed"] for r in results]
    res = results[0]
    return [
        plot_summary(S, Path(out) / "loading_speed_interval.png",
                     title="Thesis 5.8.1-5.8.2: speed of loading and breakage interval "
                           f"({len(seeds)} seeds; low friction, max normal stress)"),
        plot_curves(res, plan, Path(out) / "loading_force_curves.png",
                    title="Thesis 5.8.1-5.8.2: force/deflection curves at each wall speed and "
                          f"breakage interval (seed {res['seed']})"),
    ]
