"""The VTK writer: ParaView files that hold the engine's discs, contacts, walls, rollers and
periodic cell, compressive positive."""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pytest

from crushbed.errors import SimulationError
from crushbed.physics.contacts import Contacts
from crushbed.physics.stress import love_weber, plane_sweep
from crushbed.scenes.scene import load_scene
from crushbed.sim.operations import Check
from crushbed.sim.simulation import Simulation
from crushbed.sim.triggers import At
from crushbed.sim.vtk import ROLLER_SIDES, VTK, contact_mesh, read_pvd, write_vtu
from crushbed.sim.writers import Snapshots

meshio = pytest.importorskip("meshio")

# The standard scene with weak discs: contacts from cycle ~1000, the first breaks at 2000.
BREAKING = {"breakage.strength.value": 1e4, "scene.cycles": 2500}
EVERY = 500
# The roll crusher: the charge reaches the rolls at ~1500 cycles (a dozen roller contacts by
# 2500). No contact dashpots: the ball engine's records hold the springs, so only then are the
# walls' and rollers' forces exactly what their contacts put on the discs, reversed.
PINCH = {"scene.cycles": 2500, "damping.contact": 0.0, "scene.sample_interval": 100}
# The periodic cell: contacts through its sides from ~11,000 cycles (the cell shrinking).
PERIODIC = {"scene.cycles": 12000}
PERIODIC_EVERY = 4000


def _cells(m) -> dict | None:
    """A mesh's cell data, or None for an empty frame (its one placeholder polygon of no
    points, whose arrays are NaN or -1)."""
    if "polygon" in m.cells_dict and m.cells_dict["polygon"].shape[1] == 0:
        assert len(m.cells) == 1 and len(m.cells_dict["polygon"]) == 1 and len(m.points) == 0
        for v in m.cell_data.values():
            assert np.all(np.isnan(v[0]) if v[0].dtype.kind == "f" else v[0] == -1)
        return None
    return {k: v[0] for k, v in m.cell_data.items()}


def _lines(m) -> np.ndarray:
    """The (K, 2, 2) end points of a mesh's lines."""
    return m.points[m.cells_dict["line"]][:, :, :2]


def _run(name: str, overrides: dict, every: int, folder: Path):
    scene = load_scene(name, overrides)
    sim = Simulation(scene)
    writer = VTK(folder, trigger=every, sweep_mode=scene.breakage.s11_max)
    snaps = Snapshots(scene, every, at_start=True)
    sim.operations.writers += [writer, snaps]
    sim.run()
    return sim, writer, snaps, folder


@pytest.fixture(scope="module")
def run(tmp_path_factory):
    return _run("standard", BREAKING, EVERY, tmp_path_factory.mktemp("vtk") / "vtk")


@pytest.fixture(scope="module")
def pinch(tmp_path_factory):
    return _run("pinch_rolls", PINCH, EVERY, tmp_path_factory.mktemp("pinch") / "vtk")


@pytest.fixture(scope="module")
def periodic(tmp_path_factory):
    return _run("periodic", PERIODIC, PERIODIC_EVERY,
                tmp_path_factory.mktemp("periodic") / "vtk")


def test_each_series_lists_every_file_with_the_simulated_time(run):
    sim, writer, _, folder = run
    h = sim.history()
    time_at = dict(zip(h["cycle"].tolist(), h["time"].tolist(), strict=True))
    cycles = list(range(0, BREAKING["scene.cycles"] + 1, EVERY))
    assert writer.kinds() == ["discs", "contacts", "walls"]  # no rollers, no cell
    for kind in writer.kinds():
        entries = read_pvd(folder / f"{kind}.pvd")
        names = [f for _, f in entries]
        assert names == [f"{kind}_{c:07d}.vtu" for c in cycles]
        assert names == sorted(p.name for p in folder.glob(f"{kind}_*.vtu"))
        t = np.array([t for t, _ in entries])
        assert np.all(np.diff(t) > 0)
        np.testing.assert_allclose(t, [time_at[c] for c in cycles], rtol=1e-12)
        assert [p.name for p in writer.files(kind)] == names
    assert not list(folder.glob("*.tmp"))


