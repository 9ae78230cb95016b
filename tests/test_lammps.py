"""The LAMMPS engine (crushbed.engines.lammps): the physics tests the ball engine passes where
LAMMPS's model is the same, the engine protocol, breakage between stretches, the cross-check
against ball on the standard bed, and a run under mpirun.

Skipped, with the reason, where the optional extra is not installed. Where the two models
differ (docs/engines.md "The LAMMPS engine") the tests say which part they leave out: slip with
contact damping (LAMMPS caps spring and dashpot together) and cohesion.
"""

from __future__ import annotations

import dataclasses
import math
import os
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from conftest import ceiling, floor, make_scene, material, run_until_apart

try:
    import lammps  # noqa: F401
except ImportError as exc:  # not installed, or installed without what it needs
    pytest.skip(f"the LAMMPS extra is not installed ({exc}): pip install 'crushbed[lammps]'",
                allow_module_level=True)

from crushbed.engines import make_engine  # noqa: E402
from crushbed.errors import SceneError  # noqa: E402
from crushbed.scenes.scene import load_scene  # noqa: E402
from crushbed.sim.simulation import Simulation  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]


@pytest.mark.parametrize("zeta", [0.0, 0.3])
def test_head_on_collision(zeta):
    """Two equal discs head on (as tests/test_physics.py on ball): contact duration
    pi / (omega sqrt(1 - zeta^2)), omega = sqrt(k / m*) with the series k, restitution
    exp(-pi zeta / sqrt(1 - zeta^2)) to 1 % (LAMMPS's dashpot is explicit: it sees the
    half-step velocity, a lag of about pi zeta omega dt = 0.4 % at FRAC 0.002), momentum to
    rounding, no spin."""
    scene = make_scene([[0, 0], [2.002, 0]], [1.0, 1.0], v=[[1.0, 0], [-1.0, 0]],
                       materials=[material(kn=1e6, density=1.0)], zeta=zeta, frac=0.002)
    eng = make_engine(scene, "lammps")
    p0 = (np.pi * eng.discs()["v"]).sum(axis=0)
    steps = run_until_apart(eng)
    d = eng.discs()
    omega = math.sqrt(0.5e6 / (np.pi / 2))
    assert steps * eng.dt == pytest.approx(math.pi / (omega * math.sqrt(1 - zeta**2)),
                                           abs=2 * eng.dt)
    e = math.exp(-math.pi * zeta / math.sqrt(1 - zeta**2))
    assert d["v"][1, 0] - d["v"][0, 0] == pytest.approx(2.0 * e, rel=0.01)
    np.testing.assert_allclose((np.pi * d["v"]).sum(axis=0), p0, atol=1e-12)
    np.testing.assert_allclose(d["w"], 0.0, atol=1e-12)


@pytest.mark.parametrize("zeta", [0.0, 0.5])
def test_disc_thrown_at_a_wall(zeta):
    """A disc thrown at a wall at normal speed 1: the contact lasts pi sqrt(m / k) / sqrt(1 -
    zeta^2), k the disc's and the wall's stiffness in series, m* the disc's mass, and it
    leaves at e = exp(-pi zeta / sqrt(1 - zeta^2)) (to 1 %; FRAC 0.002)."""
    mat = material(kn=2e6, density=1.0)
    scene = make_scene([[0, 1.001]], [1.0], v=[[0.0, -1.0]], walls=[floor()], materials=[mat],
                       zeta=zeta, frac=0.002)
    eng = make_engine(scene, "lammps")
    steps = run_until_apart(eng)
    duration = math.pi * math.sqrt(np.pi / 1e6) / math.sqrt(1 - zeta**2)
    assert steps * eng.dt == pytest.approx(duration, abs=2 * eng.dt)
    e = math.exp(-math.pi * zeta / math.sqrt(1 - zeta**2))
    assert eng.discs()["v"][0, 1] == pytest.approx(e, rel=0.01)


