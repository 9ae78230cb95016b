"""The failure-criterion registry (crushbed.physics.failure.CRITERIA; thesis 4.2, SPEC 6): every
criterion is complete, everything that lists criteria reads the registry, and a criterion
registered at run time works end to end without touching any other module."""

from __future__ import annotations

import dataclasses
import textwrap

import numpy as np
import pytest

from crushbed.cli.run import parser as run_parser
from crushbed.errors import SceneError
from crushbed.model import Breakage
from crushbed.physics import failure
from crushbed.physics.contacts import Contacts
from crushbed.scenes import scene as scene_mod
from crushbed.scenes.scene import load_scene
from crushbed.sim.simulation import Simulation

SCENE = """\
[scene]
name = "toy"
cycles = 400

[materials.disc]
kn = 1.0e9
ks = 1.0e9
friction = 0.5

[box]
x0 = 0.0
x1 = 100.0
y0 = 0.0
y1 = 42.0
material = "disc"

[bed]
material = "disc"
discs = [[50.0, 10.0, 10.0], [50.0, 30.5, 10.0]]

[[loading]]
cycle = 0
wall = "top"
velocity = [0.0, -10.0]

[motion]
velocity_cap = 0.0

[breakage]
interval = 10
"""


def _criterion_choices() -> object:
    criterion = next(a for a in run_parser()._actions if "--criterion" in a.option_strings)
    return criterion.choices


def test_every_criterion_is_complete():
    assert list(failure.CRITERIA) == ["max_normal", "max_shear", "hertz", "contact_force"]
    for name, crit in failure.CRITERIA.items():
        assert crit.name == name
        assert callable(crit.value)
        assert crit.bound is None or callable(crit.bound)
        assert crit.eligible is None or callable(crit.eligible)
        assert crit.unit in failure.UNITS
        assert crit.label and crit.colour and crit.strength
        assert "thesis 4.2" in crit.description and "eq. 4." in crit.description
    colours = [c.colour for c in failure.CRITERIA.values()]
    assert len(set(colours)) == len(colours)
    # the bounded criteria are the stress criteria the run loop may skip (SPEC 5.1 bound)
    assert [n for n, c in failure.CRITERIA.items() if c.bound] == ["max_normal", "max_shear"]


def test_scene_schema_cli_and_study_read_the_registry():
    key = scene_mod._SCHEMA.keys["breakage"].keys["criterion"]
    assert key.choices is failure.CRITERIA
    assert key.default == Breakage().criterion in failure.CRITERIA
    assert _criterion_choices() is failure.CRITERIA
    from crushbed.studies import all_criteria

    assert all_criteria.CRITERIA == tuple(failure.CRITERIA)
    for name, crit in failure.CRITERIA.items():
        assert all_criteria.LABELS[name].startswith(crit.label)
        assert all_criteria.COLOURS[name] == crit.colour


def test_unknown_criterion_is_named_with_the_registered_ones(tmp_path):
    path = tmp_path / "s.toml"
    path.write_text(SCENE.replace("interval = 10", 'interval = 10\ncriterion = "hetz"'))
    with pytest.raises(SceneError) as err:
        load_scene(path)
    msg = str(err.value)
    assert "breakage.criterion" in msg and "did you mean 'hertz'" in msg
    assert all(f"'{n}'" in msg for n in failure.CRITERIA)
    with pytest.raises(SceneError, match="criterion must be one of max_normal, max_shear"):
        failure.criterion("hetz")
    c = Contacts.from_table([90.0, -90.0], [1.0, 1.0], [0.0, 0.0], 1.0)
    for fn in (lambda b: failure.evaluate(c, np.zeros((1, 2)), np.ones(1), np.ones(1), b),
               lambda b: failure.could_fail(c, np.ones(1), np.ones(1), b)):
        with pytest.raises(SceneError, match="did you mean 'hertz'"):
            fn(Breakage(criterion="hetz"))


def test_registration_is_checked():
    crit = failure.CRITERIA["max_normal"]
    with pytest.raises(ValueError, match="already registered"):
        failure.register(crit)
    with pytest.raises(ValueError, match="label"):
        dataclasses.replace(crit, name="x", label="")
    with pytest.raises(ValueError, match="unit"):
        dataclasses.replace(crit, name="x", unit="pressure")
    with pytest.raises(ValueError, match="identifier"):
        dataclasses.replace(crit, name="max normal")
    with pytest.raises(TypeError):
        failure.register("toy")


def mean_rim_pressure(contacts, x, r, settings):
    """The toy: the discs' total Fn spread over the perimeter, sum Fn / 2 pi R."""
    total = np.bincount(contacts.disc.astype(np.int64), weights=contacts.fn,
                        minlength=contacts.n_discs)
    return total / (2.0 * np.pi * r)


@pytest.fixture
def toy():
    crit = failure.register(failure.Criterion(
        "toy", mean_rim_pressure, "stress", "toy: sum Fn / 2 pi R >= sigma (a test's)",
        "toy rim pressure", "#17becf", "sigma"))
    try:
        yield crit
    finally:
        failure.unregister("toy")
    assert "toy" not in failure.CRITERIA


def test_a_criterion_registered_at_run_time_works_end_to_end(toy, tmp_path):
    # the physics: evaluate and could_fail dispatch to it
    c = Contacts.from_table([90.0, -90.0], [2.0, 2.0], [0.0, 0.0], 1.0)
    ev = failure.evaluate(c, np.zeros((1, 2)), np.ones(1), np.array([0.5]),
                          Breakage(criterion="toy"))
    assert ev.criterion == "toy" and ev.value[0] == pytest.approx(4.0 / (2.0 * np.pi))
    assert ev.fails.all()
    assert failure.could_fail(c, np.ones(1), np.array([1e9]), Breakage(criterion="toy")).all()
    # the command line offers it
    assert "toy" in _criterion_choices()
    assert run_parser().parse_args(["standard", "--criterion", "toy"]).criterion == "toy"
    # a scene file uses it, and the run breaks discs by it
    path = tmp_path / "toy.toml"
    path.write_text(textwrap.dedent(SCENE).replace(
        "interval = 10", 'interval = 10\ncriterion = "toy"\nstrength.value = 1.0e5'))
    scene = load_scene(path)
    assert scene.breakage.criterion == "toy"
    sim = Simulation(scene)
    while sim.n_broken == 0 and sim.cycle < scene.cycles:
        sim.run(10)
    assert sim.n_broken >= 1
    e = sim.events[0]
    assert e["value"] >= e["strength"] == 1.0e5
