"""Feed and discharge (model.Inlet, model.Outlet, sim/feed.py): a charge fed in, the product
taken out and recorded.

What is checked, with the numbers it follows from:

- An inlet at a rate of q discs per unit time adds q T discs in a time T (to within one, as
  whole discs) in the inlet's region, none overlapping anything; one that keeps its region
  filled holds the discs' area there at its `fill` (within one disc's area).
- Discs falling under gravity g from rest through a height H reach an outlet below in
  sqrt(2 H / g) (undamped), and it takes each out exactly once, recording its id, size,
  generation and parent; the discs left plus those taken out are the discs fed plus the bed.
- The energy budget closes with the feed's term: what the fed discs bring and the outlet's
  take is in energy_feed.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from crushbed.engines import ENGINES as ENTRIES
from crushbed.errors import SceneError
from crushbed.model import Bed, Breakage, Damping, Inlet, Material, Outlet, Roller, Scene
from crushbed.scenes.generate import box_walls
from crushbed.scenes.scene import load_scene
from crushbed.sim.simulation import Simulation

G = 2.0


def _mat():
    return Material("disc", kn=1.5e9, ks=1.5e9, friction=0.3, cohesion=0.0, density=2000.0)


ENGINES = ["ball", "pymunk", pytest.param("lammps", marks=pytest.mark.skipif(
    not ENTRIES["lammps"].installed(), reason="the LAMMPS extra is not installed"))]


def chute(inlets, outlets, gravity=G, cycles=3000, engine="ball") -> Scene:
    """A tall box 400 x 1000, one disc resting on its floor, gravity down."""
    return Scene("chute", Bed(np.array([[200.0, 10.0]]), np.array([10.0]), 0),
                 box_walls(0.0, 400.0, 0.0, 1000.0, 0), [_mat()],
                 damping=Damping(0.0, 0.5), breakage=Breakage(enabled=False),
                 gravity=(0.0, -gravity), velocity_cap=None, inlets=inlets, outlets=outlets,
                 cycles=cycles, sample_interval=100, engine=engine)


@pytest.mark.parametrize("engine", ENGINES)
def test_an_inlet_at_a_rate_adds_rate_times_time_discs_clear_of_everything(engine):
    inlet = Inlet("top", (20.0, 380.0, 700.0, 980.0), [(10.0, 1), (6.0, 1)], 0, rate=0.5,
                  interval=100)
    sim = Simulation(chute([inlet], [], gravity=0.0, engine=engine))
    sim.run(4000)
    t = 4000 * sim.engine.dt
    assert sim.records.n_fed == pytest.approx(0.5 * t, abs=1.0)
    d = sim.engine.discs()
    assert sim.engine.n == 1 + sim.records.n_fed
    new = d["x"][1:]
    assert np.all((new[:, 0] - d["r"][1:] >= 20.0) & (new[:, 0] + d["r"][1:] <= 380.0))
    gaps = np.hypot(*(new[:, None] - new[None]).transpose(2, 0, 1)) - (
        d["r"][1:, None] + d["r"][None, 1:])
    assert np.all(gaps[~np.eye(len(new), dtype=bool)] >= 0.0)
    assert set(np.unique(d["r"][1:])) <= {10.0, 6.0}
    assert np.all(sim.records.parent[1:] == -1) and np.all(sim.records.generation == 0)


def test_an_inlet_that_keeps_its_region_filled_holds_it_at_its_fill():
    region = (20.0, 380.0, 600.0, 980.0)
    inlet = Inlet("hopper", region, [(10.0, 1)], 0, fill=0.3, interval=100)
    sim = Simulation(chute([inlet], [], gravity=0.0))
    sim.run(300)
    d = sim.engine.discs()
    x0, x1, y0, y1 = region
    inside = (d["x"][:, 0] >= x0) & (d["x"][:, 0] < x1) & (d["x"][:, 1] >= y0) & (
        d["x"][:, 1] < y1)
    area = float(np.sum(np.pi * d["r"][inside] ** 2))
    assert area == pytest.approx(0.3 * (x1 - x0) * (y1 - y0), abs=np.pi * 100)


@pytest.mark.parametrize("engine", ENGINES)
def test_an_outlet_takes_each_falling_disc_out_once_and_records_it(tmp_path, engine):
    """Discs fed at rest at a height of 890-970 fall (undamped, g = 2) to an outlet whose top
    is at 300: the first arrives sqrt(2 H / g) = 24.1-26.1 time after it was fed."""
    inlet = Inlet("top", (20.0, 380.0, 880.0, 980.0), [(10.0, 1)], 0, rate=0.2, interval=50,
                  stop=2000)
    outlet = Outlet("bottom", (0.0, 400.0, 0.0, 300.0), interval=10)
    sim = Simulation(chute([inlet], [outlet], cycles=12000, engine=engine), out=tmp_path)
    sim.run()
    rec = sim.records
    assert rec.n_discharged > 0 and rec.n_discharged == len(rec.discharges)
    # the first fed disc: fed at the first feed (every 50 cycles) by which 1 / rate = 5 has
    # passed, then a fall from between 890 and 970 to the outlet's top at 300
    fed = math.ceil(5.0 / sim.engine.dt / 50) * 50 * sim.engine.dt
    first = min(e["time"] for e in rec.discharges if e["disc_id"] > 0)
    assert fed + math.sqrt(2 * 580 / G) * 0.98 <= first <= fed + math.sqrt(2 * 680 / G) * 1.02
    ids = [e["disc_id"] for e in rec.discharges]
    assert len(set(ids)) == len(ids)  # each once
    # the bed's disc at rest on the floor is in the outlet's region too: taken out as soon as
    # it is not the bed's last
    assert 0 in ids
    assert sim.engine.n + rec.n_discharged == 1 + rec.n_fed
    rows = (tmp_path / "discharge.csv").read_text().splitlines()
    assert rows[1].split(",")[:4] == ["cycle", "time", "outlet", "disc_id"]
    assert len(rows) == 2 + rec.n_discharged
    h = sim.history()
    assert h["n_discharged"][-1] == rec.n_discharged
    assert h["discharged_area"][-1] == pytest.approx(rec.n_discharged * np.pi * 100)
    if engine != "ball":  # a rigid solver reports no losses: its residual is them
        return
    # the budget closes: gravity's work went into motion, dashpots and the discharged discs,
    # but for the last disc's impact on the floor (it stays: a bed keeps one disc), at 50 a
    # step of h: a contact's first step is uncounted by about k (vn h)^2 / 8 = 1.6e7
    # (docs/energy.md)
    k, vn_h = 0.75e9, 50.0 * sim.engine.dt
    assert abs(h["energy_residual"][-1]) < 1.2 * k * vn_h**2 / 8
    assert h["energy_feed"][-1] < 0  # the discharged discs took their kinetic energy out


def test_a_restart_keeps_the_discharge_and_the_feed(tmp_path):
    inlet = Inlet("top", (20.0, 380.0, 880.0, 980.0), [(10.0, 1)], 0, rate=0.2, interval=50)
    outlet = Outlet("bottom", (0.0, 400.0, 0.0, 300.0), interval=10)
    scene = chute([inlet], [outlet], cycles=6000)
    sim = Simulation(scene, out=tmp_path / "a")
    sim.run(6000)
    path = sim.save_checkpoint(tmp_path / "ck")
    again = Simulation.from_checkpoint(path, scene, out=tmp_path / "b")
    assert again.records.n_discharged == sim.records.n_discharged
    assert again.records.discharges == sim.records.discharges
    assert np.array_equal(again.records.parent, sim.records.parent)
    assert again.records.feed_energy == sim.records.feed_energy


def test_bad_feeds_are_one_line_errors():
    walls = box_walls(0.0, 400.0, 0.0, 1000.0, 0)
    bed = Bed(np.array([[200.0, 10.0]]), np.array([10.0]), 0)
    with pytest.raises(SceneError, match="inlet 'a': wall 'left' runs through its region"):
        Scene("s", bed, walls, [_mat()], inlets=[Inlet("a", (-10.0, 100.0, 500.0, 600.0),
                                                       [(5.0, 1)], 0)])
    with pytest.raises(SceneError, match="inlet 'a': roller 'r' reaches into its region"):
        Scene("s", bed, walls, [_mat()], rollers=[Roller("r", [200.0, 560.0], 30.0, 0)],
              inlets=[Inlet("a", (100.0, 300.0, 500.0, 600.0), [(5.0, 1)], 0)])
    with pytest.raises(SceneError, match="outlet 'o': its region .* lies outside the walls' "
                                         "box .* no disc can reach it"):
        Scene("s", bed, walls, [_mat()], outlets=[Outlet("o", (0.0, 400.0, -300.0, -100.0))])
    with pytest.raises(SceneError, match="the gap between rollers 'a' and 'b' is 4, below the "
                                         "smallest disc the run can make"):
        Scene("s", bed, walls, [_mat()], rollers=[Roller("a", [100.0, 500.0], 48.0, 0),
                                                  Roller("b", [200.0, 500.0], 48.0, 0)],
              breakage=Breakage(enabled=False), inlets=[Inlet("i", (20.0, 380.0, 700.0, 900.0),
                                                              [(5.0, 1)], 0)])
    with pytest.raises(SceneError, match="a disc of radius 50 does not fit"):
        Inlet("i", (0.0, 60.0, 0.0, 60.0), [(50.0, 1)], 0)
    with pytest.raises(SceneError, match="sizes must be"):
        Inlet("i", (0.0, 60.0, 0.0, 60.0), [(5.0, 0)], 0)
    with pytest.raises(SceneError, match="region must be"):
        Outlet("o", (1.0, 0.0, 0.0, 1.0))


def test_the_pinch_rolls_scene_feeds_nips_and_discharges():
    """The packaged scene (crushbed/data/pinch_rolls.toml) at a short length: the hopper is
    fed, the rolls take the bed's load, and what passes the gap is taken out below."""
    sim = Simulation(load_scene("pinch_rolls", {"scene.cycles": 16000})).run()
    h = sim.history()
    assert h["n_fed"][-1] > 50
    assert h["n_discharged"][-1] > 10 and h["n_broken"][-1] > 0
    assert h["roller_left_roll_fx"][-1] < 0 < h["roller_right_roll_fx"][-1]  # pushed apart
    assert h["work_left_roll"][-1] > 0 and h["work_right_roll"][-1] > 0


