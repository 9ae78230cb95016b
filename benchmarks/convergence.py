"""Timestep convergence of the ball engine on the standard scene: prints a table, asserts nothing.

    python benchmarks/convergence.py              # FRAC 0.4 / 0.2 / 0.1 / 0.05, seeds 0-2
    python benchmarks/convergence.py --smoke      # FRAC 0.4 / 0.2, seed 0, to 2,000 cycles
    python benchmarks/convergence.py --seeds 0 1 --fracs 0.2 0.05 --frictions 1.0
    python benchmarks/convergence.py --set engine.ball.implicit_dashpots=false   # BALL's dashpots

The standard scene (thesis Appendix C, SPEC 8) at friction 0.05 (the thesis's low friction) and
1.0 (its high friction, section 5.3), discs and walls alike, at each FRAC of the timestep rule
dt = FRAC * 2 * sqrt(m_min / k) (SPEC 3). Cycles are counted in the thesis's units, the cycles of
FRAC 0.2 (t = cycle * 8.187e-3): a run at FRAC f takes 0.2 / f times the cycles, with its
history samples and breakage checks 0.2 / f times as many cycles apart, so every run samples and
checks at the same times.

1. Breakage off, to 22,000 cycles: the top-wall force at 20K, 21K and 22K cycles, and the error
   against FRAC 0.05 (the reference) over the samples from 19K to 21K cycles (every 100), where
   the bed has jammed (near 18.4K) but would not yet have broken, in decades (0.02 decades is
   5 %): "max", the largest |log10(F / F_ref)|, and "mean", its mean over the 21 samples.
   The row "twin" is the reference again with one disc placed 1e-9 further right: how far two
   runs that differ only by rounding drift apart, the floor under any step's error (a jammed
   frictional bed is chaotic).
2. Breakage on (the scene as shipped: max normal stress, every 250 cycles), to 23,000 cycles:
   the cycle of the first break and the disc count at 23K.
3. Cost: wall-clock seconds of each run (Simulation.run, this process, kernel compiled first).

Each row is one seed; the lines marked "max" give the largest error over the seeds. A run that
a detector stops is printed with the cycle it stopped at and why. The engine's warnings (e.g.
"use engine.ball.substeps = N") are printed below the table once each.
"""

from __future__ import annotations

import argparse
import json
import math
import time

import numpy as np

from crushbed.errors import SimulationError
from crushbed.scenes.scene import load_scene
from crushbed.sim.simulation import Simulation

FRACS = (0.4, 0.2, 0.1, 0.05)
FRICTIONS = (0.05, 1.0)
FORCE_AT = (20000, 21000, 22000)
WINDOW = (19000, 21000)
END_OFF, END_ON = 22000, 23000


#: extra scene overrides for every run (--set)
EXTRA: dict = {}


def scene(friction: float, frac: float, seed: int, breakage: bool):
    """The standard scene at `friction` and `frac`, its intervals scaled to FRAC 0.2's times."""
    scale = 0.2 / frac
    over = {**EXTRA, "scene.seed": seed, "timestep.frac": frac,
            "materials.disc.friction": friction, "materials.wall.friction": friction,
            "scene.sample_interval": round(100 * scale),
            "breakage.interval": round(250 * scale), "breakage.enabled": breakage}
    return load_scene("standard", over), scale


def run(friction: float, frac: float, seed: int, breakage: bool, end: int,
        nudge: float = 0.0) -> dict:
    """One run to `end` FRAC-0.2 cycles, the first disc moved `nudge` along x; its history on
    FRAC-0.2 cycles, cost, stop, warnings."""
    sc, scale = scene(friction, frac, seed, breakage)
    sc.bed.x[0, 0] += nudge
    sim = Simulation(sc)
    stop = ""
    t = time.perf_counter()
    try:
        sim.run(round(end * scale))
    except SimulationError as exc:
        stop = f"stopped at {sim.cycle / scale:.0f} ({exc.kind})"
    seconds = time.perf_counter() - t
    h = sim.history()
    ev = sim.events
    first = min(e["cycle"] for e in ev) / scale if ev else math.nan
    return {"cycle": np.asarray(h["cycle"]) / scale, "force": np.asarray(h["top_force"]),
            "n": np.asarray(h["n_discs"]), "first_break": first, "seconds": seconds,
            "stop": stop, "warnings": list(sim.engine.warnings)}


def at(r: dict, cycle: float, key: str = "force") -> float:
    k = np.flatnonzero(np.isclose(r["cycle"], cycle))
    return float(r[key][k[0]]) if len(k) else math.nan


