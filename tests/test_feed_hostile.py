"""Issue 23's table, the feed's rows: a careless or hostile feed gets a one-line error at build
(exit 2, nothing written) or a warning said once, never a hang; names are names."""

from __future__ import annotations

import json
import subprocess
import sys
import time

import pytest
from test_hostile_inputs import one_line_error, run_args

from crushbed.scenes.scene import load_scene
from crushbed.sim.simulation import Simulation


@pytest.mark.parametrize("sets, says", [
    # rows 2 and 3: a rate the region cannot take (it hung for 14 min; 2000 cycles took 40 s)
    (["inlet.0.rate=1e12"], ["inlet 'hopper': its rate of 1e+12 discs per unit time asks for",
                             "at most 64.3 discs per unit time"]),
    (["inlet.0.rate=100"], ["its rate of 100 discs per unit time asks for 205 discs at each feed",
                            "at most 64.3"]),
    # row 2: discs so small that one feed would be 1e16 of them
    (["inlet.0.sizes=[[1e-6, 1]]"], ["inlet 'hopper': a feed would add 9.82e+15 discs at once",
                                     "at most 100,000"]),
    # row 10: a region outside every wall, a velocity that jumps, stop before start
    (["inlet.0.region=[1000.0, 1200.0, 0.0, 100.0]"],
     ["inlet 'hopper': its region [1000, 1200] x [0, 100] is not inside the walls' extent"]),
    (["inlet.0.velocity=[0.0, -1e6]"], ["inlet 'hopper': its velocity [0.0, -1000000.0] carries",
                                        "at most 611 length/time"]),
    (["inlet.0.start=500", "inlet.0.stop=100"],
     ["inlet 'hopper': stop (cycle 100) is before start (cycle 500): it would never feed"]),
    (["inlet.0.region=[-100.0, 100.0, 90.0, 300.0]"],
     ["roller 'left_roll' reaches into its region"]),
    # row 9: names that a CSV header cannot hold
    (['roller.0.name="a\\nb"'], ["roller name 'a\\nb': use letters, digits, '_' and '-' only"]),
    (['wall.0.name="two words"'], ["wall name 'two words': use letters, digits"]),
    (['inlet.0.name="a,b"'], ["inlet name 'a,b'"]),
    (['outlet.0.name="x;y"'], ["outlet name 'x;y'"]),
])
def test_a_feed_that_cannot_work_is_refused_at_build(tmp_path, capsys, sets, says):
    args = run_args(tmp_path, "pinch_rolls", *[a for s in sets for a in ("--set", s)])
    t = time.perf_counter()
    one_line_error(args, capsys, tmp_path, *says)
    assert time.perf_counter() - t < 10.0


def test_a_material_name_is_a_name(tmp_path, capsys):
    scene = tmp_path / "bad.toml"
    text = (load_scene.__globals__["_data_dir"]() / "standard.toml").read_text()
    scene.write_text(text.replace("[materials.disc]", '[materials."glass beads"]').replace(
        'material = "disc"', 'material = "glass beads"'))
    one_line_error(run_args(tmp_path, str(scene)), capsys, tmp_path,
                   "material name 'glass beads': use letters, digits")


def test_a_rate_the_bed_leaves_no_room_for_is_said_once(tmp_path):
    """Just under what its region holds, the hopper's rate fills it within a few feeds: the
    discs still owed wait, capped at a region's worth, and the run says so once, with the
    numbers; the feed stays bounded (4,000 cycles in seconds, not minutes)."""
    out = tmp_path / "run"
    sim = Simulation(load_scene("pinch_rolls", {"inlet.0.rate": 60.0, "scene.cycles": 4000}),
                     out=out)
    t = time.perf_counter()
    sim.run()
    assert time.perf_counter() - t < 30.0
    said = [w for w in sim.run_warnings() if "cannot keep up" in w]
    assert len(said) == 1
    assert said[0].startswith("inlet 'hopper' cannot keep up with its rate of 60 discs per "
                              "unit time: by cycle ")
    feed = sim.feeds[0]
    assert feed.owed <= feed.most == load_scene("pinch_rolls").inlets[0].most_discs()
    assert said == [w for w in json.loads((out / "run.json").read_text())["warnings"]
                    if "cannot keep up" in w]


def test_the_cli_says_a_feed_cannot_keep_up(tmp_path):
    done = subprocess.run([sys.executable, "-m", "crushbed.cli", "run", "pinch_rolls",
                           "--set", "inlet.0.rate=60.0", "--cycles", "2000", "--no-figures",
                           "--quiet", "--out", str(tmp_path / "a")],
                          capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr
    assert [ln for ln in done.stderr.splitlines() if "cannot keep up" in ln][0].startswith(
        "crushbed: warning: inlet 'hopper' cannot keep up")


def test_an_outlet_over_the_inlet_is_warned():
    from crushbed.scenes.checks import scene_warnings

    scene = load_scene("pinch_rolls", {"outlet.0.region": [-320.0, 320.0, 200.0, 520.0]})
    assert scene_warnings(scene) == [
        "outlet 'product' overlaps inlet 'hopper': what is fed there can be taken out before "
        "it reaches the bed"]
