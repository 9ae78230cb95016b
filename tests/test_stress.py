"""Average stress in a disc (thesis 4.1, Appendix A, Appendix B.3 STRESS2; SPEC 5).

The expected values are worked by hand from the listing's arcs and formulas; see the comments.
"""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from crushbed.physics.contacts import Contacts
from crushbed.physics.stress import (
    love_weber,
    plane_sweep,
    rotated_sweep,
    shear_resultant_curve,
    stress_report,
)

ALPHAS = np.arange(11) * 9.0


def one_disc(beta, fn, fs, radius=1.0):
    c = Contacts.from_table(beta, fn, fs, radius)
    return c, np.array([float(radius)])


def many_discs(tables, radii, centres):
    """One Contacts for several discs, each from a (beta, fn, fs) table; empty tables allowed."""
    disc, beta, fn, fs, point = [], [], [], [], []
    for i, (b, n, s) in enumerate(tables):
        b = np.asarray(b, float)
        disc += [i] * len(b)
        beta += list(b)
        fn += list(n)
        fs += list(s)
        rad = np.radians(b)
        point += list(centres[i] + radii[i] * np.stack([np.cos(rad), np.sin(rad)], 1))
    m = len(disc)
    return Contacts(
        np.array(disc, np.int64), np.full(m, -1, np.int64), np.array(fn, float),
        np.array(fs, float), np.array(beta, float), np.array(point, float).reshape(-1, 2),
        np.zeros(m), len(tables),
    )


# --- a disc between two plates: Fn = P at beta = 90 and -90 ------------------------------------

P, R = 3.0, 2.0


def test_plates_faithful_sweep_by_hand():
    """Forces on the disc: (0, -P) at the top, (0, +P) at the bottom; FX = 0 everywhere.

    alpha = 0: arc 1 = [-90, 90) holds only the bottom contact, F1 = (0, +P); arc 2 = [0, 180)
    holds the top, F2 = (0, -P): S12 = +P/2R, S22 = -P/2R.
    0 < alpha < 90: arc 1 holds the top only, arc 2 the top only (-90 = 270 is outside
    [alpha, alpha + 180)): F1 = F2 = (0, -P), S12 = -P (cos a - sin a)/2R,
    S22 = -P (sin a + cos a)/2R (not constant: -P sqrt(2)/2R at 45).
    alpha = 90: arc 1 = [0, 180) top only, arc 2 = [90, 270) top only: S12 = P/2R, S22 = -P/2R.
    """
    c, r = one_disc([90.0, -90.0], [P, P], [0.0, 0.0], R)
    sw = plane_sweep(c, r)
    a = np.radians(ALPHAS)
    s12 = -P * (np.cos(a) - np.sin(a)) / (2 * R)
    s22 = -P * (np.sin(a) + np.cos(a)) / (2 * R)
    s12[0], s22[0] = P / (2 * R), -P / (2 * R)
    np.testing.assert_allclose(sw.s11[0], 0.0, atol=1e-12)
    np.testing.assert_allclose(sw.s21[0], 0.0, atol=1e-12)
    np.testing.assert_allclose(sw.s12[0], s12, atol=1e-12)
    np.testing.assert_allclose(sw.s22[0], s22, atol=1e-12)
    assert sw.s22[0, 5] == pytest.approx(-P * math.sqrt(2) / (2 * R))
    # S11 = 0 at every angle: the algebraic test (>=) keeps the last angle, 90.
    assert sw.angle_max[0] == 90.0
    assert sw.s22_max[0] == pytest.approx(-P / (2 * R))
    assert sw.s12_max[0] == pytest.approx(P / (2 * R))
    assert sw.s22_ave[0] == pytest.approx(s22.mean())


def test_plates_rotated_normal_at_90_is_the_load():
    c, r = one_disc([90.0, -90.0], [P, P], [0.0, 0.0], R)
    rot = rotated_sweep(c, r)
    k90 = 10
    assert rot.normal1[0, k90] == pytest.approx(-P / (2 * R))
    assert rot.shear1[0, k90] == pytest.approx(0.0, abs=1e-12)
    # Plane 1 at alpha = 0 is the vertical plane x = 0: no force crosses it along x.
    assert rot.normal1[0, 0] == pytest.approx(0.0, abs=1e-12)
    # The load puts no tension on any plane: normal1 = -P sin(a)/2R for a > 0 and 0 at a = 0
    # (F1 then lies along plane 1), so the largest normal traction is 0, at alpha = 0.
    assert rot.normal_max[0] == pytest.approx(0.0, abs=1e-12)
    assert rot.angle_normal_max[0] == 0.0
    np.testing.assert_allclose(rot.normal1[0, 1:], -P * np.sin(np.radians(ALPHAS[1:])) / (2 * R))


