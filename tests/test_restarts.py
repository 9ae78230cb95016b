"""A restart reproduces the run it continues (issue 23): every packaged scene on ball, from a
checkpoint after its first break (and feed), gives every output byte for byte; what a run
carries from cycle to cycle (the feed's random stream, its owed fraction and its clock) is in
the checkpoint."""

from __future__ import annotations

import json
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from crushbed.cli import main
from crushbed.sim.history import read_csv


def _data_lines(path: Path) -> list[str]:
    """A CSV log's header and rows (its units line left out)."""
    return [ln for ln in path.read_text().splitlines() if ln and not ln.startswith("#")]

#: scene: (cycles, checkpoint cycle): the checkpoint after the scene's first break (standard
#: 22,250, roller_across 21,750) and, in pinch_rolls, after feeds, breaks and discharges; the
#: periodic cell breaks nothing by 23,000 cycles and is restarted mid-strain.
CASES = {"standard": (23000, 22500), "periodic": (12000, 6000),
         "roller_across": (22500, 22000), "pinch_rolls": (9000, 5000)}
OUTPUTS = ("history.csv", "events.csv", "bed_final.csv", "psd.csv", "discharge.csv")


@pytest.mark.parametrize("name", sorted(CASES))
def test_a_restart_gives_the_uninterrupted_runs_outputs_byte_for_byte(tmp_path, name):
    cycles, at = CASES[name]
    whole, part = tmp_path / "whole", tmp_path / "part"
    args = ["run", name, "--no-figures", "--quiet", "--set", f"scene.cycles={cycles}"]
    assert main([*args, "--out", str(whole), "--checkpoint-every", str(at)]) == 0
    ck = whole / "checkpoints" / f"cycle_{at:07d}"
    assert main([*args, "--restart", str(ck), "--out", str(part)]) == 0
    for f in OUTPUTS:
        if (whole / f).exists() or (part / f).exists():
            assert (part / f).read_bytes() == (whole / f).read_bytes(), f"{name}: {f} differs"
    a, b = (json.loads((p / "run.json").read_text()) for p in (whole, part))
    for key in ("cycle", "time", "n_discs", "n_broken", "warnings"):
        assert a[key] == b[key], key
    final = f"cycle_{cycles:07d}.npz"
    assert (part / "checkpoints" / final).read_bytes() == (
        whole / "checkpoints" / final).read_bytes()


# ------------------------------------------------------------------ rollers across engines
def _roller_rows(path):
    from crushbed.sim.history import read_csv

    h = read_csv(path)
    return {int(c): (x, y) for c, x, y in zip(h["cycle"], h["roller_roller_x"],
                                              h["roller_roller_y"], strict=True)}


@pytest.mark.parametrize("first, then", [("pymunk", "ball"), ("ball", "pymunk")])
def test_a_roller_goes_on_where_it_was_on_the_other_engine(tmp_path, first, then):
    """Issue 23 rows 4 and 5: a pymunk checkpoint continued on ball put the roller back at its
    scene start; a ball one was refused by pymunk ("array 'engine/roller_state' is
    missing"). The roller is driven at (1.5, -0.3) from cycle 1000: after the restart it
    goes on from where it was, at that drive, on either engine."""
    args = ["run", "roller_across", "--no-figures", "--quiet", "--set", "loading.1.cycle=1000"]
    a, b = tmp_path / "a", tmp_path / "b"
    assert main([*args, "--engine", first, "--cycles", "2000", "--checkpoint-every", "2000",
                 "--out", str(a)]) == 0
    assert main([*args, "--engine", then, "--restart",
                 str(a / "checkpoints" / "cycle_0002000"), "--cycles", "500",
                 "--out", str(b)]) == 0
    before, after = _roller_rows(a / "history.csv"), _roller_rows(b / "history.csv")
    assert after[2000] == before[2000]
    dt = json.loads((b / "run.json").read_text())["engine"]["dt"]
    moved = np.subtract(after[2500], after[2000])
    np.testing.assert_allclose(moved, np.array([1.5, -0.3]) * 500 * dt, rtol=1e-9)


def test_a_restart_applies_a_changed_roller_and_says_so(tmp_path):
    """Issue 23 row 6: --set roller.0.spin (or radius) on a restart was silently ignored."""
    a, b = tmp_path / "a", tmp_path / "b"
    args = ["run", "pinch_rolls", "--no-figures", "--quiet"]
    assert main([*args, "--cycles", "1000", "--checkpoint-every", "1000", "--out", str(a)]) == 0
    assert main([*args, "--restart", str(a / "checkpoints" / "cycle_0001000"), "--cycles",
                 "200", "--set", "roller.0.spin=-0.05", "--set", "roller.1.radius=90.0",
                 "--out", str(b)]) == 0
    info = json.loads((b / "run.json").read_text())
    assert info["restarted_from"]["changed"] == [
        "roller 'left_roll' spin: -0.02 -> -0.05", "roller 'right_roll' radius: 100 -> 90"]
    from crushbed.sim.history import read_csv

    h = read_csv(b / "history.csv")
    assert h["roller_left_roll_spin"][-1] == -0.05 and h["roller_right_roll_spin"][-1] == 0.02


