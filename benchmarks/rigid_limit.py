"""The rigid limit, measured (issue 12 item 1): the ball engine with its contacts stiffened
x1 ... x1000 against pymunk (rigid) on the standard scene. Prints its figures, asserts nothing
(tests/test_rigid_limit.py holds a bound on a small scene); docs/compare.md#the-rigid-limit
reads them.

    python benchmarks/rigid_limit.py --out docs/compare    # seeds 0-2: about 11 minutes here
    python benchmarks/rigid_limit.py --smoke --out /tmp/rl # one seed, kn x1 and x10: 30 s
    python benchmarks/rigid_limit.py --cache /tmp/rl.pkl   # keep the runs; re-plot from them
    python benchmarks/rigid_limit.py --law hertz_mindlin --out docs/compare  # ball on Hertz

Writes rigid_limit.png (force error and cost against kn), rigid_limit_force.png (the force
curves) and rigid_limit.csv (every row printed) into --out.

Every run covers the same simulated time, the standard scene's 23,000 cycles of its own step
dt0 = 8.187e-3 (188.3 time units, the driver or the wall 94 units down). The ball engine's step
follows the stiffness (dt = FRAC 2 sqrt(m_min / k)), so at kn x f it takes 23,000 sqrt(f)
cycles, with the samples and the breakage checks at the same times (intervals x sqrt(f)).
pymunk's step is pinned at dt0 (`timestep.dt`, its default cycle length), so that the rigid
engine's run is the same at every kn: its contacts have no stiffness, and kn enters it only
through the step the FRAC rule would give and its wall-force detector's bound (checked: the
force history at kn x1000 is identical to kn x1's).

Scaled: kn and ks of both materials (disc and wall), 1.5e9 x f. Loadings: the spring platen
(`platen.mode = "spring"`, stiffness 1e9, and without breakage 1e10 and 1e11: --platens), both
engines; the kinematic wall (the thesis's), ball only (pymunk's jammed rigid bed on a kinematic
wall gives the solver's force, docs/loading-modes.md). The main platen's runs with breakage and
without. Variants: pymunk at 100 iterations (300 at the stiffest platen), ball at the stiffest
kn at half its step (the chaos floor: the same physics, another trajectory).

Measured, per configuration (means over seeds unless said):
- force error (spring, no breakage): RMS over time of log10(F / F_ref), decades, F the geometric
  mean over seeds of the top force at each time (the driver's travel is 0.5 t), where
  F_ref > 3 K (the loaded phase: the spring stretched 3), against pymunk, pymunk at 100
  iterations and the stiffest ball; "early": where F_ref > 1e8 before the earlier mean first
  break (compare.py's window), against pymunk.
- kinematic: the force grows with kn (the jammed bed is compressed by the wall's travel, so
  F ~ kn x overlap) and has no rigid limit; F / kn (a length) is compared instead.
- jam (the time after which F stays > 1e8), first break (time), discs at the end (with
  breakage); cost: wall-clock seconds of Simulation.run, median over seeds (all runs in one
  process, one after the other).
"""

from __future__ import annotations

import argparse
import csv
import math
import pickle
import time
import warnings
from pathlib import Path

import numpy as np

from crushbed.analysis.compare import at_the_same_times, whole_stretches
from crushbed.errors import SimulationError
from crushbed.scenes.scene import load_scene
from crushbed.sim.simulation import Simulation

K0 = 1.5e9  # the standard scene's kn = ks
#: --law hertz_mindlin: Young's modulus of discs and walls at kn x1 (2.2e8: the linear law's
#: FRAC step on the standard scene, docs/contact-laws.md), scaled as kn is
YOUNG0 = 2.2e8
#: the ball engine's contact law (--law); pymunk has none (it refuses Hertz-Mindlin)
LAW = {"name": "linear"}
FACTORS = (1, 10, 100, 1000)
FLOOR = 1e8  # the loaded phase starts where the force stays above this
LOADED = 3.0  # spring platen: compared where F_ref > LOADED x K (the spring stretched that far)


