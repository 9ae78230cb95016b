"""How each engine's cost grows with the bed: seconds per disc-cycle and peak memory at 1,000 /
10,000 / 100,000 / 1,000,000 dense discs, every engine side by side, in one run. Prints a
table; writes docs/figures/scaling.png (log-log) and docs/scaling.csv.

    python benchmarks/bench_scale.py            # 1,000 to 100,000 discs
    python benchmarks/bench_scale.py --full     # and 1,000,000
    python benchmarks/bench_scale.py --quick    # 1,000 and 10,000 (a smoke run)
    python benchmarks/bench_scale.py --scenes cell roller --full   # the chapter-7 machines,
                                                # 10,000 to 1,000,000 discs (docs/scaling.md)

The beds: the standard sizes scaled to N discs (scenes.dense.scaled_sizes), packed at random
to a packing fraction of 0.80 by scenes.dense.pack_discs in a box as wide as the scaled
standard box, whose walls are the packing's region, then every radius grown by GROW (0.01 %),
so that neighbours press on each other: a dense bed in contact from the first cycle, without
wall travel. One packing per size, shared by every engine through a file.

Each (engine, N) runs in a fresh process, so that its peak memory (the process's maximum
resident set, getrusage) is its own: the ball engine on 1 and 2 threads (engine option
threads; the results are the same to the bit), pymunk as the standard scene sets it (one step
per 2 cycles, the spring platen), and LAMMPS on 1 and 2 MPI ranks (mpirun -np 2, the mpich
wheel's; its peak is the sum over the ranks). The top wall moves into the bed at the standard
0.5 length units per time, without breakage; the engine is stepped a few cycles first (the
kernel's compile, the first neighbour lists), then timed over a stretch sized to take about
two seconds (5 steps at least); the figure is the median of 3 such stretches.

`--scenes cell roller` times the chapter-7 machines on the same packings instead (10,000 discs
up): "cell", the packing's region made a periodic cell (no walls) shrunk along y at the
periodic scene's strain rate (0.002, the box's strain path); "roller", the box without its top,
a roller of a quarter of the box's width resting on the bed and pressed down into it at the
wall's speed, turning freely (roller_across's roller on a bed of N discs). Engines that run
them: ball on 1 thread, LAMMPS on 1 and 2 ranks. Written to docs/scaling_machines.csv.
"""

from __future__ import annotations

import argparse
import csv
import json
import os
import re
import resource
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
FRACTION = 0.80
#: scenes.dense leaves neighbours a hair apart (no overlap); grown by this factor they press on
#: each other, about 4 contacts a disc from the first cycle, as in a bed under load
GROW = 1.0001
SPEED = 0.5  # the standard scene's wall speed, length units per time
#: the chapter-7 machines (--scenes) and the engines timed on them
MACHINE_CONFIGS = [("ball, 1 thread", "ball", 1, 1), ("LAMMPS, 1 rank", "lammps", 1, 1),
                   ("LAMMPS, 2 ranks", "lammps", 1, 2)]
CONFIGS = [  # (label, engine, ball threads, MPI ranks)
    ("ball, 1 thread", "ball", 1, 1),
    ("ball, 2 threads", "ball", 2, 1),
    ("pymunk", "pymunk", 1, 1),
    ("LAMMPS, 1 rank", "lammps", 1, 1),
    ("LAMMPS, 2 ranks", "lammps", 1, 2),
]