def test_oblique_impact_slides():
    """Low friction, no contact damping (where LAMMPS's slip rule is BALL's: no dashpot inside
    the Coulomb limit): the contact slips throughout, dv_t = -mu dv_n, and the friction
    impulse at the rim turns the disc, I dw = R m dv_t."""
    mu = 0.1
    scene = make_scene([[0, 1.001]], [1.0], v=[[1.0, -1.0]], walls=[floor()],
                       materials=[material(kn=1e7, friction=mu, density=1.0)], frac=0.01)
    eng = make_engine(scene, "lammps")
    slipping = touching = 0
    for _ in range(20000):
        eng.step(1)
        c = eng.contacts()
        if len(c):
            touching += 1
            slipping += bool(abs(c.fs[0]) >= mu * c.fn[0] * (1 - 1e-9))
        elif touching:
            break
    v1, w1 = eng.discs()["v"][0], eng.discs()["w"][0]
    assert slipping == touching > 10
    dvn, dvt = v1[1] + 1.0, v1[0] - 1.0
    assert dvn == pytest.approx(2.0, rel=0.01)
    assert dvt == pytest.approx(-mu * dvn, rel=0.01)
    assert w1 == pytest.approx(np.pi * dvt / (0.5 * np.pi), rel=0.01)


def test_global_damping_decay():
    """A free disc under mass-proportional damping alpha: the engine's law of motion is BALL's
    eq. 3.4-3.5, v_n = v0 ((1 - a h/2) / (1 + a h/2))^n on velocity and spin, to rounding."""
    alpha = 0.5
    scene = make_scene([[0, 0]], [1.0], v=[[1.0, 0.0]], w=[2.0], alpha=alpha, frac=0.2)
    eng = make_engine(scene, "lammps")
    for n in (300, 700):  # two stretches: the half-kick taken off and put back between them
        eng.step(n)
    factor = ((1 - alpha * eng.dt / 2) / (1 + alpha * eng.dt / 2)) ** 1000
    d = eng.discs()
    assert d["v"][0, 0] == pytest.approx(factor, rel=1e-9)
    assert d["w"][0] == pytest.approx(2.0 * factor, rel=1e-9)


def test_velocity_cap():
    """Thesis 5.8.3: each velocity component is clamped to +-cap after the update."""
    scene = make_scene([[0, 0]], [1.0], gravity=(3.0, -50.0), vcap=5.0, frac=0.2)
    eng = make_engine(scene, "lammps")
    n = int(1.0 / eng.dt)
    eng.step(n)
    v = eng.discs()["v"][0]
    assert v[1] == pytest.approx(-5.0)
    assert v[0] == pytest.approx(min(3.0 * eng.dt * n, 5.0), rel=1e-9)


def _column(engine: str, travel: float = 0.02, cycles_after: int = 30000):
    """Three discs stacked between a floor and a top wall that moves down by `travel` and
    stops; returns the engine."""
    from crushbed.model import LoadStep

    R, v = 1.0, 0.5
    mat = material(kn=1e6, friction=0.3, density=1.0)
    walls = [floor(y=-R), ceiling(y=5 * R + 1e-9, name="top")]
    x = [[0.0, 0.0], [0.0, 2 * R], [0.0, 4 * R]]
    scene = make_scene(x, [R] * 3, walls=walls, materials=[mat], zeta=0.5, alpha=2.0,
                       frac=0.1, top_wall="top", loading=[LoadStep(0, "top", (0.0, -v))])
    eng = make_engine(scene, engine)
    eng.set_wall_motion(1, (0.0, -v), 0.0)
    n = round(travel / (v * eng.dt))
    eng.step(n)
    eng.set_wall_motion(1, (0.0, 0.0), 0.0)
    eng.step(cycles_after)
    return eng, n * eng.dt * v