def test_plates_love_weber():
    c, r = one_disc([90.0, -90.0], [P, P], [0.0, 0.0], R)
    lw = love_weber(c, np.zeros((1, 2)), r)
    # sigma_yy = (1/pi R^2) [R (-P) + (-R) P] = -2P/(pi R)
    assert lw.syy[0] == pytest.approx(-2 * P / (math.pi * R))
    assert lw.sxx[0] == pytest.approx(0.0, abs=1e-12)
    assert lw.sxy[0] == pytest.approx(0.0, abs=1e-12)
    assert lw.s2[0] == pytest.approx(lw.syy[0])
    assert lw.s1[0] == pytest.approx(0.0, abs=1e-12)
    assert lw.max_shear[0] == pytest.approx(P / (math.pi * R))
    assert lw.angle_major[0] == pytest.approx(90.0)


@pytest.mark.parametrize("theta", [-60.0, 0.0, 30.0, 75.0])
def test_love_weber_major_direction_follows_the_load(theta):
    c, r = one_disc([theta, theta + 180.0], [P, P], [0.0, 0.0], R)
    lw = love_weber(c, np.zeros((1, 2)), r)
    assert lw.angle_major[0] == pytest.approx(theta)
    assert lw.s2[0] == pytest.approx(-2 * P / (math.pi * R))


def test_love_weber_pure_shear_by_hand():
    """Shear-only contacts at 0, 180, 90, -90 with Fs = q, q, -q, -q put forces (0, q), (0, -q),
    (q, 0), (-q, 0) on the disc: pure shear, sxy = (1/pi R^2) 4 R q / 2 = 2q/(pi R), no moment.
    The principal stresses are +-2q/(pi R) with the compressive one along -45 degrees."""
    q = 1.5
    c, r = one_disc([0.0, 180.0, 90.0, -90.0], [0.0] * 4, [q, q, -q, -q], R)
    lw = love_weber(c, np.zeros((1, 2)), r)
    assert lw.sxy[0] == pytest.approx(2 * q / (math.pi * R))
    assert lw.sxx[0] == pytest.approx(0.0, abs=1e-12)
    assert lw.syy[0] == pytest.approx(0.0, abs=1e-12)
    assert lw.s2[0] == pytest.approx(-2 * q / (math.pi * R))
    assert lw.mean[0] == pytest.approx(0.0, abs=1e-12)
    assert lw.angle_major[0] == pytest.approx(-45.0)


def test_love_weber_is_symmetrised():
    """A couple (Fs = q at 0 and 180) is not in equilibrium; the average keeps only the
    symmetric part: sxy = (1/pi R^2) (R q + R q)/2 = q/(pi R)."""
    q = 2.0
    c, r = one_disc([0.0, 180.0], [0.0, 0.0], [q, q], R)
    lw = love_weber(c, np.zeros((1, 2)), r)
    assert lw.sxy[0] == pytest.approx(q / (math.pi * R))


def test_love_weber_uses_the_disc_centre():
    """Moving the disc (centre and contact points together) leaves its stress unchanged."""
    beta = np.array([10.0, 130.0, -100.0])
    fn, fs = np.array([2.0, 1.0, 3.0]), np.array([0.5, -0.2, 0.1])
    here = many_discs([(beta, fn, fs)], [R], np.array([[0.0, 0.0]]))
    there = many_discs([(beta, fn, fs)], [R], np.array([[40.0, -7.0]]))
    a = love_weber(here, np.array([[0.0, 0.0]]), np.array([R]))
    b = love_weber(there, np.array([[40.0, -7.0]]), np.array([R]))
    for key in ("sxx", "syy", "sxy"):
        assert getattr(b, key)[0] == pytest.approx(getattr(a, key)[0])


# --- four equal loads at 0, 90, 180, -90: hydrostatic -----------------------------------------


