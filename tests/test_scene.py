"""Scene files: the strict TOML schema, overrides, bed CSVs and build-time checks."""

import math
import textwrap
import tomllib
from pathlib import Path

import numpy as np
import pytest

from crushbed.errors import SceneError
from crushbed.model import Bed
from crushbed.scenes.generate import STANDARD_REGION, STANDARD_SIZES, place_discs
from crushbed.scenes.scene import load_scene, parse_scene, read_bed_csv, write_bed_csv

ROOT = Path(__file__).resolve().parents[1]

BASE = """\
[scene]
name = "small"
seed = 1
cycles = 500

[materials.disc]
kn = 1.0e9
ks = 1.0e9
friction = 0.5

[materials.steel]
kn = 2.0e9
ks = 2.0e9
friction = 0.2

[box]
x0 = 0.0
x1 = 100.0
y0 = 0.0
y1 = 100.0
material = "steel"

[bed]
material = "disc"
discs = [[50.0, 50.0, 10.0], [71.0, 50.0, 10.0], [20.0, 20.0, 5.0]]

[[loading]]
cycle = 0
wall = "top"
velocity = [0.0, -1.0]
"""


def write(tmp_path, text, name="scene.toml"):
    path = tmp_path / name
    path.write_text(textwrap.dedent(text))
    return path


def scene_error(path, overrides=None):
    with pytest.raises(SceneError) as err:
        load_scene(path, overrides)
    return str(err.value)


# --- the standard scene ---------------------------------------------------------------------


def test_standard_scene_values():
    s = load_scene("standard")
    assert s.name == "drlik_standard"
    assert s.seed == 0 and s.cycles == 23000 and s.sample_interval == 100
    assert s.checkpoint_interval == 0 and s.engine == "ball" and s.top_wall == "top"
    assert [w.name for w in s.walls] == ["bottom", "right", "top", "left"]
    top = s.walls[s.wall_index("top")]
    np.testing.assert_allclose(top.point, [475, 275])
    assert top.angle == 180 and top.length == 450
    assert [m.name for m in s.materials] == ["disc", "wall"]
    disc, wall = s.materials
    assert disc.kn == disc.ks == wall.kn == wall.ks == 1.5e9
    assert disc.friction == wall.friction == 0.05
    assert disc.cohesion == 0 and disc.density == 2000
    assert all(w.material == 1 for w in s.walls)
    assert s.bed.n == 100 and np.all(s.bed.material == 0)
    x, r = place_discs(STANDARD_SIZES, STANDARD_REGION, 0)
    np.testing.assert_array_equal(s.bed.x, x)
    np.testing.assert_array_equal(s.bed.r, r)
    assert len(s.loading) == 1
    step = s.loading[0]
    assert (step.cycle, step.wall, step.velocity, step.spin) == (0, "top", (0.0, -0.5), 0.0)
    assert s.timestep.frac == 0.2 and s.timestep.dt is None
    assert s.timestep.after_breakage == "substep"
    assert (s.damping.global_, s.damping.contact) == (0.5, 0.5)
    b = s.breakage
    assert b.enabled and b.criterion == "max_normal" and b.interval == 250
    assert b.orientation == "principal" and b.s11_max == "algebraic"
    assert b.strength.kind == "constant" and b.strength.value == 3.0e7
    assert s.velocity_cap == 5.0 and tuple(s.gravity) == (0.0, 0.0)
    # rho = 2000 reproduces the thesis's timestep 8.187e-3.
    m_min = math.pi * s.bed.r.min() ** 2 * disc.density
    assert s.timestep.frac * 2 * math.sqrt(m_min / disc.kn) == pytest.approx(8.187e-3, abs=5e-7)


def test_scenarios_copy_matches_packaged():
    a = load_scene("standard")
    b = load_scene(ROOT / "scenarios" / "standard.toml")
    assert (ROOT / "scenarios" / "standard.toml").read_text().startswith("#")
    for key in ("name", "seed", "cycles", "sample_interval", "checkpoint_interval", "engine",
                "top_wall", "timestep", "damping", "breakage", "velocity_cap", "loading",
                "materials", "engine_options"):
        assert getattr(a, key) == getattr(b, key), key
    assert tuple(a.gravity) == tuple(b.gravity)
    for wa, wb in zip(a.walls, b.walls, strict=True):
        assert (wa.name, wa.angle, wa.length, wa.material) == (wb.name, wb.angle, wb.length,
                                                                wb.material)
        np.testing.assert_array_equal(wa.point, wb.point)
    np.testing.assert_array_equal(a.bed.x, b.bed.x)
    np.testing.assert_array_equal(a.bed.r, b.bed.r)