def test_force_balance_of_a_column_under_a_wall():
    """Three discs between the floor and a wall pushed down by D and held: four springs of
    k / 2 in series, so every contact carries P = k D / 8 and the walls +-P (to 1e-6 once the
    damping has settled it), the discs are in force balance, and the ball engine gives the
    same forces."""
    eng, travel = _column("lammps")
    P = 0.5e6 * travel / 4
    c = eng.contacts()
    assert len(c.select(c.unique())) == 4
    np.testing.assert_allclose(c.fn, P, rtol=1e-6)
    np.testing.assert_allclose(eng.wall_forces()[:, 1], [-P, P], rtol=1e-6)
    np.testing.assert_allclose(eng.wall_forces()[:, 0], 0.0, atol=1e-9 * P)
    net = np.zeros((3, 2))
    np.add.at(net, c.disc, c.force_on_disc())
    assert np.max(np.abs(net)) < 1e-6 * P
    ball, _ = _column("ball")
    np.testing.assert_allclose(ball.wall_forces(), eng.wall_forces(), rtol=1e-6, atol=1e-6 * P)


def test_the_engine_keeps_the_protocol():
    """As tests/test_engines.py checks every core engine."""
    eng = make_engine(load_scene("standard"), "lammps")
    assert eng.name == "lammps" and eng.substeps >= 1 and eng.cycles_per_step == 1
    assert isinstance(eng.warnings, list)
    eng.step(2)
    d = eng.discs()
    assert d["x"].shape == (eng.n, 2) and len(eng.wall_segments()) == 4
    assert eng.wall_forces().shape == (4, 2)
    s = eng.settings()
    assert s["engine"] == "lammps" and s["lammps_version"] > 20250000


def test_replace_discs_keeps_the_survivors_order_and_appends_the_fragments():
    """The disc order rule (engines.__init__): survivors keep their order, fragments come
    after them; the survivors' contacts stay, the parent's go."""
    mat = material(kn=1e6, friction=0.3, density=1.0)
    x = [[0.0, 1.0], [2.0, 1.0], [4.0, 1.0], [6.0, 1.0]]
    scene = make_scene(x, [1.0] * 4, walls=[floor()], materials=[mat], zeta=0.3, frac=0.1,
                       gravity=(0.0, -1.0))
    eng = make_engine(scene, "lammps")
    eng.step(200)
    before = eng.discs()
    fx = np.array([[2.0, 1.5], [2.0, 0.5]])
    eng.replace_discs(np.array([1]), fx, np.array([0.5, 0.5]), np.zeros((2, 2)),
                      np.zeros(2), np.zeros(2, np.int64))
    d = eng.discs()
    np.testing.assert_array_equal(d["x"][:3], before["x"][[0, 2, 3]])
    np.testing.assert_array_equal(d["x"][3:], fx)
    np.testing.assert_array_equal(d["r"], [1.0, 1.0, 1.0, 0.5, 0.5])
    eng.step(200)
    c = eng.contacts()
    assert set(c.disc[c.is_wall].tolist()) == {0, 1, 2, 4}  # the lower fragment landed
    assert eng.n == 5


def test_scenes_it_cannot_run_are_refused_by_name():
    scene = load_scene("standard", {"materials.disc.cohesion": 1e5})
    with pytest.raises(SceneError, match="lammps engine cannot run scene .*cohesion"):
        make_engine(scene, "lammps")
    scene = load_scene("standard", {"scene.rolling_model": "cdt",
                                    "materials.disc.rolling_friction": 0.1})
    with pytest.raises(SceneError, match="lammps engine cannot run .*constant-torque rolling"):
        make_engine(scene, "lammps")


def test_a_disc_under_a_loaded_spring_platen():
    """test_physics.py's closed form on LAMMPS: the platen (bodies.PlatenDriver, moved by the
    callback at every step) comes to rest where both contacts carry its spring's force."""
    from test_physics import test_disc_under_a_loaded_platen

    test_disc_under_a_loaded_platen("lammps")