def overrides(engine: str, factor: float, mode: str, seed: int, breakage: bool,
              platen_k: float, extra: dict | None = None) -> dict:
    k = K0 * factor
    o = {"scene.seed": seed, "scene.engine": engine, "platen.mode": mode,
         "platen.stiffness": platen_k, "breakage.enabled": breakage,
         "materials.disc.kn": k, "materials.disc.ks": k,
         "materials.wall.kn": k, "materials.wall.ks": k}
    if engine == "ball" and LAW["name"] == "hertz_mindlin":
        o.update({"scene.contact_law": "hertz_mindlin", "materials.disc.young": YOUNG0 * factor,
                  "materials.wall.young": YOUNG0 * factor})
    return {**o, **(extra or {})}


def run(engine: str, factor: float, mode: str, seed: int, breakage: bool,
        platen_k: float = 1e9, end_time: float | None = None, extra: dict | None = None) -> dict:
    """One run to `end_time` (simulated; default the standard scene's 23,000 cycles of dt0),
    the sample and breakage intervals kept at the standard scene's times."""
    base = load_scene("standard")
    dt0 = Simulation(base).engine.dt
    end_time = end_time if end_time is not None else base.cycles * dt0
    o = overrides(engine, factor, mode, seed, breakage, platen_k, extra)
    if engine == "pymunk" and "timestep.dt" not in o:
        o["timestep.dt"] = dt0
    sim = at_the_same_times("standard", o, dt0)
    dt = sim.engine.dt
    n = whole_stretches(end_time, sim)
    status = "completed"
    t0 = time.perf_counter()
    try:
        sim.run(n)
    except SimulationError as exc:
        status = f"{exc.kind} at t = {sim.time:.1f}"
    seconds = time.perf_counter() - t0
    h = sim.history()
    t = np.asarray(h["time"], float)
    nd = np.asarray(h["n_discs"], float)
    first = float(sim.events[0]["cycle"] * dt) if sim.events else math.nan
    return {"engine": engine, "factor": factor, "mode": mode, "seed": seed,
            "breakage": breakage, "platen_k": platen_k, "status": status, "t": t,
            "force": np.asarray(h["top_force"], float), "n_discs": nd,
            "wall_y": np.asarray(h["top_wall_y"], float), "first_break": first,
            "seconds": seconds, "cycles": sim.cycle, "dt": dt, "sim_time": float(sim.time),
            "warnings": list(getattr(sim.engine, "warnings", []))}


# ----------------------------------------------------------------------------- statistics
def mean_log_curve(runs: list[dict], grid: np.ndarray, key: str = "force",
                   scale: float = 1.0, lo: float = FLOOR / 10) -> np.ndarray:
    """log10 of the geometric mean over runs of max(`key`, lo) / scale at the times of `grid`.
    A force that drops to 0 for a sample (a platen that lifts off a rearranging bed) counts as
    `lo`, a tenth of the loaded phase's floor, not as log10(0)."""
    cs = [np.interp(grid, r["t"], np.log10(np.maximum(r[key], lo) / scale),
                    left=np.nan, right=np.nan) for r in runs]
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)  # all-NaN columns past a run's end
        return np.nanmean(np.array(cs), axis=0)


def log_error(runs: list[dict], ref: list[dict], grid: np.ndarray, scale: float = 1.0,
              ref_scale: float = 1.0, floor: float = FLOOR, until: float = math.inf) -> float:
    """RMS over `grid` of log10(F / F_ref) (geometric means over seeds) where F_ref > floor and
    the time is before `until`."""
    a = mean_log_curve(runs, grid, scale=scale)
    b = mean_log_curve(ref, grid, scale=ref_scale)
    sel = (np.isfinite(a) & np.isfinite(b) & (grid < until)
           & (b + math.log10(ref_scale) >= math.log10(floor)))
    return float(np.sqrt(np.mean((a[sel] - b[sel]) ** 2))) if sel.any() else math.nan