def test_four_loads_hydrostatic():
    """alpha = 0: F1 = F(-90) + F(0) = (-P, P), F2 = F(0) + F(90) = (-P, -P);
    0 < alpha <= 90: F1 = F(0) + F(90) = (-P, -P), F2 = F(90) + F(180) = (P, -P).
    So S11 = S22 = -P/2R at 0 and 90 and -P (cos a + sin a)/2R between: the algebraic maximum
    is -P/2R, reached at 0 and 90, and the tie goes to 90.
    """
    c, r = one_disc([0.0, 90.0, 180.0, -90.0], [P] * 4, [0.0] * 4, R)
    sw = plane_sweep(c, r)
    a = np.radians(ALPHAS)
    s11 = -P * (np.cos(a) + np.sin(a)) / (2 * R)
    s11[0] = -P / (2 * R)
    np.testing.assert_allclose(sw.s11[0], s11, atol=1e-12)
    np.testing.assert_allclose(sw.s22[0], s11, atol=1e-12)
    assert sw.angle_max[0] == 90.0
    assert sw.s11_max[0] == pytest.approx(-P / (2 * R))
    assert sw.s12_max[0] == pytest.approx(P / (2 * R))
    assert sw.s21_max[0] == pytest.approx(-P / (2 * R))
    assert abs(sw.s11_max[0] - sw.s22_max[0]) == pytest.approx(0.0, abs=1e-12)

    lw = love_weber(c, np.zeros((1, 2)), r)
    assert lw.sxy[0] == pytest.approx(0.0, abs=1e-12)
    assert lw.sxx[0] == pytest.approx(lw.syy[0])
    assert lw.sxx[0] == pytest.approx(-2 * P / (math.pi * R))
    assert lw.max_shear[0] == pytest.approx(0.0, abs=1e-12)


# --- a hand-worked case with shear forces -------------------------------------------------------


def test_shear_forces_by_hand():
    """Contact A: beta = 30, Fn = 3, Fs = 1; contact B: beta = -120, Fn = 2, Fs = -0.5; R = 2.

    FX = -Fn cos b - Fs sin b, FY = -Fn sin b + Fs cos b.
    Arc 1 [a-90, a+90) holds A for every alpha in [0, 90] and never B.
    Arc 2 [a, a+180) holds A while alpha <= 30 and B (= 240) once alpha > 60.
    """
    rad = 2.0
    c30, s30 = math.cos(math.radians(30)), math.sin(math.radians(30))
    cb, sb = math.cos(math.radians(-120)), math.sin(math.radians(-120))
    fa = (-3 * c30 - 1 * s30, -3 * s30 + 1 * c30)  # (-3.098, -0.634)
    fb = (-2 * cb + 0.5 * sb, -2 * sb - 0.5 * cb)  # (0.567, 1.982)
    assert fa[0] == pytest.approx(-3.0981, abs=1e-4) and fb[1] == pytest.approx(1.9821, abs=1e-4)

    c, r = one_disc([30.0, -120.0], [3.0, 2.0], [1.0, -0.5], rad)
    sw = plane_sweep(c, r)
    rot = rotated_sweep(c, r)
    for k, alpha in enumerate(ALPHAS):
        f1 = fa
        f2 = fa if alpha <= 30 else ((0.0, 0.0) if alpha <= 60 else fb)
        ca, sa = math.cos(math.radians(alpha)), math.sin(math.radians(alpha))
        d = 2 * rad
        assert sw.s11[0, k] == pytest.approx((f1[0] * ca - f2[0] * sa) / d, abs=1e-12)
        assert sw.s12[0, k] == pytest.approx((f1[1] * ca - f2[1] * sa) / d, abs=1e-12)
        assert sw.s21[0, k] == pytest.approx((f1[0] * sa + f2[0] * ca) / d, abs=1e-12)
        assert sw.s22[0, k] == pytest.approx((f1[1] * sa + f2[1] * ca) / d, abs=1e-12)
        assert rot.normal1[0, k] == pytest.approx((f1[0] * ca + f1[1] * sa) / d, abs=1e-12)
        assert rot.shear1[0, k] == pytest.approx((-f1[0] * sa + f1[1] * ca) / d, abs=1e-12)
        assert rot.normal2[0, k] == pytest.approx((-f2[0] * sa + f2[1] * ca) / d, abs=1e-12)
        assert rot.shear2[0, k] == pytest.approx(-(f2[0] * ca + f2[1] * sa) / d, abs=1e-12)
    # The algebraically largest S11 is at alpha = 90 with F2 = B: (-FX_B)/2R = -0.567/4.
    k = int(np.argmax(sw.s11[0]))
    assert ALPHAS[k] == 90.0 and sw.angle_max[0] == 90.0
    assert sw.s11_max[0] == pytest.approx(-fb[0] / (2 * rad))


