"""The ball engine's threaded kernel (kernel.advance_threads) gives what the serial kernel
(kernel.advance) gives, to the bit, for any number of threads: the same run, the same stop.

Why it can: every sum over contacts is added in the serial kernel's order (a disc's from its
pairs in the list's order, then its walls; the walls' and the budget's in one serial pass),
and each threaded part writes only its own rows. So two threads must reproduce one bit for
bit, on a loaded bed with breaks (implicit dashpots, one and two sweeps), on BALL's explicit
dashpots, under the spring platen, and at a disc's escape through a wall.
"""

from __future__ import annotations

import dataclasses

import numba
import numpy as np
import pytest
from test_stability import _fired_disc

from crushbed.build.scene import load_scene
from crushbed.errors import SceneError, SimulationError
from crushbed.sim.simulation import Simulation

pytestmark = pytest.mark.skipif(
    numba.config.NUMBA_NUM_THREADS < 2,
    reason="numba has one thread here (NUMBA_NUM_THREADS): nothing to compare")

STATE = ("_x", "_v", "_w", "_r", "_wfs", "_wfn", "_pi", "_pj", "_pfs", "_pfn", "_wp", "_wvel",
         "_wang", "_wdrive", "_energy", "_wall_work", "_wall_force")


def _state(engine) -> dict:
    return {k: getattr(engine, k).copy() for k in STATE}


def _assert_same(a: dict, b: dict) -> None:
    for k in STATE:
        assert a[k].shape == b[k].shape, k
        assert a[k].tobytes() == b[k].tobytes(), f"{k} differs between 1 and 2 threads"


def _run(overrides: dict, threads: int, cycles: int):
    sim = Simulation(load_scene("standard", {**overrides, "engine.ball.threads": threads}))
    sim.run(cycles)
    assert sim.engine.threads() == threads
    return sim


@pytest.mark.parametrize("overrides", [
    {},  # implicit dashpots, one sweep, the kinematic wall, breakage
    {"platen.mode": "spring", "engine.ball.dashpot_sweeps": 2, "breakage.enabled": False},
    {"engine.ball.implicit_dashpots": False, "breakage.enabled": False},
], ids=["breakage", "spring-2-sweeps", "explicit"])
def test_two_threads_give_the_serial_run_to_the_bit(overrides):
    cycles = 23000 if not overrides else 20000
    one, two = (_run(overrides, t, cycles) for t in (1, 2))
    _assert_same(_state(one.engine), _state(two.engine))
    h1, h2 = one.history(), two.history()
    for k in h1.keys():
        assert np.asarray(h1[k]).tobytes() == np.asarray(h2[k]).tobytes(), k
    if not overrides:
        assert one.engine.n > 100  # discs broke on the way


def test_an_escape_stops_both_at_the_same_step_and_state():
    got = []
    for threads in (1, 2):
        scene = dataclasses.replace(_fired_disc(cap=0.0),
                                    engine_options={"ball": {"threads": threads}})
        sim = Simulation(scene, engine="ball")
        with pytest.raises(SimulationError) as err:
            sim.run(200)
        got.append((str(err.value), err.value.cycle_in_stretch, _state(sim.engine)))
    assert got[0][0] == got[1][0] and got[0][1] == got[1][1]
    _assert_same(got[0][2], got[1][2])


def test_more_threads_than_numba_has_is_a_one_line_error():
    with pytest.raises(SceneError, match="NUMBA_NUM_THREADS"):
        Simulation(load_scene("standard", {
            "engine.ball.threads": numba.config.NUMBA_NUM_THREADS + 1}))
