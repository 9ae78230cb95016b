"""The thesis's Chapter 5 studies (crushbed.studies): one packing at full size where the
physics must show, the rest at smoke size through their command lines."""

from __future__ import annotations

import numpy as np
import pytest

from crushbed.cli import study as study_cli
from crushbed.studies import STUDIES, common, contact_configuration, friction, load


@pytest.fixture(scope="module")
def friction_seed0():
    return friction.task((0, "ball", common.FULL))


def test_high_friction_loads_sooner_and_breaks_more(friction_seed0):
    """Thesis 5.3: from one consolidated bed, friction 1.0 carries 1e9 thousands of cycles
    before friction 0.05 does, and breaks more discs by 23K (seed 0: 16.9K against 20.2K,
    30-odd breaks against 11)."""
    low = common.summary(friction_seed0["branches"]["low_normal"], common.FULL)
    high = common.summary(friction_seed0["branches"]["high_normal"], common.FULL)
    assert friction_seed0["branches"]["low_normal"].ok
    assert high["load_1e9"] < low["load_1e9"] - 1500
    assert high["n_breaks"] > low["n_breaks"]
    # both branches start from the same loose bed: the checkpoint carries only drag
    h = friction_seed0["branches"]["low_normal"].history
    assert h["top_force"][h["cycle"] == common.FULL.branch][0] < 1e8
    # the consolidated bed is the same for both: their histories agree up to the branch point
    hh = friction_seed0["branches"]["high_normal"].history
    k = np.searchsorted(h["cycle"], common.FULL.branch) + 1
    np.testing.assert_array_equal(h["top_force"][:k], hh["top_force"][:k])


def test_breaks_are_measured_against_the_last_bed(friction_seed0):
    b = friction_seed0["branches"]["low_normal"]
    s = common.summary(b, common.FULL)
    assert s["n_breaks"] == len(b.events) > 0
    assert 0.0 <= s["at_wall"] <= 1.0 and 0.0 < s["at_wall_discs"] < 1.0
    assert b.last.cycle == common.FULL.end


def test_table_5_1_as_printed_is_out_of_balance():
    """Disc B's four listed contacts leave a net force of more than half its largest one, so
    Table 5.1 (or its OCR) is missing contacts and cannot reproduce Fig. 5.14 by itself."""
    t = contact_configuration.thesis_table_check()
    assert t["B"]["net_over_max"] > 0.5
    assert t["C"]["net_over_max"] < 0.1


def test_auc():
    assert contact_configuration.auc([3, 4], [1, 2]) == 1.0
    assert contact_configuration.auc([1], [1]) == 0.5
    assert contact_configuration.auc([1, 4], [2, 3]) == 0.5
    assert np.isnan(contact_configuration.auc([], [1]))


@pytest.mark.parametrize("name", sorted(STUDIES))
def test_every_study_runs_at_smoke_size(name, tmp_path):
    study = load(name)
    assert study_cli.main([name, "--smoke", "--seeds", "2", "--workers", "1",
                           "--out", str(tmp_path)]) == 0
    table = (tmp_path / "table.md").read_text()
    assert table.startswith(f"### {study.TITLE}")
    assert table.count("\n|") >= 3  # header, rule, at least one finding
    assert (tmp_path / "per_seed.csv").read_text().count("\n") >= 3
    assert list(tmp_path.glob("*.png"))


def test_unknown_study_is_named():
    with pytest.raises(ValueError, match="unknown study 'fricton'.*friction"):
        load("fricton")


def test_spread_and_verdict_by_hand():
    assert common.spread([1.0, 2.0, 3.0]) == "2 ± 1 (1-3)"
    assert common.spread([20000.0, 21000.0, float("nan")], "cycles") == (
        "20.50K ± 0.71K (20.00-21.00K), 1 of 3 missing")
    assert common.spread([0.25, 0.75], "percent") == "50 % ± 35 % (25-75 %)"
    assert common.spread([1e9, 1e10], "force") == "3.2e+09 (1e+09-1e+10)"
    assert common.spread([float("nan")]) == "-"
    assert common.verdict(0.8) == "yes (80 % of seeds)"
    assert common.verdict(0.6, unit="pairs") == "partly (60 % of pairs)"
    assert common.verdict(0.5) == "no (50 % of seeds)"


