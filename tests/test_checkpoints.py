"""Checkpoints are untrusted input: every broken copy of a real checkpoint gives a one-line
`crushbed: error:` naming the file and the key or array, exit 2; never a signal (the compiled
kernel reading out of bounds) and never a traceback.

The copies (tests/checkpoint_fuzz.py) are made from a short ball run and a short pymunk run:
each array cut to 10 rows, index arrays shifted by +-1e5, dtypes changed, NaN injected,
arrays missing, pairs out of order, the npz truncated, random and bit-flipped (which may
also restart: a flipped bit in a field zipfile ignores changes nothing), the JSON
truncated, keys removed one by one, cycle -100, time NaN, bad rng states. All of them are
restarted with `crushbed run --restart` in one child process (the CLI's own `main`, so a
signal ends the child and shows here); a few are also run as `python -m crushbed.cli`, each in
its own process, as a user would.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import checkpoint_fuzz as fuzz
import numpy as np
import pytest
from conftest import floor, make_scene

from crushbed.errors import SceneError
from crushbed.scenes.scene import load_scene
from crushbed.sim import checkpoint as ckpt
from crushbed.sim.simulation import Simulation

ROOT = Path(__file__).resolve().parents[1]
ENGINES = {"ball": "pymunk", "pymunk": "ball"}


def _env() -> dict:
    path = os.pathsep.join([str(ROOT), os.environ.get("PYTHONPATH", "")]).rstrip(os.pathsep)
    return dict(os.environ, PYTHONPATH=path)


@pytest.fixture(scope="module")
def checkpoints(tmp_path_factory) -> dict[str, Path]:
    """A real checkpoint of each engine, after 300 cycles of the standard scene."""
    out = tmp_path_factory.mktemp("ck")
    made = {}
    for engine in ENGINES:
        scene = load_scene("standard", {"scene.cycles": 300, "scene.engine": engine})
        made[engine] = Simulation(scene).run().save_checkpoint(out / engine)
    return made


def _judge(case: dict, rc: int, stderr: str) -> str | None:
    """What is wrong with restarting from `case` (None: nothing)."""
    lines = stderr.strip().splitlines()
    if rc < 0:
        return f"killed by signal {-rc}"
    if "Traceback" in stderr:
        return "a traceback"
    if case["expect"] == "ok" or (case["expect"] == "any" and rc == 0):
        return None if rc == 0 else f"exit {rc}, expected 0"
    if rc != 2:
        return f"exit {rc}, expected 2"
    if len(lines) != 1 or not lines[0].startswith("crushbed: error: "):
        return "not one line 'crushbed: error: ...'"
    if f"checkpoint {case['path']}" not in lines[0]:
        return "does not name the checkpoint"
    missing = [n for n in case["names"] if n not in lines[0]]
    if missing:
        return f"does not name {missing}"
    return None


def _restart_all(cases: list[dict], tmp_path: Path, timeout: float, **spec) -> None:
    """Restart from every case in one child process (checkpoint_fuzz.py); fail naming the
    cases whose restart was not what they expect, or the one the child died or hung on."""
    path = tmp_path / "cases.json"
    path.write_text(json.dumps({"cases": cases, "out": str(tmp_path / "out"), **spec}))
    child = [sys.executable, str(ROOT / "tests" / "checkpoint_fuzz.py"), str(path)]
    try:
        done = subprocess.run(child, cwd=tmp_path, env=_env(), capture_output=True, text=True,
                              timeout=timeout)
    except subprocess.TimeoutExpired as exc:  # a case hung (memory read out of bounds can)
        done = subprocess.CompletedProcess(child, "timeout", exc.stdout or "", exc.stderr or "")
    stdout = done.stdout if isinstance(done.stdout, str) else done.stdout.decode()
    results = {r["case"]: r for r in map(json.loads, stdout.splitlines())}
    if done.returncode != 0:  # the child died or hung: at the first case without a result
        dead = next(c["case"] for c in cases if c["case"] not in results)
        pytest.fail(f"restarting from {dead} ended the process (exit {done.returncode}): "
                    f"{str(done.stderr)[-2000:]}")
    wrong = {c["case"]: (why, results[c["case"]]["stderr"].strip()[-300:])
             for c in cases if (why := _judge(c, results[c["case"]]["rc"],
                                              results[c["case"]]["stderr"]))}
    assert not wrong, f"{len(wrong)} of {len(cases)} cases: {json.dumps(wrong, indent=1)}"


def test_every_broken_checkpoint_is_a_one_line_error(checkpoints, tmp_path):
    cases = []
    for engine, other in ENGINES.items():
        folder = tmp_path / engine
        folder.mkdir()
        cases += fuzz.write_cases(checkpoints[engine], folder, engine, other,
                                  seed=len(engine))
    _restart_all(cases, tmp_path, timeout=300)
    assert len(cases) > 500


#: The chapter-7 machinery's checkpoints (issue 23): the rollers and the feed and outlets of
#: pinch_rolls after feeds, breaks and discharges, on each engine, and the periodic cell.
CHAPTER7 = [("pinch_rolls", "ball", "pymunk", 4000), ("pinch_rolls", "pymunk", "ball", 4000),
            ("periodic", "ball", None, 300)]


def _new_arrays(arrays: dict, standard: dict) -> list[str]:
    """The arrays a standard scene's checkpoint of the same engine has not."""
    return sorted(k for k in arrays if k not in standard)


