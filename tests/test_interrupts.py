"""A run stopped by a signal, a busy output folder and a failed write (issue: outputs never
lie). Each case asserts the exit code, the one-line message and what survives on disk."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from crushbed.errors import SceneError
from crushbed.scenes.scene import load_scene
from crushbed.sim.simulation import Simulation

CLI = [sys.executable, "-m", "crushbed.cli", "run", "standard", "--quiet", "--no-figures"]


def _rows(path: Path) -> dict[int, str]:
    """history.csv's data lines by cycle."""
    lines = [ln for ln in path.read_text().splitlines()[2:] if ln]
    return {int(ln.split(",")[0]): ln for ln in lines}


def _run_until_sampled(out: Path, cycle: int, sig: int) -> subprocess.CompletedProcess:
    """Start a long run into `out`, send `sig` once its history has passed `cycle`."""
    proc = subprocess.Popen([*CLI, "--cycles", "200000", "--out", str(out)],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    deadline = time.time() + 120
    while time.time() < deadline and proc.poll() is None:
        h = out / "history.csv"
        if h.exists() and any(c >= cycle for c in _rows(h)):
            break
        time.sleep(0.005)
    proc.send_signal(sig)
    out_, err = proc.communicate(timeout=120)
    return subprocess.CompletedProcess(proc.args, proc.returncode, out_, err)


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM])
def test_a_signal_stops_at_an_exact_cycle_and_the_restart_reproduces_the_run(tmp_path, sig):
    """The stretch under way finishes, the checkpoint is of that cycle, run.json says so, the
    exit is 130 with one line; restarting from the checkpoint gives the uninterrupted run's
    history rows byte for byte (ball)."""
    done = _run_until_sampled(tmp_path / "a", 2000, sig)
    name = signal.Signals(sig).name
    assert done.returncode == 130, done.stderr
    lines = done.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith(f"crushbed: interrupted by {name} at cycle ")
    cycle = int(lines[0].split("at cycle ")[1].split(";")[0])
    info = json.loads((tmp_path / "a" / "run.json").read_text())
    assert info["status"] == f"interrupted at cycle {cycle}: {name}" and info["cycle"] == cycle
    ckpt = tmp_path / "a" / "checkpoints" / f"cycle_{cycle:07d}"
    assert lines[0].endswith(f"continue with --restart {ckpt} --out {tmp_path / 'a'}")
    assert json.loads(ckpt.with_suffix(".json").read_text())["cycle"] == cycle

    more = 1500
    subprocess.run([*CLI, "--restart", str(ckpt), "--cycles", str(more), "--out",
                    str(tmp_path / "b")], check=True)
    subprocess.run([*CLI, "--cycles", str(cycle + more), "--out", str(tmp_path / "ref")],
                   check=True)
    ref, again = _rows(tmp_path / "ref" / "history.csv"), _rows(tmp_path / "b" / "history.csv")
    after = [c for c in ref if c > cycle]
    assert after and [again[c] for c in after] == [ref[c] for c in after]


def test_a_second_run_into_a_busy_folder_is_refused_and_touches_nothing(tmp_path):
    out = tmp_path / "busy"
    Simulation(load_scene("standard", {"scene.cycles": 200}), out=out).run()
    before = {p.name: p.read_bytes() for p in out.iterdir() if p.is_file()}
    sleeper = subprocess.Popen([sys.executable, "-c", "import time; time.sleep(60)"])
    try:
        (out / ".lock").write_text(str(sleeper.pid))
        with pytest.raises(SceneError, match=f"in use by another run \\(process "
                                             f"{sleeper.pid}\\); wait"):
            Simulation(load_scene("standard", {"scene.cycles": 200}), out=out).run()
        after = {p.name: p.read_bytes() for p in out.iterdir() if p.is_file()}
        assert after == {**before, ".lock": str(sleeper.pid).encode()}
    finally:
        sleeper.kill()
        sleeper.wait()
    # the lock's process is gone: the next run takes the folder over, and frees it after
    Simulation(load_scene("standard", {"scene.cycles": 200}), out=out).run()
    assert not (out / ".lock").exists()


def test_a_checkpoint_write_that_fails_leaves_nothing_that_looks_complete(tmp_path,
                                                                          monkeypatch):
    sim = Simulation(load_scene("standard", {"scene.cycles": 100})).run()

    def disk_full(*args, **kwargs):
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(np, "savez", disk_full)
    with pytest.raises(OSError, match="No space left"):
        sim.save_checkpoint(tmp_path / "ck")
    assert sorted(os.listdir(tmp_path)) == []


def test_a_stop_inside_the_engine_reports_its_exact_cycle():
    """A wall at -50 units/s drives a disc through it: the ball engine stops inside a stretch,
    and the run reports the cycle it stopped in, whatever the sample interval (the stretches
    the loop asks for)."""
    from crushbed.errors import SimulationError
    from crushbed.model import LoadStep

    stopped = []
    for interval in (100, 7, 1):
        scene = load_scene("standard", {"scene.sample_interval": interval})
        scene.loading = [LoadStep(0, "top", (0.0, -50.0))]
        sim = Simulation(scene)
        with pytest.raises(SimulationError, match="passed through wall 'top'") as exc:
            sim.run(3000)
        assert f"(stopped at cycle {sim.cycle};" in str(exc.value)
        stopped.append(sim.cycle)
    assert len(set(stopped)) == 1 and 0 < stopped[0] < 100, stopped


