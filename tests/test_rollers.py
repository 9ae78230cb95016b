"""Rollers (model.Roller; engines/ball/roller_kernel.py, and circle bodies on pymunk; thesis
Ch. 7). The tests whose model both engines share run on both.

Closed forms derived here:

- The nip of a roll crusher. Two rolls of radius R, their surfaces a gap g apart, turning
  inwards; a disc of radius r > g / 2 resting on both touches each where the line from the roll's
  centre to the disc's makes an angle alpha with the line of the roll centres,
  cos(alpha) = (R + g/2) / (R + r). Each roll pushes on the disc with N along that line (its
  upward part N sin(alpha)) and, its surface sliding down past the disc, drags it down with
  mu N along the rim (its downward part mu N cos(alpha)). The disc is drawn in when
  2 N (mu cos(alpha) - sin(alpha)) > 0 whatever N is, i.e. when mu > tan(alpha); below that it
  sits on the rolls, under gravity, at N = m g / (2 (sin(alpha) - mu cos(alpha))).
- Rolling without slip: a roller turning at omega, free to move, pressed onto a bed it does not
  slip on, moves at omega R (its contact point is at rest).
- A free roller, without contacts, under gravity g: central differences give, after n steps of
  h, y = y0 - g h^2 n (n + 1) / 2 exactly (the velocity is taken at the half steps); Chipmunk,
  which moves a body before it updates its velocity, y0 - g h^2 n (n - 1) / 2.
- A disc meeting a free roller head on (no damping, no friction): momentum is conserved, and the
  velocities after are those of an elastic impact of masses m and M:
  v_disc = (m - M) / (m + M) v, v_roller = 2 m / (m + M) v.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from crushbed.engines import ENGINES as ENTRIES
from crushbed.engines import make_engine
from crushbed.errors import SceneError
from crushbed.model import Bed, Breakage, Cell, Damping, Material, Roller, Scene
from crushbed.scenes.generate import box_walls
from crushbed.scenes.scene import load_scene
from crushbed.sim.simulation import Simulation

KN = 1.5e9
R, r, GAP, G = 50.0, 10.0, 10.0, 10.0


def _mat(mu=0.5, density=2000.0):
    return Material("disc", kn=KN, ks=KN, friction=mu, cohesion=0.0, density=density)


def nip_scene(mu: float, omega: float = 0.02):
    """A disc of radius r resting on two rolls of radius R a gap GAP apart, under gravity."""
    cx = R + GAP / 2
    y = math.sqrt((R + r) ** 2 - cx**2)
    rolls = [Roller("left", [-cx, 0.0], R, 0, spin=-omega),
             Roller("right", [cx, 0.0], R, 0, spin=omega)]
    return Scene("nip", Bed(np.array([[0.0, y + 0.001]]), np.array([r]), 0), [], [_mat(mu)],
                 damping=Damping(0.5, 0.5), breakage=Breakage(enabled=False), rollers=rolls,
                 gravity=(0.0, -G), velocity_cap=None)


ENGINES = ["ball", "pymunk", pytest.param("lammps", marks=pytest.mark.skipif(
    not ENTRIES["lammps"].installed(), reason="the LAMMPS extra is not installed"))]


@pytest.mark.parametrize("engine", ENGINES)
def test_below_the_nip_friction_the_disc_rides_on_the_rolls_at_the_closed_form_force(engine):
    mu = 0.3
    alpha = math.acos((R + GAP / 2) / (R + r))
    assert math.tan(alpha) == pytest.approx(0.436, abs=1e-3) and mu < math.tan(alpha)
    eng = make_engine(nip_scene(mu), engine)
    eng.step(4000)
    y = eng.discs()["x"][0, 1]
    eng.step(4000)
    assert eng.discs()["x"][0, 1] == pytest.approx(y, abs=1e-6)  # at rest on the rolls
    fn = eng.contacts().fn
    assert len(fn) == 2 and fn[0] == pytest.approx(fn[1], rel=1e-6)
    m = math.pi * r**2 * 2000.0
    # the angle the disc settled at (the soft contacts' overlaps make it sit a little lower
    # than touching; the rigid solver's hardly at all)
    settled = math.asin(y / math.hypot(R + GAP / 2, y))
    assert fn[0] == pytest.approx(m * G / (2 * (math.sin(settled) - mu * math.cos(settled))),
                                  rel=1e-3)
    assert fn[0] == pytest.approx(m * G / (2 * (math.sin(alpha) - mu * math.cos(alpha))),
                                  rel=0.02)
    # the rolls' reports: each carries the disc's half of the weight upwards and its drag
    ro = eng.rollers()
    assert ro[0]["fy"] + ro[1]["fy"] == pytest.approx(-m * G, rel=1e-6)
    assert ro[0]["torque"] == pytest.approx(-ro[1]["torque"], rel=1e-6)  # (pymunk: 6e-8)


@pytest.mark.parametrize("engine", ENGINES)
def test_above_the_nip_friction_the_disc_is_drawn_in(engine):
    """tan(alpha) = 0.436 < mu = 0.6: the rolls draw the disc in whatever N is. A soft disc
    (ball, LAMMPS) is squeezed through the gap and falls out below; a rigid one (pymunk)
    cannot pass a gap narrower than itself and is wedged in, the rolls pressing it far harder
    than any equilibrium on top of them could (N grows without bound: 1e5 times the closed
    form of a disc riding at mu = 0.3)."""
    eng = make_engine(nip_scene(0.6), engine)
    y0 = eng.discs()["x"][0, 1]
    for _ in range(20):
        eng.step(500)
        if eng.discs()["x"][0, 1] < -2 * r:
            break
    m = math.pi * r**2 * 2000.0
    alpha = math.acos((R + GAP / 2) / (R + r))
    riding = m * G / (2 * (math.sin(alpha) - 0.3 * math.cos(alpha)))
    if engine != "pymunk":
        assert eng.discs()["x"][0, 1] < -2 * r  # through, and out below
    else:
        assert eng.discs()["x"][0, 1] < y0 - 0.1  # drawn down into the gap
        assert min(eng.contacts().fn) > 1e4 * riding


@pytest.mark.parametrize("engine", ENGINES)
def test_a_roller_rolling_without_slip_on_a_flat_bed_travels_omega_r(engine):
    """The bed: a row of discs on a floor, not spinning (engine option rotation = false), so
    that it is a flat, bumpy surface the roller grips (friction 0.9), not a row of bearings.
    The roller turns at omega (kinematic), free to move, pressed down with 2e7."""
    n, rb, omega = 100, 5.0, -0.02
    x = np.array([[rb + 2 * rb * i, rb] for i in range(n)])
    ro = Roller("roll", [300.0, 2 * rb + R], R, 0, spin=omega, translate="free",
                rotate="kinematic", force=[0.0, -2e7])
    scene = Scene("roll", Bed(x, np.full(n, rb), 0), box_walls(0.0, 2 * rb * n, 0.0, 200.0, 0),
                  [_mat(0.9)], damping=Damping(0.5, 0.5), breakage=Breakage(enabled=False),
                  rollers=[ro], velocity_cap=None, engine_options={"rotation": False})
    eng = make_engine(scene, engine)
    eng.step(2000)
    x0 = eng.rollers()[0]["x"]
    eng.step(20000)
    speed = (eng.rollers()[0]["x"] - x0) / (20000 * eng.dt)
    assert speed == pytest.approx(-omega * R, rel=0.005)


@pytest.mark.parametrize("engine", ENGINES)
def test_kinematic_and_free_rollers_move_as_their_closed_forms_say(engine):
    bed = Bed(np.array([[0.0, 0.0]]), np.array([1.0]), 0)
    kin = Roller("kin", [100.0, 0.0], 10.0, 0, velocity=[1.0, -2.0], spin=0.3)
    free = Roller("free", [300.0, 0.0], 10.0, 0, translate="free", rotate="free", torque=5.0e4)
    scene = Scene("free", bed, [], [_mat()], rollers=[kin, free], gravity=(0.0, -G),
                  breakage=Breakage(enabled=False), velocity_cap=None)
    eng = make_engine(scene, engine)
    n, h = 1000, eng.dt
    eng.step(n)
    a, b = eng.rollers()
    assert (a["x"], a["y"], a["angle"]) == pytest.approx((100 + n * h, -2 * n * h, 0.3 * n * h),
                                                         rel=1e-12)
    # central differences (ball, and LAMMPS's callback) update the velocity, then the
    # position; Chipmunk moves the bodies first, so its fall is one step behind: k (k - 1) / 2
    # after k steps (LAMMPS takes 2 a cycle here: its sub-steps at friction 0.5)
    k, hs = n * eng.substeps // eng.cycles_per_step, h * eng.cycles_per_step / eng.substeps
    steps = k * (k - 1) if engine == "pymunk" else k * (k + 1)
    assert b["y"] == pytest.approx(-G * hs * hs * steps / 2, rel=1e-12)
    mass, inertia = free.body_mass(scene.materials)
    assert mass == pytest.approx(math.pi * 100 * 2000.0) and inertia == pytest.approx(
        0.5 * mass * 100)
    assert b["spin"] == pytest.approx(5.0e4 / inertia * n * h, rel=1e-12)


@pytest.mark.parametrize("engine", ENGINES)
def test_a_disc_meeting_a_free_roller_head_on_keeps_the_momentum_of_an_elastic_impact(engine):
    v = 1.0
    bed = Bed(np.array([[0.0, 0.0]]), np.array([r]), 0, v=np.array([[v, 0.0]]))
    ro = Roller("ball", [r + R + 1.0, 0.0], R, 0, translate="free", rotate="free",
                mass=3.0 * math.pi * r * r * 2000.0)
    scene = Scene("hit", bed, [], [_mat(0.0)], rollers=[ro], damping=Damping(0.0, 0.0),
                  breakage=Breakage(enabled=False), velocity_cap=None)
    eng = make_engine(scene, engine)
    m, big = math.pi * r * r * 2000.0, ro.mass
    for _ in range(40):
        eng.step(50)
        p = m * eng.discs()["v"][0, 0] + big * eng.rollers()[0]["vx"]
        assert p == pytest.approx(m * v, rel=1e-9)
    assert eng.discs()["v"][0, 0] == pytest.approx((m - big) / (m + big) * v, rel=0.01)
    assert eng.rollers()[0]["vx"] == pytest.approx(2 * m / (m + big) * v, rel=0.01)


def test_a_roller_across_a_bed_reports_its_load_and_the_budget_closes(tmp_path):
    text = """
