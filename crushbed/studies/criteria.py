"""Thesis 5.4, the effect of the failure criterion (Figs. 5.8-5.11).

From the same consolidated bed as the friction study (5.3), the bed is crushed to 23K cycles
under the maximum normal stress criterion (|S11MAX| >= sigma_yp, eq. 4.5) and the maximum
shear stress criterion (|S11MAX - S22MAX| >= sigma_yp, eq. 4.6), sigma_yp = 3.0e7, at low and at
high friction. The thesis found, from one packing:

- the force/deflection curves of the two criteria are qualitatively similar (Figs. 5.5, 5.10);
- the amount of breakage seems about the same;
- max normal stress breaks discs in the middle of the bed rather than at the boundaries
  (Fig. 5.3), max shear stress mostly near the walls (Fig. 5.8); the same at high friction
  (Figs. 5.4, 5.9, 5.11).

Where a disc breaks is measured, not seen: a break is "at a wall" when the disc's rim is
within 10 % of its radius of a wall (the top wall where it was at that cycle), and each
criterion's share of such breaks is set beside the share of all discs that touch a wall.

    python -m scenarios.criteria --seeds 10          (or: crushbed study criteria)
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from crushbed.studies import common
from crushbed.studies.common import HIGH, LOW, Branch, Finding, Plan

TITLE = "Effect of the failure criterion (thesis 5.4, Figs. 5.8-5.11)"

BRANCHES = [Branch(f"{fr}_{cr}", {**over, "breakage.criterion": f"max_{cr}"})
            for fr, over in (("low", LOW), ("high", HIGH)) for cr in ("normal", "shear")]


def task(args: tuple) -> dict:
    seed, engine, plan = args
    return common.run_seed(seed, engine, plan, BRANCHES)


def per_seed(results: list[dict], plan: Plan) -> list:
    return [{"seed": res["seed"], "branch": b.name,
             **common.summary(res["branches"][b.name], plan)}
            for res in results for b in BRANCHES]


def _curve_gap(a: common.BranchResult, b: common.BranchResult, plan: Plan) -> float:
    """Median |log10 F_a - log10 F_b| over the samples both runs have after the branch
    point where either force is above 1e8 (the loaded stretch), in decades."""
    ha, hb = a.history, b.history
    n = min(len(ha["cycle"]), len(hb["cycle"]))
    c = ha["cycle"][:n]
    fa, fb = ha["top_force"][:n], hb["top_force"][:n]
    keep = (c > plan.branch) & (np.maximum(fa, fb) > 1e8) & (fa > 0) & (fb > 0)
    if not keep.any():
        return float("nan")
    return float(np.median(np.abs(np.log10(fa[keep]) - np.log10(fb[keep]))))


def findings(results: list[dict], plan: Plan) -> list[Finding]:
    rows = []
    for fr in ("low", "high"):
        s = {cr: [common.summary(r["branches"][f"{fr}_{cr}"], plan) for r in results]
             for cr in ("normal", "shear")}
        gap = [_curve_gap(r["branches"][f"{fr}_normal"], r["branches"][f"{fr}_shear"], plan)
               for r in results]
        ratio = [b["n_breaks"] / a["n_breaks"] if a["n_breaks"] > 0 else np.nan
                 for a, b in zip(s["normal"], s["shear"], strict=True)]
        wall_n = [a["at_wall"] for a in s["normal"]]
        wall_s = [b["at_wall"] for b in s["shear"]]
        base = [a["at_wall_discs"] for a in s["normal"]]
        pairs = [(a, b) for a, b in zip(wall_n, wall_s, strict=True)
                 if np.isfinite(a) and np.isfinite(b)]
        rows += [
            Finding(f"{fr} friction: force curves of the two criteria similar (median gap, "
                    "decades)", "qualitatively similar", common.spread(gap),
                    common.verdict(common.share(np.array(common.finite(gap)) < 0.15)),
                    "gap < 0.15 decades (x1.4)"),
            Finding(f"{fr} friction: amount of breakage about the same (breaks by 23K: normal "
                    "/ shear)", "about the same",
                    f"{common.spread([a['n_breaks'] for a in s['normal']], 'count')} / "
                    f"{common.spread([b['n_breaks'] for b in s['shear']], 'count')}",
                    common.verdict(common.share([0.67 <= x <= 1.5
                                                 for x in common.finite(ratio)])),
                    "shear/normal within 0.67-1.5"),
            Finding(f"{fr} friction: max normal breaks mid-bed, max shear near walls (share of "
                    "breaks at a wall: normal / shear; all discs)",
                    "mid-bed / mostly at walls",
                    f"{common.spread(wall_n, 'percent')} / {common.spread(wall_s, 'percent')}; "
                    f"{common.spread(base, 'percent')}",
                    common.verdict(common.share([b > a for a, b in pairs])),
                    "shear's share above normal's"),
            Finding(f"{fr} friction: the same, breaks near a wall (centre within 42: normal / "
                    "shear; all discs)", "mid-bed / mostly near walls",
                    f"{common.spread([a['near_wall'] for a in s['normal']], 'percent')} / "
                    f"{common.spread([b['near_wall'] for b in s['shear']], 'percent')}; "
                    f"{common.spread([a['near_wall_discs'] for a in s['normal']], 'percent')}",
                    common.verdict(common.share([
                        b["near_wall"] > a["near_wall"] for a, b in zip(s["normal"], s["shear"],
                                                                        strict=True)
                        if np.isfinite(a["near_wall"]) and np.isfinite(b["near_wall"])])),
                    "shear's share above normal's"),
        ]
    return rows


def figures(results: list[dict], plan: Plan, out: Path) -> list[Path]:
    """Figs. 5.8-5.11 (max shear), and the friction study's 5.3-5.6 (max normal), from the
    first seed."""
    from crushbed import plot

    res = results[0]
    s = res["seed"]
    paths = []
    for fig_bed, fig_force, fr in (("5_8", "5_10", "low"), ("5_9", "5_11", "high")):
        br = res["branches"][f"{fr}_shear"]
        b = br.last
        paths.append(plot.bed(b.x, b.r, b.walls, out / f"fig_{fig_bed}_bed_{fr}_friction_shear.png",
                              fragment=b.generation > 0,
                              title=f"Thesis Fig. {fig_bed.replace('_', '.')}: bed at "
                              f"{b.cycle / 1e3:.0f}K cycles; {fr} friction, max shear stress "
                              f"(seed {s})"))
        h = common.crop(br.history, plan.scaled(15_000))
        paths.append(plot.force_curve(h, out / f"fig_{fig_force}_force_{fr}_friction_shear.png",
                                      wall_y0=br.history["top_wall_y"][0],
                                      title=f"Thesis Fig. {fig_force.replace('_', '.')}: "
                                      f"force/deflection; {fr} friction, max shear stress "
                                      f"(seed {s})"))
    return paths
