"""Beyond the thesis (its 4.2 and chapter 7): every failure criterion crushing the same bed.

The standard bed is consolidated once per packing at low friction without breakage (as in
every study) and crushed from there to 23K cycles once with each failure criterion registered
in `crushbed.physics.failure.CRITERIA` (those of the thesis's 4.2; a criterion registered
before this module is imported joins the study, calibrated like hertz) and twice with Weibull
strengths, six branches in all:

- max_normal (eq. 4.5) and max_shear (eq. 4.6) at the thesis's sigma_yp = 3.0e7;
- hertz (eq. 4.7-4.9) and contact_force (eq. 4.10), for which the thesis gives no strength;
- the size-dependent strength of 4.2.3 / 4.3 with max_normal: Weibull, sigma(d) =
  sigma_0 (d / 30)^(-3/5) (the scene's d0 = 30, modulus 5), once deterministic ("weibull")
  and once random per disc ("weibull_random", sigma(d) the median strength).

Calibration. The comparison only means something when the strengths are comparable. The rule,
fixed before any study seed is run and never tuned on them: on five separate calibration
packings (seeds 100-104) the bed is consolidated and crushed WITHOUT breakage to the
reference cycle 22,000; every criterion's value is computed for every disc there (as the
breakage check computes it); q is the share of the pooled discs whose
max_normal value reaches 3.0e7; each other criterion's strength is set to the value that the
same share q of its discs reaches (the k-th largest value, k = q N). For Weibull the same rule
applies to value / (d / d0)^(-3/m), which sets sigma_0; for random Weibull sigma_0 is the one
whose *expected* share of failing discs, mean_i [1 - 2^-(value_i / sigma(d_i))^m], equals q.
max_shear keeps the thesis's 3.0e7 (its share at the reference is reported beside q). The
reference is 22,000, not 21,000: at 21K no disc of any calibration packing reaches 3.0e7 yet
(q = 0 would calibrate nothing); max_normal's first breaks come at 21.5K-22.5K.

The question (de Bono & McDowell, Geotechnique 66(12), 2016, "Particle breakage criteria in
discrete-element modelling", abstract): in 3-D DEM normal compression of sand with Weibull
strengths and a size effect, the octahedral shear stress criterion gives fractal particle size
distributions; of the alternatives tried (major principal stress, mean stress, the stress from
the maximum contact force) "only the criterion based on the maximum contact force is shown to
give behaviour observed experimentally". Does the 2-D bed agree: which criteria give a
power-law fragment distribution, and which crush many discs once (graded crushing) rather than
a few discs again and again?

Measures, per branch and seed: breaks, share of the original discs broken, breaks per broken
original and share of breaks that hit fragments (graded against repeated crushing), deepest
generation, the fractal dimension of the fragments (`fragment_fit`: N(>= d) ~ d^-D over the
fragments up to d = 10; `measures.fractal_dimension` of the whole bed beside it), the share
of breaks at a wall against max_normal's, the top-wall force at 23K and the area balance.
The branches run on to 27K (the end of the thesis's longest run) to see whether more breakage
changes the answer; the 23K measures are read from the same runs, cut at 23K.

    crushbed study all_criteria --seeds 10     (or: python -m scenarios.all_criteria)
"""

from __future__ import annotations

import dataclasses
import functools
import math
import tempfile
import time
import warnings
from collections.abc import Mapping, Sequence
from pathlib import Path

import numpy as np

from crushbed import plot
from crushbed.analysis import measures
from crushbed.physics import failure
from crushbed.sim.simulation import Simulation
from crushbed.studies import common
from crushbed.studies.common import LOW, Branch, BranchResult, Finding, Plan

TITLE = ("Beyond the thesis: every failure criterion from one consolidated bed, calibrated "
         "to the same share of failing discs (SPEC 6, 10)")

#: The thesis's strength for the stress criteria (sigma_yp, every thesis run).
SIGMA_YP = 3.0e7
#: Packings used only to calibrate the strengths; the study's seeds are 0, 1, ...
CALIBRATION_SEEDS = (100, 101, 102, 103, 104)
#: Cycle of the no-breakage bed at which the shares are matched.
REFERENCE = 22_000
#: The branches also run on to 27K, the end of the thesis's longest run (SPEC 8: 22,750-27,000
#: cycles), to see whether more breakage changes the fragment distributions.
EXTENDED = 27_000
#: The criteria crushed: every one registered in `failure.CRITERIA` when this module is
#: imported, in the registry's order (the first, max_normal, is the baseline).
CRITERIA = tuple(failure.CRITERIA)
#: The criteria that keep the thesis's strength SIGMA_YP; every other one is calibrated.
AT_SIGMA_YP = ("max_normal", "max_shear")
#: The two size-effect branches (max_normal with Weibull strengths), after the criteria.
WEIBULL = ("weibull", "weibull_random")
#: The branches, in the order of tables and figures; the first is the baseline.
NAMES = (*CRITERIA, *WEIBULL)
LABELS = {
    **{n: failure.CRITERIA[n].label + (" (3.0e7)" if n in AT_SIGMA_YP else "")
       for n in CRITERIA},
    "weibull": "max normal, Weibull size effect",
    "weibull_random": "max normal, random Weibull",
}
COLOURS = {**{n: failure.CRITERIA[n].colour for n in CRITERIA},
           "weibull": "#ff7f0e", "weibull_random": "#8c564b"}
