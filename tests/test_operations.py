"""The run loop and its operations (crushbed.sim): triggers, the state fetched once as the union
of what the due operations need, and writers that observe without changing the run."""

from __future__ import annotations

import numpy as np
import pytest

from crushbed.build.scene import load_scene
from crushbed.sim.operations import Writer
from crushbed.sim.simulation import Simulation
from crushbed.sim.triggers import Cycles
from crushbed.sim.writers import Snapshots

SHORT = {"scene.cycles": 1200}


class Recorder(Writer):
    needs = frozenset({"discs", "contacts"})

    def __init__(self, trigger):
        super().__init__(trigger)
        self.cycles = []
        self.n = []

    def write(self, state):
        self.cycles.append(state.cycle)
        self.n.append(len(state.discs["r"]))


def test_a_writer_runs_at_its_trigger_and_sees_the_engine_state(engine):
    sim = Simulation(load_scene("standard", {**SHORT, "scene.engine": engine}))
    rec = Recorder(Cycles([150, 334, 1200]))  # even: a pymunk step covers 2 cycles
    every = Recorder(250)
    sim.operations.writers += [rec, every]
    sim.run()
    assert rec.cycles == [150, 334, 1200]
    assert every.cycles == [250, 500, 750, 1000]
    assert rec.n[-1] == sim.engine.n


def test_writers_do_not_change_the_run():
    """The same run with snapshots every 50 cycles and a recorder at odd cycles gives the same
    history, byte for byte but the time column (the loop stops more often; the physics does not
    see it; time is summed per stretch, so it may differ in the last place)."""
    plain = Simulation(load_scene("standard", SHORT)).run()
    watched = Simulation(load_scene("standard", SHORT))
    watched.operations.writers += [Snapshots(watched.scene, 50), Recorder(Cycles([77, 901]))]
    watched.run()
    assert [dict(r, time=0) for r in watched.rows] == [dict(r, time=0) for r in plain.rows]
    np.testing.assert_allclose([r["time"] for r in watched.rows],
                               [r["time"] for r in plain.rows], rtol=1e-14)
    np.testing.assert_array_equal(watched.engine.discs()["x"], plain.engine.discs()["x"])


def test_the_state_is_fetched_once_for_all_due_operations(monkeypatch):
    sim = Simulation(load_scene("standard", SHORT))
    sim.operations.writers += [Recorder(100), Snapshots(sim.scene, 100)]
    calls = {"contacts": 0, "discs": 0}
    for name in calls:
        orig = getattr(sim.engine, name)

        def counted(*a, _orig=orig, _name=name, **kw):
            calls[_name] += 1
            return _orig(*a, **kw)

        monkeypatch.setattr(sim.engine, name, counted)
    sim.run(100)  # one stop (cycle 100): start + that stop + finish
    assert calls["contacts"] == 3 and calls["discs"] == 3


def test_an_operation_reading_what_it_did_not_ask_for_is_told_so():
    class Careless(Writer):
        needs = frozenset({"discs"})

        def write(self, state):
            state.contacts  # noqa: B018

    sim = Simulation(load_scene("standard", SHORT))
    sim.operations.writers.append(Careless(100))
    with pytest.raises(LookupError, match="'contacts' was not fetched"):
        sim.run(100)


def test_snapshots_follow_breakage_records():
    """Snapshots copy the bed's records: after breaks the fragments carry generation 1 and new
    ids, and the area of the discs plus the fines is the bed's."""
    scene = load_scene("standard", {"breakage.strength.value": 1e4, "scene.cycles": 6000})
    sim = Simulation(scene)
    snaps = Snapshots(scene, Cycles([6000]), contacts=False)
    sim.operations.writers.append(snaps)
    sim.run()
    s = snaps.at(6000)
    assert s.n_broken > 0 and np.any(s.generation == 1)
    assert np.all(s.disc_id[s.generation == 1] >= scene.bed.n)
    np.testing.assert_allclose(np.pi * np.sum(s.r ** 2) + sim.fines_area, scene.bed.area(),
                               rtol=1e-12)
