"""End to end: crushbed's whole process against LAMMPS's whole process doing the same job.

    python benchmarks/bench_end_to_end.py                  # 5 paired rounds + the breakdown
    python benchmarks/bench_end_to_end.py --rounds 3 --breakdown-runs 1 --keep /tmp/e2e

Prints its figures and asserts nothing (the machine is shared and noisy: the figures are
medians). Issue 13, item 6: "the standard scene end to end no slower than LAMMPS's whole
process on the same bed".

1. The job, four ways, each a fresh process timed from launch to exit (wall time), in rounds
   (one untimed warm-up round first: numba's on-disk cache, the page cache and matplotlib's
   font cache filled), the order alternating from round to round (a b c d, then d c b a, ...)
   so that the machine's drift falls on all alike:
   (a) `crushbed run standard --no-breakage --out DIR`, the figures drawn;
   (b) the same with `--no-figures`;
   (c) LAMMPS on a plain input of the same law on the same bed: the wheel's own `lmp`
       executable (lammps/lmp inside the `lammps` wheel, a compiled program; it links to
       libmpi.so.12, which the mpich wheel puts in the environment's lib folder, so it runs
       with LD_LIBRARY_PATH set to that folder): `lmp -in in.lammps -log log.lammps -nocite`;
   (d) the same through the wheel's `lmp` console script (bin/lmp: a Python wrapper that sets
       LD_LIBRARY_PATH and starts the executable of (c)); shown for what a user who types `lmp`
       pays, not in the ratios.
   Medians of the rounds, and the ratios crushbed / LAMMPS (c): the median of each round's
   ratio and the ratio of the medians.

2. The LAMMPS input, written from crushbed's own scene: crushbed.scenes.scene.load_scene(
   'standard', {'breakage.enabled': False}) (seed 0): its 100 discs' positions and radii, the
   material's density (mass pi R^2 rho set per disc, one atom type per disc size), the box's
   four walls, the top wall moving down at the velocity of the scene's load step from cycle 0;
   dt = crushbed.engines.make_engine(scene, 'ball').dt; 23,000 steps. In it:
   `dimension 2`, `atom_style sphere`, `pair_style granular` with `hooke kn e tangential
   linear_history ks xt mu damping coeff_restitution` (the arguments crushbed's LAMMPS engine
   gives LAMMPS, from its own `_law`: the series stiffnesses k_i k_j / (k_i + k_j) of disc and
   disc and of disc and wall, e from the contact damping ratio, xt = sqrt(ks / kn), the smaller
   friction), `fix wall/gran` for the bottom and the two sides (xplane / yplane), `fix
   wall/gran/region` on a plane region moved by a variable of the step for the top wall,
   `fix viscous` and `fix viscous/sphere` scaled per atom type by m and m R^2 / 2 for the
   global mass-proportional damping alpha on velocity and spin, `fix nve/sphere disc`, `fix
   enforce2d`; thermo output only at the first and last step (`thermo 0`); the top wall's
   force (minus the sum of the wall fix's per-atom forces on the discs) written every 100 steps
   to top_force.txt, as crushbed writes history.csv; the final bed written as a dump.
   It checks that it is the same job: the top-wall force at 20K, 22K and 23K cycles, LAMMPS's
   beside crushbed's (docs/engines.md: LAMMPS's scheme carries 5-16 % less at this step).

   What the LAMMPS input does not do that crushbed does (printed at the end too):
   - the velocity cap (thesis 5.8.3, each velocity component clamped to +-5): LAMMPS has no
     fix that clamps velocity components (fix nve/limit caps the displacement of a step and
     has no rotation for spheres); crushbed's energy budget says how much the cap took here;
   - global damping as BALL has it: eq. 3.4-3.5 centre the damping in time, v(n+1/2) =
     [v(n-1/2)(1 - alpha dt/2) + dt F/m] / (1 + alpha dt/2); fix viscous adds -alpha m v on
     the velocity of the half step, an explicit force, and it is mass-proportional only through
     one atom type per disc size (exact for the standard bed's four sizes, fragments would need
     types of their own); crushbed's ball engine also integrates the contact dashpots
     implicitly, LAMMPS explicitly, and LAMMPS's slip rule, torque arm and tangent differ
     (docs/engines.md, "The LAMMPS engine");
   - walls as BALL's segments: LAMMPS's planes are infinite (the same in this box, where no
     disc reaches a wall's end);
   - the energy budget (kinetic and spring energy, every wall's work, each loss summed every
     stretch, the residual), the other 25 columns of history.csv (every wall's force, the
     overlap, the energies) and events.csv;
   - the checks: the stable-step check at build, a disc behind a wall or out of the box, NaN,
     the overlap limit, the energy check, the wall-force detector (LAMMPS stops only on lost
     atoms);
   - run.json (every parameter, the status), bed_final.csv (LAMMPS writes a dump instead), the
     last checkpoint, and, in (a), the figures.

3. Where crushbed's process goes (so we know what to trim): python's start-up (`python -c
   pass`) and `python -c "import crushbed.cli.run"`, fresh processes, medians; the imports of
   one `crushbed run` under `python -X importtime` (numpy, numba, matplotlib, crushbed's own);
   and, in `--breakdown-runs` instrumented fresh processes (one after each of the first
   rounds, so they see the same machine; medians), the run of (a) phase by phase: the imports
   the run makes, the scene, Simulation() (the engine built), warm_up (the compiled kernel's
   cache load), the cycle loop (the kernel's steps, and the loop's stops: state reads, checks,
   history rows), the outputs written at the end, the figures, each figure (force_curve.png,
   energy.png, bed_final.png, psd.png) drawn and saved (and drawn once more in the same
   process, which tells matplotlib's one-time set-up from the figure's own cost; these runs draw
   them in their own process, to time each, where a real run draws them in a worker process
   started with it, crushbed.sim.painter), and the interpreter's exit
   (atexit, then the finalization: modules torn down, objects freed, numba's compiled kernel
   and matplotlib's among them). The instrumented runs time by wrapping crushbed's functions
   from outside (nothing in crushbed/ is edited); their overhead is a few hundred calls of a
   timer.

The machine these figures are measured on has 2 cores shared with other work: read the
medians, not the single runs.
"""

