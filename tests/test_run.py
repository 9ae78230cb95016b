"""The run loop: breakage in the loop, mass balance, checkpoints, failures that keep outputs."""

from __future__ import annotations

import dataclasses
import json

import numpy as np
import pytest
from conftest import floor, make_scene, material

from crushbed.engines import make_engine
from crushbed.errors import SceneError, SimulationError
from crushbed.model import Breakage, Strength, Timestep
from crushbed.scenes.scene import load_scene
from crushbed.sim.history import read_csv
from crushbed.sim.simulation import Simulation


def squeezed_bed(seed=0, cycles=2000, **breakage):
    """The standard bed, pre-compressed: a short run of the standard scene starting from a bed
    whose top wall is already low, so breaks come within a few thousand cycles (smoke size)."""
    scene = load_scene("standard", {"scene.seed": seed, "scene.cycles": cycles})
    b = dataclasses.replace(scene.breakage, **breakage)
    scene.breakage = b
    return scene


@pytest.fixture(scope="module")
def consolidated(tmp_path_factory):
    """The standard scene run without breakage to 20,000 cycles (jammed, just before the first
    breaks), checkpointed: the thesis's 'saved for future use' bed (5.3)."""
    out = tmp_path_factory.mktemp("consolidate")
    scene = load_scene("standard", {"breakage.enabled": False})
    sim = Simulation(scene, out=out)
    sim.run(20000)
    return sim.save_checkpoint(out / "consolidated"), out


def test_breakage_steps_at_check_cycles_and_area_balances(consolidated, engine):
    ckpt, _ = consolidated
    scene = load_scene("standard", {"scene.engine": engine})
    sim = Simulation.from_checkpoint(ckpt, scene)
    sim.run(2500)
    h = sim.history()
    assert sim.n_broken > 0, "the standard bed at 20K-22.5K cycles should break (thesis 5.3)"
    # breaks happen at check cycles only, and the disc count steps up in the first history row
    # at or after one (rows every 100 cycles, checks every 250)
    assert all(e["cycle"] % scene.breakage.interval == 0 for e in sim.events)
    grew = np.flatnonzero(np.diff(h["n_discs"]) != 0) + 1
    checks = {e["cycle"] for e in sim.events}
    assert all(any(0 <= c - k < scene.sample_interval for k in checks) for c in h["cycle"][grew])
    assert np.all(np.diff(h["n_discs"]) % 3 == 0)  # each break: one disc becomes four
    # area: discs + fines = the initial bed, to rounding
    np.testing.assert_allclose(h["disc_area"] + h["fines_area"], sim.initial_area, rtol=1e-12)
    assert h["fines_area"][-1] == pytest.approx(
        sum(np.pi * e["r"] ** 2 * 5 / 18 for e in sim.events), rel=1e-12)
    # fragments are smaller: the timestep policy split each cycle so that the step still
    # follows FRAC for the new smallest disc
    eng = sim.engine
    if engine == "ball":
        d = eng.discs()
        m_min = np.pi * d["r"].min() ** 2 * 2000.0
        assert eng.dt / eng.substeps <= 0.2 * 2 * np.sqrt(m_min / 1.5e9) * (1 + 1e-9)


def test_restart_is_bit_for_bit(consolidated, tmp_path):
    """Run 2,500 cycles straight, or 1,500 + checkpoint + a fresh Simulation + 1,000: the same
    bits, breakage included (the first break is at 22,250)."""
    ckpt, _ = consolidated
    scene = load_scene("standard")
    straight = Simulation.from_checkpoint(ckpt, scene).run(2500)
    first = Simulation.from_checkpoint(ckpt, scene).run(1500)
    mid = first.save_checkpoint(tmp_path / "mid")
    second = Simulation.from_checkpoint(mid, load_scene("standard")).run(1000)
    assert straight.n_broken > 0
    a, b = straight.engine.get_state(), second.engine.get_state()
    assert a.keys() == b.keys()
    for k in a:
        np.testing.assert_array_equal(a[k], b[k], err_msg=k)
    assert straight.rows == second.rows
    assert straight.events == second.events
    np.testing.assert_array_equal(straight.strength, second.strength)