def test_faithful_and_rotated_agree_at_alpha_zero():
    """At alpha = 0 the plane frame is the global frame: S11 = normal1, S12 = shear1."""
    c, r = one_disc([30.0, -120.0, 100.0], [3.0, 2.0, 1.5], [1.0, -0.5, 0.3], 1.5)
    sw, rot = plane_sweep(c, r), rotated_sweep(c, r)
    assert sw.s11[0, 0] == pytest.approx(rot.normal1[0, 0])
    assert sw.s12[0, 0] == pytest.approx(rot.shear1[0, 0])
    assert sw.s22[0, 0] == pytest.approx(rot.normal2[0, 0])
    # ... but not in general: at 45 degrees the faithful S11 is not the normal traction.
    assert abs(sw.s11[0, 5] - rot.normal1[0, 5]) > 1e-3


# --- S11MAX: algebraic vs absolute --------------------------------------------------------------


def test_tie_breaking_algebraic_later_absolute_earlier():
    """Four equal loads: S11 = -P/2R at 0 and 90 (the algebraic maximum, tie -> 90) and most
    negative, -sqrt(2) P/2R, at 45 (the absolute maximum)."""
    c, r = one_disc([0.0, 90.0, 180.0, -90.0], [P] * 4, [0.0] * 4, R)
    alg = plane_sweep(c, r, mode="algebraic")
    ab = plane_sweep(c, r, mode="absolute")
    assert alg.angle_max[0] == 90.0
    assert ab.angle_max[0] == 45.0
    assert ab.s11_max[0] == pytest.approx(-P * math.sqrt(2) / (2 * R))
    assert alg.mode == "algebraic" and ab.mode == "absolute"
    # Plates: S11 = 0 at every angle, so the algebraic test keeps 90 and the absolute keeps 0.
    c2, r2 = one_disc([90.0, -90.0], [P, P], [0.0, 0.0], R)
    assert plane_sweep(c2, r2, mode="algebraic").angle_max[0] == 90.0
    assert plane_sweep(c2, r2, mode="absolute").angle_max[0] == 0.0


def test_absolute_picks_the_compressive_extreme():
    """One contact at beta = 45, force (-q, -q), q = P/sqrt 2. It is in arc 1 always and in arc
    2 while alpha <= 45: S11 = -q (cos a - sin a)/2R there, -q cos a/2R after. The algebraic
    maximum is 0 (at 45 and 90 -> 90); the absolute maximum is -q/2R at 0."""
    c, r = one_disc([45.0], [P], [0.0], R)
    q = P / math.sqrt(2)
    alg = plane_sweep(c, r, mode="algebraic")
    ab = plane_sweep(c, r, mode="absolute")
    assert alg.s11_max[0] == pytest.approx(0.0, abs=1e-12) and alg.angle_max[0] == 90.0
    assert ab.s11_max[0] == pytest.approx(-q / (2 * R)) and ab.angle_max[0] == 0.0


def test_bad_mode_rejected():
    c, r = one_disc([0.0], [1.0], [0.0])
    with pytest.raises(ValueError):
        plane_sweep(c, r, mode="biggest")


# --- vectorisation ------------------------------------------------------------------------------


def test_multi_disc_equals_per_disc():
    rng = np.random.default_rng(7)
    tables, radii = [], rng.uniform(5, 20, 6)
    for i in range(6):
        m = 0 if i == 3 else int(rng.integers(1, 7))
        tables.append((rng.uniform(-180, 180, m), rng.uniform(0, 10, m), rng.uniform(-2, 2, m)))
    centres = rng.uniform(0, 100, (6, 2))
    allc = many_discs(tables, radii, centres)
    for mode in ("algebraic", "absolute"):
        sw = plane_sweep(allc, radii, mode=mode)
        for i in range(6):
            one = plane_sweep(allc.of_disc(i), radii, mode=mode)
            for key in ("s11_max", "s12_max", "s21_max", "s22_max", "angle_max", "s11_ave",
                        "s22_ave"):
                assert getattr(sw, key)[i] == pytest.approx(getattr(one, key)[i])
            np.testing.assert_allclose(sw.s12[i], one.s12[i])
    rot = rotated_sweep(allc, radii)
    lw = love_weber(allc, centres, radii)
    for i in range(6):
        ro = rotated_sweep(allc.of_disc(i), radii)
        lo = love_weber(allc.of_disc(i), centres, radii)
        assert rot.normal_max[i] == pytest.approx(ro.normal_max[i])
        assert rot.shear_abs_max[i] == pytest.approx(ro.shear_abs_max[i])
        assert lw.s2[i] == pytest.approx(lo.s2[i])
        assert lw.angle_major[i] == pytest.approx(lo.angle_major[i])
    # The disc with no contacts gets zeros.
    assert sw.s11_max[3] == 0.0 and sw.angle_max[3] == 0.0 and lw.sxx[3] == 0.0
    assert not np.any(sw.s11[3])


