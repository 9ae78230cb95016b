"""The energy budget in history.csv closes (issue 11; crushbed.sim.history.ENERGY_UNITS).

Each case has an answer worked by hand: a disc thrown at a wall gives its energy to the spring
and back, less what the dashpots take; a disc sliding on a floor loses m v0^2 / 6 to
friction before it rolls; the standard scene's budget closes to 1 % of the walls' work at both
frictions. The ball engine reports every term; pymunk reports the kinetic energy and the walls'
work, and its solver's losses are the residual.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from conftest import floor, make_scene, material

from crushbed.scenes.scene import load_scene
from crushbed.sim.simulation import Simulation


def budget(sim: Simulation) -> dict[str, np.ndarray]:
    """The history's energy columns, each from its first row."""
    h = sim.history()
    return {k: np.asarray(v, float) - float(v[0]) for k, v in h.items()
            if k.startswith(("energy_", "work_", "loss_", "gravity_work"))}


def test_a_disc_thrown_at_a_floor_gives_its_energy_to_the_spring_and_the_dashpots():
    """A disc of radius 1 and mass pi thrown at a floor at v = 2 (kinetic energy 2 pi) with
    contact damping 0.3 and no wall moving: while it touches, its energy is in the spring, and
    what it keeps after the bounce is what the dashpots did not take. The budget is exact but
    for the contact's first and last step: the steps' spring work k d_m (d_{m+1} - d_{m-1}) / 2
    telescopes to k d_n d_{n+1} / 2 (BallEngine._springs) except at the ends, where the
    overlap of the step before touching, d_{a-1} < 0 with d_a - d_{a-1} = v h, leaves
    -k d_{a-1} d_a / 2 <= k (v h)^2 / 8 unaccounted; entry and exit: k (v h)^2 / 4."""
    kn = 1e6
    scene = make_scene([[0.0, 1.5]], [1.0], v=[[0.0, -2.0]], walls=[floor()],
                       materials=[material(kn=kn)], zeta=0.3, frac=0.1, sample_interval=1)
    sim = Simulation(scene)
    e0 = 0.5 * math.pi * 2.0**2
    sim.run(4000)  # 0.5 to the floor at 2, then the bounce
    h = sim.history()
    b = budget(sim)
    bound = (kn / 2) * (2.0 * sim.engine.dt) ** 2 / 4  # the contact's k: two kn in series
    assert h["energy_kinetic"][0] == pytest.approx(e0, rel=1e-12)
    assert h["energy_elastic"].max() > 0.2 * e0  # in the spring at the bottom of the bounce
    assert b["energy_elastic"][-1] == 0.0  # and none left after it
    assert 0.1 * e0 < b["loss_contact_damping"][-1] < e0
    assert abs(h["energy_kinetic"][-1] - (e0 - b["loss_contact_damping"][-1])) < bound
    assert b["work_floor"][-1] == 0.0  # a wall that does not move does no work
    assert np.abs(b["energy_residual"]).max() < bound
    assert bound < 0.02 * e0  # (a bound that says something)


def test_a_disc_sliding_on_a_floor_loses_a_sixth_of_m_v0_squared_to_friction():
    """A disc (mass m, inertia m R^2 / 2) set sliding at v0 on a floor with friction mu slips
    until v = w R: the slip speed falls at 3 mu g, so it slips v0^2 / (6 mu g), and friction
    takes mu m g times that, m v0^2 / 6, leaving m v0^2 / 3 (at v = 2 v0 / 3, rolling)."""
    g, mu, v0, r, kn = 10.0, 0.3, 2.0, 1.0, 1e7
    m = math.pi * r * r  # density 1
    rest = m * g / (kn / 2)  # the overlap that carries the disc's weight (springs in series)
    scene = make_scene([[0.0, r - rest]], [r], v=[[v0, 0.0]], walls=[floor()],
                       materials=[material(kn=kn, friction=mu)], gravity=(0.0, -g),
                       frac=0.05, sample_interval=50, check_geometry=False)
    sim = Simulation(scene)
    t_slip = v0 / (3 * mu * g)
    sim.run(int(3 * t_slip / sim.engine.dt))
    b = budget(sim)
    assert b["loss_slip"][-1] == pytest.approx(m * v0**2 / 6, rel=0.01)
    d = sim.engine.discs()
    assert d["v"][0, 0] == pytest.approx(2 * v0 / 3, rel=0.01)
    assert np.abs(b["energy_residual"]).max() < 0.01 * 0.5 * m * v0**2