def test_checkpoint_is_plain_data(consolidated):
    ckpt, _ = consolidated
    with np.load(ckpt.with_suffix(".npz"), allow_pickle=False) as z:
        assert all(z[k].dtype != object for k in z.files)
    json.loads(ckpt.with_suffix(".json").read_text())


def test_branch_friction_from_checkpoint(consolidated):
    """Thesis 5.3: the consolidated bed branched into low and high friction."""
    ckpt, _ = consolidated
    low = load_scene("standard", {"breakage.enabled": False})
    high = load_scene("standard", {"breakage.enabled": False,
                                   "materials.disc.friction": 1.0,
                                   "materials.wall.friction": 1.0})
    a = Simulation.from_checkpoint(ckpt, low).run(300)
    b = Simulation.from_checkpoint(ckpt, high).run(300)
    assert a.cycle == b.cycle == 20300
    ca, cb = a.engine.contacts(), b.engine.contacts()
    # the same bed, but under high friction the shear forces may grow past 0.05 Fn
    assert np.max(np.abs(ca.fs) / ca.fn) <= 0.05 * (1 + 1e-9)
    assert np.max(np.abs(cb.fs) / cb.fn) > 0.05


def test_branch_takes_the_finer_step_it_asks_for(consolidated):
    """A branch that asks for 2 sub-steps a cycle (as a high-friction branch with BALL's
    explicit dashpots needs: docs/stability.md) gets them: a checkpoint written at 1 must not
    keep the branch at 1, and the finer step changes the physics."""
    ckpt, _ = consolidated
    over = {"breakage.enabled": False, "materials.disc.friction": 1.0,
            "materials.wall.friction": 1.0, "engine.ball.implicit_dashpots": False}
    coarse = Simulation.from_checkpoint(ckpt, load_scene("standard", over))
    fine = Simulation.from_checkpoint(ckpt, load_scene("standard", {
        **over, "engine.ball.substeps": 2}))
    assert coarse.engine.substeps == 1 and coarse.engine.warnings
    assert fine.engine.substeps == 2 and not fine.engine.warnings
    coarse.run(500)
    fine.run(500)
    assert not np.allclose(coarse.engine.discs()["x"], fine.engine.discs()["x"])


def test_outputs_written(tmp_path):
    scene = squeezed_bed(cycles=300)
    sim = Simulation(scene, out=tmp_path).run()
    h = read_csv(tmp_path / "history.csv")
    for col in ("cycle", "time", "top_wall_y", "top_force", "n_discs", "n_broken",
                "fines_area"):
        assert col in h
    np.testing.assert_array_equal(h["cycle"], [0, 100, 200, 300])
    assert h["top_wall_y"][-1] == pytest.approx(275 - 0.5 * 300 * sim.engine.dt)
    info = json.loads((tmp_path / "run.json").read_text())
    assert info["status"] == "completed"
    assert info["engine"]["dt"] == pytest.approx(8.187e-3, abs=5e-7)
    for key in ("contact_damping_fraction_of_critical", "global_damping_alpha",
                "velocity_cap"):
        assert key in info["engine"]
    assert info["scene"]["breakage"]["criterion"] == "max_normal"
    bed = read_csv(tmp_path / "bed_final.csv")
    assert len(bed["r"]) == 100
    assert (tmp_path / "checkpoints" / "cycle_0000300.npz").exists()