def test_points_are_the_discs_of_each_frame(run):
    _, _, snaps, folder = run
    counts = set()
    for s in snaps.snapshots:
        m = meshio.read(folder / f"discs_{s.cycle:07d}.vtu")
        assert len(m.points) == len(s.r) == len(m.cells_dict["vertex"])
        np.testing.assert_array_equal(m.points[:, :2], s.x)
        assert np.all(m.points[:, 2] == 0)
        pd = m.point_data
        np.testing.assert_array_equal(pd["radius"], s.r)
        np.testing.assert_array_equal(pd["generation"], s.generation)
        np.testing.assert_array_equal(pd["disc_id"], s.disc_id)
        np.testing.assert_array_equal(pd["strength"], s.strength)
        counts.add(len(s.r))
    assert len(counts) > 1, "the run should break discs between frames"


def test_the_last_frame_is_the_engines_bed(run):
    sim, _, _, folder = run
    d = sim.engine.discs()
    m = meshio.read(folder / f"discs_{sim.cycle:07d}.vtu")
    pd = m.point_data
    np.testing.assert_array_equal(m.points[:, :2], d["x"])
    np.testing.assert_array_equal(pd["radius"], d["r"])
    np.testing.assert_array_equal(pd["velocity"][:, :2], d["v"])
    assert np.all(pd["velocity"][:, 2] == 0)
    np.testing.assert_array_equal(pd["spin"], d["w"])
    np.testing.assert_array_equal(pd["material"], d["material"])
    np.testing.assert_array_equal(pd["generation"], sim.generation)
    np.testing.assert_array_equal(
        pd["n_contacts"], np.bincount(sim.contacts().disc, minlength=sim.engine.n))


def test_contact_lines_carry_the_records_forces(run):
    _, _, snaps, folder = run
    seen_wall = seen_pair = False
    for s in snaps.snapshots:
        c = s.contacts.select(s.contacts.unique())
        m = meshio.read(folder / f"contacts_{s.cycle:07d}.vtu")
        cd = _cells(m)
        if cd is None:
            assert len(c) == 0
            continue
        assert len(cd["fn"]) == len(c) > 0
        np.testing.assert_array_equal(cd["fn"], c.fn)
        np.testing.assert_array_equal(cd["fs"], c.fs)
        np.testing.assert_array_equal(cd["is_wall"], c.is_wall)
        np.testing.assert_array_equal(cd["wall"], c.wall)
        assert np.all(cd["roller"] == -1) and np.all(cd["half"] == 0)
        np.testing.assert_array_equal(cd["disc_id"], s.disc_id[c.disc])
        ends = _lines(m)
        np.testing.assert_array_equal(ends[:, 0], s.x[c.disc])
        wall = c.is_wall
        np.testing.assert_array_equal(ends[wall, 1], c.point[wall])
        np.testing.assert_array_equal(ends[~wall, 1], s.x[c.other[~wall]])
        np.testing.assert_array_equal(cd["other_id"][~wall], s.disc_id[c.other[~wall]])
        assert np.all(cd["other_id"][wall] == -1)
        seen_wall |= bool(wall.any())
        seen_pair |= bool((~wall).any())
    assert seen_wall and seen_pair