#: The smallest original diameter of the standard bed (radius 10).
D_ORIGINAL_MIN = 20.0
#: The fragment fit uses sizes up to half of it: up to there every original size feeds the
#: count, above it only the coarser originals can (the largest fragment is R/2 of the largest
#: disc), and that truncation, set by the four original sizes, steepens the cumulative count.
FIT_MAX = 10.0
#: A fragment distribution counts as a power law when log N(>= d) of the fragments against
#: log d (sizes up to FIT_MAX) is a straight line with R^2 >= POWER_R2 over at least
#: POWER_SIZES distinct sizes spanning a factor >= POWER_SPAN, and D = -slope lies in (0, 2]
#: (more fine fragments than coarse ones, and no more than fill the plane).
POWER_R2 = 0.95
POWER_SIZES = 5
POWER_SPAN = 3.0
#: A seed's crushing is "repeated" when at least this share of its breaks hit fragments
#: (generation >= 1), "graded" otherwise.
REPEATED = 0.5


# --------------------------------------------------------------- the calibration rule
def matched_strength(values: Sequence[float], share: float) -> float:
    """The strength that `share` of the discs reach: the k-th largest value, k = round(share
    N), so that exactly k of the N values are >= it (ties aside). Non-finite values (discs
    that cannot fail) count in N and never reach it."""
    v = np.asarray(values, float).reshape(-1)
    k = int(round(share * len(v)))
    if not 0 < k <= len(v):
        raise ValueError(f"share {share} of {len(v)} discs is {k} discs: need at least 1")
    ordered = np.sort(np.where(np.isfinite(v), v, -np.inf))[::-1]
    s = float(ordered[k - 1])
    if not math.isfinite(s):
        raise ValueError(f"fewer than {k} of the discs can fail at all")
    return s


def size_factor(d: np.ndarray, d0: float, modulus: float) -> np.ndarray:
    """(d / d0)^(-3/m): the Weibull strength at size d over sigma_0 (model.Strength)."""
    return (np.asarray(d, float) / d0) ** (-3.0 / modulus)


def random_weibull_share(values: np.ndarray, d: np.ndarray, sigma0: float, d0: float,
                         modulus: float) -> float:
    """Expected share of discs that fail when each disc's strength is random Weibull with
    median sigma_0 (d/d0)^(-3/m) (model.Strength, random): P(value >= strength) =
    1 - 2^-(value / median)^m."""
    ratio = np.clip(np.asarray(values, float), 0.0, None) / (sigma0 * size_factor(d, d0, modulus))
    ratio = np.where(np.isfinite(ratio), ratio, 0.0)
    return float(np.mean(-np.expm1(-math.log(2.0) * ratio ** modulus)))


def matched_random_weibull(values: np.ndarray, d: np.ndarray, share: float, d0: float,
                           modulus: float) -> float:
    """sigma_0 whose expected share of failing discs (`random_weibull_share`) is `share`,
    by bisection on log sigma_0 (the share falls as sigma_0 grows)."""
    v = np.asarray(values, float)
    top = float(np.nanmax(np.where(np.isfinite(v), v, np.nan) / size_factor(d, d0, modulus)))
    lo, hi = math.log(top) - 30.0, math.log(top) + 30.0
    for _ in range(200):
        mid = 0.5 * (lo + hi)
        if random_weibull_share(v, d, math.exp(mid), d0, modulus) > share:
            lo = mid
        else:
            hi = mid
    return math.exp(0.5 * (lo + hi))


@dataclasses.dataclass(frozen=True)
class Calibration:
    """The strengths that make each criterion fail the same share q of discs at the
    reference cycle of the calibration packings (see the module's docstring).

    Attributes:
        strengths: branch name -> strength value (sigma_0 for the Weibull branches).
        q: share of the pooled discs whose max_normal value reaches 3.0e7 at the reference.
        q_shear: the same share for max_shear at 3.0e7 (which keeps the thesis's strength).
        n_discs: discs pooled; seeds, reference, engine: what was run.
        seconds: wall time of the calibration.
    """

    strengths: Mapping[str, float]
    q: float
    q_shear: float
    n_discs: int
    seeds: tuple
    reference: int
    engine: str
    seconds: float

    def notes(self) -> list[str]:
        s = self.strengths
        k = int(round(self.q * self.n_discs))
        return [
            f"calibration (not tuned on the study seeds): seeds {self.seeds[0]}-"
            f"{self.seeds[-1]}, {self.engine} engine, consolidated and crushed without "
            f"breakage to cycle {self.reference}; {k} of {self.n_discs} discs "
            f"(q = {100 * self.q:.1f} %) reach max_normal 3.0e7 there; each other criterion's "
            "strength is the value its top q of discs reach",
            "calibrated strengths: "
            + "".join(f"{n} {failure.CRITERIA[n].strength} = {s[n]:.3g} "
                      f"({failure.CRITERIA[n].unit}); "
                      for n in s if n in failure.CRITERIA and n not in AT_SIGMA_YP)
            + f"weibull sigma_0 = "
            f"{s['weibull']:.3g} at d0 = 30, m = 5 (scene default 3.0e7); weibull_random "
            f"median sigma_0 = {s['weibull_random']:.3g} (expected share q)",
            f"max_normal and max_shear keep the thesis's 3.0e7; at the reference max_shear at "
            f"3.0e7 fails {100 * self.q_shear:.1f} % of discs (q for max_normal "
            f"{100 * self.q:.1f} %), so max_shear is the stronger loading of the two",
            f"calibration took {self.seconds:.1f} s (run once per worker process, kept in "
            "memory, never written to disk)",
        ]