def test_a_restart_with_other_rollers_is_refused(tmp_path, capsys):
    a = tmp_path / "a"
    assert main(["run", "pinch_rolls", "--no-figures", "--quiet", "--cycles", "200",
                 "--out", str(a)]) == 0
    capsys.readouterr()
    ck = a / "checkpoints" / "cycle_0000200"
    assert main(["run", "pinch_rolls", "--quiet", "--restart", str(ck), "--cycles", "10",
                 "--set", 'roller.1.name="third"', "--out", str(tmp_path / "b")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "whose rollers are left_roll, right_roll (here left_roll, third)" \
        in err[0]


# ------------------------------------------------------------------ nonsense in a checkpoint
def _broken(tmp_path, scene: str, cycles: int, change) -> Path:
    """A checkpoint of `scene` after `cycles` cycles with `change(arrays, meta)` applied."""
    out = tmp_path / "src"
    assert main(["run", scene, "--no-figures", "--quiet", "--cycles", str(cycles),
                 "--out", str(out)]) == 0
    ck = out / "checkpoints" / f"cycle_{cycles:07d}"
    with np.load(ck.with_suffix(".npz")) as z:
        arrays = {k: z[k].copy() for k in z.files}
    meta = json.loads(ck.with_suffix(".json").read_text())
    CHECKPOINT_DIR[:] = [ck.parent]
    change(arrays, meta)
    np.savez(ck.with_suffix(".npz"), **arrays)
    ck.with_suffix(".json").write_text(json.dumps(meta))
    return ck


def _discharge_rows(meta) -> tuple[Path, list[dict]]:
    from crushbed.sim.history import read_rows

    file = CHECKPOINT_DIR[0] / meta["discharged"]["file"]
    return file, read_rows(file, meta["discharged"]["rows"])


def _forge_discharge(meta, key, value) -> None:
    """The first discharge's `key` set to `value` in the CSV, and the hash made to agree."""
    from crushbed.sim import checkpoint as ckpt
    from crushbed.sim.history import DISCHARGE_UNITS, CsvLog, row_lines

    file, rows = _discharge_rows(meta)
    rows[0][key] = value
    log = CsvLog(file, list(DISCHARGE_UNITS), DISCHARGE_UNITS)
    for row in rows:
        log.write(row)
    log.close()
    meta["discharged"]["sha256"] = ckpt._digest(row_lines(rows))


def _list_discharges(meta, key, value) -> None:
    """The discharges listed in the JSON, as checkpoints before the CSV had them."""
    _, rows = _discharge_rows(meta)
    rows[0][key] = value
    del meta["discharged"]
    meta["discharges"] = rows


CHECKPOINT_DIR: list[Path] = []  # the folder of the checkpoint `_broken` changes


def _rol(col, value):
    from crushbed.engines.ball import roller_kernel as rk

    def change(arrays, meta):
        arrays["engine/rol"][0, getattr(rk, col)] = value
    return change


@pytest.mark.parametrize("scene, change, says", [
    ("pinch_rolls", _rol("KN", -1.5e9), "array 'engine/rol': roller 0's kn is -1500000000.0"),
    ("pinch_rolls", _rol("INERTIA", -1.0), "roller 0's moment of inertia is -1.0, not > 0"),
    ("pinch_rolls", _rol("MASS", 0.0), "roller 0's mass is 0.0, not > 0"),
    ("pinch_rolls", _rol("FREE_TURN", 7.0), "roller 0's rotate flag is 7.0, not 0"),
    ("pinch_rolls", _rol("CX", np.nan), "array 'engine/rol'"),
    ("periodic", lambda a, m: a["engine/x"].__setitem__((0, 0), 1e6),
     "array 'engine/x': disc 0 at x = 1000000.0 is outside the periodic cell"),
    ("pinch_rolls", lambda a, m: a.__setitem__("sim/parent", a["sim/disc_id"].copy()),
     "array 'sim/parent': disc 0 (id 0) has parent 0, not an older disc"),
    # a discharge of radius NaN or from an outlet the run had not, its CSV and hash made to
    # agree (a forged file), and in the older form, listed in the JSON
    ("pinch_rolls", lambda a, m: _forge_discharge(m, "r", float("nan")),
     "key 'discharged': entry 0: 'r' is float nan, not a finite number"),
    ("pinch_rolls", lambda a, m: _forge_discharge(m, "outlet", 3),
     "key 'discharges': entry 0: radius 7.5, outlet 3: expected a radius > 0 and one of its "
     "run's outlets (0 to 0)"),
    ("pinch_rolls", lambda a, m: _list_discharges(m, "r", -1.0),
     "key 'discharges': entry 0: radius -1.0"),
    ("pinch_rolls", lambda a, m: m["discharged"].__setitem__("sha256", "0" * 64),
     "is not the discharges it was written with"),
    ("pinch_rolls", lambda a, m: m["feed"]["inlets"][0].__setitem__("owed", -4.0),
     "key 'feed'.inlets[0].owed: expected a finite number >= 0, got float -4.0"),
])
def test_a_checkpoint_with_nonsense_in_the_new_arrays_is_refused(tmp_path, capsys, scene,
                                                                 change, says):
    """Issue 23 rows 7 and 8: a roller's stiffness -1.5e9 crashed (ZeroDivisionError);
    inertia -1, mass 0, a mode flag 7, a disc at x = 1e6 in a periodic cell, every parent its
    own id, a discharge of radius NaN were accepted."""
    ck = _broken(tmp_path, scene, 4000 if scene == "pinch_rolls" else 200, change)
    capsys.readouterr()
    out = tmp_path / "again"
    assert main(["run", scene, "--quiet", "--no-figures", "--restart", str(ck), "--cycles",
                 "10", "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith(f"crushbed: error: checkpoint {ck}"), err
    assert says in err[0], err[0]


def test_an_older_checkpoint_without_the_rollers_motion_continues_on_its_engine(tmp_path,
                                                                                capsys):
    """Written before rollers moved between engines (no portable roller arrays): it continues
    on the engine that wrote it, and another engine says why it cannot."""
    def drop(arrays, meta):
        for k in [k for k in arrays if k.startswith("engine/portable/roller_")]:
            del arrays[k]

    ck = _broken(tmp_path, "pinch_rolls", 300, drop)
    args = ["run", "pinch_rolls", "--quiet", "--no-figures", "--restart", str(ck),
            "--cycles", "10"]
    assert main([*args, "--out", str(tmp_path / "same")]) == 0
    capsys.readouterr()
    assert main([*args, "--engine", "pymunk", "--out", str(tmp_path / "other")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert err == [f"crushbed: error: checkpoint {ck}.npz: array 'engine/portable/roller_x' is "
                   "missing: it was written before rollers moved between engines; continue it "
                   "on the ball engine"]


# ------------------------------------------------------------------ the logs beside a checkpoint
def test_checkpoints_refer_to_discharge_csv_and_do_not_grow_with_it(tmp_path):
    """Issue 23 row 12: each checkpoint's JSON copied every discharge so far (15 -> 104 KB
    over a run); it now names discharge.csv's first rows and their hash, as the history."""
    out = tmp_path / "a"
    assert main(["run", "pinch_rolls", "--no-figures", "--quiet", "--cycles", "12000",
                 "--checkpoint-every", "4000", "--out", str(out)]) == 0
    sizes = []
    for c in (4000, 8000, 12000):
        meta = json.loads((out / "checkpoints" / f"cycle_{c:07d}.json").read_text())
        assert "discharges" not in meta and meta["discharged"]["file"] == "../discharge.csv"
        sizes.append((out / "checkpoints" / f"cycle_{c:07d}.json").stat().st_size)
    assert meta["discharged"]["rows"] == len(read_csv(out / "discharge.csv")["r"]) > 10
    assert max(sizes) < 1.5 * min(sizes)


def test_a_restart_without_the_outlets_keeps_the_discharges_so_far(tmp_path):
    """Issue 23 row 11: with the feed removed (--set inlet=[] --set outlet=[]) the restart
    wrote no discharge.csv, although the checkpoint held the discharges."""
    a, b = tmp_path / "a", tmp_path / "b"
    assert main(["run", "pinch_rolls", "--no-figures", "--quiet", "--cycles", "6000",
                 "--out", str(a)]) == 0
    assert main(["run", "pinch_rolls", "--no-figures", "--quiet", "--restart",
                 str(a / "checkpoints" / "cycle_0006000"), "--cycles", "100", "--set",
                 "inlet=[]", "--set", "outlet=[]", "--out", str(b)]) == 0
    assert (b / "discharge.csv").read_bytes() == (a / "discharge.csv").read_bytes()
    assert "discharged" in set(read_csv(b / "psd.csv")["population"])


def test_a_restart_whose_history_is_gone_goes_on_from_the_row_it_carries(tmp_path, capsys):
    """Issue 23 row 13: a restart after the run's history.csv was deleted was refused, with
    no word on how to go on. The checkpoint carries its last row: the restart goes on, says
    that the history before it is gone, and its residual and sums go on as if it were
    there."""
    a, b, whole = tmp_path / "a", tmp_path / "b", tmp_path / "whole"
    args = ["run", "standard", "--no-figures", "--quiet"]
    assert main([*args, "--cycles", "3000", "--checkpoint-every", "2000", "--out", str(a)]) == 0
    assert main([*args, "--cycles", "3000", "--out", str(whole)]) == 0
    (a / "history.csv").unlink()
    capsys.readouterr()
    assert main([*args, "--restart", str(a / "checkpoints" / "cycle_0002000"), "--cycles",
                 "1000", "--out", str(b)]) == 0
    err = capsys.readouterr().err
    assert "warning: the history before cycle 2000 is gone" in err
    info = json.loads((b / "run.json").read_text())
    assert "history.csv is missing" in info["restarted_from"]["history"]
    rows = _data_lines(b / "history.csv")
    ref = _data_lines(whole / "history.csv")
    assert rows[0] == ref[0] and rows[1:] == ref[-len(rows) + 1:]


# ------------------------------------------------------------------ run.json and signals
def test_run_json_is_rewritten_in_place_when_the_disk_is_full(tmp_path, monkeypatch):
    """Issue 23 row 14: a full disk ended the run with one line, but run.json still said
    "running" (its atomic update needs room for a second copy). It is rewritten in place."""
    from crushbed.scenes.scene import load_scene
    from crushbed.sim import checkpoint as ckpt
    from crushbed.sim.simulation import Simulation

    out = tmp_path / "full"
    sim = Simulation(load_scene("standard", {"scene.cycles": 200}), out=out)
    real = ckpt.atomic
    started = []

    def full(path):
        if path.name == "run.json" and started:
            raise OSError(28, "No space left on device")
        started.append(path)
        return real(path)

    monkeypatch.setattr(ckpt, "atomic", full)
    with pytest.raises(OSError, match="No space left"):
        sim.run()
    assert json.loads((out / "run.json").read_text())["status"] == "completed"


def test_a_killed_run_reads_as_interrupted(tmp_path):
    """kill -9 leaves run.json at "running" and the lock: whoever reads the folder is told
    the run was interrupted, since the lock's process is gone."""
    from crushbed.sim import run_folder

    proc = subprocess.Popen([sys.executable, "-m", "crushbed.cli", "run", "standard",
                             "--cycles", "10000000", "--quiet", "--no-figures",
                             "--out", str(tmp_path / "k")])
    deadline = time.time() + 120
    while time.time() < deadline and run_folder.status(tmp_path / "k") != "running":
        time.sleep(0.05)
    assert run_folder.status(tmp_path / "k") == "running"
    proc.kill()
    proc.wait()
    assert json.loads((tmp_path / "k" / "run.json").read_text())["status"] == "running"
    assert run_folder.status(tmp_path / "k").startswith("interrupted: its process ended")


@pytest.mark.parametrize("scene", ["pinch_rolls", "periodic"])
def test_sigterm_stops_a_chapter7_run_within_2_s_at_an_exact_checkpoint(tmp_path, scene):
    out = tmp_path / "s"
    proc = subprocess.Popen([sys.executable, "-m", "crushbed.cli", "run", scene, "--cycles",
                             "10000000", "--quiet", "--no-figures", "--out", str(out)],
                            stderr=subprocess.PIPE, text=True)
    deadline = time.time() + 120
    while time.time() < deadline:
        h = out / "history.csv"
        if h.exists() and len(h.read_text().splitlines()) > 8:
            break
        time.sleep(0.05)
    t = time.perf_counter()
    proc.send_signal(signal.SIGTERM)
    _, err = proc.communicate(timeout=60)
    assert time.perf_counter() - t < 2.0
    assert proc.returncode == 130, err
    cycle = int(err.split("at cycle ")[1].split(";")[0])
    info = json.loads((out / "run.json").read_text())
    assert info["status"] == f"interrupted at cycle {cycle}: SIGTERM"
    assert (out / "checkpoints" / f"cycle_{cycle:07d}.json").exists()


def test_a_restart_that_adds_the_feed_ends_with_its_summary_and_figures(tmp_path, capsys):
    """The history keeps its first row's columns, so a feed added at a restart has none: the
    summary and the load figure go without them instead of failing at the end."""
    a, b = tmp_path / "a", tmp_path / "b"
    assert main(["run", "pinch_rolls", "--no-figures", "--quiet", "--cycles", "300",
                 "--set", "inlet=[]", "--set", "outlet=[]", "--out", str(a)]) == 0
    assert main(["run", "pinch_rolls", "--restart", str(a / "checkpoints" / "cycle_0000300"),
                 "--cycles", "300", "--out", str(b)]) == 0
    assert "roller 'left_roll' force" in capsys.readouterr().out.splitlines()[-1]
    assert (b / "force_curve.png").exists()
    assert "feed" in json.loads((b / "run.json").read_text())["restarted_from"]
