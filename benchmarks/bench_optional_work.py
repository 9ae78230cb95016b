"""What the optional work costs, against the defaults. Prints its figures, asserts nothing.

    python benchmarks/bench_optional_work.py           # 3 repeats; seeds 0-4 (ball), 0-2 (pymunk)
    python benchmarks/bench_optional_work.py --quick   # 1 repeat; seeds 0-1

Scenes: the standard scene (ball engine, kinematic top wall, as shipped) and, for pymunk, the
standard scene with `platen.mode = "spring"` (the loading docs/engines.md recommends for pymunk; the
scene's own `cycles_per_step = 2` is kept, so one pymunk step covers 2 cycles).

A. The loaded phase, 19,000 -> 23,000 cycles, from a checkpoint at 19,000 cycles (seed 0, no
   disc has broken yet), Simulation.run in every case. Extra work is put in two ways:
   - "drive": engine.step is replaced by a loop of one-cycle steps (ball) or one-step (pymunk:
     2-cycle) calls, with the extra work after each; the driving alone is timed too, since a
     per-cycle engine call has its own cost (ball: the kernel call; pymunk: the engine's
     checks after each call, which read the arbiters);
   - "in step" (pymunk): the Space's step is wrapped, so the extra read comes after every pymunk
     step and everything else is exactly the default.
   The extra work: contact records (engine.contacts()), pymunk impulses (the arbiters, or
   engine.wall_forces()), and stress (crushbed.physics.stress.plane_sweep + love_weber on all
   discs).
   The default reads contacts only at breakage checks (every 250 cycles) and wall forces after
   each stretch the run loop asks for (samples every 100 cycles, checks).
B. The per-call costs at 23,000 cycles, what the default reads in the stretch, and so the share
   of the default's own bookkeeping; B2, where a default 23,000-cycle run (seed 0) spends its
   time (the run loop's calls wrapped with timers), and at how many breakage checks any disc
   could fail at all (sum |F| / R >= strength bounds |S11MAX| from above, so below it the
   plane sweep cannot find a failure), and the default run with that bound tested before the
   sweep (failure.evaluate patched in this process only).
C. Rotation (ball, engine option rotation true vs false) over full 23,000-cycle runs: cost and
   what it does to the results (top force at 23K, peak, first break, discs at 23K), per seed;
   and the kernel's cost of the spins alone, engine.step(200) from one restored state (the full
   runs take different paths, so their times differ for other reasons too).
D. The breakage check interval, 250 (STRESS 249, the scene's) vs 50 cycles, full runs, both
   engines: cost and what it does to the results.

Times are medians of the repeats, variants interleaved within each repeat. Every figure comes
from this process; the compiled ball kernel is loaded first.
"""

from __future__ import annotations

import argparse
import math
import statistics
import tempfile
import time
from pathlib import Path

import numpy as np

from crushbed.physics import failure, stress
from crushbed.scenes.scene import load_scene
from crushbed.sim.simulation import Simulation
from crushbed.sim.updaters import Breakage

SCENES = {"ball": {}, "pymunk": {"scene.engine": "pymunk", "platen.mode": "spring"}}
START, END = 19000, 23000
CKPT: dict[str, Path] = {}


# ------------------------------------------------------------------------------ extra work
def _nothing(engine) -> None:
    return None


def _contacts(engine) -> None:
    engine.contacts()


def _stress(engine) -> None:
    c = engine.contacts()
    d = engine.discs()
    stress.plane_sweep(c, d["r"])
    stress.love_weber(c, d["x"], d["r"])


def _fresh(read):
    """A pymunk read after a Space step: drop the engine's per-step cache before and after, so
    the read is real and the engine's own reads stay untouched."""
    def work(engine) -> None:
        engine._cache = {}
        read(engine)
        engine._cache = {}
    return work


IN_STEP = {
    "arbiters": _fresh(lambda e: e._arbiters()),
    "wall_forces": _fresh(lambda e: e.wall_forces()),
    "contacts": _fresh(lambda e: e.contacts()),
}