def reference_values(seed: int, engine: str, reference: int = REFERENCE) -> dict:
    """Every criterion's value for every disc of one packing at `reference`, the bed
    consolidated and crushed without breakage (ineligible discs: -inf), plus the diameters."""
    sc = common.scene(seed, engine, {**LOW, "breakage.enabled": False})
    sim = Simulation(sc)
    sim.run(reference)
    c, d = sim.contacts(), sim.engine.discs()
    out = {"d": 2.0 * d["r"]}
    for crit in CRITERIA:
        settings = dataclasses.replace(sc.breakage, criterion=crit)
        ev = failure.evaluate(c, d["x"], d["r"], np.full(len(d["r"]), np.inf), settings)
        out[crit] = np.where(ev.eligible, ev.value, -np.inf)
    return out


def calibrate_values(vals: Mapping[str, np.ndarray], reference: int = REFERENCE,
                     seeds: tuple = CALIBRATION_SEEDS, engine: str = "ball",
                     seconds: float = 0.0, d0: float = 30.0, modulus: float = 5.0
                     ) -> Calibration:
    """The rule itself, on pooled per-disc values (`reference_values` of several seeds)."""
    normal = np.asarray(vals["max_normal"], float)
    q = float(np.mean(normal >= SIGMA_YP))
    if q == 0:
        raise ValueError(f"no disc reaches max_normal {SIGMA_YP:.2g} at cycle {reference}: "
                         "choose a later reference cycle")
    d = np.asarray(vals["d"], float)
    strengths = {n: SIGMA_YP if n in AT_SIGMA_YP else matched_strength(vals[n], q)
                 for n in CRITERIA}
    strengths.update(weibull=matched_strength(normal / size_factor(d, d0, modulus), q),
                     weibull_random=matched_random_weibull(normal, d, q, d0, modulus))
    return Calibration(strengths, q, float(np.mean(np.asarray(vals["max_shear"]) >= SIGMA_YP)),
                       len(normal), tuple(seeds), reference, engine, seconds)


@functools.lru_cache(maxsize=4)
def calibration(engine: str = "ball", seeds: tuple = CALIBRATION_SEEDS,
                reference: int = REFERENCE) -> Calibration:
    """Run the calibration packings and apply the rule (a second or two on the ball engine;
    kept in memory per process, never on disk)."""
    started = time.perf_counter()
    per = [reference_values(s, engine, reference) for s in seeds]
    pooled = {k: np.concatenate([p[k] for p in per]) for k in per[0]}
    return calibrate_values(pooled, reference, tuple(seeds), engine,
                            time.perf_counter() - started)


def branches(cal: Calibration) -> list[Branch]:
    """The six branches with their strengths (max_normal, max_shear: the thesis's 3.0e7)."""
    s = cal.strengths
    weib = {"breakage.criterion": "max_normal", "breakage.strength.kind": "weibull",
            "breakage.strength.d0": 30.0, "breakage.strength.modulus": 5.0}
    return [
        *(Branch(n, {"breakage.criterion": n, "breakage.strength.value": s[n]})
          for n in CRITERIA),
        Branch("weibull", {**weib, "breakage.strength.value": s["weibull"],
                           "breakage.strength.random": False}),
        Branch("weibull_random", {**weib, "breakage.strength.value": s["weibull_random"],
                                  "breakage.strength.random": True}),
    ]


# --------------------------------------------------------------- running one packing
def truncate(b: BranchResult, cycle: int) -> BranchResult:
    """The branch as it stood at `cycle` (history, events and snapshots up to it), for a run
    continued past it; a run that stopped before `cycle` is returned as it is."""
    if b.last.cycle < cycle:
        return b
    keep = np.asarray(b.history["cycle"]) <= cycle
    return dataclasses.replace(
        b, history={k: np.asarray(v)[keep] for k, v in b.history.items()},
        events=[e for e in b.events if e["cycle"] <= cycle],
        snapshots={c: s for c, s in b.snapshots.items() if c <= cycle}, status="completed")


def task(args: tuple) -> dict:
    """One packing: calibrate (cached per process), consolidate once, run every branch to
    23K and on to the extended end (`EXTENDED`, scaled to the plan; a fourth element of
    `args` overrides it, None: stop at 23K).

    Returns the common.run_seed dict, whose "branches" are cut at `plan.end`, plus
    "extended" (the same branches to the extended end) and "calibration"."""
    seed, engine, plan = args[:3]
    ext = args[3] if len(args) > 3 else plan.scaled(EXTENDED)
    ext = plan.end if ext is None else max(int(ext), plan.end)
    cal = calibration(engine)
    with tempfile.TemporaryDirectory(prefix="crushbed-study-") as tmp:
        ckpt, snap = common.consolidate(seed, engine, plan, Path(tmp))
        full = {b.name: common.run_branch(ckpt, seed, engine, b, ext, snapshots=[plan.end])
                for b in branches(cal)}
    return {"seed": seed, "engine": engine, "consolidated": snap,
            "branches": {k: truncate(v, plan.end) for k, v in full.items()},
            "extended": full, "extended_end": ext, "calibration": cal}


