"""Failure criteria (thesis 4.2; SPEC 6)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from crushbed.model import Breakage
from crushbed.physics.contacts import Contacts
from crushbed.physics.failure import evaluate

P, R = 4.0, 2.0  # P/2R = 1


def table(beta, fn, fs=None, radius=R, indent=None):
    """One disc's contacts, optionally with indents (from_table leaves them 0)."""
    fs = np.zeros(len(beta)) if fs is None else fs
    c = Contacts.from_table(beta, fn, fs, radius)
    if indent is not None:
        c = Contacts(c.disc, c.other, c.fn, c.fs, c.beta, c.point, np.asarray(indent, float), 1)
    return c


def stack(parts, radii):
    """Several one-disc Contacts as one bed; disc i keeps its records, centred at (0, 0) + 100 i."""
    disc = np.concatenate([np.full(len(p), i) for i, p in enumerate(parts)]).astype(np.int64)
    cat = [np.concatenate([getattr(p, k) for p in parts]) for k in ("other", "fn", "fs", "beta")]
    point = np.concatenate([p.point + [100.0 * i, 0.0] for i, p in enumerate(parts)])
    indent = np.concatenate([p.indent for p in parts])
    x = np.array([[100.0 * i, 0.0] for i in range(len(parts))])
    return Contacts(disc, *cat, point, indent, len(parts)), x, np.asarray(radii, float)


FOUR = ([0.0, 90.0, 180.0, -90.0], [P] * 4)
PLATES = ([90.0, -90.0], [P, P])
ORIGIN = np.zeros((1, 2))


def run(c, strength, radius=R, x=ORIGIN, **kw):
    return evaluate(c, x, np.atleast_1d(radius), np.atleast_1d(strength), Breakage(**kw))


def test_hydrostatic_breaks_max_normal_not_max_shear():
    """Four equal loads: |S11MAX| = P/2R = 1 but S11MAX - S22MAX = 0 (eq. 4.5 vs 4.6)."""
    c = table(*FOUR)
    normal = run(c, 0.9, criterion="max_normal")
    shear = run(c, 0.9, criterion="max_shear")
    assert normal.value[0] == pytest.approx(P / (2 * R))
    assert normal.fails[0]
    assert shear.value[0] == pytest.approx(0.0, abs=1e-12)
    assert not shear.fails[0]
    # Under a plate load the same P does break by shear: |S11MAX - S22MAX| = |0 - (-P/2R)|.
    plates = run(table(*PLATES), 0.9, criterion="max_shear")
    assert plates.value[0] == pytest.approx(P / (2 * R)) and plates.fails[0]


def test_s11_mode_follows_settings():
    """Four loads: the absolute test finds S11 = -sqrt(2) P/2R at 45 degrees."""
    c = table(*FOUR)
    alg = run(c, 1.2, criterion="max_normal", s11_max="algebraic")
    ab = run(c, 1.2, criterion="max_normal", s11_max="absolute")
    assert alg.value[0] == pytest.approx(1.0) and not alg.fails[0]
    assert ab.value[0] == pytest.approx(math.sqrt(2)) and ab.fails[0]


def test_min_diameter_cut_off():
    """Same stress in both discs (forces scaled with R); only the big one may break."""
    small = table(PLATES[0], [1.0, 1.0], radius=0.5)
    big = table(PLATES[0], [4.0, 4.0], radius=2.0)
    c, x, r = stack([small, big], [0.5, 2.0])
    ev = evaluate(c, x, r, np.array([0.5, 0.5]), Breakage(criterion="max_shear", min_diameter=2.0))
    np.testing.assert_allclose(ev.value, [1.0, 1.0])
    assert list(ev.eligible) == [False, True]
    assert list(ev.fails) == [False, True]
    # A diameter exactly at the cut-off still breaks.
    ev = evaluate(c, x, r, np.array([0.5, 0.5]), Breakage(criterion="max_shear", min_diameter=1.0))
    assert list(ev.fails) == [True, True]


