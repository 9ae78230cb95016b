"""The public scene builder (crushbed.scenes.builder): a scene built in code is the scene the
equivalent file builds, field by field, and runs the same; bad input is a one-line SceneError
naming the problem, found by the same checks as a scene file's."""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import numpy as np
import pytest

from crushbed.engines import make_engine
from crushbed.errors import SceneError
from crushbed.model import (
    Bed,
    Breakage,
    Damping,
    LoadStep,
    Material,
    Platen,
    Scene,
    Strength,
    Timestep,
)
from crushbed.scenes.builder import SceneBuilder
from crushbed.scenes.generate import STANDARD_REGION, STANDARD_SIZES, place_discs
from crushbed.scenes.microscenes import (
    S3,
    SEED_TOP,
    THREE_DISCS_TOP,
    three_discs_scene,
    watermelon_seed_scene,
)
from crushbed.scenes.scene import load_scene, parse_scene, write_bed_csv

ROOT = Path(__file__).resolve().parents[1]


def assert_same(a, b, path="scene"):
    """a and b equal field by field: dataclasses recursively, arrays exactly (dtype, shape,
    every bit), numbers by value."""
    if dataclasses.is_dataclass(a):
        assert type(a) is type(b), f"{path}: {type(a).__name__} vs {type(b).__name__}"
        for f in dataclasses.fields(a):
            if f.compare:  # not Bed.source: how the discs were given, not which they are
                assert_same(getattr(a, f.name), getattr(b, f.name), f"{path}.{f.name}")
    elif isinstance(a, np.ndarray):
        assert isinstance(b, np.ndarray) and a.dtype == b.dtype and a.shape == b.shape, path
        assert a.tobytes() == b.tobytes(), f"{path} differs"
    elif isinstance(a, (list, tuple)):
        assert len(a) == len(b), f"{path}: {len(a)} vs {len(b)} items"
        for i, (x, y) in enumerate(zip(a, b, strict=True)):
            assert_same(x, y, f"{path}[{i}]")
    elif isinstance(a, dict):
        assert a.keys() == b.keys(), path
        for k in a:
            assert_same(a[k], b[k], f"{path}[{k!r}]")
    else:
        assert a == b, f"{path}: {a!r} vs {b!r}"


def standard(seed: int, dense: float | None = None) -> SceneBuilder:
    """The thesis's standard scene (Appendix C, crushbed/data/standard.toml) in code: the
    cards' values, everything else the model's defaults. dense: its discs packed to that
    fraction instead (`crushbed bed --dense`)."""
    b = (
        SceneBuilder("drlik_standard", seed=seed,
                     engine_options={"pymunk": {"cycles_per_step": 2}})
        .material("disc", kn=1.5e9, friction=0.05, cohesion=0.0, density=2000.0)  # NORMALSTIFF..
        .material("wall", kn=1.5e9, ks=1.5e9, friction=0.05)
        .box(25.0, 475.0, 25.0, 275.0, material="wall")  # DEFWALL BOT/RHS/TOP/LHS
    )
    if dense is None:
        b.bed_from_sizes(STANDARD_SIZES, STANDARD_REGION, material="disc")  # AUTO 26 474 26 274
    else:
        b.dense(dense, STANDARD_SIZES, material="disc")
    return (
        b.move_wall("top", (0.0, -0.5))  # ALTWALL TOP 0. -0.5
        .timestep(frac=0.2)  # FRAC 0.2
        .damping(global_=0.5, contact=0.5)  # DAMPING 0.5 0.5
        .breakage(criterion="max_normal", strength=3.0e7, interval=250, min_diameter=6.0)
        .velocity_cap(5.0)
        .cycles(23000, sample_interval=100)  # CYCLE 22750 (to 23K)
    )


def one_line_error(fn) -> str:
    with pytest.raises(SceneError) as err:
        fn()
    msg = str(err.value)
    assert "\n" not in msg, msg
    return msg