# --------------------------------------------------------------- measures of one branch
def fragment_fit(r: np.ndarray, generation: np.ndarray, d_max: float = FIT_MAX) -> dict:
    """Fractal dimension of the fragments: the slope D of log N(>= d) against log d, N the
    number of fragments (generation >= 1) at least d across, over the distinct fragment sizes
    up to `d_max` (Turcotte 1986: N ~ d^-D).

    Why not `measures.fractal_dimension` on all radii: that fit is dominated by the four sizes
    of the original grading (an unbroken bed gives D = 4.0) and says nothing about
    fragmentation. Why not the slope of the sieve curve (area finer ~ d^(2-D)): its partial
    sums over one decade of discrete sizes are far from their power-law limit (a synthetic
    D = 1.5 reads 0.65 there, while this fit reads it exactly).

    Returns D, r2 (of the log-log line), n_sizes, span (largest / smallest size fitted),
    n_fragments and power_law (the rule of POWER_R2, POWER_SIZES, POWER_SPAN)."""
    d = np.round(2.0 * np.asarray(r, float)[np.asarray(generation) >= 1], 6)
    sizes = np.unique(d)
    sizes = sizes[sizes <= d_max + 1e-9]
    nan = float("nan")
    out = {"D": nan, "r2": nan, "n_sizes": int(len(sizes)), "n_fragments": int(len(d)),
           "span": float(sizes.max() / sizes.min()) if len(sizes) else nan, "power_law": False}
    if len(sizes) < 3:
        return out
    counts = len(d) - np.searchsorted(np.sort(d), sizes, side="left")
    x, y = np.log(sizes), np.log(counts)
    slope, icpt = np.polyfit(x, y, 1)
    ss = float(np.sum((y - y.mean()) ** 2))
    r2 = 1.0 - float(np.sum((y - (slope * x + icpt)) ** 2)) / ss if ss > 0 else nan
    out.update(D=float(-slope), r2=r2)
    out["power_law"] = bool(r2 >= POWER_R2 and len(sizes) >= POWER_SIZES
                            and out["span"] >= POWER_SPAN and 0.0 < out["D"] <= 2.0)
    return out


def crushing(b: BranchResult, n0: int) -> dict:
    """How a branch crushed: breaks, share of the n0 original discs broken, breaks per
    broken original, share of breaks that hit fragments (generation >= 1), deepest
    generation in the last bed, the fragment fit of the last bed and the area balance."""
    last = b.last
    gen = np.array([e["generation"] for e in b.events], int)
    n_breaks = len(b.events)
    originals = len({e["disc_id"] for e in b.events if e["generation"] == 0})
    fit = fragment_fit(last.r, last.generation)
    h = b.history
    area0 = h["disc_area"][0] + h["fines_area"][0]
    nan = float("nan")
    return {
        "cycle": int(last.cycle),
        "breaks": n_breaks,
        "originals_broken": originals / n0,
        "breaks_per_original": n_breaks / originals if originals else nan,
        "fragment_breaks": float(np.mean(gen >= 1)) if n_breaks else nan,
        "max_generation": int(last.generation.max()),
        "D_bed": measures.fractal_dimension(last.r),
        "D_frag": fit["D"], "r2_frag": fit["r2"], "n_sizes": fit["n_sizes"],
        "span": fit["span"], "power_law": fit["power_law"],
        "fines_share": float(h["fines_area"][-1] / area0),
        "area_error": float(abs(h["disc_area"][-1] + h["fines_area"][-1] - area0) / area0),
    }


def branch_measures(b: BranchResult, plan: Plan, n0: int) -> dict:
    """common.summary of the branch at 23K plus `crushing`."""
    s = common.summary(b, plan)
    strength = float(np.median(b.last.strength)) if len(b.last.strength) else float("nan")
    return {**s, **crushing(b, n0), "strength": strength}


def measured(results: Sequence[dict], plan: Plan) -> dict[str, list[dict]]:
    """branch name -> one `branch_measures` dict per seed (in seed order)."""
    out: dict[str, list[dict]] = {}
    for res in results:
        n0 = len(res["consolidated"].r)
        for name in NAMES:
            out.setdefault(name, []).append(branch_measures(res["branches"][name], plan, n0))
    return out


def measured_extended(results: Sequence[dict]) -> dict[str, list[dict]]:
    """branch name -> `crushing` of each seed's branch at the extended end, or None where
    the run stopped before it."""
    out: dict[str, list] = {}
    for res in results:
        n0 = len(res["consolidated"].r)
        for name in NAMES:
            b = res.get("extended", {}).get(name)
            ok = b is not None and b.last.cycle >= res.get("extended_end", np.inf)
            out.setdefault(name, []).append(crushing(b, n0) if ok else None)
    return out


