"""Physics of the engines: impacts, friction, damping, force balance (thesis ch. 3, SPEC 2-3).

Each test runs on every engine (the `engine` fixture). Tolerances are stated per test; for the
ball engine they are set by the timestep (a contact lasts ~60-300 steps here).
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from conftest import ceiling, floor, make_scene, material, run_until_apart

from crushbed.engines import make_engine
from crushbed.physics.stress import plane_sweep
from crushbed.sim.simulation import Simulation


@pytest.mark.parametrize("zeta", [0.0, 0.1, 0.3, 0.6])
def test_head_on_collision(engine, zeta):
    """Two equal discs, head on: duration pi / (omega sqrt(1 - zeta^2)), omega = sqrt(k/m*),
    restitution exp(-pi zeta / sqrt(1 - zeta^2)), momentum conserved.

    The dashpot sees the half-step velocity v(n-1/2), a lag that shifts e by about
    pi zeta omega dt; FRAC = 0.002 (omega dt = 0.0045) keeps that under 1 %."""
    scene = make_scene([[0, 0], [2.05, 0]], [1.0, 1.0], v=[[1.0, 0], [-1.0, 0]],
                       materials=[material(kn=1e6, density=1.0)], zeta=zeta, frac=0.002)
    eng = make_engine(scene, engine)
    p0 = (np.pi * eng.discs()["v"]).sum(axis=0)
    steps = run_until_apart(eng)
    d = eng.discs()
    mass = np.pi  # r = 1, density 1
    mstar = mass / 2
    k = 0.5e6  # series combination of two 1e6 bodies
    omega = math.sqrt(k / mstar)
    duration = math.pi / (omega * math.sqrt(1 - zeta**2))
    if engine == "pymunk":
        # A rigid contact has no stiffness: the whole impulse acts in one step.
        assert steps == 1
    else:
        assert steps * eng.dt == pytest.approx(duration, abs=2 * eng.dt)
    e = math.exp(-math.pi * zeta / math.sqrt(1 - zeta**2))
    assert d["v"][1, 0] - d["v"][0, 0] == pytest.approx(2.0 * e, rel=0.01)
    np.testing.assert_allclose((mass * d["v"]).sum(axis=0), p0, atol=1e-12)
    np.testing.assert_allclose(d["w"], 0.0, atol=1e-12)


def _wall_impact(engine, mu, vt, zeta=0.0, mu_wall=None):
    """A disc hits the floor with normal speed 1 and tangential speed vt; returns the velocity
    and spin after the impact and the fraction of contact steps spent on the Coulomb limit.
    The floor has friction mu_wall (default mu); the pair's is the smaller (SPEC 2)."""
    mats = [material(kn=1e7, friction=mu, density=1.0)]
    if mu_wall is not None:
        mats.append(material(kn=1e7, friction=mu_wall, density=1.0, name="wall"))
    scene = make_scene([[0, 1.001]], [1.0], v=[[vt, -1.0]], walls=[floor(mat=len(mats) - 1)],
                       materials=mats, zeta=zeta, frac=0.01)
    mu = min(mu, mu_wall if mu_wall is not None else mu)
    eng = make_engine(scene, engine)
    on_limit = steps = 0
    for _ in range(20000):
        eng.step(1)
        c = eng.contacts()
        if len(c):
            steps += 1
            on_limit += bool(np.abs(c.fs[0]) >= mu * c.fn[0] * (1 - 1e-12))
        elif steps:
            break
    d = eng.discs()
    return d["v"][0], d["w"][0], on_limit / steps


def test_oblique_impact_slides(engine):
    """Low friction: the contact slips throughout, so the tangential impulse is exactly mu times
    the normal one (zeta = 0: the normal impulse is all elastic): dv_t = -mu dv_n."""
    mu = 0.1
    v1, w1, slipping = _wall_impact(engine, mu, vt=1.0)
    dvn = v1[1] - (-1.0)
    dvt = v1[0] - 1.0
    assert slipping == 1.0  # on the Coulomb limit at every step
    assert dvn == pytest.approx(2.0, rel=0.01)  # elastic bounce
    assert dvt == pytest.approx(-mu * dvn, rel=0.01)
    # the friction impulse J_t = m dv_t acts at the bottom of the disc: I dw = R J_t
    inertia = 0.5 * np.pi
    assert w1 == pytest.approx(np.pi * dvt / inertia, rel=0.01)


