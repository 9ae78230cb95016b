"""The engine registry (crushbed.engines.ENGINES): the one list of engines, what each can run,
and the protocol every engine keeps."""

from __future__ import annotations

import dataclasses

import pytest

from crushbed.engines import ENGINES, make_engine, needed_features, refusal
from crushbed.errors import SceneError
from crushbed.scenes import scene as scene_mod
from crushbed.scenes.scene import load_scene


def test_every_list_of_engines_is_the_registry(capsys):
    from crushbed.cli import main

    assert scene_mod._SCHEMA.keys["scene"].keys["engine"].choices is ENGINES
    with pytest.raises(SystemExit):
        main(["run", "standard", "--engine", "nope"])
    assert "choose from " + ", ".join(repr(e) for e in ENGINES) in capsys.readouterr().err


def test_a_scene_an_engine_cannot_run_is_refused_by_name():
    scene = load_scene("standard")
    scene.materials = [dataclasses.replace(m, cohesion=1e5) for m in scene.materials]
    assert "cohesion" in needed_features(scene)
    assert refusal(scene, "ball") is None
    with pytest.raises(SceneError, match="pymunk engine cannot run scene 'drlik_standard'.*"
                                         "cohesion"):
        make_engine(scene, "pymunk")
    with pytest.raises(SceneError,
                       match="unknown engine 'nope'; choose one of: ball, pymunk, lammps"):
        make_engine(scene, "nope")


def test_every_engine_keeps_the_protocol(engine):
    eng = make_engine(load_scene("standard"), engine)
    assert eng.name == engine
    assert eng.substeps >= 1 and eng.cycles_per_step >= 1
    assert isinstance(eng.warnings, list) and isinstance(ENGINES[engine].load().compiled, bool)
    eng.step(2 * eng.cycles_per_step)
    d = eng.discs()
    assert d["x"].shape == (eng.n, 2) and len(eng.wall_segments()) == 4
    assert eng.wall_forces().shape == (4, 2)


@pytest.mark.parametrize("key, value, why", [
    ("engine.ball.substeps", 2.5, "must be a whole number >= 1 and <= 1000"),
    ("engine.ball.substeps", 1e9, "must be a whole number >= 1 and <= 1000"),
    ("engine.ball.substeps", True, "must be a whole number"),
    ("engine.ball.skin", -1.0, "must be a finite number > 0"),
    ("engine.ball.rotation", 1, "must be true or false"),
    ("engine.pymunk.collision_slop", -1.0, "must be a finite number >= 0"),
    ("engine.pymunk.iterations", "ten", "must be a whole number"),
])
def test_engine_options_are_typed_and_ranged(key, value, why):
    engine = key.split(".")[1]
    scene = load_scene("standard", {key: value, "scene.engine": engine})
    with pytest.raises(SceneError, match=f"engine option {key} {why}"):
        make_engine(scene)


def test_an_engine_whose_extra_is_missing_is_refused_with_the_install_line(monkeypatch):
    """An engine of an optional extra (lammps) whose package cannot be imported is refused in
    one line that says how to install it, before anything is built; so is the CLI's run."""
    from crushbed import engines
    from crushbed.cli import main

    entry = dataclasses.replace(ENGINES["lammps"], requires="crushbed_no_such_module")
    monkeypatch.setitem(engines.ENGINES, "lammps", entry)
    why = refusal(load_scene("standard"), "lammps")
    assert why == ("the lammps engine needs the optional package 'crushbed_no_such_module', "
                   "which is not installed: pip install 'crushbed[lammps]'")
    with pytest.raises(SceneError, match=r"pip install 'crushbed\[lammps\]'"):
        make_engine(load_scene("standard"), "lammps")
    assert main(["run", "standard", "--engine", "lammps", "--quiet", "--no-figures"]) == 2


def test_the_lammps_import_failure_is_one_line(monkeypatch):
    """Where the lammps module is there but cannot be imported (its MPI library missing, say),
    the engine says so in one line with the install command."""
    import builtins

    from crushbed.engines import lammps as lammps_engine

    real = builtins.__import__

    def no_lammps(name, *args, **kwargs):
        if name == "lammps":
            raise ImportError("libmpi.so.12: cannot open shared object file")
        return real(name, *args, **kwargs)

    monkeypatch.delitem(__import__("sys").modules, "lammps", raising=False)
    monkeypatch.setattr(builtins, "__import__", no_lammps)
    with pytest.raises(SceneError, match=r"needs LAMMPS and MPI \(libmpi.so.12.*\): pip install "
                                         r"'crushbed\[lammps\]'$"):
        lammps_engine._lammps()