def test_rotated_is_a_rotation_of_the_resultants():
    """normal1^2 + shear1^2 = |F1|^2/(2R)^2 at every angle, whatever the frame."""
    beta = np.array([10.0, 130.0, -100.0, -20.0])
    c, r = one_disc(beta, [2.0, 1.0, 3.0, 0.5], [0.5, -0.2, 0.1, 0.0], 1.7)
    sw, rot = plane_sweep(c, r), rotated_sweep(c, r)
    # |F1|^2 is also recoverable from the faithful components: (S11, S12) rotated back.
    a = np.radians(sw.angles)
    # S11 = (FX1 c - FX2 s)/2R, S21 = (FX1 s + FX2 c)/2R  ->  FX1/2R = S11 c + S21 s.
    fx1 = sw.s11[0] * np.cos(a) + sw.s21[0] * np.sin(a)
    fy1 = sw.s12[0] * np.cos(a) + sw.s22[0] * np.sin(a)
    np.testing.assert_allclose(rot.normal1[0] ** 2 + rot.shear1[0] ** 2, fx1**2 + fy1**2)


# --- Fig. 5.14 curve ----------------------------------------------------------------------------


def test_shear_resultant_curve_plates():
    """Plates: the semicircle [theta, theta + 180) holds the top contact, force (0, -P), for
    theta in [0, 90] and the bottom one, (0, +P), for theta in (90, 180); resolved along
    (cos theta, sin theta) that is -P sin theta, then +P sin theta."""
    c, r = one_disc([90.0, -90.0], [P, P], [0.0, 0.0], R)
    theta = np.arange(0.0, 180.0, 15.0)
    curve = shear_resultant_curve(c, r, theta, disc=0)
    t = np.radians(theta)
    expected = np.where(theta <= 90, -P * np.sin(t), P * np.sin(t))
    np.testing.assert_allclose(curve, expected, atol=1e-12)
    # The largest shear magnitude is on the plane through the loads (90 degrees, cf. the thesis's
    # discs A and B, whose planes of maximum shear are at 86 and 93 degrees).
    assert theta[np.argmax(np.abs(curve))] == 90.0
    per = shear_resultant_curve(c, r, theta, per_length=True)
    np.testing.assert_allclose(per[0], expected / (2 * R), atol=1e-12)


# --- stress_report ------------------------------------------------------------------------------


def test_stress_report_matches_plane_sweep():
    beta, fn, fs = [170.0, -75.2, -102.7, 0.0], [39.8, 98.1, 17.3, -0.9], [1.2, 2.2, -1.8, -1.6]
    rep = stress_report(beta, fn, fs, 15.0)
    json.dumps(rep)  # JSON-ready: plain floats, lists and dicts only
    for key in ("s11_max", "s12_max", "s21_max", "s22_max", "angle_max", "s11_ave", "s12_ave",
                "s21_ave", "s22_ave", "mode", "sweep", "rotated", "love_weber", "principal",
                "max_shear_criterion"):
        assert key in rep
    c, r = one_disc(beta, fn, fs, 15.0)
    sw = plane_sweep(c, r)
    assert rep["s11_max"] == pytest.approx(sw.s11_max[0])
    assert rep["s22_max"] == pytest.approx(sw.s22_max[0])
    assert rep["angle_max"] == sw.angle_max[0]
    assert rep["max_shear_criterion"] == pytest.approx(abs(sw.s11_max[0] - sw.s22_max[0]))
    assert [row["angle"] for row in rep["sweep"]] == list(ALPHAS)
    assert rep["sweep"][4]["s21"] == pytest.approx(sw.s21[0, 4])
    lw = love_weber(c, np.zeros((1, 2)), r)
    assert rep["love_weber"]["sxy"] == pytest.approx(lw.sxy[0])
    assert rep["principal"]["s1"] >= rep["principal"]["s2"]
    assert rep["rotated"]["normal_max"] == pytest.approx(rotated_sweep(c, r).normal_max[0])
    absolute = stress_report(beta, fn, fs, 15.0, mode="absolute")
    assert absolute["mode"] == "absolute"
    assert abs(absolute["s11_max"]) >= abs(rep["s11_max"]) - 1e-12