from __future__ import annotations

import json
import os
import sys
import time

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
CYCLES = 23000
CHECK_CYCLES = (20000, 22000, 23000)
KINDS = {
    "a": "crushbed run standard --no-breakage (figures drawn)",
    "b": "crushbed run standard --no-breakage --no-figures",
    "c": "LAMMPS, the same law on the same bed (the wheel's lmp executable)",
    "d": "LAMMPS through the wheel's `lmp` console script (Python wrapper)",
    "e": "crushbed run standard (the README's job: breakage and figures; issue 22 item 10)",
    "f": "(e) on the checkout given with --before (an earlier version, for before and after)",
}
LEAVES_OUT = [
    "the velocity cap (thesis 5.8.3: each velocity component clamped to +-v_cap)",
    "BALL's time-centred global damping (fix viscous is an explicit -alpha m v, mass-"
    "proportional through one atom type per disc size); crushbed's implicit contact dashpots "
    "(LAMMPS's are explicit), and LAMMPS's own slip rule, torque arm and tangent",
    "walls as segments (LAMMPS's planes are infinite: the same in this box)",
    "the energy budget and the other 25 columns of history.csv, events.csv",
    "the checks: stable step at build, escape, NaN, overlap limit, energy, wall-force detector",
    "run.json, bed_final.csv (LAMMPS writes a dump), the last checkpoint; the figures in (a)",
]


# --------------------------------------------------------------------------- environment
def crushbed_command() -> list[str]:
    """`crushbed` as a user types it: the environment's console script."""
    script = os.path.join(os.path.dirname(sys.executable), "crushbed")
    if os.path.exists(script):
        return [script]
    return [sys.executable, "-m", "crushbed.cli"]


def child_env() -> dict[str, str]:
    """The environment of every crushbed process: this checkout first on the path."""
    env = dict(os.environ)
    path = env.get("PYTHONPATH", "")
    if ROOT not in path.split(os.pathsep):
        env["PYTHONPATH"] = ROOT + (os.pathsep + path if path else "")
    return env


def lammps_programs() -> tuple[str, str | None, dict[str, str]]:
    """(the wheel's lmp executable, its console script or None, the environment it needs)."""
    import importlib.util

    spec = importlib.util.find_spec("lammps")
    if spec is None or not spec.submodule_search_locations:
        sys.exit("bench_end_to_end: the lammps wheel is not installed: pip install "
                 "'crushbed[lammps]'")
    exe = os.path.join(list(spec.submodule_search_locations)[0], "lmp")
    if not os.path.exists(exe):
        sys.exit(f"bench_end_to_end: the lammps wheel has no executable at {exe}")
    env = dict(os.environ)
    lib = os.path.join(sys.prefix, "lib")  # where the mpich wheel puts libmpi.so.12
    env["LD_LIBRARY_PATH"] = lib + (os.pathsep + env["LD_LIBRARY_PATH"]
                                    if env.get("LD_LIBRARY_PATH") else "")
    script = os.path.join(os.path.dirname(sys.executable), "lmp")
    return exe, (script if os.path.exists(script) else None), env


