"""The VTK writer: ParaView files that hold the engine's discs, contacts and stresses."""

from __future__ import annotations

import sys
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pytest

from crushbed.build.scene import load_scene
from crushbed.errors import SimulationError
from crushbed.physics.stress import love_weber, plane_sweep
from crushbed.sim.operations import Check
from crushbed.sim.simulation import Simulation
from crushbed.sim.triggers import At
from crushbed.sim.vtk import KINDS, VTK, read_pvd
from crushbed.sim.writers import Snapshots

meshio = pytest.importorskip("meshio")

# The standard scene with weak discs: contacts from cycle ~1000, the first breaks at 2000.
BREAKING = {"breakage.strength.value": 1e4, "scene.cycles": 2500}
EVERY = 500


def _read(path: Path):
    """meshio.read, or None for an empty file (meshio cannot read those back, issue #1412)."""
    piece = ET.parse(path).getroot().find("UnstructuredGrid/Piece")
    if int(piece.get("NumberOfPoints")) == 0:
        assert int(piece.get("NumberOfCells")) == 0
        return None
    return meshio.read(path)


@pytest.fixture(scope="module")
def run(tmp_path_factory):
    folder = tmp_path_factory.mktemp("vtk") / "vtk"
    scene = load_scene("standard", BREAKING)
    sim = Simulation(scene)
    writer = VTK(folder, trigger=EVERY)
    snaps = Snapshots(scene, EVERY, at_start=True)
    sim.operations.writers += [writer, snaps]
    sim.run()
    return sim, writer, snaps, folder


def test_each_series_lists_every_file_with_the_simulated_time(run):
    sim, writer, _, folder = run
    h = sim.history()
    time_at = dict(zip(h["cycle"].tolist(), h["time"].tolist(), strict=True))
    cycles = list(range(0, BREAKING["scene.cycles"] + 1, EVERY))
    for kind in KINDS:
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
        m = _read(folder / f"contacts_{s.cycle:07d}.vtu")
        if m is None:
            assert len(c) == 0
            continue
        cd = {k: v[0] for k, v in m.cell_data.items()}
        assert len(cd["fn"]) == len(c) > 0
        np.testing.assert_array_equal(cd["fn"], c.fn)
        np.testing.assert_array_equal(cd["fs"], c.fs)
        np.testing.assert_array_equal(cd["is_wall"], c.is_wall)
        np.testing.assert_array_equal(cd["wall"], c.wall)
        np.testing.assert_array_equal(cd["disc_id"], s.disc_id[c.disc])
        ends = m.points[m.cells_dict["line"]][:, :, :2]
        np.testing.assert_array_equal(ends[:, 0], s.x[c.disc])
        wall = c.is_wall
        np.testing.assert_array_equal(ends[wall, 1], c.point[wall])
        np.testing.assert_array_equal(ends[~wall, 1], s.x[c.other[~wall]])
        np.testing.assert_array_equal(cd["other_id"][~wall], s.disc_id[c.other[~wall]])
        assert np.all(cd["other_id"][wall] == -1)
        seen_wall |= bool(wall.any())
        seen_pair |= bool((~wall).any())
    assert seen_wall and seen_pair


def test_stresses_are_love_weber_and_the_plane_sweep(run):
    sim, _, _, folder = run
    d, c = sim.engine.discs(), sim.contacts()
    lw = love_weber(c, d["x"], d["r"])
    sw = plane_sweep(c, d["r"], mode=sim.scene.breakage.s11_max)
    pd = meshio.read(folder / f"discs_{sim.cycle:07d}.vtu").point_data
    for name in ("s1", "s2", "max_shear", "angle_major"):
        np.testing.assert_array_equal(pd[name], getattr(lw, name))
    tensor = pd["stress"].reshape(-1, 3, 3)
    np.testing.assert_array_equal(tensor[:, 0, 0], lw.sxx)
    np.testing.assert_array_equal(tensor[:, 1, 1], lw.syy)
    np.testing.assert_array_equal(tensor[:, 0, 1], lw.sxy)
    np.testing.assert_array_equal(tensor[:, 1, 0], lw.sxy)
    assert np.all(tensor[:, 2, :] == 0) and np.all(tensor[:, :, 2] == 0)
    np.testing.assert_array_equal(pd["s11_max"], sw.s11_max)
    np.testing.assert_array_equal(pd["s11_angle"], sw.angle_max)
    assert np.any(pd["s2"] < 0), "a crushed bed has compressed discs"


def test_contact_lines_give_back_each_discs_resultant(run):
    """Physics from the file alone: with n along each line and t = n turned +90 degrees, the
    line puts -fn n + fs t on its start disc and the opposite on its end disc (Newton's third
    law); summed per disc that is the resultant of the disc's contact records."""
    sim, _, _, folder = run
    c = sim.contacts()
    m = meshio.read(folder / f"contacts_{sim.cycle:07d}.vtu")
    cd = {k: v[0] for k, v in m.cell_data.items()}
    ends = m.points[m.cells_dict["line"]][:, :, :2]
    n = ends[:, 1] - ends[:, 0]
    n /= np.hypot(n[:, 0], n[:, 1])[:, None]
    t = np.stack([-n[:, 1], n[:, 0]], axis=1)
    f = -cd["fn"][:, None] * n + cd["fs"][:, None] * t
    index = {int(i): k for k, i in enumerate(sim.disc_id)}
    start = np.array([index[i] for i in cd["disc_id"]])
    pair = cd["is_wall"] == 0
    end = np.array([index[i] for i in cd["other_id"][pair]])
    total = np.zeros((sim.engine.n, 2))
    np.add.at(total, start, f)
    np.add.at(total, end, -f[pair])
    expected = np.zeros_like(total)
    np.add.at(expected, c.disc, c.force_on_disc())
    # The lines join the discs' centres now; the records' angles are those of the force
    # computation, a fraction of a step earlier.
    scale = np.abs(c.fn).max()
    np.testing.assert_allclose(total, expected, rtol=0, atol=1e-3 * scale)
    assert np.abs(expected).max() > 1e-2 * scale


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
    for kind in KINDS:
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
    for kind in KINDS:
        assert [f for _, f in read_pvd(out / "vtk" / f"{kind}.pvd")] == [
            f"{kind}_{c:07d}.vtu" for c in (0, 100, 200, 300)]
    assert len(meshio.read(out / "vtk" / "discs_0000300.vtu").points) == 100
