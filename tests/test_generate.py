"""Random sequential placement (BALL's AUTO), boxes and scaled beds."""

import math

import numpy as np
import pytest

from crushbed.errors import SceneError
from crushbed.physics.contacts import overlapping_pairs
from crushbed.scenes.generate import (
    STANDARD_REGION,
    STANDARD_SIZES,
    box_walls,
    place_discs,
    scaled_box,
    scaled_region,
    scaled_standard_sizes,
)


def sweep_overlaps(x, r, tol=1e-9):
    """Overlapping pairs by sort-and-sweep along x: independent of the grid in generate.py."""
    order = np.argsort(x[:, 0] - r)
    left = x[order, 0] - r[order]
    pairs = []
    for a, i in enumerate(order):
        stop = np.searchsorted(left, x[i, 0] + r[i], side="right")
        js = order[a + 1 : stop]
        d = np.hypot(*(x[js] - x[i]).T)
        bad = r[i] + r[js] - d > tol * np.minimum(r[i], r[js])
        pairs += [tuple(sorted((int(i), int(j)))) for j in js[bad]]
    return sorted(pairs)


def inside(x, r, region):
    x0, x1, y0, y1 = region
    return bool(
        np.all(x[:, 0] - r >= x0)
        and np.all(x[:, 0] + r <= x1)
        and np.all(x[:, 1] - r >= y0)
        and np.all(x[:, 1] + r <= y1)
    )


@pytest.mark.parametrize("seed", range(5))
def test_standard_bed(seed):
    x, r = place_discs(STANDARD_SIZES, STANDARD_REGION, seed)
    assert x.shape == (100, 2) and r.shape == (100,)
    values, counts = np.unique(r, return_counts=True)
    assert dict(zip(values.tolist(), counts.tolist(), strict=True)) == {
        10.0: 45, 15.0: 40, 19.0: 10, 21.0: 5
    }
    assert np.all(np.diff(r) <= 0), "placement order is largest first"
    assert sweep_overlaps(x, r) == []
    assert inside(x, r, STANDARD_REGION)
    # 54 % of the 450 x 250 box (SPEC 8).
    assert math.pi * np.sum(r**2) / (450 * 250) == pytest.approx(0.54, abs=0.005)


def test_reproducible_and_seed_dependent():
    a = place_discs(STANDARD_SIZES, STANDARD_REGION, 3)
    b = place_discs(STANDARD_SIZES, STANDARD_REGION, 3)
    c = place_discs(STANDARD_SIZES, STANDARD_REGION, 4)
    np.testing.assert_array_equal(a[0], b[0])
    np.testing.assert_array_equal(a[1], b[1])
    assert not np.allclose(a[0], c[0])


def test_equal_radii_keep_order_of_sizes_and_mix():
    x, r = place_discs([(5.0, 3), (8.0, 2), (5.0, 1)], (0, 100, 0, 100), 0)
    assert r.tolist() == [8.0, 8.0, 5.0, 5.0, 5.0, 5.0]


def test_disc_as_big_as_the_region_fits():
    x, r = place_discs([(5.0, 1)], (0, 10, 0, 10), 1)
    np.testing.assert_allclose(x, [[5.0, 5.0]])


def test_unplaceable_bed_names_disc_and_fraction():
    with pytest.raises(SceneError) as err:
        # 70 discs cover 87 % of the region: under the densest packing (90.7 %, refused up
        # front), far over what random placement reaches (about 55 %)
        place_discs([(21.0, 70)], STANDARD_REGION, 0, max_attempts=2000)
    msg = str(err.value)
    assert "cannot place disc" in msg and "radius 21" in msg
    assert "of the 70 discs of radius 21" in msg
    assert "%" in msg and "of the region" in msg
    assert "bigger region" in msg
    placed = int(msg.split("cannot place disc ")[1].split()[0])
    assert 20 < placed < 70
    frac = float(msg.split("covering ")[1].split("%")[0]) / 100
    assert frac == pytest.approx(placed * math.pi * 21**2 / (448 * 248), abs=1e-3)


