"""Rolling resistance (crushbed.engines.ball.rolling; issue 25 item 2) against closed forms: a
disc rolling to a stop on a floor, a disc held on an incline or rolling down it, its loss in the
energy budget, and the engines that refuse it.

A disc of mass m, inertia I = m R^2 / 2, rolling without slipping on a floor under a rolling
torque M = mu_r R* F_n (R* = R against a flat wall, F_n = m g cos(theta)): its kinetic energy
is (3/4) m v^2, and M takes M |w| = mu_r m g cos(theta) v of it, while gravity's slope
component gives m g sin(theta) v. So (3/2) m v a = m g (sin(theta) - mu_r cos(theta)) v:

- on the level it decelerates at (2/3) mu_r g and stops after 3 v0^2 / (4 mu_r g);
- on a slope it rolls down at (2/3) g (sin(theta) - mu_r cos(theta)) once tan(theta) > mu_r;
  below, it is held (the torque the friction force F_t R needs, m g sin(theta) R, is within
  mu_r R m g cos(theta)).
"""

from __future__ import annotations

import dataclasses
import importlib.util
import math

import numpy as np
import pytest
from conftest import floor, make_scene, material

from crushbed.cli import main
from crushbed.engines import make_engine
from crushbed.errors import SceneError
from crushbed.model import Damping
from crushbed.scenes.scene import load_scene
from crushbed.sim.simulation import Simulation

G, R, KN, MU_R = 10.0, 1.0, 1e6, 0.05
MODELS = ("epsd2", "cdt")
LAMMPS = pytest.mark.skipif(importlib.util.find_spec("lammps") is None,
                            reason="the lammps extra is not installed")
#: (engine, model): ball runs both models, LAMMPS EPSD2 (as rolling sds)
RUNS = [("ball", "epsd2"), ("ball", "cdt"), pytest.param("lammps", "epsd2", marks=LAMMPS)]


def _rolling_scene(scene, mu_r: float, model: str):
    """`scene` with every material's rolling friction mu_r, on rolling model `model`."""
    mats = tuple(dataclasses.replace(m, rolling_friction=mu_r) for m in scene.materials)
    return dataclasses.replace(scene, materials=mats, rolling_model=model)


def _disc_on_floor(model: str, v0: float = 0.0, slope: float = 0.0, mu_r: float = MU_R):
    """A disc resting on a floor (its overlap m g cos(slope) / k), rolling at v0 without
    slipping; the slope is gravity's tilt (its x component g sin(slope), down the slope +x)."""
    m = math.pi * R * R
    gx, gy = G * math.sin(slope), -G * math.cos(slope)
    rest = m * -gy / (KN / 2)
    scene = make_scene([[0.0, R - rest]], [R], v=[[v0, 0.0]], w=[-v0 / R], walls=[floor()],
                       materials=[material(kn=KN, friction=0.5)], gravity=(gx, gy),
                       frac=0.05, sample_interval=100, check_geometry=False)
    scene = dataclasses.replace(scene, damping=Damping(0.0, 0.3, 0.0))
    return _rolling_scene(scene, mu_r, model)