def test_explicit_fines_run_and_keep_the_area(tmp_path):
    """breakage.fines = "explicit" goes through the shared breakage updater; LAMMPS takes the
    fines as any other atoms and splits its step for them (after_breakage "substep", as ball:
    dt was set by the r = 10 discs, so ceil(10 / r_min) sub-steps). From a consolidated
    standard bed (ball, 20,000 cycles, no breakage) to 23,000 cycles."""
    ball = Simulation(load_scene("standard", {"breakage.enabled": False})).run(20000)
    ck = ball.save_checkpoint(tmp_path / "consolidated")
    scene = load_scene("standard", {"breakage.fines": "explicit"})
    sim = Simulation.from_checkpoint(ck, scene, engine="lammps").run(3000)
    assert sim.n_broken > 0 and sim.engine.n > 100 + 3 * sim.n_broken
    r = sim.engine.discs()["r"]
    assert abs(np.pi * np.sum(r**2) - sim.initial_area) <= 1e-12 * sim.initial_area
    assert sim.engine.substeps == math.ceil(10.0 / r.min() - 1e-9)


#: The cross-check's bounds on one packing's top-wall force as a ratio to ball's, at LAMMPS's
#: default step and at 2 sub-steps. benchmarks/compare_lammps.py measured on seeds 0-4 (docs/
#: engines.md): 0.78-0.97 at the default step (LAMMPS's explicit dashpots and slip rule lose
#: 5-16 % of the force by 23K, as ball's own explicit dashpots lose 1-8 %), and 0.97-1.04 at 2
#: sub-steps, where the step's error is gone and the two models give the same bed (ball itself
#: at 2 sub-steps: 0.98-1.13). The bounds leave that spread some room, no more.
CROSS_CHECK = {1: (0.7, 1.05), 2: (0.9, 1.15)}


@pytest.mark.slow
def test_cross_check_against_ball_on_the_standard_bed():
    """Smoke size of benchmarks/compare_lammps.py: one packing of the standard bed without
    breakage, to 23K cycles; the top-wall force at 20K, 22K and 23K against ball's, within
    CROSS_CHECK at 1 and at 2 sub-steps."""
    def forces(engine, substeps=1):
        scene = load_scene("standard", {"breakage.enabled": False, "scene.engine": engine,
                                        f"engine.{engine}.substeps": substeps})
        sim = Simulation(scene)
        sim.run()
        h = sim.history()
        return np.array([h["top_force"][h["cycle"] == c][0] for c in (20000, 22000, 23000)])

    ball = forces("ball")
    for substeps, (lo, hi) in CROSS_CHECK.items():
        ratio = forces("lammps", substeps) / ball
        assert np.all((ratio > lo) & (ratio < hi)), (substeps, ratio)


def _mpirun() -> str | None:
    for name in ("mpirun", "mpiexec"):
        path = Path(sys.prefix) / "bin" / name
        if path.exists():
            return str(path)
    return shutil.which("mpirun")


@pytest.mark.slow
def test_two_ranks_give_the_run_of_one():
    """Under `mpirun -np 2` (LAMMPS's domain decomposition: the box split between the ranks)
    the standard bed runs to the same state as on one rank, to the rounding of sums taken in
    another order; every rank sees the same discs."""
    mpirun = _mpirun()
    if mpirun is None:
        pytest.skip("no mpirun (the mpich wheel of the LAMMPS extra ships one)")
    code = (
        "import sys, numpy as np\n"
        "from crushbed.scenes.scene import load_scene\n"
        "from crushbed.engines import make_engine\n"
        "e = make_engine(load_scene('standard', {'breakage.enabled': False}), 'lammps')\n"
        "e.step(3000)\n"
        "d = e.discs()\n"
        "np.save(sys.argv[1] + f'_{e.rank}_{e.ranks}.npy', np.c_[d['x'], d['v']])\n")
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    out = Path(os.environ.get("TMPDIR", "/tmp")) / f"crushbed_mpi_{os.getpid()}"
    for cmd in ([sys.executable, "-c", code, str(out)],
                [mpirun, "-np", "2", sys.executable, "-c", code, str(out)]):
        subprocess.run(cmd, check=True, env=env, timeout=300, capture_output=True)
    one = np.load(f"{out}_0_1.npy")
    for rank in (0, 1):
        two = np.load(f"{out}_{rank}_2.npy")
        np.testing.assert_allclose(two[:, :2], one[:, :2], rtol=0, atol=1e-6)
        np.testing.assert_allclose(two[:, 2:], one[:, 2:], rtol=0, atol=1e-6)
    for f in out.parent.glob(out.name + "_*.npy"):
        f.unlink()