# --- the same scene as the file ------------------------------------------------------------


@pytest.mark.parametrize("seed", [0, 3])
def test_standard_scene_in_code_is_the_packaged_file(seed):
    """Same seed, same bed (AUTO's random placement), walls, materials and every setting."""
    built = standard(seed).build()
    assert_same(built, load_scene("standard", {"scene.seed": seed}))
    np.testing.assert_allclose(built.bed.area() / (450 * 250), 0.54, atol=0.005)


def test_standard_scene_in_code_runs_as_the_file_does():
    """The two scenes give the same engine, bit for bit, after 500 cycles of loading (the top
    wall driven in at the velocity cap, 5, so that it reaches the bed)."""
    a = make_engine(standard(1).build(), "ball")
    b = make_engine(load_scene("standard", {"scene.seed": 1}), "ball")
    for eng in (a, b):
        eng.set_wall_motion(2, (0.0, -5.0), 0.0)
        eng.step(500)
    for key, value in a.discs().items():
        np.testing.assert_array_equal(value, b.discs()[key], err_msg=key)
    np.testing.assert_array_equal(a.wall_forces(), b.wall_forces())
    assert a.wall_forces()[2, 1] > 0  # the top wall has reached the bed


def test_csv_bed_is_the_files(tmp_path):
    """A bed from CSV (a material column by name, velocities) is the one a scene file with
    bed.file reads; an empty material cell takes the builder's default material."""
    x = np.array([[30.0, 30.0], [52.0, 30.0], [41.0, 50.0]])
    bed = Bed(x, [10.0, 10.0, 8.0], [0, 1, 1], v=[[0.5, 0.0], [0.0, 0.0], [0.0, -1.0]])
    write_bed_csv(tmp_path / "bed.csv", bed, materials=["grain", "shell"])
    data = {
        "materials": {"grain": {"kn": 1e8, "ks": 5e7, "friction": 0.3},
                      "shell": {"kn": 2e8, "ks": 2e8, "friction": 0.1, "density": 1000.0},
                      "steel": {"kn": 1e9, "ks": 1e9, "friction": 0.2}},
        "box": {"x0": 0.0, "x1": 100.0, "y0": 0.0, "y1": 80.0, "material": "steel"},
        "bed": {"material": "grain", "file": "bed.csv"},
    }
    from_file = parse_scene(data, tmp_path, default_name="csv")
    built = (SceneBuilder("csv")
             .material("grain", 1e8, ks=5e7, friction=0.3)
             .material("shell", 2e8, friction=0.1, density=1000.0)
             .material("steel", 1e9, friction=0.2)
             .box(0.0, 100.0, 0.0, 80.0, material="steel")
             .bed_from_csv(tmp_path / "bed.csv", material="grain")
             .build())
    assert_same(built, from_file)
    assert built.bed.material.tolist() == [0, 1, 1]
    np.testing.assert_array_equal(built.bed.v, bed.v)


def test_unset_settings_are_the_models_defaults():
    """Nothing the builder is not told is written again: every setting left out is the model
    dataclass's default, ks is kn, and discs and walls take the first material."""
    s = (SceneBuilder("bare").material("glass", 1e7, friction=0.2)
         .floor(0.0, -10.0, 10.0).bed([[0.0, 1.0]], [1.0]).top_wall("floor").build())
    bare = Scene("bare", Bed([[0.0, 1.0]], [1.0], 0), s.walls,
                 [Material("glass", 1e7, 1e7, 0.2)], top_wall="floor")
    assert_same(s, bare)
    assert s.timestep == Timestep() and s.damping == Damping() and s.platen == Platen()
    assert s.breakage == Breakage() and s.loading == [] and s.walls[0].material == 0