def drive(work):
    """Hook: advance one engine call per cycle (per pymunk step), `work(engine)` after each."""
    def hook(sim: Simulation) -> None:
        eng = sim.engine
        orig = eng.step
        unit = int(getattr(eng, "_cycles_per_step", 1))

        def step(cycles: int):
            rep = None
            for _ in range(cycles // unit):
                rep = orig(unit)
                work(eng)
            return rep

        eng.step = step
    return hook


def in_step(work):
    """Hook (pymunk): `work(engine)` after every Space.step inside the engine's own loop."""
    def hook(sim: Simulation) -> None:
        eng = sim.engine
        space_step = eng.space.step

        def step(h: float) -> None:
            space_step(h)
            work(eng)

        eng.space.step = step
    return hook


# ------------------------------------------------------------------------------ runs
def scene(engine: str, **overrides):
    return load_scene("standard", {**SCENES[engine], **overrides})


def make_checkpoints(root: Path) -> None:
    for name in SCENES:
        sim = Simulation(scene(name))
        t = time.perf_counter()
        sim.run(START)
        CKPT[name] = sim.save_checkpoint(root / f"{name}_{START}")
        print(f"  {name}: checkpoint at {START} cycles ({sim.engine.n} discs, "
              f"{sim.n_broken} broken) in {time.perf_counter() - t:.2f} s")


def stretch(engine: str, hook=None, **overrides) -> tuple[float, tuple]:
    """Seconds for the 19K -> 23K stretch, and (top force at 23K, discs at 23K)."""
    sim = Simulation.from_checkpoint(CKPT[engine], scene(engine, **overrides))
    if hook is not None:
        hook(sim)
    t = time.perf_counter()
    sim.run(END - START)
    sec = time.perf_counter() - t
    return sec, (float(sim.history()["top_force"][-1]), sim.engine.n)


def spin_cost(repeats: int = 30, cycles: int = 200) -> dict:
    """The ball kernel alone, rotation on and off, from the same state (the 19K checkpoint, no
    breakage) over `cycles` cycles, restored before each timing: median seconds and list
    rebuilds. Over short stretches both paths stay close, so this is the cost of the spins."""
    engs = {}
    for rot in (True, False):
        sc = scene("ball", **{"breakage.enabled": False, "engine.ball.rotation": rot})
        eng = Simulation.from_checkpoint(CKPT["ball"], sc).engine
        engs[rot] = (eng, eng.get_state())
    times: dict = {True: [], False: []}
    rebuilds = {}
    for _ in range(repeats):
        for rot, (eng, state) in engs.items():
            eng.set_state(state)
            t = time.perf_counter()
            rebuilds[rot] = eng.step(cycles).rebuilds
            times[rot].append(time.perf_counter() - t)
    return {rot: (statistics.median(times[rot]), rebuilds[rot]) for rot in engs}


def full_run(engine: str, seed: int, **overrides) -> tuple[float, dict]:
    sim = Simulation(scene(engine, **{"scene.seed": seed}, **overrides))
    t = time.perf_counter()
    sim.run(END)
    sec = time.perf_counter() - t
    h = sim.history()
    first = sim.events[0]["cycle"] if sim.events else math.nan
    return sec, {"top": float(h["top_force"][-1]), "peak": float(h["top_force"].max()),
                 "first": first, "discs": sim.engine.n}


def medians(jobs: dict, repeats: int) -> dict:
    """{name: (median seconds, last result)} with the jobs interleaved in each repeat."""
    times: dict = {k: [] for k in jobs}
    out: dict = {}
    for _ in range(repeats):
        for k, job in jobs.items():
            sec, res = job()
            times[k].append(sec)
            out[k] = res
    return {k: (statistics.median(times[k]), out[k]) for k in jobs}


def tm(f, n: int) -> float:
    """Median seconds per call over 5 batches of n calls."""
    per = []
    for _ in range(5):
        t = time.perf_counter()
        for _ in range(n):
            f()
        per.append((time.perf_counter() - t) / n)
    return statistics.median(per)


def tm_step(engine, cycles: int, n: int, restore: bool) -> float:
    """Median seconds per engine.step(cycles) call over 5 batches of n calls; with `restore`
    the state is put back after each batch (bit for bit on ball), so the bed stays at 23K."""
    per = []
    for _ in range(5):
        state = engine.get_state() if restore else None
        t = time.perf_counter()
        for _ in range(n):
            engine.step(cycles)
        per.append((time.perf_counter() - t) / n)
        if restore:
            engine.set_state(state)
    return statistics.median(per)


def gmean(a) -> float:
    return float(np.exp(np.mean(np.log(a))))


# ------------------------------------------------------------------------------ A
ROWS_A = [
    # (work, engine, hook, verdict when the ratio is r)
    ("default: contacts at checks only", "ball", None, None),
    ("engine called every cycle, no reads", "ball", drive(_nothing), "driving"),
    ("contact records every cycle", "ball", drive(_contacts), "contacts"),
    ("contacts + stress every cycle", "ball", drive(_stress), "stress"),
    ("default: arbiters once per stretch", "pymunk", None, None),
    ("arbiters read every step (in step)", "pymunk", in_step(IN_STEP["arbiters"]), "impulses"),
    ("wall_forces() every step (in step)", "pymunk", in_step(IN_STEP["wall_forces"]),
     "impulses"),
    ("contacts() every step (in step)", "pymunk", in_step(IN_STEP["contacts"]), "contacts"),
    ("engine called every step, no reads", "pymunk", drive(_nothing), "driving"),
    ("contact records every step (drive)", "pymunk", drive(_contacts), "contacts"),
    ("contacts + stress every step (drive)", "pymunk", drive(_stress), "stress"),
]


def verdict_a(kind: str | None, r: float, same: bool) -> str:
    extra = f"+{100 * (r - 1):.0f} %" if r < 2 else f"{r:.1f}x"
    res = "results unchanged" if same else "RESULTS DIFFER"
    if kind is None:
        return "the reference"
    if kind == "driving":
        return (f"{extra} for the engine calls alone ({res}): the run loop's one call per "
                "stretch is right")
    if kind == "contacts":
        return (f"{extra}, {res}: no output reads contacts between checks; keep them at "
                "checks only")
    if kind == "impulses":
        return (f"{extra}, {res}: samples and checks need impulses only at their cycles; keep "
                "reading them once per stretch")
    return (f"{extra}, {res}: the criterion is tested only at checks; keep stress at checks "
            "only")


def part_a(repeats: int) -> dict:
    print(f"\nA. the loaded phase, {START} -> {END} cycles from the checkpoint (seed 0); "
          f"median of {repeats}")
    jobs = {i: (lambda e=e, h=h: stretch(e, h)) for i, (_, e, h, _) in enumerate(ROWS_A)}
    res = medians(jobs, repeats)
    print(f"  {'work':<38} {'engine':<7} {'seconds':>8} {'x default':>9} {'top F 23K':>10} "
          f"{'discs':>5}  verdict")
    base: dict = {}
    rows = []
    for i, (work, eng, _, kind) in enumerate(ROWS_A):
        sec, (force, n) = res[i]
        if kind is None:
            base[eng] = (sec, force, n)
        b_sec, b_force, b_n = base[eng]
        r = sec / b_sec
        same = n == b_n and math.isclose(force, b_force, rel_tol=1e-9)
        verdict = verdict_a(kind, r, same)
        print(f"  {work:<38} {eng:<7} {sec:8.3f} {r:9.2f} {force:10.3g} {n:5d}  {verdict}")
        if kind is not None:
            rows.append((work, eng, "19-23K", sec, b_sec, verdict))
    return {eng: base[eng][0] for eng in base}, rows


# ------------------------------------------------------------------------------ B
def counted(sim: Simulation, names: list[str]) -> dict:
    counts = {k: 0 for k in names}
    for k in names:
        orig = getattr(sim.engine, k)

        def wrapper(*a, _orig=orig, _k=k, **kw):
            counts[_k] += 1
            return _orig(*a, **kw)

        setattr(sim.engine, k, wrapper)
    return counts


def part_b(stretch_seconds: dict, repeats: int) -> None:
    print(f"\nB. per-call costs at {END} cycles (median over 5 x 100 calls), the default's reads "
          f"in the {START} -> {END} stretch, and their share of it")
    for name in SCENES:
        costs_of(name, stretch_seconds[name])
    print(f"\nB2. where a default {END}-cycle run spends its time")
    for name in SCENES:
        profile_full(name)
        bound_gain(name, repeats)


def costs_of(name: str, base: float) -> None:
    sim = Simulation.from_checkpoint(CKPT[name], scene(name))
    reads = ["contacts", "wall_forces"] + (["_read_arbiters"] if name == "pymunk" else [])
    counts = counted(sim, reads)
    sim.run(END - START)
    for k in reads:  # unwrap
        delattr(sim.engine, k)
    e = sim.engine
    d = e.discs()
    c = e.contacts()
    elig = 2.0 * d["r"] >= sim.scene.breakage.min_diameter
    sub = c.select(elig[c.disc])
    n_checks = counts["contacts"]
    cost = {}
    if name == "pymunk":
        cost["_read_arbiters"] = tm(lambda: (e._cache.clear(), e._arbiters()), 100)
        e._cache = {}
        e.wall_forces()  # the arbiters and discs are read once a step and shared: time the rest
        cost["wall_forces"] = tm(e.wall_forces, 100)
        cost["contacts"] = tm(e.contacts, 100)
    else:
        cost["wall_forces"] = tm(e.wall_forces, 100)
        cost["contacts"] = tm(e.contacts, 100)
    sweep = tm(lambda: stress.plane_sweep(c, d["r"]), 100)
    sweep_elig = tm(lambda: stress.plane_sweep(sub, d["r"]), 100)
    lw = tm(lambda: stress.love_weber(c, d["x"], d["r"]), 100)
    unit = int(getattr(e, "_cycles_per_step", 1))
    if name == "pymunk":
        h = e._step_length()
        one = tm_step(e, unit, 50, False)
        per = tm_step(e, 100, 1, False) / (100 // unit)
        space = tm(lambda: e.space.step(h), 50)
        print(f"  {name}: {e.n} discs, {len(c)} contact rows; one Space.step "
              f"{1e3 * space:.3f} ms, one engine.step({unit}) call {1e3 * one:.3f} ms, "
              f"a step inside step(100) {1e3 * per:.3f} ms")
    else:
        print(f"  {name}: {e.n} discs, {len(c)} contact rows, {e.substeps} substeps a "
              f"cycle; one engine.step(1) call {1e3 * tm_step(e, 1, 100, True):.3f} ms, "
              f"a cycle inside step(250) {1e3 * tm_step(e, 250, 1, True) / 250:.3f} ms")
    total = 0.0
    for k in reads:
        ms = 1e3 * cost[k]
        total += counts[k] * cost[k]
        note = " (arbiters cached)" if name == "pymunk" and k != "_read_arbiters" else ""
        print(f"    {k.lstrip('_'):<16} {ms:8.3f} ms a call{note}, {counts[k]:4d} calls in the "
              f"default stretch = {counts[k] * ms:7.1f} ms")
    total += n_checks * sweep
    print(f"    {'plane_sweep':<16} {1e3 * sweep:8.3f} ms a call (all {e.n} discs; "
          f"{1e3 * sweep_elig:.3f} ms on the {int(elig.sum())} discs at or above "
          f"min_diameter), {n_checks} checks = {1e3 * n_checks * sweep:.1f} ms")
    print(f"    {'love_weber':<16} {1e3 * lw:8.3f} ms a call (at checks only for the discs "
          "that break)")
    print(f"    the default's reads + check sweeps: about {1e3 * total:.0f} ms of the "
          f"stretch's {base:.3f} s ({100 * total / base:.0f} %, estimated at the 23K cost)")


def profile_full(name: str) -> None:
    """Where a default 23K run (seed 0) spends its time, by wrapping the run loop's calls."""
    sim = Simulation(scene(name))
    acc: dict = {}
    calls: dict = {}
    bound = {"checks": 0, "with_candidates": 0, "candidates": 0, "discs": 0}

    def timed_method(obj, attr: str, key: str):
        orig = getattr(obj, attr)

        def wrapper(*a, **kw):
            t = time.perf_counter()
            try:
                return orig(*a, **kw)
            finally:
                acc[key] = acc.get(key, 0.0) + time.perf_counter() - t
                calls[key] = calls.get(key, 0) + 1

        setattr(obj, attr, wrapper)
        return orig

    def evaluate(contacts, x, radius, strength, settings, _orig=failure.evaluate):
        # Exact bound for max_normal: |S11| <= (|FX1| + |FX2|) / 2R <= sum |F| / R.
        f = contacts.force_on_disc()
        load = np.bincount(contacts.disc, weights=np.hypot(f[:, 0], f[:, 1]),
                           minlength=contacts.n_discs) / radius
        cand = (load >= strength) & (2.0 * radius >= settings.min_diameter)
        bound["checks"] += 1
        bound["with_candidates"] += int(cand.any())
        bound["candidates"] += int(cand.sum())
        bound["discs"] += len(radius)
        t = time.perf_counter()
        try:
            return _orig(contacts, x, radius, strength, settings)
        finally:
            acc["failure.evaluate"] = acc.get("failure.evaluate", 0.0) + time.perf_counter() - t
            calls["failure.evaluate"] = calls.get("failure.evaluate", 0) + 1

    timed_method(sim.engine, "step", "engine.step")
    timed_method(sim.engine, "contacts", "engine.contacts")
    timed_method(sim.engine, "wall_forces", "engine.wall_forces")
    for check in sim.operations.checks:
        timed_method(check, "check", "checks")
    timed_method(sim.operations.find(Breakage), "update", "breakage")
    timed_method(sim.history_writer, "write", "history")
    orig_eval = failure.evaluate
    failure.evaluate = evaluate
    try:
        t = time.perf_counter()
        sim.run(END)
        total = time.perf_counter() - t
    finally:
        failure.evaluate = orig_eval
    print(f"  {name}: {total:.3f} s for {END} cycles (seed 0, wrapped calls)")
    notes = {
        "engine.step": "the engine (pymunk: with its own checks after each call)",
        "checks": "escape, energy and wall-force checks (crushbed.sim.checks)",
        "engine.contacts": "contact records, read once at each breakage check",
        "breakage": "the breakage updater",
        "failure.evaluate": "the criterion's stress sweep, inside the breakage updater",
        "history": "history rows (wall forces, disc count)",
        "engine.wall_forces": "read once at each stop of the loop (checks, history)",
    }
    for k, why in notes.items():
        print(f"    {k:<20} {acc.get(k, 0.0):7.3f} s {100 * acc.get(k, 0.0) / total:5.1f} %  "
              f"{calls.get(k, 0):5d} calls  {why}")
    b = bound
    print(f"    checks at which some disc could reach its strength (sum |F| / R >= strength, "
          f"an exact bound on |S11MAX|): {b['with_candidates']} of {b['checks']}; discs that "
          f"could: {b['candidates']} of {b['discs']} disc-checks")


def bounded_evaluate(contacts, x, radius, strength, settings, _orig=failure.evaluate):
    """failure.evaluate that returns "nothing fails" without the sweep when no eligible disc
    can reach its strength: |S11MAX| <= sum |F| / R (max_normal; 2 sum |F| / R for max_shear).
    Exact: the same discs fail at the same checks. A sketch of a change to failure.py, used
    here only by patching this process."""
    if settings.criterion not in ("max_normal", "max_shear"):
        return _orig(contacts, x, radius, strength, settings)
    f = contacts.force_on_disc()
    load = np.bincount(contacts.disc, weights=np.hypot(f[:, 0], f[:, 1]),
                       minlength=contacts.n_discs) / radius
    if settings.criterion == "max_shear":
        load = 2.0 * load
    eligible = 2.0 * radius >= settings.min_diameter
    if np.any(eligible & (load >= strength)):
        return _orig(contacts, x, radius, strength, settings)
    n = len(radius)
    return failure.Evaluation(value=np.zeros(n), strength=np.broadcast_to(strength, (n,)).copy(),
                              fails=np.zeros(n, bool), criterion=settings.criterion,
                              eligible=eligible)


def bound_gain(name: str, repeats: int) -> None:
    """Default run vs the same run with bounded_evaluate: time and identical results."""
    def run(patched: bool):
        sim = Simulation(scene(name))
        orig = failure.evaluate
        if patched:
            failure.evaluate = bounded_evaluate
        try:
            t = time.perf_counter()
            sim.run(END)
            sec = time.perf_counter() - t
        finally:
            failure.evaluate = orig
        return sec, (float(sim.history()["top_force"][-1]), sim.engine.n,
                     [(e["cycle"], e["disc_id"]) for e in sim.events])
    res = medians({False: lambda: run(False), True: lambda: run(True)}, repeats)
    (fa, na, ea), (fb, nb, eb) = res[False][1], res[True][1]
    # pymunk is not bit for bit from run to run in one process (last digits of the forces)
    same = na == nb and ea == eb and math.isclose(fa, fb, rel_tol=1e-6)
    print(f"    with that bound tested before the sweep (failure.evaluate patched here): "
          f"{res[True][0]:.3f} s vs {res[False][0]:.3f} s (x{res[True][0] / res[False][0]:.2f}, "
          f"median of {repeats}); breaks, disc count and top force (to 1e-6) "
          f"{'identical' if same else 'DIFFERENT'}")


# ------------------------------------------------------------------------------ C, D
def variant_table(title: str, engine: str, variants: dict, seeds: list[int], repeats: int,
                  ) -> dict:
    """Time seed 0 (median of repeats, variants interleaved), results for every seed."""
    print(f"\n{title}")
    jobs = {k: (lambda ov=ov: full_run(engine, 0, **ov)) for k, ov in variants.items()}
    timed = medians(jobs, repeats)
    res = {k: {0: timed[k][1]} for k in variants}
    for s in seeds[1:]:
        for k, ov in variants.items():
            res[k][s] = full_run(engine, s, **ov)[1]
    keys = list(variants)
    print(f"  {'seed':>4} " + " ".join(f"{'top F 23K':>10} {'peak':>8} {'1st brk':>7} "
                                        f"{'discs':>5} |" for _ in keys)
          + "   (" + " | ".join(keys) + ")")
    for s in seeds:
        cells = []
        for k in keys:
            r = res[k][s]
            cells.append(f"{r['top']:10.3g} {r['peak']:8.3g} {r['first']:7.0f} "
                         f"{r['discs']:5d} |")
        print(f"  {s:>4} " + " ".join(cells))
    summary = {}
    for k in keys:
        rs = [res[k][s] for s in seeds]
        summary[k] = {
            "sec": timed[k][0],
            "top": gmean([r["top"] for r in rs]),
            "top_range": (min(r["top"] for r in rs), max(r["top"] for r in rs)),
            "first": float(np.nanmean([r["first"] for r in rs])),
            "first_range": (min(r["first"] for r in rs), max(r["first"] for r in rs)),
            "discs": float(np.mean([r["discs"] for r in rs])),
            "discs_range": (min(r["discs"] for r in rs), max(r["discs"] for r in rs)),
            "per_seed": rs,
        }
        sm = summary[k]
        print(f"  {k:<28} seed 0 time {sm['sec']:.3f} s; top force at 23K {sm['top']:.3g} "
              f"(geometric mean; {sm['top_range'][0]:.2g}-{sm['top_range'][1]:.2g}), first "
              f"break {sm['first'] / 1e3:.2f}K ({sm['first_range'][0] / 1e3:.2f}-"
              f"{sm['first_range'][1] / 1e3:.2f}K), discs {sm['discs']:.0f} "
              f"({sm['discs_range'][0]}-{sm['discs_range'][1]})")
    return summary


def part_c(seeds: list[int], repeats: int) -> list:
    s = variant_table(f"C. rotation, ball engine, full {END}-cycle runs (time: seed 0, median of "
                      f"{repeats}; results: seeds {seeds[0]}-{seeds[-1]})", "ball",
                      {"rotation=True (default)": {},
                       "rotation=False": {"engine.ball.rotation": False}}, seeds, repeats)
    on, off = s["rotation=True (default)"], s["rotation=False"]
    # The full runs take different paths (other breaks, sub-step counts, list rebuilds); the
    # cost of the spin update itself is timed from one state, restored before each timing.
    k = spin_cost()
    r = k[False][0] / k[True][0]
    print(f"  the same state (the {START}-cycle checkpoint, no breakage), engine.step(200), "
          f"median of 30, interleaved: rotation on {1e6 * k[True][0] / 200:.2f} us a cycle, off "
          f"{1e6 * k[False][0] / 200:.2f} us, x{r:.2f}")
    ratio_f = off["top"] / on["top"]
    d_first = off["first"] - on["first"]
    d_discs = off["discs"] - on["discs"]
    moved = [
        (not on["top_range"][0] <= off["top"] <= on["top_range"][1], "top force"),
        (not on["first_range"][0] <= off["first"] <= on["first_range"][1], "first break"),
        (not on["discs_range"][0] <= off["discs"] <= on["discs_range"][1], "disc count"),
    ]
    outside = [name for out, name in moved if out]
    change = (f"top force x{ratio_f:.2f}, first break {d_first:+.0f} cycles, discs "
              f"{d_discs:+.0f} (means)")
    where = ("outside the seed range of: " + ", ".join(outside)) if outside else \
        "all within the seed-to-seed range"
    keep = ("keep rotation=True: it is BALL's physics (moments, rolling), and switching it "
            f"off {'saves' if r < 1 else 'costs'} {abs(100 * (1 - r)):.0f} % of the kernel's "
            "time" if r > 0.8 else
            "rotation=True costs a lot: consider it per scene")
    return [("rotation off, same state, 200 cycles", "ball", "19K+200", k[False][0], k[True][0],
             f"{100 * (r - 1):+.0f} %: the spin update is one multiply-add a disc a step "
             "(the moments are summed either way); nothing worth saving"),
            ("rotation off, full runs", "ball", "0-23K", off["sec"], on["sec"],
             f"{change}, {where}; {keep}")]


def part_d(seeds_ball: list[int], seeds_pm: list[int], repeats: int) -> list:
    rows = []
    for eng, seeds in (("ball", seeds_ball), ("pymunk", seeds_pm)):
        s = variant_table(f"D. breakage check interval, {eng}, full {END}-cycle runs (time: seed "
                          f"0, median of {repeats}; results: seeds {seeds[0]}-{seeds[-1]})", eng,
                          {"interval 250 (default)": {}, "interval 50": {"breakage.interval": 50}},
                          seeds, repeats)
        a, b = s["interval 250 (default)"], s["interval 50"]
        rows.append((
            "breakage checks every 50 cycles", eng, "0-23K", b["sec"], a["sec"],
            f"discs at 23K {b['discs']:.0f} vs {a['discs']:.0f}, first break "
            f"{b['first'] / 1e3:.2f}K vs {a['first'] / 1e3:.2f}K, top force x"
            f"{b['top'] / a['top']:.2f}: the interval is a scene parameter (STRESS 249), not "
            "bookkeeping; keep the thesis's 250",
        ))
    return rows


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--quick", action="store_true", help="1 repeat, seeds 0-1")
    args = ap.parse_args()
    repeats = 1 if args.quick else 3
    seeds_ball = [0, 1] if args.quick else [0, 1, 2, 3, 4]
    seeds_pm = [0, 1] if args.quick else [0, 1, 2]
    t0 = time.perf_counter()
    Simulation(load_scene("standard")).run(300)  # load the compiled ball kernel
    with tempfile.TemporaryDirectory() as tmp:
        print("checkpoints (seed 0)")
        make_checkpoints(Path(tmp))
        base, rows = part_a(repeats)
        part_b(base, repeats)
        rows += part_c(seeds_ball, repeats)
        rows += part_d(seeds_ball, seeds_pm, repeats)
    print("\nsummary (seed 0; medians; 'default s' is the default's time over the same cycles)")
    print(f"  {'work':<38} {'engine':<7} {'cycles':<7} {'seconds':>8} {'default s':>9} "
          f"{'x default':>9}  verdict")
    for work, eng, span, sec, ref, verdict in rows:
        print(f"  {work:<38} {eng:<7} {span:<7} {sec:8.3f} {ref:9.3f} {sec / ref:9.2f}  "
              f"{verdict}")
    print(f"\ntotal {time.perf_counter() - t0:.0f} s")


if __name__ == "__main__":
    main()