@pytest.mark.parametrize("mu_disc, mu_wall", [(0.1, 0.8), (0.8, 0.1)])
def test_pair_friction_is_the_smaller(engine, mu_disc, mu_wall):
    """BALL uses the smaller friction of a pair; pymunk multiplies the shapes' values, so the
    engine must override unequal pairs: the slide obeys mu = 0.1 either way round."""
    v1, _, slipping = _wall_impact(engine, mu_disc, vt=1.0, mu_wall=mu_wall)
    assert slipping == 1.0
    assert v1[0] - 1.0 == pytest.approx(-0.1 * (v1[1] + 1.0), rel=0.01)


def test_oblique_impact_sticks(engine):
    """High friction: the contact sticks (it slips only in the first and last few steps, where
    Fn is near zero), the tangential impulse stays well below mu times the normal one, and the
    angular momentum about the contact point, I w - m R v_t, is conserved (all forces act at
    the contact), to within overlap / R ~ 1e-3 of the lever arm."""
    mu = 1.0
    v1, w1, slipping = _wall_impact(engine, mu, vt=0.5)
    assert slipping < 0.1
    assert abs(v1[0] - 0.5) < 0.5 * mu * (v1[1] + 1.0)
    m, inertia = np.pi, 0.5 * np.pi
    L0 = 0.0 - m * 1.0 * 0.5
    L1 = inertia * w1 - m * 1.0 * v1[0]
    assert L1 == pytest.approx(L0, rel=0.01)


def test_global_damping_decay(engine):
    """A free disc under mass-proportional damping alpha: exp(-alpha t). The ball engine's
    central differences give v_n = v0 ((1 - a h/2)/(1 + a h/2))^n (eq. 3.4), exp(-alpha t) to
    O(h^2); pymunk's Space.damping = exp(-alpha) gives exp(-alpha t) exactly."""
    alpha = 0.5
    scene = make_scene([[0, 0]], [1.0], v=[[1.0, 0.0]], w=[2.0], alpha=alpha, frac=0.2)
    eng = make_engine(scene, engine)
    n = 1000
    eng.step(n)
    h = eng.dt
    factor = ((1 - alpha * h / 2) / (1 + alpha * h / 2)) ** n
    if engine == "pymunk":
        factor = math.exp(-alpha * n * h)
    d = eng.discs()
    assert d["v"][0, 0] == pytest.approx(factor, rel=1e-9)
    assert d["w"][0] == pytest.approx(2.0 * factor, rel=1e-9)
    assert factor == pytest.approx(math.exp(-alpha * n * h), rel=1e-4)


def test_velocity_cap(engine):
    """Thesis 5.8.3: each velocity component is clamped to +-cap after the update."""
    scene = make_scene([[0, 0]], [1.0], gravity=(3.0, -50.0), vcap=5.0, frac=0.2)
    eng = make_engine(scene, engine)
    eng.step(int(1.0 / eng.dt))
    v = eng.discs()["v"][0]
    assert v[1] == pytest.approx(-5.0)
    assert v[0] == pytest.approx(min(3.0 * eng.dt * int(1.0 / eng.dt), 5.0), rel=1e-9)