def _fake(history, events, name="low_normal"):
    b = common.BranchResult(name, 0, "ball", history, events, {}, "completed", 0.0, 2,
                            "max_normal")
    return {"seed": 0, "engine": "ball", "branches": {name: b}}


def test_a_fall_follows_the_break_between_its_first_two_samples():
    """Thesis 5.7: a history row holds the force before its cycle's check, so a break at the
    check of 21,250 shows as a fall from the row at 21,200 to the row at 21,300."""
    from crushbed.studies import repeatability

    c = np.arange(20000, 27001, 100, dtype=float)
    f = np.full(len(c), 5e9) * (1 + (c - 20000) / 7000)   # a steady rise ...
    k = int(np.flatnonzero(c == 21200)[0])
    f[k + 1:] *= 0.5                                       # ... halved after 21,200
    h = {"cycle": c, "top_force": f}
    a = repeatability.analyse(_fake(h, [{"cycle": 21250}]), common.FULL)
    assert a["n_falls_10"] == 1 and a["falls_after_break"] == 1.0
    assert a["samples_after_break"] == pytest.approx(1 / (len(c) - 1))
    # the same fall with the break after it does not count as following it
    late = repeatability.analyse(_fake(h, [{"cycle": 21500}]), common.FULL)
    assert late["falls_after_break"] == 0.0


def test_a_branch_stopped_before_the_snapshots_is_reported_not_a_crash():
    from crushbed.studies import columns

    res = contact_configuration.task((0, "ball", common.SMOKE))
    res["branches"][contact_configuration.BRANCH.name].snapshots = {}
    for study in (contact_configuration, columns):
        a = study.analyse(res, common.SMOKE)
        assert all(np.isnan(v) for k, v in a.items() if k not in ("trio", "t1", "n_next"))
        assert study.findings([res], common.SMOKE)


def _rolling_friction_of(args) -> float:
    """A study task: the rolling friction of the scene it would run."""
    seed, engine, _ = args
    return common.scene(seed, engine).materials[0].rolling_friction


def test_a_study_runs_on_the_physics_it_is_given(tmp_path, capsys):
    """`crushbed study NAME --set KEY=VALUE`: every scene of every task takes the overrides
    (under the study's own), the table says so and how to reproduce it, and a bad key is one
    line before anything runs."""
    physics = {"materials.disc.rolling_friction": 0.1, "scene.rolling_model": "cdt"}
    inside = common.with_physics(lambda seed: common.scene(seed, "ball", {"scene.cycles": 7}),
                                 physics, 3)
    assert inside.materials[0].rolling_friction == 0.1 and inside.rolling_model == "cdt"
    assert inside.seed == 3 and inside.cycles == 7
    assert common.scene(3, "ball").materials[0].rolling_friction == 0.0  # only inside
    # and in the ensemble's worker processes
    assert common.run_study(_rolling_friction_of, [0, 1], "ball", common.SMOKE, workers=2,
                            physics=physics) == [0.1, 0.1]
    sets = [a for k, v in physics.items() for a in ("--set", f"{k}={v}")]
    assert study_cli.main(["friction", "--smoke", "--seeds", "2", "--workers", "2",
                           "--no-figures", "--out", str(tmp_path), *sets]) == 0
    table = (tmp_path / "table.md").read_text()
    assert "every scene with materials.disc.rolling_friction=0.1, scene.rolling_model=cdt" in table
    assert "--set materials.disc.rolling_friction=0.1 --set scene.rolling_model=cdt" in table
    capsys.readouterr()
    assert study_cli.main(["friction", "--smoke", "--set", "materials.disc.rolling=1"]) == 2
    err = capsys.readouterr().err.strip()
    assert "materials.disc.rolling" in err and "\n" not in err