def test_a_failing_run_keeps_its_history(tmp_path):
    """A disc fired at a soft wall at a speed the step cannot resolve passes through it: the
    run stops with an error that names the disc and the wall, and keeps what it wrote. (The
    build refuses a disc this fast, 9 radii a step: check_scales=False lets it through.)"""
    mat = material(kn=1e3, density=1.0)
    scene = make_scene([[0.0, 5.0]], [1.0], v=[[0.0, -400.0]], walls=[floor()],
                       materials=[mat], frac=0.2, sample_interval=1, check_scales=False)
    sim = Simulation(scene, out=tmp_path)
    with pytest.raises(SimulationError, match=r"disc 0 passed through wall 'floor'") as err:
        sim.run(100)
    assert "stopped at cycle" in str(err.value)
    h = read_csv(tmp_path / "history.csv")
    assert len(h["cycle"]) >= 2
    info = json.loads((tmp_path / "run.json").read_text())
    assert info["status"].startswith("failed at cycle")


def test_timestep_above_the_stable_limit_is_refused():
    mat = material(kn=1e6, density=1.0)
    with pytest.raises(SceneError, match="above the stable limit"):
        make_engine(make_scene([[0, 0]], [1.0], materials=[mat], dt=1.0))


def test_fixed_timestep_refuses_fragments_too_light(consolidated):
    """after_breakage = 'fixed' (the thesis's literal step): fragments of fragments pass the
    stable limit and the run stops with a message that says so and what to use instead."""
    ckpt, _ = consolidated
    scene = load_scene("standard", {"timestep.after_breakage": "fixed",
                                    "breakage.min_diameter": 0.0})
    sim = Simulation.from_checkpoint(ckpt, scene)
    with pytest.raises(SimulationError, match="stable limit"):
        sim.run(3000)


def test_shrink_policy_shortens_cycles(consolidated):
    ckpt, _ = consolidated
    scene = load_scene("standard", {"timestep.after_breakage": "shrink"})
    sim = Simulation.from_checkpoint(ckpt, scene).run(2500)
    assert sim.n_broken > 0
    assert sim.engine.dt < 8.187e-3 * 0.99
    h = sim.history()
    # time is the sum of the cycle lengths actually used
    assert np.all(np.diff(h["time"]) > 0)


def test_weibull_random_strengths_are_seeded():
    scene = load_scene("standard", {"breakage.strength.kind": "weibull",
                                    "breakage.strength.random": True})
    a = Simulation(scene).strength
    b = Simulation(load_scene("standard", {"breakage.strength.kind": "weibull",
                                           "breakage.strength.random": True})).strength
    c = Simulation(load_scene("standard", {"breakage.strength.kind": "weibull",
                                           "breakage.strength.random": True,
                                           "scene.seed": 1})).strength
    np.testing.assert_array_equal(a, b)
    assert not np.array_equal(np.sort(a), np.sort(c))
    assert isinstance(scene.breakage.strength, Strength)
    assert isinstance(scene.timestep, Timestep)
    assert isinstance(scene.breakage, Breakage)


def test_rigid_kinematic_wall_is_flagged_and_spring_platen_is_not(consolidated, tmp_path):
    """The consolidated bed (20K cycles on the ball engine) handed to pymunk: driven on by the
    kinematic wall, the jammed rigid bed overlaps beyond what the solver holds and the run says
    so in run.json; through the spring platen the force stays bounded by the spring."""
    ckpt, _ = consolidated
    kin = Simulation.from_checkpoint(
        ckpt, load_scene("standard", {"breakage.enabled": False, "platen.mode": "kinematic"}),
        engine="pymunk", out=tmp_path / "kin").run(2000)
    spring = Simulation.from_checkpoint(
        ckpt, load_scene("standard", {"breakage.enabled": False, "platen.mode": "spring"}),
        engine="pymunk", out=tmp_path / "spring").run(2000)
    info_k = json.loads((tmp_path / "kin" / "run.json").read_text())
    info_s = json.loads((tmp_path / "spring" / "run.json").read_text())
    assert info_k["engine"]["engine"] == "pymunk"
    assert any("not on the material" in w for w in info_k["warnings"])
    assert not any("not on the material" in w for w in info_s["warnings"])
    # the spring carries K * (driver travel) at most: 1e9 * 0.5 * 2000 dt ~ 8e9
    travel = 0.5 * 2000 * spring.engine.dt
    assert spring.rows[-1]["top_force"] < 1.05 * 1e9 * travel + spring.rows[0]["top_force"]
    assert kin.rows[-1]["top_force"] > 3 * spring.rows[-1]["top_force"]