def test_stresses_are_love_weber_and_the_plane_sweep_compressive_positive(run):
    """love_weber and plane_sweep are compressive negative (SPEC 4); the file flips them, so
    that s1 is the major compressive stress and angle_major its direction."""
    sim, _, _, folder = run
    d, c = sim.engine.discs(), sim.contacts()
    lw = love_weber(c, d["x"], d["r"])
    sw = plane_sweep(c, d["r"], mode=sim.scene.breakage.s11_max)
    pd = meshio.read(folder / f"discs_{sim.cycle:07d}.vtu").point_data
    np.testing.assert_array_equal(pd["s1"], -lw.s2)
    np.testing.assert_array_equal(pd["s2"], -lw.s1)
    np.testing.assert_array_equal(pd["mean"], -lw.mean)
    np.testing.assert_array_equal(pd["max_shear"], lw.max_shear)
    np.testing.assert_array_equal(pd["angle_major"], lw.angle_major)
    assert np.all(pd["s1"] >= pd["s2"])
    tensor = pd["stress"].reshape(-1, 3, 3)
    np.testing.assert_array_equal(tensor[:, 0, 0], -lw.sxx)
    np.testing.assert_array_equal(tensor[:, 1, 1], -lw.syy)
    np.testing.assert_array_equal(tensor[:, 0, 1], -lw.sxy)
    np.testing.assert_array_equal(tensor[:, 1, 0], -lw.sxy)
    assert np.all(tensor[:, 2, :] == 0) and np.all(tensor[:, :, 2] == 0)
    np.testing.assert_array_equal(pd["s11_max"], -sw.s11_max)
    np.testing.assert_array_equal(pd["s11_angle"], sw.angle_max)
    # s1 lies along angle_major: the tensor's normal stress there is s1
    a = np.radians(pd["angle_major"])
    n = np.stack([np.cos(a), np.sin(a)], axis=1)
    along = np.einsum("ki,kij,kj->k", n, tensor[:, :2, :2], n)
    np.testing.assert_allclose(along, pd["s1"], rtol=1e-9, atol=1e-9 * np.abs(pd["s1"]).max())
    loaded = pd["n_contacts"] >= 2
    assert np.all(pd["s1"][loaded] > 0), "a disc squeezed between its contacts is compressed"
    assert np.all(pd["mean"][loaded] > 0)


def _resultants_from_lines(folder: Path, cycle: int, disc_id: np.ndarray) -> np.ndarray:
    """Each disc's resultant rebuilt from the contacts file alone: with n along each line and
    t = n turned +90 degrees, a line puts -fn n + fs t on its start disc and, unless it is half
    of a pair across a periodic side (the other half is the other disc's), the opposite on the
    other disc (Newton's third law)."""
    m = meshio.read(folder / f"contacts_{cycle:07d}.vtu")
    cd = _cells(m)
    total = np.zeros((len(disc_id), 2))
    if cd is None:
        return total
    ends = _lines(m)
    n = ends[:, 1] - ends[:, 0]
    n /= np.hypot(n[:, 0], n[:, 1])[:, None]
    t = np.stack([-n[:, 1], n[:, 0]], axis=1)
    f = -cd["fn"][:, None] * n + cd["fs"][:, None] * t
    index = {int(i): k for k, i in enumerate(disc_id)}
    start = np.array([index[i] for i in cd["disc_id"]])
    both = (cd["other_id"] >= 0) & (cd["half"] == 0)
    end = np.array([index[i] for i in cd["other_id"][both]], np.int64)
    np.add.at(total, start, f)
    np.add.at(total, end, -f[both])
    return total


@pytest.mark.parametrize("case", ["run", "pinch", "periodic"])
def test_each_discs_force_is_the_sum_of_its_contact_lines(case, request):
    """The discs' force is the resultant of the records (Contacts.resultants), and the
    contacts file alone gives it back; torque is the records' moment about the centre."""
    sim, _, _, folder = request.getfixturevalue(case)
    d, c = sim.engine.discs(), sim.contacts()
    pd = meshio.read(folder / f"discs_{sim.cycle:07d}.vtu").point_data
    expected = np.zeros((sim.engine.n, 2))
    np.add.at(expected, c.disc, c.force_on_disc())
    scale = np.abs(c.fn).max()
    np.testing.assert_allclose(pd["force"][:, :2], expected, rtol=0, atol=1e-9 * scale)
    assert np.all(pd["force"][:, 2] == 0)
    assert np.abs(expected).max() > 1e-2 * scale
    # the shear acts at the rim, the normal force through the centre (BALL's law)
    np.testing.assert_allclose(pd["torque"], d["r"] * np.bincount(c.disc, c.fs, sim.engine.n),
                               rtol=0, atol=1e-9 * scale * d["r"].max())
    assert np.abs(pd["torque"]).max() > 0
    # The lines join the discs' centres now; the records' angles are those of the force
    # computation, a fraction of a step earlier: the charge falling onto the rolls turns its
    # lines by a percent in that time (a wrong convention errs by the forces themselves).
    total = _resultants_from_lines(folder, sim.cycle, sim.disc_id)
    tol = 5e-2 if case == "pinch" else 1e-3
    np.testing.assert_allclose(total, expected, rtol=0, atol=tol * scale)


