"""Thesis 5.6, load-bearing columns (Figs. 5.12, 5.13, 5.15).

"When a particle bed is sufficiently consolidated, certain discrete load-bearing columns are
formed that bear the brunt of the load. The particles outside these columns remain relatively
unstressed ... the shift or fracture of a single disc can cause the entire load-bearing
structure to radically rearrange itself ... In the course of 500 cycles the entire load
structure in the left half of the bed virtually disappears" (Figs. 5.12 at 23.5K and 5.13 at
24K cycles, low friction, max shear stress).

Measured at the same two moments, for every seed: the share of the total contact normal force
carried by the strong network (contacts above the mean force; Radjai et al. 1998) and by the
strongest 10 % of contacts, the share of discs none of whose contacts reaches 10 % of the
largest force (the "relatively unstressed" ones), and how much of the structure survives the
500 cycles (the most loaded tenth of discs still most loaded; the correlation of disc loads;
the change of the left half's share of the load).

    python -m scenarios.columns --seeds 10
"""

from __future__ import annotations

from pathlib import Path

from crushbed.analysis import measures
from crushbed.studies import common
from crushbed.studies.common import Finding, Plan

# the same runs as the contact-configuration study: low friction, max shear, snapshots at
# 23.5K and 24K (Figs. 5.12-5.13)
from crushbed.studies.contact_configuration import BRANCH, plan_for, task  # noqa: F401

TITLE = "Load-bearing columns (thesis 5.6, Figs. 5.12, 5.13, 5.15)"


def analyse(res: dict, plan: Plan) -> dict:
    p = plan_for(plan)
    b = res["branches"][BRANCH.name]
    t1, t2 = p.end - 500, p.end
    nan = float("nan")
    if t1 not in b.snapshots or t2 not in b.snapshots:
        return {"strong_share": nan, "strong_fraction": nan, "top10_share": nan,
                "idle_discs": nan, "kept": nan, "correlation": nan, "left_change": nan,
                "breaks_between": nan}
    s1, s2 = b.snapshots[t1], b.snapshots[t2]
    n1 = measures.strong_network(s1.contacts)
    n2 = measures.strong_network(s2.contacts)
    pers = measures.load_persistence(s1.disc_id, measures.disc_loads(s1.contacts),
                                     s2.disc_id, measures.disc_loads(s2.contacts))
    mid = 0.5 * (min(a[0] for a, _ in s1.walls) + max(a[0] for a, _ in s1.walls))
    left1, _ = measures.half_shares(s1.x, s1.contacts, mid)
    left2, _ = measures.half_shares(s2.x, s2.contacts, mid)
    return {
        "strong_share": 0.5 * (n1["strong_share"] + n2["strong_share"]),
        "strong_fraction": 0.5 * (n1["strong_fraction"] + n2["strong_fraction"]),
        "top10_share": 0.5 * (n1["top10_share"] + n2["top10_share"]),
        "idle_discs": 0.5 * (n1["idle_discs"] + n2["idle_discs"]),
        "kept": pers["kept"], "correlation": pers["correlation"],
        "left_change": abs(left2 - left1),
        "breaks_between": sum(t1 < e["cycle"] <= t2 for e in b.events),
    }


def per_seed(results: list[dict], plan: Plan) -> list:
    return [{"seed": r["seed"], **analyse(r, plan),
             "status": r["branches"][BRANCH.name].status} for r in results]


def findings(results: list[dict], plan: Plan) -> list[Finding]:
    a = [analyse(r, plan) for r in results]
    col = {k: [x[k] for x in a] for k in a[0]} if a else {}
    return [
        Finding("discrete columns bear the brunt of the load (share of the normal force in "
                "the strong network / share of contacts in it)", "Fig. 5.15",
                f"{common.spread(col['strong_share'], 'percent')} / "
                f"{common.spread(col['strong_fraction'], 'percent')}",
                common.verdict(common.share([x > 0.6 for x in common.finite(
                    col["strong_share"])])), "strong network carries > 60 %"),
        Finding("the strongest 10 % of contacts carry", "-",
                common.spread(col["top10_share"], "percent"), "-", "-"),
        Finding("discs outside the columns stay relatively unstressed (share of discs with no "
                "contact above 10 % of the largest)", "lower-right corner under an arch",
                common.spread(col["idle_discs"], "percent"),
                common.verdict(common.share([x > 0.2 for x in common.finite(
                    col["idle_discs"])])), "> 20 % of discs"),
        Finding("the structure rearranges radically within 500 cycles (most loaded tenth "
                "still most loaded; correlation of disc loads)", "left half's structure "
                "virtually disappears",
                f"{common.spread(col['kept'], 'percent')}; {common.spread(col['correlation'])}",
                common.verdict(common.share([x < 0.5 for x in common.finite(col["kept"])])),
                "fewer than half of the most loaded discs stay most loaded"),
        Finding("change of the left half's share of the load in those 500 cycles", "most of it",
                common.spread(col["left_change"], "percent"), "-", "-"),
    ]


def figures(results: list[dict], plan: Plan, out: Path) -> list[Path]:
    """Fig. 5.15: the force network at the end of the first seed's run (Figs. 5.12-5.13, the
    same network 500 cycles apart, come with the contact-configuration study)."""
    from crushbed import plot

    res = results[0]
    b = res["branches"][BRANCH.name]
    s = b.last
    return [plot.bed(s.x, s.r, s.walls, out / "fig_5_15_load_bearing_columns.png",
                     contacts=s.contacts, fragment=s.generation > 0,
                     title=f"Thesis Fig. 5.15: load-bearing columns at {s.cycle / 1e3:.1f}K "
                           f"cycles (low friction, max shear; seed {res['seed']})")]
