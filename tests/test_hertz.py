"""The Hertz-Mindlin contact law (crushbed.physics.hertz_law; issue 25 item 1) against its
closed forms, each derived here: a head-on impact's duration at three speeds, its restitution
the same at every speed, Mindlin's shear stiffness, the energy budget of a run, and what
refuses the law."""

from __future__ import annotations

import dataclasses
import importlib.util
import math

import numpy as np
import pytest
from numba import njit

from crushbed.engines import make_engine
from crushbed.engines.ball import law as kernel_law
from crushbed.errors import SceneError
from crushbed.model import Bed, disc_masses
from crushbed.physics import hertz_law, linear_law
from crushbed.scenes.scene import load_scene
from crushbed.sim.history import read_csv
from crushbed.sim.simulation import Simulation

E, NU, R = 1.0e9, 0.25, 10.0

SCENE = f"""\
[scene]
name = "hertz_impact"
cycles = 10
contact_law = "hertz_mindlin"

[materials.glass]
kn = 1.0e9
ks = 1.0e9
friction = 0.5
young = {E}
poisson = {NU}

[box]
x0 = 0.0
x1 = 400.0
y0 = 0.0
y1 = 200.0
material = "glass"

[bed]
material = "glass"
discs = [[188.0, 100.0, {R}], [212.0, 100.0, {R}]]

[damping]
global = 0.0
contact = 0.0

[timestep]
frac = 0.01

[motion]
velocity_cap = 0.0

[breakage]
enabled = false
"""


@pytest.fixture
def scene_file(tmp_path):
    path = tmp_path / "hertz.toml"
    path.write_text(SCENE)
    return path


@njit(cache=True)
def _contact(law, pa, pb, d, reff, vn, vt, mstar, fs_old, fn_old, h):
    n = d.shape[0]
    out = np.empty((7, n))
    for q in range(n):
        res = kernel_law.contact(law, pa, q, pb, q, d[q], reff[q], vn[q], vt[q], mstar[q],
                                 fs_old[q], fn_old[q], h)
        for c in range(7):
            out[c, q] = res[c]
    return out


def _settings(zeta: float):
    return hertz_law.HERTZ_MINDLIN.make_settings(
        dataclasses.make_dataclass("D", ["contact"])(zeta))


def test_the_compiled_law_is_its_numpy_reference_to_the_bit():
    """Contacts loading and unloading (fn_old above and below the normal spring now), new ones
    (fn_old 0), sticking and slipping."""
    rng = np.random.default_rng(5)
    n = 2000
    rows = lambda: np.column_stack([rng.uniform(1e8, 1e11, n), rng.uniform(0.0, 0.45, n),  # noqa: E731
                                    rng.uniform(0, 1, n), rng.uniform(0, 1e5, n)])
    pa, pb = rows(), rows()
    d, reff = rng.uniform(1e-4, 1e-1, n), rng.uniform(1.0, 10.0, n)
    vn, vt = rng.normal(0, 1, n), rng.normal(0, 1, n)
    mstar, fs_old = rng.uniform(1e3, 1e6, n), rng.normal(0, 1e6, n)
    fn_now = hertz_law.normal_force(pa, pb, d, reff)
    fn_old = fn_now * rng.choice([0.0, 0.5, 2.0], n)
    law = _settings(0.3)
    got = _contact(law, pa, pb, d, reff, vn, vt, mstar, fs_old, fn_old, 8e-3)
    want = hertz_law.force(law, pa, pb, d, reff, vn, vt, mstar, fs_old, fn_old, 8e-3)
    assert np.any(want[5] == 0.0) and np.any(want[5] > 0), "slipping and sticking both tried"
    for c, name in enumerate(("fn", "fs", "fn_t", "fs_t", "c_n", "c_s", "loss")):
        np.testing.assert_allclose(got[c], want[c], rtol=1e-13, atol=0, err_msg=name)
    np.testing.assert_array_equal(got[0], fn_now)
    assert np.all(want[6] >= 0.0)  # slip and the shear spring's changes only ever lose


def test_a_contact_of_no_overlap_carries_nothing_and_loses_its_shear_spring():
    """Two discs whose distance rounds to their radii's sum are in the pair list with an
    overlap of exactly 0: Hertz's contact has no area there, so no force and no dashpot (whose
    sqrt(m* fn / d) would be 0 / 0: a ZeroDivisionError in compiled code, found in a stiff
    run of benchmarks/rigid_limit.py), and a shear spring carried from the step before loses
    its energy fs^2 / (2 k_t0) as the contact goes, on both the kernel and the reference."""
    law = _settings(0.3)
    pa = np.array([[2.2e8, 0.25, 0.5, 0.0]] * 2)
    reff, fn_old, fs_old = np.array([5.0, 5.0]), np.array([0.0, 1e5]), np.array([0.0, 3e4])
    zero = np.zeros(2)
    got = _contact(law, pa, pa, zero, reff, np.ones(2), np.ones(2), np.full(2, 1e3), fs_old,
                   fn_old, 8e-3)
    want = hertz_law.force(law, pa, pa, zero, reff, np.ones(2), np.ones(2), np.full(2, 1e3),
                           fs_old, fn_old, 8e-3)
    e_star, g_star = hertz_law.moduli(pa[0], pa[0])
    a0 = math.sqrt(5.0 * (1e5 / (4 / 3 * e_star * math.sqrt(5.0))) ** (2 / 3))
    for c in range(6):
        assert np.all(got[c] == 0.0) and np.all(want[c] == 0.0)
    assert got[6][0] == want[6][0] == 0.0
    assert got[6][1] == pytest.approx(3e4**2 / (2 * 8 * g_star * a0), rel=1e-12)
    assert want[6][1] == pytest.approx(got[6][1], rel=1e-13)