def test_the_discs_walls_and_rollers_forces_balance(pinch):
    """Newton's third law across the files: the bed's forces on the walls and the rollers are
    what their contacts put on the discs, reversed, so they and the discs' resultants sum to
    zero (no contact dashpots: PINCH)."""
    sim, writer, _, folder = pinch
    seen = False
    for cycle, _, _ in writer.series["discs"]:
        discs = meshio.read(folder / f"discs_{cycle:07d}.vtu").point_data["force"]
        walls = _cells(meshio.read(folder / f"walls_{cycle:07d}.vtu"))["force"]
        rollers = _cells(meshio.read(folder / f"rollers_{cycle:07d}.vtu"))["force"]
        scale = max(np.abs(discs).max(), np.abs(walls).max(), np.abs(rollers).max(), 1.0)
        total = discs.sum(axis=0) + walls.sum(axis=0) + rollers.sum(axis=0)
        np.testing.assert_allclose(total, 0.0, atol=1e-9 * scale)
        seen |= bool(np.abs(rollers).max() > 0)
    assert seen, "the run should load the rollers"


@pytest.mark.parametrize("case", ["run", "pinch", "periodic"])
def test_every_written_file_reads_back_with_meshio(case, request):
    """Every .vtu of every series, the empty frames (no contacts yet) among them."""
    _, writer, _, folder = request.getfixturevalue(case)
    empty = 0
    for kind in writer.kinds():
        assert [f for _, f in read_pvd(writer.pvd(kind))] == [p.name for p in writer.files(kind)]
        for path in writer.files(kind):
            m = meshio.read(path)
            empty += (_cells(m) is None) if m.cell_data else 0
    assert sorted(p.name for p in folder.glob("*.vtu")) == sorted(
        p.name for kind in writer.kinds() for p in writer.files(kind))
    assert empty, "cycle 0 has no contacts: its frame is the empty placeholder"


def test_an_empty_frame_reads_back_as_nothing(tmp_path):
    """A frame of no contacts: one polygon of no points, each array a placeholder."""
    mesh = contact_mesh(np.zeros((3, 2)), Contacts.empty(3), np.arange(3), n_walls=4)
    m = meshio.read(write_vtu(tmp_path / "contacts_0000000.vtu", mesh))
    assert _cells(m) is None and len(m.points) == 0
    assert set(m.cell_data) == set(mesh.cell_data)
    assert np.isnan(m.cell_data["fn"][0]).all() and (m.cell_data["wall"][0] == -1).all()


def test_rollers_are_circles_at_their_centres(pinch):
    sim, writer, _, folder = pinch
    rollers = sim.scene.rollers
    assert writer.kinds() == ["discs", "contacts", "walls", "rollers"]
    h = sim.history()
    row = {c: i for i, c in enumerate(h["cycle"].tolist())}
    for cycle, _, name in writer.series["rollers"]:
        m = meshio.read(folder / name)
        cd = _cells(m)
        rims = m.points[m.cells_dict["polygon"]][:, :, :2]
        assert rims.shape == (len(rollers), ROLLER_SIDES, 2)
        np.testing.assert_array_equal(cd["roller"], np.arange(len(rollers)))
        for k, ro in enumerate(rollers):
            centre = [h[f"roller_{ro.name}_{a}"][row[cycle]] for a in "xy"]
            np.testing.assert_allclose(centre, ro.centre)  # the rolls stay put
            np.testing.assert_allclose(np.hypot(*(rims[k] - centre).T), ro.radius, rtol=1e-12)
            for key in ("torque", "spin", "power"):
                assert cd[key][k] == pytest.approx(h[f"roller_{ro.name}_{key}"][row[cycle]])
            np.testing.assert_allclose(cd["force"][k, :2], [h[f"roller_{ro.name}_{a}"][
                row[cycle]] for a in ("fx", "fy")])
    last = sim.engine.rollers()
    np.testing.assert_allclose(cd["power"], [-(r["fx"] * r["vx"] + r["fy"] * r["vy"]
                                               + r["torque"] * r["spin"]) for r in last])
    assert np.abs(cd["power"]).max() > 0, "the rolls work on the charge"