def test_each_grouped_setting_is_set_afresh():
    """A second timestep/breakage call does not keep the first one's fields."""
    b = (SceneBuilder("twice").material("m", 1e6, friction=0.1).bed([[0.0, 0.0]], [1.0])
         .timestep(frac=0.05).timestep(dt=1e-3)
         .breakage(interval=100, strength=Strength("weibull", 2e7, modulus=3.0)).no_breakage())
    s = b.build()
    assert s.timestep == Timestep(dt=1e-3)
    assert s.breakage == Breakage(enabled=False)


def test_walls_face_the_bed():
    """floor, ceiling and box walls have their inward normal towards the bed (DEFWALL: the bed
    on the wall's left), with the standard box's names and corners."""
    s = (SceneBuilder("walls").material("m", 1e6, friction=0.1)
         .floor(0.0, -5.0, 5.0).ceiling(4.0, -5.0, 5.0).bed([[0.0, 2.0]], [1.0]).build())
    floor, top = s.walls
    np.testing.assert_allclose(floor.normal, [0.0, 1.0], atol=1e-15)
    np.testing.assert_allclose(top.normal, [0.0, -1.0], atol=1e-15)
    np.testing.assert_allclose(floor.point + floor.length * floor.direction, [5.0, 0.0])
    np.testing.assert_allclose(top.point + top.length * top.direction, [-5.0, 4.0], atol=1e-14)
    box = standard(0).build().walls
    assert [w.name for w in box] == ["bottom", "right", "top", "left"]
    centre = np.array([250.0, 150.0])
    for w in box:
        assert (centre - w.point) @ w.normal > 0, w.name


def test_loading_steps_are_in_cycle_order_and_move_the_wall():
    s = (SceneBuilder("steps").material("m", 1e6, friction=0.1).box(0.0, 10.0, 0.0, 10.0)
         .bed([[5.0, 5.0]], [1.0]).move_wall("top", (0.0, 0.0), cycle=500)
         .move_wall("top", (0.0, -1.0), spin=0.1).build())
    assert s.loading == [LoadStep(0, "top", (0.0, -1.0), 0.1), LoadStep(500, "top", (0.0, 0.0))]


def test_bed_with_a_material_per_disc():
    s = (SceneBuilder("two").material("soft", 1e6, friction=0.1).material("hard", 1e8,
                                                                           friction=0.1)
         .bed([[0.0, 0.0], [3.0, 0.0], [6.0, 0.0]], [1.0, 1.0, 1.0],
              material=["hard", "soft", 1]).build())
    assert s.bed.material.tolist() == [1, 0, 1]
    assert s.bed.material.dtype == np.int64


def test_built_scenes_do_not_share_arrays():
    b = SceneBuilder("again").material("m", 1e6, friction=0.1).floor(0.0, -5.0, 5.0)
    b.bed([[0.0, 1.0]], [1.0]).top_wall("floor")
    first, second = b.build(), b.build()
    first.bed.x[0, 0] = 3.0
    first.walls[0].point[0] = 1.0
    assert second.bed.x[0, 0] == 0.0 and second.walls[0].point[0] == -5.0


# --- the micro-scenes, built with it --------------------------------------------------------


def test_three_discs_touch_the_floor_each_other_and_the_platen():
    """Fig. 5.7(a): centres an equilateral triangle of side 2R on the floor, the platen
    (wall index THREE_DISCS_TOP) resting on the top disc; the top disc's own material."""
    s = three_discs_scene(0.5, top_friction=0.0)
    x, r = s.bed.x, s.bed.r
    d = np.hypot(*(x[:, None] - x[None]).transpose(2, 0, 1))
    np.testing.assert_allclose(d[np.triu_indices(3, 1)], 2 * r[0], rtol=1e-15)
    top = s.walls[THREE_DISCS_TOP]
    assert top.name == s.platen.wall == "top" and s.platen.mode == "spring"
    assert (x[2] - top.point) @ top.normal == pytest.approx(r[2], rel=1e-15)
    assert top.point[1] == pytest.approx(2 + S3)
    assert [s.materials[m].friction for m in s.bed.material] == [0.5, 0.5, 0.0]


