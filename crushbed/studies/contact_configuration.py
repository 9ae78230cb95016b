"""Thesis 5.5, the effect of contact configuration (Table 5.1, Figs. 5.12-5.14).

Low friction, max shear stress criterion (the thesis's run for Figs. 5.12-5.13), crushed from
the consolidated bed to 24K cycles. At 23.5K the thesis picked three discs of radius 15: A and B
with well-distributed contacts and the largest forces (> 90e7), C with its contacts in "two
diametrically opposed regions" and a smaller largest force (76e7); 500 cycles later C had
broken and A and B had not, because C's maximum shear force (the shear resultant on a central
plane swept through 180 degrees, Fig. 5.14) was "nearly twice as large".

Here, for every seed, at 23.5K: the discs that break in the next 500 cycles are set against
those that do not, by their largest contact force and by how opposed their contacts are
(`measures.opposedness`: 1 for forces along one line, 0 for forces spread around the rim);
the AUC (probability that a disc that breaks next ranks above one that does not) says which
predicts breakage. Forces and shear resultants are taken per unit length (F / R, shear / 2R),
so that discs of different sizes compare as stresses do. Disc C is the disc that breaks next
with the largest opposedness, A and B the two discs of C's radius carrying the largest contact
forces that do not break; their contact tables (Table 5.1's columns) and shear curves
(Fig. 5.14) are written for the first seed.

    python -m scenarios.contact_configuration --seeds 10
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from crushbed.analysis import measures
from crushbed.physics.stress import shear_resultant_curve
from crushbed.studies import common
from crushbed.studies.common import LOW, Branch, Finding, Plan

TITLE = "Effect of contact configuration (thesis 5.5, Table 5.1, Fig. 5.14)"

BRANCH = Branch("low_shear", {**LOW, "breakage.criterion": "max_shear"})
END = 24_000
ANGLES = np.arange(0.0, 180.0, 2.0)

# Table 5.1 as printed (forces x 1e7; disc A's eighth shear force is lost in the OCR: 0 here).
THESIS_TABLE = {
    "A": ([170.0, -75.2, -102.7, 0.0, -121.9, -84.0, 90.0, -59.4],
          [19.9, 0.2, 11.3, 28.2, 39.5, 39.8, 98.1, 17.3],
          [-0.9, -0.5, -1.4, -1.9, -1.9, -4.9, -0.8, 0.0]),
    "B": ([170.4, 122.9, -89.1, 0.0], [41.7, 38.8, 91.2, 53.1], [-2.1, -1.9, -4.5, -2.3]),
    "C": ([173.1, 8.4, 100.6, -49.5], [76.3, 44.4, 37.5, 62.6], [1.2, 2.2, -1.8, -1.6]),
}


def plan_for(plan: Plan) -> Plan:
    return common.ending_at(plan, END)


def task(args: tuple) -> dict:
    seed, engine, plan = args
    p = plan_for(plan)
    return common.run_seed(seed, engine, p, [BRANCH], snapshots=[p.end - 500, p.end])


def auc(positive: np.ndarray, negative: np.ndarray) -> float:
    """P(a positive ranks above a negative), ties counting half (Mann-Whitney)."""
    positive, negative = np.asarray(positive, float), np.asarray(negative, float)
    if len(positive) == 0 or len(negative) == 0:
        return float("nan")
    gt = (positive[:, None] > negative[None, :]).mean()
    eq = (positive[:, None] == negative[None, :]).mean()
    return float(gt + 0.5 * eq)


def analyse(res: dict, plan: Plan) -> dict:
    """Per seed: who breaks in the 500 cycles after the snapshot, and what set them apart."""
    p = plan_for(plan)
    b = res["branches"][BRANCH.name]
    t1 = p.end - 500
    nan = float("nan")
    if t1 not in b.snapshots:
        return {"n_next": 0, "auc_force": nan, "auc_opposed": nan, "auc_shear": nan,
                "shear_ratio": nan, "trio": None, "t1": t1}
    s = b.snapshots[t1]
    c = s.contacts
    fmax = np.zeros(len(s.r))
    np.maximum.at(fmax, c.disc, np.maximum(c.fn, 0.0))
    opp = measures.opposedness(c)
    # per unit length (force / 2R, force / R): discs of different sizes compared as stresses
    amp = np.abs(shear_resultant_curve(c, s.r, ANGLES, per_length=True)).max(axis=1)
    fmax = fmax / s.r
    broke = {e["disc_id"] for e in b.events if t1 < e["cycle"] <= p.end}
    nxt = np.isin(s.disc_id, list(broke))
    # candidates: discs allowed to break and carrying at least 10 % of the largest force
    loaded = ((fmax >= 0.1 * fmax.max()) & (2 * s.r >= b.min_diameter) if fmax.max() > 0
              else fmax > 0)
    pos, neg = nxt & loaded, ~nxt & loaded
    trio = None
    if pos.any() and neg.sum() >= 2:
        ci = np.flatnonzero(pos)[np.argmax(opp[pos])]
        same = neg & np.isclose(s.r, s.r[ci])  # the thesis's three discs share a radius
        pool = same if same.sum() >= 2 else neg
        ab = np.flatnonzero(pool)[np.argsort(fmax[pool])[::-1][:2]]
        trio = {"A": int(ab[0]), "B": int(ab[1]), "C": int(ci)}
    ratio = (amp[trio["C"]] / amp[[trio["A"], trio["B"]]].mean()) if trio else nan
    return {"n_next": int(pos.sum()), "auc_force": auc(fmax[pos], fmax[neg]),
            "auc_opposed": auc(opp[pos], opp[neg]),
            "auc_shear": auc(amp[pos], amp[neg]),
            "shear_ratio": float(ratio), "trio": trio, "t1": t1}


def per_seed(results: list[dict], plan: Plan) -> list:
    rows = []
    for res in results:
        a = analyse(res, plan)
        rows.append({"seed": res["seed"], **{k: v for k, v in a.items() if k != "trio"},
                     "status": res["branches"][BRANCH.name].status})
    return rows


def thesis_table_check() -> dict:
    """Fig. 5.14 recomputed from Table 5.1 as printed: each disc's largest |shear resultant|,
    its plane angle, and the net force of its listed contacts (0 for a disc in balance)."""
    from crushbed.physics.contacts import Contacts

    out = {}
    for k, (beta, fn, fs) in THESIS_TABLE.items():
        c = Contacts.from_table(beta, np.array(fn) * 1e7, np.array(fs) * 1e7, 15.0)
        v = shear_resultant_curve(c, np.array([15.0]), ANGLES, disc=0)
        i = int(np.argmax(np.abs(v)))
        net = np.linalg.norm(c.force_on_disc().sum(axis=0))
        out[k] = {"amplitude": float(abs(v[i])), "angle": float(ANGLES[i]),
                  "net_over_max": float(net / (max(fn) * 1e7))}
    return out


def findings(results: list[dict], plan: Plan) -> list[Finding]:
    a = [analyse(r, plan) for r in results]
    t = thesis_table_check()
    af, ao, ash = ([x[k] for x in a] for k in ("auc_force", "auc_opposed", "auc_shear"))
    better = [o > f for o, f in zip(ao, af, strict=True) if np.isfinite(o) and np.isfinite(f)]
    ratios = [x["shear_ratio"] for x in a]
    return [
        Finding("contact configuration, not the largest contact force, decides which disc "
                "breaks next (AUC over loaded discs, 500 cycles after 23.5K: opposedness / "
                "largest force / R; 0.5 = no better than chance)", "disc C breaks, A and B not",
                f"{common.spread(ao)} / {common.spread(af)}",
                common.verdict(common.share(better)), "opposedness AUC above force AUC"),
        Finding("the disc that breaks next has the larger shear resultant (AUC of the "
                "Fig. 5.14 amplitude)", "C's amplitude largest", common.spread(ash),
                common.verdict(common.share([x > 0.5 for x in common.finite(ash)])),
                "AUC above 0.5"),
        Finding("C's largest shear resultant against A's and B's, same radius (ratio)", "nearly 2",
                common.spread(ratios),
                common.verdict(common.share([x >= 1.5 for x in common.finite(ratios)])),
                "ratio >= 1.5"),
        Finding("Fig. 5.14 from Table 5.1 as printed: amplitude A / B / C (x 1e7), plane "
                "angle A / B", "C ~2x A, B; A 86°, B 93°",
                " / ".join(f"{t[k]['amplitude'] / 1e7:.0f}" for k in "ABC")
                + f"; {t['A']['angle']:.0f}° / {t['B']['angle']:.0f}°",
                "no" if t["C"]["amplitude"] < 1.5 * max(t["A"]["amplitude"],
                                                        t["B"]["amplitude"]) else "yes",
                "C >= 1.5 x max(A, B); note: B's listed contacts are out of balance by "
                f"{100 * t['B']['net_over_max']:.0f} % of its largest force, so the table is "
                "incomplete"),
    ]


def figures(results: list[dict], plan: Plan, out: Path) -> list[Path]:
    """Table 5.1 (CSV) and Fig. 5.14 for the first seed with a trio, and Fig. 5.14 from the
    thesis's own Table 5.1."""
    from crushbed import plot
    from crushbed.physics.contacts import Contacts

    out.mkdir(parents=True, exist_ok=True)
    paths = []
    curves = {}
    for k, (beta, fn, fs) in THESIS_TABLE.items():
        c = Contacts.from_table(beta, np.array(fn) * 1e7, np.array(fs) * 1e7, 15.0)
        curves[f"Disc {k} (Table 5.1)"] = shear_resultant_curve(c, np.array([15.0]), ANGLES,
                                                                disc=0)
    paths.append(plot.shear_curve(ANGLES, curves, out / "fig_5_14_from_table_5_1.png",
                                  title="Thesis Fig. 5.14 recomputed from Table 5.1 as "
                                  "printed (forces in force units)"))
    for res in results:
        a = analyse(res, plan)
        if a["trio"] is None:
            continue
        b = res["branches"][BRANCH.name]
        s = b.snapshots[a["t1"]]
        c = s.contacts
        rows = ["disc,disc_id,radius,contact,beta_deg,fn,fs,breaks_next"]
        cur = {}
        for label, i in a["trio"].items():
            ci = c.of_disc(i)
            for k in range(len(ci)):
                rows.append(f"{label},{s.disc_id[i]},{s.r[i]:.3g},{k + 1},{ci.beta[k]:.1f},"
                            f"{ci.fn[k]:.4g},{ci.fs[k]:.4g},{label == 'C'}")
            cur[f"Disc {label} (r {s.r[i]:.3g}{', breaks next' if label == 'C' else ''})"] = (
                shear_resultant_curve(c, s.r, ANGLES, disc=i))
        path = out / "table_5_1.csv"
        path.write_text("\n".join(rows) + "\n")
        paths.append(path)
        paths.append(plot.shear_curve(
            ANGLES, cur, out / "fig_5_14_shear_vs_angle.png",
            title=f"Thesis Fig. 5.14: shear resultant vs plane angle at {a['t1'] / 1e3:.1f}K "
                  f"cycles (seed {res['seed']}; force units)"))
        mark = np.zeros(len(s.r), bool)
        mark[list(a["trio"].values())] = True
        paths.append(plot.bed(s.x, s.r, s.walls, out / "fig_5_12_network_23_5k.png",
                              contacts=c, fragment=s.generation > 0, broke_now=mark,
                              marked_label="Discs A, B, C",
                              labels={i: k for k, i in a["trio"].items()},
                              title=f"Thesis Fig. 5.12: bed at {a['t1'] / 1e3:.1f}K cycles; "
                              "low friction, max shear stress; discs A, B, C ringed "
                              f"(seed {res['seed']})"))
        last = b.snapshots.get(a["t1"] + 500)
        if last is not None:
            paths.append(plot.bed(last.x, last.r, last.walls, out / "fig_5_13_network_24k.png",
                                  contacts=last.contacts, fragment=last.generation > 0,
                                  title=f"Thesis Fig. 5.13: the same bed 500 cycles later "
                                  f"({last.cycle / 1e3:.1f}K; seed {res['seed']})"))
        break
    return paths