def test_mindlin_shear_stiffness_is_8_g_star_a():
    """A sticking contact of a shear spring from zero: fs = k_t vt h with k_t = 8 G* a, G* =
    G / (2 (2 - nu)) for two bodies of one material (G = E / (2 (1 + nu))), a = sqrt(R* d)."""
    d, reff, vt, h = 1e-3, 5.0, 0.2, 1e-3
    row = np.array([[E, NU, 1.0, 0.0]])
    out = _contact(_settings(0.0), row, row, np.array([d]), np.array([reff]), np.zeros(1),
                   np.array([vt]), np.ones(1), np.zeros(1), np.zeros(1), h)
    g_star = E / (2 * (1 + NU)) / (2 * (2 - NU))
    a = math.sqrt(reff * d)
    assert out[1, 0] == pytest.approx(8 * g_star * a * vt * h, rel=1e-14)
    e_star = E / (2 * (1 - NU**2))
    assert out[0, 0] == pytest.approx(4 / 3 * e_star * a * d, rel=1e-14)  # Hertz's fn


def _impact(path, speed: float, zeta: float = 0.0, engine_name: str = "ball",
            wall: bool = False):
    """Two discs meeting head on at `speed` each (relative speed v0 = 2 speed), or one thrown
    at the floor at v0 = speed (`wall`), from a gap they close in about 50 steps: (contact
    duration, rebound speed / approach speed, m*, R*, E*, v0, dt)."""
    scene = load_scene(path, {"damping.contact": zeta})
    bed = scene.bed
    dt = make_engine(scene, "ball").dt
    m = disc_masses(scene.materials, bed.r, bed.material)[0]
    e_star = E / (2 * (1 - NU**2))  # two bodies of one material
    if wall:
        v0, m_star, r_star = speed, m, R
        x = np.array([[200.0, R + v0 * 50 * dt]])
        bed = Bed(x, bed.r[:1], bed.material[:1], v=[[0.0, -speed]])
    else:
        v0, m_star, r_star = 2 * speed, m / 2, R / 2
        gap = v0 * 50 * dt
        x = np.array([[200.0 - R - gap / 2, 100.0], [200.0 + R + gap / 2, 100.0]])
        bed = Bed(x, bed.r, bed.material, v=[[speed, 0.0], [-speed, 0.0]])
    engine = make_engine(dataclasses.replace(scene, bed=bed), engine_name)
    touching = 0
    for _ in range(20000):
        engine.step(1)
        x = engine.discs()["x"]
        apart = x[0, 1] - R if wall else np.hypot(*(x[1] - x[0])) - 2 * R
        if apart < 0:
            touching += 1
        elif touching:
            break
    v = engine.discs()["v"]
    rebound = v[0, 1] / speed if wall else (v[1, 0] - v[0, 0]) / v0
    return touching * dt, rebound, m_star, r_star, e_star, v0, dt


ENGINES = ["ball", pytest.param("lammps", marks=pytest.mark.skipif(
    importlib.util.find_spec("lammps") is None, reason="the lammps extra is not installed"))]


@pytest.mark.parametrize("engine", ENGINES)
@pytest.mark.parametrize("wall", [False, True], ids=["disc_on_disc", "disc_on_wall"])
def test_an_impact_lasts_hertz_s_time_at_three_speeds(scene_file, engine, wall):
    """m* d'' = -K d^(3/2), K = 4/3 E* sqrt(R*), from d' = v0: the overlap peaks at d_m =
    (5 m* v0^2 / (4 K))^(2/5), and the contact lasts t_c = 2 (d_m / v0) int_0^1 dx /
    sqrt(1 - x^(5/2)) = 2 (d_m / v0) (2/5) B(2/5, 1/2) = 2.868 (m*^2 / (R* E*^2 v0))^(1/5),
    longer at lower speeds; undamped, the bodies part at the speed they met. Two discs: m* =
    m / 2, R* = R / 2; a disc on a wall of its material: m* = m, R* = R (and LAMMPS takes the
    wall as the disc's material, E* = E / (2 (1 - nu^2)) either way)."""
    integral = 0.4 * math.gamma(0.4) * math.gamma(0.5) / math.gamma(0.9)
    times = []
    for speed in (0.25, 1.0, 4.0):
        duration, rebound, m_star, r_star, e_star, v0, dt = _impact(scene_file, speed,
                                                                    engine_name=engine,
                                                                    wall=wall)
        k = 4 / 3 * e_star * math.sqrt(r_star)
        d_m = (5 * m_star * v0**2 / (4 * k)) ** 0.4
        t_c = 2 * d_m / v0 * integral
        assert t_c == pytest.approx(2.868 * (m_star**2 / (r_star * e_star**2 * v0)) ** 0.2,
                                    rel=1e-3)
        assert duration == pytest.approx(t_c, abs=2 * dt)
        assert t_c > 100 * dt  # (the step resolves it)
        assert rebound == pytest.approx(1.0, abs=2e-3)
        times.append(duration)
    assert times[0] > times[1] > times[2]
    assert times[0] / times[2] == pytest.approx(16 ** 0.2, rel=0.01)  # t_c ~ v0^(-1/5)