def test_watermelon_seed_column_touches():
    """Fig. 5.16: B touches A and C, A and C the left wall, C the platen (index SEED_TOP)."""
    s = watermelon_seed_scene()
    x, r = s.bed.x, s.bed.r
    for i, j in ((0, 1), (1, 2)):
        assert np.hypot(*(x[i] - x[j])) == pytest.approx(r[i] + r[j], rel=1e-14)
    top, left = s.walls[SEED_TOP], s.walls[1]
    assert (x[2] - top.point) @ top.normal == pytest.approx(r[2], rel=1e-14)
    np.testing.assert_allclose((x[[0, 2]] - left.point) @ left.normal, r[[0, 2]], rtol=1e-14)


# --- bad input: one line naming the problem -------------------------------------------------


def small() -> SceneBuilder:
    return (SceneBuilder("small").material("disc", 1e6, friction=0.5)
            .material("steel", 1e7, friction=0.2).box(0.0, 100.0, 0.0, 100.0, material="steel"))


def test_overlapping_discs_are_named_by_index():
    msg = one_line_error(lambda: small().bed([[20.0, 20.0], [50.0, 50.0], [60.0, 50.0]],
                                             [5.0, 6.0, 6.0]).build())
    assert msg.startswith("scene 'small': ")
    assert "discs 1 (x=50, y=50, r=6) and 2 (x=60, y=50, r=6) overlap by 2, 33.3% of" in msg
    row = [[10.0 * k + 10.0, 50.0] for k in range(9)]  # each overlapping the next by 2
    msg = one_line_error(lambda: small().bed(row, [6.0] * 9).build())
    assert "discs 0 (x=10, y=50, r=6) and 1 (x=20" in msg
    assert msg.endswith("(7 other pairs overlap too: 1-2, 2-3, 3-4, 4-5, 5-6, and 2 more)")
    # a small overlap (a jammed bed's) is allowed, as in a scene file
    small().bed([[50.0, 50.0], [61.99, 50.0]], [6.0, 6.0]).build()


def test_a_disc_outside_the_box_is_named():
    msg = one_line_error(lambda: small().bed([[20.0, 20.0], [103.0, 50.0]], [5.0, 5.0]).build())
    assert "disc 1 (x=103, y=50, r=5)" in msg and "outside wall 'right'" in msg
    msg = one_line_error(lambda: small().bed([[20.0, 20.0], [50.0, 97.0]], [5.0, 5.0]).build())
    assert "disc 1" in msg and "overlapping wall 'top'" in msg


def test_a_scene_that_starts_pressed_needs_check_geometry_off():
    """A disc squeezed between plates by a set overlap (test_physics) is refused by default."""
    b = (SceneBuilder("pressed").material("m", 1e6, friction=0.5).floor(-0.995, -1.0, 1.0)
         .ceiling(0.995, -1.0, 1.0).bed([[0.0, 0.0]], [1.0]))
    assert "overlaps wall 'floor' by 0.005" in one_line_error(b.build)
    assert b.build(check_geometry=False).walls[0].point[1] == -0.995


@pytest.mark.parametrize("where", ["bed", "wall", "box", "csv"])
def test_an_unknown_material_is_named_with_the_known_ones(where, tmp_path):
    b = SceneBuilder("mats").material("disc", 1e6, friction=0.5).material("steel", 1e7,
                                                                           friction=0.2)
    if where == "bed":
        b.bed([[0.0, 0.0]], [1.0], material="stele")
    elif where == "csv":
        (tmp_path / "bed.csv").write_text("x,y,r,material\n0,0,1,glass\n")
        b.bed_from_csv(tmp_path / "bed.csv")
    else:
        b.bed([[0.0, 0.0]], [1.0])
        if where == "wall":
            b.wall("ramp", (-5.0, -1.0), 0.0, 10.0, material="stele")
        else:
            b.box(-5.0, 5.0, -5.0, 5.0, material="stele")
    msg = one_line_error(b.build)
    assert msg.startswith("scene 'mats': ")
    if where == "csv":
        assert "line 2: unknown material 'glass' (materials are disc, steel)" in msg
    else:
        assert "no material named 'stele' (materials are disc, steel) (did you mean 'steel'?)" \
            in msg
        assert ("wall 'ramp'" if where == "wall" else "wall 'bottom'" if where == "box"
                else "bed") in msg


