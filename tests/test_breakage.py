"""The breakage cluster (thesis 4.3, Appendix B.4 DELB; SPEC 7)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from crushbed.model import Material
from crushbed.physics.breakage import (
    FRAGMENT_AREA_FRACTION,
    cluster,
    fines_area,
    fragments_velocity,
    largest_overlap,
    orientation_angles,
    relax_fragments,
)
from crushbed.physics.contacts import Contacts
from crushbed.physics.energy import normal_energy
from crushbed.physics.stress import love_weber

TOL = 1e-12


@pytest.fixture
def random_parents():
    rng = np.random.default_rng(1987)
    b = 200
    x = rng.uniform(-500, 500, (b, 2))
    r = rng.uniform(0.1, 30, b)
    phi = rng.uniform(-180, 180, b)
    return x, r, phi


def test_fragments_inside_parent_and_touch_rim(random_parents):
    x, r, phi = random_parents
    cf, rf = cluster(x, r, phi)
    assert cf.shape == (len(r), 4, 2) and rf.shape == (len(r), 4)
    reach = np.linalg.norm(cf - x[:, None, :], axis=2) + rf
    scale = r[:, None] * TOL * 10
    assert np.all(reach <= r[:, None] + scale)
    np.testing.assert_allclose(reach, np.broadcast_to(r[:, None], reach.shape), rtol=1e-12)


def test_fragments_do_not_overlap_and_half_touches_third(random_parents):
    x, r, phi = random_parents
    cf, rf = cluster(x, r, phi)
    d = np.linalg.norm(cf[:, :, None, :] - cf[:, None, :, :], axis=3)
    sums = rf[:, :, None] + rf[:, None, :]
    off = ~np.eye(4, dtype=bool)
    assert np.all((d - sums)[:, off] >= -TOL * r[:, None])
    # Each R/2 disc (0, 1) is tangent to each R/3 disc (2, 3): centre distance 5R/6.
    for i in (0, 1):
        for j in (2, 3):
            np.testing.assert_allclose(d[:, i, j], 5 * r / 6, rtol=1e-12)
    # The two R/2 discs touch each other at the parent's centre.
    np.testing.assert_allclose(d[:, 0, 1], r, rtol=1e-12)
    np.testing.assert_allclose(rf, np.stack([r / 2, r / 2, r / 3, r / 3], 1))


def test_area_fraction_and_fines(random_parents):
    _, r, phi = random_parents
    _, rf = cluster(np.zeros((len(r), 2)), r, phi)
    kept = np.pi * np.sum(rf**2, axis=1)
    np.testing.assert_allclose(kept / (np.pi * r**2), 13 / 18)
    assert FRAGMENT_AREA_FRACTION == pytest.approx(0.7222, abs=1e-4)
    np.testing.assert_allclose(kept + fines_area(r), np.pi * r**2)


def test_code_layout_is_delb_exactly():
    """DELB: R/2 balls at Y +- R/2 (one on top of the other), R/3 at X +- 2 R(NC), R(NC) = R/3."""
    c = np.array([[10.0, -4.0]])
    cf, rf = cluster(c, np.array([3.0]), orientation_angles("code", 1, None))
    expected = c[0] + np.array([[0.0, 1.5], [0.0, -1.5], [2.0, 0.0], [-2.0, 0.0]])
    assert np.array_equal(cf[0], expected)
    assert np.array_equal(rf[0], [1.5, 1.5, 1.0, 1.0])


def test_text_layout_halves_left_right_thirds_top_bottom():
    cf, _ = cluster(np.zeros((1, 2)), np.array([6.0]), orientation_angles("text", 1, None))
    halves, thirds = cf[0, :2], cf[0, 2:]
    assert np.array_equal(np.sort(halves[:, 0]), [-3.0, 3.0]) and np.all(halves[:, 1] == 0)
    assert np.array_equal(np.sort(thirds[:, 1]), [-4.0, 4.0]) and np.all(thirds[:, 0] == 0)


@pytest.mark.parametrize("theta", [90.0, 30.0, -45.0, 0.0])
def test_principal_layout_puts_thirds_at_loaded_poles(theta):
    """A disc loaded across the diameter at angle theta: the V-zone (R/3) discs sit on the load
    line, at the loaded poles; for a vertical load this is the text layout."""
    radius = 5.0
    c = Contacts.from_table([theta, theta + 180.0], [2.0, 2.0], [0.0, 0.0], radius)
    lw = love_weber(c, np.zeros((1, 2)), np.array([radius]))
    phi = orientation_angles("principal", 1, lw.angle_major)
    cf, _ = cluster(np.zeros((1, 2)), np.array([radius]), phi)
    u = np.array([math.cos(math.radians(theta)), math.sin(math.radians(theta))])
    for k in (2, 3):
        along = cf[0, k] @ u
        assert abs(along) == pytest.approx(2 * radius / 3)
        assert abs(cf[0, k] @ np.array([-u[1], u[0]])) < 1e-9
    for k in (0, 1):
        assert abs(cf[0, k] @ u) < 1e-9
    if theta == 90.0:
        text, _ = cluster(np.zeros((1, 2)), np.array([radius]), orientation_angles("text", 1))
        np.testing.assert_allclose(cf, text, atol=1e-12)


def test_orientation_errors():
    with pytest.raises(ValueError):
        orientation_angles("principal", 2, None)
    with pytest.raises(ValueError):
        orientation_angles("diagonal", 2, None)
    with pytest.raises(ValueError):
        orientation_angles("principal", 2, np.zeros(3))


def test_spinning_parent_fragments_move_rigidly(random_parents):
    x, r, phi = random_parents
    rng = np.random.default_rng(3)
    w = rng.uniform(-2, 2, len(r))
    v = rng.uniform(-5, 5, (len(r), 2))
    cf, rf = cluster(x, r, phi)
    vel, spin = fragments_velocity(np.zeros_like(v), w, x, cf)
    rel = cf - x[:, None, :]
    # Pure spin: velocity perpendicular to the arm, magnitude |w| |arm|, counter-clockwise.
    np.testing.assert_allclose(np.sum(vel * rel, axis=2), 0.0, atol=1e-9)
    np.testing.assert_allclose(np.linalg.norm(vel, axis=2),
                               np.abs(w)[:, None] * np.linalg.norm(rel, axis=2))
    cross = rel[..., 0] * vel[..., 1] - rel[..., 1] * vel[..., 0]
    assert np.all(np.sign(cross) == np.sign(w)[:, None])
    np.testing.assert_allclose(spin, np.broadcast_to(w[:, None], spin.shape))
    # With translation too: the fragments' centre of mass is the parent's centre, so the kept
    # mass carries exactly the parent's momentum per unit mass.
    vel, _ = fragments_velocity(v, w, x, cf)
    m = rf**2
    momentum = np.sum(m[..., None] * vel, axis=1) / np.sum(m, axis=1)[:, None]
    np.testing.assert_allclose(momentum, v, atol=1e-9)
    # A fragment of a parent spinning at w about (0, 0): at (0, R/2) it moves with (-w R/2, 0).
    one, _ = fragments_velocity(np.zeros((1, 2)), np.array([2.0]), np.zeros((1, 2)),
                                np.array([[[0.0, 1.5]]]))
    np.testing.assert_allclose(one[0, 0], [-3.0, 0.0])


# ------------------------------------------------------------------ placement "relaxed"


def _pressed_parent(depth: float):
    """A parent of radius 15 at the origin, pressed from above by a disc of radius 15 whose
    overlap is `depth` of the radius, and resting on a floor it touches; the cluster laid
    with its R/3 fragments at the poles (phi = 90, the text's layout under a vertical load)."""
    R = 15.0
    x = np.array([[0.0, 0.0], [0.0, 2 * R - depth * R]])
    r = np.array([R, R])
    walls = [(np.array([-100.0, -R]), np.array([100.0, -R]))]
    fx, fr = cluster(x[:1], r[:1], np.array([90.0]))
    return x, r, walls, fx, fr


def test_inside_placement_overlaps_a_fragment_past_its_radius():
    """The measured trouble (issue 11): a neighbour 45 % of a radius into the parent is
    0.45 * 15 + 5 - 5 = 6.75 into the R/3 fragment at that pole, 1.35 of its radius (the
    engines stop a run at 1.0)."""
    x, r, walls, fx, fr = _pressed_parent(0.45)
    all_x = np.vstack([x[1:], fx.reshape(-1, 2)])
    all_r = np.concatenate([r[1:], fr.reshape(-1)])
    got = largest_overlap(all_x, all_r, np.arange(1, 5), walls).max()
    assert got == pytest.approx(0.45 * 15 / 5, rel=1e-12)


@pytest.mark.parametrize("depth", [0.1, 0.3, 0.45])
def test_relaxed_fragments_are_no_more_overlapped_than_their_parent(depth):
    """After relaxing, no fragment overlaps anything by more of its radius than the parent
    did; radii (so area and mass) are DELB's exactly; the stored normal energy does not
    rise; the fragments stay where the parent was (within its radius)."""
    x, r, walls, fx, fr = _pressed_parent(depth)
    limit = largest_overlap(x, r, [0], walls)
    assert limit[0] == pytest.approx(depth)
    moved = relax_fragments(fx, fr, limit, x[1:], r[1:], walls)
    bed_x = np.vstack([x[1:], moved.reshape(-1, 2)])
    bed_r = np.concatenate([r[1:], fr.reshape(-1)])
    frags = np.arange(1, 5)
    assert largest_overlap(bed_x, bed_r, frags, walls).max() <= depth + 1e-12
    assert np.sum(fr**2) == pytest.approx(FRAGMENT_AREA_FRACTION * 15.0**2, rel=1e-15)
    mats = [Material(name="m", kn=1.0e9, ks=1.0e9, friction=0.1)]
    e_parent = normal_energy(x, r, [0, 0], mats, walls, [0], [0])
    e_frags = normal_energy(bed_x, bed_r, np.zeros(5, int), mats, walls, [0], frags)
    assert e_frags <= e_parent
    assert np.all(np.hypot(*moved.reshape(-1, 2).T) < 15.0)


def test_a_free_parent_breaks_exactly_where_delb_lays_it():
    """A parent touching nothing: the cluster is tangent inside and the fragments stay put."""
    fx, fr = cluster(np.array([[3.0, 4.0]]), np.array([15.0]), np.array([30.0]))
    moved = relax_fragments(fx, fr, np.array([0.02]), np.empty((0, 2)), np.empty(0), [])
    assert np.array_equal(moved, fx)


def test_a_fragment_laid_through_a_wall_goes_back_to_the_bed():
    """A parent of radius 3 whose centre is 1.8 from a floor (in by 40 % of its radius, as a
    small disc under a soft Hertz contact can be): laid at phi = 90, its lower R/3 fragment's
    centre is 2R/3 below the parent's, 0.2 behind the floor. Its overlap counts its radius
    plus its depth behind (the distance alone would read as a gap, and the push would take
    it further out), and relaxing moves it back up, within the parent's overlap ratio."""
    R = 3.0
    x, r = np.array([[0.0, 1.8]]), np.array([R])
    floor = [(np.array([-100.0, 0.0]), np.array([100.0, 0.0]))]  # the bed above (its left)
    fx, fr = cluster(x, r, np.array([90.0]))
    lowest = int(np.argmin(fx[0, :, 1]))
    assert fx[0, lowest, 1] < 0.0  # its centre through the floor
    depth = -fx[0, lowest, 1]
    frag = largest_overlap(fx.reshape(-1, 2), fr.reshape(-1), [lowest], floor)[0]
    assert frag == pytest.approx((fr[0, lowest] + depth) / fr[0, lowest], rel=1e-12)
    limit = largest_overlap(x, r, [0], floor)
    assert limit[0] == pytest.approx(0.4)
    moved = relax_fragments(fx, fr, limit, np.empty((0, 2)), np.empty(0), floor)
    assert np.all(moved[0, :, 1] > 0.0)
    after = largest_overlap(moved.reshape(-1, 2), fr.reshape(-1), np.arange(4), floor)
    assert after.max() <= limit[0] + 1e-12
