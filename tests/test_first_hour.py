"""A new user's first hour (issue 22): the README's commands in any order, runs that never
overwrite each other, outputs that describe the scene that ran, progress in a batch log."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import crushbed
from crushbed.cli import main
from crushbed.engines import resolve_loading
from crushbed.scenes.checks import scene_warnings
from crushbed.scenes.scene import load_scene, packaged_scenes, parse_scene, scene_data
from crushbed.sim.history import read_csv
from crushbed.sim.simulation import Simulation

PACKAGE = Path(crushbed.__file__).resolve().parent
ROOT = PACKAGE.parent


# ------------------------------------------------------------------ the numba cache
def test_numba_caches_outside_the_package():
    """pip owns only the files it installed: a cache written into site-packages/crushbed
    outlived `pip install -e` and shadowed the editable install (ImportError on ENGINES)."""
    import numba

    folder = Path(os.environ["NUMBA_CACHE_DIR"]).resolve()
    assert folder == crushbed.cache.folder().resolve()
    assert Path(numba.config.CACHE_DIR).resolve() == folder
    assert PACKAGE not in folder.parents and folder != PACKAGE
    assert not list(PACKAGE.rglob("*.nbi")) and not list(PACKAGE.rglob("*.nbc"))


def test_the_cache_folder_can_be_chosen(tmp_path):
    code = "import crushbed, os; print(os.environ['NUMBA_CACHE_DIR'])"
    env = {k: v for k, v in os.environ.items() if k != "NUMBA_CACHE_DIR"}
    said = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                          env={**env, "CRUSHBED_CACHE_DIR": str(tmp_path)}, check=True).stdout
    assert Path(said.strip()) == tmp_path / "numba" / crushbed.cache.sources_digest()
    code = ("import crushbed, os, numba; from crushbed import cache; "
            "print(os.environ['NUMBA_CACHE_DIR'], numba.config.CACHE_DIR, cache.folder())")
    said = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                          env={**env, "NUMBA_CACHE_DIR": str(tmp_path / "x")}, check=True).stdout
    assert said.split() == [str(tmp_path / "x")] * 3  # the user's, for numba and crushbed


def test_an_edit_to_any_kernel_file_compiles_anew(tmp_path, monkeypatch):
    """numba's index checks only the file of the function it compiled: an edit to a file whose
    functions it inlined (cell_kernel.py, roller_kernel.py) kept the old code ("touch
    kernel.py"). The cache folder is named by every kernel file's contents instead."""
    from crushbed import cache

    for pattern in cache.KERNEL_SOURCES:
        for p in PACKAGE.glob(pattern):
            dest = tmp_path / p.relative_to(PACKAGE)
            dest.parent.mkdir(parents=True, exist_ok=True)
            dest.write_bytes(p.read_bytes())
    monkeypatch.setattr(cache, "_ROOT", tmp_path)
    monkeypatch.delenv("NUMBA_CACHE_DIR")
    before = cache.folder()
    assert before.name == cache.sources_digest() == crushbed.cache.folder().name
    roller = tmp_path / "engines" / "ball" / "roller_kernel.py"
    roller.write_text(roller.read_text() + "\n# an edit\n")
    assert cache.folder() != before and cache.folder().parent == before.parent


def test_the_installed_command_runs_after_both_readme_installs(tmp_path):
    """`.ci/run` runs the README's command 1 (pip install . and the standard scene) and then
    command 2 (pip install -e '.[test,lammps]' and this suite) in one venv: the console
    script must still import this checkout's crushbed and run."""
    script = Path(sys.executable).parent / "crushbed"
    if not script.exists():
        pytest.skip(f"no crushbed console script beside {sys.executable} (not installed)")
    out = tmp_path / "run"
    done = subprocess.run([str(script), "run", "standard", "--cycles", "200", "--out", str(out)],
                          capture_output=True, text=True, cwd=tmp_path, timeout=600)
    assert done.returncode == 0, done.stderr
    where = subprocess.run([sys.executable, "-c", "import crushbed; print(crushbed.__file__)"],
                           capture_output=True, text=True, cwd=tmp_path, check=True).stdout
    assert Path(where.strip()).resolve() == PACKAGE / "__init__.py"
    assert (out / "force_curve.png").exists() and (out / "psd.csv").exists()


# ------------------------------------------------------------------ run folders
def test_two_runs_without_out_get_two_folders(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    for _ in range(2):
        assert main(["run", "standard", "--cycles", "200", "--no-figures"]) == 0
    said = capsys.readouterr().out
    folders = sorted(p.name for p in (tmp_path / "runs").iterdir())
    assert folders == ["drlik_standard-1", "drlik_standard-2"]
    for name in folders:
        assert f"-> runs/{name}" in said
        info = json.loads((tmp_path / "runs" / name / "run.json").read_text())
        assert info["status"] == "completed" and info["cycle"] == 200


def test_an_out_that_holds_a_run_is_refused_and_overwrite_replaces_it(tmp_path, capsys):
    out = tmp_path / "a"
    assert main(["run", "standard", "--cycles", "200", "--out", str(out), "--quiet"]) == 0
    before = {p.name: p.read_bytes() for p in out.iterdir() if p.is_file()}
    (out / "notes.txt").write_text("mine")
    assert main(["run", "standard", "--cycles", "300", "--out", str(out), "--quiet"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert err == [f"crushbed: error: output folder {out} holds a run already (completed): "
                   "choose another --out, or add --overwrite to replace it"]
    assert {p.name: p.read_bytes() for p in out.iterdir() if p.is_file()} == {
        **before, "notes.txt": b"mine"}
    assert main(["run", "standard", "--cycles", "300", "--out", str(out), "--quiet",
                 "--overwrite", "--no-figures"]) == 0
    assert json.loads((out / "run.json").read_text())["cycle"] == 300
    assert not (out / "force_curve.png").exists()  # the old run's figure went with it
    assert (out / "notes.txt").read_text() == "mine"  # not crushbed's: kept


def test_overwrite_never_clears_a_folder_a_live_run_holds(tmp_path, capsys):
    out = tmp_path / "busy"
    assert main(["run", "standard", "--cycles", "100", "--out", str(out), "--quiet"]) == 0
    sleeper = subprocess.Popen([sys.executable, "-c", "import time; time.sleep(60)"])
    try:
        (out / ".lock").write_text(str(sleeper.pid))
        before = sorted(p.name for p in out.iterdir())
        assert main(["run", "standard", "--cycles", "100", "--out", str(out), "--quiet",
                     "--overwrite"]) == 2
        assert f"in use by another run (process {sleeper.pid})" in capsys.readouterr().err
        assert sorted(p.name for p in out.iterdir()) == before
    finally:
        sleeper.kill()
        sleeper.wait()


def test_overwrite_keeps_the_checkpoint_it_restarts_from(tmp_path, capsys):
    """--overwrite with a restart from the folder's own checkpoint continues it in place; from
    a checkpoint set aside inside the folder it is refused (clearing would delete it)."""
    out = tmp_path / "a"
    args = ["run", "standard", "--no-figures", "--quiet", "--checkpoint-every", "100"]
    assert main([*args, "--cycles", "300", "--out", str(out)]) == 0
    ck = out / "checkpoints" / "cycle_0000100"
    assert main([*args, "--cycles", "100", "--restart", str(ck), "--out", str(out),
                 "--overwrite"]) == 0
    kept = out / "before_restart_1" / "checkpoints" / "cycle_0000300"
    assert kept.with_suffix(".json").exists()
    capsys.readouterr()
    assert main([*args, "--cycles", "100", "--restart", str(kept), "--out", str(out),
                 "--overwrite"]) == 2
    assert "--overwrite would delete the checkpoint" in capsys.readouterr().err
    assert kept.with_suffix(".json").exists()


def _rows(path: Path) -> list[str]:
    return [ln for ln in path.read_text().splitlines() if ln and not ln.startswith("#")]


def test_a_restart_in_place_keeps_what_lay_past_its_checkpoint(tmp_path, capsys):
    """A restart from an earlier checkpoint into its own folder moves the later checkpoints
    and the old outputs aside, where they still restart; the run continues in place and, ball
    being deterministic, writes again the history it had."""
    out = tmp_path / "a"
    args = ["run", "standard", "--no-figures", "--checkpoint-every", "1000"]
    assert main([*args, "--cycles", "3000", "--out", str(out)]) == 0
    old = _rows(out / "history.csv")
    capsys.readouterr()
    ck = out / "checkpoints" / "cycle_0001000"
    assert main([*args, "--restart", str(ck), "--cycles", "2000", "--out", str(out)]) == 0
    aside = out / "before_restart_1"
    assert f"its outputs and checkpoints past that cycle are in {aside}" in capsys.readouterr().out
    assert _rows(aside / "history.csv") == old
    assert sorted(p.name for p in (aside / "checkpoints").iterdir()) == [
        f"cycle_000{c}000.{s}" for c in (2, 3) for s in ("json", "npz")]
    assert _rows(out / "history.csv") == old
    # a checkpoint set aside still restarts (it reads the history beside it)
    assert main([*args, "--restart", str(aside / "checkpoints" / "cycle_0002000"),
                 "--cycles", "500", "--out", str(tmp_path / "b")]) == 0
    assert _rows(tmp_path / "b" / "history.csv")[:22] == old[:22]


# ------------------------------------------------------------------ what the outputs say
SMOKE = {"standard": 3000, "periodic": 3000, "roller_across": 3000, "pinch_rolls": 12000}


@pytest.fixture(scope="module")
def packaged_runs(tmp_path_factory):
    """Each packaged scene at smoke size through the CLI: its folder and what it printed."""
    import contextlib
    import io

    done = {}
    for name, cycles in SMOKE.items():
        out = tmp_path_factory.mktemp(name) / "run"
        said, err = io.StringIO(), io.StringIO()
        with contextlib.redirect_stdout(said), contextlib.redirect_stderr(err):
            assert main(["run", name, "--cycles", str(cycles), "--out", str(out)]) == 0
        done[name] = (out, said.getvalue(), err.getvalue())
    return done


def test_every_packaged_scene_runs_without_a_scene_warning(packaged_runs):
    assert set(SMOKE) == set(packaged_scenes())
    for name in SMOKE:
        assert scene_warnings(load_scene(name)) == [], name
        assert "enclose" not in packaged_runs[name][2], name


@pytest.mark.parametrize("name, says", [
    ("standard", "force on wall 'top' "),
    ("periodic", "cell stress syy "),
    ("roller_across", "roller 'roller' force "),
    ("pinch_rolls", "roller 'left_roll' force "),
])
def test_the_summary_names_what_loads_the_bed(packaged_runs, name, says):
    out, said, _ = packaged_runs[name]
    last = said.strip().splitlines()[-1]
    assert last.startswith("crushbed: done in ") and says in last
    assert "top-wall" not in last
    if name == "periodic":
        assert " at volumetric strain " in last
    if name == "pinch_rolls":
        assert ", torque " in last and ", power " in last and "discharged" in last


def test_the_break_marks_are_events_csv_s_break_cycles(tmp_path, monkeypatch):
    """A feed raises the disc count too: the marks come from events.csv, not from the
    count (pinch_rolls marked 41 checks with breaks where events.csv held 22 breaks)."""
    from crushbed.sim.painter import Painter

    seen = {}
    real = Painter.draw

    def spy(self, name, *args, **kwargs):
        if name == "roller_loads":
            seen["breaks"] = list(kwargs["breaks"])
        return real(self, name, *args, **kwargs)

    monkeypatch.setattr(Painter, "draw", spy)
    out = tmp_path / "p"
    Simulation(load_scene("pinch_rolls", {"scene.cycles": 12000}), out=out, figures=True).run()
    events = read_csv(out / "events.csv")
    assert len(events["cycle"]) > 0
    assert sorted(set(seen["breaks"])) == sorted(set(events["cycle"].astype(int).tolist()))
    h = read_csv(out / "history.csv")
    rises = int(np.sum(np.diff(h["n_discs"]) > 0))
    assert rises > len(set(seen["breaks"]))  # the count rose at feeds too
    assert (out / "force_curve.png").stat().st_size > 10_000


def test_every_run_writes_its_size_distribution(packaged_runs):
    for name, (out, _, _) in packaged_runs.items():
        psd = read_csv(out / "psd.csv")
        assert (out / "psd.png").exists(), name
        bed = read_csv(out / "bed_final.csv")
        info = json.loads((out / "run.json").read_text())
        fines = read_csv(out / "history.csv")["fines_area"][-1]
        for pop in set(psd["population"]):
            rows = psd["population"] == pop
            assert np.all(np.diff(psd["passing"][rows]) >= 0), (name, pop)
            assert psd["passing"][rows][-1] == pytest.approx(100.0), (name, pop)
        mine = psd["population"] == "bed"
        assert psd["area"][mine].sum() == pytest.approx(np.pi * np.sum(bed["r"] ** 2) + fines)
        assert psd["count"][mine].sum() == info["n_discs"]
        gens = [c for c in psd if c.startswith("area_gen")]
        assert np.sum([psd[c][mine] for c in gens]) == pytest.approx(
            psd["area"][mine].sum() - fines)
        if name == "pinch_rolls":
            dis = read_csv(out / "discharge.csv")
            rows = psd["population"] == "discharged"
            assert psd["count"][rows].sum() == len(dis["r"]) > 0


def test_run_json_holds_the_scene_that_ran(packaged_runs):
    """run.json's "scene" is the scene file's keys: built again it is the same scene."""
    for name, (out, _, _) in packaged_runs.items():
        info = json.loads((out / "run.json").read_text())
        # the scene that ran: platen.mode "auto" made the engine's own (loading_choice)
        ran = resolve_loading(load_scene(name, {"scene.cycles": SMOKE[name]}))
        again = parse_scene(info["scene"])
        assert json.loads(json.dumps(scene_data(again))) == info["scene"], name
        assert scene_data(again) == scene_data(ran), name
        assert np.array_equal(again.bed.x, ran.bed.x) and np.array_equal(again.bed.r, ran.bed.r)
        listed = info["outputs"]
        assert sorted(listed) == sorted(
            [p.name + ("/" if p.is_dir() else "") for p in out.iterdir()
             if not p.name.startswith(".")]), name
        if name == "pinch_rolls":
            assert "discharge.csv" in listed and info["scene"]["roller"]
            assert info["scene"]["inlet"] and info["scene"]["outlet"]
        if name == "periodic":
            assert info["scene"]["cell"]["path"] == "uniaxial"


def test_run_json_scene_keeps_a_bed_from_a_file_and_a_friction_override(tmp_path):
    bed = tmp_path / "bed.csv"
    assert main(["bed", "--seed", "2", "--out", str(bed)]) == 0
    out = tmp_path / "run"
    assert main(["run", "standard", "--bed", str(bed), "--friction", "0.7", "--cycles", "100",
                 "--out", str(out), "--quiet", "--no-figures"]) == 0
    scene = json.loads((out / "run.json").read_text())["scene"]
    assert scene["bed"]["file"] == str(bed.resolve())
    assert {m["friction"] for m in scene["materials"].values()} == {0.7}
    again = parse_scene(scene)
    assert again.bed.n == 100 and again.materials[0].friction == 0.7


# ------------------------------------------------------------------ warnings and progress
def test_a_run_whose_work_went_to_the_velocity_cap_says_so(tmp_path, capsys):
    """roller_across's bed settles under gravity for its first cycles, and the velocity cap
    (5 units/s) holds back discs that would fall faster: the cap takes most of gravity's
    work."""
    out = tmp_path / "capped"
    assert main(["run", "roller_across", "--cycles", "3000", "--out", str(out),
                 "--no-figures"]) == 0
    err = capsys.readouterr().err
    warned = [w for w in json.loads((out / "run.json").read_text())["warnings"]
              if w.startswith("the velocity cap")]
    assert len(warned) == 1 and f"crushbed: warning: {warned[0]}" in err
    share = float(warned[0].split(" took ")[1].split(" %")[0])
    h = read_csv(out / "history.csv")
    work = sum(h[c][-1] for c in h if c.startswith("work_") or c == "gravity_work")
    assert share == pytest.approx(100.0 * h["loss_velocity_cap"][-1] / work, abs=0.05)
    assert share > 5.0


def test_without_cap_or_global_damping_nothing_is_said(tmp_path):
    out = tmp_path / "free"
    sim = Simulation(load_scene("standard", {"scene.cycles": 4000, "motion.velocity_cap": 0.0,
                                             "damping.global": 0.0}), out=out).run()
    assert sim.budget_warnings() == []
    assert json.loads((out / "run.json").read_text())["warnings"] == []


def test_progress_into_a_pipe_prints_lines(tmp_path):
    """A batch job's log (stderr not a terminal) gets plain lines: here every tenth of the
    run (the 30 s spacing set to 0), each with the elapsed time, the rate, the time left and
    the load."""
    from crushbed.sim.progress import Progress

    r, w = os.pipe()
    stream = os.fdopen(w, "w")
    sim = Simulation(load_scene("standard", {"scene.cycles": 5000}))
    progress = Progress(sim.scene, sim.history_writer, stream=stream, seconds=0.0)
    sim.operations.writers.append(progress)
    assert not progress.terminal
    sim.run()
    stream.close()
    with os.fdopen(r) as f:
        lines = f.read().splitlines()
    assert 9 <= len(lines) <= 12, lines
    for ln in lines:
        assert ln.startswith("crushbed: ") and "% cycle " in ln and " elapsed, " in ln
        assert " cycles/s, " in ln and " left" in ln and "  top " in ln
    assert lines[-1].split("% cycle ")[1].startswith("5000/5000")


def test_the_cli_progress_in_a_pipe_ends_with_a_line(tmp_path):
    done = subprocess.run([sys.executable, "-m", "crushbed.cli", "run", "standard", "--cycles",
                           "2000", "--out", str(tmp_path / "a"), "--no-figures"],
                          capture_output=True, text=True, timeout=600)
    assert done.returncode == 0, done.stderr
    lines = [ln for ln in done.stderr.splitlines() if "% cycle " in ln]
    assert lines and lines[-1].startswith("crushbed: 100% cycle 2000/2000")


def test_the_cache_announcement_names_the_folder(tmp_path, capsys, monkeypatch):
    """The first run in a fresh cache says it compiles before it does (the stamp is what
    tells; the kernels themselves stay cached)."""
    from crushbed import cache

    monkeypatch.setattr(cache, "compiled_before", lambda variant: False)
    assert main(["run", "standard", "--cycles", "100", "--out", str(tmp_path / "a"),
                 "--no-figures"]) == 0
    first = capsys.readouterr().out.splitlines()[0]
    assert first.startswith("crushbed: compiling the engine once (about ")
    assert str(cache.folder()) in first


def test_ci_runs_the_readme_commands_in_order():
    """`.ci/run` runs the README's command 1 and then command 2, each a line, in one venv."""
    readme = (ROOT / "README.md").read_text()
    first, second = [b.split("```", 1)[0].strip() for b in readme.split("```bash\n")[1:3]]
    lines = (ROOT / ".ci" / "run").read_text().splitlines()
    assert first in lines and second in lines
    assert lines.index(first) < lines.index(second)