def scene_of(bed_file: Path, engine: str, threads: int | str, kind: str = "box"):
    """The standard scene's materials, step and damping on the packed bed of `bed_file`, no
    breakage: `kind` "box", its box the packing's region, the top wall moving in at SPEED;
    "cell" and "roller", the machines of --scenes (the module's docstring)."""
    import dataclasses

    from crushbed.model import Bed, Breakage, Cell, LoadStep, Roller, Scene
    from crushbed.scenes.generate import box_walls
    from crushbed.scenes.scene import load_scene

    std = load_scene("standard")
    z = np.load(bed_file)
    x0, x1, y0, y1 = (float(v) for v in z["region"])
    options = {**std.engine_options, "ball": {**std.engine_options.get("ball", {}),
                                              "threads": threads}}
    scene = Scene(
        name=f"dense_{len(z['r'])}", bed=Bed(z["x"], GROW * z["r"], 0),
        walls=box_walls(x0, x1, y0, y1, 1), materials=std.materials, timestep=std.timestep,
        damping=std.damping, breakage=Breakage(enabled=False), velocity_cap=std.velocity_cap,
        loading=[LoadStep(0, "top", (0.0, -SPEED))], sample_interval=500,
        engine_options=options, engine=engine,
    )
    if kind == "cell":
        return dataclasses.replace(scene, walls=[], loading=[], cell=Cell(
            x0=x0, x1=x1, y0=y0, y1=y1, path="uniaxial", strain_rate=0.002))
    if kind == "roller":
        radius = 0.25 * (x1 - x0)
        top = max(float(np.max(z["x"][:, 1] + GROW * z["r"])), y0)
        press = Roller("press", [0.5 * (x0 + x1), top + radius], radius, 1, rotate="free")
        return dataclasses.replace(
            scene, walls=[w for w in scene.walls if w.name != "top"], top_wall="bottom",
            rollers=[press], loading=[LoadStep(0, "press", (0.0, -SPEED))], open=True)
    return scene


def worker(engine_name: str, threads: int, bed_file: Path, kind: str = "box") -> None:
    """One (engine, N) in this process: print its seconds per disc-cycle and peak memory."""
    from crushbed.engines import make_engine

    scene = scene_of(bed_file, engine_name, threads, kind)
    engine = make_engine(scene, engine_name)
    n = engine.n
    if kind == "box":
        engine.set_wall_motion(scene.wall_index("top"), (0.0, -SPEED), 0.0)
    elif kind == "cell":
        engine.set_cell_loading(True)
    else:
        engine.set_roller_motion(0, (0.0, -SPEED), 0.0)
    k = getattr(engine, "cycles_per_step", 1)
    engine.step(2 * k)  # compile, first lists
    t = time.perf_counter()
    engine.step(2 * k)
    per_cycle = (time.perf_counter() - t) / (2 * k)
    # about 2 s a timing, and never fewer than 5 steps (one step's figure is its first call's)
    cycles = max(5 * k, int(round(2.0 / max(per_cycle, 1e-9) / k)) * k)
    if "PMI_RANK" in os.environ:  # every rank must step alike (LAMMPS's calls are collective)
        from mpi4py import MPI

        cycles = MPI.COMM_WORLD.bcast(cycles, root=0)
    times, rebuilds = [], 0
    for _ in range(3):
        t = time.perf_counter()
        report = engine.step(cycles)
        times.append((time.perf_counter() - t) / cycles)
        rebuilds += report.rebuilds
    rss = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0  # kB on Linux
    out = {"n": n, "s_per_disc_cycle": statistics.median(times) / n, "cycles": cycles,
           "peak_mb": rss, "contacts_per_disc": len(engine.contacts()) / n,
           "rebuilds_per_cycle": rebuilds / (3 * cycles)}
    rank = int(os.environ.get("PMI_RANK", "0") or 0)
    print("RESULT " + json.dumps({**out, "rank": rank}), flush=True)


def pack(n: int, folder: Path, seed: int = 0) -> tuple[Path, float]:
    """The dense bed of n scaled standard discs, in a file; and the seconds it took."""
    from crushbed.scenes.dense import dense_region, pack_discs, scaled_sizes
    from crushbed.scenes.generate import STANDARD_SIZES, scaled_box

    sizes = scaled_sizes(STANDARD_SIZES, n)
    x0, x1, y0, _ = scaled_box(n)
    t = time.perf_counter()
    packed = pack_discs(sizes, dense_region(sizes, FRACTION, x0, x1, y0), seed)
    took = time.perf_counter() - t
    path = folder / f"bed_{n}.npz"
    np.savez(path, x=packed.x, r=packed.r, region=np.array(packed.region))
    return path, took


