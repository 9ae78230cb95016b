"""Bad input, as a careless or hostile user gives it, gets a one-line `crushbed: error:` that
names the problem (the key, the file and line, the disc, the wall) and exit 2, never a
traceback, and writes nothing; what is doubtful but may be meant is a warning. Each case of
issue 10's list that is not a checkpoint (tests/test_checkpoints.py) or a signal
(tests/test_interrupts.py) is here."""

from __future__ import annotations

import json
import textwrap
import warnings
from pathlib import Path

import pytest

from crushbed.cli import main
from crushbed.scenes.scene import load_scene
from crushbed.sim.simulation import Simulation

STANDARD = (Path(__file__).resolve().parents[1] / "crushbed" / "data" / "standard.toml").read_text()
BOX = """[box]
x0 = 25.0
x1 = 475.0
y0 = 25.0
y1 = 275.0
material = "wall"
"""


def walls_toml(*walls: tuple[str, tuple[float, float], float, float]) -> str:
    """[[wall]] tables for (name, point, angle, length)."""
    return "".join(textwrap.dedent(f"""
        [[wall]]
        name = "{name}"
        point = [{p[0]}, {p[1]}]
        angle = {angle}
        length = {length}
        material = "wall"
        """) for name, p, angle, length in walls)


def run_cli(args: list[str], capsys) -> tuple[int, list[str]]:
    """`crushbed ARGS` in this process, with Python warnings as errors (a RuntimeWarning
    printed beside the error is a second line): the exit code and stderr's lines."""
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        code = main(args)
    return code, capsys.readouterr().err.strip().splitlines()


def one_line_error(args: list[str], capsys, tmp_path, *says: str) -> str:
    """Run `crushbed ARGS`: exit 2, one line `crushbed: error: ...` holding each of `says`,
    and nothing written in `tmp_path` (the run's output folder is inside it)."""
    before = sorted(tmp_path.rglob("*"))
    code, err = run_cli(args, capsys)
    assert code == 2 and len(err) == 1 and err[0].startswith("crushbed: error: "), (code, err)
    for words in says:
        assert words in err[0], (words, err[0])
    assert sorted(tmp_path.rglob("*")) == before
    return err[0]


def run_args(tmp_path, *more: str) -> list[str]:
    return ["run", *more, "--cycles", "10", "--quiet", "--out", str(tmp_path / "out")]


@pytest.mark.parametrize("make, args, says", [
    (lambda d: (d / "f").write_text("x"), ["run", "standard", "--cycles", "10", "--quiet",
                                           "--out", "{d}/f"], "{d}/f: File exists"),
    (lambda d: (d / "f").write_text("x"), ["run", "standard", "--cycles", "10", "--quiet",
                                           "--out", "{d}/f/sub"], "{d}/f/sub: Not a directory"),
    (lambda d: (d / "beds").mkdir(), ["bed", "--out", "{d}/beds"], "{d}/beds: Is a directory"),
])
def test_an_output_path_that_cannot_be_written_is_named(tmp_path, capsys, make, args, says):
    make(tmp_path)
    before = sorted(p.name for p in tmp_path.rglob("*"))
    code = main([a.format(d=tmp_path) for a in args])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2 and err == [f"crushbed: error: {says.format(d=tmp_path)}"]
    assert sorted(p.name for p in tmp_path.rglob("*")) == before  # nothing else written


# ------------------------------------------------------------------ the walls


def test_an_open_box_is_a_warning_that_names_the_gap(tmp_path, capsys):
    """The standard box without its left wall runs, but says where the bed is open: the gap
    between the bottom wall's start and the top wall's end, 250 long."""
    code, err = run_cli(["run", open_box(tmp_path), "--cycles", "10", "--quiet", "--no-figures",
                         "--out", str(tmp_path / "out")], capsys)
    said = ("the walls do not enclose the bed", "through the gap of 250 between wall 'bottom' "
            "start (25, 25) and wall 'top' end (25, 275)")
    assert code == 0 and len(err) == 1 and err[0].startswith("crushbed: warning: ")
    assert all(words in err[0] for words in said)
    info = json.loads((tmp_path / "out" / "run.json").read_text())
    assert info["status"] == "completed" and all(w in info["warnings"][0] for w in said)
    # the whole box says nothing
    assert Simulation(load_scene("standard")).scene_warnings == []


def test_a_clockwise_box_is_explained(tmp_path, capsys):
    """The same four walls listed clockwise face outwards: refused, with how to list them."""
    scene = tmp_path / "cw.toml"
    scene.write_text(STANDARD.replace(BOX, walls_toml(
        ("bottom", (475.0, 25.0), 180.0, 450.0), ("left", (25.0, 25.0), 90.0, 250.0),
        ("top", (25.0, 275.0), 0.0, 450.0), ("right", (475.0, 275.0), 270.0, 250.0))))
    one_line_error(run_args(tmp_path, str(scene)), capsys, tmp_path,
                   "walls 'bottom', 'left', 'top', 'right' run clockwise around disc 0",
                   "and 99 other discs", "List a box's walls anticlockwise")