PER_SEED_KEYS = ("status", "strength", "first_break", "breaks", "originals_broken",
                 "breaks_per_original", "fragment_breaks", "max_generation", "D_bed", "D_frag",
                 "r2_frag", "n_sizes", "span", "power_law", "at_wall", "at_wall_discs",
                 "force_23k", "peak", "fines_share", "area_error")


def per_seed(results: list[dict], plan: Plan) -> list:
    """One row per seed and branch: the 23K measures, then the same crushing measures at
    the extended end (prefix ext_; empty where the run stopped before it)."""
    rows = []
    ext = measured_extended(results)
    m = measured(results, plan)
    ext_keys = ("cycle", "breaks", "originals_broken", "fragment_breaks", "max_generation",
                "D_frag", "r2_frag", "n_sizes", "power_law")
    for k, res in enumerate(results):
        for name in NAMES:
            x, e = m[name][k], ext[name][k]
            row = {"seed": res["seed"], "branch": name, **{c: x[c] for c in PER_SEED_KEYS}}
            row.update({f"ext_{c}": ("" if e is None else e[c]) for c in ext_keys})
            rows.append(row)
    return rows


# --------------------------------------------------------------- the table
def pattern(m: dict | None) -> str:
    """"graded" (breaks mostly of original discs), "repeated" (at least REPEATED of the
    breaks hit fragments), "none" (no break), "-" (no run)."""
    if m is None:
        return "-"
    if not m["breaks"] > 0:
        return "none"
    return "repeated" if m["fragment_breaks"] >= REPEATED else "graded"


def _majority(labels: Sequence[str]) -> str:
    labels = [x for x in labels if x != "-"]
    if not labels:
        return "-"
    counts = {p: labels.count(p) for p in dict.fromkeys(labels)}
    top = max(counts, key=counts.get)
    return f"{top} ({100 * counts[top] / len(labels):.0f} % of seeds)"


def _count(n: int) -> str:
    words = ("no", "one", "two", "three", "four", "five", "six", "seven", "eight", "nine", "ten")
    return words[n] if n < len(words) else str(n)