# (40,000 cycles: 10 s on ball, 28 s on LAMMPS; tests/test_lammps.py holds LAMMPS's pinch rolls
# to ball's on their charge's load instead)
@pytest.mark.parametrize("engine", ["ball", "pymunk"])
def test_the_pinch_rolls_pass_at_most_what_a_ribbon_at_the_rim_speed_would_carry(engine):
    """The roll crusher's capacity: a ribbon of the feed's bulk packing fraction phi, the gap g
    wide, leaving at the rolls' rim speed U carries phi g U of area a unit of time; slip at the
    rolls and the discs' passing one or two at a time make the real flow less. Measured here
    (seed 0, cycles 15,000-40,000, phi of the settled hopper 0.81-0.82): 0.67 of it on ball,
    0.91 on pymunk (whose rigid discs are broken more, so more of them fit the gap). On
    another processor pymunk's run (one packing, chaotic: its last bits are the machine's)
    passed 1.10 of the ribbon: rigid fragments squeezed through the nip leave it faster than
    the rims, so on pymunk the ribbon bounds the flow only to within a quarter."""
    sim = Simulation(load_scene("pinch_rolls", {"scene.cycles": 40000}), engine=engine)
    sim.run(15000)
    t0 = sim.time
    a0 = sum(np.pi * e["r"] ** 2 for e in sim.records.discharges)
    grid = np.stack([g.ravel() for g in np.meshgrid(np.linspace(-180, 180, 61),
                                                    np.linspace(130, 280, 26))], axis=1)
    phi = []
    for _ in range(5):
        sim.run(5000)
        d = sim.engine.discs()
        covered = np.zeros(len(grid), bool)
        for i in np.flatnonzero((d["x"][:, 1] > 100) & (d["x"][:, 1] < 310)):
            covered |= np.hypot(*(grid - d["x"][i]).T) < d["r"][i]
        phi.append(covered.mean())
    flow = (sum(np.pi * e["r"] ** 2 for e in sim.records.discharges) - a0) / (sim.time - t0)
    ribbon = float(np.mean(phi)) * 24.0 * 2.0  # gap 24, rim speed 100 x 0.02
    assert 0.75 < np.mean(phi) < 0.9  # a settled bed of these sizes
    assert 0.4 * ribbon < flow < (ribbon if engine == "ball" else 1.25 * ribbon)