@pytest.mark.parametrize("friction", [0.05, 1.0])
def test_the_standard_scene_budget_closes_to_one_percent_of_the_wall_work(friction):
    """The standard scene (breakage on) at both frictions: what the budget leaves unaccounted
    stays under 1 % of the work the top wall did, at every row (it is about 0.02 %: what
    is left are the contacts' first and last steps, test above)."""
    scene = load_scene("standard", {"materials.disc.friction": friction,
                                    "materials.wall.friction": friction})
    sim = Simulation(scene).run()
    b = budget(sim)
    work = b["work_top"]
    assert work[-1] > 0 and np.all(b["loss_global_damping"] >= 0)
    assert np.abs(b["energy_residual"]).max() < 0.01 * work[-1]
    assert sim.n_broken > 0 and b["energy_breakage"][-1] != 0.0


@pytest.mark.parametrize("engine", ["ball", "pymunk"])
def test_a_falling_disc_gains_what_gravity_does_less_its_integrators_error(engine):
    """A free disc falling from rest: gravity's work m g . (its travel) is its kinetic energy.
    The ball engine's leapfrog counts the work at the mid-step velocity, which is exact. Chipmunk
    moves a body before it adds the step's forces (x += v s, then v += g s): after n steps of
    length s the disc has fallen g s^2 n (n - 1) / 2 and moves at n g s, so it has gained
    m (g s)^2 n / 2 more than gravity did: the residual is m g s v / 2, the solver's own error,
    as the budget says."""
    g, r = 10.0, 1.0
    scene = make_scene([[0.0, 0.0]], [r], gravity=(0.0, -g), sample_interval=100)
    sim = Simulation(scene, engine=engine).run(2000)
    b = budget(sim)
    m = math.pi * r * r
    speed = float(np.hypot(*sim.engine.discs()["v"][0]))
    assert b["energy_kinetic"][-1] == pytest.approx(0.5 * m * speed**2, rel=1e-12)
    assert b["gravity_work"][-1] == pytest.approx(b["energy_kinetic"][-1], rel=0.01)
    if engine == "ball":
        assert abs(b["energy_residual"][-1]) < 1e-9 * b["gravity_work"][-1]
    else:
        s = sim.engine._step_length()
        assert b["energy_residual"][-1] == pytest.approx(0.5 * m * g * s * speed, rel=1e-9)
        assert "loss_slip" not in b  # no dashpots or springs reported: the solver's residual


@pytest.mark.parametrize("first, then", [("ball", "pymunk"), ("pymunk", "ball")])
def test_a_run_continued_on_another_engine_carries_its_budget_on(first, then, tmp_path):
    """A checkpoint continued on another engine: the history keeps the first engine's columns,
    the walls' work goes on from where it was (the new engine's sums start at 0), the losses
    only the first engine reports stay where they were, and the residual goes on from the
    last row's."""
    # one loading for both (the kinematic wall), so that only the engine changes
    scene = load_scene("standard", {"breakage.enabled": False, "platen.mode": "kinematic"})
    a = Simulation(scene, engine=first).run(1000)
    ck = a.save_checkpoint(tmp_path / "ck")
    b = Simulation.from_checkpoint(ck, scene, engine=then).run(1000)
    rows = b.rows
    assert list(rows[-1]) == list(a.rows[0])
    at = next(k for k, r in enumerate(rows) if r["cycle"] > 1000)
    before, after = rows[at - 1], rows[at]
    assert after["work_top"] > before["work_top"] > 0  # the wall pressed on: carried on
    for col in (c for c in before if c.startswith("loss_")):
        assert after[col] == before[col] == rows[-1][col]
    if first == "ball":
        assert rows[-1]["energy_elastic"] == 0.0  # a rigid solver stores none
    # the residual goes on from the last row's (within what 100 cycles of pressing add)
    assert abs(after["energy_residual"] - before["energy_residual"]) < (
        after["work_top"] - before["work_top"] + abs(before["energy_elastic"]
                                                     if "energy_elastic" in before else 0.0))