def jam_time(r: dict, floor: float = FLOOR) -> float:
    """The time after which the top force stays above `floor`."""
    below = np.flatnonzero(r["force"] < floor)
    if not len(below):
        return float(r["t"][0])
    if below[-1] + 1 >= len(r["t"]):
        return math.nan
    return float(r["t"][below[-1] + 1])


def nanmean(xs) -> float:
    xs = [x for x in xs if np.isfinite(x)]
    return float(np.mean(xs)) if xs else math.nan


# ----------------------------------------------------------------------------- the sweep
#: pymunk and ball variants beyond the defaults: scene overrides
VARIANTS = {
    "": {},
    "it100": {"engine.pymunk.iterations": 100},  # pymunk's solver tolerance: 10x the passes
    "it300": {"engine.pymunk.iterations": 300},  # (the stiffest platen only)
    "sub2": {"engine.ball.substeps": 2},  # the same ball run at half the step: the chaos floor
}


class Sweep:
    """The runs, keyed (engine, factor, mode, breakage, platen stiffness, variant), each a list
    over seeds, run on first use and timed one after the other in this process."""

    def __init__(self, seeds: list[int], end: float) -> None:
        self.seeds, self.end, self.runs = seeds, end, {}

    def __call__(self, engine, factor, mode="spring", breakage=False, platen_k=1e9,
                 variant="") -> list[dict]:
        key = (engine, factor, mode, breakage, platen_k, variant)
        if key not in self.runs:
            rs = [run(engine, factor, mode, s, breakage, platen_k, self.end, VARIANTS[variant])
                  for s in self.seeds]
            self.runs[key] = rs
            tag = f" {variant}" if variant else ""
            times = ", ".join(f"{r['seconds']:.2f}" for r in rs)
            print(f"  {engine + tag:12} kn x{factor:<5g} {mode:9} breakage={breakage!s:5} "
                  f"platen {platen_k:.0e}: {_cost(rs):7.2f} s median "
                  f"({times}); "
                  f"{', '.join(sorted({r['status'] for r in rs}))}", flush=True)
        return self.runs[key]


def _cost(rs: list[dict]) -> float:
    return float(np.median([r["seconds"] for r in rs]))