def window_error(r: dict, ref: dict, window=WINDOW) -> tuple[float, float]:
    """max and mean of |log10(F / F_ref)| over the samples of `window` (FRAC-0.2 cycles),
    decades."""
    errs = []
    for c in np.arange(window[0], window[1] + 1, 100):
        f, fr = at(r, c), at(ref, c)
        errs.append(abs(math.log10(f / fr)) if f > 0 and fr > 0 else math.inf)
    return (max(errs), sum(errs) / len(errs)) if errs else (math.nan, math.nan)


def fmt(v: float, spec: str = ".3g") -> str:
    return "-" if v is None or (isinstance(v, float) and math.isnan(v)) else format(v, spec)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--smoke", action="store_true",
                    help="FRAC 0.4 and 0.2, seed 0, to 2,000 cycles (a check that it runs)")
    ap.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2])
    ap.add_argument("--fracs", type=float, nargs="+", default=list(FRACS),
                    help="the smallest is the reference")
    ap.add_argument("--frictions", type=float, nargs="+", default=list(FRICTIONS))
    ap.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                    help="a scene override for every run (a JSON value, else a string)")
    args = ap.parse_args(argv)
    for item in args.set:
        key, _, value = item.partition("=")
        try:
            EXTRA[key] = json.loads(value)
        except json.JSONDecodeError:
            EXTRA[key] = value
    fracs = sorted(args.fracs, reverse=True)
    seeds, force_at, window = args.seeds, FORCE_AT, WINDOW
    end_off, end_on = END_OFF, END_ON
    if args.smoke:
        fracs, seeds = [0.4, 0.2], [0]
        force_at, window, end_off, end_on = (1500, 2000), (1500, 2000), 2000, 2000
    ref_frac = fracs[-1]
    # load the compiled kernel before anything is timed
    Simulation(load_scene("standard", {"breakage.enabled": False})).run(10)
    warned: list[str] = []
    if EXTRA:
        print(f"overrides: {EXTRA}")
    print(f"ball engine, standard scene; cycles are FRAC 0.2's (t = cycle x 8.187e-3); "
          f"reference FRAC {ref_frac:g}; error = max and mean |log10(F / F_ref)| over "
          f"{window[0] / 1000:g}K-{window[1] / 1000:g}K cycles, decades")
    for mu in args.frictions:
        off = {(f, s): run(mu, f, s, False, end_off) for f in fracs for s in seeds}
        twin = {s: run(mu, ref_frac, s, False, end_off, nudge=1e-9) for s in seeds}
        on = {(f, s): run(mu, f, s, True, end_on) for f in fracs for s in seeds}
        for r in list(off.values()) + list(on.values()):
            warned += [w for w in r["warnings"] if w not in warned]
        print(f"\nfriction {mu:g}")
        head = " ".join(f"{f'F({c / 1000:g}K)':>9}" for c in force_at)
        print(f"  {'FRAC':>5} {'seed':>4} {head} {'max':>6} {'mean':>6} {'s':>6} | "
              f"{'1st break':>9} {f'n({end_on / 1000:g}K)':>7} {'s':>6}  notes")
        rows = [(f, s, off[(f, s)], on[(f, s)]) for f in fracs for s in seeds]
        rows += [("twin", s, twin[s], None) for s in seeds]
        for f, s, a, b in rows:
            err = window_error(a, off[(ref_frac, s)], window)
            forces = " ".join(f"{fmt(at(a, c)):>9}" for c in force_at)
            notes = "; ".join(x for x in (a["stop"] and f"off: {a['stop']}",
                                          b and b["stop"] and f"on: {b['stop']}") if x)
            tail = (f"{fmt(b['first_break'], '.0f'):>9} {fmt(at(b, end_on, 'n'), '.0f'):>7} "
                    f"{b['seconds']:>6.2f}" if b else f"{'':>24}")
            label = f if isinstance(f, str) else f"{f:g}"
            print(f"  {label:>5} {s:>4} {forces} {fmt(err[0], '.3f'):>6} "
                  f"{fmt(err[1], '.3f'):>6} {a['seconds']:>6.2f} | {tail}  {notes}".rstrip())
            if len(seeds) > 1 and s == seeds[-1]:
                errs = [window_error(off[(f, q)] if f != "twin" else twin[q],
                                     off[(ref_frac, q)], window) for q in seeds]
                print(f"  {label:>5} {'max':>4} {'':>{10 * len(force_at) - 1}} "
                      f"{fmt(max(e[0] for e in errs), '.3f'):>6} "
                      f"{fmt(max(e[1] for e in errs), '.3f'):>6}")
    if warned:
        print("\nengine warnings:")
        for w in warned:
            print(f"  {w}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
