"""The measures the Chapter 5 studies read (crushbed.analysis.measures), on hand-worked cases."""

from __future__ import annotations

import numpy as np
import pytest

from crushbed.analysis import measures
from crushbed.physics.contacts import Contacts


def test_force_drops_from_peak_to_next_trough():
    f = np.array([1.0, 2.0, 4.0, 2.0, 2.0, 1.0, 3.0, 6.0, 3.0])
    # 4 -> 1 (flat samples continue the fall) and 6 -> 3
    np.testing.assert_allclose(measures.force_drops(f), [0.75, 0.5])
    np.testing.assert_allclose(measures.force_drops(f, floor=5.0), [0.5])
    assert len(measures.force_drops(np.arange(5.0))) == 0


def test_spikes_are_narrow_and_tall():
    flat = np.full(20, 1e9)
    spiky = flat.copy()
    spiky[5] = 5e9          # one sample
    spiky[11:13] = 3e9      # two samples
    spiky[16] = 1.5e9       # not tall enough
    assert measures.spikes(flat) == 0
    assert measures.spikes(spiky) == 2
    wide = flat.copy()
    wide[5:10] = 5e9        # a plateau, not a spike
    assert measures.spikes(wide) == 0


def test_load_cycle_and_value_at():
    c = np.array([0, 100, 200, 300])
    f = np.array([1e7, 5e8, 2e9, 1e9])
    assert measures.load_cycle(c, f, 1e9) == 200
    assert np.isnan(measures.load_cycle(c, f, 1e10))
    assert measures.value_at(c, f, 300) == 1e9
    assert np.isnan(measures.value_at(c, f, 400))


def _disc(beta, fn, fs=None):
    fs = np.zeros(len(beta)) if fs is None else fs
    return Contacts.from_table(beta, fn, fs, radius=1.0)


def test_opposedness_one_line_against_spread():
    assert measures.opposedness(_disc([90.0, -90.0], [1.0, 1.0]))[0] == pytest.approx(1.0)
    even = _disc([0.0, 90.0, 180.0, -90.0], [1.0, 1.0, 1.0, 1.0])
    assert measures.opposedness(even)[0] == pytest.approx(0.0, abs=1e-12)
    # Table 5.1's disc C (two opposed regions) is more opposed than disc B
    c = _disc([173.1, 8.4, 100.6, -49.5], [76.3, 44.4, 37.5, 62.6])
    assert 0.0 < measures.opposedness(c)[0] < 1.0


def test_out_of_balance_of_a_squeezed_disc_is_zero():
    pair = _disc([90.0, -90.0], [2e7, 2e7])
    assert measures.out_of_balance(pair)[0] == pytest.approx(0.0, abs=1e-12)
    lop = _disc([90.0, -90.0], [2e7, 1e7])       # net 1e7 on a mean contact force 1.5e7
    assert measures.out_of_balance(lop)[0] == pytest.approx(1e7 / 1.5e7)


def test_strong_network_shares():
    # 4 wall contacts on 4 discs: forces 1, 1, 1, 5 -> mean 2, one strong contact with 5/8
    c = Contacts(np.arange(4), np.full(4, -1), np.array([1.0, 1.0, 1.0, 5.0]), np.zeros(4),
                 np.zeros(4), np.zeros((4, 2)), np.zeros(4), 5)
    s = measures.strong_network(c)
    assert s["strong_fraction"] == pytest.approx(0.25)
    assert s["strong_share"] == pytest.approx(5 / 8)
    assert s["top10_share"] == pytest.approx(5 / 8)   # 10 % of 4 contacts rounds to 1
    assert s["idle_discs"] == pytest.approx(1 / 5)     # disc 4 has no contact at all


def test_load_persistence():
    ids = np.arange(20)
    load = np.arange(20.0)
    same = measures.load_persistence(ids, load, ids, load)
    assert same == {"kept": 1.0, "correlation": pytest.approx(1.0)}
    swapped = measures.load_persistence(ids, load, ids, load[::-1])
    assert swapped["kept"] == 0.0
    assert swapped["correlation"] == pytest.approx(-1.0)


def test_wall_gaps_and_break_positions():
    walls = [(np.array([0.0, 0.0]), np.array([10.0, 0.0])),
             (np.array([10.0, 10.0]), np.array([0.0, 10.0]))]
    g = measures.wall_gaps(np.array([[5.0, 1.0], [5.0, 5.0]]), np.array([1.0, 2.0]), walls)
    np.testing.assert_allclose(g, [0.0, 1.5])
    # the top wall came down to y = 6 by cycle 100: a disc at y = 5, r = 1 then touches it
    h = {"cycle": np.array([0, 100]), "top_wall_y": np.array([10.0, 6.0])}
    ev = [{"cycle": 100, "x": 5.0, "y": 5.0, "r": 1.0}]
    np.testing.assert_allclose(measures.break_positions(ev, h, walls, top=1), [0.0])


def test_size_distribution_and_fractal_dimension():
    d, frac = measures.size_distribution(np.array([1.0, 1.0, 2.0]))
    np.testing.assert_allclose(d, [2.0, 2.0, 4.0])
    np.testing.assert_allclose(frac, [4 / 24, 8 / 24, 1.0])
    # N(>= d) = d^-2 exactly: sizes 1, 1/2, 1/4 with counts 1, 3, 12
    r = np.repeat([0.5, 0.25, 0.125], [1, 3, 12])
    assert measures.fractal_dimension(r) == pytest.approx(2.0)
    assert np.isnan(measures.fractal_dimension(np.array([1.0, 2.0])))


def test_hump_correlation_sees_shared_humps_only():
    rng = np.random.default_rng(1)
    t = np.arange(200)
    rise = 1e9 * (1 + t / 50)
    humps = np.exp(0.3 * np.sin(t / 6.0))
    a = rise * humps * np.exp(0.02 * rng.standard_normal(200))
    b = rise * humps * np.exp(0.02 * rng.standard_normal(200))
    c = rise * np.exp(0.3 * np.sin(t / 6.0 + 2.0))
    assert measures.hump_correlation([a, b])[0] > 0.9
    assert measures.hump_correlation([a, c])[0] < 0.0