def _f_end(rs: list[dict]) -> float:
    return 10 ** nanmean([math.log10(max(r["force"][-1], 1.0)) for r in rs])


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, default=3)
    ap.add_argument("--out", type=Path, default=Path("docs/compare"))
    ap.add_argument("--smoke", action="store_true",
                    help="a tiny size: one seed, kn x1 and x10, the platen at 1e9 only")
    ap.add_argument("--cache", type=Path, default=None,
                    help="keep the runs in this pickle and reuse those already there (to "
                         "re-make the table and charts without re-running)")
    ap.add_argument("--factors", type=float, nargs="+", default=None,
                    help=f"kn multipliers (default {' '.join(map(str, FACTORS))})")
    ap.add_argument("--law", choices=("linear", "hertz_mindlin"), default="linear",
                    help="the ball engine's contact law (hertz_mindlin: E = 2.2e8 scaled as kn; "
                         "writes rigid_limit_hertz_mindlin*)")
    ap.add_argument("--platens", type=float, nargs="+", default=None,
                    help="platen spring stiffnesses; the first is the main sweep's, the others "
                         "are run without breakage (default 1e9 1e10 1e11)")
    args = ap.parse_args()
    LAW["name"] = args.law
    stem = "rigid_limit" if args.law == "linear" else f"rigid_limit_{args.law}"
    factors = tuple(args.factors or ((1, 10) if args.smoke else FACTORS))
    platens = args.platens or ([1e9] if args.smoke else [1e9, 1e10, 1e11])
    seeds = list(range(1 if args.smoke else args.seeds))
    base = load_scene("standard")
    dt0 = Simulation(base).engine.dt
    end = base.cycles * dt0
    for eng in ("ball", "pymunk"):  # compile and load before timing
        Simulation(load_scene("standard", overrides(eng, 1, "kinematic", 0, False, 1e9))).run(200)
    sw = Sweep(seeds, end)
    if args.cache and args.cache.exists():
        saved = pickle.loads(args.cache.read_bytes())
        if (saved["seeds"], saved["end"], saved.get("law", "linear")) == (seeds, end, args.law):
            sw.runs = saved["runs"]
    k0, top = platens[0], factors[-1]
    print(f"seeds {seeds}, to t = {end:.1f} (driver travel {0.5 * end:.1f}); kn x {factors}; "
          f"platens {platens}")
    for breakage in (False, True):
        sw("pymunk", 1, "spring", breakage, k0)
        for f in factors:
            sw("ball", f, "spring", breakage, k0)
            sw("ball", f, "kinematic", breakage, k0)
    sw("pymunk", top, "spring", False, k0)  # kn does not enter pymunk (step pinned)
    sw("pymunk", 1, "spring", False, k0, "it100")
    sw("ball", top, "spring", False, k0, "sub2")
    for pk in platens[1:]:
        # pymunk at the stiffest kn: its wall-force detector's bound is sum(kn R) of the
        # wall's contacts, which a 1e10-1e11 platen passes at kn x1; nothing else changes
        sw("pymunk", top, "spring", False, pk)
        sw("pymunk", top, "spring", False, pk, "it100")
        for f in factors:
            sw("ball", f, "spring", False, pk)
    if len(platens) > 1:
        sw("pymunk", top, "spring", False, platens[-1], "it300")
    if args.cache:
        args.cache.write_bytes(pickle.dumps({"seeds": seeds, "end": end, "law": args.law,
                                             "runs": sw.runs}))
    grid = np.linspace(0.0, end, 800)
    rows = report(sw, factors, platens, grid)
    charts(sw, factors, platens, grid, args.out, rows, stem)
    write_csv(rows, platens[0], args.out / f"{stem}.csv")