def test_contact_force_hydrostatic_exclusion():
    four = run(table(*FOUR), 1.0, criterion="contact_force")
    assert four.value[0] == P
    assert not four.eligible[0] and not four.fails[0]
    plates = run(table(*PLATES), 1.0, criterion="contact_force")
    assert plates.value[0] == P and plates.eligible[0] and plates.fails[0]
    # Slightly unequal loads are still "hydrostatic" within the tolerance; very unequal are not.
    # Loads P, P, q, q at 0, 180, 90, -90: max_shear/|mean| = (P - q)/(P + q).
    near = run(table(FOUR[0], [P, 0.95 * P, P, 0.95 * P]), 1.0, criterion="contact_force",
               hydrostatic_tol=0.1)
    far = run(table(FOUR[0], [P, 0.5 * P, P, 0.5 * P]), 1.0, criterion="contact_force",
              hydrostatic_tol=0.1)
    assert not near.eligible[0] and far.eligible[0] and far.fails[0]


def test_hertz_by_hand_and_confinement_lowers_it():
    """F_max = 10 with indent 0.1 on R = 2: 2a = 2 sqrt(0.1 * 3.9); others 3 + 5 over 2 pi R."""
    beta = [90.0, -90.0, 0.0]
    base = run(table(beta, [10.0, 3.0, 5.0], indent=[0.1, 0.02, 0.03]), 1.0, criterion="hertz")
    expected = 10.0 / (2 * math.sqrt(0.1 * 3.9)) - 8.0 / (2 * math.pi * R)
    assert base.value[0] == pytest.approx(expected)
    confined = run(table(beta, [10.0, 9.0, 9.0], indent=[0.1, 0.09, 0.09]), 1.0,
                   criterion="hertz")
    assert confined.value[0] < base.value[0]
    assert confined.value[0] == pytest.approx(base.value[0] - 10.0 / (2 * math.pi * R))
    # A deeper flat spot spreads the same force: lower contact pressure.
    flatter = run(table(beta, [10.0, 3.0, 5.0], indent=[0.4, 0.02, 0.03]), 1.0,
                  criterion="hertz")
    assert flatter.value[0] < base.value[0]


def test_hertz_zero_indent_is_finite():
    ev = run(table([90.0, -90.0], [1.0, 1.0]), 1.0, criterion="hertz")
    assert np.isfinite(ev.value[0]) and ev.value[0] > 1e6 and ev.fails[0]


@pytest.mark.parametrize("criterion", ["max_normal", "max_shear", "hertz", "contact_force"])
def test_boundary_value_equal_to_strength_fails(criterion):
    c = table(PLATES[0], [P, 0.7 * P], fs=[0.3, -0.2], indent=[0.05, 0.04])
    first = run(c, 1.0, criterion=criterion)
    v = first.value[0]
    assert v > 0
    assert run(c, v, criterion=criterion).fails[0]
    assert not run(c, np.nextafter(v, np.inf), criterion=criterion).fails[0]


@pytest.mark.parametrize("criterion", ["max_normal", "max_shear", "hertz", "contact_force"])
def test_disc_without_contacts_has_zero_value(criterion):
    loaded = table(*PLATES)
    c, x, r = stack([loaded], [R])
    c = Contacts(c.disc, c.other, c.fn, c.fs, c.beta, c.point, c.indent, 2)
    ev = evaluate(c, np.vstack([x, [[50.0, 0.0]]]), np.array([R, 1.0]), np.array([0.5, 0.5]),
                  Breakage(criterion=criterion))
    assert ev.value[1] == 0.0 and not ev.fails[1]
    assert ev.value[0] > 0 and ev.criterion == criterion


def test_could_fail_is_an_exact_bound():
    """The run loop skips the sweep when no disc can fail: the bound sum|F|/R must never be
    below the criterion's value (else a break would be missed)."""
    from crushbed.model import Breakage
    from crushbed.physics.contacts import Contacts
    from crushbed.physics.failure import could_fail, evaluate

    rng = np.random.default_rng(7)
    n, m = 40, 240
    disc = np.sort(rng.integers(0, n, m))
    beta = rng.uniform(-180, 180, m)
    fn = rng.uniform(0, 1e9, m)
    fs = rng.uniform(-2e8, 2e8, m)
    b = np.radians(beta)
    c = Contacts(disc, np.full(m, -1), fn, fs, beta, np.stack([np.cos(b), np.sin(b)], 1),
                 np.zeros(m), n)
    r = rng.uniform(5, 20, n)
    x = np.zeros((n, 2))
    for crit in ("max_normal", "max_shear"):
        settings = Breakage(criterion=crit)
        value = evaluate(c, x, r, np.ones(n), settings).value
        # at strength = value every disc fails, so the bound must let every disc through
        assert could_fail(c, r, value, settings).all()
        assert not could_fail(c, r, value * 1e6 + 1e12, settings).any()