def test_disc_between_plates_soft_contact():
    """Ball engine only: a disc squeezed between two plates by a set overlap d carries
    P = k d / 2 on each contact (series stiffness), the walls feel +-P, and the plane sweep gives
    S22 = -P/2R at ANGMAX = 90 (thesis 4.1.1). A rigid solver (pymunk) has no contact
    stiffness, so a prescribed overlap defines no force there: the loaded-platen test below
    checks the same sweep on both engines."""
    R, d = 1.0, 0.01
    mat = material(kn=1e6, friction=0.5, density=1.0)
    walls = [floor(y=-R + d / 2), ceiling(y=R - d / 2)]
    scene = make_scene([[0.0, 0.0]], [R], walls=walls, materials=[mat], zeta=0.5, frac=0.1,
                       check_geometry=False)  # pressed by d at the start, on purpose
    eng = make_engine(scene, "ball")
    eng.step(200)
    c = eng.contacts()
    P = 0.5e6 * d / 2  # each contact overlaps by d/2
    np.testing.assert_allclose(c.fn, P, rtol=1e-9)
    np.testing.assert_allclose(eng.wall_forces()[:, 1], [-P, P], rtol=1e-9)
    sw = plane_sweep(c, np.array([R]))
    assert sw.angle_max[0] == 90.0
    assert sw.s22_max[0] == pytest.approx(-P / (2 * R), rel=1e-9)


def test_disc_under_a_loaded_platen(engine):
    """A disc between the floor and a spring platen (model.Platen) whose driver has moved 0.02
    down and stopped: at rest both contacts carry the spring's force P = K (travel - u), u the
    platen's own travel, and the sweep gives S22 = -P/2R (thesis 4.1.1)."""
    from crushbed.model import LoadStep, Platen

    R, K, v = 1.0, 1e4, 0.5
    mat = material(kn=1e6, friction=0.5, density=1.0)
    walls = [floor(y=-R), ceiling(y=R, name="top")]
    scene = make_scene([[0.0, 0.0]], [R], walls=walls, materials=[mat], zeta=0.5, alpha=2.0,
                       frac=0.1, top_wall="top", platen=Platen("top", "spring", K, 1.0, 1.0),
                       loading=[LoadStep(0, "top", (0.0, -v))])
    eng = make_engine(scene, engine)
    eng.set_wall_motion(1, (0.0, -v), 0.0)
    travel_cycles = round(0.02 / (v * eng.dt))
    eng.step(travel_cycles)
    eng.set_wall_motion(1, (0.0, 0.0), 0.0)
    eng.step(40000)
    travel = travel_cycles * eng.dt * v
    u = R - eng.wall_segments()[1][0][1]
    P = K * (travel - u)
    c = eng.contacts()
    assert len(c) == 2
    np.testing.assert_allclose(c.fn, P, rtol=1e-3)
    assert P > 0.5 * K * travel
    sw = plane_sweep(c, np.array([R]))
    assert sw.angle_max[0] == 90.0
    assert sw.s22_max[0] == pytest.approx(-P / (2 * R), rel=1e-3)


def test_dt_of_the_standard_bed(engine):
    """rho = 2000, r_min = 10, k = 1.5e9, FRAC = 0.2 give the thesis's 8.187e-3 (SPEC 3)."""
    from crushbed.scenes.scene import load_scene

    eng = make_engine(load_scene("standard"), engine)
    assert eng.dt == pytest.approx(8.187e-3, abs=5e-7)