@pytest.mark.parametrize("key, value, problem", [
    ("kn", -1.0e6, "kn must be positive, got -1000000.0"),
    ("ks", 0.0, "ks must be positive, got 0.0"),
    ("density", -2.0, "density must be positive, got -2.0"),
    ("friction", -0.1, "friction must be >= 0, got -0.1"),
    ("kn", math.nan, "kn must be positive, got nan"),
])
def test_a_bad_material_value_is_named(key, value, problem):
    kw = {"kn": 1e6, "friction": 0.5, key: value}
    msg = one_line_error(lambda: SceneBuilder("neg").material("disc", **kw))
    assert msg == f"scene 'neg': material 'disc': {problem}"


def test_a_material_needs_its_friction():
    """The model has no default friction, so the builder has none either."""
    msg = one_line_error(lambda: SceneBuilder("f").material("disc", 1e6))
    assert msg == "scene 'f': material 'disc': friction must be given"


@pytest.mark.parametrize("build, words", [
    (lambda b: b.bed([[50.0, 50.0]], [1.0]).move_wall("tpo", (0.0, -1.0)).build(),
     ["loading refers to wall 'tpo'", "'top'"]),
    (lambda b: b.bed([[50.0, 50.0]], [1.0]).top_wall("lid").build(), ["top_wall 'lid'"]),
    (lambda b: b.build(), ["no bed"]),
    (lambda b: b.bed([[50.0, 50.0]], [1.0]).bed([[20.0, 50.0]], [1.0]), ["already given"]),
    (lambda b: b.floor(0.0, 0.0, 100.0, name="top"), ["a wall named 'top' already exists"]),
    (lambda b: b.material("disc", 1e6, friction=0.1), ["a material named 'disc'"]),
    (lambda b: b.bed([[50.0, 50.0]], [-1.0]), ["disc 0: radius must be positive"]),
    (lambda b: b.bed([[50.0, 50.0], [20.0, 20.0]], [1.0]), ["2 centres but 1 radii"]),
    # two discs of radius 30 in a 98 x 98 region: their centres cannot be 60 apart
    (lambda b: b.bed_from_sizes([(30.0, 2)], (1, 99, 1, 99)), ["cannot place disc"]),
    (lambda b: b.bed_from_sizes([(30.0, 100)], (1, 99, 1, 99)), ["29.4 times the region's area"]),
    (lambda b: b.box(10.0, 0.0, 0.0, 10.0), ["box", "empty or inverted"]),
    (lambda b: b.move_wall("top", (0.0,)), ["velocity must be 2 finite numbers"]),
    (lambda b: b.breakage(criterion="max_sheer"), ["criterion must be one of"]),
    (lambda b: b.timestep(frac=2.0), ["timestep frac must be in (0, 1]"]),
    (lambda b: b.platen(mode="hydraulic"), ["platen mode must be one of"]),
    (lambda b: b.velocity_cap(-1.0), ["velocity_cap must be a number >= 0"]),
    (lambda b: b.bed([[50.0, 50.0]], [1.0]).cycles(sample_interval=0).build(),
     ["sample_interval must be >= 1"]),
])
def test_bad_settings_are_named(build, words):
    msg = one_line_error(lambda: build(small()))
    assert msg.startswith("scene 'small': "), msg
    for w in words:
        assert w in msg, (w, msg)