def report(sw: Sweep, factors, platens, grid) -> dict:
    top, k0 = factors[-1], platens[0]
    out: dict = {"main": [], "kinematic": [], "platens": {}}
    pm, pm_b = sw("pymunk", 1, "spring", False, k0), sw("pymunk", 1, "spring", True, k0)
    pmi = sw("pymunk", 1, "spring", False, k0, "it100")
    stiff = sw("ball", top, "spring", False, k0)
    loaded = LOADED * k0

    def fb(rb):
        return nanmean([r["first_break"] for r in rb]) if rb else math.nan

    fb_pm = fb(pm_b)
    print(f"\n== spring platen K = {k0:.0e}. Force errors (no breakage), RMS over time of "
          f"log10(F / F_ref), decades: 'loaded' where F_ref > {loaded:.0e} (the spring stretched "
          f"{LOADED:g}) to the end, against pymunk, pymunk at 100 iterations and ball x{top:g}; "
          f"'early' compare.py's: where F_ref > {FLOOR:.0e} before the earlier mean first "
          "break, against pymunk. jam: F > 1e8 from (time). With breakage: first break (time, "
          "mean of the seeds that broke), discs at the end. Cost: median s per run, without | "
          "with breakage. F: geometric mean at the end, without | with breakage")
    print(f"{'':14} {'cost':>5} {'cost b':>6} {'vs pm':>6} {'vs it100':>8} {'vs ball':>7} "
          f"{'early':>6} {'jam':>6} {'1st brk':>11} {'discs':>6} {'F':>8} {'F b':>8}")

    def line(name, factor, rs, rb, own_fb=math.nan):
        f_b = fb(rb) if rb else own_fb
        row = {"name": name, "factor": factor, "cost": _cost(rs),
               "cost_b": _cost(rb) if rb else math.nan,
               "err_pymunk": log_error(rs, pm, grid, floor=loaded),
               "err_it100": log_error(rs, pmi, grid, floor=loaded),
               "err_ball": log_error(rs, stiff, grid, floor=loaded),
               "err_early": log_error(rs, pm, grid, until=np.nanmin([f_b, fb_pm])),
               "jam": nanmean([jam_time(r) for r in rs]),
               "first_break": fb(rb) if rb else math.nan,
               "broke": sum(np.isfinite(r["first_break"]) for r in rb) if rb else 0,
               "discs": nanmean([r["n_discs"][-1] for r in rb]) if rb else math.nan,
               "f_end": _f_end(rs), "f_end_b": _f_end(rb) if rb else math.nan}
        out["main"].append(row)
        brk = f"{row['first_break']:6.1f} ({row['broke']})" if rb else f"{'-':>11}"
        print(f"{name:14} {row['cost']:5.2f} {row['cost_b']:6.2f} {row['err_pymunk']:6.3f} "
              f"{row['err_it100']:8.3f} {row['err_ball']:7.3f} {row['err_early']:6.3f} "
              f"{row['jam']:6.1f} {brk} {row['discs']:6.1f} {row['f_end']:8.2e} "
              f"{row['f_end_b']:8.2e}")

    for f in factors:
        line(f"ball x{f:g}", f, sw("ball", f, "spring", False, k0),
             sw("ball", f, "spring", True, k0))
    line("pymunk", 1, pm, pm_b)
    line("pymunk it100", 1, pmi, None, fb_pm)
    line(f"ball x{top:g} h/2", top, sw("ball", top, "spring", False, k0, "sub2"), None,
         fb(sw("ball", top, "spring", True, k0)))
    same = all(np.array_equal(a["force"], b["force"])
               for a, b in zip(sw("pymunk", top, "spring", False, k0), pm, strict=True))
    out["pymunk_same"] = same
    print(f"pymunk at kn x{top:g}, its step pinned: force history identical to kn x1 on every "
          f"seed: {same}")
    print("first breaks per seed (time):", "; ".join(
        f"{n} {[round(r['first_break'], 1) for r in rb]}" for n, rb in
        [*((f"ball x{f:g}", sw("ball", f, "spring", True, k0)) for f in factors),
         ("pymunk", pm_b)]))

    kstiff = sw("ball", top, "kinematic", False, k0)
    print(f"\n== kinematic wall (ball). F / kn (a length) against ball x{top:g}'s, decades, where "
          "its F / kn > 1 (no breakage); jam: F > 1e8 from; first break, discs at the end "
          "(breakage); F / kn at the end (mean over seeds); F at the end with breakage; cost")
    for f in factors:
        rs, rb = sw("ball", f, "kinematic", False, k0), sw("ball", f, "kinematic", True, k0)
        row = {"factor": f, "cost": _cost(rs), "cost_b": _cost(rb),
               "err_ball": log_error(rs, kstiff, grid, scale=K0 * f, ref_scale=K0 * top,
                                     floor=K0 * top),
               "jam": nanmean([jam_time(r) for r in rs]), "first_break": fb(rb),
               "discs": nanmean([r["n_discs"][-1] for r in rb]),
               "f_kn_end": nanmean([r["force"][-1] / (K0 * f) for r in rs]),
               "f_end_b": _f_end(rb), "status": sorted({r["status"] for r in rs + rb})}
        out["kinematic"].append(row)
        print(f"  ball x{f:<5g} cost {row['cost']:5.2f} | {row['cost_b']:5.2f}  F/kn err "
              f"{row['err_ball']:6.3f}  jam {row['jam']:6.1f}  first break "
              f"{row['first_break']:6.1f}  discs {row['discs']:6.1f}  F/kn end "
              f"{row['f_kn_end']:6.3f}  F end b {row['f_end_b']:.2e}  {row['status']}")

    for pk in platens[1:]:
        pmk, pmki = (sw("pymunk", top, "spring", False, pk, v) for v in ("", "it100"))
        sk = sw("ball", top, "spring", False, pk)
        rows = []
        print(f"\n== spring platen K = {pk:.0e}, no breakage: loaded (F_ref > {LOADED * pk:.0e}) "
              f"error against pymunk | pymunk 100 iterations | ball x{top:g}; F at the end; cost")
        more = [("pymunk it300", sw.runs[key])] if (key := ("pymunk", top, "spring", False, pk,
                                                             "it300")) in sw.runs else []
        for name, rs in [*((f"ball x{f:g}", sw("ball", f, "spring", False, pk)) for f in factors),
                         ("pymunk", pmk), ("pymunk it100", pmki), *more]:
            row = {"name": name, "err_pymunk": log_error(rs, pmk, grid, floor=LOADED * pk),
                   "err_it100": log_error(rs, pmki, grid, floor=LOADED * pk),
                   "err_ball": log_error(rs, sk, grid, floor=LOADED * pk),
                   "f_end": _f_end(rs), "cost": _cost(rs),
                   "status": sorted({r["status"] for r in rs})}
            rows.append(row)
            print(f"  {name:13} {row['err_pymunk']:6.3f} | {row['err_it100']:6.3f} | "
                  f"{row['err_ball']:6.3f}  F {row['f_end']:.2e}  cost {row['cost']:.2f}  "
                  f"{row['status']}")
        # the bed as a spring in series with the platen: F = K d / (1 + K / K_bed), so the
        # bed's effective stiffness from F / F_rigid (ball at the stiffest kn taken as rigid)
        ratio = rows[len(factors)]["f_end"] / rows[len(factors) - 1]["f_end"]
        print(f"  pymunk's bed as a series spring: F / F(ball x{top:g}) = {ratio:.3f} at the end,"
              f" K_bed = K / (1 / ratio - 1) = {pk / (1 / ratio - 1):.2e}" if ratio < 1 else "")
        out["platens"][pk] = rows
    ratio = _f_end(sw("ball", factors[0], "spring", False, k0)) / _f_end(stiff)
    print(f"\nball x{factors[0]:g}'s bed as a series spring at K = {k0:.0e}: F / F(ball "
          f"x{top:g}) = {ratio:.3f} at the end, K_bed = {k0 / (1 / ratio - 1):.2e}")
    return out


