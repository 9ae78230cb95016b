"""The ball engine's threaded kernel (step.advance_threads) gives what the serial kernel
(step.advance) gives, to the bit, for any number of threads: the same run, the same stop.

Why it can: they are one loop compiled twice, every sum over contacts is added in one order (a
disc's from its pairs in the list's order, then its walls and rollers; the bodies' and the
budget's in one serial pass), and each threaded part writes only its own rows. So two threads
must reproduce one bit for bit, on a loaded bed with breaks (implicit dashpots, one and two
sweeps), on BALL's explicit dashpots, under the spring platen, in the periodic cell, under the
rollers of roller_across and pinch_rolls (with its feed and discharge), and at a disc's escape
through a wall.
"""

from __future__ import annotations

import dataclasses
import os

import numba
import numpy as np
import pytest
from test_stability import _fired_disc

from crushbed.engines import KERNEL_THREADS_CAP
from crushbed.errors import SceneError, SimulationError
from crushbed.scenes.scene import load_scene
from crushbed.sim.simulation import Simulation

pytestmark = pytest.mark.skipif(
    numba.config.NUMBA_NUM_THREADS < 2,
    reason="numba has one thread here (NUMBA_NUM_THREADS): nothing to compare")

STATE = ("_x", "_v", "_w", "_r", "_wfs", "_wfn", "_pi", "_pj", "_pfs", "_pfn", "_wp", "_wvel",
         "_wang", "_wdrive", "_energy", "_wall_work", "_wall_force", "_rfs", "_rfn", "_rol",
         "_rol_out", "_cell")


def _state(engine) -> dict:
    return {k: getattr(engine, k).copy() for k in STATE}


def _assert_same(a: dict, b: dict) -> None:
    for k in STATE:
        assert a[k].shape == b[k].shape, k
        assert a[k].tobytes() == b[k].tobytes(), f"{k} differs between 1 and 2 threads"


def _run(name: str, overrides: dict, threads: int, cycles: int):
    sim = Simulation(load_scene(name, {**overrides, "engine.ball.threads": threads}))
    sim.run(cycles)
    assert sim.engine.threads() == threads
    return sim


@pytest.mark.parametrize("name, overrides, cycles", [
    # implicit dashpots, one sweep, the kinematic wall, breakage
    ("standard", {}, 23000),
    ("standard", {"platen.mode": "spring", "engine.ball.dashpot_sweeps": 2,
                  "breakage.enabled": False}, 20000),
    ("standard", {"engine.ball.implicit_dashpots": False, "breakage.enabled": False}, 20000),
    ("periodic", {}, 23000),
    ("roller_across", {}, 23000),
    ("pinch_rolls", {}, 12000),
], ids=["breakage", "spring-2-sweeps", "explicit", "periodic", "roller_across", "pinch_rolls"])
def test_two_threads_give_the_serial_run_to_the_bit(name, overrides, cycles):
    one, two = (_run(name, overrides, t, cycles) for t in (1, 2))
    _assert_same(_state(one.engine), _state(two.engine))
    h1, h2 = one.history(), two.history()
    for k in h1.keys():
        assert np.asarray(h1[k]).tobytes() == np.asarray(h2[k]).tobytes(), k
    if name in ("standard", "roller_across") and not overrides:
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


def test_auto_times_both_kernels_once_the_bed_passes_the_floor_and_stays_bitwise(monkeypatch):
    """threads = "auto" is re-read at every stretch: the standard bed starts with 100 discs
    and ends with more than 110 after its breaks, so with the floor at 110 the run starts on
    the serial kernel and, once past it, runs stretches on both kernels to time them. It is
    still the serial run to the bit (the two kernels give the same bits, so switching between
    them changes nothing but the clock)."""
    from crushbed.engines.ball import kernel_choice

    monkeypatch.delenv(KERNEL_THREADS_CAP, raising=False)
    monkeypatch.setattr(kernel_choice, "FLOOR", 110)
    auto = Simulation(load_scene("standard", {"engine.ball.threads": "auto"}))
    assert auto.engine.threads() == 1
    auto.run(23000)
    assert auto.engine.n > 110
    timed = auto.run_info()["engine"]["threads_timed"]
    assert timed["s_per_cycle"]["1"] > 0 and timed["s_per_cycle"]["2"] > 0  # both ran
    one = _run("standard", {}, 1, 23000)
    _assert_same(_state(one.engine), _state(auto.engine))
    assert auto.run_info()["engine"]["threads"] == "auto"


def _stretch(choice, n, cost, cycles=100):
    """One stretch of `cycles` on the kernel `choice` picks, taking cost[threads] a cycle."""
    threads = choice.pick(n)
    choice.record(threads, cost[threads] * cycles, cycles, n)
    return threads


def test_the_choice_keeps_the_faster_kernel_and_times_the_other_again():
    from crushbed.engines.ball import kernel_choice
    from crushbed.engines.ball.kernel_choice import KernelChoice

    n = kernel_choice.FLOOR
    assert KernelChoice(2).pick(n - 1) == 1  # below the floor: one thread, nothing timed
    assert KernelChoice(1).pick(10 * n) == 1  # one thread is all there is
    choice = KernelChoice(2)
    fast_threads = {1: 2.0, 2: 1.0}
    # the first threaded stretch is untimed (it loads the kernel), then 1, 2, 2, 1
    ran = [_stretch(choice, n, fast_threads) for _ in range(5)]
    assert ran == [2, 1, 2, 2, 1] and choice.choice == 2
    ran = [_stretch(choice, n, fast_threads) for _ in range(kernel_choice.RECHECK)]
    assert set(ran) == {2}
    # RECHECK stretches later both are timed again; now one thread is faster
    slow_threads = {1: 1.0, 2: 3.0}
    ran = [_stretch(choice, n, slow_threads) for _ in range(4)]
    assert ran == [1, 2, 2, 1] and choice.choice == 1
    assert [_stretch(choice, n, slow_threads) for _ in range(3)] == [1, 1, 1]
    # the bed grew by more than a tenth (breaks): timed again at once
    assert [_stretch(choice, int(1.2 * n), fast_threads) for _ in range(4)] == [1, 2, 2, 1]
    assert choice.choice == 2
    assert choice.summary() == {"choice": 2, "s_per_cycle": {"1": 2.0, "2": 1.0}}


def test_auto_threads_is_capped_by_the_cores_and_the_variable(monkeypatch):
    from crushbed.engines.ball.engine import auto_threads

    monkeypatch.delenv(KERNEL_THREADS_CAP, raising=False)
    cores = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count()
    assert auto_threads() == min(numba.config.NUMBA_NUM_THREADS, cores)
    monkeypatch.setenv(KERNEL_THREADS_CAP, "1")
    assert auto_threads() == 1
    monkeypatch.setenv(KERNEL_THREADS_CAP, "not a number")  # ignored, not a crash
    assert auto_threads() == min(numba.config.NUMBA_NUM_THREADS, cores)


def test_a_word_other_than_auto_is_a_one_line_error():
    with pytest.raises(SceneError, match=r"engine\.ball\.threads must be a whole number >= 1 "
                                         r"and <= 4096 or 'auto'.*got 'many'"):
        Simulation(load_scene("standard", {"engine.ball.threads": "many"}))