@pytest.mark.parametrize("options, intervals, speed", [
    ({"cycles_per_step": 1}, (100, 7, 1), 50.0),
    ({"cycles_per_step": 2}, (100, 10, 2), 50.0),  # stretches must be whole steps
    ({"cycles_per_step": 1, "substeps": 2}, (100, 7, 1), 100.0),
])
def test_pymunk_stops_at_the_exact_step(options, intervals, speed):
    """pymunk checks after every step (issue 10: it used to say 100 for 116): the run stops at
    the same cycle whatever the stretches, a sample interval of 1 (a stretch of one cycle)
    being the reference. The cycle reported is the one at whose end the step that broke
    through ended (with cycles_per_step 2 an even one; with substeps the cycle the step is
    in), and the engine stopped at that step."""
    from crushbed.errors import SimulationError
    from crushbed.model import LoadStep

    stopped = []
    for interval in intervals:
        scene = load_scene("standard", {"scene.sample_interval": interval,
                                        "platen.mode": "kinematic",  # the wall, driven through
                                        **{f"engine.pymunk.{k}": v for k, v in options.items()}})
        scene.loading = [LoadStep(0, "top", (0.0, -speed))]
        sim = Simulation(scene, engine="pymunk")
        with pytest.raises(SimulationError, match="passed through wall 'top'") as exc:
            sim.run(3000)
        assert f"(stopped at cycle {sim.cycle};" in str(exc.value)
        assert sim.time == pytest.approx(sim.cycle * sim.engine.dt, rel=1e-12)
        eng = sim.engine
        steps = int(eng.get_state()["timestep"][2])  # pymunk steps taken
        assert (sim.cycle - 1) * eng.substeps < steps * eng.cycles_per_step \
            <= sim.cycle * eng.substeps
        stopped.append(sim.cycle)
    assert len(set(stopped)) == 1 and stopped[0] % 100 != 0, stopped
    assert stopped[0] % options["cycles_per_step"] == 0


@pytest.mark.parametrize("spin", [0.0, 1e-6])
def test_pymunk_stops_at_the_exact_step_on_a_slanted_or_turning_wall(spin):
    """A slanted wall (and one that turns) is checked by its discs' exact heights, not from
    their box: a disc fired through it stops the run at one cycle whatever the stretches."""
    import functools

    from conftest import make_scene, material

    from crushbed.errors import SimulationError
    from crushbed.scenes.builder import SceneBuilder

    ramp = functools.partial(SceneBuilder.wall, name="ramp", point=(-100.0, -57.735),
                             angle=30.0, length=300.0, material=0, spin=spin or None)
    stopped = []
    for interval in (100, 7, 1):
        scene = make_scene([[0.0, 20.0]], [1.0], v=[[0.0, -400.0]], walls=[ramp],
                           materials=[material(kn=1e3, friction=0.0)], frac=0.2,
                           sample_interval=interval, check_scales=False)  # too fast on purpose
        sim = Simulation(scene, engine="pymunk")
        with pytest.raises(SimulationError, match="disc 0 passed through wall 'ramp'"):
            sim.run(300)
        stopped.append(sim.cycle)
    assert len(set(stopped)) == 1 and stopped[0] < 7, stopped


@pytest.mark.filterwarnings("ignore:invalid value:RuntimeWarning")  # inf * 0 in the check
@pytest.mark.parametrize("value", [float("nan"), float("inf"), -float("inf")])
@pytest.mark.parametrize("cycles_per_step", [1, 2])
def test_pymunk_stops_at_the_step_a_velocity_goes_bad(value, cycles_per_step):
    """A disc given a velocity that is not finite is caught after the very next step: cycle
    1 of the stretch, or 2 where one step covers 2 cycles."""
    from crushbed.engines import make_engine
    from crushbed.errors import SimulationError

    eng = make_engine(load_scene("standard", {"engine.pymunk.cycles_per_step":
                                              cycles_per_step}), "pymunk")
    eng.step(10)
    eng._discs[7][0].velocity = (0.0, value)
    with pytest.raises(SimulationError, match="disc 7: position or velocity") as exc:
        eng.step(40)
    assert exc.value.kind == "nan" and exc.value.cycle_in_stretch == cycles_per_step


def test_checkpoints_do_not_grow_with_the_run_and_a_restart_cuts_the_history_back(tmp_path):
    out = tmp_path / "run"
    scene = load_scene("standard", {"scene.cycles": 6000, "scene.checkpoint_interval": 1000})
    Simulation(scene, out=out).run()
    sizes = [(out / "checkpoints" / f"cycle_{c:07d}.json").stat().st_size
             for c in range(1000, 7000, 1000)]
    assert max(sizes) < 1.2 * min(sizes), sizes  # the rows stay in history.csv
    again = Simulation.from_checkpoint(out / "checkpoints" / "cycle_0002000", scene, out=out)
    again.run(500)
    cycles = [int(c) for c in _rows(out / "history.csv")]
    assert cycles == sorted(set(cycles)) and cycles[-1] == 2500 and 2000 in cycles
    # the 6000-cycle checkpoint's history has been cut away: said, not misread
    with pytest.raises(ValueError, match="rows, 61 expected"):
        Simulation.from_checkpoint(out / "checkpoints" / "cycle_0006000", scene)
