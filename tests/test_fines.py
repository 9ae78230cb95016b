"""Explicit fines (breakage.fines = "explicit"; thesis 4.3 and chapter 7): the 5/18 of a broken
disc's area that the four-disc cluster leaves becomes discs.

The closed forms the tests check, for a parent of radius R and mass M:

- size and number (physics.breakage.fines_split): 10 k^2 fines of R/(6k), k the smallest whole
  number with R/(3k) < min_diameter. Their area is 10 k^2 pi (R/6k)^2 = 5/18 pi R^2 for any k,
  and the cluster's is pi R^2 (2/4 + 2/9) = 13/18 pi R^2: together pi R^2.
- the gaps (physics.breakage.gap_sites), by Descartes' theorem on three mutually tangent
  circles, the rim counted with curvature -1/R: rim, R/2 and R/3 disc (curvatures -1, 2, 3 in
  units of 1/R) hold a circle of curvature -1 + 2 + 3 + 2 sqrt(-2 + 6 - 3) = 6, radius R/6,
  centred at (+-2R/3, +-R/2) in the cluster's frame: 5R/6 from the centre, 2R/3 from the R/2
  centre (0, R/2), R/2 from the R/3 centre (2R/3, 0). The two R/2 discs and an R/3 disc
  (2 + 2 + 3 + 2 sqrt(4 + 6 + 6) = 15) hold one of R/15 at (+-4R/15, 0): 17R/30 from each R/2
  centre, 2R/5 from the R/3 one. So k = 1 fines (R/6) fit the four outer gaps exactly, and
  only those.
- momentum (physics.breakage.fines_velocity): the fragments carry m_frag v + w x S with
  S = sum m (x_frag - c); each fine moves at v - (w x S) / m_fines, so the pieces carry M v.
- kinetic energy of a break with the fragments where DELB lays them (S = 0): translation is
  kept (1/2 M v^2 before and after), and the spin's part goes from I w^2 / 2 = M R^2 w^2 / 4
  to w^2 / 2 times the fragments' moment about the centre, 2 (M/4)(R/2)^2 (1 + 1/2) +
  2 (M/9)(2R/3)^2 + 2 (M/18)(R/3)^2 = 43/144 M R^2, plus the fines' own, 10 k^2 (M/36k^2)
  (R/6k)^2 / 2 = 5/(1296 k^2) M R^2. For k = 1: 392/1296 = 49/162, so the break changes the
  kinetic energy by (49/162 - 81/162) M R^2 w^2 / 2 = -(8/81) M R^2 w^2.
- the step: a fine of R/6 has 1/36 of its parent's mass, so FRAC's step for it is 1/6 of the
  parent's, and the cycle of the standard scene (dt set by the r = 10 discs) splits into
  ceil(10 / r_min) sub-steps.
"""

from __future__ import annotations

import dataclasses
import json
import math

import numpy as np
import pytest
from conftest import floor, make_scene, material

from crushbed.cli import main
from crushbed.errors import SceneError, SimulationError
from crushbed.model import Breakage, Strength, disc_masses
from crushbed.physics.breakage import (
    FINES_AREA_FRACTION,
    FINES_TOUCH,
    MAX_FINES_PER_BREAK,
    cluster,
    fines_split,
    fines_velocity,
    fragments_velocity,
    gap_sites,
    place_fines,
    relax_fragments,
)
from crushbed.physics.walls import segment_offsets
from crushbed.scenes.scene import load_scene
from crushbed.sim.simulation import Simulation

MIN_D = 6.0  # the standard scene's size cut-off


# ------------------------------------------------------------------------ size and number

def test_fines_split_closed_form():
    n, rf = fines_split(np.array([10.0, 3.0, 17.9, 18.0, 21.0, 36.0]), MIN_D)
    # R/3 < 6 for R < 18: k = 1; R = 18 gives a diameter of exactly 6, which would break
    np.testing.assert_array_equal(n, [10, 10, 10, 40, 40, 90])
    np.testing.assert_allclose(rf, [10 / 6, 0.5, 17.9 / 6, 1.5, 1.75, 2.0], rtol=1e-15)


