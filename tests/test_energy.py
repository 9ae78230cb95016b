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

from crushbed.build.scene import load_scene
from crushbed.sim.simulation import Simulation


def budget(sim: Simulation) -> dict[str, np.ndarray]:
    """The history's energy columns, each from its first row."""
    h = sim.history()
    return {k: np.asarray(v, float) - float(v[0]) for k, v in h.items()
            if k.startswith(("energy_", "work_", "loss_", "gravity_work"))}


def test_a_disc_thrown_at_a_floor_gives_its_energy_to_the_spring_and_the_dashpots():
    """A disc of radius 1 and mass pi thrown at a floor at 2 (kinetic energy 2 pi) with contact
    damping 0.3 and no wall moving: while it touches, its energy is in the spring, and what
    it keeps after the bounce is what the dashpots did not take; the residual stays a small
    part of the energy it came with."""
    scene = make_scene([[0.0, 1.5]], [1.0], v=[[0.0, -2.0]], walls=[floor()],
                       materials=[material(kn=1e6)], zeta=0.3, frac=0.1, sample_interval=1)
    sim = Simulation(scene)
    e0 = 0.5 * math.pi * 2.0**2
    sim.run(4000)  # 0.5 to the floor at 2, then the bounce
    h = sim.history()
    b = budget(sim)
    assert h["energy_kinetic"][0] == pytest.approx(e0, rel=1e-12)
    assert h["energy_elastic"].max() > 0.2 * e0  # in the spring at the bottom of the bounce
    assert b["energy_elastic"][-1] == 0.0  # and none left after it
    assert 0.1 * e0 < b["loss_contact_damping"][-1] < e0
    assert h["energy_kinetic"][-1] == pytest.approx(e0 - b["loss_contact_damping"][-1],
                                                     rel=0.01)
    assert b["work_floor"][-1] == 0.0  # a wall that does not move does no work
    assert np.abs(b["energy_residual"]).max() < 0.01 * e0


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


@pytest.mark.parametrize("friction, substeps", [(0.05, 1), (1.0, 2)])
def test_the_standard_scene_budget_closes_to_one_percent_of_the_wall_work(friction, substeps):
    """The standard scene (breakage on) at both frictions: what the budget leaves unaccounted
    stays under 1 % of the work the top wall did, at every row."""
    scene = load_scene("standard", {"materials.disc.friction": friction,
                                    "materials.wall.friction": friction,
                                    "engine.ball.substeps": substeps})
    sim = Simulation(scene).run()
    b = budget(sim)
    work = b["work_top"]
    assert work[-1] > 0 and np.all(b["loss_global_damping"] >= 0)
    assert np.abs(b["energy_residual"]).max() < 0.01 * work[-1]
    assert sim.n_broken > 0 and b["energy_breakage"][-1] != 0.0