def test_random_bed_follows_the_seed():
    """bed_from_sizes is place_discs from the scene's seed (Scene.seed records it)."""
    sizes, region = [(3.0, 10), (2.0, 20)], (1.0, 59.0, 1.0, 39.0)
    for seed in (0, 5):
        s = (SceneBuilder("seeded", seed=seed).material("m", 1e6, friction=0.1)
             .box(0.0, 60.0, 0.0, 40.0).bed_from_sizes(sizes, region).build())
        x, r = place_discs(sizes, region, seed)
        np.testing.assert_array_equal(s.bed.x, x)
        np.testing.assert_array_equal(s.bed.r, r)
        assert s.seed == seed


def test_example_in_the_module_docstring_builds():
    """The docstring's example is a working scene (not run: it is the full standard run)."""
    import crushbed.scenes.builder as builder

    doc = builder.__doc__
    code = doc[doc.index("    from crushbed.scenes.builder"):doc.index("    Simulation(scene")]
    ns: dict = {}
    exec(compile("\n".join(line[4:] for line in code.splitlines()), "docstring", "exec"), ns)
    scene = ns["scene"]
    assert scene.bed.n == 100 and scene.breakage.criterion == "max_shear"
    assert scene.platen.mode == "spring" and math.isclose(scene.platen.stiffness, 1e9)


# --- rollers, a periodic cell, feeds and dense beds -----------------------------------------

THESIS_DISC = {"kn": 1.5e9, "ks": 1.5e9, "cohesion": 0.0, "density": 2000.0}
STANDARD_BREAKAGE = {"criterion": "max_normal", "strength": 3.0e7, "interval": 250,
                     "min_diameter": 6.0}


def pinch_rolls() -> SceneBuilder:
    """crushbed/data/pinch_rolls.toml in code."""
    b = (SceneBuilder("pinch_rolls", seed=0)
         .material("disc", friction=0.5, **THESIS_DISC)
         .material("roll", friction=0.5, **THESIS_DISC))
    for name, point, angle, length in [
            ("hopper_left", (-210.0, 520.0), -90.0, 410.0),
            ("funnel_left", (-210.0, 110.0), -48.30, 46.3),
            ("funnel_right", (179.2, 75.4), 48.30, 46.3),
            ("hopper_right", (210.0, 110.0), 90.0, 410.0),
            ("floor", (-320.0, -320.0), 0.0, 640.0)]:
        b.wall(name, point, angle, length, material="roll")
    return (b.roller("left_roll", (-112.0, 0.0), 100.0, material="roll", spin=-0.02)
            .roller("right_roll", (112.0, 0.0), 100.0, material="roll", spin=0.02)
            .inlet("hopper", (-205.0, 205.0, 300.0, 515.0),
                   [(21.0, 5), (19.0, 10), (15.0, 40), (10.0, 45)], material="disc",
                   fill=0.35, interval=250)
            .outlet("product", (-320.0, 320.0, -320.0, -150.0), interval=25)
            .bed_from_sizes([(21.0, 3), (19.0, 5), (15.0, 20), (10.0, 22)],
                            (-205.0, 205.0, 300.0, 515.0), material="disc")
            .top_wall("floor").open()
            .breakage(**STANDARD_BREAKAGE)
            .velocity_cap(0.0)
            .gravity(0.0, -10.0)
            .cycles(40000, sample_interval=200))


def periodic() -> SceneBuilder:
    """crushbed/data/periodic.toml in code: the standard bed in a shrinking periodic cell."""
    return (SceneBuilder("drlik_periodic", seed=0)
            .material("disc", friction=0.05, **THESIS_DISC)
            .cell(25.0, 475.0, 25.0, 275.0, periodic="xy", path="uniaxial", strain_rate=0.002)
            .bed_from_sizes(STANDARD_SIZES, STANDARD_REGION)
            .breakage(**STANDARD_BREAKAGE))