def test_every_broken_roller_cell_and_feed_array_is_a_one_line_error(checkpoints, tmp_path):
    cases = []
    for scene, engine, other, cycles in CHAPTER7:
        sim = Simulation(load_scene(scene, {"scene.cycles": cycles, "scene.engine": engine}))
        src = sim.run().save_checkpoint(tmp_path / f"{scene}-{engine}")
        keys = _new_arrays(fuzz.read(src)[0], fuzz.read(checkpoints[engine])[0])
        assert keys, (scene, engine)
        folder = tmp_path / f"cases-{scene}-{engine}"
        folder.mkdir()
        cases += fuzz.write_cases(src, folder, engine, other, keys=keys, scene=scene,
                                  new_only=True)
    names = {c["case"] for c in cases}
    assert any("rol" in n for n in names) and any("cell" in n for n in names)
    assert any("bad0~feed" in n for n in names) and any("bad0~discharged" in n for n in names)
    _restart_all(cases, tmp_path, timeout=600, cycles=50)


#: Run as a user would, each in its own process: the issue's two crashes (rc 139, glibc's
#: abort) and one of each kind of damage.
CLI_CASES = [
    ("ball", "cut10:engine/wfs+wfn"), ("ball", "shift:engine/pi"),
    ("ball", "cut10:engine/x"), ("ball", "nan:engine/r"), ("ball", "tostr:engine/pi"),
    ("ball", "npz-truncated-half"), ("ball", "npz-random"), ("ball", "json-truncated"),
    ("ball", "nokey:cycle"), ("ball", "bad0:cycle"), ("ball", "bad0:time"),
    ("pymunk", "nan:engine/r"), ("pymunk", "cut10:engine/x"), ("ball", "ok"),
]


@pytest.fixture(scope="module")
def cli_cases(checkpoints, tmp_path_factory) -> dict[str, dict]:
    out = tmp_path_factory.mktemp("cli")
    cases = {}
    for engine, other in ENGINES.items():
        for c in fuzz.write_cases(checkpoints[engine], out, engine, other):
            cases[c["case"]] = c
    return cases


@pytest.mark.parametrize("engine,case", CLI_CASES, ids=[f"{e}-{c}" for e, c in CLI_CASES])
def test_restart_from_broken_checkpoint_on_the_command_line(cli_cases, engine, case,
                                                            tmp_path):
    c = cli_cases[fuzz._safe(f"{engine}-{case}")]
    done = subprocess.run([sys.executable, "-m", "crushbed.cli", *fuzz.argv(c, tmp_path / "out")],
                          cwd=tmp_path, env=_env(), capture_output=True, text=True, timeout=120)
    assert _judge(c, done.returncode, done.stderr) is None, (done.returncode, done.stderr)


def test_checkpoint_for_another_scene_names_file_and_walls(checkpoints):
    """A bed of one wall cannot continue a run of four: said, with the checkpoint and both
    scenes' walls."""
    scene = make_scene([[0.0, 5.0]], [1.0], walls=[floor()])
    for engine in ENGINES:
        with pytest.raises(SceneError, match=r"checkpoint .*\.json: written by scene "
                                             r"'drlik_standard', whose walls are bottom, right, "
                                             r"top, left \(here floor\); scene 'test' differs"):
            Simulation.from_checkpoint(checkpoints[engine], scene)


def test_load_converts_and_keeps_a_good_checkpoint(checkpoints):
    """What load returns is what was saved; the engine gets the kernel's dtypes."""
    for path in checkpoints.values():
        ck = ckpt.load(path, load_scene("standard"))
        assert ck.cycle == 300 and ck.time > 0 and ck.path == path
        assert ck.records.disc_id.dtype == np.int64 and len(ck.records.strength) == 100
        with np.load(path.with_suffix(".npz")) as z:
            for k, v in ck.engine_state.items():
                np.testing.assert_array_equal(v, z[f"engine/{k}"])
    from crushbed.engines.ball import BallEngine

    state = dict(ckpt.load(checkpoints["ball"]).engine_state)
    state["pi"] = state["pi"].astype(np.int32)
    assert BallEngine.check_state(state)["pi"].dtype == np.int64


def test_a_format_1_checkpoint_with_its_rows_inline_still_loads(checkpoints, tmp_path):
    """Format 1 kept the history rows in the JSON; format 2 names the CSV that holds them."""
    src = checkpoints["ball"]
    rows = ckpt.load(src).rows
    meta = json.loads(src.with_suffix(".json").read_text())
    assert set(meta["history"]) == {"file", "rows", "sha256", "last"} and "rows" not in meta
    meta.update(format=1, rows=rows)
    del meta["history"]
    path = tmp_path / "old"
    path.with_suffix(".json").write_text(json.dumps(meta))
    path.with_suffix(".npz").write_bytes(src.with_suffix(".npz").read_bytes())
    assert ckpt.load(path).rows == rows and len(rows) == 4
