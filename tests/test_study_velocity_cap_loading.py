"""Thesis 5.8.1-5.8.3 studies: the velocity cap, the speed of loading and the breakage interval.

The physics tests run one packing at full size on the ball engine from one consolidated bed
(shared by the module); the smoke tests run each study's command line end to end.
"""

from __future__ import annotations

import numpy as np
import pytest

from crushbed.analysis import measures
from crushbed.cli import study as study_cli
from crushbed.studies import common, loading, velocity_cap
from crushbed.studies.common import FULL


@pytest.fixture(scope="module")
def consolidated(tmp_path_factory):
    """Seed 0 consolidated to 12K cycles (low friction, no breakage), ball engine."""
    ckpt, _ = common.consolidate(0, "ball", FULL, tmp_path_factory.mktemp("consolidated"))
    return ckpt


# --------------------------------------------------------------- velocity cap (5.8.3)
def test_peak_ratio_finds_narrow_impacts_that_100_cycle_samples_miss():
    """An impact on the wall lasts a few cycles: a per-cycle series shows every one, the
    100-cycle history (one step's value per row) almost none, which is why the study reads the
    force every cycle instead of relying on measures.spikes of the history."""
    rng = np.random.default_rng(1)
    cycles = np.arange(11_000)
    force = 1e9 * (1.0 + cycles / 11_000)  # a slowly rising curve
    starts = rng.choice(np.arange(60, 10_900, 150), size=20, replace=False)
    for s in starts:
        force[s:s + 6] *= 3.0  # 6-cycle impacts, three times the load
    assert measures.narrow_peaks(force) == 20
    assert measures.narrow_peaks(1e9 * (1.0 + cycles / 11_000)) == 0
    assert np.nanmax(measures.peak_ratio(force)) == pytest.approx(3.0, rel=0.01)
    assert measures.spikes(force[::100]) <= 3


def test_without_cap_discs_outrun_it_and_the_cap_holds(consolidated):
    cap, cap_trace = velocity_cap.run_traced(consolidated, 0, "ball", velocity_cap.BRANCHES[0],
                                             FULL.end)
    free, free_trace = velocity_cap.run_traced(consolidated, 0, "ball",
                                               velocity_cap.BRANCHES[1], FULL.end)
    assert cap.ok and free.ok and cap.events and free.events
    # without the cap, broken discs fly: far beyond 5 units/s
    assert free_trace["vmax"].max() > 2 * velocity_cap.CAP
    # with it, no component passes 5 after a step; only a fragment, given its parent's
    # v + w x r at the check that made it, may start above it
    checks = {e["cycle"] for e in cap.events}
    stepped = ~np.isin(cap_trace["cycle"], list(checks))
    assert cap_trace["vmax"][stepped].max() <= velocity_cap.CAP * (1 + 1e-12)
    # the cap only acts on a disc above 5: until the first one is, the two runs are the same
    fast = np.flatnonzero(free_trace["vmax"] > velocity_cap.CAP)
    first = fast[0]
    assert first > 0
    np.testing.assert_array_equal(cap_trace["top_force"][:first],
                                  free_trace["top_force"][:first])
    # the fastest disc's head-on impact v sqrt(m k*) is well below the loaded bed's force:
    # no single impact can make Fig. 5.17's off-scale peak in this model
    s = velocity_cap.trace_summary(free, free_trace, FULL)
    assert s["impact_over_force"] < 1.0


# --------------------------------------------------------------- loading (5.8.1, 5.8.2)
def test_fragment_ages_rebuild_the_check_that_made_each_fragment():
    events = [{"cycle": 1000, "disc_id": 7, "generation": 0},
              {"cycle": 1000, "disc_id": 9, "generation": 0},     # makes ids 104-107
              {"cycle": 1050, "disc_id": 105, "generation": 1},   # 50 cycles old
              {"cycle": 1500, "disc_id": 108, "generation": 1}]   # made at 1050
    ages = loading.fragment_ages(events, n0=100)
    np.testing.assert_array_equal(ages, [50.0, 450.0])


def test_slower_wall_is_closer_to_equilibrium_at_the_same_displacement(consolidated):
    runs = {}
    for v in (0.25, 0.5, 2.0):
        b = loading._by_name(loading.SPEED_BRANCHES[v])
        runs[v] = common.run_branch(consolidated, 0, "ball", b, loading.end_cycle(FULL, v),
                                    snapshots=loading.window(FULL, v))
    s = {v: loading.branch_summary(r, FULL, v) for v, r in runs.items()}
    # every speed ends at the same wall displacement
    ends = [r.history["top_wall_y"][-1] for r in runs.values()]
    assert max(ends) - min(ends) < 1e-6
    # the out-of-balance forces are a drag that grows with the wall speed ...
    assert s[2.0]["window_net_force"] > 2.0 * s[0.5]["window_net_force"]
    assert s[0.5]["window_net_force"] > s[0.25]["window_net_force"]
    # ... faster than the contact forces do: the ratio rises from 0.25 to 2 units/s
    assert s[2.0]["window_ratio"] > s[0.25]["window_ratio"]
    # thesis 5.8.1 at 0.5 units/s: out-of-balance ~1e5-1e6 against contact forces 1e7-1e8
    assert s[0.5]["window_ratio"] < 0.1
    assert 1e5 <= s[0.5]["window_net_force"] <= 1e7


def test_a_longer_breakage_interval_cannot_find_the_first_break_sooner(consolidated):
    """Until a disc breaks the runs are identical, and every check of the 1000-cycle run is
    also one of the 50-cycle run, so the 50-cycle run breaks first (or at the same check)."""
    res = {n: common.run_branch(consolidated, 0, "ball",
                                loading._by_name(loading.INTERVAL_BRANCHES[n]), FULL.end)
           for n in (50, 1000)}
    first = {n: min(e["cycle"] for e in r.events) for n, r in res.items()}
    assert first[50] <= first[1000]
    assert first[1000] % 1000 == 0 and first[50] % 50 == 0
    # a rarely tested bed breaks in bunches
    per_check = {n: np.unique([e["cycle"] for e in r.events], return_counts=True)[1].max()
                 for n, r in res.items()}
    assert per_check[1000] >= per_check[50]


def test_cycles_scale_with_the_wall_speed():
    assert loading.end_cycle(FULL, 0.25) == 34_000
    assert loading.end_cycle(FULL, 2.0) == 14_750
    assert loading.at_displacement(FULL, 1.0, 20_000) == 16_000
    assert loading.equivalent(FULL, 2.0, 14_000) == 20_000


# --------------------------------------------------------------- the command lines
@pytest.mark.parametrize("study", [velocity_cap, loading], ids=["velocity_cap", "loading"])
def test_study_main_writes_table_and_figures(study, tmp_path):
    name = study.__name__.rsplit(".", 1)[-1]
    assert study_cli.main([name, "--seeds", "1", "--smoke", "--workers", "1",
                           "--out", str(tmp_path)]) == 0
    table = (tmp_path / "table.md").read_text()
    assert study.TITLE in table and "| reproduced? |" in table
    rows = [line for line in table.splitlines() if line.startswith("|")]
    assert len(rows) >= 8  # head, rule, findings
    assert all(r.count("|") == rows[0].count("|") for r in rows)  # no stray "|" in a cell
    pngs = sorted(tmp_path.glob("*.png"))
    assert len(pngs) == 2 and all(p.stat().st_size > 10_000 for p in pngs)
    assert (tmp_path / "per_seed.csv").exists()