def roller_across() -> SceneBuilder:
    """crushbed/data/roller_across.toml in code: a roller drawn across the settled bed."""
    return (SceneBuilder("roller_across", seed=0)
            .material("disc", friction=1.0, **THESIS_DISC)
            .material("wall", kn=1.5e9, friction=1.0)
            .floor(25.0, 25.0, 475.0, name="bottom", material="wall")
            .wall("right", (475.0, 25.0), 90.0, 330.0, material="wall")
            .wall("left", (25.0, 355.0), 270.0, 330.0, material="wall")
            .roller("roller", (100.0, 340.0), 60.0, material="wall", translate="kinematic",
                    rotate="free")
            .move_wall("roller", (0.0, -1.0))
            .move_wall("roller", (1.5, -0.3), cycle=8000)
            .bed_from_sizes(STANDARD_SIZES, STANDARD_REGION, material="disc")
            .top_wall("bottom").open()
            .breakage(**STANDARD_BREAKAGE)
            .gravity(0.0, -10.0))


@pytest.mark.parametrize("name, builder", [("pinch_rolls", pinch_rolls), ("periodic", periodic),
                                           ("roller_across", roller_across)])
def test_packaged_scenes_in_code_are_the_files(name, builder):
    """Rollers, inlets, outlets and the cell built in code are the packaged file's, field by
    field (the bed placed from the same seed, every default the model's)."""
    built = builder().build()
    assert_same(built, load_scene(name))
    assert built.rollers or built.cell is not None


def test_dense_bed_is_the_one_crushbed_bed_dense_writes(tmp_path, capsys):
    """.dense(0.78, ...) in the standard box is the bed `crushbed bed --dense 0.78` writes, run
    in the box it prints: the same discs to the bit, the top wall where the command sets it."""
    from crushbed.cli import bed as bed_cli

    assert bed_cli.main(["--dense", "0.78", "--seed", "2", "--out",
                         str(tmp_path / "dense.csv")]) == 0
    printed = capsys.readouterr().out
    y1 = float(printed.split("box.y1=")[1].split()[0])
    from_cli = load_scene("standard", {"scene.seed": 2, "bed.region": None, "bed.sizes": None,
                                       "bed.file": str(tmp_path / "dense.csv"), "box.y1": y1})
    built = standard(2, dense=0.78).build()
    assert_same(built, from_cli)
    top = built.walls[built.top_index]
    np.testing.assert_allclose(np.max(built.bed.x[:, 1] + built.bed.r), top.point[1],
                               rtol=1e-6)
    np.testing.assert_allclose(built.bed.area() / (450.0 * (top.point[1] - 25.0)), 0.78)


def test_dense_with_more_discs_widens_the_box():
    s = (SceneBuilder("wide", seed=0).material("m", 1e6, friction=0.1)
         .box(0.0, 100.0, 0.0, 100.0).dense(0.75, [(3.0, 10), (2.0, 20)], discs=120).build())
    assert s.bed.n == 120
    right = s.walls[s.wall_index("right")]
    np.testing.assert_allclose(right.point[0], 200.0)  # 4x the discs: twice as wide


def rolls() -> SceneBuilder:
    return SceneBuilder("rolls").material("disc", 1e6, friction=0.5).box(0.0, 200.0, 0.0, 200.0)


