"""The engine cross-check: its statistics, and the agreement each engine reaches (stated).

The full sweep is `crushbed compare standard --seeds 3` (docs/compare.md); here it runs at smoke
size: one seed, the standard 23,000 cycles, four configurations.
"""

from __future__ import annotations

import numpy as np
import pytest

from crushbed.analysis.compare import (
    METRICS,
    Config,
    RunResult,
    compare,
    ks_distance,
    metrics,
    pareto,
    seeds_status,
    write_outputs,
)
from crushbed.cli.compare import main


def test_ks_distance():
    a = np.array([1.0, 2.0, 3.0, 4.0])
    assert ks_distance(a, a) == 0.0
    assert ks_distance(a, a + 10.0) == 1.0
    # ECDFs of {1,2,3,4} and {3,4,5,6} differ by at most 2/4
    assert ks_distance(a, a + 2.0) == pytest.approx(0.5)


def test_pareto_front():
    pts = [(1.0, 5.0), (2.0, 1.0), (3.0, 2.0), (0.5, 9.0), (2.0, 3.0), (np.nan, 0.1)]
    assert pareto(pts) == [0, 1, 3]


def _run(force_scale=1.0, first=60.0, seed=0):
    disp = np.linspace(0, 100, 201)
    force = 1e7 * np.exp(disp / 10.0) * force_scale
    n = np.where(disp >= first, 100 + (disp - first) // 5 * 3, 100).astype(float)
    return RunResult("x", seed, "completed", disp, force, n, first, 0.5, 4,
                     np.array([0.5, 1.0, 1.5]), 1.0, 10.0, 100)


def _ran(seed, stopped_by="", cycles=23000):
    r = _run(seed=seed)
    r.status, r.stopped_by, r.cycles = ("stopped" if stopped_by else "completed"), stopped_by, \
        cycles
    return r


def test_a_configuration_status_is_one_statement():
    """Seeds that all completed, some that stopped, all that stopped: one statement each, never
    'completed; failed ...' (which reads as both at once)."""
    assert seeds_status([_ran(0), _ran(1), _ran(2)]) == "completed on every seed"
    assert seeds_status([_ran(4)]) == "completed (seed 4)"
    some = seeds_status([_ran(0), _ran(1, "wall_force", 19500), _ran(2)])
    assert some == ("completed on 2 of 3 seeds, whose metrics these are; stopped by a "
                    "detector: seed 1 at cycle 19500 (wall_force)")
    none = seeds_status([_ran(0, "escape", 21530), _ran(1, "nan", 300)])
    assert none == ("stopped on every seed by a detector: seed 0 at cycle 21530 (escape), "
                    "seed 1 at cycle 300 (nan); no metrics")
    # the metrics are the completed seeds' only
    ref = [_run(), _run(seed=1)]
    stopped = _ran(1, "wall_force", 19500)
    stopped.force = stopped.force * 10.0
    assert metrics([_ran(0), stopped], ref)["force"] == pytest.approx(0.0, abs=1e-12)


def test_an_exact_zero_error_is_marked_on_the_axis_floor(tmp_path):
    """An error of 0 has no place on a log axis: its point sits on the floor, a decade below
    the smallest error measured, whose tick says '0 (exact)'."""
    from crushbed.analysis.compare import _chart

    def row(name, cost, err):
        return {"config": name, "engine": "ball", "loading": "spring", "failed": 0,
                "status": "completed (seed 0)", "seconds_per_sim_second": cost,
                "seconds_per_cycle": cost / 100.0, **{m: err for m in METRICS}}

    rows = [row("exact", 2e-3, 0.0), row("close", 3e-3, 0.02), row("far", 4e-3, 0.3)]
    fig = _chart(rows, "near_walls", "difference", [0], {"ball": "b", "pymunk": "r"},
                 {"kinematic": "s", "spring": "o"})
    ax = fig.axes[0]
    fig.canvas.draw()
    ticks = {t.get_text(): t.get_position()[1] for t in ax.get_yticklabels() if t.get_text()}
    assert ticks["0 (exact)"] == pytest.approx(1e-3)
    assert ax.get_ylim()[0] < 1e-3
    texts = {t.get_text(): t for t in ax.texts}
    assert " 1  exact\n 2  close\n 3  far" in texts  # the key to the points' numbers
    boxes = [texts[n].get_window_extent() for n in ("1", "2", "3")]
    assert not any(a.overlaps(b) for i, a in enumerate(boxes) for b in boxes[i + 1:])
    written = write_outputs({"rows": rows, "convergence": [], "seeds": [0], "end_time": 1.0,
                             "snapshot_time": 1.0}, tmp_path)
    assert all(p.stat().st_size > 10000 for p in written if p.suffix == ".png")


def test_metrics_by_hand():
    ref = [_run(), _run(seed=1)]
    same = metrics([_run(), _run(seed=1)], ref)
    assert all(same[m] == pytest.approx(0.0, abs=1e-12) for m in METRICS)
    ten = metrics([_run(force_scale=10.0)], ref)
    assert ten["force"] == pytest.approx(1.0, rel=1e-9)  # one decade
    late = metrics([_run(first=66.0)], ref)
    assert late["first_break"] == pytest.approx(0.1)
    assert late["discs"] > 0


@pytest.fixture(scope="module")
def smoke():
    from crushbed.scenes.scene import load_scene
    from crushbed.sim.simulation import Simulation

    dt = Simulation(load_scene("standard")).engine.dt
    cfgs = [
        Config("ball FRAC 0.2 (kinematic)", {"scene.engine": "ball", "platen.mode": "kinematic"}),
        Config("ball FRAC 0.2 (spring)", {"scene.engine": "ball", "platen.mode": "spring"}),
        Config("pymunk (spring)", {"scene.engine": "pymunk", "platen.mode": "spring"}),
        Config("pymunk (kinematic)", {"scene.engine": "pymunk", "platen.mode": "kinematic"}),
    ]
    result = compare("standard", cfgs, seeds=[0], end_time=23000 * dt,
                     snapshot_time=20000 * dt, convergence_steps=(1, 2), log=lambda s: None)
    return {r["config"]: r for r in result["rows"]}, result


def test_agreement_each_engine_reaches(smoke):
    """Stated tolerances (measured at this smoke size; docs/compare.md gives the full sweep):
    ball at the thesis's step is within 0.05 decades of the 4-steps-per-cycle reference in
    force before the first break, in either loading mode (measured 0.017 and 0.013); pymunk
    through the spring platen is within 0.4 decades of the soft reference (measured 0.27: its
    rigid bed hands all of the driver's travel to the spring, so it loads up to 2x sooner);
    pymunk driving the jammed bed kinematically is further off than that (measured 0.51: the
    rigid solver's figure, docs/loading-modes.md)."""
    rows, _ = smoke
    assert rows["ball FRAC 0.2 (kinematic)"]["force"] < 0.05
    assert rows["ball FRAC 0.2 (spring)"]["force"] < 0.05
    assert rows["pymunk (spring)"]["force"] < 0.4
    assert rows["pymunk (kinematic)"]["force"] > rows["pymunk (spring)"]["force"] + 0.1
    # contact forces normalised by their mean: the same shape of distribution on the soft
    # engine at both steps (KS < 0.1, measured 0.03-0.07); pymunk's too (< 0.15, measured
    # 0.05-0.09)
    for name in rows:
        assert rows[name]["force_distribution"] < (0.15 if "pymunk" in name else 0.1), name


def test_breakage_agreement_each_engine_reaches(smoke):
    """Breaks, kinematic wall (seed 0's spring reference does not break before 23K, so the
    break metrics of the spring runs are undefined at this size; docs/compare.md's sweep has them):
    ball at the thesis's step breaks within a check of the reference (one check, 250 cycles, is
    1.1 % of the travel at 22K: first-break error < 2.5 %, measured 0 with the implicit
    dashpots and relaxed fragments, one seed of a chaotic bed: docs/stability.md), with the
    disc count within 5 % (measured 4.2 %) and the share of breaks near walls within one
    break's worth (8-9 breaks at this size, so one break is 0.11-0.125 of the share: within
    0.15, measured 0.11); pymunk breaks over 5 % of the travel earlier and over-breaks by more
    than 50 %."""
    rows, _ = smoke
    ball, pm = rows["ball FRAC 0.2 (kinematic)"], rows["pymunk (kinematic)"]
    assert ball["first_break"] < 0.025 and ball["discs"] < 0.05 and ball["near_walls"] < 0.15
    assert pm["first_break"] > 0.05 and pm["discs"] > 0.5


def test_cost_is_measured_for_every_configuration(smoke):
    rows, result = smoke
    for r in rows.values():
        assert r["seconds_per_sim_second"] > 0 and r["failed"] == 0
    # (how the costs compare is measured in benchmarks/, never asserted: machines are noisy)
    assert {c["loading"] for c in result["convergence"]} == {"kinematic", "spring"}


def test_command_writes_charts(tmp_path):
    assert main(["--smoke", "--out", str(tmp_path)]) == 0
    for m in METRICS:
        assert (tmp_path / f"compare_{m}.png").stat().st_size > 10000
    assert (tmp_path / "compare.csv").read_text().count("\n") == 3
