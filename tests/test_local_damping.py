"""Cundall's local damping (damping.local; crushbed.engines.ball.motion.local_damping; issue 25
item 3) against its closed form, its place in the energy budget, and the engines that refuse
it."""

from __future__ import annotations

import dataclasses
import importlib.util
import math

import numpy as np
import pytest
from conftest import floor, make_scene, material

from crushbed.engines import make_engine
from crushbed.errors import SceneError
from crushbed.model import Damping
from crushbed.sim.simulation import Simulation

G, R, KN = 10.0, 1.0, 1e6


def _bouncing(local: float, v0_share: float = 0.3):
    """A disc resting on a floor under gravity (its overlap m g / k, k = KN / 2 for disc and
    floor in series), set moving down at v0_share of g / omega: it oscillates about its rest
    without leaving the floor."""
    m = math.pi * R * R
    k = KN / 2
    rest = m * G / k
    omega = math.sqrt(k / m)
    v0 = v0_share * G / omega  # amplitude v0 / omega = v0_share * rest
    scene = make_scene([[0.0, R - rest]], [R], v=[[0.0, -v0]], walls=[floor()],
                       materials=[material(kn=KN, friction=0.5)], gravity=(0.0, -G),
                       frac=0.005, sample_interval=10, check_geometry=False)
    return dataclasses.replace(scene, damping=Damping(0.0, 0.0, local)), omega, v0


ENGINES = ["ball", pytest.param("lammps", marks=pytest.mark.skipif(
    importlib.util.find_spec("lammps") is None, reason="the lammps extra is not installed"))]


@pytest.mark.parametrize("engine", ENGINES)
@pytest.mark.parametrize("local", [0.1, 0.3])
def test_an_oscillation_keeps_one_minus_over_one_plus_of_its_energy_each_half_cycle(local,
                                                                                   engine):
    """m x'' = F, F = -k x (x from the rest position, gravity included), with local damping's
    -alpha |F| sign(v): towards the rest the spring drives the disc and the damping holds it
    back, (1 - alpha) k x; away from it both hold it back, (1 + alpha) k x. From an amplitude
    A the disc reaches the rest with (1 - alpha) k A^2 / 2 and the far side at A' with
    (1 + alpha) k A'^2 / 2 of it: each half cycle keeps (1 - alpha) / (1 + alpha) of the
    energy, whatever the amplitude (and the speed at the rest, its square root of it)."""
    scene, omega, v0 = _bouncing(local)
    engine = make_engine(scene, engine)
    steps = int(4 * math.pi / omega / engine.dt)  # two periods: four half cycles
    vy = np.empty(steps)
    for n in range(steps):
        engine.step(1)
        vy[n] = engine.discs()["v"][0, 1]
    # the speed at each pass through the rest: the extreme of each run of one sign
    peaks = [float(np.max(np.abs(run))) for run in np.split(vy, np.flatnonzero(
        np.diff(np.sign(vy)))[:-1] + 1) if len(run) > 2]
    want = math.sqrt((1 - local) / (1 + local))
    ratios = np.array(peaks[1:4]) / np.array(peaks[0:3])
    assert len(peaks) >= 4
    np.testing.assert_allclose(ratios, want, rtol=1e-3)  # 1e-5 measured


def test_its_loss_closes_the_budget_and_a_steady_motion_keeps_its_speed():
    """What local damping takes is loss_local_damping: with it the budget closes. A disc that
    glides with nothing acting on it keeps its speed (global damping would slow it)."""
    scene, omega, v0 = _bouncing(0.3)
    sim = Simulation(scene).run(int(6 * math.pi / omega / make_engine(scene, "ball").dt))
    h = sim.history()
    lost = h["loss_local_damping"] - h["loss_local_damping"][0]
    e0 = 0.5 * math.pi * R * R * v0**2
    assert 0.5 * e0 < lost[-1] < 1.01 * e0 and np.all(np.diff(lost) >= 0)
    assert np.abs(h["energy_residual"] - h["energy_residual"][0]).max() < 1e-3 * e0
    assert "loss_local_damping" not in Simulation(_bouncing(0.0)[0]).run(10).history()

    free = make_scene([[0.0, 0.0]], [R], v=[[3.0, 0.0]], sample_interval=10)
    free = dataclasses.replace(free, damping=Damping(0.0, 0.0, 0.7))
    engine = make_engine(free, "ball")
    engine.step(100)
    assert engine.discs()["v"][0, 0] == 3.0


def test_the_rigid_engine_refuses_it_by_name():
    scene = _bouncing(0.3)[0]
    with pytest.raises(SceneError, match=r"cannot run local damping \(damping.local > 0\)") as e:
        make_engine(scene, "pymunk")
    assert "\n" not in str(e.value) and "use the ball or lammps engine" in str(e.value)


def test_the_standard_scene_on_local_damping_instead_of_global():
    """The scene key (damping.local) reaches the kernel, and the standard scene on local
    damping (global 0) closes its budget to 0.1 % of the top wall's work, local damping's
    share in it (5 % here, where global damping takes 4 % on the scene's defaults)."""
    from crushbed.scenes.scene import load_scene

    scene = load_scene("standard", {"breakage.enabled": False, "damping.global": 0.0,
                                    "damping.local": 0.7})
    h = Simulation(scene).run().history()
    work = h["work_top"][-1] - h["work_top"][0]
    local = h["loss_local_damping"][-1] - h["loss_local_damping"][0]
    assert scene.damping.local == 0.7 and h["loss_global_damping"][-1] == 0.0
    assert np.abs(h["energy_residual"] - h["energy_residual"][0]).max() < 1e-3 * work
    assert 0.01 * work < local < 0.2 * work