def test_seed_override_changes_the_bed():
    a = load_scene("standard")
    b = load_scene("standard", {"scene.seed": 3})
    assert b.seed == 3 and b.bed.n == 100
    assert not np.allclose(a.bed.x, b.bed.x)


# --- overrides ------------------------------------------------------------------------------


def test_overrides():
    s = load_scene("standard", {
        "scene.seed": 3,
        "materials.disc.friction": 1.0,
        "breakage.enabled": False,
        "breakage.criterion": "max_shear",
        "scene.cycles": 500,
        "breakage.strength.value": np.float64(2e7),
        "loading.0.velocity": (0.0, -1.0),
        "motion.velocity_cap": 0,
        "timestep.dt": 1e-3,
        "engine.skin": 0.3,
        "engine.ball.overlap_limit": 0.8,
    })
    assert s.seed == 3 and s.cycles == 500
    assert s.materials[0].friction == 1.0 and s.materials[1].friction == 0.05
    assert not s.breakage.enabled and s.breakage.criterion == "max_shear"
    assert s.breakage.strength.value == 2e7
    assert s.loading[0].velocity == (0.0, -1.0)
    assert s.velocity_cap is None
    assert s.timestep.dt == 1e-3
    assert s.engine_options == {"skin": 0.3, "pymunk": {"cycles_per_step": 2},
                                "ball": {"overlap_limit": 0.8}}
    from crushbed.engines import engine_options
    from crushbed.engines.ball.engine import OPTIONS as BALL
    from crushbed.engines.pymunk import OPTIONS as PYMUNK

    # flat keys go to the engine that runs, its own table on top, the rest its defaults
    ball = engine_options(s, "ball", BALL)
    assert ball == {**{k: o.default for k, o in BALL.items()}, "skin": 0.3, "overlap_limit": 0.8}
    with pytest.raises(SceneError, match=r"unknown pymunk engine option\(s\) \['skin'\]"):
        engine_options(s, "pymunk", PYMUNK)
    s.engine_options = {"pymunk": {"cycles_per_step": 2}, "ball": {"overlap_limit": 0.8}}
    assert engine_options(s, "pymunk", PYMUNK)["cycles_per_step"] == 2


def test_override_none_removes_key(tmp_path):
    x, r = place_discs(STANDARD_SIZES, STANDARD_REGION, 7)
    write_bed_csv(tmp_path / "bed.csv", Bed(x, r, 0))
    s = load_scene("standard", {"bed.region": None, "bed.sizes": None,
                                "bed.file": str(tmp_path / "bed.csv")})
    np.testing.assert_array_equal(s.bed.x, x)
    s = load_scene("standard", {"breakage.interval": None})
    assert s.breakage.interval == 250


def test_unknown_override_key():
    msg = scene_error("standard", {"breakage.critrion": "max_shear"})
    assert "'breakage.critrion'" in msg and "did you mean 'breakage.criterion'" in msg
    msg = scene_error("standard", {"materials.disc.frction": 1.0})
    assert "'materials.disc.frction'" in msg and "'materials.disc.friction'" in msg
    msg = scene_error("standard", {"scene.seed.x": 1})
    assert "scene.seed" in msg


def test_bad_override_value_names_key():
    msg = scene_error("standard", {"materials.disc.friction": "high"})
    assert "materials.disc.friction" in msg and "override" in msg and "'high'" in msg
    msg = scene_error("standard", {"loading.3.cycle": 10})
    assert "loading[3]" in msg and "out of range" in msg


# --- the schema -----------------------------------------------------------------------------


def test_base_scene_builds(tmp_path):
    s = load_scene(write(tmp_path, BASE))
    assert s.name == "small" and s.seed == 1 and s.cycles == 500 and s.bed.n == 3
    assert [m.name for m in s.materials] == ["disc", "steel"]
    assert all(w.material == 1 for w in s.walls) and np.all(s.bed.material == 0)
    # Defaults.
    assert s.sample_interval == 100 and s.breakage.interval == 250
    assert s.breakage.strength.value == 3e7 and s.materials[0].density == 2000
    assert s.velocity_cap == 5.0 and s.timestep.dt is None