def test_a_disc_behind_a_lone_wall_is_named(tmp_path, capsys):
    """A floor and one disc under it (on the floor's right-hand side): refused, naming both."""
    scene = tmp_path / "under.toml"
    scene.write_text(textwrap.dedent("""
        [scene]
        top_wall = "floor"
        [materials.m]
        kn = 1e6
        ks = 1e6
        friction = 0.1
        [[wall]]
        name = "floor"
        point = [0.0, 0.0]
        angle = 0.0
        length = 100.0
        material = "m"
        [bed]
        material = "m"
        discs = [[50.0, -5.0, 1.0]]
        """))
    one_line_error(run_args(tmp_path, str(scene)), capsys, tmp_path,
                   "disc 0 (x=50, y=-5, r=1) is behind wall 'floor' (5 on its right-hand side)")


@pytest.mark.parametrize("row, says", [
    ("1e9,100,10", "disc 0 (x=1e+09, y=100, r=10) is not inside the box"),  # far outside
    ("100,100,1e-300", "disc 0 (r=1e-300): its mass pi r^2 density = 0 is not a positive"),
])
def test_a_bed_file_disc_outside_or_without_mass_is_named(tmp_path, capsys, row, says):
    bed = tmp_path / "bed.csv"
    bed.write_text(f"x,y,r\n{row}\n200,100,10\n")
    one_line_error(run_args(tmp_path, "standard", "--bed", str(bed)), capsys, tmp_path, says)


# ------------------------------------------------------------------ the scales


@pytest.mark.parametrize("override, says", [
    # a wall that jumps past the discs in one step (it "completed" at y = -2.5e100; -1e200
    # overflowed in the detectors)
    ("loading.0.velocity=[0.0, -1e100]", ["loading step of wall 'top' from cycle 0",
                                          "more than half the smallest disc radius (10)"]),
    ("loading.0.velocity=[0.0, -1e200]", ["moves the wall 8.18661e+197 in one step"]),
    # dt = 3e-152: the wall never moves
    ("materials.disc.kn=1e308", ["nothing would move", "dt = 3.17066e-152",
                                 "materials.disc.kn"]),
    ("loading.0.velocity=[0.0, -1e-30]", ["nothing would move"]),
    # NaN at cycle 0 and "dt": Infinity in run.json
    ("materials.disc.density=1e308", ["its mass pi r^2 density = inf",
                                      "materials.disc.density = 1e+308"]),
    # 745 GiB asked of numpy, or a disc area no placement can hold
    ("bed.sizes=[[10.0, 100000000000]]", ["the 1e+11 discs cover 3.142e+13",
                                          "no placement holds more than 0.907"]),
    ("bed.sizes=[[0.0001, 100000000000]]", ["1e+11 discs need about 9.31e+04 GiB"]),
    ("timestep.dt=1e-300", ["nothing would move", "timestep.dt = 1e-300"]),
])
def test_scales_that_make_a_run_meaningless_are_named(tmp_path, capsys, override, says):
    one_line_error(run_args(tmp_path, "standard", "--set", override), capsys, tmp_path, *says)


@pytest.mark.parametrize("override, says", [
    ("engine.ball.substeps=2.5", "engine.ball.substeps must be a whole number"),
    ("engine.ball.substeps=1e9", "engine.ball.substeps must be a whole number >= 1 and <= 1000"),
    ("engine.pymunk.collision_slop=-1", "engine.pymunk.collision_slop must be a finite number"),
])
def test_engine_options_are_typed_and_ranged(tmp_path, capsys, override, says):
    engine = override.split(".")[1]
    one_line_error(run_args(tmp_path, "standard", "--engine", engine, "--set", override),
                   capsys, tmp_path, says)


# ------------------------------------------------------------------ files handed in


def test_a_bed_file_with_a_byte_order_mark_is_read(tmp_path, capsys):
    """Spreadsheets write a UTF-8 byte-order mark before the header: it is not part of 'x'."""
    bed = tmp_path / "bed.csv"
    bed.write_bytes("\ufeffx,y,r\n100,100,10\n200,100,10\n".encode())
    code, err = run_cli(run_args(tmp_path, "standard", "--bed", str(bed), "--no-figures"), capsys)
    assert code == 0 and err == []


@pytest.mark.parametrize("data, says", [
    (b"x,y,r\n100,100,10\n\xff\xfe\x01", "line 3: not UTF-8 text (byte 0xff at offset 17)"),
    (b"x,y,r\n100,100,10\x00\n", "line 2: a NUL byte: not CSV text"),
])
def test_a_binary_bed_file_is_named_with_its_line(tmp_path, capsys, data, says):
    bed = tmp_path / "bed.csv"
    bed.write_bytes(data)
    one_line_error(run_args(tmp_path, "standard", "--bed", str(bed)), capsys, tmp_path,
                   f"bed file {bed}, {says}")


