"""Average stress in a disc from its point contacts (thesis Sec. 4.1 and Appendix A; SPEC 5).

Three readings of the same contact forces, all vectorised over every disc of a bed:

1. `plane_sweep`, the thesis's "discrete method" (Sec. 4.1.1, Appendix B.3 subroutine STRESS2),
   reproduced as the listing computes it. Two perpendicular planes through the centre are swept
   through alpha = 0, 9, ..., 90 degrees. Arc 1 is the half rim beta in [alpha - 90, alpha + 90)
   (the half on the side of e_a = (cos a, sin a), the normal of plane 1); arc 2 is
   beta in [alpha, alpha + 180) (the half on the side of e_b = (-sin a, cos a), the normal of
   plane 2). With F1, F2 the resultants of the contact forces on each arc,

       S11 = (FX1 cos a - FX2 sin a)/2R      S12 = (FY1 cos a - FY2 sin a)/2R
       S21 = (FX1 sin a + FX2 cos a)/2R      S22 = (FY1 sin a + FY2 cos a)/2R

   (the listing's formulas; the printed eqs. 4.3-4.4 carry OCR sign errors). Worked out, these
   are the GLOBAL Cartesian components (xx, yx, xy, yy) of the tensor sigma whose tractions on
   the two cut planes are sigma.e_a = F1/2R and sigma.e_b = F2/2R. The thesis reads S11 as
   "stress on plane 1 in direction 1", but the components are never rotated into the plane's
   frame: S11 changes with alpha only through the cos/sin weights and when contacts move from one
   arc to the other. Note that the half-disc resultant is piecewise constant in alpha (it jumps
   only when a cut plane passes a contact), so even a disc between two plates does not give a
   constant S22; see tests/test_stress.py for that case worked by hand.

2. `rotated_sweep`, the rotated-frame reading the thesis's words describe: on the plane with
   normal e_a the traction is F1/2R, so its normal component is F1.e_a/2R and its shear
   component F1.e_b/2R (and likewise for plane 2 with normal e_b and tangent -e_a). This is the
   normal and shear traction on the plane at alpha, which is what a "maximum normal stress on a
   plane" should mean.

3. `love_weber`, the traction (Love-Weber) average of Appendix A: sigma_ij = (1/pi R^2) sum
   (x_i f_j + x_j f_i)/2, symmetric, with principal stresses and maximum in-plane shear.

`shear_resultant_curve` is yet another reading, that of Fig. 5.14 (Sec. 5.5): the shear force on
a central plane swept through 180 degrees.

Sign conventions (SPEC 4): compressive stresses are negative; the force a contact puts on its
disc comes from `Contacts.force_on_disc`.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from crushbed.physics.contacts import Contacts

SWEEP_MODES = ("algebraic", "absolute")

# Differences at round-off level (relative to the disc's total contact force / 2R) count as ties,
# so symmetric loads pick the angle exact arithmetic would, not one chosen by float noise.
_TIE_RTOL = 1e-12


def cos_sin_deg(angle_deg: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """cos and sin of angles in degrees, exact (0, +-1) at multiples of 90 degrees.

    np.cos(pi/2) is 6e-17, not 0; snapping keeps hand-checkable cases (plates, four loads, the
    DELB layout) exact.
    """
    a = np.asarray(angle_deg, dtype=float)
    rad = np.radians(a)
    c, s = np.cos(rad), np.sin(rad)
    q = a / 90.0
    k = np.round(q)
    exact = np.abs(q - k) < 1e-12
    k = np.mod(k, 4).astype(np.int64)
    c = np.where(exact, np.array([1.0, 0.0, -1.0, 0.0])[k], c)
    s = np.where(exact, np.array([0.0, 1.0, 0.0, -1.0])[k], s)
    return c, s


def sweep_angles(increments: int = 10) -> np.ndarray:
    """alpha = 0, 90/increments, ..., 90 degrees (STRESS2: INCANG = 10, ITER = INCANG + 1)."""
    if increments < 1:
        raise ValueError(f"increments must be >= 1, got {increments}")
    return np.arange(increments + 1) * (90.0 / increments)


def _in_arc(beta: np.ndarray, lower: np.ndarray) -> np.ndarray:
    """Mask (M, K): beta in the half-open half rim [lower, lower + 180), angles mod 360."""
    return np.mod(beta[:, None] - lower[None, :], 360.0) < 180.0


def _per_disc(contacts: Contacts, weights: np.ndarray) -> np.ndarray:
    """Sum (M, K) row weights into (N, K) per-disc totals with a single bincount."""
    n = contacts.n_discs
    k = weights.shape[1]
    idx = contacts.disc.astype(np.int64)[:, None] * k + np.arange(k)[None, :]
    return np.bincount(idx.ravel(), weights=weights.ravel(), minlength=n * k).reshape(n, k)


def _arc_resultants(
    contacts: Contacts, alpha: np.ndarray, lower1: np.ndarray, lower2: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """FX1, FY1, FX2, FY2 of shape (N, K): contact forces summed over arc 1 and arc 2."""
    f = contacts.force_on_disc()
    in1 = _in_arc(contacts.beta, lower1)
    in2 = _in_arc(contacts.beta, lower2)
    fx1 = _per_disc(contacts, f[:, :1] * in1)
    fy1 = _per_disc(contacts, f[:, 1:] * in1)
    fx2 = _per_disc(contacts, f[:, :1] * in2)
    fy2 = _per_disc(contacts, f[:, 1:] * in2)
    return fx1, fy1, fx2, fy2


def _has_contacts(contacts: Contacts) -> np.ndarray:
    return np.bincount(contacts.disc.astype(np.int64), minlength=contacts.n_discs) > 0


def _force_scale(contacts: Contacts, radius: np.ndarray) -> np.ndarray:
    """Per-disc sum |F| / 2R, the scale of the S-values, for the round-off tie tolerance."""
    f = contacts.force_on_disc()
    mag = np.bincount(
        contacts.disc.astype(np.int64), weights=np.hypot(f[:, 0], f[:, 1]),
        minlength=contacts.n_discs,
    )
    return mag / (2.0 * radius)


def _pick(values: np.ndarray, tol: np.ndarray, mode: str) -> np.ndarray:
    """Index (N,) of the angle STRESS2 keeps as S11MAX.

    algebraic: `IF(S11.GE.S11MAX)`, so among equal maxima the LATER angle wins.
    absolute: `IF(ABS(S11).GT.ABS(S11MAX))`, so the EARLIER angle wins.
    """
    if mode == "algebraic":
        cand = values >= values.max(axis=1, keepdims=True) - tol[:, None]
        return values.shape[1] - 1 - np.argmax(cand[:, ::-1], axis=1)
    if mode == "absolute":
        a = np.abs(values)
        cand = a >= a.max(axis=1, keepdims=True) - tol[:, None]
        return np.argmax(cand, axis=1)
    raise ValueError(f"mode must be one of {', '.join(SWEEP_MODES)}; got {mode!r}")


@dataclass(frozen=True)
class SweepResult:
    """STRESS2's output for every disc (thesis 4.1.1; SPEC 5.1).

    Attributes:
        s11_max, s12_max, s21_max, s22_max: the S-values at the angle where S11 is largest
            (by `mode`), shape (N,), stress.
        angle_max: that angle (ANGMAX), degrees, shape (N,).
        s11_ave, s12_ave, s21_ave, s22_ave: means over the K swept angles, shape (N,).
        angles: the swept alpha, degrees, shape (K,).
        s11, s12, s21, s22: the full sweep, shape (N, K).
        mode: "algebraic" or "absolute", the S11MAX test used.
    """

    s11_max: np.ndarray
    s12_max: np.ndarray
    s21_max: np.ndarray
    s22_max: np.ndarray
    angle_max: np.ndarray
    s11_ave: np.ndarray
    s12_ave: np.ndarray
    s21_ave: np.ndarray
    s22_ave: np.ndarray
    angles: np.ndarray
    s11: np.ndarray
    s12: np.ndarray
    s21: np.ndarray
    s22: np.ndarray
    mode: str


def plane_sweep(
    contacts: Contacts, radius: np.ndarray, increments: int = 10, mode: str = "algebraic"
) -> SweepResult:
    """The faithful STRESS2 plane sweep for all discs (thesis 4.1.1, Appendix B.3; SPEC 5.1).

    Args:
        contacts: per-disc contact records.
        radius: disc radii, shape (N,).
        increments: INCANG; the sweep has increments + 1 angles from 0 to 90 degrees.
        mode: "algebraic" (S11MAX = largest S11, revision of 10/16/86, ties to the later angle)
            or "absolute" (largest |S11|, the older test, ties to the earlier angle).

    Arc membership is the half-open arcs [alpha - 90, alpha + 90) and [alpha, alpha + 180) taken
    mod 360. (The listing tests arc 2 as `BETA.LT.180.`, which would drop a contact at exactly
    beta = 180, e.g. on a vertical wall to the left, from every arc; the half-open arc keeps it.)
    A disc with no contacts gets zeros everywhere, angle_max included.
    """
    if mode not in SWEEP_MODES:
        raise ValueError(f"mode must be one of {', '.join(SWEEP_MODES)}; got {mode!r}")
    r = np.asarray(radius, dtype=float).reshape(-1)
    alpha = sweep_angles(increments)
    fx1, fy1, fx2, fy2 = _arc_resultants(contacts, alpha, alpha - 90.0, alpha)
    c, s = cos_sin_deg(alpha)
    d = 2.0 * r[:, None]
    s11 = (fx1 * c - fx2 * s) / d
    s12 = (fy1 * c - fy2 * s) / d
    s21 = (fx1 * s + fx2 * c) / d
    s22 = (fy1 * s + fy2 * c) / d

    idx = _pick(s11, _TIE_RTOL * _force_scale(contacts, r), mode)
    rows = np.arange(len(r))
    has = _has_contacts(contacts)

    def at_max(a: np.ndarray) -> np.ndarray:
        return np.where(has, a[rows, idx], 0.0)

    return SweepResult(
        s11_max=at_max(s11), s12_max=at_max(s12), s21_max=at_max(s21), s22_max=at_max(s22),
        angle_max=np.where(has, alpha[idx], 0.0),
        s11_ave=s11.mean(axis=1), s12_ave=s12.mean(axis=1),
        s21_ave=s21.mean(axis=1), s22_ave=s22.mean(axis=1),
        angles=alpha, s11=s11, s12=s12, s21=s21, s22=s22, mode=mode,
    )


@dataclass(frozen=True)
class RotatedSweep:
    """Normal and shear traction on the two swept planes, in each plane's own frame (SPEC 5.1).

    Attributes:
        angles: alpha, degrees, shape (K,).
        normal1, shear1: F1.e_a/2R and F1.e_b/2R, the traction on plane 1 (normal e_a), (N, K).
        normal2, shear2: F2.e_b/2R and F2.(-e_a)/2R, the traction on plane 2 (normal e_b), (N, K).
        normal_max: algebraically largest normal1 over the sweep, shape (N,).
        angle_normal_max: its angle (ties to the later angle, as STRESS2), degrees, (N,).
        shear_abs_max: largest |shear1| over the sweep, shape (N,).
        angle_shear_abs_max: its angle (ties to the earlier angle), degrees, (N,).
    """

    angles: np.ndarray
    normal1: np.ndarray
    shear1: np.ndarray
    normal2: np.ndarray
    shear2: np.ndarray
    normal_max: np.ndarray
    angle_normal_max: np.ndarray
    shear_abs_max: np.ndarray
    angle_shear_abs_max: np.ndarray


def rotated_sweep(contacts: Contacts, radius: np.ndarray, increments: int = 10) -> RotatedSweep:
    """The rotated-frame reading of the STRESS2 sweep (thesis 4.1.1 as worded; SPEC 5.1).

    Same arcs and angles as `plane_sweep`; the half-disc resultants are resolved onto each
    plane's normal and tangent instead of being kept as global x, y components.
    """
    r = np.asarray(radius, dtype=float).reshape(-1)
    alpha = sweep_angles(increments)
    fx1, fy1, fx2, fy2 = _arc_resultants(contacts, alpha, alpha - 90.0, alpha)
    c, s = cos_sin_deg(alpha)
    d = 2.0 * r[:, None]
    normal1 = (fx1 * c + fy1 * s) / d
    shear1 = (-fx1 * s + fy1 * c) / d
    normal2 = (-fx2 * s + fy2 * c) / d
    shear2 = -(fx2 * c + fy2 * s) / d

    scale = _TIE_RTOL * _force_scale(contacts, r)
    rows = np.arange(len(r))
    has = _has_contacts(contacts)
    i_n = _pick(normal1, scale, "algebraic")
    i_s = _pick(shear1, scale, "absolute")
    return RotatedSweep(
        angles=alpha, normal1=normal1, shear1=shear1, normal2=normal2, shear2=shear2,
        normal_max=np.where(has, normal1[rows, i_n], 0.0),
        angle_normal_max=np.where(has, alpha[i_n], 0.0),
        shear_abs_max=np.where(has, np.abs(shear1[rows, i_s]), 0.0),
        angle_shear_abs_max=np.where(has, alpha[i_s], 0.0),
    )


def shear_resultant_curve(
    contacts: Contacts,
    radius: np.ndarray,
    angles_deg: np.ndarray,
    disc: int | None = None,
    per_length: bool = False,
) -> np.ndarray:
    """Shear force on a central plane swept through 180 degrees (thesis Fig. 5.14, Sec. 5.5).

    For each plane angle theta (degrees from +x; the thesis uses [0, 180)), the contact forces
    on the semicircle beta in [theta, theta + 180) (the half on the plane's left, i.e. on the
    side of its normal (-sin theta, cos theta)) are summed and the resultant is resolved along
    the plane's direction (cos theta, sin theta). The thesis plots this as "shear force", so the
    result is a force unless `per_length` divides it by the plane's length 2R.

    Args:
        contacts: per-disc contact records.
        radius: disc radii, shape (N,) (used only with per_length).
        angles_deg: plane angles theta, shape (K,).
        disc: if given, return only this disc's curve, shape (K,).
        per_length: divide by 2R to give a traction.

    Returns:
        shape (N, K), or (K,) for one disc.
    """
    theta = np.atleast_1d(np.asarray(angles_deg, dtype=float))
    f = contacts.force_on_disc()
    inside = _in_arc(contacts.beta, theta)
    fx = _per_disc(contacts, f[:, :1] * inside)
    fy = _per_disc(contacts, f[:, 1:] * inside)
    c, s = cos_sin_deg(theta)
    out = fx * c + fy * s
    if per_length:
        out = out / (2.0 * np.asarray(radius, dtype=float).reshape(-1)[:, None])
    return out if disc is None else out[disc]


@dataclass(frozen=True)
class LoveWeber:
    """The traction (Love-Weber) average stress of each disc (thesis Appendix A; SPEC 5.2).

    Attributes:
        sxx, syy, sxy: components, shape (N,), compressive negative.
        s1, s2: principal stresses, s1 >= s2; s2 is the most compressive (the major principal
            stress of a crushed disc).
        max_shear: (s1 - s2) / 2, the maximum in-plane shear.
        mean: (s1 + s2) / 2.
        angle_major: direction of s2, degrees in (-90, 90] (90 for an isotropic state).
    """

    sxx: np.ndarray
    syy: np.ndarray
    sxy: np.ndarray
    s1: np.ndarray
    s2: np.ndarray
    max_shear: np.ndarray
    mean: np.ndarray
    angle_major: np.ndarray


def love_weber(contacts: Contacts, x: np.ndarray, radius: np.ndarray) -> LoveWeber:
    """sigma_ij = (1 / pi R^2) sum (x_i f_j + x_j f_i) / 2 for every disc (Appendix A, eq. A1-A7).

    Args:
        contacts: per-disc contact records; the contact point is `contacts.point`.
        x: disc centres, shape (N, 2); the lever arm is the contact point minus the centre.
        radius: disc radii, shape (N,); the 2-D "volume" is pi R^2.
    """
    r = np.asarray(radius, dtype=float).reshape(-1)
    centres = np.asarray(x, dtype=float).reshape(-1, 2)
    n = contacts.n_discs
    disc = contacts.disc.astype(np.int64)
    f = contacts.force_on_disc()
    arm = contacts.point - centres[disc]
    area = np.pi * r**2

    def total(w: np.ndarray) -> np.ndarray:
        return np.bincount(disc, weights=w, minlength=n) / area

    sxx = total(arm[:, 0] * f[:, 0])
    syy = total(arm[:, 1] * f[:, 1])
    sxy = total(0.5 * (arm[:, 0] * f[:, 1] + arm[:, 1] * f[:, 0]))
    mean = 0.5 * (sxx + syy)
    rad = np.hypot(0.5 * (sxx - syy), sxy)
    # 0.5*atan2 gives the direction of s1 in (-90, 90]; s2 is perpendicular to it.
    a1 = 0.5 * np.degrees(np.arctan2(2.0 * sxy, sxx - syy))
    a2 = a1 + 90.0
    a2 = np.where(a2 > 90.0, a2 - 180.0, a2)
    # An isotropic state has no principal direction; report 90 rather than round-off noise.
    a2 = np.where(rad <= 1e-12 * np.abs(mean), 90.0, a2)
    return LoveWeber(
        sxx=sxx, syy=syy, sxy=sxy, s1=mean + rad, s2=mean - rad, max_shear=rad, mean=mean,
        angle_major=a2,
    )


def stress_report(beta, fn, fs, radius: float, mode: str = "algebraic") -> dict:
    """Every stress reading of one disc from a table of contacts (as thesis Table 5.1).

    Args:
        beta: contact angles, degrees; fn: normal forces (compressive positive); fs: shear
            forces along the disc's counter-clockwise tangent.
        radius: the disc's radius.
        mode: the S11MAX test of the faithful sweep.

    Returns:
        A JSON-ready dict of plain floats: the STRESS2 results (s11_max.., angle_max, s11_ave..,
        the per-angle `sweep`), the `rotated` reading, the `love_weber` tensor and its
        `principal` values, and `max_shear_criterion` = |S11MAX - S22MAX| (eq. 4.6).
        `Contacts.from_table` puts the contact points on the rim, so Love-Weber uses the
        centre (0, 0).
    """
    c = Contacts.from_table(beta, fn, fs, radius)
    r = np.array([float(radius)])
    sw = plane_sweep(c, r, mode=mode)
    rot = rotated_sweep(c, r)
    lw = love_weber(c, np.zeros((1, 2)), r)
    f = float
    return {
        "radius": f(radius),
        "mode": mode,
        "s11_max": f(sw.s11_max[0]), "s12_max": f(sw.s12_max[0]),
        "s21_max": f(sw.s21_max[0]), "s22_max": f(sw.s22_max[0]),
        "angle_max": f(sw.angle_max[0]),
        "s11_ave": f(sw.s11_ave[0]), "s12_ave": f(sw.s12_ave[0]),
        "s21_ave": f(sw.s21_ave[0]), "s22_ave": f(sw.s22_ave[0]),
        "max_shear_criterion": f(abs(sw.s11_max[0] - sw.s22_max[0])),
        "sweep": [
            {"angle": f(a), "s11": f(sw.s11[0, k]), "s12": f(sw.s12[0, k]),
             "s21": f(sw.s21[0, k]), "s22": f(sw.s22[0, k])}
            for k, a in enumerate(sw.angles)
        ],
        "rotated": {
            "normal_max": f(rot.normal_max[0]),
            "angle_normal_max": f(rot.angle_normal_max[0]),
            "shear_abs_max": f(rot.shear_abs_max[0]),
            "angle_shear_abs_max": f(rot.angle_shear_abs_max[0]),
            "sweep": [
                {"angle": f(a), "normal1": f(rot.normal1[0, k]), "shear1": f(rot.shear1[0, k]),
                 "normal2": f(rot.normal2[0, k]), "shear2": f(rot.shear2[0, k])}
                for k, a in enumerate(rot.angles)
            ],
        },
        "love_weber": {"sxx": f(lw.sxx[0]), "syy": f(lw.syy[0]), "sxy": f(lw.sxy[0])},
        "principal": {
            "s1": f(lw.s1[0]), "s2": f(lw.s2[0]), "max_shear": f(lw.max_shear[0]),
            "mean": f(lw.mean[0]), "angle_major": f(lw.angle_major[0]),
        },
    }