def test_name_defaults_to_file_stem(tmp_path):
    s = load_scene(write(tmp_path, BASE.replace('name = "small"\n', ""), "my_bed.toml"))
    assert s.name == "my_bed"


def test_typo_key_suggests_nearest(tmp_path):
    path = write(tmp_path, BASE + '\n[breakage]\ncritrion = "max_shear"\n', "bad.toml")
    msg = scene_error(path)
    assert "bad.toml" in msg
    assert "unknown key 'breakage.critrion' (did you mean 'breakage.criterion'?)" in msg


def test_unknown_table_suggests(tmp_path):
    msg = scene_error(write(tmp_path, BASE + "\n[breakge]\nenabled = false\n"))
    assert "'breakge'" in msg and "'breakage'" in msg


def test_key_in_wrong_table(tmp_path):
    msg = scene_error(write(tmp_path, BASE.replace("cycles = 500", "cycles = 500\nfriction = 1")))
    assert "'scene.friction'" in msg and "materials.<name>.friction" in msg


@pytest.mark.parametrize(
    "old, new, words",
    [
        ("cycles = 500", 'cycles = "many"', ["scene.cycles", "integer", "string 'many'"]),
        ("cycles = 500", "cycles = 500.5", ["scene.cycles", "integer", "float 500.5"]),
        ("friction = 0.5", "friction = true", ["materials.disc.friction", "number", "boolean"]),
        ("velocity = [0.0, -1.0]", "velocity = [0.0]", ["loading[0].velocity", "2 numbers"]),
        ("cycle = 0", "cycle = -1", ["loading[0].cycle", ">= 0"]),
        ("kn = 1.0e9", "kn = -1.0", ["materials.disc.kn", "positive"]),
        ("kn = 1.0e9", "kn = nan", ["materials.disc.kn", "finite"]),
        ('material = "disc"', 'material = 3', ["bed.material", "string"]),
        ("discs = [[50.0, 50.0, 10.0],", 'discs = [[50.0, "a", 10.0],', ["bed.discs[0]"]),
    ],
)
def test_wrong_type_names_key(tmp_path, old, new, words):
    assert old in BASE
    msg = scene_error(write(tmp_path, BASE.replace(old, new, 1)))
    for w in words:
        assert w in msg, (w, msg)


def test_int_accepted_for_float(tmp_path):
    s = load_scene(write(tmp_path, BASE.replace("kn = 1.0e9", "kn = 1000000000")))
    assert s.materials[0].kn == 1e9 and isinstance(s.materials[0].kn, float)


@pytest.mark.parametrize(
    "extra, words",
    [
        ('[breakage]\ncriterion = "max_norml"\n', ["breakage.criterion", "'max_normal'"]),
        ('[timestep]\ndt = "fast"\n', ["timestep.dt", '"auto"']),
        ('[timestep]\nafter_breakage = "grow"\n', ["timestep.after_breakage", "substep"]),
        ("[damping]\ncontact = 1.5\n", ["damping.contact"]),
        ("[engine]\nskin = [1, 2]\n", ["engine.skin"]),
        ('[scene]\ntop_wall = "tpo"\n', None),  # duplicate [scene] table: TOML error
    ],
)
def test_bad_values(tmp_path, extra, words):
    msg = scene_error(write(tmp_path, BASE + "\n" + extra))
    for w in words or ["TOML syntax error", "line"]:
        assert w in msg, (w, msg)


def test_missing_required_key(tmp_path):
    msg = scene_error(write(tmp_path, BASE.replace("ks = 1.0e9\n", "")))
    assert "missing required key 'materials.disc.ks'" in msg
    msg = scene_error(write(tmp_path, BASE.replace("wall = \"top\"\n", "")))
    assert "'loading[0].wall'" in msg
    msg = scene_error(write(tmp_path, BASE[: BASE.index("[bed]")]))
    assert "[bed]" in msg