# --------------------------------------------------------------------------- LAMMPS input
def write_lammps_input(folder: str) -> dict:
    """in.lammps and bed.data for the standard bed without breakage, from crushbed's scene;
    returns what they were made of."""
    from types import SimpleNamespace

    from crushbed.engines import make_engine
    from crushbed.engines.lammps import LammpsEngine
    from crushbed.model import disc_masses
    from crushbed.physics.contact_laws import law_named
    from crushbed.scenes.scene import load_scene

    scene = load_scene("standard", {"breakage.enabled": False})
    dt = make_engine(scene, "ball").dt
    bed = scene.bed
    if len(scene.materials) != 2 or len(set(bed.material.tolist())) != 1:
        raise SystemExit("bench_end_to_end: the standard scene is expected to have one disc "
                         "material and one wall material")
    # the arguments crushbed's LAMMPS engine gives LAMMPS (LammpsEngine._pair_coeff needs only
    # these)
    eng = SimpleNamespace(_materials=scene.materials, _zeta=scene.damping.contact,
                          _law=law_named(scene.contact_law))
    disc_mat = int(bed.material[0])
    walls = {w.name: w for w in scene.walls}
    wall_mats = {w.material for w in scene.walls}
    if set(walls) != {"bottom", "right", "top", "left"} or len(wall_mats) != 1:
        raise SystemExit("bench_end_to_end: expected the box's four walls of one material")
    pair_law = LammpsEngine._pair_coeff(eng, disc_mat, disc_mat)
    wall_law = LammpsEngine._pair_coeff(eng, disc_mat, wall_mats.pop())
    steps = [s for s in scene.loading if s.wall == "top"]
    if len(steps) != 1 or steps[0].cycle != 0 or any(
            float(v) != 0.0 for w in scene.walls for v in w.velocity) or steps[0].spin:
        raise SystemExit("bench_end_to_end: expected one load step, the top wall from cycle 0")
    vx, vy = (float(v) for v in steps[0].velocity)
    if vx != 0.0:
        raise SystemExit("bench_end_to_end: expected the top wall to move vertically")
    x0 = float(walls["left"].point[0])
    x1 = float(walls["right"].point[0])
    y0 = float(walls["bottom"].point[1])
    y1 = float(walls["top"].point[1])
    mass = disc_masses(scene.materials, bed.r, bed.material)
    radii = sorted({float(r) for r in bed.r})
    kind = {r: t + 1 for t, r in enumerate(radii)}  # one atom type per disc size
    m_of = {kind[r]: float(mass[bed.r == r][0]) for r in radii}
    alpha = float(scene.damping.global_)
    margin = 2.0 * max(radii)
    lines = [f"crushbed's standard bed (seed {scene.seed}), written by "
             "benchmarks/bench_end_to_end.py", "", f"{len(bed.r)} atoms",
             f"{len(radii)} atom types", "",
             f"{x0 - margin!r} {x1 + margin!r} xlo xhi", f"{y0 - margin!r} {y1 + margin!r} ylo yhi",
             "-0.5 0.5 zlo zhi", "", "Atoms # sphere", ""]
    for i, (p, r) in enumerate(zip(bed.x, bed.r, strict=True)):
        # id type diameter density x y z (the mass is set per type below)
        lines.append(f"{i + 1} {kind[float(r)]} {2.0 * float(r)!r} 1.0 {float(p[0])!r} "
                     f"{float(p[1])!r} 0.0")
    data = os.path.join(folder, "bed.data")
    with open(data, "w") as f:
        f.write("\n".join(lines) + "\n")
    mass_lines = "\n".join(f"set             type {t} mass {m_of[t]!r}" for t in sorted(m_of))
    scale_v = " ".join(f"scale {t} {m_of[t]!r}" for t in sorted(m_of))
    scale_w = " ".join(f"scale {kind[r]} {0.5 * m_of[kind[r]] * r * r!r}" for r in radii)
    text = f"""\
# crushbed's standard scene without breakage (load_scene('standard',
# {{'breakage.enabled': False}}), seed {scene.seed}): {len(bed.r)} discs in the box
# x {x0:g}..{x1:g}, y {y0:g}..{y1:g}, the top wall down at {-vy:g} units/s, {CYCLES} steps
# of crushbed's ball dt. The BALL law as crushbed's LAMMPS engine maps it
# (docs/engines.md); written by benchmarks/bench_end_to_end.py.
# Not modelled here: the velocity cap, BALL's time-centred global damping (fix viscous is
# explicit), the energy budget, crushbed's checks.
units           lj
dimension       2
atom_style      sphere
atom_modify     map array
boundary        f f p
comm_modify     vel yes
read_data       {data}
# mass pi R^2 rho per disc, one atom type per disc size (fix nve/sphere disc: I = m R^2 / 2)
{mass_lines}

# contacts: the series stiffnesses k_i k_j / (k_i + k_j), the contact damping ratio
# {scene.damping.contact:g} as a restitution coefficient, xt = sqrt(ks / kn), the smaller friction
pair_style      granular
pair_coeff      * * {pair_law}
neighbor        {0.5 * min(radii)!r} bin
neigh_modify    delay 0 every 1 check yes
timestep        {dt!r}

# walls: bottom and sides still, the top a plane moved by a variable of the step
variable        dytop equal {vy!r}*step*dt
variable        ytop equal {y1!r}+v_dytop
region          top plane 0 {y1!r} 0 0 -1 0 side in units box move NULL v_dytop NULL
fix             sides all wall/gran granular {wall_law} xplane {x0!r} {x1!r}
fix             bottom all wall/gran granular {wall_law} yplane {y0!r} NULL
fix             top all wall/gran/region granular {wall_law} region top contacts

# global damping alpha = {alpha:g}, mass-proportional: -alpha m v and -alpha (m R^2 / 2) w
fix             damp all viscous {alpha!r} {scale_v}
fix             spin all viscous/sphere {alpha!r} {scale_w}
fix             integrate all nve/sphere disc
fix             flat all enforce2d

# the top wall's force (the bed on the wall, + compressive) every 100 steps
compute         ftopsum all reduce sum f_top[3]
variable        ftop equal -c_ftopsum
variable        st equal step
fix             history all print {scene.sample_interval} "${{st}} ${{ytop}} ${{ftop}}" &
                file top_force.txt screen no title "step top_wall_y top_force"
thermo_style    custom step atoms ke v_ftop
thermo          0
run             {CYCLES}
write_dump      all custom bed_final.dump id type radius x y vx vy omegaz modify sort id
"""
    path = os.path.join(folder, "in.lammps")
    with open(path, "w") as f:
        f.write(text)
    return {"input": path, "data": data, "dt": dt, "discs": len(bed.r), "pair": pair_law,
            "wall": wall_law, "alpha": alpha, "v_cap": scene.velocity_cap,
            "top_velocity": vy, "sample": scene.sample_interval}