def _track(engine, steps: int, every: int = 10) -> tuple[np.ndarray, np.ndarray]:
    """The disc's x and vx every `every` steps for `steps` steps."""
    xs, vs = [], []
    for _ in range(steps // every):
        engine.step(every)
        d = engine.discs()
        xs.append(d["x"][0, 0])
        vs.append(d["v"][0, 0])
    return np.array(xs), np.array(vs)


@pytest.mark.parametrize("engine, model", RUNS)
def test_a_rolling_disc_stops_after_three_quarters_v0_squared_over_mu_r_g(engine, model):
    v0 = 1.0
    engine = make_engine(_disc_on_floor(model, v0), engine)
    t_stop = v0 / (2 / 3 * MU_R * G)
    x, vx = _track(engine, int(1.5 * t_stop / engine.dt))
    x -= engine.scene.bed.x[0, 0]
    want = 3 * v0**2 / (4 * MU_R * G)
    assert x.max() == pytest.approx(want, rel=1e-3)  # ball 1e-4, LAMMPS 2e-4 measured
    # it stopped there: what moves after t_stop is a rocking on the rolling spring (EPSD2),
    # or the constant torque's chatter (CDT), of a few thousandths of the speed it had
    late = slice(int(0.8 * len(x)), None)
    assert np.abs(vx[late]).max() < 0.02 * v0
    assert np.ptp(x[late]) < 1e-3 * want
    # the deceleration while it rolled: (2/3) mu_r g
    t = np.arange(1, len(vx) + 1) * 10 * engine.dt
    early = t < 0.8 * t_stop
    slope = np.polyfit(t[early], vx[early], 1)[0]
    assert slope == pytest.approx(-2 / 3 * MU_R * G, rel=1e-3)


@pytest.mark.parametrize("engine, model", RUNS)
def test_on_a_slope_the_disc_is_held_below_tan_theta_mu_r_and_rolls_above(engine, model):
    # below: tan(theta) = mu_r / 2. CDT holds it (to its chatter); EPSD2's spring winds up
    # by the torque it must hold, m g sin(theta) R, over k_r = 2.25 k_n mu_r^2 R^2 (k_n = KN/2,
    # disc and floor in series), and, undamped, rocks between no turn and twice that
    theta = math.atan(MU_R / 2)
    held = make_engine(_disc_on_floor(model, slope=theta), engine)
    x, _ = _track(held, int(2.0 / held.dt))
    x -= held.scene.bed.x[0, 0]
    free_fall = 0.5 * (2 / 3) * G * math.sin(theta) * 2.0**2  # with mu_r = 0: 0.33
    wind_up = math.pi * G * math.sin(theta) * R / (2.25 * KN / 2 * MU_R**2 * R**2)  # 2.8e-4
    if model == "epsd2":
        assert x.max() == pytest.approx(2 * wind_up, rel=0.02)
        assert x.mean() == pytest.approx(wind_up, rel=0.05)  # 3 % measured (a sampled rocking)
    assert np.abs(x).max() < 2e-3 * free_fall
    # above: tan(theta) = 2 mu_r; it rolls down at (2/3) g (sin - mu_r cos)
    theta = math.atan(2 * MU_R)
    rolls = make_engine(_disc_on_floor(model, slope=theta), engine)
    x, vx = _track(rolls, int(1.0 / rolls.dt))
    t = np.arange(1, len(vx) + 1) * 10 * rolls.dt
    a = np.polyfit(t[len(t) // 4:], vx[len(t) // 4:], 1)[0]
    assert a == pytest.approx(2 / 3 * G * (math.sin(theta) - MU_R * math.cos(theta)), rel=1e-3)


@pytest.mark.parametrize("model", MODELS)
def test_what_it_takes_is_loss_rolling_and_the_budget_closes(model):
    """The disc's kinetic energy, (3/4) m v0^2, all goes to loss_rolling (EPSD2's yield or
    CDT's work), and the budget closes."""
    v0 = 1.0
    scene = _disc_on_floor(model, v0)
    steps = int(1.2 * v0 / (2 / 3 * MU_R * G) / make_engine(scene, "ball").dt)
    h = Simulation(scene).run(steps).history()
    e0 = 0.75 * math.pi * R * R * v0**2
    lost = h["loss_rolling"] - h["loss_rolling"][0]
    assert lost[-1] == pytest.approx(e0, rel=2e-3)
    # (at rest CDT's torque chatters: a step's mid-step spin may run with it, by 1e-9 of e0)
    assert np.diff(lost).min() > -1e-6 * e0
    assert np.abs(h["energy_residual"] - h["energy_residual"][0]).max() < 1e-4 * e0
    assert "loss_rolling" not in Simulation(_disc_on_floor(model, v0, mu_r=0.0)).run(
        10).history()


def _rolling_overrides(name: str, model: str, mu_r: float = 0.1) -> dict:
    scene = load_scene(name)
    return {**{f"materials.{m.name}.rolling_friction": mu_r for m in scene.materials},
            "scene.rolling_model": model}


@pytest.mark.parametrize("name", ["standard", "roller_across"])
@pytest.mark.parametrize("model", MODELS)
def test_the_packaged_scenes_close_their_budget_with_rolling_resistance(name, model):
    """Disc-disc, disc-wall and disc-roller contacts (a roller spins against the discs it
    runs over) with rolling friction 0.1: the budget closes to 0.1 % of the bodies' work on
    the standard scene, 0.2 % under the roller (measured: standard 1.1e-4 on EPSD2, 7.6e-5 on
    CDT, 1.5e-4 without rolling resistance; roller_across 6.5e-4, 4.9e-4 and 9.1e-4), rolling
    resistance's share in it. (CDT's torque makes a stuck disc's spin reverse every step, which
    the slip and yield losses count exactly: linear_law.slip_loss.)"""
    h = Simulation(load_scene(name, _rolling_overrides(name, model))).run().history()
    work = sum(h[k][-1] - h[k][0] for k in h if k.startswith("work_"))
    rolled = h["loss_rolling"][-1] - h["loss_rolling"][0]
    bound = 1e-3 if name == "standard" else 2e-3
    assert np.abs(h["energy_residual"] - h["energy_residual"][0]).max() < bound * work
    assert 1e-3 * work < rolled < 0.6 * work


@pytest.mark.parametrize("model", MODELS)
def test_two_threads_give_the_serial_run_to_the_bit(model):
    import numba
    if numba.config.NUMBA_NUM_THREADS < 2:
        pytest.skip("numba has one thread here (NUMBA_NUM_THREADS): nothing to compare")
    ov = _rolling_overrides("roller_across", model)
    one, two = (Simulation(load_scene("roller_across", {**ov, "engine.ball.threads": t})).run(
        22000) for t in (1, 2))
    for key in ("_x", "_v", "_w", "_pmr", "_wmr", "_rmr", "_energy"):
        a, b = getattr(one.engine, key), getattr(two.engine, key)
        assert a.shape == b.shape and a.tobytes() == b.tobytes(), key


def test_a_restart_gives_the_uninterrupted_runs_outputs_byte_for_byte(tmp_path):
    """The rolling springs' torques (and the budget's rolling loss) are in the checkpoint."""
    whole, part = tmp_path / "whole", tmp_path / "part"
    sets = [a for k, v in _rolling_overrides("standard", "epsd2").items()
            for a in ("--set", f"{k}={v}")]
    args = ["run", "standard", "--no-figures", "--quiet", *sets, "--set", "scene.cycles=23000"]
    assert main([*args, "--out", str(whole), "--checkpoint-every", "22500"]) == 0
    ck = whole / "checkpoints" / "cycle_0022500"
    assert main([*args, "--restart", str(ck), "--out", str(part)]) == 0
    for f in ("history.csv", "events.csv", "bed_final.csv"):
        assert (part / f).read_bytes() == (whole / f).read_bytes(), f


@pytest.mark.parametrize("engine, model, law, what", [
    ("pymunk", "epsd2", "linear", "rolling resistance"),
    pytest.param("lammps", "cdt", "linear", "the constant-torque rolling model", marks=LAMMPS),
    pytest.param("lammps", "epsd2", "hertz_mindlin",
                 "rolling resistance under the hertz_mindlin contact law", marks=LAMMPS)])
def test_what_an_engine_cannot_run_it_refuses_by_name(engine, model, law, what):
    scene = dataclasses.replace(_disc_on_floor(model, 1.0), contact_law=law)
    with pytest.raises(SceneError, match=f"cannot run {what}") as e:
        make_engine(scene, engine)
    assert "\n" not in str(e.value) and "ball" in str(e.value)


def test_an_unknown_rolling_model_is_a_one_line_error(capsys):
    assert main(["run", "standard", "--set", "scene.rolling_model=epsd"]) != 0
    err = capsys.readouterr().err.strip()
    assert "rolling_model" in err and "epsd2" in err and "\n" not in err


def test_the_gear_lock_study_counts_a_feed_that_stops_as_locked(tmp_path):
    """scenarios.pinch_rolls --rolling-resistance: a feed whose flow over the last third is
    under half its mean is locked; the study runs at smoke size."""
    from scenarios import pinch_rolls

    steady = {"out_r": np.ones(30), "out_t": np.linspace(0.5, 29.5, 30), "time": 30.0}
    stopped = {**steady, "out_t": np.linspace(0.5, 19.5, 30)}
    assert pinch_rolls.late_flow_share(steady) == pytest.approx(1.0)
    assert pinch_rolls.late_flow_share(stopped) == 0.0
    assert pinch_rolls.main(
        ["--smoke", "--rolling-resistance", "0.1", "--workers", "1", "--out", str(tmp_path)]) == 0
    rows = (tmp_path / "pinch_rolling_table.md").read_text().splitlines()
    assert [r.split("|")[1].strip() for r in rows[2:4]] == ["0", "0.1"]


@pytest.mark.slow
@LAMMPS
def test_cross_check_against_lammps_on_the_standard_bed():
    """Smoke size of `benchmarks/compare_lammps.py --rolling 0.1`: one packing (seed 0) of the
    standard bed without breakage, rolling friction 0.1 on discs and walls (EPSD2; LAMMPS's
    rolling sds), its top-wall force at 20K, 22K and 23K cycles on LAMMPS at 2 sub-steps
    against ball's, within the band of the Hertz law's check (tests/test_hertz.py): 1.00-1.01
    measured here; the five-seed means agree to 1 % at 22K and 23K (docs/contact-laws.md)."""
    def forces(engine, substeps):
        scene = load_scene("standard", {
            **_rolling_overrides("standard", "epsd2"), "breakage.enabled": False,
            "scene.engine": engine, f"engine.{engine}.substeps": substeps})
        h = Simulation(scene).run().history()
        return np.array([h["top_force"][h["cycle"] == c][0] for c in (20000, 22000, 23000)])

    ratio = forces("lammps", 2) / forces("ball", 1)
    assert np.all((ratio > 0.9) & (ratio < 1.15)), ratio