@pytest.mark.parametrize(
    "sizes, region, words",
    [
        ([(-1.0, 5)], STANDARD_REGION, "radius must be a positive"),
        ([(0.0, 5)], STANDARD_REGION, "radius must be a positive"),
        ([(float("nan"), 5)], STANDARD_REGION, "radius must be a positive"),
        ([(5.0, 0)], STANDARD_REGION, "count must be positive"),
        ([(5.0, -2)], STANDARD_REGION, "count must be positive"),
        ([(5.0, 2.5)], STANDARD_REGION, "count must be an integer"),
        ([(5.0,)], STANDARD_REGION, "pair"),
        ([], STANDARD_REGION, "empty"),
        ([(5.0, 1)], (10, 10, 0, 100), "empty or inverted"),
        ([(5.0, 1)], (10, 0, 0, 100), "empty or inverted"),
        ([(5.0, 1)], (0, 100, 50, 0), "empty or inverted"),
        ([(5.0, 1)], (0, 100, 0), "4 finite numbers"),
        ([(60.0, 1)], (0, 100, 0, 100), "does not fit"),
    ],
)
def test_bad_input(sizes, region, words):
    with pytest.raises(SceneError, match=words):
        place_discs(sizes, region, 0)


def test_box_walls_interior_on_left():
    walls = box_walls(25, 475, 25, 275, 1)
    assert [w.name for w in walls] == ["bottom", "right", "top", "left"]
    assert [w.angle for w in walls] == [0, 90, 180, 270]
    assert [w.length for w in walls] == [450, 250, 450, 250]
    np.testing.assert_allclose(
        [w.point for w in walls], [[25, 25], [475, 25], [475, 275], [25, 275]]
    )
    centre = np.array([250.0, 150.0])
    for w in walls:
        assert w.material == 1
        assert (centre - w.point) @ w.normal > 0  # the interior is on each wall's left
        end = w.point + w.length * w.direction
        assert np.any(np.all(np.isclose(end, [v.point for v in walls]), axis=1))
    with pytest.raises(SceneError, match="inverted"):
        box_walls(10, 0, 0, 10, 0)


def test_scaled_sizes_and_region():
    assert scaled_standard_sizes(100) == STANDARD_SIZES
    assert scaled_region(100) == pytest.approx(STANDARD_REGION)
    assert scaled_box(100) == pytest.approx((25, 475, 25, 275))
    for n in (1, 7, 1000, 10000, 12345):
        sizes = scaled_standard_sizes(n)
        assert sum(c for _, c in sizes) == n
    assert scaled_standard_sizes(1000) == [(21.0, 50), (19.0, 100), (15.0, 400), (10.0, 450)]
    for n in (1000, 10000):
        x0, x1, y0, y1 = scaled_box(n)
        assert (x1 - x0) / (y1 - y0) == pytest.approx(450 / 250)
        area = math.pi * sum(r * r * c for r, c in scaled_standard_sizes(n))
        assert area / ((x1 - x0) * (y1 - y0)) == pytest.approx(0.5394, abs=1e-3)
    with pytest.raises(SceneError):
        scaled_standard_sizes(0)


def test_overlapping_pairs_finds_overlaps():
    x = np.array([[0.0, 0.0], [1.5, 0.0], [10.0, 0.0], [11.9, 0.5], [30.0, 30.0]])
    r = np.array([1.0, 1.0, 1.0, 1.0, 3.0])
    assert sweep_overlaps(x, r) == [(0, 1), (2, 3)]
    assert overlapping_pairs(x, r).tolist() == [[0, 1], [2, 3]]
    assert overlapping_pairs(x, r, tol=0.1).tolist() == [[0, 1]]


def test_ten_thousand_discs_without_overlap():
    # (its speed is measured in benchmarks/, not asserted here)
    sizes, region = scaled_standard_sizes(10000), scaled_region(10000)
    x, r = place_discs(sizes, region, 0)
    assert len(r) == 10000
    assert inside(x, r, region)
    assert sweep_overlaps(x, r) == []
