"""Stability maps (crushbed.analysis.stability): the failures each engine has, and that the
run's own detectors name them. The full maps are docs/figures/stability_*.png
(docs/stability.md)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from conftest import make_scene, material

from crushbed.analysis import stability as st
from crushbed.cli import stability as stability_cli
from crushbed.errors import SceneError, SimulationError
from crushbed.scenes.generate import box_walls
from crushbed.sim.simulation import Simulation

SPEC = st.BedSpec()


@pytest.fixture(scope="module")
def bed_two_sizes():
    """The map's bed with small discs of a quarter of the large ones' mass, consolidated."""
    return st.consolidated_bed(SPEC, 0.25)


@pytest.fixture(scope="module")
def bed_one_size():
    """The map's bed of one size (a near-hexagonal jammed packing), consolidated."""
    return st.consolidated_bed(SPEC, 1.0)


def test_consolidated_bed_is_jammed_at_rest_without_overlaps(bed_two_sizes):
    x, r, box = bed_two_sizes
    x0, x1, y0, y1 = box
    assert np.pi * np.sum(r**2) / ((x1 - x0) * (y1 - y0)) > 0.7  # placed at 0.45
    d = np.hypot(*(x[:, None, :] - x[None, :, :]).transpose(2, 0, 1))
    np.fill_diagonal(d, np.inf)
    overlap = (r[:, None] + r[None, :] - d) / np.minimum(r[:, None], r[None, :])
    assert overlap.max() < 1e-3
    assert np.all((x[:, 1] - r > y0 - 1e-3 * r) & (x[:, 1] + r < y1 + 1e-3 * r))


def test_ball_above_its_stable_step_is_stopped_by_a_named_detector(bed_two_sizes):
    """f sqrt(stiffness) = 12.6, 2.5 times the build-time limit (f_eff = 5: one disc on one
    spring, omega h < 2, which the implicit dashpots do not lower): the run's detectors stop it
    within the first 100 cycles and name the disc or the overlap; the same bed at the FRAC rule
    runs its 3000 cycles, loaded, with no detector firing and nothing flipping sign."""
    bad = st.run_cell(st.Cell("ball", "kinematic", 4.0, 10.0, 0.25, 0.5), bed_two_sizes, SPEC,
                      3000, 2.0)
    assert bad["outcome"] in ("overlap", "escape", "energy", "wall_force"), bad["message"]
    assert bad["stopped_at"] != "" and bad["stopped_at"] < 500
    assert "NaN" not in bad["message"]
    assert bad["refused_at_build"] and bad["dt_over_critical"] > 2.5
    good = st.run_cell(st.Cell("ball", "kinematic", 1.0, 1.0, 0.25, 0.5), bed_two_sizes, SPEC,
                       3000, 2.0)
    assert good["outcome"] == "physical", good["message"]
    assert not good["refused_at_build"]
    assert good["peak_top_force"] > 1e8  # the wall loaded the bed
    assert good["max_overlap"] < 0.1
    assert good["flipping_speed"] == 0.0


def test_refused_at_build_is_what_the_ball_engines_check_does(bed_two_sizes):
    x, r, box = bed_two_sizes
    m_min = np.pi * r.min() ** 2 * st.DENSITY
    for f, s in ((4.0, 10.0), (1.0, 1.0)):
        row = st.run_cell(st.Cell("ball", "kinematic", f, s, 0.25, 0.5), bed_two_sizes, SPEC,
                          100, 2.0)
        scene = st._scene(x, r, box, kn=s * st.K0, friction=SPEC.friction,
                          dt=f * st.frac_step(m_min, st.K0, st.FRAC), loading=[],
                          velocity_cap=0.0)
        try:
            Simulation(scene)
            refused = False
        except SceneError:
            refused = True
        assert refused == row["refused_at_build"]


def test_pymunk_kinematic_wall_in_a_jammed_bed_is_flagged_spring_platen_is_not(bed_one_size):
    cell = dict(f=1.0, stiffness=10.0, mass_ratio=1.0, wall_speed=0.5)
    kin = st.run_cell(st.Cell("pymunk", "kinematic", **cell), bed_one_size, SPEC, 1000, 2.0)
    spring = st.run_cell(st.Cell("pymunk", "spring", **cell), bed_one_size, SPEC, 1000, 2.0)
    assert kin["outcome"] == "flagged", kin["message"]
    assert 0 < kin["flagged_at"] <= 400
    assert spring["outcome"] == "physical", spring["message"]
    assert spring["flagged_at"] == ""
    # the flag is right: the solver drove the rigid bed far past what the load cell measures
    # (7.5x on the bed the ball engine consolidates with its implicit dashpots, 10x before)
    assert kin["peak_top_force"] > 5 * spring["peak_top_force"] > 0


