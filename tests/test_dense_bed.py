"""Dense beds (scenes.dense, `crushbed bed --dense`): the fraction asked for, exactly the discs
asked for, no overlap, a packed contact network, a bed the ball engine runs and that loads the
wall at once, the same bed for the same seed, and one-line errors for fractions the discs do
not reach."""

from __future__ import annotations

import functools
import math
import time

import numpy as np
import pytest

from crushbed.cli import main
from crushbed.engines import make_engine
from crushbed.errors import SceneError
from crushbed.model import Bed
from crushbed.scenes.dense import dense_region, pack_discs, scaled_sizes
from crushbed.scenes.generate import STANDARD_SIZES, scaled_box
from crushbed.scenes.scene import load_scene, write_bed_csv
from crushbed.sim.simulation import Simulation


@functools.cache
def dense(n: int, fraction: float, seed: int = 0):
    """The scaled standard sizes of n discs packed to `fraction` of the scaled box's width."""
    sizes = scaled_standard(n)
    x0, x1, y0, _ = scaled_box(n)
    region = dense_region(sizes, fraction, x0, x1, y0)
    return sizes, region, pack_discs(sizes, region, seed)


def scaled_standard(n):
    return scaled_sizes(STANDARD_SIZES, n)


def gaps(x, r, reach):
    """Pairs (i, j, gap) of discs closer than `reach` (sort and sweep along x: independent of
    the cell grid of scenes.dense)."""
    order = np.argsort(x[:, 0] - r)
    left = x[order, 0] - r[order]
    out = []
    for a, i in enumerate(order):
        stop = np.searchsorted(left, x[i, 0] + r[i] + reach, side="right")
        js = order[a + 1:stop]
        g = np.hypot(*(x[js] - x[i]).T) - r[i] - r[js]
        near = g < reach
        out += [(int(i), int(j), float(v)) for j, v in zip(js[near], g[near], strict=True)]
    return out


@pytest.mark.parametrize("n, fraction", [(100, 0.78), (1000, 0.82), (10000, 0.8)])
def test_the_fraction_reached_with_exactly_the_discs_asked_and_no_overlap(n, fraction):
    sizes, (x0, x1, y0, y1), p = dense(n, fraction)
    # radii exactly as asked: the same values, the same counts
    values, counts = np.unique(p.r, return_counts=True)
    assert dict(zip(values.tolist(), counts.tolist(), strict=True)) == dict(sizes)
    # the fraction: the discs' area over the box's
    assert math.pi * np.sum(p.r**2) / ((x1 - x0) * (y1 - y0)) == pytest.approx(fraction,
                                                                              rel=1e-12)
    assert p.fraction == pytest.approx(fraction, rel=1e-12)
    # no overlap at all, and every disc wholly inside the box
    assert [g for _, _, g in gaps(p.x, p.r, 1e-9) if g < 0.0] == []
    assert p.max_overlap == 0.0
    assert np.all(p.x[:, 0] - p.r >= x0) and np.all(p.x[:, 0] + p.r <= x1)
    assert np.all(p.x[:, 1] - p.r >= y0) and np.all(p.x[:, 1] + p.r <= y1)
    # packed: the discs are held in a contact network (gaps under 1e-3 of the smaller radius),
    # near the 4 contacts a disc of an isostatic frictionless packing less its rattlers; a
    # loose random placement (0.54) has almost none
    touching = [(i, j) for i, j, g in gaps(p.x, p.r, 1e-3 * p.r.min())
                if g < 1e-3 * min(p.r[i], p.r[j])]
    assert 2 * len(touching) / n > 2.5


def test_above_random_placement_where_AUTO_stops():
    """The standard bed packed to 0.78 in the standard box's width: the height the thesis's top
    wall reaches after about 23,000 cycles of travel (69 % of the box)."""
    _, (x0, x1, y0, y1), p = dense(100, 0.78)
    assert (x0, x1, y0) == (25.0, 475.0, 25.0)
    assert (y1 - y0) / 250.0 == pytest.approx(0.54 / 0.78, abs=0.005)