# --------------------------------------------------------------------------- timed runs
def timed(cmd: list[str], env: dict[str, str], cwd: str) -> float:
    """Wall time of one fresh process, launch to exit."""
    import subprocess

    t = time.perf_counter()
    p = subprocess.run(cmd, env=env, cwd=cwd, stdout=subprocess.DEVNULL,
                       stderr=subprocess.PIPE, check=False)
    wall = time.perf_counter() - t
    if p.returncode != 0:
        raise SystemExit(f"bench_end_to_end: {' '.join(cmd)} failed ({p.returncode}):\n"
                         f"{p.stderr.decode(errors='replace')[-2000:]}")
    return wall


def clear(folder: str) -> str:
    """`folder` gone (crushbed run makes its --out itself)."""
    import shutil

    if os.path.exists(folder):
        shutil.rmtree(folder)
    return folder


def fresh(folder: str) -> str:
    os.makedirs(clear(folder))
    return folder


#: --before's checkout (kind f), set by main
BEFORE: str | None = None


def run_kind(kind: str, work: str, lmp: tuple, cenv: dict) -> float:
    exe, script, lenv = lmp
    if kind == "f":  # the same job as (e), on the earlier checkout
        out = clear(os.path.join(work, "run_f"))
        return timed([sys.executable, "-m", "crushbed.cli", "run", "standard", "--out", out],
                     dict(os.environ, PYTHONPATH=BEFORE), work)
    if kind in "abe":
        out = os.path.join(work, f"run_{kind}")
        clear(out)
        cmd = crushbed_command() + ["run", "standard", "--out", out]
        if kind != "e":
            cmd.append("--no-breakage")
        if kind == "b":
            cmd.append("--no-figures")
        return timed(cmd, cenv, work)
    folder = fresh(os.path.join(work, f"run_{kind}"))
    args = ["-in", os.path.join(work, "input", "in.lammps"), "-log", "log.lammps", "-nocite"]
    if kind == "c":
        return timed([exe] + args, lenv, folder)
    return timed([script] + args, dict(os.environ), folder)


def lammps_loop_time(folder: str) -> float | None:
    """LAMMPS's own 'Loop time' of the run (log.lammps)."""
    with open(os.path.join(folder, "log.lammps")) as f:
        for line in f:
            if line.startswith("Loop time of"):
                return float(line.split()[3])
    return None


def read_history(path: str) -> dict[int, float]:
    import csv

    with open(path) as f:
        rows = csv.DictReader(line for line in f if not line.startswith("#"))
        return {int(r["cycle"]): float(r["top_force"]) for r in rows}


def read_lammps_forces(path: str) -> dict[int, float]:
    out = {}
    with open(path) as f:
        for line in f:
            parts = line.split()
            if len(parts) < 3 or not parts[0].isdigit():  # the title line
                continue
            step, _, force = parts[:3]
            out[int(float(step))] = float(force)
    return out