# ----------------------------------------------------------------- the periodic cell
# (the physics tests every engine with a cell passes are in test_periodic.py)

def _hex(engine, path, **kw):
    from test_periodic import hex_scene

    if path == "biaxial":
        kw = {"rate": 2e-4, "lateral_stress": 2.0e6, **kw}
    return hex_scene(engine=engine, path=path, friction=0.0, **kw)


@pytest.mark.parametrize("path", ["isotropic", "uniaxial"])
def test_the_cell_paths_on_a_frictionless_lattice_are_the_ball_engines(path):
    """Without friction a hexagonal lattice compressed isotropically or along y deforms
    affinely (every disc alike, no slip and no spin): the two engines must give one answer, to
    the rounding of fix deform's sides and of sums taken in another order. The sides to 1e-12,
    the stress to 1e-5 of its largest part. (Under pure shear the lattice's answer drifts
    between any two runs after about 800 cycles, so the shear path is held to its area and
    sides in test_periodic.py.)"""
    got = {}
    for engine in ("ball", "lammps"):
        h = Simulation(_hex(engine, path)).run(6000).history()
        got[engine] = h
    b, lm = got["ball"], got["lammps"]
    for key in ("cell_lx", "cell_ly"):
        np.testing.assert_allclose(lm[key], b[key], rtol=1e-12)
    scale = max(np.abs(b["cell_syy"]).max(), np.abs(b["cell_sxx"]).max())
    for key in ("cell_sxx", "cell_syy", "cell_sxy"):
        np.testing.assert_allclose(lm[key], b[key], rtol=0, atol=1e-5 * scale)


def test_the_biaxial_servo_holds_the_lateral_stress_between_runs():
    """The servo acts between LAMMPS runs of servo_every cycles (cell.py). On the frictionless
    lattice ball's servo (every step) holds sxx within 1.1 % of its target once y has
    compressed it (cycles 3,000-6,000, measured); LAMMPS's within 0.9 % with a servo every
    cycle; at its default of 10 it holds 0.3-2 % off, but for one sample at 5.9 % when the
    lattice gives at cycle 4,300. y's stress ends 0.2 % and 1.2 % from ball's (2.73 targets)."""
    target = 2.0e6
    ball = Simulation(_hex("ball", "biaxial")).run(6000).history()
    for every, tol, worst, tol_y in ((1, 0.012, 0.015, 0.005), (10, 0.025, 0.07, 0.02)):
        scene = _hex("lammps", "biaxial")
        scene = dataclasses.replace(scene, engine_options={"lammps": {"servo_every": every}})
        h = Simulation(scene).run(6000).history()
        off = np.abs(h["cell_sxx"][h["cycle"] > 3000] / target - 1)
        assert np.mean(off) < tol and np.max(off) < worst, (every, off)
        assert h["cell_syy"][-1] == pytest.approx(ball["cell_syy"][-1], rel=tol_y), every


@pytest.mark.parametrize("path", ["isotropic", "biaxial"])
def test_a_cell_run_continued_from_its_checkpoint_is_the_run_straight_through(path, tmp_path):
    """On a frictionless lattice there are no shear histories to lose (LAMMPS's are not
    saved): 2,000 cycles, a checkpoint, 2,000 more give the 4,000-cycle run to rounding, the
    cell's sides, stress, work and the servo's state included."""
    scene = _hex("lammps", path)
    straight = Simulation(scene).run(4000)
    first = Simulation(scene).run(2000)
    ck = first.save_checkpoint(tmp_path / "half")
    then = Simulation.from_checkpoint(ck, scene).run(2000)
    a, b = straight.engine.cell(), then.engine.cell()
    for key in ("lx", "ly", "sxx", "syy", "work"):
        assert b[key] == pytest.approx(a[key], rel=1e-12), key
    ha, hb = straight.history(), then.history()
    np.testing.assert_allclose(hb["cell_syy"], ha["cell_syy"], rtol=0,
                               atol=1e-12 * ha["cell_syy"].max())