@pytest.mark.parametrize("text, says", [
    ("", "{f}: empty: need a header beta,fn,fs"),
    ("beta,fn,fs\n", "{f}: no contacts, only the header"),
    ("beta,fn,fs\n90\n", "{f}, line 2: 1 field, the header has 3 (beta,fn,fs)"),
    ("beta,fn,fs\n90,1e6,0,5\n", "{f}, line 2: 4 fields, the header has 3"),  # was ignored
    ("beta,fn,fs\n90,nan,0\n", "{f}, line 2, column fn: 'nan' is not a finite number"),
    ("beta,fn,fs\n90,1e6,x\n", "{f}, line 2, column fs: 'x' is not a finite number"),
    ("x,y,fn,fs\n0,15,1e6,0\n", "{f}, line 1: missing column(s) beta"),
    ("beta,fn,fs\n90,1e308,0\n270,1e308,0\n", "{f}: the stress"),  # overflows to inf
    ("\x00\x01", "{f}, line 1: missing column(s)"),
    (None, "{f}: Is a directory"),
])
def test_stress_reads_its_contacts_strictly(tmp_path, capsys, text, says):
    f = tmp_path / "c.csv"
    if text is None:
        f.mkdir()
    else:
        f.write_text(text)
    one_line_error(["stress", str(f), "--radius", "15", "--json"], capsys, tmp_path,
                   says.format(f=f))


def test_stress_json_is_strict_json(capsys):
    """What --json prints parses with NaN and Infinity refused (json.dumps would write NaN)."""
    table = Path(__file__).resolve().parents[1] / "docs" / "examples" / "table_5_1_disc_B.csv"
    assert main(["stress", str(table), "--radius", "15", "--json"]) == 0

    def refuse(word):
        raise ValueError(word)

    rep = json.loads(capsys.readouterr().out, parse_constant=refuse)
    assert rep["radius"] == 15.0 and len(rep["sweep"]) > 0


def test_compare_with_no_seeds_is_refused(tmp_path, capsys):
    """--seeds 0 gave exit 0 and all-NaN charts; argparse refuses it now (its own usage line
    first, then the error)."""
    with pytest.raises(SystemExit) as done:
        main(["compare", "standard", "--seeds", "0", "--out", str(tmp_path / "c")])
    assert done.value.code == 2
    assert capsys.readouterr().err.strip().splitlines()[-1].endswith(
        "--seeds must be at least 1, got 0")
    assert list(tmp_path.iterdir()) == []


# ------------------------------------------------------------------ restarts


@pytest.fixture(scope="module")
def standard_checkpoint(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("ck")
    sim = Simulation(load_scene("standard", {"scene.cycles": 200}), out=out)
    return sim.run().save_checkpoint(out / "ck")


def open_box(tmp_path: Path) -> str:
    """The standard scene without its left wall, as a file."""
    scene = tmp_path / "open.toml"
    scene.write_text(STANDARD.replace(BOX, walls_toml(
        ("bottom", (25.0, 25.0), 0.0, 450.0), ("right", (475.0, 25.0), 90.0, 250.0),
        ("top", (475.0, 275.0), 180.0, 450.0))))
    return str(scene)


@pytest.mark.parametrize("scene_args, says", [
    (lambda d: ["standard", "--set", "box.x1=500.0"],
     "whose wall 'bottom' has length 450 (here 475)"),
    (lambda d: [open_box(d)], "whose walls are bottom, right, top, left (here bottom, right, top)"),
])
def test_a_restart_into_other_walls_names_the_difference(tmp_path, capsys, standard_checkpoint,
                                                         scene_args, says):
    """It gave an IndexError and left run.json at "running"."""
    args = run_args(tmp_path, *scene_args(tmp_path), "--restart", str(standard_checkpoint))
    one_line_error(args, capsys, tmp_path, f"checkpoint {standard_checkpoint}.json: written by "
                   "scene 'drlik_standard'", says, "Restart with the scene that wrote it")


def test_a_restart_says_in_run_json_whose_discs_ran(tmp_path, standard_checkpoint):
    """A branch (other friction) runs the checkpoint's discs: run.json says so."""
    out = tmp_path / "branch"
    assert main(run_args(tmp_path, "standard", "--friction", "0.3", "--no-figures",
                         "--restart", str(standard_checkpoint))[:-1] + [str(out)]) == 0
    info = json.loads((out / "run.json").read_text())
    assert info["restarted_from"] == {
        "checkpoint": str(standard_checkpoint), "cycle": 200, "engine": "ball",
        "scene": "drlik_standard", "bed": "the checkpoint's 100 discs (the scene's [bed] is "
                                          "not used)"}