def test_pymunk_checkpoint_restores_the_state(tmp_path):
    """pymunk's warm-start impulses are not plain data, so its restart is not bit for bit; the
    discs and walls are restored exactly and the continuation stays close."""
    scene = load_scene("standard", {"scene.engine": "pymunk"})
    a = Simulation(scene).run(600)
    ck = a.save_checkpoint(tmp_path / "p")
    b = Simulation.from_checkpoint(ck, load_scene("standard", {"scene.engine": "pymunk"}))
    sa, sb = a.engine.portable_state(), b.engine.portable_state()
    for k in sa:
        np.testing.assert_array_equal(sa[k], sb[k], err_msg=k)
    a.run(100)
    b.run(100)
    np.testing.assert_allclose(a.engine.discs()["x"], b.engine.discs()["x"], atol=1e-3)


def test_high_friction_above_the_stuck_contact_limit_is_flagged():
    """With BALL's explicit dashpots a small disc held by 4+ stuck contacts is unstable at
    FRAC 0.2 (docs/stability.md): a high-friction scene says so and how many substeps fix it;
    low friction (contacts slip) and a fine enough step do not warn. With the implicit
    dashpots (the default) FRAC 0.2 is below the limit and FRAC 0.4 is not."""
    # (the limits themselves, timestep.stuck_spin_step, are checked against caged discs, a
    # lattice and a jammed bed in test_stability.py and test_damping.py)
    high = {"materials.disc.friction": 1.0, "materials.wall.friction": 1.0}
    old = {**high, "engine.ball.implicit_dashpots": False}
    eng = make_engine(load_scene("standard", old))
    assert any("substeps = 2" in w for w in eng.warnings)
    assert make_engine(load_scene("standard")).warnings == []
    assert make_engine(load_scene("standard", {**old, "engine.ball.substeps": 2})).warnings == []
    assert make_engine(load_scene("standard", high)).warnings == []
    assert make_engine(load_scene("standard", {**high, "timestep.frac": 0.4})).warnings


def test_auto_loading_is_each_engines_physical_choice_and_run_json_says_so(tmp_path):
    """platen.mode "auto" (the standard scene's): ball drives the thesis's kinematic wall,
    pymunk the spring platen (a rigid bed has no stiffness, docs/loading-modes.md); a scene
    that names its mode keeps it on either engine; run.json records the choice and why."""
    from crushbed.engines import resolve_loading

    scene = load_scene("standard")
    assert scene.platen.mode == "auto"
    assert resolve_loading(scene, "ball").platen.mode == "kinematic"
    assert resolve_loading(scene, "pymunk").platen.mode == "spring"
    named = load_scene("standard", {"platen.mode": "kinematic"})
    assert resolve_loading(named, "pymunk").platen.mode == "kinematic"
    for engine, mode in (("ball", "kinematic"), ("pymunk", "spring")):
        sim = Simulation(scene, engine=engine, out=tmp_path / engine).run(200)
        info = json.loads((tmp_path / engine / "run.json").read_text())
        assert info["loading_choice"]["used"] == mode == info["engine"]["loading_mode"]
        assert info["loading_choice"]["requested"] == "auto" and info["loading_choice"]["why"]
        assert sim.engine.settings()["loading_mode"] == mode
    sim = Simulation(named, engine="pymunk", out=tmp_path / "named").run(200)
    info = json.loads((tmp_path / "named" / "run.json").read_text())
    assert "loading_choice" not in info and info["engine"]["loading_mode"] == "kinematic"