def measure(engine: str, threads: int, ranks: int, bed: Path, kind: str = "box") -> dict | None:
    """Run `worker` in a fresh process (under mpirun for ranks > 1): its result, or None with
    the reason printed when the engine is not installed or fails."""
    cmd = [sys.executable, __file__, "--worker", engine, str(threads), str(bed), kind]
    if ranks > 1:
        mpirun = shutil.which("mpirun", path=str(Path(sys.executable).parent))
        if mpirun is None:
            print(f"    (no mpirun beside {sys.executable}: LAMMPS on {ranks} ranks skipped)")
            return None
        cmd = [mpirun, "-np", str(ranks)] + cmd
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    p = subprocess.run(cmd, capture_output=True, text=True, env=env, cwd=ROOT)
    # each rank prints its own line; two ranks' lines can come out interleaved on one
    results = [json.loads(m) for m in re.findall(r"RESULT (\{[^{}]*\})", p.stdout)]
    if p.returncode != 0 or not results:
        last = (p.stderr.strip().splitlines() or ["no output"])[-1]
        print(f"    ({engine}, {threads} thread(s), {ranks} rank(s) failed: {last})")
        return None
    first = min(results, key=lambda r: r["rank"])
    return {**first, "peak_mb": sum(r["peak_mb"] for r in results)}


