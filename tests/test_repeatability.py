"""pymunk runs repeat byte for byte, in one process and in two (issue 10), and what a pymunk
restart reproduces.

Chipmunk's physics never depended on where its objects sit in memory, but pymunk's batch read
of the arbiters walks a hash set keyed by the shapes' addresses: the same contacts came back
in another order each run, and the wall forces and stresses summed over them rounded
differently (4e-16 in forces, 2e-14 in event angles). PymunkEngine sorts them by disc index.
"""

from __future__ import annotations

import subprocess
import sys

import numpy as np

from crushbed.scenes.scene import load_scene
from crushbed.sim.simulation import Simulation

FILES = ("history.csv", "events.csv", "bed_final.csv")
#: a short run that loads the bed and breaks a disc (at cycle 2500)
SHORT = {"platen.mode": "spring", "scene.cycles": 3000, "breakage.strength.value": 3e4}


def _same_files(a, b) -> None:
    for f in FILES:
        assert (a / f).read_bytes() == (b / f).read_bytes(), f"{f} differs"


def test_two_processes_give_byte_identical_outputs(tmp_path):
    sets = [arg for k, v in SHORT.items() for arg in ("--set", f"{k}={v}")]
    for name in ("a", "b"):
        subprocess.run([sys.executable, "-m", "crushbed.cli", "run", "standard", "--engine",
                        "pymunk", *sets, "--quiet", "--no-figures", "--out",
                        str(tmp_path / name)], check=True, capture_output=True)
    events = (tmp_path / "a" / "events.csv").read_text().splitlines()
    assert len(events) > 2  # a break is compared too (at cycle 2500)
    _same_files(tmp_path / "a", tmp_path / "b")


def test_one_process_gives_byte_identical_outputs(tmp_path):
    """The first run is kept alive, so the second one's Chipmunk objects sit elsewhere."""
    runs = [Simulation(load_scene("standard", SHORT), engine="pymunk", out=tmp_path / name).run()
            for name in ("a", "b")]
    assert runs[0].engine.space is not runs[1].engine.space
    _same_files(tmp_path / "a", tmp_path / "b")


def test_arbiters_are_read_in_disc_order():
    sim = Simulation(load_scene("standard", {**SHORT, "scene.cycles": 2000}), engine="pymunk")
    me, other, *_ = sim.run().engine._arbiters()
    assert len(me) > 0
    assert np.all(me >= 0) and np.all((other < 0) | (other > me))  # from the smaller disc
    key = me * (sim.engine.n + 10) + np.where(other < 0, other + 10, other)
    assert np.all(np.diff(key) > 0)


def test_restart_from_a_checkpoint_without_contacts_is_byte_identical(tmp_path):
    """At cycle 1000 the discs do not touch yet: a restart there has nothing of Chipmunk's to
    lose, and continues byte for byte (contacts form from about 1200; measured: identical up
    to about 2450, where the contact network forms and the solver's order shows, see the next
    test)."""
    scene = load_scene("standard", {"platen.mode": "spring", "scene.cycles": 2000,
                                    "scene.checkpoint_interval": 1000})
    whole = Simulation(scene, engine="pymunk", out=tmp_path / "whole").run()
    assert len(whole.engine._arbiters()[0]) > 0  # in contact by the end
    again = Simulation.from_checkpoint(tmp_path / "whole" / "checkpoints" / "cycle_0001000",
                                       scene, out=tmp_path / "again")
    assert again.engine._arbiters()[0].size == 0
    again.run(1000)
    _same_files(tmp_path / "whole", tmp_path / "again")


def test_restart_with_contacts_restores_the_state_not_the_solver(tmp_path):
    """What a pymunk restart reproduces once discs touch: every body's position, angle,
    velocity and spin, the platen's driver and the step count, bit for bit; and the first
    step's positions (integrated from those velocities before the solver runs). Not the
    velocities after it: the solver starts cold (pymunk keeps the last step's impulses for
    warm starting only inside Chipmunk) and visits the contacts in the order of Chipmunk's
    broadphase tree, which the restart rebuilds from the current positions; with 10
    sequential-impulse iterations that order alone moves velocities by ~1e-3 of the fastest
    disc in one step, and pymunk's own Space.copy(), which does keep the impulses, parts as
    much or more. So a restart continues the same bed, not the same digits."""
    scene = load_scene("standard", {"platen.mode": "spring", "breakage.enabled": False})
    whole = Simulation(scene, engine="pymunk").run(3000)
    assert int((whole.engine._arbiters()[4] > 0).sum()) > 10
    whole.save_checkpoint(tmp_path / "ck")
    again = Simulation.from_checkpoint(tmp_path / "ck", scene)
    state, restored = whole.engine.get_state(), again.engine.get_state()
    assert sorted(state) == sorted(restored)
    for key in state:
        assert np.array_equal(state[key], restored[key]), key
    k = whole.engine.cycles_per_step  # one pymunk step
    whole.engine.step(k)
    again.engine.step(k)
    a, b = whole.engine.discs(), again.engine.discs()
    assert np.array_equal(a["x"], b["x"])
    assert np.abs(a["v"] - b["v"]).max() <= 1e-2 * np.abs(a["v"]).max()
