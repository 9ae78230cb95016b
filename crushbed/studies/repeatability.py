"""Repeatability of the force humps (thesis 6.2.2 and Ch. 7: runs that differ only in the
packing).

The thesis ran one packing and read meaning into the peaks and valleys of its force/deflection
curve (5.7: "the peaks and valleys are not merely noise but correspond to discrete events");
it asks whether they would repeat. Here the standard scene (low friction, max normal stress)
is crushed from each packing's consolidated bed to 27K cycles (the end of the thesis's longest
run), and the humps are compared across packings:

- their positions: the correlation, for every pair of seeds, of log10 force (smoothed over
  300 cycles) minus its running mean over 2,000 cycles (`measures.hump_correlation`); near 1
  if the humps come at the same displacements whatever the packing, near 0 for curves rolled
  against each other by random offsets (the baseline);
- their statistics: the number of falls of more than 10 % from a peak above 1e9, the largest
  fall, and the spacing between falls, with their spread over seeds;
- whether falls follow breaks (5.7: "a drop in force is preceded by a ball breaking"), against
  how often any loaded sample does.

    python -m scenarios.repeatability --seeds 10
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from crushbed import plot
from crushbed.analysis import measures
from crushbed.studies import common
from crushbed.studies.common import LOW, Branch, Finding, Plan

TITLE = "Repeatability of the force humps over packings (thesis 6.2.2)"

BRANCH = Branch("low_normal", {**LOW, "breakage.criterion": "max_normal"})
END = 27_000
#: the stretch compared: from the first breaks (near 20K) to the end
START = 20_000


def plan_for(plan: Plan) -> Plan:
    return common.ending_at(plan, END)


def task(args: tuple) -> dict:
    seed, engine, plan = args
    return common.run_seed(seed, engine, plan_for(plan), [BRANCH], keep_consolidated=False)


def _window(res: dict, plan: Plan) -> tuple[np.ndarray, np.ndarray]:
    p = plan_for(plan)
    h = common.crop(res["branches"][BRANCH.name].history,
                    START if p.name != "smoke" else p.branch)
    return h["cycle"], h["top_force"]


def analyse(res: dict, plan: Plan) -> dict:
    c, f = _window(res, plan)
    drops = measures.force_drops(f, floor=common.SIGNIFICANT)
    big = [(i, j) for i, j in measures.falls(f, floor=common.SIGNIFICANT)
           if 1.0 - f[j] / f[i] > 0.1]
    starts = [c[i] for i, _ in big]
    b = res["branches"][BRANCH.name]
    # thesis 5.7: "a drop in force is preceded by a ball breaking". A history row holds the
    # force before its cycle's check, so the check that can start a fall from the sample at
    # cycle p lies in [p, p + sample interval): is there one with breaks?
    broke = np.array(sorted({e["cycle"] for e in b.events}), float)
    step = float(np.median(np.diff(c))) if len(c) > 1 else 100.0

    def breaks_next(cycle: float) -> bool:
        return bool(np.any((broke >= cycle) & (broke < cycle + step)))

    loaded = c[f >= common.SIGNIFICANT][:-1]
    return {"n_falls_10": len(big), "largest_fall": float(drops.max()) if len(drops) else 0.0,
            "spacing": float(np.mean(np.diff(starts))) if len(starts) > 1 else float("nan"),
            "falls_after_break": (np.mean([breaks_next(x) for x in starts]) if starts
                                  else float("nan")),
            "samples_after_break": (np.mean([breaks_next(x) for x in loaded]) if len(loaded)
                                    else float("nan")),
            "n_breaks": len(b.events), "status": b.status}


def per_seed(results: list[dict], plan: Plan) -> list:
    return [{"seed": r["seed"], **analyse(r, plan)} for r in results]


def correlations(results: list[dict], plan: Plan, shuffled: bool = False) -> np.ndarray:
    """Pair correlations of the humps (2,000-cycle detrending, 300-cycle smoothing). With
    `shuffled`, each curve is first rolled by a random offset (seeded): the correlation that
    curves with unrelated humps give, the baseline the real one is read against."""
    curves = [_window(r, plan) for r in results if r["branches"][BRANCH.name].ok]
    if len(curves) < 2:
        return np.zeros(0)
    n = min(len(f) for _, f in curves)
    fs = [f[:n] for _, f in curves]
    if shuffled:
        rng = np.random.default_rng(0)
        fs = [np.roll(f, int(rng.integers(n // 5, n - n // 5 + 1))) for f in fs]
    return measures.hump_correlation(fs, window=20, smooth=3)


def findings(results: list[dict], plan: Plan) -> list[Finding]:
    a = [analyse(r, plan) for r in results]
    corr = correlations(results, plan)
    null = correlations(results, plan, shuffled=True)
    return [
        Finding("the humps come at the same displacements in every packing (correlation of "
                "detrended log force, over all pairs of seeds)", "asked, not tested (6.2.2)",
                common.spread(corr),
                common.verdict(common.share([x > 0.5 for x in common.finite(corr)]),
                               unit="pairs"),
                "pair correlation > 0.5"),
        Finding("the same, curves rolled by random offsets (baseline)", "-",
                common.spread(null), "-", "-"),
        Finding("the humps' statistics repeat: falls of > 10 % from a peak above 1e9, "
                "20K-27K cycles", "-",
                common.spread([x["n_falls_10"] for x in a], "count"), "-", "-"),
        Finding("largest fall from a peak, 20K-27K", "-",
                common.spread([x["largest_fall"] for x in a], "percent"), "-", "-"),
        Finding("cycles between falls of > 10 %", "-",
                common.spread([x["spacing"] for x in a], "cycles"), "-", "-"),
        Finding("force drops follow breaks (share of falls of > 10 % whose first step spans a "
                "check with breaks; share of all loaded samples whose next step does)",
                "each drop preceded by a break (5.7)",
                f"{common.spread([x['falls_after_break'] for x in a], 'percent')}; "
                f"{common.spread([x['samples_after_break'] for x in a], 'percent')}",
                common.verdict(common.share([
                    x["falls_after_break"] > x["samples_after_break"] for x in a
                    if np.isfinite(x["falls_after_break"])])),
                "falls follow breaks more often than samples do"),
        Finding("breaks by 27K", "-", common.spread([x["n_breaks"] for x in a], "count"),
                "-", "-"),
    ]


def figures(results: list[dict], plan: Plan, out: Path) -> list[Path]:
    """Every seed's force curve on one axis, with the geometric mean."""

    out.mkdir(parents=True, exist_ok=True)
    fig = plot.new_figure(8.5, 5.0)
    ax = fig.add_subplot()
    curves = []
    for r in results:
        c, f = _window(r, plan)
        ax.plot(c / 1e3, np.where(f > 0, f, np.nan), lw=0.9, alpha=0.6)
        curves.append((c, f))
    n = min(len(f) for _, f in curves)
    if n:
        mean = np.exp(np.mean([np.log(np.maximum(f[:n], 1.0)) for _, f in curves], axis=0))
        ax.plot(curves[0][0][:n] / 1e3, mean, color="black", lw=2.2,
                label=f"geometric mean of {len(curves)} packings")
        ax.legend(loc="lower right", fontsize=9)
    ax.set_yscale("log")
    ax.set_xlabel("Calculation cycles (x 10^3)")
    ax.set_ylabel("Top-wall force (force units)")
    ax.grid(True, which="both", alpha=0.3)
    corr = common.finite(correlations(results, plan))
    ax.set_title("Repeatability (thesis 6.2.2): force/deflection of packings that differ only "
                 "in the seed\n" + (f"hump correlation between packings "
                                    f"{corr.mean():.2f} ± {corr.std():.2f}"
                                    if len(corr) else ""), fontsize=10)
    return [plot.save(fig, out / "fig_repeatability_force_humps.png")]