def test_unknown_names(tmp_path):
    msg = scene_error(write(tmp_path, BASE.replace('wall = "top"', 'wall = "tpo"')))
    assert "loading[0].wall" in msg and "did you mean 'top'" in msg
    msg = scene_error(write(tmp_path, BASE.replace('material = "steel"', 'material = "stel"')))
    assert "box.material" in msg and "did you mean 'steel'" in msg


def test_toml_syntax_error_names_file_and_line(tmp_path):
    path = write(tmp_path, BASE + "\n[scene\n", "broken.toml")
    msg = scene_error(path)
    assert "broken.toml" in msg and "line" in msg
    n_lines = len((BASE + "\n[scene\n").splitlines())
    assert f"line {n_lines}" in msg


def test_missing_file_and_name(tmp_path):
    assert "not found" in scene_error(tmp_path / "nope.toml")
    assert "standard" in scene_error("no_such_scene")


def test_bed_needs_exactly_one_source(tmp_path):
    msg = scene_error(write(tmp_path, BASE.replace("discs = ", 'file = "b.csv"\ndiscs = ')))
    assert "exactly one" in msg
    start = BASE.index("discs = ")
    msg = scene_error(write(tmp_path, BASE[:start] + "sizes = [[5.0, 3]]\n" +
                            BASE[BASE.index("[[loading]]"):]))
    assert "bed.region" in msg


def test_wall_entries_and_box_together(tmp_path):
    text = BASE + textwrap.dedent("""
        [[wall]]
        name = "ramp"
        point = [10.0, 80.0]
        angle = -30.0
        length = 20.0
        material = "steel"
        velocity = [1.0, 0.0]
        spin = 0.1
        """)
    s = load_scene(write(tmp_path, text))
    assert [w.name for w in s.walls] == ["bottom", "right", "top", "left", "ramp"]
    ramp = s.walls[-1]
    assert ramp.angle == -30 and ramp.length == 20 and ramp.spin == 0.1
    np.testing.assert_allclose(ramp.velocity, [1, 0])
    dup = text.replace('name = "ramp"', 'name = "top"')
    assert "already exists" in scene_error(write(tmp_path, dup))


def test_parse_scene_from_dict(tmp_path):
    data = tomllib.loads(BASE)
    s = parse_scene(data, tmp_path)
    assert s.bed.n == 3
    with pytest.raises(SceneError, match="unknown key 'bed.disks'"):
        parse_scene({**data, "bed": {"material": "disc", "disks": []}}, tmp_path)


# --- explicit beds ----------------------------------------------------------------------------


def test_explicit_disc_list(tmp_path):
    s = load_scene(write(tmp_path, BASE))
    np.testing.assert_allclose(s.bed.x, [[50, 50], [71, 50], [20, 20]])
    np.testing.assert_allclose(s.bed.r, [10, 10, 5])


def test_disc_outside_box_is_rejected(tmp_path):
    msg = scene_error(write(tmp_path, BASE.replace("[20.0, 20.0, 5.0]", "[150.0, 20.0, 5.0]")))
    assert "disc 2" in msg and "'right'" in msg and "outside" in msg
    # Crossing a wall (centre inside, disc through it).
    msg = scene_error(write(tmp_path, BASE.replace("[20.0, 20.0, 5.0]", "[20.0, 3.0, 5.0]")))
    assert "disc 2" in msg and "'bottom'" in msg
    # Outside near a corner, beyond both walls' ends.
    msg = scene_error(write(tmp_path, BASE.replace("[20.0, 20.0, 5.0]", "[-20.0, -20.0, 5.0]")))
    assert "disc 2" in msg


def test_overlapping_discs_are_rejected(tmp_path):
    msg = scene_error(write(tmp_path, BASE.replace("[71.0, 50.0, 10.0]", "[68.0, 50.0, 10.0]")))
    assert "discs 0" in msg and "and 1" in msg and "overlap" in msg
    # Less than 1 % of the smaller radius is tolerated.
    s = load_scene(write(tmp_path, BASE.replace("[71.0, 50.0, 10.0]", "[69.95, 50.0, 10.0]")))
    assert s.bed.n == 3