def test_neighbours_are_near_each_other_in_the_bed_order():
    """pack_discs hands the discs back in rows (spatial_order), so a kernel reading both discs
    of a contact reads memory it has just read. Two discs in contact are then no more apart in
    the order than about two rows of the bed's discs (here 10,000 discs in 40 rows of 250; the
    median measured is 2 apart, the most 530), where a random order puts them n / 3 apart."""
    _, (x0, x1, y0, y1), p = dense(10000, 0.8)
    touching = [(i, j) for i, j, g in gaps(p.x, p.r, 1e-3 * p.r.min())
                if g < 1e-3 * min(p.r[i], p.r[j])]
    rows = (y1 - y0) / (2.0 * p.r.max())
    apart = np.array([abs(i - j) for i, j in touching])
    assert np.median(apart) < 0.1 * len(p.r) / rows
    assert np.max(apart) < 3 * len(p.r) / rows
    shuffled = np.random.default_rng(0).permutation(len(p.r))
    rank = np.argsort(shuffled)  # the same bed in random order: contacts n / 3 apart
    assert np.median(np.abs(rank[[i for i, _ in touching]] - rank[[j for _, j in touching]])) \
        > len(p.r) / 5


def test_the_same_seed_gives_the_same_bed():
    sizes, region, p = dense(1000, 0.82)
    again = pack_discs(sizes, region, 0)
    np.testing.assert_array_equal(again.x, p.x)
    np.testing.assert_array_equal(again.r, p.r)
    other = pack_discs(sizes, region, 1)
    assert not np.allclose(other.x, p.x)


def test_the_bed_is_at_rest_and_the_ball_engine_keeps_it_so():
    """No overlap means no stored spring energy: with the walls still, nothing moves."""
    _, region, p = dense(1000, 0.82)
    scene = standard_scene_with(p, region, loading=[])
    engine = make_engine(scene)
    engine.step(300)
    d = engine.discs()
    assert np.all(d["v"] == 0.0) and np.all(d["x"] == p.x)
    assert len(engine.contacts()) == 0


def test_the_ball_engine_runs_it_and_the_wall_loads_at_once(tmp_path):
    """The standard scene on a dense bed, through the scene file's own checks (bed file, box
    lowered): a few hundred cycles without a stop, the top wall carrying a load within 1.2
    units of travel (the loose AUTO bed of the standard scene touches it with one disc at
    most by then)."""
    _, region, p = dense(1000, 0.82)
    bed = tmp_path / "bed.csv"
    write_bed_csv(bed, Bed(p.x, p.r, 0))
    scene = load_scene("standard", {"bed.region": None, "bed.sizes": None,
                                    "bed.file": str(bed), "box.x1": region[1],
                                    "box.y1": region[3]})
    sim = Simulation(scene)
    sim.run(300)
    top = scene.wall_index("top")
    assert sim.engine.n == 1000
    load = sim.engine.wall_forces()[top][1]  # the bed's force on the wall: upwards
    assert load > 1e8
    loose = Simulation(load_scene("standard"))
    loose.run(300)
    assert load > 30 * max(abs(loose.engine.wall_forces()[top][1]), 1.0)


def standard_scene_with(p, region, **changes):
    import dataclasses

    from crushbed.scenes.generate import box_walls
    from crushbed.scenes.scene import material_index

    std = load_scene("standard")
    wall = material_index("wall", [m.name for m in std.materials])
    return dataclasses.replace(std, bed=Bed(p.x, p.r, 0), walls=box_walls(*region, wall),
                               **changes)


def test_a_fraction_above_the_random_close_packing_is_refused_with_one_that_is_reached():
    region = dense_region(STANDARD_SIZES, 0.9, 25.0, 475.0, 25.0)
    with pytest.raises(SceneError, match="jam first; these sizes pack to about") as e:
        pack_discs(STANDARD_SIZES, region, 0)
    said = float(str(e.value).split("pack to about ")[1].split()[0])
    assert 0.74 < said < 0.82
    # the fraction it names is one they do reach
    p = pack_discs(STANDARD_SIZES, dense_region(STANDARD_SIZES, said, 25.0, 475.0, 25.0), 0)
    assert p.fraction == pytest.approx(said)


def test_a_large_bed_is_refused_by_its_pilot_in_seconds():
    sizes = scaled_standard(20000)
    x0, x1, y0, _ = scaled_box(20000)
    t = time.perf_counter()
    with pytest.raises(SceneError, match="tried with 2000 of them"):
        pack_discs(sizes, dense_region(sizes, 0.88, x0, x1, y0), 0)
    assert time.perf_counter() - t < 15.0


