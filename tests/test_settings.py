"""Defaults and allowed values are written once, in crushbed.model's fields: the scene schema
takes them from there, the classes check them on construction, and docs/scene-format.md
states the same values."""

from __future__ import annotations

import dataclasses
import math
import re
from pathlib import Path

import pytest

from crushbed import model
from crushbed.errors import SceneError
from crushbed.model import (
    NON_NEGATIVE,
    POSITIVE,
    Breakage,
    Damping,
    LoadStep,
    Material,
    Platen,
    Range,
    Scene,
    Strength,
    Timestep,
    Wall,
)
from crushbed.scenes import scene as scene_mod
from crushbed.scenes.scene import load_scene

DOC = Path(__file__).resolve().parents[1] / "docs" / "scene-format.md"

#: scene-file table -> (model class, its fields that the table holds, or None: all)
TABLES = {
    "scene": (Scene, ("seed", "cycles", "sample_interval", "checkpoint_interval", "top_wall",
                      "engine")),
    "materials": (Material, None),
    "wall": (Wall, None),
    "loading": (LoadStep, None),
    "timestep": (Timestep, None),
    "damping": (Damping, None),
    "breakage": (Breakage, None),
    "breakage.strength": (Strength, None),
    "motion": (Scene, ("velocity_cap", "gravity")),
    "platen": (Platen, None),
}


def schema_table(path: str) -> dict:
    node = scene_mod._SCHEMA
    for part in path.split("."):
        node = node.keys[part]
        node = getattr(node, "item", node)
    return node.keys


def model_default(f: dataclasses.Field):
    if f.default is not dataclasses.MISSING:
        return f.default
    if f.default_factory is not dataclasses.MISSING:
        return tuple(f.default_factory())
    return scene_mod._REQUIRED


def test_range_words_and_membership():
    assert str(POSITIVE) == "positive" and str(NON_NEGATIVE) == ">= 0"
    assert str(Range(0.0, 1.0, low_open=True)) == "in (0, 1]"
    assert str(Range(0.0, 1.0, high_open=True)) == "in [0, 1)"
    assert str(model.at_least(1)) == ">= 1"
    assert 0.0 not in POSITIVE and 1e-300 in POSITIVE and 0 in NON_NEGATIVE
    assert math.nan not in NON_NEGATIVE and math.nan not in Range()
    assert math.inf in NON_NEGATIVE and math.inf not in model.NON_NEGATIVE_FINITE
    assert 1.0 in Range(0.0, 1.0, low_open=True) and 1.0 not in Range(0.0, 1.0, high_open=True)


@pytest.mark.parametrize("table", list(TABLES))
def test_schema_defaults_ranges_and_choices_are_the_models(table):
    cls, names = TABLES[table]
    keys = schema_table(table)
    for f in dataclasses.fields(cls):
        key = f.name.rstrip("_")
        if (names is not None and f.name not in names) or key not in keys:
            continue
        k = keys[key]
        if isinstance(k, scene_mod._Table):  # breakage.strength: tested as its own table
            continue
        want = model_default(f)
        assert k.default == want or (k.kind == "vec2" and tuple(k.default) == tuple(want)), key
        assert k.range is f.metadata.get("range"), key
        assert k.note == f.metadata.get("note", ""), key
        if key not in ("criterion", "engine"):  # registries the model cannot see
            assert tuple(k.choices) == tuple(f.metadata.get("choices", ())), key
    # every field of the class is in the file (but Material.name, the table's own name)
    if names is None:
        fields = {f.name.rstrip("_") for f in dataclasses.fields(cls)} - {"name"}
        if cls is Wall:
            fields.add("name")
        assert fields <= set(keys), fields - set(keys)


def test_a_scene_without_optional_tables_has_the_model_defaults():
    s = load_scene("standard")
    bare = scene_mod.parse_scene(
        {"materials": {"disc": {"kn": 1e9, "ks": 1e9, "friction": 0.5}},
         "bed": {"material": "disc", "discs": [[0.0, 0.0, 1.0]]}})
    assert bare.timestep == Timestep() and bare.damping == Damping()
    assert bare.breakage == Breakage() and bare.platen == Platen()
    assert bare.materials[0] == Material("disc", 1e9, 1e9, 0.5)
    for f in ("velocity_cap", "gravity", "cycles", "sample_interval", "checkpoint_interval",
              "seed", "engine", "top_wall"):
        assert getattr(bare, f) == Scene.__dataclass_fields__[f].default, f
    assert s.breakage.interval == Breakage().interval