[scene]
name = "roll"
cycles = 20000
[materials.disc]
kn = 1.5e9
ks = 1.5e9
friction = 0.5
cohesion = 0.0
density = 2000.0
[box]
x0 = 25.0
x1 = 475.0
y0 = 25.0
y1 = 275.0
material = "disc"
[bed]
material = "disc"
region = [26.0, 474.0, 26.0, 150.0]
sizes = [[10.0, 60]]
[[roller]]
name = "roll"
centre = [100.0, 220.0]
radius = 50.0
material = "disc"
rotate = "free"
[[loading]]
cycle = 0
wall = "roll"
velocity = [0.5, -0.3]
[breakage]
enabled = false
"""
    (tmp_path / "roll.toml").write_text(text)
    # at half the scene's step: the residual is the step's error of contacts that turn round
    # the free roller's rim as it rolls (1.3e-3 of its work at the scene's step, 2.5e-4 at
    # half, 8e-5 at a quarter, measured), not a term the budget leaves out
    scene = load_scene(tmp_path / "roll.toml", {"engine.ball.substeps": 2})
    sim = Simulation(scene, out=tmp_path / "out").run()
    h = sim.history()
    assert h["roller_roll_fy"][-1] > 0  # the bed pushes it up
    assert h["roller_roll_spin"][-1] < 0  # dragged along the bed's top: clockwise
    assert h["work_roll"][-1] > 0
    assert abs(h["energy_residual"][-1]) < 1e-3 * h["work_roll"][-1]
    c = sim.engine.contacts()
    assert np.any(c.other == -1 - 4)  # the roller's contacts, after the four walls
    assert "roller_roll_power" in (tmp_path / "out" / "history.csv").read_text().splitlines()[1]


def test_bad_rollers_are_one_line_errors():
    bed = Bed(np.array([[0.0, 0.0]]), np.array([5.0]), 0)
    a = Roller("a", [100.0, 0.0], 20.0, 0)
    with pytest.raises(SceneError, match="rollers 'a' and 'b' overlap by 10"):
        Scene("s", bed, [], [_mat()], rollers=[a, Roller("b", [130.0, 0.0], 20.0, 0)])
    with pytest.raises(SceneError, match="roller 'a' and wall 'bottom' overlap"):
        Scene("s", bed, box_walls(-50.0, 200.0, -10.0, 100.0, 0), [_mat()], rollers=[a],
              top_wall="top")
    with pytest.raises(SceneError, match=r"disc 0 \(x=0, y=0, r=5\) overlaps roller 'c' by 3"):
        Scene("s", bed, [], [_mat()], rollers=[Roller("c", [22.0, 0.0], 20.0, 0)])
    with pytest.raises(SceneError, match="a wall or roller of that name exists"):
        Scene("s", bed, box_walls(-50.0, 200.0, -50.0, 100.0, 0), [_mat()],
              rollers=[Roller("top", [100.0, 40.0], 5.0, 0)], top_wall="top")
    with pytest.raises(SceneError, match="rollers in a periodic cell are not built"):
        Scene("s", bed, [], [_mat()], rollers=[a],
              cell=Cell(x0=-60.0, x1=300.0, y0=-60.0, y1=60.0))
    with pytest.raises(SceneError, match="radius must be positive"):
        Roller("d", [0.0, 0.0], -1.0, 0)
    with pytest.raises(SceneError, match="translate must be one of kinematic, free"):
        Roller("d", [0.0, 0.0], 1.0, 0, translate="rolling")


@pytest.mark.skipif(not ENTRIES["lammps"].installed(), reason="the LAMMPS extra is not "
                                                                "installed")
def test_what_lammps_cannot_run_against_a_roller_is_named():
    scene = nip_scene(0.3)
    scene = dataclasses.replace(scene, materials=[dataclasses.replace(scene.materials[0],
                                                                      rolling_friction=0.1)])
    with pytest.raises(SceneError, match="roller 'left': the LAMMPS engine cannot run rolling "
                                         "resistance between it and material 'disc'"):
        make_engine(scene, "lammps")


def test_the_roller_across_the_standard_bed_scene():
    """crushbed/data/roller_across.toml: the roller comes down onto the settled bed and is
    drawn across its top (kinematic path: x = 100 + 1.5 (t - t_8000)), turning, on the whole,
    clockwise as the bed drags it, the bed pushing it up; breakage where it presses hardest."""
    sim = Simulation(load_scene("roller_across")).run()
    ro = sim.engine.rollers()[0]
    dt = sim.engine.dt
    assert ro["x"] == pytest.approx(100.0 + 1.5 * 15000 * dt, rel=1e-9)
    h = sim.history()
    # on the whole clockwise (rolling to the right), though the loose bed under it shifts
    assert np.median(h["roller_roller_spin"][h["cycle"] > 10000]) < 0
    assert h["roller_roller_fy"].max() > 1e8 and h["work_roller"][-1] > 0
    assert sim.n_broken >= 1


@pytest.mark.parametrize("engine", ENGINES)
def test_a_restart_keeps_a_rollers_motion_and_its_drive(tmp_path, engine):
    """A roller free to move but turned at a prescribed spin, its spin changed by a loading
    step before the checkpoint: the restarted run goes on at the new spin, from where the
    roller was."""
    bed = Bed(np.array([[0.0, 0.0]]), np.array([1.0]), 0)
    ro = Roller("r", [100.0, 0.0], 10.0, 0, translate="free", rotate="kinematic", spin=0.1)
    scene = Scene("r", bed, [], [_mat()], rollers=[ro], gravity=(0.0, -G),
                  breakage=Breakage(enabled=False), velocity_cap=None, engine=engine)
    sim = Simulation(scene)
    sim.run(500)
    sim.engine.set_roller_motion(0, [0.0, 0.0], 0.7)
    sim.run(10)
    path = sim.save_checkpoint(tmp_path / "ck")
    again = Simulation.from_checkpoint(path, scene)
    again.engine.step(100)
    sim.engine.step(100)
    a, b = sim.engine.rollers()[0], again.engine.rollers()[0]
    assert b["spin"] == pytest.approx(0.7) and a["spin"] == pytest.approx(0.7)
    assert (b["x"], b["y"], b["angle"]) == pytest.approx((a["x"], a["y"], a["angle"]),
                                                         rel=1e-9)


@pytest.mark.parametrize("fines", ["tracked", "explicit"])
def test_the_pieces_of_a_disc_pressed_on_a_roll_go_no_deeper_into_it(fines):
    """Issue 23 row 15: the pieces of a broken disc are laid clear of a roller as of a wall:
    a fragment or a fine overlaps the roll by no more (of its own radius) than its parent did
    (the relaxation's limit; the parent here touches nothing else). A disc pressed 10 % of
    its radius into a roll, whose strength it exceeds at once."""
    from crushbed.scenes.builder import SceneBuilder

    R, r, depth = 100.0, 10.0, 0.10
    scene = (SceneBuilder("pressed")
             .material("m", 1e6, friction=0.5, density=1.0)
             .roller("roll", [0.0, 0.0], R, material="m")
             .bed([[0.0, R + r + 1.0]], [r], material="m")
             .breakage(criterion="contact_force", strength=1.0, interval=1,
                       min_diameter=4.0, fines=fines)
             .damping(global_=0.0, contact=0.0).velocity_cap(0.0)
             .cycles(1).build())
    sim = Simulation(scene)
    pressed = sim.engine.portable_state()  # a scene may not start pressed: the engine may
    pressed["x"][0, 1] = R + r * (1.0 - depth)
    sim.engine.load_portable(pressed)
    # its spring's energy came from nowhere the budget knows: the energy check would stop it
    from crushbed.sim.checks import EnergyCheck

    sim.operations.checks = [c for c in sim.operations.checks if not isinstance(c, EnergyCheck)]
    sim.run(1)
    assert sim.n_broken == 1 and sim.engine.n > 1
    d = sim.engine.discs()
    over = (R + d["r"] - np.hypot(*d["x"].T)) / d["r"]
    assert over.max() <= depth + 1e-9