# --------------------------------------------------------------------------- breakdown
CHILD_PHASES = [
    # (key, label, indent)
    ("startup", "python start-up, launch to the first line (interpreter, site)", 0),
    ("import cli", "import crushbed.cli, crushbed.cli.run (the console script, its subcommand)",
     0),
    ("import run modules", "import the run's modules (scenes.scene, sim.simulation, "
                           "sim.writers)", 0),
    ("import numba", "import numba", 0),
    ("import ball", "import the ball engine (crushbed.engines.ball)", 0),
    ("scene", "the scene (load_scene: the bed placed)", 0),
    ("simulation", "Simulation(): the engine built, the operations attached", 0),
    ("warm_up", "warm_up: the compiled kernel's cache load (a throwaway engine, 1 cycle)", 0),
    ("run", "sim.run(23000)", 0),
    ("run start", "start: history row 0, run.json, files opened", 1),
    ("loop", "the cycle loop", 1),
    ("engine.step", "the kernel's steps (engine.step)", 2),
    ("loop stops", "the loop's stops: state reads, checks, wall loading, history rows", 2),
    ("state in loop", "of which reading the state from the engine (Simulation.state)", 3),
    ("History.write", "of which the history rows (History.write)", 3),
    ("finish", "finish: outputs and figures", 1),
    ("outputs", "outputs: history.csv closed, bed_final.csv, run.json, the last checkpoint, "
                "events.csv", 2),
    ("figures", "figures (Figures.finish), drawn here in this instrumented run (a real run "
                "draws them in a worker process started with it: crushbed.sim.painter)", 2),
    ("import plot", "import crushbed.plot (matplotlib)", 3),
    ("fig force_curve.png", "force_curve.png", 3),
    ("fig energy.png", "energy.png", 3),
    ("fig bed_final.png", "bed_final.png", 3),
    ("fig psd.png", "psd.png", 3),
    ("main rest", "the rest of main (arguments, printing)", 0),
    ("exit", "interpreter exit (after main returned)", 0),
    ("atexit", "atexit handlers", 1),
    ("finalization", "finalization: modules torn down, objects freed (numba's compiled "
                     "kernel, matplotlib)", 1),
    ("total", "whole process (launch to exit)", 0),
    ("numba loads", "numba cache loads, wherever they fall (included above)", 0),
]


def child_breakdown(out: str, launched: float) -> None:
    """Run (a) in this process with timers wrapped around crushbed's functions; print JSON."""
    started = time.time()
    import atexit

    # registered first, so it runs after every other atexit handler: what follows it is the
    # interpreter's finalization (modules torn down, objects freed)
    atexit.register(lambda: os.write(1, f"\natexit-done {time.time()!r}\n".encode()))
    p = time.perf_counter
    T: dict[str, float] = {"startup": started - launched}
    N: dict[str, int] = {}
    phase = ["setup"]
    loads: dict[str, float] = {}

    def add(key, dt):
        T[key] = T.get(key, 0.0) + dt
        N[key] = N.get(key, 0) + 1

    def timer(f, key, enter=None):
        def wrapped(*a, **k):
            prev = phase[0]
            if enter is not None:
                phase[0] = enter
            t = p()
            try:
                return f(*a, **k)
            finally:
                add(key, p() - t)
                phase[0] = prev
        return wrapped

    t = p()
    import crushbed.cli
    import crushbed.cli.run as cli_run
    T["import cli"] = p() - t
    t = p()
    import crushbed.scenes.scene  # noqa: F401
    import crushbed.sim.simulation as simulation
    import crushbed.sim.writers as writers
    T["import run modules"] = p() - t
    t = p()
    import numba
    import numba.core.caching as caching
    T["import numba"] = p() - t
    t = p()
    import crushbed.engines as engines
    import crushbed.engines.ball  # noqa: F401
    T["import ball"] = p() - t

    load = caching.Cache.load_overload
    save = caching.Cache.save_overload

    def timed_load(self, *a, **k):
        t = p()
        try:
            return load(self, *a, **k)
        finally:
            loads[phase[0]] = loads.get(phase[0], 0.0) + p() - t
            add("numba loads", p() - t)

    def counted_save(self, *a, **k):
        N["numba compiles"] = N.get("numba compiles", 0) + 1
        return save(self, *a, **k)

    caching.Cache.load_overload = timed_load
    caching.Cache.save_overload = counted_save

    calls: list = []  # the figures' calls, to draw them again
    current = [None]  # the figure being drawn (its savefig is timed under its name)
    cli_run.build_scene = timer(cli_run.build_scene, "scene", "scene")
    engines.warm_up = timer(engines.warm_up, "warm_up", "warm_up")
    Sim = simulation.Simulation
    init = Sim.__init__

    def sim_init(self, *a, **k):
        prev = phase[0]
        phase[0] = "simulation"
        t = p()
        try:
            init(self, *a, **k)
        finally:
            add("simulation", p() - t)
            phase[0] = prev
        self.engine.step = timer(self.engine.step, "engine.step")

    Sim.__init__ = sim_init
    run_inner = Sim._run

    def sim_run(self, *a, **k):
        # every operation is attached by now (run() appends Figures after Simulation())
        for op in self.operations:
            name = type(op).__name__
            for meth in ("check", "update", "write", "bed_changed"):
                if hasattr(op, meth):
                    setattr(op, meth, timer(getattr(op, meth), f"{name}.{meth}"))
            if name == "Figures":
                op.finish = figures_timer(op.finish)
            else:
                op.finish = timer(op.finish, f"{name}.finish")
        return timer(run_inner, "run", "run")(self, *a, **k)

    def figures_timer(finish):
        def wrapped(state, status):
            t0 = p()
            prev = phase[0]
            phase[0] = "figures"
            t = p()
            from crushbed import plot
            T["import plot"] = p() - t
            for fn, png in (("force_curve", "force_curve.png"),
                            ("energy_budget", "energy.png"), ("bed", "bed_final.png"),
                            ("size_distribution", "psd.png")):
                f = getattr(plot, fn)

                def draw(*a, _f=f, _png=png, **k):
                    current[0] = _png
                    calls.append((_f, _png, a, k))
                    t = p()
                    try:
                        return _f(*a, **k)
                    finally:
                        add(f"fig {_png}", p() - t)
                setattr(plot, fn, draw)
            save_png = plot.save

            def saved(*a, **k):
                t = p()
                try:
                    return save_png(*a, **k)
                finally:
                    add(f"save {current[0]}", p() - t)
            plot.save = saved
            try:
                return finish(state, status)
            finally:
                add("figures", p() - t0)
                phase[0] = prev
        return wrapped

    Sim._run = sim_run
    Sim._start = timer(Sim._start, "run start")
    Sim._advance = timer(Sim._advance, "loop", "loop")
    Sim._finish = timer(Sim._finish, "finish", "finish")
    state = Sim.state

    def timed_state(self, *a, **k):
        t = p()
        try:
            return state(self, *a, **k)
        finally:
            add(f"state in {phase[0]}", p() - t)

    Sim.state = timed_state

    # the figures drawn in this process, where their timers are (Figures(workers=0))
    figures_init = writers.Figures.__init__
    writers.Figures.__init__ = lambda self, *a, **k: figures_init(self, *a, **{**k, "workers": 0})
    t = p()
    code = crushbed.cli.main(["run", "standard", "--no-breakage", "--out", out])
    T["main"] = p() - t
    if code != 0:
        raise SystemExit(f"crushbed run exited {code}")
    # each figure drawn once more in this process (not part of the run: its time is taken off
    # the total): what a figure costs once matplotlib's one-time set-up is paid
    t_again = time.time()
    for f, png, a, k in calls:
        a = tuple(os.path.join(out, "again_" + png) if str(x).endswith(".png") else x
                  for x in a)
        current[0] = f"again {png}"
        t = p()
        f(*a, **k)
        T[f"again {png}"] = p() - t
    ended = time.time()
    T["again"] = ended - t_again
    loop_ops = sum(v for k, v in T.items()
                   if k.split(".")[-1] in ("check", "update", "write", "bed_changed"))
    T["loop stops"] = T.get("loop", 0.0) - T.get("engine.step", 0.0)
    T["loop ops"] = loop_ops
    T["outputs"] = sum(v for k, v in T.items() if k.endswith(".finish"))
    inner = sum(T.get(k, 0.0) for k in ("scene", "simulation", "warm_up", "run"))
    T["main rest"] = T["main"] - inner
    print(json.dumps({"t": T, "n": N, "loads": loads, "ended": ended,
                      "numba": numba.__version__}))