@pytest.mark.parametrize("make, words", [
    (lambda: Material("disc", -1.0, 1.0, 0.0), "material 'disc': kn must be positive, got -1"),
    (lambda: Material("disc", 1.0, 1.0, 0.0, density=math.inf), "density must be a finite"),
    (lambda: Material("disc", math.nan, 1.0, 0.0), "kn must be positive, got nan"),
    (lambda: Timestep(frac=1.5), "timestep frac must be in (0, 1], got 1.5"),
    (lambda: Timestep(dt=0.0), "timestep dt must be positive"),
    (lambda: Timestep(after_breakage="grow"), "timestep after_breakage must be one of substep"),
    (lambda: Damping(0.5, 1.0), "damping contact must be in [0, 1), got 1.0"),
    (lambda: Damping(-1.0), "damping global must be >= 0"),
    (lambda: Platen(mass=-1.0), "platen mass must be >= 0 (0: the bed's mass)"),
    (lambda: Platen(mode="sprung"), "platen mode must be one of auto, kinematic, spring"),
    (lambda: Breakage(interval=0), "breakage interval must be >= 1, got 0"),
    (lambda: Breakage(orientation="up"), "breakage orientation must be one of principal"),
    (lambda: Strength(d0=0.0), "strength d0 must be positive"),
    (lambda: Strength(kind="normal"), "strength kind must be one of constant, weibull"),
    (lambda: LoadStep(-1, "top", (0.0, -1.0)), "loading step for wall 'top': cycle must be >= 0"),
])
def test_the_classes_check_the_same_rules(make, words):
    with pytest.raises(SceneError) as err:
        make()
    assert words in str(err.value)


def test_model_allows_what_only_python_can_say():
    # None where the default is None, and inf where the range has no `finite`
    assert Timestep(dt=None).dt is None
    assert Breakage(min_diameter=math.inf).min_diameter == math.inf  # never break
    assert Scene.__dataclass_fields__["velocity_cap"].metadata["allow_none"]  # None: no cap
    with pytest.raises(SceneError, match="kn must be positive, got None"):
        Material("disc", None, 1.0, 0.0)


# --------------------------------------------------------------- the documentation agrees
_SECTIONS = {"[scene]": "scene", "[materials.<name>]": "materials", "[[wall]]": "wall",
             "[[loading]]": "loading", "[timestep]": "timestep", "[breakage]": "breakage",
             "[platen]": "platen"}


def _doc_rows():
    table = None
    for line in DOC.read_text().splitlines():
        if line.startswith("## "):
            table = next((t for s, t in _SECTIONS.items() if f"`{s}`" in line), None)
        m = re.match(r"\| `([\w.]+)` \| ([^|]*) \| ([^|]*) \|", line)
        if table and m:
            yield table, m.group(1), m.group(2).strip(), m.group(3).strip()


def _doc_value(text: str):
    text = re.sub(r"\s*\(.*\)$", "", text) if not text.startswith("**") else text
    if text == "**(required)**":
        return scene_mod._REQUIRED
    if text in ("true", "false"):
        return text == "true"
    if text.startswith('"'):
        return text.strip('"')
    if text.startswith("["):
        return tuple(float(v) for v in text.strip("[]").split(","))
    return float(text)


def test_docs_state_the_model_defaults_and_choices():
    checked = 0
    for table, key, kind, default in _doc_rows():
        path, _, leaf = f"{table}.{key}".rpartition(".")
        node = schema_table(path)[leaf]
        if default == "file stem":
            assert node.default is None
            continue
        want = "auto" if node.kind == "dt" and node.default is None else node.default
        got = _doc_value(default)
        assert got == want or (isinstance(want, tuple) and tuple(map(float, want)) == got), \
            (table, key, default, want)
        if node.choices and "," in kind and '"' in kind:
            assert re.findall(r'"(\w+)"', kind) == list(node.choices), (table, key, kind)
        checked += 1
    assert checked >= 40