def findings(results: list[dict], plan: Plan) -> list[Finding]:
    m = measured(results, plan)
    ext = measured_extended(results)
    end_k = f"{results[0].get('extended_end', plan.end) / 1e3:.0f}K"
    sp = common.spread
    rows: list[Finding] = []
    cal = results[0].get("calibration")
    dbm = "de Bono & McDowell 2016 (3-D sand)"

    rows.append(Finding(
        "every criterion breaks at least one disc by 23K once calibrated (seeds with breaks: "
        + ", ".join(NAMES) + ")", "-",
        ", ".join(f"{100 * common.share([x['breaks'] > 0 for x in m[n]]):.0f} %" for n in NAMES),
        "yes" if min(common.share([x["breaks"] > 0 for x in m[n]]) for n in NAMES) == 1.0
        else "no", "in every seed, for every criterion"))
    for name in NAMES:
        v = m[name]
        strength = cal.strengths[name] if cal else float("nan")
        rows.append(Finding(
            f"{LABELS[name]} (strength {strength:.3g}): breaks by 23K / original discs broken / "
            "breaks per broken original / breaks that hit fragments / deepest generation / "
            "first break", "beyond the thesis",
            f"{sp([x['breaks'] for x in v], 'count')} / "
            f"{sp([x['originals_broken'] for x in v], 'percent')} / "
            f"{sp([x['breaks_per_original'] for x in v])} / "
            f"{sp([x['fragment_breaks'] for x in v], 'percent')} / "
            f"{sp([x['max_generation'] for x in v], 'count')} / "
            f"{sp([x['first_break'] for x in v], 'cycles')}",
            _majority([pattern(x) for x in v]),
            f"graded, or repeated when >= {100 * REPEATED:.0f} % of breaks hit fragments"))
    for name in NAMES:
        v, e = m[name], [x for x in ext[name] if x is not None]
        pooled = fragment_fit(*_pooled(_finals(results, name, False)))
        text = (f"23K: D {sp([x['D_frag'] for x in v])}, R^2 {sp([x['r2_frag'] for x in v])}, "
                f"{sp([x['n_sizes'] for x in v], 'count')} sizes; pooled D "
                + (f"{pooled['D']:.2f} (R^2 {pooled['r2']:.2f})" if np.isfinite(pooled["D"])
                   else f"n/a ({pooled['n_sizes']} sizes)")
                + "; D of the whole bed "
                f"{sp([x['D_bed'] for x in v])}")
        verdict = f"23K: {common.verdict(common.share([x['power_law'] for x in v]))}"
        if e:
            text += (f". {end_k} ({len(e)} runs reached it): "
                     f"{sp([x['breaks'] for x in e], 'count')} breaks, "
                     f"{sp([x['fragment_breaks'] for x in e], 'percent')} of fragments,"
                     f" D {sp([x['D_frag'] for x in e])}, R^2 {sp([x['r2_frag'] for x in e])}")
            verdict += (f"; {end_k}: {common.verdict(common.share([x['power_law'] for x in e]))}, "
                        f"{_majority([pattern(x) for x in e])}")
        rows.append(Finding(
            f"{LABELS[name]}: fragment sizes a power law (fractal)? D = -slope of log N(>= d) "
            f"of the fragments, d <= {FIT_MAX:g}",
            f"{dbm}: only max contact force (besides octahedral shear) fractal",
            text, verdict,
            f"log-log line R^2 >= {POWER_R2}, >= {POWER_SIZES} sizes spanning >= "
            f"{POWER_SPAN:g}x, 0 < D <= 2"))
    base = m["max_normal"]
    for name in NAMES[1:]:
        v = m[name]
        pairs = [(a["at_wall"], b["at_wall"]) for a, b in zip(base, v, strict=True)
                 if np.isfinite(a["at_wall"]) and np.isfinite(b["at_wall"])]
        thesis = "max shear near walls, max normal mid-bed (5.4)" if name == "max_shear" else "-"
        rows.append(Finding(
            f"{LABELS[name]}: share of breaks at a wall, vs max normal's (share of all discs "
            "at a wall)", thesis,
            f"{sp([x['at_wall'] for x in v], 'percent')} vs "
            f"{sp([x['at_wall'] for x in base], 'percent')} "
            f"({sp([x['at_wall_discs'] for x in v], 'percent')})",
            common.verdict(common.share([b > a for a, b in pairs])) if pairs else "-",
            "more at the wall than max normal, paired by seed"))
    rows.append(Finding(
        "top-wall force at 23K: " + ", ".join(NAMES), "-",
        "; ".join(f"{sp([x['force_23k'] for x in m[n]], 'force')}" for n in NAMES), "-", "-"))
    stops = [f"{n} seed {r['seed']}: {r['extended'][n].status}" for r in results
             for n in NAMES if "extended" in r and not r["extended"][n].ok]
    rows.append(Finding(
        f"runs stopped by a detector before {end_k} (their {end_k} measures are left out; "
        "before 23K they would be listed under the table)", "-",
        "; ".join(stops) if stops else "none", "-", "-"))
    errs = [x["area_error"] for n in NAMES for x in m[n]]
    errs += [x["area_error"] for n in NAMES for x in ext[n] if x is not None]
    rows.append(Finding(
        "disc area + fines area = the bed's area (every branch and seed, 23K and "
        f"{end_k}; largest relative error)", "SPEC 7: 13/18 kept, 5/18 fines",
        f"{max(errs):.1e}; fines at 23K "
        f"{sp([x['fines_share'] for x in m['max_normal']], 'percent')} of the area under max "
        "normal",
        common.verdict(common.share([e < 1e-9 for e in errs])), "relative error < 1e-9"))
    pl = {n: common.share([x["power_law"] for x in m[n]]) for n in NAMES}
    pl_ext = {n: common.share([x["power_law"] for x in ext[n] if x is not None]) for n in NAMES}
    cf_only = [all(m[n][k]["power_law"] == (n == "contact_force") for n in NAMES)
               for k in range(len(results))]
    least_regrind = [m["contact_force"][k]["fragment_breaks"] <= min(
        (m[n][k]["fragment_breaks"] for n in NAMES if np.isfinite(m[n][k]["fragment_breaks"])),
        default=np.inf)
        for k in range(len(results)) if np.isfinite(m["contact_force"][k]["fragment_breaks"])]
    rows.append(Finding(
        "de Bono & McDowell: of the criteria only max contact force gives the observed "
        "(fractal) behaviour. Here: contact force a power law and every other criterion not",
        f"{dbm}, abstract",
        "power-law share of seeds at 23K: "
        + ", ".join(f"{n} {100 * pl[n]:.0f} %" for n in NAMES)
        + f"; at {end_k}: " + ", ".join(f"{n} {100 * pl_ext[n]:.0f} %" for n in NAMES
                                       if np.isfinite(pl_ext[n])),
        common.verdict(common.share(cf_only)),
        "per seed: contact_force passes the power-law rule and no other criterion does"))
    rows.append(Finding(
        "what does single out max contact force: it re-breaks fragments least (share of "
        f"breaks that hit fragments, lowest of the {_count(len(NAMES))} criteria)", "-",
        f"contact_force {sp([x['fragment_breaks'] for x in m['contact_force']], 'percent')} "
        f"vs max_normal {sp([x['fragment_breaks'] for x in m['max_normal']], 'percent')}",
        common.verdict(common.share(least_regrind)),
        "lowest (ties count) in the seed"))
    return rows


#: Static notes under the table.
CAVEATS = [
    "fragment sizes are discrete (each break gives R/2, R/2, R/3, R/3; discs under d = 6 never "
    "break), so a power law is judged over about one decade of sizes, from a few hundred discs",
    "de Bono & McDowell's claim quoted from their abstract (Geotechnique 66(12), 2016): with "
    "Weibull strengths and a size effect, \"only the criterion based on the maximum contact "
    "force is shown to give behaviour observed experimentally\" (fractal grading, normal "
    "compression line) besides their octahedral shear stress",
]


# --------------------------------------------------------------- figures
def figures(results: list[dict], plan: Plan, out: Path) -> list[Path]:
    """The sieve curves of every criterion (pooled over seeds, with the seeds' range) and the
    final bed of the first seed under each criterion."""
    out = Path(out)
    return [sieve_figure(results, out / "fig_criteria_fragment_sizes.png"),
            beds_figure(results[0], out / "fig_criteria_beds.png")]