def breakdown_run(work: str, cenv: dict) -> dict:
    import subprocess

    out = os.path.join(work, "run_breakdown")
    clear(out)
    code = ("import sys, time; sys.path.insert(0, sys.argv[1]); import bench_end_to_end as b; "
            "b.child_breakdown(sys.argv[2], float(sys.argv[3]))")
    launched = time.time()
    t = time.perf_counter()
    pr = subprocess.run([sys.executable, "-c", code, os.path.dirname(os.path.abspath(__file__)),
                         out, repr(launched)], env=cenv, cwd=work, capture_output=True,
                        check=False)
    wall = time.perf_counter() - t
    exited = time.time()
    if pr.returncode != 0:
        raise SystemExit(f"bench_end_to_end: the instrumented run failed:\n"
                         f"{pr.stderr.decode(errors='replace')[-3000:]}")
    lines = pr.stdout.decode().strip().splitlines()
    res = json.loads([x for x in lines if x.startswith("{")][-1])
    done = float([x for x in lines if x.startswith("atexit-done")][-1].split()[1])
    res["t"]["exit"] = exited - res["ended"]
    res["t"]["atexit"] = done - res["ended"]
    res["t"]["finalization"] = exited - done
    res["t"]["total"] = wall - res["t"].get("again", 0.0)
    return res


def python_startups(work: str, cenv: dict, n: int) -> dict[str, float]:
    """`python -c pass` and `python -c "import crushbed.cli.run"`, fresh processes, alternated;
    medians."""
    import statistics

    a, b = [], []
    for i in range(n + 1):
        for which in ((0, 1) if i % 2 == 0 else (1, 0)):
            code = "pass" if which == 0 else "import crushbed.cli.run"
            w = timed([sys.executable, "-c", code], cenv, work)
            if i:  # the first pair warms up
                (a if which == 0 else b).append(w)
    return {"python": statistics.median(a), "import": statistics.median(b)}


