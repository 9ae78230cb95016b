"""The every-criterion study (crushbed.studies.all_criteria): the calibration rule on hand-made
numbers, one packing at full size on the ball engine, and the command line at smoke size."""

from __future__ import annotations

import math

import numpy as np
import pytest

from crushbed.cli import study as study_cli
from crushbed.studies import all_criteria as ac
from crushbed.studies import common


# --------------------------------------------------------------- the calibration rule
def test_matched_strength_is_reached_by_the_same_share():
    values = np.arange(1.0, 11.0)  # ten discs, values 1..10
    s = ac.matched_strength(values, 0.3)
    assert s == 8.0  # discs 8, 9 and 10 reach it
    assert np.mean(values >= s) == pytest.approx(0.3)
    # discs that cannot fail (-inf, e.g. hydrostatic under contact_force) count, never reach
    v = np.array([5.0, -np.inf, 3.0, 9.0])
    assert ac.matched_strength(v, 0.5) == 5.0
    with pytest.raises(ValueError):
        ac.matched_strength(values, 0.01)  # 0.1 disc: nothing to match
    with pytest.raises(ValueError):
        ac.matched_strength(np.array([1.0, -np.inf, -np.inf, -np.inf]), 0.5)


def test_calibrate_values_matches_every_criterion_to_the_share_of_max_normal():
    # four discs; two reach max_normal 3.0e7, so q = 1/2
    vals = {
        "d": np.array([30.0, 30.0, 60.0, 15.0]),
        "max_normal": np.array([1e7, 3e7, 4e7, 2e7]),
        "max_shear": np.array([5e7, 1e7, 1e7, 1e7]),
        "hertz": np.array([4e8, 1e8, 2e8, 3e8]),
        "contact_force": np.array([2e9, -np.inf, 1e9, 3e9]),
    }
    cal = ac.calibrate_values(vals)
    assert cal.q == 0.5 and cal.q_shear == 0.25 and cal.n_discs == 4
    s = cal.strengths
    assert s["max_normal"] == s["max_shear"] == 3.0e7  # the thesis's strength, kept
    assert s["hertz"] == 3e8
    assert s["contact_force"] == 2e9
    for name in ("hertz", "contact_force"):
        assert np.mean(vals[name] >= s[name]) == cal.q
    # Weibull: disc i fails when value_i >= sigma_0 (d_i / 30)^(-3/5)
    f = ac.size_factor(vals["d"], 30.0, 5.0)
    assert f[0] == 1.0 and f[2] < 1.0 < f[3]
    assert np.mean(vals["max_normal"] >= s["weibull"] * f) == cal.q
    # random Weibull: the expected share of failing discs is q
    assert ac.random_weibull_share(vals["max_normal"], vals["d"], s["weibull_random"], 30.0,
                                   5.0) == pytest.approx(cal.q, abs=1e-9)
    # no disc reaching 3.0e7: nothing to calibrate on
    with pytest.raises(ValueError):
        ac.calibrate_values({**vals, "max_normal": vals["max_normal"] * 0.1})


def test_random_weibull_share_of_a_disc_at_its_median_strength_is_one_half():
    share = ac.random_weibull_share(np.array([2.0]), np.array([30.0]), 2.0, 30.0, 5.0)
    assert share == pytest.approx(0.5)


def test_fragment_fit_reads_the_dimension_of_a_power_law():
    # fragments of a 2-D fractal grading: N(>= d) ~ d^-D, D = 1.5, at diameters 2 .. 16
    dims = 1.5
    sizes = 2.0 * 2.0 ** (np.arange(10) / 3.0)
    counts = np.round(4000 * sizes ** -dims).astype(int)
    n_at = counts - np.r_[counts[1:], 0]
    r = np.repeat(sizes / 2.0, n_at)
    fit = ac.fragment_fit(r, np.ones(len(r)))
    assert fit["D"] == pytest.approx(dims, abs=0.02)
    assert fit["r2"] > 0.999 and fit["power_law"]
    assert fit["n_sizes"] == 7  # 2 .. 10.1: the sizes up to FIT_MAX (10)
    # the same discs as originals (generation 0) are no fragments
    assert math.isnan(ac.fragment_fit(r, np.zeros(len(r)))["D"])
    # one generation of breaks of the standard grading: fragments of two sizes, no power law
    frag = np.repeat([10.0, 7.5, 5.0, 3.33], [2, 10, 20, 10])
    assert not ac.fragment_fit(frag, np.ones(len(frag)))["power_law"]


# --------------------------------------------------------------- one packing, full size
@pytest.fixture(scope="module")
def one_seed():
    return ac.task((0, "ball", common.FULL, None))


def test_every_calibrated_criterion_breaks_and_area_is_conserved(one_seed):
    cal = one_seed["calibration"]
    assert 0 < cal.q < 0.1
    assert set(one_seed["branches"]) == set(ac.NAMES)
    for name, b in one_seed["branches"].items():
        assert b.ok, (name, b.status)
        assert b.last.cycle == common.FULL.end
        assert len(b.events) >= 1, f"{name} broke nothing by 23K"
        # every break was a disc whose criterion value reached its strength
        assert all(e["value"] >= e["strength"] for e in b.events)
        # disc area + area lost to fines is the bed's area at every sample (SPEC 7)
        h = b.history
        total = h["disc_area"] + h["fines_area"]
        np.testing.assert_allclose(total, total[0], rtol=1e-12)
        broken = [e["r"] for e in b.events]
        np.testing.assert_allclose(h["fines_area"][-1], np.pi * np.sum(np.square(broken))
                                   * 5.0 / 18.0, rtol=1e-12)


def test_branches_carry_their_own_strengths_not_the_checkpoints(one_seed):
    cal = one_seed["calibration"]
    for name in ("hertz", "contact_force"):
        s = one_seed["branches"][name].last
        np.testing.assert_allclose(s.strength, cal.strengths[name])
    w = one_seed["branches"]["weibull"].last
    expected = cal.strengths["weibull"] * ac.size_factor(2.0 * w.r, 30.0, 5.0)
    np.testing.assert_allclose(w.strength, expected, rtol=1e-12)
    rnd = one_seed["branches"]["weibull_random"].last
    assert not np.allclose(rnd.strength, cal.strengths["weibull_random"]
                           * ac.size_factor(2.0 * rnd.r, 30.0, 5.0))


def test_findings_and_per_seed_of_one_packing(one_seed):
    rows = ac.findings([one_seed], common.FULL)
    assert rows[0].verdict.startswith("yes")  # every criterion broke something
    table = common.table(rows, 1, "ball")
    assert "de Bono & McDowell" in table and "contact force" in table
    per = ac.per_seed([one_seed], common.FULL)
    assert [r["branch"] for r in per] == list(ac.NAMES)
    assert all(r["area_error"] < 1e-12 for r in per)


# --------------------------------------------------------------- the command line
def test_main_smoke_writes_table_and_figures(tmp_path, capsys):
    out = tmp_path / "study"
    assert study_cli.main(["all_criteria", "--smoke", "--seeds", "1", "--workers", "1",
                           "--out", str(out)]) == 0
    table = (out / "table.md").read_text()
    assert ac.TITLE in table
    assert "calibrated strengths" in table and "contact_force F_mat" in table
    assert (out / "per_seed.csv").read_text().count("\n") == 1 + len(ac.NAMES)
    for name in ("fig_criteria_fragment_sizes.png", "fig_criteria_beds.png"):
        assert (out / name).stat().st_size > 10_000
    assert "calibrated strengths" in capsys.readouterr().out