def test_fines_are_below_the_cut_off_with_the_least_k_and_hold_exactly_5_18():
    rng = np.random.default_rng(14)
    r = rng.uniform(0.1, 60.0, 2000)
    md = rng.uniform(0.05, 20.0, 2000)
    for ri, mi in zip(r, md, strict=True):
        (n,), (rf,) = fines_split(np.array([ri]), mi)
        k = math.isqrt(n // 10)
        assert n == 10 * k * k and rf == ri / (6 * k)
        assert 2 * rf < mi  # never eligible to break (failure: 2 r >= min_diameter)
        assert k == 1 or ri / (3 * (k - 1)) >= mi  # the largest fines that are below it
        frag = np.pi * (2 * (ri / 2) ** 2 + 2 * (ri / 3) ** 2)
        assert abs(frag + n * np.pi * rf**2 - np.pi * ri**2) <= 1e-12 * np.pi * ri**2
    assert FINES_AREA_FRACTION == 5 / 18


# ----------------------------------------------------------------------------- placement

def test_gap_sites_are_tangent_to_their_three_bodies():
    rng = np.random.default_rng(3)
    x, r, phi = rng.uniform(-50, 50, (50, 2)), rng.uniform(1, 30, 50), rng.uniform(-180, 180, 50)
    fx, fr = cluster(x, r, phi)
    s = gap_sites(x, r, phi)
    dist = np.linalg.norm(s[:, :, None, :] - fx[:, None, :, :], axis=3)  # (B, 6 sites, 4)
    R = r[:, None]
    outer, inner = dist[:, :4], dist[:, 4:]

    def close(got, want):
        np.testing.assert_allclose(got, np.broadcast_to(want, got.shape), rtol=1e-12)

    close(np.linalg.norm(s[:, :4] - x[:, None], axis=2), 5 * R / 6)
    # each outer site: one R/2 disc at 2R/3 (= R/2 + R/6), one R/3 disc at R/2 (= R/3 + R/6)
    close(np.min(outer[..., :2], axis=2), 2 * R / 3)
    close(np.min(outer[..., 2:], axis=2), R / 2)
    # each inner site: both R/2 discs at 17R/30 (= R/2 + R/15), one R/3 disc at 2R/5
    close(inner[..., :2], 17 * R[..., None] / 30)
    close(np.min(inner[..., 2:], axis=2), 2 * R / 5)


def _free_break(r, phi, min_d=MIN_D, c=(3.0, -4.0)):
    x = np.array([c])
    fx, fr = cluster(x, np.array([r]), np.array([phi]))
    n, rf = fines_split(np.array([r]), min_d)
    q, crowded = place_fines(x, np.array([r]), np.array([phi]), n, rf, fx.reshape(-1, 2),
                             fr.reshape(-1), np.empty((0, 2)), np.empty(0), [])
    return x[0], fx[0], fr[0], q, rf[0], crowded


def _worst_overlap(q, rf, others_x, others_r, walls=()):
    """Each fine's largest overlap with another fine, the discs given and the walls, as a
    fraction of its radius."""
    d = rf + rf - np.linalg.norm(q[:, None] - q[None], axis=2)
    np.fill_diagonal(d, -np.inf)
    worst = np.maximum(0.0, d.max(axis=1) / rf)
    if len(others_r):
        d = rf + others_r[None] - np.linalg.norm(q[:, None] - others_x[None], axis=2)
        worst = np.maximum(worst, d.max(axis=1) / rf)
    for p0, p1 in walls:
        worst = np.maximum(worst, (rf - np.hypot(*segment_offsets(q, p0, p1).T)) / rf)
    return worst


def test_k1_fines_of_a_free_parent_fill_the_four_outer_gaps_exactly():
    """R = 10, cut-off 6: 10 fines of 5/3. The four that fit inside the outline are the outer
    gaps' inscribed circles (closed form above), tangent to the rim, an R/2 and an R/3 disc;
    the six others lie outside the outline, against the cluster. No fine overlaps anything."""
    R, phi = 10.0, 0.0
    c, fx, fr, q, rf, crowded = _free_break(R, phi)
    assert crowded == 0 and len(q) == 10 and rf == R / 6
    rel = q - c
    inside = np.hypot(*rel.T) + rf <= R * (1 + 1e-12)
    assert inside.sum() == 4
    want = np.array([[2 * R / 3, R / 2], [2 * R / 3, -R / 2], [-2 * R / 3, R / 2],
                     [-2 * R / 3, -R / 2]])
    got = rel[inside]
    np.testing.assert_allclose(got[np.lexsort(got.T)], want[np.lexsort(want.T)], atol=1e-12 * R)
    assert np.all(np.hypot(*rel[~inside].T) > R - rf)
    assert _worst_overlap(q, rf, fx, fr).max() <= FINES_TOUCH
    # area: fragments and fines hold the parent's
    total = np.pi * (np.sum(fr**2) + len(q) * rf**2)
    assert abs(total - np.pi * R**2) <= 1e-12 * np.pi * R**2


def test_fines_turn_with_the_cluster():
    """The places tried are in the cluster's frame: a free parent's fines at phi are its
    fines at 0 turned by phi."""
    for r, md in ((10.0, 6.0), (10.0, 3.0)):  # k = 1 and k = 2
        c, _, _, q0, _, _ = _free_break(r, 0.0, md)
        _, _, _, q1, _, _ = _free_break(r, 37.0, md)
        a = math.radians(37.0)
        turn = np.array([[math.cos(a), -math.sin(a)], [math.sin(a), math.cos(a)]])
        want = (q0 - c) @ turn.T
        # the same places (equally near ones may be taken in another order)
        gap = np.linalg.norm((q1 - c)[:, None] - want[None], axis=2)
        assert np.all(gap.min(axis=1) <= 1e-9 * r) and np.all(gap.min(axis=0) <= 1e-9 * r)


def test_fines_in_a_packed_neighbourhood_overlap_nothing():
    """A parent in a hexagonal ring of six equal discs pressed into it by 5 % of its radius,
    in a box: the relaxed fragments stay as relax_fragments leaves them, and every fine is
    where it overlaps no fragment, fine, neighbour or wall (to FINES_TOUCH of its radius)."""
    R = 10.0
    c = np.array([50.0, 50.0])
    ang = np.radians(np.arange(6) * 60.0 + 10.0)
    x = c + (2 * R - 0.05 * R) * np.stack([np.cos(ang), np.sin(ang)], 1)
    r = np.full(6, R)
    walls = [(np.array(p0), np.array(p1)) for p0, p1 in
             [((0, 0), (100, 0)), ((100, 0), (100, 100)), ((100, 100), (0, 100)),
              ((0, 100), (0, 0))]]
    fx, fr = cluster(c[None], np.array([R]), np.array([25.0]))
    fx = relax_fragments(fx, fr, np.array([0.05]), x, r, walls)
    n, rf = fines_split(np.array([R]), MIN_D)
    q, crowded = place_fines(c[None], np.array([R]), np.array([25.0]), n, rf,
                             fx.reshape(-1, 2), fr.reshape(-1), x, r, walls)
    assert crowded == 0 and len(q) == 10
    others_x = np.concatenate([x, fx.reshape(-1, 2)])
    others_r = np.concatenate([r, fr.reshape(-1)])
    assert _worst_overlap(q, rf[0], others_x, others_r, walls).max() <= FINES_TOUCH
    # and they went to the pores next to the parent, not across the box
    assert np.hypot(*(q - c).T).max() < 3 * R


def test_a_parent_without_room_crowds_its_fines_where_they_overlap_least():
    """A parent in a box just larger than itself (half-width 10.1 for R = 10) has room for
    its fines in the four outer gaps and, at most, one in each corner of the box (the circle
    in a corner pocket has radius (sqrt 2 a - R) / (1 + sqrt 2) = 1.77 >= R/6): the rest go
    where they overlap least and are counted as crowded."""
    R, a = 10.0, 10.1
    walls = [(np.array(p0, float), np.array(p1, float)) for p0, p1 in
             [((-a, -a), (a, -a)), ((a, -a), (a, a)), ((a, a), (-a, a)), ((-a, a), (-a, -a))]]
    fx, fr = cluster(np.zeros((1, 2)), np.array([R]), np.zeros(1))
    n, rf = fines_split(np.array([R]), MIN_D)
    q, crowded = place_fines(np.zeros((1, 2)), np.array([R]), np.zeros(1), n, rf,
                             fx.reshape(-1, 2), fr.reshape(-1), np.empty((0, 2)), np.empty(0),
                             walls)
    assert len(q) == 10 and crowded >= 2
    assert np.all(np.abs(q) <= a)  # never behind a wall


# -------------------------------------------------------------------------- motion

def test_fines_velocity_carries_the_parent_momentum():
    rng = np.random.default_rng(7)
    b = 40
    x, r = rng.uniform(-20, 20, (b, 2)), rng.uniform(1, 20, b)
    v, w = rng.normal(size=(b, 2)), rng.normal(size=b)
    fx, fr = cluster(x, r, rng.uniform(-180, 180, b))
    n, rf = fines_split(r, MIN_D)
    # DELB's layout (S = 0): every fine moves at exactly the parent's velocity and spin
    qv, qw = fines_velocity(v, w, x, fx, fr, n, rf)
    np.testing.assert_allclose(qv, np.repeat(v, n, axis=0), atol=1e-12 * (1 + np.abs(w).max()
                                                                         * r.max()))
    np.testing.assert_array_equal(qw, np.repeat(w, n))
    # fragments moved off it (as relax_fragments does): the pieces' momentum is still M v
    fx = fx + rng.normal(scale=0.1, size=fx.shape) * r[:, None, None]
    fv, _ = fragments_velocity(v, w, x, fx)
    qv, _ = fines_velocity(v, w, x, fx, fr, n, rf)
    owner = np.repeat(np.arange(b), n)
    p = np.sum(fr[..., None] ** 2 * fv, axis=1)  # momentum / (pi rho), parent by parent
    p += np.stack([np.bincount(owner, np.repeat(rf, n) ** 2 * qv[:, k], minlength=b)
                   for k in (0, 1)], 1)
    scale = r[:, None] ** 2 * (np.abs(v) + np.abs(w)[:, None] * r[:, None])
    assert np.all(np.abs(p - r[:, None] ** 2 * v) <= 1e-12 * scale)


def _spinning_disc_scene(w0=0.05, fines="explicit", **breakage):
    """One disc of R = 10 on a frictionless floor under gravity, spinning at w0 and sliding at
    0.5 (no damping: nothing changes the spin; the sliding gives the energy check an initial
    kinetic energy, which counts translation only), with a contact-force strength so low that
    it breaks at the first check; DELB's layout, so the fragments lie symmetrically (S = 0)."""
    b = Breakage(criterion="contact_force", strength=Strength(value=1.0), interval=50,
                 orientation="code", placement="inside", fines=fines, min_diameter=MIN_D,
                 **breakage)
    return make_scene([[0.0, 10.0]], [10.0], v=[[0.5, 0.0]], w=[w0], walls=[floor(0.0)],
                      materials=[material(kn=1e6, friction=0.0)], gravity=(0.0, -1.0),
                      frac=0.1, breakage=b)


class _Breaks:
    """Watches every replace_discs call of an engine: the parents and pieces it is given."""

    def __init__(self, sim: Simulation) -> None:
        self.sim, self.seen = sim, []
        eng = sim.engine
        self._replace = eng.replace_discs
        eng.replace_discs = self

    def __call__(self, parents, x, r, v, w, material):
        eng = self.sim.engine
        d = eng.discs()
        self.seen.append({
            "before": d, "walls": eng.wall_segments(), "parents": np.asarray(parents),
            "x": x, "r": r, "v": v, "w": w, "material": material,
            "next_id": self.sim.records.next_id, "ke": eng.energy()["kinetic"]})
        self._replace(parents, x, r, v, w, material)
        self.seen[-1]["ke_after"] = eng.energy()["kinetic"]


@pytest.mark.parametrize("engine", ["ball", "pymunk"])
def test_a_break_keeps_momentum_and_changes_the_kinetic_energy_by_8_81(engine):
    w0 = 0.05
    scene = _spinning_disc_scene(w0)
    sim = Simulation(scene, engine=engine)
    watch = _Breaks(sim)
    sim.run(50)
    assert sim.n_broken == 1 and sim.engine.n == 14
    (b,) = watch.seen
    mats = scene.materials
    d = b["before"]
    m0 = disc_masses(mats, d["r"], d["material"])
    m1 = disc_masses(mats, b["r"], b["material"])
    M = float(m0[0])
    assert abs(m1.sum() - M) <= 1e-12 * M  # the pieces weigh what the parent did
    p0, p1 = m0 @ d["v"], m1 @ b["v"]
    scale = M * (np.abs(d["v"]).max() + abs(d["w"][0]) * 10.0)
    assert np.all(np.abs(p1 - p0) <= 1e-12 * scale)
    # the fines (pieces 4..13) move at the parent's velocity and spin with it
    np.testing.assert_allclose(b["v"][4:], np.broadcast_to(d["v"][0], (10, 2)),
                               atol=1e-12 * scale / M)
    assert np.all(b["w"] == d["w"][0])
    # the budget's energy_fines: -(8/81) M R^2 w^2, the spin's energy the fines do not carry
    w = d["w"][0]
    want = -(8.0 / 81.0) * M * 100.0 * w * w
    assert b["ke_after"] - b["ke"] == pytest.approx(want, rel=1e-9, abs=1e-12 * b["ke"])
    assert sim.records.fines_energy == pytest.approx(want, rel=1e-9, abs=1e-12 * b["ke"])
    assert sim.fines_area == 0.0


# ------------------------------------------------------------- the standard scene, explicit

@pytest.fixture(scope="module")
def consolidated(tmp_path_factory):
    """The standard scene run without breakage to 20,000 cycles (just before the first breaks),
    checkpointed (as tests/test_run.py makes it)."""
    out = tmp_path_factory.mktemp("fines")
    sim = Simulation(load_scene("standard", {"breakage.enabled": False}), out=out).run(20000)
    return sim.save_checkpoint(out / "consolidated")


@pytest.fixture(scope="module")
def explicit_run(consolidated):
    """The consolidated bed run on to 23,000 cycles with explicit fines, every break watched."""
    scene = load_scene("standard", {"breakage.fines": "explicit"})
    sim = Simulation.from_checkpoint(consolidated, scene)
    watch = _Breaks(sim)
    sim.run(3000)
    return sim, watch.seen


def test_every_break_of_the_standard_scene_is_exact(explicit_run):
    """At each break: the pieces hold the parents' area to 1e-12 and carry their momentum to
    rounding; every fine is below the cut-off and overlaps nothing (fragment, fine, disc that
    stays, wall) beyond FINES_TOUCH of its radius."""
    sim, seen = explicit_run
    assert len(seen) >= 2, "the standard bed breaks between 20K and 23K cycles"
    mats = sim.scene.materials
    for b in seen:
        d, par = b["before"], b["parents"]
        n_frag = 4 * len(par)
        counts, rf = fines_split(d["r"][par], MIN_D)
        assert len(b["r"]) == n_frag + counts.sum()
        parents_area = np.pi * np.sum(d["r"][par] ** 2)
        assert abs(np.pi * np.sum(b["r"] ** 2) - parents_area) <= 1e-12 * parents_area
        fines_r = b["r"][n_frag:]
        np.testing.assert_array_equal(fines_r, np.repeat(rf, counts))
        assert np.all(2 * fines_r < MIN_D)
        m0 = disc_masses(mats, d["r"][par], d["material"][par])
        m1 = disc_masses(mats, b["r"], b["material"])
        speed = np.abs(d["v"][par]).max() + np.abs(d["w"][par] * d["r"][par]).max()
        assert np.all(np.abs(m1 @ b["v"] - m0 @ d["v"][par]) <= 1e-12 * m0.sum() * speed)
        keep = np.setdiff1d(np.arange(len(d["r"])), par)
        q = b["x"][n_frag:]
        for k, (lo, hi) in enumerate(zip(np.cumsum(counts) - counts, np.cumsum(counts),
                                         strict=True)):
            others_x = np.concatenate([d["x"][keep], b["x"][:n_frag], q[:lo], q[hi:]])
            others_r = np.concatenate([d["r"][keep], b["r"][:n_frag], fines_r[:lo],
                                       fines_r[hi:]])
            worst = _worst_overlap(q[lo:hi], rf[k], others_x, others_r, b["walls"])
            assert worst.max() <= FINES_TOUCH


def test_fines_never_break(explicit_run):
    sim, seen = explicit_run
    fine_ids = set()
    for b in seen:
        n_frag = 4 * len(b["parents"])
        fine_ids |= set(range(b["next_id"] + n_frag, b["next_id"] + len(b["r"])))
    assert fine_ids and not fine_ids & {e["disc_id"] for e in sim.events}
    assert all(2 * e["r"] >= MIN_D for e in sim.events)


def test_the_whole_run_keeps_the_bed_area(explicit_run):
    """sum pi r^2 at the end is the bed's area at cycle 0, to 1e-12; nothing is lost
    (fines_area 0) and each break of a parent of radius R adds 3 + 10 k^2 discs."""
    sim, seen = explicit_run
    h = sim.history()
    area0 = sim.initial_area
    assert abs(np.pi * np.sum(sim.engine.discs()["r"] ** 2) - area0) <= 1e-12 * area0
    np.testing.assert_allclose(h["disc_area"], area0, rtol=1e-12)
    assert np.all(h["fines_area"] == 0.0)
    parents_r = np.array([e["r"] for e in sim.events])
    n, _ = fines_split(parents_r, MIN_D)
    assert sim.engine.n == 100 + np.sum(3 + n)


def test_the_step_follows_the_fines(explicit_run):
    """The ball engine's after_breakage policy ("substep") splits each cycle so that the step
    keeps FRAC for the smallest fine: dt was set by the r = 10 discs, so ceil(10 / r_min)."""
    sim, _ = explicit_run
    eng = sim.engine
    r_min = eng.discs()["r"].min()
    assert eng.substeps == math.ceil(10.0 / r_min - 1e-9)
    m_min = np.pi * r_min**2 * 2000.0
    assert eng.dt / eng.substeps <= 0.2 * 2 * np.sqrt(m_min / 1.5e9) * (1 + 1e-9)
    assert sim.history()["substeps"][-1] == eng.substeps


def test_a_fixed_step_stops_at_the_first_fines_it_cannot_carry(consolidated):
    """after_breakage = "fixed" keeps the thesis's step, 8.187e-3, which is FRAC 0.2 of the
    r = 10 discs' limit 2 sqrt(m/k) = 0.0409. The first break (a disc of 10) makes fragments of
    10/3 (limit 0.0136, above the step) and fines of 10/6 (0.0068, below it): tracked runs on
    past it, explicit stops right there with the engine's message instead of going on
    unstable."""
    over = {"timestep.after_breakage": "fixed"}
    tracked = Simulation.from_checkpoint(consolidated, load_scene("standard", over))
    with pytest.raises(SimulationError, match="above the stable limit"):
        tracked.run(3000)  # later: a fragment of 10/3 breaks into 10/9 (limit 0.0045)
    first = tracked.events[0]
    assert first["r"] == 10.0 and tracked.n_broken >= 2
    scene = load_scene("standard", {**over, "breakage.fines": "explicit"})
    sim = Simulation.from_checkpoint(consolidated, scene)
    with pytest.raises(SimulationError, match=r"above the stable limit .*\(radius 1.667\)"):
        sim.run(3000)
    assert sim.cycle == first["cycle"] and sim.n_broken == 0


def test_tracked_is_the_default_and_changes_nothing(consolidated):
    assert load_scene("standard").breakage.fines == "tracked" == Breakage().fines
    a = Simulation.from_checkpoint(consolidated, load_scene("standard")).run(3000)
    b = Simulation.from_checkpoint(
        consolidated, load_scene("standard", {"breakage.fines": "tracked"})).run(3000)
    assert a.n_broken > 0 and a.rows == b.rows and a.events == b.events
    np.testing.assert_array_equal(a.engine.discs()["x"], b.engine.discs()["x"])
    # the area the tracked fines took: 5/18 of each parent
    assert a.fines_area == pytest.approx(sum(np.pi * e["r"] ** 2 * 5 / 18 for e in a.events),
                                         rel=1e-12)


def test_restart_with_explicit_fines_is_bit_for_bit(consolidated, tmp_path):
    """3,000 cycles straight, or 2,300 (past the first break, at 22,250) + checkpoint + 700:
    the same bits, fines included; the checkpoint and run.json say breakage.fines =
    "explicit"."""
    scene = load_scene("standard", {"breakage.fines": "explicit"})
    straight = Simulation.from_checkpoint(consolidated, scene).run(3000)
    first = Simulation.from_checkpoint(consolidated, scene, out=tmp_path / "first").run(2300)
    mid = first.save_checkpoint(tmp_path / "mid")
    second = Simulation.from_checkpoint(mid, load_scene("standard", {
        "breakage.fines": "explicit"})).run(700)
    assert straight.n_broken > first.n_broken > 0
    a, b = straight.engine.get_state(), second.engine.get_state()
    for k in a:
        np.testing.assert_array_equal(a[k], b[k], err_msg=k)
    assert straight.rows == second.rows and straight.events == second.events
    assert json.loads(mid.with_suffix(".json").read_text())["scene"]["breakage"]["fines"] \
        == "explicit"
    info = json.loads((tmp_path / "first" / "run.json").read_text())
    assert info["scene"]["breakage"]["fines"] == "explicit"
    # the history says what its fines columns then count
    head = (tmp_path / "first" / "history.csv").read_text().splitlines()[0]
    assert "fines_area [length^2 (area lost to fines: 0, the fines are discs" in head


#: What the pymunk engine needs to hold explicit fines apart (engines.pymunk.FINES_WARNING).
PYMUNK_TIGHT = {"engine.pymunk.iterations": 40, "engine.pymunk.cycles_per_step": 1,
                "engine.pymunk.collision_slop": 0.001}


def test_pymunk_runs_explicit_fines_and_warns_at_loose_settings(consolidated):
    """The rigid engine takes the fines as any other discs (its step is fixed: a rigid contact
    has no stiffness limit) and keeps the area; at its default settings it says that it
    cannot hold discs of 1/1500 of their neighbours' mass apart."""
    loose = Simulation(load_scene("standard", {"breakage.fines": "explicit"}), engine="pymunk")
    assert any("breakage.fines = 'explicit'" in w for w in loose.engine.warnings)
    scene = load_scene("standard", {"breakage.fines": "explicit", **PYMUNK_TIGHT})
    sim = Simulation.from_checkpoint(consolidated, scene, engine="pymunk")
    assert not sim.engine.warnings
    sim.run(3000)
    assert sim.n_broken > 0 and sim.engine.n > 100 + 3 * sim.n_broken
    area = np.pi * np.sum(sim.engine.discs()["r"] ** 2)
    assert abs(area - sim.initial_area) <= 1e-12 * sim.initial_area
    assert sim.history()["max_overlap"].max() < 1.0


# ------------------------------------------------------------------------------ bad input

@pytest.mark.parametrize("value, says", [
    ("bogus", "key 'breakage.fines' (set by override): must be one of 'tracked', 'explicit'"),
    ("1", "key 'breakage.fines' (set by override)"),
])
def test_bad_fines_values_are_one_line_errors_naming_the_key(value, says, capsys, tmp_path):
    assert main(["run", "standard", "--set", f"breakage.fines={value}", "--out",
                 str(tmp_path), "--quiet"]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and says in err and "Traceback" not in err


def test_explicit_fines_need_a_size_cut_off(capsys, tmp_path):
    assert main(["run", "standard", "--set", "breakage.fines=explicit", "--set",
                 "breakage.min_diameter=0", "--out", str(tmp_path), "--quiet"]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1
    assert "breakage.fines = 'explicit' needs breakage.min_diameter > 0 (got 0)" in err
    with pytest.raises(SceneError, match="needs breakage.min_diameter > 0"):
        Breakage(fines="explicit")


def test_a_cut_off_that_would_make_too_many_fines_is_refused(capsys, tmp_path):
    """min_diameter 0.5 against discs of radius 21: k = 15, 2250 fines a break (> 1000)."""
    assert MAX_FINES_PER_BREAK == 1000
    assert main(["run", "standard", "--set", "breakage.fines=explicit", "--set",
                 "breakage.min_diameter=0.5", "--out", str(tmp_path), "--quiet"]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1
    assert "breakage.fines = 'explicit' with breakage.min_diameter = 0.5 would make 2250" in err
    assert "raise min_diameter above 0.7" in err


def test_the_scene_builder_takes_fines():
    s = _spinning_disc_scene(fines="tracked")
    assert s.breakage.fines == "tracked"
    assert dataclasses.replace(s.breakage, fines="explicit").fines == "explicit"


def test_the_comparison_runs_at_smoke_size(tmp_path, capsys):
    """scenarios/fines.py at smoke size (2 seeds), cut at 21,300 cycles so that seed 1 has
    broken (at 21,000 and 21,250): its table, CSV and figure."""
    import importlib.util
    from pathlib import Path

    path = Path(__file__).resolve().parents[1] / "scenarios" / "fines.py"
    spec = importlib.util.spec_from_file_location("fines_scenario", path)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    fig = tmp_path / "fines.png"
    assert mod.main(["--smoke", "--cycles", "21300", "--out", str(tmp_path),
                     "--figure", str(fig)]) == 0
    said = capsys.readouterr().out
    assert "| over 2 seeds | tracked | explicit |" in said and "2 of 2" in said
    assert fig.stat().st_size > 10000
    rows = (tmp_path / "fines.csv").read_text().splitlines()
    assert len(rows) == 1 + 4 and rows[0].startswith("seed,mode,force_20k")
