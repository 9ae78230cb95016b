"""The periodic cell (thesis Ch. 7, Fig. 7.1; model.Cell, engines/ball/cell_kernel.py,
engines/lammps/cell.py). The physics tests run on every engine that runs a cell (ball, and
LAMMPS where its extra is installed).

Closed forms derived here:

- A hexagonal lattice of equal discs of radius R, just touching, in a cell of whole lattice
  periods: shrinking the cell by a factor (1 - e) shrinks every spacing 2R by the same factor
  (the lattice has no other way to go), so every contact overlaps by 2 R e and carries
  f = k 2 R e, k = kn / 2 the two discs' springs in series. Each disc has three contacts of its
  own, at 0, 60 and 120 degrees, whose n_x^2 add up to 1 + 1/4 + 1/4 = 3/2 (n_y^2 likewise),
  over an area per disc of 2 sqrt(3) R^2 (1 - e)^2. With sigma = (1/A) sum f l n (x) n and
  l = 2 R (1 - e): sigma_xx = sigma_yy = (3/2) kn R e 2R (1 - e) / (2 sqrt(3) R^2 (1 - e)^2)
  = (sqrt(3) / 2) kn e / (1 - e), and sigma_xy = 0.
- Two equal discs meeting head on through a periodic side, undamped: the normal spring k = kn/2
  on the reduced mass m/2 makes the contact last half a period, pi sqrt((m/2) / (kn/2)) =
  pi sqrt(m / kn), after which the velocities are exchanged; momentum is conserved throughout.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from crushbed.engines import ENGINES, make_engine
from crushbed.errors import SceneError, SimulationError
from crushbed.model import Bed, Breakage, Cell, Damping, Material, Scene, Wall
from crushbed.scenes.scene import load_scene
from crushbed.sim.simulation import Simulation

KN = 1.5e9
R = 10.0

#: The engines that run a periodic cell.
CELL_ENGINES = ["ball", pytest.param("lammps", marks=pytest.mark.skipif(
    not ENGINES["lammps"].installed(), reason="the LAMMPS extra is not installed: pip install "
                                              "'crushbed[lammps]'"))]


def _material(friction=0.5):
    return Material("disc", kn=KN, ks=KN, friction=friction, cohesion=0.0, density=2000.0)


def hex_scene(m=6, k=6, path="isotropic", rate=1e-4, contact_damping=0.5, engine="ball",
              friction=0.5, **cell) -> Scene:
    """m x k discs of radius R in a hexagonal lattice, just touching, filling a cell of whole
    lattice periods (k even)."""
    x = np.array([(2 * R * col + (R if row % 2 else 0.0) + R / 2, math.sqrt(3) * R * row + R)
                  for row in range(k) for col in range(m)])
    c = Cell(x0=0.0, x1=2 * R * m, y0=0.0, y1=math.sqrt(3) * R * k, path=path,
             strain_rate=rate if path != "none" else 0.0, **cell)
    return Scene("hex", Bed(x, np.full(len(x), R), 0), [], [_material(friction)],
                 damping=Damping(0.0, contact_damping), breakage=Breakage(enabled=False),
                 cell=c, sample_interval=100, velocity_cap=None, engine=engine)


def loose_scene(n=120, seed=1, path="isotropic", rate=1e-2, side=300.0,
                engine="ball") -> Scene:
    """n discs of radii 8-12 at random, without overlap, in a cell side x side."""
    rng = np.random.default_rng(seed)
    x, r = [], []
    while len(x) < n:
        p, q = rng.uniform(0, side, 2), rng.uniform(8, 12)
        d = [math.hypot(*((np.array(p) - xi + side / 2) % side - side / 2)) for xi in x]
        if all(di > q + ri for di, ri in zip(d, r, strict=True)):
            x.append(p)
            r.append(q)
    c = Cell(x0=0.0, x1=side, y0=0.0, y1=side, path=path, strain_rate=rate)
    return Scene("loose", Bed(np.array(x), np.array(r), 0), [], [_material()],
                 damping=Damping(0.1, 0.3), breakage=Breakage(enabled=False), cell=c,
                 sample_interval=100, velocity_cap=None, engine=engine)


@pytest.mark.parametrize("engine", CELL_ENGINES)
def test_a_hexagonal_lattice_under_isotropic_strain_carries_the_closed_form_stress(engine):
    sim = Simulation(hex_scene(engine=engine))
    sim.run(3000)
    sim.engine.set_cell_loading(False)  # hold the cell: the dashpots' share dies away
    sim.run(500)
    c = sim.engine.cell()
    e = 1.0 - c["lx"] / 120.0
    assert 1.0 - c["ly"] / (math.sqrt(3) * 60.0) == pytest.approx(e, rel=1e-12)  # isotropic
    expected = math.sqrt(3) / 2 * KN * e / (1 - e)
    assert c["sxx"] == pytest.approx(expected, rel=1e-9)
    assert c["syy"] == pytest.approx(expected, rel=1e-9)
    assert abs(c["sxy"]) < 1e-9 * expected
    # the energy budget closes: the cell's work went into the springs and the dashpots (on
    # LAMMPS, which reports no losses, the lattice undamped: its springs hold the work)
    if engine == "lammps":
        sim = Simulation(hex_scene(engine=engine, contact_damping=0.0)).run(3000)
    h = sim.history()
    assert abs(h["energy_residual"][-1]) < (1e-3 if engine == "lammps" else 1e-5) * h[
        "work_cell"][-1]


@pytest.mark.parametrize("engine", CELL_ENGINES)
def test_the_cell_stress_is_the_love_weber_sum_over_the_contacts_seen_through_the_sides(engine):
    """sigma = (1/A) sum over contacts of f (x) l, recomputed here from engine.contacts()
    (whose rows see each pair through its nearest image), plus the kinetic part."""
    sim = Simulation(loose_scene(engine=engine))
    sim.run(5000)
    eng = sim.engine
    c, cts, d = eng.cell(), eng.contacts(), eng.discs()
    assert len(cts) > 20 and np.any(np.abs(np.diff(cts.point[:, 0])) > 0)
    # the force on each disc's row: -Fn n + Fs t; the arm from its centre to the point
    b = np.radians(cts.beta)
    n = np.stack([np.cos(b), np.sin(b)], 1)
    t = np.stack([-np.sin(b), np.cos(b)], 1)
    f = -cts.fn[:, None] * n + cts.fs[:, None] * t
    arm = n * (d["r"][cts.disc] - cts.indent)[:, None]
    area = c["lx"] * c["ly"]
    m = np.pi * d["r"] ** 2 * 2000.0
    sxx = (-np.sum(arm[:, 0] * f[:, 0]) + np.sum(m * d["v"][:, 0] ** 2)) / area
    syy = (-np.sum(arm[:, 1] * f[:, 1]) + np.sum(m * d["v"][:, 1] ** 2)) / area
    # the kernel's forces include the dashpots, contacts() the springs: close, not equal
    assert sxx == pytest.approx(c["sxx"], rel=0.05)
    assert syy == pytest.approx(c["syy"], rel=0.05)
    assert c["syy"] > 0


@pytest.mark.parametrize("engine", CELL_ENGINES)
def test_a_head_on_impact_through_a_side_conserves_momentum_and_lasts_half_a_period(engine):
    v0 = 1.0
    # disc 0's right edge at 104 (it straddles the side x = 100), disc 1's image's left edge
    # at 105: a gap of 1 across the side
    x = np.array([[94.0, 50.0], [15.0, 50.0]])
    scene = Scene("impact", Bed(x, np.full(2, R), 0, v=np.array([[v0, 0.0], [0.0, 0.0]])), [],
                  [_material(friction=0.0)], damping=Damping(0.0, 0.0),
                  breakage=Breakage(enabled=False),
                  cell=Cell(x0=0.0, x1=100.0, y0=0.0, y1=100.0), velocity_cap=None)
    eng = make_engine(scene, engine)
    m = math.pi * R**2 * 2000.0
    dt, touching, p = eng.dt, [], []
    for _ in range(int(3.0 / v0 / dt) + int(2 * math.pi * math.sqrt(m / KN) / dt)):
        eng.step(1)
        touching.append(len(eng.contacts()) > 0)
        p.append(m * eng.discs()["v"].sum(axis=0))
    p = np.array(p)
    assert np.max(np.abs(p - [m * v0, 0.0])) < 1e-9 * m * v0
    steps = int(np.sum(touching))
    assert steps * dt == pytest.approx(math.pi * math.sqrt(m / KN), abs=2 * dt)
    v = eng.discs()["v"]
    assert v[0, 0] == pytest.approx(0.0, abs=0.02 * v0)  # exchanged
    assert v[1, 0] == pytest.approx(v0, rel=0.02)
    assert np.all((eng.discs()["x"][:, 0] >= 0) & (eng.discs()["x"][:, 0] < 100))  # wrapped


def test_a_rigid_translation_of_the_bed_in_the_cell_changes_nothing():
    """The same bed shifted (and wrapped) gives the same stress and energy. Not to the bit:
    the shifted positions round differently, and a jammed bed amplifies round-off (after
    about 1,600 cycles here the two runs part at 1e-6 and then diverge as any two nearby
    granular runs do), so the runs are compared over their first 1,500 cycles."""
    a = loose_scene()
    shift = np.array([123.4, -77.7])
    x = (a.bed.x + shift) % 300.0
    b = dataclasses.replace(a, bed=Bed(x, a.bed.r, 0))
    ha, hb = (Simulation(s).run(1500).history() for s in (a, b))
    for k in ("cell_sxx", "cell_syy", "cell_sxy", "energy_elastic"):
        np.testing.assert_allclose(hb[k], ha[k], rtol=1e-6, atol=1e-9 * np.max(np.abs(ha[k])))
    assert np.max(ha["cell_syy"]) > 0  # it was loaded


@pytest.mark.parametrize("engine", CELL_ENGINES)
def test_a_pair_that_crosses_a_side_keeps_its_contact_and_its_shear_spring(engine):
    """Two discs stacked between a floor and a ceiling that press them together, in a cell
    periodic along x, the upper one sliding along the lower (their shear spring loading), both
    carried across the side x = L: the run must be the run of the same pair in the middle of
    the cell, shifted (the contact and its shear history go on through the nearest image)."""
    height = 4 * R - 0.02
    walls = [Wall("floor", np.array([0.0, 0.0]), 0.0, 100.0, 1),  # frictionless walls
             Wall("ceiling", np.array([100.0, height]), 180.0, 100.0, 1)]

    def pair(x_left):
        x = np.array([[x_left, R - 0.005], [x_left, 3 * R - 0.015]])
        v = np.array([[2.0, 0.0], [2.05, 0.0]])
        smooth = dataclasses.replace(_material(friction=0.0), name="wall")
        return Scene("pair", Bed(x, np.full(2, R), 0, v=v), walls,
                     [_material(friction=0.9), smooth],
                     damping=Damping(0.0, 0.7), breakage=Breakage(enabled=False),
                     cell=Cell(x0=0.0, x1=100.0, y0=-50.0, y1=100.0, periodic="x"),
                     velocity_cap=None, top_wall="ceiling")
    got, lowest = [], []
    for x_left in (95.0, 40.0):  # crosses x = 100 / stays inside
        eng = make_engine(pair(x_left), engine)
        fs, xs = [], []
        for _ in range(600):
            eng.step(1)
            c = eng.contacts()
            between = c.other == 1 - c.disc
            fs.append(c.fs[between][0] if np.any(between) else np.nan)
            xs.append(eng.discs()["x"][:, 0].min())
        got.append(np.array(fs))
        lowest.append(min(xs))
    assert lowest[0] < 10.0 < lowest[1]  # the first pair wrapped to the left side
    assert not np.any(np.isnan(got[0]))  # never lost the contact
    assert np.max(np.abs(got[0])) > 0  # the shear spring was loaded
    np.testing.assert_allclose(got[0], got[1], rtol=1e-6, atol=1e-6 * np.max(np.abs(got[1])))


@pytest.mark.parametrize("engine", CELL_ENGINES)
def test_pure_shear_keeps_the_area_and_the_servo_holds_the_lateral_stress(engine):
    sim = Simulation(loose_scene(path="shear", engine=engine))
    sim.run(2000)
    h = sim.history()
    area = h["cell_lx"] * h["cell_ly"]
    np.testing.assert_allclose(area, 300.0 * 300.0, rtol=1e-12)
    assert h["cell_lx"][-1] > 300.0 > h["cell_ly"][-1]
    # biaxial: a denser bed, compressed in y while the servo holds sxx at the target
    target = 2.0e6
    sim = Simulation(hex_scene(path="biaxial", rate=2e-4, lateral_stress=target,
                               engine=engine))
    sim.run(6000)
    h = sim.history()
    late = h["cycle"] > 3000
    assert np.all(np.abs(h["cell_sxx"][late] - target) < 0.05 * target)
    assert h["cell_syy"][-1] > 1.5 * target  # y is driven past it


@pytest.mark.parametrize("engine", CELL_ENGINES)
def test_the_cell_may_not_shrink_below_twice_the_largest_diameter(engine):
    scene = hex_scene(m=4, k=4, rate=0.05, contact_damping=0.9, engine=engine)
    if engine == "lammps":  # its explicit dashpots at 0.9 of critical ring the lattice apart
        scene = dataclasses.replace(scene, engine_options={"lammps": {"substeps": 4}})
    sim = Simulation(scene)
    with pytest.raises(SimulationError, match="periodic cell shrank to .* below twice"):
        sim.run(20000)


@pytest.mark.parametrize("engine", CELL_ENGINES)
def test_breakage_in_a_periodic_cell_keeps_every_disc_inside(engine):
    # the periodic bed carries far less than the box's at 23,000 cycles (docs/periodic.md):
    # a strength its discs reach
    scene = load_scene("periodic", {"scene.cycles": 23000, "scene.engine": engine,
                                    "breakage.strength.value": 5.0e4})
    sim = Simulation(scene).run()
    d, c = sim.engine.discs(), sim.engine.cell()
    assert sim.engine.n > 100  # discs broke
    assert np.all((d["x"][:, 0] >= c["x0"]) & (d["x"][:, 0] < c["x0"] + c["lx"]))
    assert np.all((d["x"][:, 1] >= c["y0"]) & (d["x"][:, 1] < c["y0"] + c["ly"]))
    # the budget closes through the breaks as well as the box's does (2e-4 of the work; on
    # LAMMPS the losses are the residual)
    h = sim.history()
    if engine == "ball":
        assert abs(h["energy_residual"][-1]) < 1e-3 * h["work_cell"][-1]


def test_a_neighbour_across_a_side_is_seen_where_fragments_are_laid():
    """The fragments' relaxation and its overlap limit see the discs across a side as images
    (physics.periodic.with_ghosts): a disc at the right side overlapping one at the left by
    7 through the side (96 + 10 against 9 - 10 + 100), with nothing near it in the cell."""
    from crushbed.physics.breakage import largest_overlap
    from crushbed.physics.periodic import with_ghosts

    x = np.array([[96.0, 50.0], [9.0, 50.0], [50.0, 50.0]])
    r = np.array([10.0, 10.0, 10.0])
    cell = {"x0": 0.0, "y0": 0.0, "lx": 100.0, "ly": 100.0, "px": True, "py": True}
    assert largest_overlap(x, r, np.array([0]), [])[0] == 0.0  # the box's view: alone
    xa, ra, own = with_ghosts(x, r, cell, 40.0)
    assert largest_overlap(xa, ra, np.array([0]), [])[0] == pytest.approx(0.7)  # 7 / 10
    assert set(own[3:]) <= {0, 1}  # images of the discs near a side only


@pytest.mark.parametrize("change, says", [
    (dict(x1=30.0), "cell side x is 30 long, less than twice the largest disc's diameter"),
    (dict(path="biaxial", strain_rate=1.0, periodic="x"), "needs a cell periodic along both"),
    (dict(path="isotropic"), "needs strain_rate > 0"),
    (dict(x1=-1.0), "is empty"),
])
def test_bad_cells_are_one_line_errors(change, says):
    base = dict(x0=0.0, x1=120.0, y0=0.0, y1=120.0)
    with pytest.raises(SceneError, match=says):
        Scene("bad", Bed(np.array([[50.0, 50.0]]), np.array([10.0]), 0), [], [_material()],
              cell=Cell(**{**base, **change}))


def test_walls_that_meet_a_periodic_side_and_discs_outside_are_named():
    bed = Bed(np.array([[50.0, 50.0]]), np.array([10.0]), 0)
    floor = Wall("floor", np.array([0.0, 0.0]), 0.0, 100.0, 0)
    side = Wall("side", np.array([0.0, 0.0]), 90.0, 100.0, 0)
    short = Wall("short", np.array([10.0, 0.0]), 0.0, 50.0, 0)
    cell = dict(x0=0.0, x1=100.0, y0=0.0, y1=100.0)
    with pytest.raises(SceneError, match="wall 'floor' and the cell periodic along x and y"):
        Scene("s", bed, [floor], [_material()], cell=Cell(**cell), top_wall="floor")
    with pytest.raises(SceneError, match=r"wall 'side' \(angle 90\) crosses the cell's periodic "
                                         "side x"):
        Scene("s", bed, [side], [_material()], cell=Cell(**cell, periodic="x"), top_wall="side")
    with pytest.raises(SceneError, match="wall 'short' runs over .* not across the whole"):
        Scene("s", bed, [short], [_material()], cell=Cell(**cell, periodic="x"),
              top_wall="short")
    Scene("s", bed, [floor], [_material()], cell=Cell(**cell, periodic="x"), top_wall="floor")
    out = Bed(np.array([[150.0, 50.0]]), np.array([10.0]), 0)
    with pytest.raises(SceneError, match=r"disc 0 at \(150, 50\) has its centre outside"):
        Scene("s", out, [], [_material()], cell=Cell(**cell))


def test_a_scene_file_with_discs_overlapping_across_a_side_is_refused(tmp_path):
    text = open(load_scene.__globals__["_data_dir"]() / "periodic.toml").read()
    path = tmp_path / "cross.toml"
    path.write_text(text.replace(
        'region = [26.0, 474.0, 26.0, 274.0]\nsizes = [[21.0, 5], [19.0, 10], [15.0, 40], '
        '[10.0, 45]]', 'discs = [[30.0, 100.0, 10.0], [470.0, 100.0, 10.0]]'))
    with pytest.raises(SceneError, match="discs 0 .* and 1 .* overlap across the periodic "
                                         "cell's side x by 10, 100.0% of the smaller radius "
                                         r"\(at most 1% allowed\)$"):
        load_scene(path)


def test_engines_without_a_periodic_cell_say_why():
    scene = load_scene("periodic")
    with pytest.raises(SceneError, match="pymunk engine cannot run .* periodic cell .* no "
                                         "periodic boundary"):
        make_engine(scene, "pymunk")


def test_the_box_against_cell_study_runs_at_smoke_size(tmp_path, capsys, monkeypatch):
    """scenarios/periodic_vs_box.py, 2 seeds of 600 cycles: its table and figures."""
    import runpy
    import sys
    from pathlib import Path

    monkeypatch.syspath_prepend(str(Path(__file__).resolve().parent.parent))
    monkeypatch.setattr(sys, "argv", ["periodic_vs_box.py", "--smoke", "--out", str(tmp_path),
                                      "--workers", "1"])
    with pytest.raises(SystemExit) as done:
        runpy.run_module("scenarios.periodic_vs_box", run_name="__main__")
    assert done.value.code == 0
    assert "| measure (mean over packings) | box | periodic cell |" in capsys.readouterr().out
    for name in ("table.md", "stress_packing.png", "break_height.png", "size_distribution.png"):
        assert (tmp_path / name).stat().st_size > 0