def test_roller_contacts_name_the_roller_whose_rim_they_end_on(pinch):
    sim, writer, _, folder = pinch
    rollers, n_walls = sim.scene.rollers, len(sim.scene.walls)
    seen = set()
    for _, _, name in writer.series["contacts"]:
        m = meshio.read(folder / name)
        cd = _cells(m)
        if cd is None:
            continue
        ends = _lines(m)
        on = cd["roller"] >= 0
        assert np.all(cd["wall"][on] == -1) and np.all(cd["is_wall"][on] == 0)
        assert np.all(cd["other_id"][on] == -1)
        assert np.all(cd["wall"] < n_walls)
        assert np.all((cd["wall"] >= 0) == (cd["is_wall"] == 1))
        for k in np.flatnonzero(on):
            ro = rollers[cd["roller"][k]]
            assert np.hypot(*(ends[k, 1] - ro.centre)) == pytest.approx(ro.radius, rel=1e-9)
            seen.add(int(cd["roller"][k]))
    assert seen == {0, 1}, "the charge should touch both rolls"


def test_contacts_through_a_periodic_side_are_drawn_through_the_nearest_image(periodic):
    """No line across the cell: each pair across a side is two half lines, each from one
    disc's centre to the contact point on its side (at most its radius plus its overlap)."""
    sim, writer, snaps, folder = periodic
    h = sim.history()
    overlap = float(np.max(h["max_overlap"]))  # of the smaller radius
    halves = 0
    for s in snaps.snapshots:
        m = meshio.read(folder / f"contacts_{s.cycle:07d}.vtu")
        cd = _cells(m)
        if cd is None:
            continue
        ends = _lines(m)
        length = np.hypot(*(ends[:, 1] - ends[:, 0]).T)
        r_max = s.r.max()
        assert length.max() <= 2 * r_max + overlap * r_max
        half = cd["half"] == 1
        index = {int(i): k for k, i in enumerate(s.disc_id)}
        start = np.array([index[i] for i in cd["disc_id"]])
        np.testing.assert_array_equal(ends[:, 0], s.x[start])
        assert np.all(length[half] <= s.r[start[half]] * (1 + overlap))
        # each half has its twin: the same contact seen from the other disc
        mine = {(a, b): f for a, b, f in zip(cd["disc_id"][half], cd["other_id"][half],
                                             cd["fn"][half], strict=True)}
        assert all(mine[b, a] == f for (a, b), f in mine.items())
        halves += int(half.sum())
    assert halves, "the run should have contacts through the cell's sides"


def test_the_cell_outline_is_the_cell_with_its_stress(periodic):
    sim, writer, _, folder = periodic
    assert writer.kinds() == ["discs", "contacts", "cell"]  # no walls, no rollers
    h = sim.history()
    row = {c: i for i, c in enumerate(h["cycle"].tolist())}
    for cycle, _, name in writer.series["cell"]:
        m = meshio.read(folder / name)
        cd = _cells(m)
        i = row[cycle]
        lx, ly = h["cell_lx"][i], h["cell_ly"][i]
        ends = _lines(m)
        assert ends.shape == (4, 2, 2)
        side = ends[:, 1] - ends[:, 0]
        np.testing.assert_allclose(np.abs(side).sum(axis=1), [lx, ly, lx, ly], rtol=1e-12)
        np.testing.assert_allclose(side.sum(axis=0), 0.0, atol=1e-9 * lx)  # closed
        assert np.all(cd["periodic"] == 1)
        for key in ("sxx", "syy", "sxy", "lx", "ly"):
            np.testing.assert_allclose(cd[key], h[f"cell_{key}"][i])
    cell = sim.engine.cell()
    np.testing.assert_allclose(ends[0, 0], [cell["x0"], cell["y0"]])