def chart(rows: list[dict], path: Path) -> None:
    from crushbed import plot

    fig = plot.new_figure(11.0, 4.6)
    speed, memory = fig.subplots(1, 2)
    for label, *_ in CONFIGS:
        mine = [r for r in rows if r["config"] == label and r["s_per_disc_cycle"]]
        if not mine:
            continue
        n = [r["n"] for r in mine]
        speed.plot(n, [r["s_per_disc_cycle"] for r in mine], marker="o", label=label)
        memory.plot(n, [r["peak_mb"] for r in mine], marker="o", label=label)
    for ax, what in ((speed, "seconds per disc-cycle"), (memory, "peak memory (MB)")):
        ax.set_xscale("log")
        ax.set_yscale("log")
        plot.log_labels(ax.xaxis)  # y keeps matplotlib's labels: it spans under two decades
        ax.set_xlabel("discs (dense bed, packing fraction 0.80)")
        ax.set_ylabel(what)
        ax.grid(True, which="major", alpha=0.4)
    speed.legend(fontsize=8)
    speed.set_title("cost per disc-cycle (flat = linear in N)")
    memory.set_title("peak resident memory of the process")
    plot.save(fig, path)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--quick", action="store_true", help="1,000 and 10,000 discs")
    ap.add_argument("--full", action="store_true", help="up to 1,000,000 discs")
    ap.add_argument("--pymunk-million", action="store_true",
                    help="with --full, pymunk at a million discs too (over 13 minutes)")
    ap.add_argument("--chart", action="store_true",
                    help="only draw docs/figures/scaling.png again from docs/scaling.csv")
    ap.add_argument("--scenes", nargs="+", choices=("cell", "roller"),
                    help="time the chapter-7 machines (10,000 discs up) instead of the box")
    ap.add_argument("--worker", nargs=4, metavar=("ENGINE", "THREADS", "BED", "KIND"),
                    help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.worker:
        worker(args.worker[0], int(args.worker[1]), Path(args.worker[2]), args.worker[3])
        return
    if args.scenes:
        machines(args.scenes, [10000, 100000] + ([1000000] if args.full else []))
        return
    if args.chart:
        with open(ROOT / "docs" / "scaling.csv") as f:
            rows = [{k: (float(v) if v not in ("", "None") and k != "config" else
                         (None if v in ("", "None") else v)) for k, v in r.items()}
                    for r in csv.DictReader(f)]
        chart(rows, ROOT / "docs" / "figures" / "scaling.png")
        return
    sizes = [1000, 10000] if args.quick else [1000, 10000, 100000]
    if args.full:
        sizes.append(1000000)
    load = os.getloadavg()[0]
    print(f"bench_scale: {os.cpu_count()} cores, load {load:.2f}; dense beds at {FRACTION}")
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        for n in sizes:
            bed, took = pack(n, Path(tmp))
            print(f"  {n} discs packed in {took:.1f} s")
            for label, engine, threads, ranks in CONFIGS:
                if engine == "pymunk" and n > 100000 and not args.pymunk_million:
                    # measured once: still stepping after 13 minutes, at 4.4 GB
                    print(f"    {label:<16} skipped (a million Chipmunk bodies: over 13 "
                          "minutes; --pymunk-million runs it)")
                    res = None
                else:
                    res = measure(engine, threads, ranks, bed)
                rows.append(_row(res, label, config=label, n=n))
    print()
    _table(rows, CONFIGS, sizes)
    base = {r["n"]: r["s_per_disc_cycle"] for r in rows if r["config"] == CONFIGS[0][0]}
    two = {r["n"]: r["s_per_disc_cycle"] for r in rows if r["config"] == CONFIGS[1][0]}
    for n in sizes:
        if base.get(n) and two.get(n):
            print(f"ball speed-up on 2 threads at {n:,} discs: {base[n] / two[n]:.2f}x")
    print(f"load {os.getloadavg()[0]:.2f} at the end")
    if not args.quick:
        _write(rows, ROOT / "docs" / "scaling.csv")
        chart(rows, ROOT / "docs" / "figures" / "scaling.png")
        print("wrote docs/scaling.csv, docs/figures/scaling.png")


def machines(kinds: list[str], sizes: list[int]) -> None:
    """The chapter-7 machines' table (--scenes): seconds per disc-cycle and peak memory of each
    engine of MACHINE_CONFIGS, each machine and size, in one run; docs/scaling_machines.csv."""
    print(f"bench_scale --scenes: {os.cpu_count()} cores, load {os.getloadavg()[0]:.2f}")
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        for n in sizes:
            bed, took = pack(n, Path(tmp))
            print(f"  {n} discs packed in {took:.1f} s")
            for kind in kinds:
                for label, engine, threads, ranks in MACHINE_CONFIGS:
                    res = measure(engine, threads, ranks, bed, kind)
                    rows.append(_row(res, f"{kind:<6} {label}", scene=kind, config=label, n=n))
    for kind in kinds:
        print(f"\n{kind}:\n")
        _table([r for r in rows if r["scene"] == kind], MACHINE_CONFIGS, sizes)
    print(f"load {os.getloadavg()[0]:.2f} at the end")
    _write(rows, ROOT / "docs" / "scaling_machines.csv")
    print("wrote docs/scaling_machines.csv")


def _row(res: dict | None, label: str, **keys) -> dict:
    """One measurement's CSV row (`keys` first, None where it was not measured), said."""
    row = {**keys, "s_per_disc_cycle": None, "peak_mb": None, "contacts_per_disc": None,
           "cycles": None}
    if res:
        row.update({k: res[k] for k in ("s_per_disc_cycle", "peak_mb", "contacts_per_disc",
                                        "cycles")})
        print(f"    {label:<16} {res['s_per_disc_cycle']:.3g} s per disc-cycle, "
              f"{res['peak_mb']:.0f} MB, {res['contacts_per_disc']:.2f} contacts a disc "
              f"({res['cycles']} cycles a timing)")
    return row


def _table(rows: list[dict], configs: list, sizes: list[int]) -> None:
    """The markdown table of `rows`: a line per size, a column per configuration."""
    print("| discs | " + " | ".join(c[0] for c in configs) + " |")
    print("|---|" + "---|" * len(configs))
    for n in sizes:
        cells = []
        for label, *_ in configs:
            r = next(r for r in rows if r["config"] == label and r["n"] == n)
            cells.append("-" if r["s_per_disc_cycle"] is None else
                         f"{r['s_per_disc_cycle']:.2g} s, {r['peak_mb']:.0f} MB")
        print(f"| {n:,} | " + " | ".join(cells) + " |")


def _write(rows: list[dict], path: Path) -> None:
    with open(path, "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=list(rows[0]))
        w.writeheader()
        w.writerows(rows)


if __name__ == "__main__":
    main()