def import_times(work: str, cenv: dict) -> dict[str, float]:
    """One `crushbed run` (a) under python -X importtime: the modules' own (self) time summed
    by top-level package."""
    import subprocess

    out = clear(os.path.join(work, "run_importtime"))
    cmd = crushbed_command()
    cmd = ([sys.executable, "-X", "importtime"] + (cmd[1:] if cmd[0] == sys.executable else cmd)
           + ["run", "standard", "--no-breakage", "--out", out])
    pr = subprocess.run(cmd, env=cenv, cwd=work, stdout=subprocess.DEVNULL,
                        stderr=subprocess.PIPE, check=False)
    by: dict[str, float] = {}
    for line in pr.stderr.decode(errors="replace").splitlines():
        if not line.startswith("import time:") or "self [us]" in line:
            continue
        self_us, _, name = line[len("import time:"):].split("|", 2)
        root = name.strip().split(".")[0]
        by[root] = by.get(root, 0.0) + float(self_us) * 1e-6
    shown = ("numba", "llvmlite", "numpy", "matplotlib", "PIL", "crushbed")
    res = {k: by.get(k, 0.0) for k in shown}
    res["the rest (stdlib and others)"] = sum(v for k, v in by.items() if k not in shown)
    res["total"] = sum(by.values())
    return res