def charts(sw: Sweep, factors, platens, grid, out: Path, rows: dict,
           stem: str = "rigid_limit") -> None:
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    out.mkdir(parents=True, exist_ok=True)
    top, k0 = factors[-1], platens[0]
    blues = ["#9ecae1", "#4292c6", "#08519c", "#08306b"]
    shade = dict(zip(factors, blues[-len(factors):], strict=False))
    kcol = dict(zip(platens, ["tab:blue", "tab:green", "tab:purple"], strict=False))
    main = {r["name"]: r for r in rows["main"]}
    ball = [main[f"ball x{f:g}"] for f in factors]
    kn = np.array([K0 * f for f in factors])

    # 1. force error and cost against kn
    xlabel = "contact stiffness kn = ks, discs and walls (log)" if LAW["name"] == "linear" \
        else f"pymunk's kn = ks; ball: E = {YOUNG0:.1e} x kn / {K0:.1e} (log)"
    fig = Figure(figsize=(16, 5.2), dpi=100)
    FigureCanvasAgg(fig)
    ax1, ax2, ax3 = (fig.add_subplot(1, 3, i) for i in (1, 2, 3))
    ax1.plot(kn, [r["err_pymunk"] for r in ball], "o-", color="tab:blue", label="ball vs pymunk")
    ax1.plot(kn, [r["err_it100"] for r in ball], "^-", color="tab:cyan",
             label="ball vs pymunk 100 iterations")
    ax1.plot(kn[:-1], [r["err_ball"] for r in ball[:-1]], "s--", color="tab:blue", mfc="white",
             label=f"ball vs ball kn x{top:g}")
    ax1.axhline(main["pymunk"]["err_ball"], color="tab:orange", lw=2,
                label=f"pymunk vs ball kn x{top:g}")
    ax1.axhline(main["pymunk it100"]["err_ball"], color="tab:red", ls=":", lw=2,
                label=f"pymunk 100 iterations vs ball kn x{top:g}")
    ax1.axhline(main[f"ball x{top:g} h/2"]["err_ball"], color="0.5", ls="-.",
                label=f"ball kn x{top:g} at half its step vs itself (chaos)")
    ax1.set_title(f"spring platen K = {k0:.0e}: loaded phase (F > {LOADED * k0:.0e})",
                  fontsize=10)
    ax2.set_title(f"stiffer platens: loaded phase (F > {LOADED:g} K), vs ball kn x{top:g}",
                  fontsize=10)
    for pk in platens:
        pr = ({f"ball x{f:g}": {"err_ball": main[f"ball x{f:g}"]["err_ball"]} for f in factors}
              | {"pymunk": main["pymunk"], "pymunk it100": main["pymunk it100"]}) if pk == k0 \
            else {r["name"]: r for r in rows["platens"][pk]}
        c = kcol[pk]
        ax2.plot(kn[:-1], [pr[f"ball x{f:g}"]["err_ball"] for f in factors[:-1]], "s--",
                 color=c, mfc="white", label=f"ball, K = {pk:.0e}")
        ax2.axhline(pr["pymunk"]["err_ball"], color=c, lw=2.5, alpha=0.5,
                    label=f"pymunk, K = {pk:.0e}")
        ax2.axhline(pr["pymunk it100"]["err_ball"], color=c, ls=":", lw=2,
                    label=f"pymunk 100 iterations, K = {pk:.0e}")
    for ax in (ax1, ax2):
        ax.set_xscale("log")
        ax.set_yscale("log")
        ax.set_xlabel(xlabel)
        ax.set_ylabel("force error: RMS log10(F / F_ref), decades (log)")
        ax.grid(True, which="both", alpha=0.3)
        ax.legend(fontsize=7.5, loc="lower left")
    ax3.plot(kn, [r["cost"] for r in ball], "o-", color="tab:blue", label="ball, no breakage")
    ax3.plot(kn, [r["cost_b"] for r in ball], "o--", color="tab:blue", mfc="white",
             label="ball, breakage")
    ax3.axhline(main["pymunk"]["cost"], color="tab:orange", lw=2,
                label="pymunk, no breakage (any kn)")
    ax3.axhline(main["pymunk"]["cost_b"], color="tab:orange", ls="--", lw=2,
                label="pymunk, breakage")
    ax3.axhline(main["pymunk it100"]["cost"], color="tab:red", ls=":", lw=2,
                label="pymunk 100 iterations, no breakage")
    ax3.plot(kn, ball[0]["cost"] * np.sqrt(kn / kn[0]), ":", color="0.5",
             label="ball kn x1's cost x sqrt(kn / kn x1)")
    ax3.set_xscale("log")
    ax3.set_yscale("log")
    ax3.set_xlabel(xlabel)
    ax3.set_ylabel("wall-clock s per run, median over seeds (log)")
    ax3.set_title(f"cost of 188 time units, spring platen K = {k0:.0e}", fontsize=10)
    ax3.grid(True, which="both", alpha=0.3)
    ax3.legend(fontsize=7.5)
    law = "" if LAW["name"] == "linear" else (f" (ball: {LAW['name']}, E = {YOUNG0:.1e} x the "
                                              "kn factor)")
    fig.suptitle(f"The rigid limit: the standard scene, seeds {sw.seeds}, ball's contacts "
                 f"stiffened against pymunk (rigid){law}", fontsize=11)
    fig.tight_layout()
    fig.savefig(out / f"{stem}.png")
    print(f"\nwrote {out / f'{stem}.png'}")

    # 2. force curves
    panels = [("spring", False, k0), ("spring", True, k0), ("kinematic", False, k0),
              ("kinematic", True, k0)] + [("spring", False, pk) for pk in platens[1:]]
    nrow = math.ceil(len(panels) / 2)
    fig = Figure(figsize=(12, 3.9 * nrow), dpi=100)
    FigureCanvasAgg(fig)
    for i, (mode, brk, pk) in enumerate(panels):
        ax = fig.add_subplot(nrow, 2, i + 1)
        kin = mode == "kinematic"
        shown = []
        for f in factors:
            y = 10 ** mean_log_curve(sw("ball", f, mode, brk, pk), grid,
                                     scale=K0 * f if kin else 1.0)
            ax.plot(grid, y, color=shade[f], lw=1.4, label=f"ball kn x{f:g}")
            shown.append(y)
        if not kin:
            pf = 1 if pk == k0 else top
            y = 10 ** mean_log_curve(sw("pymunk", pf, mode, brk, pk), grid)
            ax.plot(grid, y, color="tab:orange", lw=1.8, ls="--", label="pymunk")
            shown.append(y)
            if not brk:
                y = 10 ** mean_log_curve(sw("pymunk", pf, mode, brk, pk, "it100"), grid)
                ax.plot(grid, y, color="tab:red", lw=1.4, ls=":", label="pymunk 100 iterations")
            if (key := ("pymunk", pf, mode, brk, pk, "it300")) in sw.runs:
                y = 10 ** mean_log_curve(sw.runs[key], grid)
                ax.plot(grid, y, color="tab:brown", lw=1.2, ls="-.", label="pymunk 300 iterations")
        ax.set_yscale("log")
        hi = np.nanmax(np.concatenate(shown))
        ax.set_ylim(hi / (1e5 if kin and brk else 1e3), 2.0 * hi)
        ax.set_xlim(140.0, grid[-1])
        ax.set_xlabel("time t (the driver's or the wall's travel is 0.5 t)")
        ax.set_ylabel("top force / kn (a length)" if kin else "top force")
        what = f"spring platen K = {pk:.0e}" if not kin else "kinematic wall: force / kn"
        ax.set_title(f"{what}, {'breakage' if brk else 'no breakage'}", fontsize=10)
        ax.grid(True, which="both", alpha=0.3)
        ax.legend(fontsize=7.5, loc="lower right")
    fig.suptitle(f"top force, geometric mean over seeds {sw.seeds}{law}", fontsize=11)
    fig.tight_layout()
    fig.savefig(out / f"{stem}_force.png")
    print(f"wrote {out / f'{stem}_force.png'}")


def write_csv(rows: dict, k0: float, path: Path) -> None:
    """Every row of the report in one table (columns a row does not have are empty)."""
    flat = [{"table": f"spring K={k0:.0e}", **r} for r in rows["main"]]
    flat += [{"table": f"kinematic (F/kn), K={k0:.0e} unused", **r} for r in rows["kinematic"]]
    for pk, items in rows["platens"].items():
        flat += [{"table": f"spring K={pk:.0e}", **r} for r in items]
    cols = list(dict.fromkeys(k for r in flat for k in r))
    with open(path, "w", newline="") as f:
        w = csv.DictWriter(f, cols)
        w.writeheader()
        for r in flat:
            w.writerow({k: (f"{v:.6g}" if isinstance(v, float) else v) for k, v in r.items()})
    print(f"wrote {path}")


if __name__ == "__main__":
    main()