def _caption(fig, text: str) -> None:
    import textwrap

    fig.text(0.01, 0.005, textwrap.fill(text, 150), ha="left", va="bottom", fontsize=8.5,
             color="0.15")


def _finals(results: Sequence[dict], name: str, extended: bool) -> list:
    """The last snapshot of one branch per seed, at 23K or at the extended end (runs that
    stopped before the extended end are left out)."""
    if not extended:
        return [res["branches"][name].last for res in results]
    return [res["extended"][name].last for res in results
            if "extended" in res and res["extended"][name].last.cycle >= res["extended_end"]]


def _pooled(snaps: Sequence) -> tuple[np.ndarray, np.ndarray]:
    """Radii and generations of several beds, pooled."""
    return (np.concatenate([s.r for s in snaps]), np.concatenate([s.generation for s in snaps]))


def _sieve_panel(ax, results: Sequence[dict], extended: bool, tag: str) -> None:
    grid = np.geomspace(1.0, 50.0, 400)
    for name in NAMES:
        finals = _finals(results, name, extended)
        if not finals:
            continue
        d, frac = measures.size_distribution(np.concatenate([f.r for f in finals]))
        per = []
        for snap in finals:
            ds, fs = measures.size_distribution(snap.r)
            k = np.searchsorted(ds, grid, side="right") - 1
            per.append(np.where(k >= 0, fs[np.clip(k, 0, None)], np.nan))
        per = np.array(per)
        with warnings.catch_warnings():  # sizes below every seed's finest disc: all NaN
            warnings.simplefilter("ignore", RuntimeWarning)
            lo, hi = np.nanmin(per, axis=0), np.nanmax(per, axis=0)
        ax.fill_between(grid, np.where(lo > 0, lo, np.nan), np.where(hi > 0, hi, np.nan),
                        step="post", color=COLOURS[name], alpha=0.10, lw=0)
        fit = fragment_fit(*_pooled(finals))
        dim = f"{fit['D']:.2f}" if np.isfinite(fit["D"]) else "n/a"
        ax.step(d, frac, where="post", color=COLOURS[name], lw=1.5,
                label=f"{LABELS[name]} (D at {tag}: {dim})")
    ax.axvline(D_ORIGINAL_MIN, color="0.4", ls=":", lw=1)
    ax.text(D_ORIGINAL_MIN * 0.96, 1.3e-4, "smallest original disc", rotation=90,
            ha="right", va="bottom", fontsize=7.5, color="0.35")
    ax.axvspan(1.0, FIT_MAX, color="0.5", alpha=0.05, lw=0)
    ax.text(FIT_MAX * 0.96, 1.3e-4, "D fitted up to here", rotation=90, ha="right",
            va="bottom", fontsize=7.5, color="0.35")
    # guides: a fractal distribution of dimension D tends to a line of slope 2 - D
    for dim, y0 in ((1.0, 2e-3), (1.5, 2e-3)):
        x = np.array([2.0, 14.0])
        ax.plot(x, y0 * (x / 2.0) ** (2.0 - dim), color="0.5", lw=0.9, ls="--")
        ax.text(14.5, y0 * 7.0 ** (2.0 - dim), f"D = {dim:g}", fontsize=7.5, color="0.4",
                va="center", ha="left")
    from matplotlib.ticker import FixedLocator, NullFormatter

    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_xlim(1.5, 50.0)
    ax.set_ylim(1e-4, 1.5)
    ticks = [2, 3, 5, 7, 10, 20, 30, 50]
    ax.xaxis.set_major_locator(FixedLocator(ticks))
    ax.set_xticklabels([str(t) for t in ticks])
    ax.xaxis.set_minor_formatter(NullFormatter())
    ax.set_xlabel("Diameter (length units)")
    ax.grid(True, which="both", color="0.9", lw=0.5)