@pytest.mark.parametrize("sizes, region, says", [
    (STANDARD_SIZES, (0, 200, 0, 200), "cover 1.52 times the region's area"),
    ([(10.0, 100)], (0, 200, 0, 172), "equal discs cannot cover 0.9133"),
    ([(30.0, 2)], (0, 50, 0, 100), "does not fit in the region 50 x 100"),
    ([(10.0, 0)], (0, 50, 0, 100), "count must be positive"),
])
def test_impossible_packings_are_refused(sizes, region, says):
    with pytest.raises(SceneError, match=says):
        pack_discs(sizes, region, 0)


@pytest.mark.parametrize("fraction, x1, says", [
    (1.0, 475.0, r"must be in \(0, 1\)"),
    (0.0, 475.0, r"must be in \(0, 1\)"),
    (float("nan"), 475.0, "must be a finite number"),
    (0.5, 35.0, "narrower than the largest disc"),
    (0.8, 475.0 * 40, "too wide for 100 discs"),
])
def test_impossible_regions_are_refused(fraction, x1, says):
    with pytest.raises(SceneError, match=says):
        dense_region(STANDARD_SIZES, fraction, 25.0, x1, 25.0)


def test_scaled_sizes_keep_the_radii_and_proportions():
    assert scaled_sizes(STANDARD_SIZES, 100) == STANDARD_SIZES
    assert scaled_sizes(STANDARD_SIZES, 1000) == [(21.0, 50), (19.0, 100), (15.0, 400),
                                                  (10.0, 450)]
    assert sum(c for _, c in scaled_sizes(STANDARD_SIZES, 12345)) == 12345


def test_crushbed_bed_dense_then_run_it(tmp_path, capsys):
    bed = tmp_path / "dense.csv"
    assert main(["bed", "--dense", "0.78", "--out", str(bed)]) == 0
    said = capsys.readouterr().out
    sets = said.split("run it with: ")[1].split()
    assert sets[:5] == ["crushbed", "run", "standard", "--bed", str(bed)]
    out = tmp_path / "run"
    assert main(["run", "standard", "--bed", str(bed), *sets[5:], "--cycles", "200",
                 "--out", str(out), "--quiet", "--no-figures"]) == 0


def test_the_printed_command_ends_the_packed_bed_where_the_scene_ends_its_own(tmp_path,
                                                                              capsys):
    """The command `crushbed bed --dense` prints starts the top wall on the packed bed and
    runs it for the cycles that bring it to the nominal packing fraction the scene's own run
    ends at (the standard: the wall at 275 - 0.5 * 23,000 dt = 180.85), not the scene's 23,000
    cycles, which would drive it 94 into the packed bed (650 breaks so, against 8 in the
    standard run). Run to there it breaks as few discs as the standard run does."""
    from crushbed.scenes.checks import cycle_length

    bed = tmp_path / "dense.csv"
    assert main(["bed", "--dense", "0.78", "--out", str(bed)]) == 0
    lines = capsys.readouterr().out.strip().splitlines()
    command = lines[-1].split("run it with: ")[1].split()
    assert "94.15" in lines[1] and "0.865" in lines[1], lines[1]
    y1 = float(command[command.index("--set") + 1].split("=")[1])
    cycles = int(command[command.index("--cycles") + 1])
    scene = load_scene("standard", {"bed.region": None, "bed.sizes": None,
                                    "bed.file": str(bed), "box.y1": y1})
    top = float(np.max(scene.bed.x[:, 1] + scene.bed.r))
    assert 0.0 < y1 - top < 1e-3  # the wall stands on the bed
    dt, _ = cycle_length(scene.materials, np.pi * 2000.0 * scene.bed.r**2, scene.bed.material,
                         scene.timestep)
    loose_end = 275.0 - 0.5 * dt * 23000
    end = y1 - 0.5 * dt * cycles
    assert loose_end - 0.5 * dt * scene.sample_interval < end <= loose_end
    sim = Simulation(scene).run(cycles)
    assert 0 < sim.n_broken < 30  # measured 10 (the standard run: 8)


@pytest.mark.parametrize("args, says", [
    (["--dense", "0.9"], "cannot pack 100 discs to 0.9 of the region"),
    (["--dense", "1.5"], "must be in (0, 1)"),
    (["--discs", "1000"], "--discs needs --dense"),
    (["--dense", "0.5", "--discs", "1"], "too wide for 1 disc;"),
])
def test_crushbed_bed_dense_errors_are_one_line(tmp_path, capsys, args, says):
    assert main(["bed", *args, "--out", str(tmp_path / "b.csv")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("crushbed: error: ") and says in err[0], err
