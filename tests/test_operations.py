"""The run loop and its operations (crushbed.sim): triggers, the state fetched once as the union
of what the due operations need, and writers that observe without changing the run."""

from __future__ import annotations

import numpy as np
import pytest

from crushbed.scenes.scene import load_scene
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

    # at cycle 250 the breakage check fetches the contacts for itself: still not Careless's
    sim = Simulation(load_scene("standard", SHORT))
    sim.operations.writers.append(Careless(Cycles([250])))
    with pytest.raises(LookupError, match="'contacts' was not asked for"):
        sim.run(300)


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


def test_triggers_combine_and_refuse_what_is_not_one():
    from crushbed.sim.triggers import Periodic, as_trigger

    t = Periodic(100) | Cycles([150, 333])
    assert [c for c in range(0, 401) if t(c)] == [0, 100, 150, 200, 300, 333, 400]
    assert [t.next_after(c) for c in (0, 100, 149, 150, 333)] == [100, 150, 150, 200, 400]
    assert as_trigger(np.int64(50)) == Periodic(50)
    for bad in (True, "100", 2.5):
        with pytest.raises(TypeError, match="a trigger is a Trigger or a whole number"):
            as_trigger(bad)


def test_a_trigger_that_goes_backwards_is_named_not_a_hang():
    class Stuck(Cycles):
        def next_after(self, cycle):
            return cycle

    sim = Simulation(load_scene("standard", SHORT))
    sim.operations.writers.append(Recorder(Stuck([1])))
    with pytest.raises(RuntimeError, match="Recorder: its trigger .* gave cycle 0 as the next"):
        sim.run(100)


def test_a_failing_output_does_not_hide_why_the_run_stopped(tmp_path):
    """A writer whose finish fails is noted on the SimulationError that stopped the run, which
    stays the error raised; the other writers still finish (run.json says failed)."""
    import json

    from crushbed.errors import SimulationError
    from crushbed.sim.operations import Check

    class BrokenAtEnd(Writer):
        def finish(self, state, status):
            raise OSError("disk full")

    class StopAt200(Check):
        def check(self, state):
            if state.cycle == 200:
                raise SimulationError("stopped for the test", "energy")

    sim = Simulation(load_scene("standard", SHORT), out=tmp_path)
    sim.operations.writers.insert(0, BrokenAtEnd(Cycles([])))
    sim.operations.checks.append(StopAt200(100))
    with pytest.raises(SimulationError, match="stopped for the test") as stopped:
        sim.run()
    assert stopped.value.kind == "energy"
    assert any("disk full" in n for n in stopped.value.__notes__)
    assert json.loads((tmp_path / "run.json").read_text())["status"].startswith("failed")


def test_spin_a_bed_starts_with_is_energy_the_energy_check_counts():
    """A disc that starts spinning against a wall turns its spin's energy into motion: the
    energy check must count the spin it started with (m r^2 w^2 / 4), not only translation."""
    import numpy as np

    from crushbed.model import Bed, Breakage, Damping, Material, Scene
    from crushbed.scenes.generate import box_walls

    mat = Material("disc", kn=1.5e9, ks=1.5e9, friction=0.9, cohesion=0.0, density=2000.0)
    bed = Bed(np.array([[50.0, 10.0]]), np.array([10.0]), 0, w=np.array([2.0]))
    scene = Scene("spin", bed, box_walls(0.0, 100.0, 0.0, 100.0, 0), [mat],
                  damping=Damping(0.0, 0.0), breakage=Breakage(enabled=False),
                  gravity=(0.0, -1.0), velocity_cap=None, top_wall="top")
    sim = Simulation(scene).run(3000)
    assert abs(sim.engine.discs()["v"][0, 0]) > 1.0  # the spin became motion along the floor