@pytest.mark.parametrize("build, message", [
    (lambda b: b.roller("left", (50.0, 50.0), -1.0),
     "scene 'rolls': roller 'left': key 'radius': must be positive, got -1.0"),
    (lambda b: b.roller("left", (50.0, 50.0), 10.0, translate="fixed"),
     "scene 'rolls': roller 'left': key 'translate': must be one of 'kinematic', 'free'; got "
     "'fixed'"),
    (lambda b: b.roller("left", (50.0,), 10.0),
     "scene 'rolls': roller 'left': key 'centre': expected a list of 2 numbers, got array "
     "[50.0]"),
    (lambda b: b.inlet("feed", (10.0, 100.0, 150.0, 190.0), [(5.0, 1)], fill=0.95),
     "scene 'rolls': inlet 'feed': key 'fill': must be in (0, 0.9], got 0.95"),
    (lambda b: b.inlet("feed", (10.0, 100.0, 150.0, 190.0), [(5.0, 1.5)]),
     "scene 'rolls': inlet 'feed': key 'sizes[0]': expected a [radius, count] pair (count an "
     "integer), got array [5.0, 1.5]"),
    (lambda b: b.inlet("feed", (10.0, 20.0, 150.0, 190.0), [(8.0, 1)]),
     "scene 'rolls': inlet 'feed': a disc of radius 8 does not fit in its region 10 x 40"),
    (lambda b: b.outlet("out", (0.0, 1.0, 2.0), interval=5),
     "scene 'rolls': outlet 'out': key 'region': expected a list of 4 numbers [x0, x1, y0, y1], "
     "got array [0.0, 1.0, 2.0]"),
    (lambda b: b.outlet("out", (0.0, 10.0, 0.0, 10.0), interval=0),
     "scene 'rolls': outlet 'out': key 'interval': must be >= 1, got 0"),
    (lambda b: b.cell(0.0, 100.0, 0.0, 100.0, path="uniaxial"),
     "scene 'rolls': cell path 'uniaxial' needs strain_rate > 0"),
    (lambda b: b.cell(0.0, 100.0, 0.0, 100.0, periodic="z"),
     "scene 'rolls': cell: key 'periodic': must be one of 'x', 'y', 'xy'; got 'z'"),
    (lambda b: b.cell(0.0, 100.0, 0.0, 100.0, servo_gain=0.0),
     "scene 'rolls': cell: key 'servo_gain': must be in (0, 1], got 0.0"),
    (lambda b: b.dense(1.2, [(3.0, 10)]),
     "scene 'rolls': dense: the packing fraction must be in (0, 1) (the discs' area over the "
     "box's), got 1.2"),
    (lambda b: SceneBuilder("rolls").material("m", 1e6, friction=0.1).dense(0.5, [(3.0, 10)]),
     "scene 'rolls': dense: packs the bed into the scene's box: call .box(x0, x1, y0, y1) "
     "first"),
])
def test_bad_tables_are_named_by_key(build, message):
    """The scene loader's schema checks the builder's rollers, feeds and cell: the message
    names the roller (inlet, outlet) and the key, in one line."""
    assert one_line_error(lambda: build(rolls())) == message


@pytest.mark.parametrize("build, words", [
    (lambda b: b.roller("top", (100.0, 100.0), 20.0), ["roller 'top'", "a wall or roller"]),
    (lambda b: b.roller("r", (100.0, 100.0), 20.0, material="steel"),
     ["roller 'r'", "no material named 'steel'"]),
    (lambda b: b.roller("r", (100.0, 20.0), 40.0), ["roller 'r' and wall 'bottom' overlap"]),
    (lambda b: b.inlet("feed", (-10.0, 100.0, 150.0, 190.0), [(5.0, 1)]),
     ["inlet 'feed': wall 'left' runs through its region"]),
    (lambda b: b.outlet("out", (300.0, 400.0, 0.0, 10.0)), ["outlet 'out'", "no disc"]),
    (lambda b: b.cell(0.0, 200.0, 0.0, 200.0, periodic="xy"),
     ["a cell periodic along both sides has no walls"]),
])
def test_bad_scenes_with_rollers_feeds_or_cells_are_named(build, words):
    """What only the whole scene shows (a name taken, a roller in a wall, an inlet a wall
    crosses, an outlet out of reach, walls in a cell) is the model's check at build()."""
    msg = one_line_error(lambda: build(rolls()).bed([[100.0, 150.0]], [5.0]).build())
    assert msg.startswith("scene 'rolls': "), msg
    for w in words:
        assert w in msg, (w, msg)


def test_dense_after_a_bed_is_refused_before_packing():
    msg = one_line_error(lambda: rolls().bed([[100.0, 150.0]], [5.0]).dense(0.5, [(3.0, 10)]))
    assert "the bed is already given (by bed)" in msg