def sieve_figure(results: Sequence[dict], path: Path) -> Path:
    """Cumulative area fraction finer than each diameter, per criterion, at 23K and at the
    extended end: all seeds pooled (line) and the range over seeds (shading)."""
    fig = plot.new_figure(12.0, 7.0)
    left = fig.add_axes([0.065, 0.31, 0.43, 0.59])
    right = fig.add_axes([0.55, 0.31, 0.43, 0.59], sharey=left)
    end = results[0]["branches"][NAMES[0]].last.cycle
    _sieve_panel(left, results, extended=False, tag=f"{end / 1e3:.0f}K")
    left.set_ylabel("Area fraction finer")
    left.set_title(f"at {end / 1e3:.0f}K cycles ({len(results)} packings)", fontsize=10)
    ext = results[0].get("extended_end")
    if ext and ext > end:
        _sieve_panel(right, results, extended=True, tag=f"{ext / 1e3:.0f}K")
        n = min(len(_finals(results, name, True)) for name in NAMES)
        right.set_title(f"at {ext / 1e3:.0f}K cycles, the end of the thesis's longest run "
                        f"(>= {n} packings per criterion)", fontsize=10)
    else:
        right.set_axis_off()
    handles, labels = left.get_legend_handles_labels()
    if ext and ext > end:
        ext_fit = {name: fragment_fit(*_pooled(_finals(results, name, True)))
                   for name in NAMES if _finals(results, name, True)}
        labels = [f"{lab[:-1]}; at {ext / 1e3:.0f}K: "
                  + (f"{ext_fit[name]['D']:.2f})" if np.isfinite(ext_fit[name]["D"]) else "n/a)")
                  if name in ext_fit else lab for lab, name in zip(labels, NAMES, strict=True)]
    fig.legend(handles, labels, loc="upper center", bbox_to_anchor=(0.5, 0.235), ncol=3,
               fontsize=8, frameon=False,
               title="failure criterion (D: fractal dimension of the fragments, all packings "
                     f"pooled: N(>= d) ~ d^-D for d <= {FIT_MAX:g})",
               title_fontsize=8)
    fig.text(0.5, 0.99, "Fragment size distribution by failure criterion", ha="center",
             va="top", fontsize=11)
    _caption(fig, "Beyond the thesis: cumulative area fraction of the discs finer than each "
             "diameter after crushing the same consolidated beds under each failure criterion "
             "of SPEC 6 (hertz, contact force and Weibull strengths calibrated to fail the same "
             "share of discs as max normal at 3.0e7, on separate calibration packings). "
             "Lines: all packings pooled; shading: range over packings; dashed: the slope 2 - D "
             "that a fractal grading of dimension D tends to. D in the legend: slope of the "
             "fragments' cumulative number, N(>= d) ~ d^-D, over the grey band. The 5/18 of "
             "each broken disc lost to fines is not counted.")
    return plot.save(fig, path, tight=False)


def beds_figure(res: dict, path: Path) -> Path:
    from matplotlib.collections import EllipseCollection, LineCollection
    from matplotlib.patches import Patch

    face0, face1, face2 = plot.DISC_FACE, plot.FRAGMENT_FACE, plot.REFRAGMENT_FACE
    edge = plot.DISC_EDGE
    fig = plot.new_figure(12.0, 8.0)
    # two columns; three rows (six branches) fill the band from 0.69 down, more rows share it
    scale = min(1.0, 3 / math.ceil(len(NAMES) / 2))
    axes = [fig.add_axes([0.01 + 0.495 * (k % 2), 0.69 - 0.255 * scale * (k // 2), 0.48,
                          0.225 * scale])
            for k in range(len(NAMES))]
    for ax, name in zip(axes, NAMES, strict=True):
        b = res["branches"][name]
        s = b.last
        g = s.generation
        face = np.where(g == 0, face0, np.where(g == 1, face1, face2))
        ax.add_collection(EllipseCollection(2 * s.r, 2 * s.r, np.zeros(len(s.r)), units="xy",
                                            offsets=s.x, offset_transform=ax.transData,
                                            facecolors=face, edgecolors=edge, linewidths=0.3))
        segs = np.array([np.stack([np.asarray(p, float), np.asarray(q, float)])
                         for p, q in s.walls])
        ax.add_collection(LineCollection(segs, colors="black", linewidths=2.0))
        # the box, cropped just above the top wall (the side walls reach the starting height)
        pts = np.concatenate([segs.reshape(-1, 2), s.x - s.r[:, None], s.x + s.r[:, None]])
        lo, hi = pts.min(0) - 4, pts.max(0) + 4
        hi[1] = max(float(segs[b.top][:, 1].max()), float((s.x[:, 1] + s.r).max())) + 6
        ax.set_xlim(lo[0], hi[0])
        ax.set_ylim(lo[1], hi[1])
        ax.set_aspect("equal")
        ax.set_axis_off()
        n_orig = int((g == 0).sum())
        ax.set_title(f"{LABELS[name]}: {len(b.events)} breaks, {int((g >= 1).sum())} fragments, "
                     f"{n_orig} originals left", fontsize=9)
    fig.legend(handles=[Patch(facecolor=face0, edgecolor=edge, label="original disc"),
                        Patch(facecolor=face1, edgecolor=edge, label="fragment (generation 1)"),
                        Patch(facecolor=face2, edgecolor=edge,
                              label="fragment of a fragment (generation 2+)")],
               loc="lower center", bbox_to_anchor=(0.5, 0.09), ncol=3, fontsize=9,
               frameon=False)
    fig.text(0.5, 0.99, f"Final bed at {res['branches'][NAMES[0]].last.cycle / 1e3:.0f}K cycles "
             f"under each failure criterion (seed {res['seed']})", ha="center", va="top",
             fontsize=11)
    _caption(fig, "Beyond the thesis: the same consolidated bed (low friction, branched at 12K "
             "cycles) crushed to 23K under each failure criterion of SPEC 6; hertz, contact "
             "force and Weibull strengths calibrated to fail the same share of discs as max "
             "normal at 3.0e7 on separate calibration packings. Fragments orange, fragments of "
             "fragments dark red.")
    return plot.save(fig, path, tight=False)


# --------------------------------------------------------------- command line
def notes(results: list[dict], plan: Plan, engine: str) -> list[str]:
    """The calibration and the caveats, for the table's notes."""
    return calibration(engine).notes() + CAVEATS


if __name__ == "__main__":
    raise SystemExit("python -m crushbed.studies.all_criteria is now `crushbed study "
                     "all_criteria` (or python -m scenarios.all_criteria)")