@pytest.mark.parametrize("engine", ENGINES)
def test_an_impact_rebounds_alike_at_every_speed_with_the_linear_laws_restitution(scene_file,
                                                                                   engine):
    """Tsuji's dashpot c_n = beta sqrt(m* fn / d) scales with the Hertz spring, so the law has
    no scale of its own and its restitution does not depend on the speed (a linear dashpot on
    a Hertz spring would rebound less the slower the impact); beta is Marshall's fit for the
    linear law's restitution at the scene's damping.contact."""
    zeta = 0.3
    e = linear_law.restitution(zeta)
    rebounds = [_impact(scene_file, speed, zeta, engine)[1] for speed in (0.25, 1.0, 4.0)]
    assert max(rebounds) - min(rebounds) < 1e-3
    assert np.mean(rebounds) == pytest.approx(e, rel=0.005)  # Marshall's fit: 0.1 % here


def test_a_run_s_energy_budget_closes(tmp_path):
    """The standard scene on Hertz-Mindlin (no breakage): what the budget leaves unaccounted
    stays under 0.1 % of the top wall's work at every row."""
    scene = load_scene("standard", {"scene.contact_law": "hertz_mindlin",
                                    "materials.disc.young": 1e9, "materials.wall.young": 1e9,
                                    "breakage.enabled": False, "scene.cycles": 12000})
    sim = Simulation(scene, out=tmp_path).run()
    h = read_csv(tmp_path / "history.csv")
    work = np.asarray(h["work_top"]) - h["work_top"][0]
    residual = np.asarray(h["energy_residual"]) - h["energy_residual"][0]
    assert work[-1] > 0 and sim.engine.n == scene.bed.n
    assert np.abs(residual).max() < 1e-3 * work[-1]
    slip = np.asarray(h["loss_slip"])
    assert np.all(np.diff(slip) >= 0)  # slip and Mindlin's rescale only ever lose


def test_a_material_without_young_s_modulus_is_a_one_line_error(scene_file):
    with pytest.raises(SceneError) as e:
        load_scene(scene_file, {"materials.glass.young": 0.0})
    assert "materials.glass.young: the hertz_mindlin contact law needs" in str(e.value)
    assert "\n" not in str(e.value)


def test_the_rigid_engine_says_it_cannot_run_it(scene_file):
    scene = load_scene(scene_file)
    with pytest.raises(SceneError, match="cannot run the hertz_mindlin contact law") as e:
        make_engine(scene, "pymunk")
    assert "rigid bodies have no contact springs" in str(e.value)
    assert "use the ball or lammps engine" in str(e.value)
    assert "hertz_mindlin" in str(e.value) and "\n" not in str(e.value)


@pytest.mark.slow
@pytest.mark.skipif(importlib.util.find_spec("lammps") is None,
                    reason="the lammps extra is not installed")
def test_cross_check_against_lammps_on_the_standard_bed():
    """Smoke size of `benchmarks/compare_lammps.py --law hertz_mindlin`: one packing of the
    standard bed without breakage (E = 2.2e8: the linear law's FRAC step), its top-wall force
    at 20K, 22K and 23K cycles on LAMMPS at 2 sub-steps (where its explicit dashpots converge;
    docs/engines.md) against ball's, within the linear law's band for the same check
    (tests/test_lammps.py, CROSS_CHECK[2]): the five-seed means agree to 2 % (docs/contact-
    laws.md), the packings to 0.92-1.02."""
    def forces(engine, substeps):
        scene = load_scene("standard", {
            "breakage.enabled": False, "scene.engine": engine, "scene.contact_law": "hertz_mindlin",
            "materials.disc.young": 2.2e8, "materials.wall.young": 2.2e8,
            f"engine.{engine}.substeps": substeps})
        h = Simulation(scene).run().history()
        return np.array([h["top_force"][h["cycle"] == c][0] for c in (20000, 22000, 23000)])

    ratio = forces("lammps", 2) / forces("ball", 1)
    assert np.all((ratio > 0.9) & (ratio < 1.15)), ratio