def test_a_compressed_cells_discs_are_compressed_as_the_cell(periodic):
    """Compressive positive in both files: the shrinking cell's stress (history.csv's) and the
    discs' stresses summed over their areas (Love's average) have the same sign and size."""
    sim, writer, _, folder = periodic
    for cycle, _, name in writer.series["cell"][1:]:
        cell = _cells(meshio.read(folder / name))
        pd = meshio.read(folder / f"discs_{cycle:07d}.vtu").point_data
        area = np.pi * pd["radius"] ** 2
        syy = np.sum(area * pd["stress"][:, 4]) / (cell["lx"][0] * cell["ly"][0])
        assert cell["syy"][0] > 0
        assert syy == pytest.approx(cell["syy"][0], rel=0.25)
        loaded = pd["n_contacts"] >= 2
        assert np.median(pd["mean"][loaded]) > 0


class _StopAt(Check):
    """Stops the run at one cycle, as an unphysical state would."""

    def __init__(self, cycle: int) -> None:
        super().__init__(At(cycle))

    def check(self, state) -> None:
        raise SimulationError(f"stopped by the test at cycle {state.cycle}", "test")


def test_an_interrupted_run_leaves_an_index_of_exactly_the_files_written(tmp_path):
    folder = tmp_path / "vtk"
    sim = Simulation(load_scene("standard", BREAKING))
    sim.operations.checks.append(_StopAt(1000))
    sim.operations.writers.append(VTK(folder, trigger=EVERY))
    with pytest.raises(SimulationError, match="stopped by the test"):
        sim.run()
    for kind in ("discs", "contacts", "walls"):
        listed = [f for _, f in read_pvd(folder / f"{kind}.pvd")]
        # checks run before writers: the stopping cycle's frame is never written
        assert listed == [f"{kind}_0000000.vtu", f"{kind}_0000500.vtu"]
        assert listed == sorted(p.name for p in folder.glob(f"{kind}_*.vtu"))
    assert not list(folder.glob("*.tmp"))


def test_a_restart_extends_the_series(tmp_path):
    scene = load_scene("standard", dict(BREAKING, **{"scene.checkpoint_interval": 1000}))
    folder = tmp_path / "vtk"
    first = Simulation(scene, out=tmp_path / "a")
    first.operations.writers.append(VTK(folder, trigger=EVERY))
    first.run(1500)
    before = {f: t for t, f in read_pvd(folder / "discs.pvd")}
    sim = Simulation.from_checkpoint(tmp_path / "a" / "checkpoints" / "cycle_0001000", scene,
                                     out=tmp_path / "b")
    sim.operations.writers.append(VTK(folder, trigger=EVERY))
    sim.run(1000)
    entries = read_pvd(folder / "discs.pvd")
    assert [f for _, f in entries] == [f"discs_{c:07d}.vtu" for c in range(0, 2001, EVERY)]
    t = np.array([t for t, _ in entries])
    assert np.all(np.diff(t) > 0)
    # the restart's frames replace the first run's from the restart cycle on, at the same times
    assert {f: t for t, f in entries if f in before} == before
    assert len(meshio.read(folder / "discs_0002000.vtu").points) == sim.engine.n


def test_without_meshio_the_writer_says_what_to_install(tmp_path, monkeypatch):
    monkeypatch.setitem(sys.modules, "meshio", None)
    with pytest.raises(ImportError) as err:
        VTK(tmp_path, trigger=10)
    msg = str(err.value)
    assert "pip install 'crushbed[vtk]'" in msg and "\n" not in msg
    assert not list(tmp_path.iterdir())


def test_crushbed_run_vtk(tmp_path):
    from crushbed.cli import main

    out = tmp_path / "run"
    assert main(["run", "standard", "--cycles", "300", "--out", str(out), "--vtk", "100",
                 "--no-figures", "--quiet"]) == 0
    for kind in ("discs", "contacts", "walls"):
        assert [f for _, f in read_pvd(out / "vtk" / f"{kind}.pvd")] == [
            f"{kind}_{c:07d}.vtu" for c in (0, 100, 200, 300)]
    assert len(meshio.read(out / "vtk" / "discs_0000300.vtu").points) == 100