# ----------------------------------------------------------------- the chapter-7 cross-checks
def _compare():
    """benchmarks/compare_lammps_scenes.py, whose runs and measures these tests share."""
    import importlib.util

    spec = importlib.util.spec_from_file_location(
        "compare_lammps_scenes", ROOT / "benchmarks" / "compare_lammps_scenes.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


@pytest.mark.slow
def test_the_periodic_scene_on_lammps_carries_balls_stress():
    """The packaged periodic scene (uniaxial, breakage on), the cell's syy over its last 3,000
    cycles. benchmarks/compare_lammps_scenes.py on 20 packings: the chaos floor (each engine's
    run of a packing against the same packing moved by 1e-6 of a radius) 0.5 % rms, 1.3 % at
    most; LAMMPS / ball 0.875-1.052 per packing, 0.992 +- 0.010 on the mean: LAMMPS's explicit
    dashpots and slip rule part the two by more than the floor, a few per cent either way. Four
    packings here: each within 0.8-1.15, their mean within 0.9-1.08, and LAMMPS's own floor
    under 3 %."""
    cmp = _compare()
    lmp = [cmp.run("periodic", "lammps", seed, False, 23000, 0)[0] for seed in range(4)]
    ratios = np.array(lmp) / [cmp.run("periodic", "ball", seed, False, 23000, 0)[0]
                              for seed in range(4)]
    assert np.all((ratios > 0.8) & (ratios < 1.15)), ratios
    assert 0.9 < np.mean(ratios) < 1.08, ratios
    assert abs(cmp.run("periodic", "lammps", 0, True, 23000, 0)[0] / lmp[0] - 1) < 0.03


@pytest.mark.slow
def test_the_roller_across_the_bed_on_lammps_carries_balls_load():
    """roller_across, the bed's upward force on the roller while it is drawn across (cycles
    8,000-23,000). Its chaos floor is wide (a packing moved by 1e-6 of a radius changes it by
    50 % rms: the roller meets a few discs at a time), so one packing says nothing; the mean of
    the packings' ratios does. Measured on 8 packings (compare_lammps_scenes.py): 1.00 +- 0.10
    (sd 0.28) at LAMMPS's default of 2 sub-steps, which its explicit dashpots need at this
    friction (1.0), 1.07 +- 0.19 at 4, and 0.16 at the scene's step, where stuck discs' spins
    chatter and the bed cannot carry the roller. Two packings here: their mean within 0.4-1.6
    (three standard errors of two), which the scene's step (0.16) is far outside."""
    cmp = _compare()
    ratios = [cmp.run("roller_across", "lammps", seed, False, 23000, 0)[0]
              / cmp.run("roller_across", "ball", seed, False, 23000, 0)[0] for seed in range(2)]
    assert 0.4 < np.mean(ratios) < 1.6, ratios


@pytest.mark.slow
def test_the_pinch_rolls_on_lammps_carry_balls_charge():
    """pinch_rolls, the rolls' upward force on the charge (both rolls, cycles 5,000-10,000:
    the hopper's column on the nip, the feed keeping it filled, the first discs crushed and
    discharged). compare_lammps_scenes.py --measure pinch_load: at 10,000 cycles on 4 packings
    the chaos floor 6.5 % rms, 11 % at most, LAMMPS / ball 0.929-1.073 per packing (mean 0.969
    +- 0.035); at 20,000 on 6, 0.914-1.136 (1.032 +- 0.035). One packing here (8 s on
    LAMMPS, whose sub-steps follow the fragments): within 0.8-1.25."""
    cmp = _compare()
    ratio = (cmp.run("pinch_load", "lammps", 0, False, 10000, 0)[0]
             / cmp.run("pinch_load", "ball", 0, False, 10000, 0)[0])
    assert 0.8 < ratio < 1.25, ratio


@pytest.mark.slow
@pytest.mark.parametrize("scene", ["periodic", "pinch_rolls"])
def test_the_chapter_7_scenes_on_two_ranks_give_the_run_of_one(scene, tmp_path):
    """`mpirun -np 2 crushbed run SCENE --engine lammps` against one rank, 3,000 cycles (the
    cell, and the rollers with the feed and discharge; roller_across was measured whole): the
    history the same to 1e-6 of each column's largest value (sums taken in another order
    differ in the last bits, and a granular run amplifies them as it does a 1e-6 shift of the
    bed: measured over the whole runs, the periodic cell stays within 1e-9 to 23,000 cycles,
    the roller across the bed within 1e-6 to 12,000 and the pinch rolls to 5,600, after which
    they part as two runs of one packing do)."""
    mpirun = _mpirun()
    if mpirun is None:
        pytest.skip("no mpirun (the mpich wheel of the LAMMPS extra ships one)")
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    crushbed = [str(Path(sys.executable).parent / "crushbed"), "run", scene, "--engine",
                "lammps", "--cycles", "3000", "--quiet", "--no-figures", "--out"]
    for ranks, out in ((1, "one"), (2, "two")):
        pre = [] if ranks == 1 else [mpirun, "-np", "2"]
        subprocess.run(pre + crushbed + [str(tmp_path / out)], check=True, env=env,
                       timeout=300, capture_output=True)
    import csv

    def history(out):
        with open(tmp_path / out / "history.csv") as f:
            rows = list(csv.DictReader(line for line in f if not line.startswith("#")))
        return {k: np.array([float(r[k]) for r in rows]) for k in rows[0]
                if k.startswith(("cell_", "roller_", "top_force", "n_discs", "energy_"))}

    one, two = history("one"), history("two")
    assert one.keys() == two.keys() and len(one["n_discs"]) == len(two["n_discs"]) > 10
    # an energy term to 1e-6 of the budget's largest (a term that is a difference of large
    # ones, as the fed discs' energy, is rounding where the budget is not)
    budget = max(np.abs(a).max() for k, a in one.items() if k.startswith("energy_"))
    for key, a in one.items():
        scale = budget if key.startswith("energy_") else np.abs(a).max()
        np.testing.assert_allclose(two[key], a, rtol=0, atol=1e-6 * max(scale, 1e-300),
                                   err_msg=key)


def test_a_disc_on_the_nip_under_hertz_is_held_by_the_force_its_records_report():
    """Hertz-Mindlin against a roller: the disc at rest on two rolls (test_rollers.py's nip,
    mu 0.3 below tan(alpha)) is held by N = m g / (2 (sin a - mu cos a)) at the angle it
    settles at, and the records' normal force is that N: LAMMPS's cylinder region gives the
    contact the effective radius r 2R / (r + 2R) (ball: r R / (r + R)), which the records
    take."""
    from test_rollers import GAP, G, R, nip_scene, r

    from crushbed.model import Material

    mat = Material("disc", kn=1.5e9, ks=1.5e9, friction=0.3, cohesion=0.0, density=2000.0,
                   young=2e9, poisson=0.25)
    scene = dataclasses.replace(nip_scene(0.3), materials=[mat], contact_law="hertz_mindlin")
    eng = make_engine(scene, "lammps")
    eng.step(8000)
    y = eng.discs()["x"][0, 1]
    eng.step(2000)
    assert eng.discs()["x"][0, 1] == pytest.approx(y, abs=1e-6)  # at rest
    settled = math.asin(y / math.hypot(R + GAP / 2, y))
    m = math.pi * r**2 * 2000.0
    np.testing.assert_allclose(eng.contacts().fn, m * G / (2 * (math.sin(settled) - 0.3
                                                                 * math.cos(settled))),
                               rtol=1e-6)