def _fired_disc(cap: float):
    """A small disc (radius 1) fired at 2000 length/time at the right wall of a 100 x 100 box,
    49 from it: the first step (20 long) does not reach the wall, the third crosses it. The
    contact is soft enough (1e4) for the ball engine to take dt = 0.01 as stable. The build
    refuses a disc this fast (check_scales); the engines' detectors are what is tested here."""
    return make_scene([[50.0, 50.0]], [1.0], v=[[2000.0, 0.0]],
                      walls=box_walls(0.0, 100.0, 0.0, 100.0, material=0),
                      materials=[material(kn=1e4)], dt=0.01, vcap=cap, top_wall="top",
                      check_scales=False)


def test_fast_small_disc_tunnels_through_a_wall_and_is_named_escape(engine):
    sim = Simulation(_fired_disc(cap=0.0), engine=engine)
    with pytest.raises(SimulationError) as err:
        sim.run(200)
    assert err.value.kind == "escape"
    assert "wall 'right'" in str(err.value)


def test_velocity_cap_keeps_the_fast_disc_in_the_box(engine):
    sim = Simulation(_fired_disc(cap=5.0), engine=engine)
    sim.run(1500)  # at 5 length/time it reaches the wall and comes back
    d = sim.engine.discs()
    assert 1.0 <= d["x"][0, 0] <= 99.0
    assert np.all(np.abs(d["v"]) <= 5.0 + 1e-9)
    assert d["v"][0, 0] < 0  # it bounced


def test_spin_limit_of_a_disc_with_stuck_contacts_and_explicit_dashpots():
    """The known fact, sharpened, for BALL's explicit dashpots (engine option
    implicit_dashpots = false): a disc held by n contacts that do not slip has a spin mode of
    omega^2 = n k / m damped at zeta sqrt(2 n); its limit (rotation_limit) is below the FRAC
    rule (f = 1) from n = 4 on, and the engine follows it. (The implicit dashpots, the
    default: tests/test_damping.py.)"""
    for n in (4, 6):
        f_crit = st.rotation_limit(n, implicit=False)
        assert st.caged_disc_growth(n, 0.95 * f_crit, implicit=False) < 1.0
        assert st.caged_disc_growth(n, 1.05 * f_crit, implicit=False) > 1.0
    assert st.rotation_limit(6, implicit=False) == pytest.approx(0.547, abs=1e-3)
    assert st.rotation_limit(3, implicit=False) > 1.0 > st.rotation_limit(4, implicit=False)
    # with slip the growth stops: at the FRAC rule a frictional caged disc chatters (its spin
    # flips sign every step), bounded, and no detector sees it
    growth = st.caged_disc_growth(6, 1.0, cohesion=0.0, implicit=False)
    assert 10.0 < growth < 1e5
    eng = st.caged_disc(6, 1.0, cohesion=0.0, implicit=False)
    eng.step(800)
    assert st.chatter_speed(eng) > 0.1
    eng = st.caged_disc(6, 0.4, cohesion=0.0, implicit=False)
    eng.step(800)
    assert st.chatter_speed(eng) == 0.0


def test_smoke_grid_runs_and_names_every_outcome(tmp_path):
    assert stability_cli.main(["--smoke", "--out", str(tmp_path), "--processes", "2"]) == 0
    for engine in ("ball", "pymunk"):
        rows = st.read_csv(tmp_path / f"stability_{engine}.csv")
        n_modes = len(st.DEFAULT_MODES[engine])
        assert len(rows) == n_modes * math.prod(len(v) for v in st.SMOKE_AXES.values())
        assert {r["outcome"] for r in rows} <= set(st.OUTCOMES)
        assert (tmp_path / f"stability_{engine}.png").stat().st_size > 10_000
        for r in rows:
            if r["outcome"] in ("physical", "flagged", "chatter"):
                assert r["stopped_at"] == ""
            else:
                assert isinstance(r["stopped_at"], int) and r["message"]
    ball = st.read_csv(tmp_path / "stability_ball.csv")
    # f = 4 (FRAC 0.8) is under the build-time limit of the implicit dashpots (f = 5: one disc
    # on one spring) but above the undamped limit of the beds' modes with several contacts:
    # no detector stops it (BALL's explicit dashpots were stopped there), and discs chatter
    assert not any(r["refused_at_build"] for r in ball)
    assert any(r["outcome"] == "chatter" for r in ball if r["f"] == 4.0)
    assert all(r["outcome"] == "physical" for r in ball if r["f"] == 1.0)