def test_csv_round_trip(tmp_path):
    x, r = place_discs(STANDARD_SIZES, STANDARD_REGION, 2)
    rng = np.random.default_rng(0)
    bed = Bed(x, r, np.arange(100) % 2, v=rng.normal(size=(100, 2)), w=rng.normal(size=100))
    path = tmp_path / "bed.csv"
    write_bed_csv(path, bed, extra={"strength": np.full(100, 3e7), "broken": np.zeros(100, bool)},
                  materials=["disc", "wall"])
    header = path.read_text().splitlines()[0]
    assert header.startswith("x,y,r,") and header.endswith("strength,broken")
    back = read_bed_csv(path, materials=["disc", "wall"])
    np.testing.assert_array_equal(back.x, bed.x)
    np.testing.assert_array_equal(back.r, bed.r)
    np.testing.assert_array_equal(back.material, bed.material)
    np.testing.assert_array_equal(back.v, bed.v)
    np.testing.assert_array_equal(back.w, bed.w)
    # A plain bed writes just x,y,r.
    write_bed_csv(path, Bed(x, r, 0))
    assert path.read_text().splitlines()[0] == "x,y,r"
    np.testing.assert_array_equal(read_bed_csv(path).x, x)


def test_scene_with_csv_bed(tmp_path):
    (tmp_path / "beds").mkdir()
    (tmp_path / "beds" / "bed.csv").write_text(
        "# a comment\nx,y,r,material\n50,50,10,\n75,50,10,steel\n\n20,20,5,disc\n"
    )
    text = BASE.replace('discs = [[50.0, 50.0, 10.0], [71.0, 50.0, 10.0], [20.0, 20.0, 5.0]]',
                        'file = "beds/bed.csv"')
    s = load_scene(write(tmp_path, text))
    np.testing.assert_allclose(s.bed.r, [10, 10, 5])
    assert s.bed.material.tolist() == [0, 1, 0]


@pytest.mark.parametrize(
    "body, words",
    [
        ("x,y,r\n50,50,10\n\n20,20,-3\n", ["line 4", "radius must be positive", "-3"]),
        ("x,y,r\n50,50,0\n", ["line 2", "radius must be positive"]),
        ("x,y\n50,50\n", ["line 1", "no 'r' column"]),
        ("x,y,r\n50,abc,10\n", ["line 2", "'y'", "'abc' is not a number"]),
        ("x,y,r\n50,50\n", ["line 2", "expected 3 fields"]),
        ("x,y,r,material\n50,50,10,glass\n", ["line 2", "unknown material 'glass'"]),
        ("", ["empty"]),
        ("x,y,r\n", ["no discs"]),
    ],
)
def test_bad_csv_names_file_and_line(tmp_path, body, words):
    path = tmp_path / "bad_bed.csv"
    path.write_text(body)
    with pytest.raises(SceneError) as err:
        read_bed_csv(path, materials=["disc", "steel"])
    msg = str(err.value)
    assert "bad_bed.csv" in msg
    for w in words:
        assert w in msg, (w, msg)


def test_csv_error_in_scene_names_csv_line(tmp_path):
    (tmp_path / "bed.csv").write_text("x,y,r\n50,50,10\n20,20,-3\n")
    text = BASE.replace('discs = [[50.0, 50.0, 10.0], [71.0, 50.0, 10.0], [20.0, 20.0, 5.0]]',
                        'file = "bed.csv"')
    msg = scene_error(write(tmp_path, text))
    assert "bed.csv, line 3" in msg and "radius" in msg


def test_engine_tables_are_named_after_engines(tmp_path):
    text = (Path(__file__).resolve().parents[1] / "scenarios" / "standard.toml").read_text()
    bad = tmp_path / "bad.toml"
    bad.write_text(text.replace("[engine.pymunk]", "[engine.pymunc]"))
    with pytest.raises(SceneError, match="engine.pymunc.*did you mean 'pymunk'"):
        load_scene(bad)


def test_the_scenario_copy_of_the_standard_scene_is_the_packaged_one():
    """scenarios/standard.toml is the editable copy of crushbed/data/standard.toml (its first
    two lines say so): the same keys, values and comments, so the scripts run the scene the
    package ships (it had fallen behind: no fragment placement, the old platen mode)."""
    root = Path(__file__).resolve().parents[1]
    copy = (root / "scenarios" / "standard.toml").read_text().splitlines()
    packaged = (root / "crushbed" / "data" / "standard.toml").read_text().splitlines()
    assert copy[0].startswith("# Editable copy") and copy[2:] == packaged