def test_settled_bed_is_in_force_and_moment_balance(engine):
    """A small bed compressed through the spring platen and then held still: each disc's
    contact forces and moments sum to (nearly) zero, and the forces on the walls cancel (the
    side walls' friction carries part of the top wall's load, so top and bottom normal forces
    differ by that). The platen keeps the load physical on the rigid engine too.

    FRAC = 0.1, not the thesis's 0.2: with friction, a small disc held by five or six contacts
    has a tangential mode near omega^2 = 3 k_s n / m (rotation adds to translation), which puts
    FRAC = 0.2 at the edge of the explicit scheme's stable range once contact damping is on; at
    0.2 this bed keeps ringing (kinetic energy ~1e2 after 40,000 cycles, measured) instead of
    settling."""
    from crushbed.model import LoadStep, Platen
    from crushbed.physics.timestep import frac_step
    from crushbed.scenes.generate import box_walls, place_discs
    from crushbed.sim.simulation import Simulation

    x, r = place_discs([(3.0, 7), (2.0, 16)], (1, 29, 1, 29), seed=4)
    mat = material(kn=1e6, friction=0.3, density=1.0)
    frac = 0.1
    n = round(14.2 / (2.0 * frac_step(4 * np.pi, 1e6, frac)))  # 14.2 units of driver travel
    scene = make_scene(x, r, walls=box_walls(0, 30, 0, 30, 0), materials=[mat], zeta=0.3,
                       alpha=0.5, frac=frac, top_wall="top", platen=Platen("top", "spring", 2e5),
                       loading=[LoadStep(0, "top", (0.0, -2.0)), LoadStep(n, "top", (0, 0))])
    sim = Simulation(scene, engine=engine)
    sim.run(n)
    # the bed must have jammed before the wall stops, or there is nothing to test
    assert sim.wall_normal_forces()[2] > 0
    sim.run(6 * n)
    assert sim.rows[-1]["kinetic_energy"] < 1e-12 * sim.wall_normal_forces()[2]
    c = sim.engine.contacts()
    d = sim.engine.discs()
    f = c.force_on_disc()
    net = np.zeros((len(d["r"]), 2))
    np.add.at(net, c.disc, f)
    mom = np.zeros(len(d["r"]))
    np.add.at(mom, c.disc, c.fs * d["r"][c.disc])
    scale = np.mean(c.fn)
    loaded = np.bincount(c.disc, minlength=len(d["r"])) >= 2
    assert loaded.sum() >= 10
    assert np.max(np.hypot(net[loaded, 0], net[loaded, 1])) < 1e-3 * scale
    assert np.max(np.abs(mom[loaded]) / d["r"][loaded]) < 1e-3 * scale
    # the bed as a whole: the walls' forces (normal and friction) cancel
    bottom, right, top, left = sim.wall_normal_forces()
    assert top > scale
    total = sim.engine.wall_forces().sum(axis=0)
    assert np.hypot(*total) < 1e-3 * top


def test_ball_options_substeps_and_rotation():
    """substeps = 2 is the same physics on a finer step (the impact's restitution agrees to the
    step's error); rotation = false holds spins at 0, so a sliding impact leaves no spin."""
    mat = material(kn=1e7, friction=0.1, density=1.0)

    def impact(**opts):
        scene = make_scene([[0, 1.001]], [1.0], v=[[1.0, -1.0]], walls=[floor()],
                           materials=[mat], zeta=0.3, frac=0.02, engine_options=opts)
        eng = make_engine(scene, "ball")
        eng.step(400)
        return eng.discs()

    one, two, still = impact(), impact(substeps=2), impact(rotation=False)
    e = math.exp(-math.pi * 0.3 / math.sqrt(1 - 0.09))
    for d in (one, two):
        assert d["v"][0, 1] == pytest.approx(e, rel=0.02)
    assert abs(two["v"][0, 1] - e) < abs(one["v"][0, 1] - e)
    assert one["w"][0] != 0.0 and still["w"][0] == 0.0



def test_pymunk_takes_any_cycles_per_step_ending_a_stretch_with_a_shorter_step():
    """cycles_per_step k need not divide the stretches the run asks for: a stretch of 7 cycles
    at k = 3 is two steps of 3 cycles and one of 1. A disc falling freely under gravity g
    shows it exactly: Chipmunk moves a body, then adds the step's forces (x += v h, then
    v += g h), so after the steps h_1..h_n its speed is g (h_1 + ... + h_n) = g t whatever the
    split, and its fall is the sum of v_before h over the steps, which the test replays with
    the stretch's step lengths (3, 3, 1) x dt."""
    g, r, k, stretch, n = 10.0, 1.0, 3, 7, 10
    scene = make_scene([[0.0, 0.0]], [r], gravity=(0.0, -g), sample_interval=stretch,
                       engine_options={"pymunk": {"cycles_per_step": k}})
    sim = Simulation(scene, engine="pymunk").run(n * stretch)
    dt = sim.engine.dt
    v = y = 0.0
    for _ in range(n):
        for cycles in (3, 3, 1):
            h = cycles * dt
            y += v * h
            v -= g * h
    d = sim.engine.discs()
    assert sim.cycle == n * stretch and sim.time == pytest.approx(n * stretch * dt, rel=1e-12)
    assert d["v"][0, 1] == pytest.approx(-g * n * stretch * dt, rel=1e-12) == v
    assert d["x"][0, 1] == pytest.approx(y, rel=1e-9)