# --------------------------------------------------------------------------- main
def main() -> None:
    import argparse
    import shutil
    import statistics
    import tempfile

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--rounds", type=int, default=5, help="timed rounds (default 5)")
    ap.add_argument("--breakdown-runs", type=int, default=3,
                    help="instrumented runs of (a) for the breakdown, one after each of the "
                         "first rounds (default 3, at most --rounds; 0 skips the breakdown)")
    ap.add_argument("--before", default=None, metavar="CHECKOUT",
                    help="also time (e) on this checkout of an earlier version (f), in the "
                         "same rounds: before and after from one run")
    ap.add_argument("--keep", default=None, metavar="DIR",
                    help="work in DIR and keep it (the LAMMPS input, every run's outputs)")
    ns = ap.parse_args()

    work = ns.keep or tempfile.mkdtemp(prefix="bench_e2e_")
    os.makedirs(os.path.join(work, "input"), exist_ok=True)
    cenv = child_env()
    lmp = lammps_programs()
    info = write_lammps_input(os.path.join(work, "input"))
    kinds = "abcde" if lmp[1] is not None else "abce"
    if ns.before:
        global BEFORE
        BEFORE = os.path.abspath(ns.before)
        kinds += "f"
    print(f"bench_end_to_end: {os.cpu_count()} cores, shared with other work: medians of "
          f"{ns.rounds} rounds, the order alternating; each run a fresh process, wall time "
          "launch to exit")
    print(f"  crushbed: {' '.join(crushbed_command())} (PYTHONPATH {cenv['PYTHONPATH']})")
    print(f"  LAMMPS:   {lmp[0]} (the wheel's executable, LD_LIBRARY_PATH "
          f"{os.path.join(sys.prefix, 'lib')} for libmpi.so.12)")
    print(f"  LAMMPS input: {info['input']} ({info['discs']} discs, dt {info['dt']:.6g}, "
          f"{CYCLES} steps)")
    print(f"    pair_coeff * * {info['pair']}")
    print(f"    walls: granular {info['wall']}")

    times: dict[str, list[float]] = {k: [] for k in kinds}
    loops: list[float] = []
    runs: list[dict] = []  # the instrumented runs, one after each of the first rounds
    load0 = os.getloadavg()
    for r in range(ns.rounds + 1):
        order = kinds if r % 2 == 0 else kinds[::-1]
        for k in order:
            w = run_kind(k, work, lmp, cenv)
            if r:  # round 0 warms up
                times[k].append(w)
                if k == "c":
                    loops.append(lammps_loop_time(os.path.join(work, "run_c")))
        if r:
            print(f"  round {r}: " + "  ".join(f"({k}) {times[k][-1]:.2f} s" for k in kinds),
                  flush=True)
        else:
            print("  round 0 (warm-up, not counted): done", flush=True)
        if 1 <= r <= ns.breakdown_runs:
            runs.append(breakdown_run(work, cenv))
    load1 = os.getloadavg()

    med = {k: statistics.median(v) for k, v in times.items()}
    ratio_a = statistics.median(a / c for a, c in zip(times["a"], times["c"], strict=True))
    ratio_b = statistics.median(b / c for b, c in zip(times["b"], times["c"], strict=True))
    ratio_e = statistics.median(e / c for e, c in zip(times["e"], times["c"], strict=True))
    print()
    print(f"| run (whole process, fresh each time) | median of {ns.rounds} (s) | range (s) "
          "| / LAMMPS (c), median of the rounds' ratios |")
    print("|---|---|---|---|")
    for k in kinds:
        rat = {"a": f"{ratio_a:.2f}", "b": f"{ratio_b:.2f}", "c": "1.00",
               "e": f"{ratio_e:.2f}"}.get(k, "-")
        if k == "f":
            pairs = zip(times["f"], times["c"], strict=True)
            rat = f"{statistics.median(f / c for f, c in pairs):.2f}"
        print(f"| ({k}) {KINDS[k]} | {med[k]:.2f} | {min(times[k]):.2f}-{max(times[k]):.2f} "
              f"| {rat} |")
    print(f"ratio of the medians: (a)/(c) {med['a'] / med['c']:.2f}, (b)/(c) "
          f"{med['b'] / med['c']:.2f}")
    print(f"load average (1 min) {load0[0]:.2f} before the rounds, {load1[0]:.2f} after, on "
          f"{os.cpu_count()} cores: the machine was shared")
    lloop = statistics.median(x for x in loops if x is not None)
    print(f"LAMMPS (c): its run's loop {lloop:.2f} s (log.lammps 'Loop time', median), the "
          f"rest of its process (start-up, reading the input and bed, setup, the dump) "
          f"{med['c'] - lloop:.2f} s")

    # the same job: the top-wall force of the last runs
    ours = read_history(os.path.join(work, "run_a", "history.csv"))
    theirs = read_lammps_forces(os.path.join(work, "run_c", "top_force.txt"))
    print()
    print("the same job: the top-wall force (the bed on the wall, + compressive)")
    print("| cycle | crushbed (a) | LAMMPS (c) | LAMMPS / crushbed |")
    print("|---|---|---|---|")
    same = True
    for c in CHECK_CYCLES:
        f0, f1 = ours.get(c), theirs.get(c)
        if f0 is None or f1 is None:
            print(f"| {c} | {f0} | {f1} | missing |")
            same = False
            continue
        ratio = f1 / f0
        same &= 0.7 <= ratio <= 1.3
        print(f"| {c} | {f0:.3g} | {f1:.3g} | {ratio:.2f} |")
    print("same range (LAMMPS within 0.7-1.3 of crushbed at each): "
          + ("yes" if same else "NO: not the same job"))
    print("  (docs/engines.md: LAMMPS's explicit scheme carries 5-16 % less than ball at this "
          "step, the same at 2 sub-steps)")
    pngs = ("force_curve.png", "energy.png", "bed_final.png", "psd.png")
    figs = [f for f in pngs if os.path.exists(os.path.join(work, "run_a", f))]
    nofigs = [f for f in pngs if os.path.exists(os.path.join(work, "run_b", f))]
    print(f"  (a) drew {', '.join(figs) or 'no figures'}; (b) drew "
          f"{', '.join(nofigs) or 'none'}")
    hist = os.path.join(work, "run_a", "history.csv")
    cap = _last(hist, "loss_velocity_cap")
    work_top = _last(hist, "work_top")
    if cap is not None and work_top:
        print(f"  the velocity cap LAMMPS leaves out took {cap:.3g} of the top wall's work "
              f"{work_top:.3g} in crushbed's run ({cap / work_top:.1e} of it)")
    print("what the LAMMPS input leaves out that crushbed does:")
    for s in LEAVES_OUT:
        print(f"  - {s}")

    if ns.breakdown_runs > 0:
        print()
        st = python_startups(work, cenv, 5)
        print(f"start-up, fresh processes, medians of 5: `python -c pass` {st['python']:.3f} s; "
              f"`python -c \"import crushbed.cli.run\"` {st['import']:.3f} s (the import "
              f"{st['import'] - st['python']:.3f} s)")
        imp = import_times(work, cenv)
        print("imports of one `crushbed run` (python -X importtime, which slows them; one run; "
              f"each package's own modules): total {imp['total']:.2f} s: " + ", ".join(
                  f"{k} {v:.2f} s" for k, v in imp.items() if k != "total"))
        print()
        print(f"where (a)'s process goes (instrumented, medians of {len(runs)} fresh processes, "
              "one after each of the first rounds):")
        print("| phase | s | share |")
        print("|---|---|---|")
        total = statistics.median(r["t"]["total"] for r in runs)
        for key, label, indent in CHILD_PHASES:
            vals = [r["t"].get(key) for r in runs]
            if all(v is None for v in vals):
                continue
            v = statistics.median(x or 0.0 for x in vals)
            pad = "&nbsp;&nbsp;" * indent
            extra = ""
            if key.startswith("fig "):
                s = statistics.median(r["t"].get("save " + key[4:], 0.0) for r in runs)
                again = statistics.median(r["t"].get("again " + key[4:], 0.0) for r in runs)
                extra = (f" (of which {s:.3f} s savefig; drawn again in the same process "
                         f"{again:.3f} s)")
            if key == "History.write":
                extra = f" ({runs[0]['n'].get('History.write', 0)} rows)"
            if key == "numba loads":
                where = {}
                for r in runs:
                    for ph, x in r["loads"].items():
                        where.setdefault(ph, []).append(x)
                extra = " (" + ", ".join(f"{ph} {statistics.median(x):.3f} s"
                                         for ph, x in where.items()) + ")"
                comp = max(r["n"].get("numba compiles", 0) for r in runs)
                if comp:
                    extra += f"; {comp} functions compiled: the cache was cold"
            print(f"| {pad}{label}{extra} | {v:.3f} | {100 * v / total:.0f} % |")
    if ns.keep is None:
        shutil.rmtree(work, ignore_errors=True)
    else:
        print(f"\nkept in {work} (input/in.lammps is the LAMMPS input)")


def _last(path: str, column: str) -> float | None:
    import csv

    with open(path) as f:
        rows = list(csv.DictReader(line for line in f if not line.startswith("#")))
    if not rows or column not in rows[-1]:
        return None
    return float(rows[-1][column])


if __name__ == "__main__":
    main()
