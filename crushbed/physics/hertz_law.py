"""The Hertz-Mindlin contact law (issue 25): a registered contact law of
crushbed.physics.contact_laws, beside BALL's linear one (linear_law).

What Hertz means in 2-D here: **discs as spheres in a monolayer**, the contact of two spheres
of the discs' radii, as LAMMPS's 2-D granular styles and PFC2D's Hertz model take it. The
masses stay the discs' (pi r^2 times the areal density, as LAMMPS's `set density/disc` gives
them). The other reading, discs as cylinders of unit thickness, is a line contact whose
overlap is an implicit, nearly linear function of the force with a logarithmic term (no
closed-form force, so no exact stored energy), and neither LAMMPS nor PFC2D runs it; with
spheres the LAMMPS engine can map the law to `hertz/material`, so a cross-check compares like
with like.

Bodies a and b of Young's moduli E and Poisson's ratios nu (Material.young, .poisson), at
overlap d with effective radius R* (r_a r_b / (r_a + r_b); a wall: the disc's radius), contact
radius a = sqrt(R* d):

- E* = 1 / ((1 - nu_a^2) / E_a + (1 - nu_b^2) / E_b), G* = 1 / ((2 - nu_a) / G_a
  + (2 - nu_b) / G_b), G = E / (2 (1 + nu)) (LAMMPS's mixing);
- the normal spring fn = 4/3 E* a d (Hertz; LAMMPS `hertz/material`), its stiffness
  d fn / d d = 2 E* a, its energy 2/5 fn d;
- the shear spring, incremental in force as LAMMPS's `tangential mindlin_rescale/force`
  (Mindlin's stiffness k_t = 8 G* a; Thornton et al. 2013): when the contact shrinks (a below
  the step before's a0, from the normal spring then) the old force is first scaled by a / a0
  (Mindlin-Deresiewicz unloading); then fs = fs_old + k_t vt h, held to the Coulomb limit
  mu fn + c as the linear law holds it (mu, c the smaller of the two bodies');
- dashpots after Tsuji et al. (1992), as LAMMPS's `damping tsuji`: c_n = beta sqrt(m* fn / d),
  c_s = beta sqrt(m* k_t) (none while slipping), beta = sqrt(2) alpha(e) with alpha the
  polynomial fit of Marshall (2009, eq. 53). The law has no length or time scale of its own,
  so its restitution is the same at every impact speed. e is the restitution the linear law
  has at the scene's `damping.contact` (linear_law.restitution), so both laws rebound alike;
- what is lost: slip's |fs| (|trial| - |fs|) / k_t, and the shear spring's energy
  fs^2 / (2 k_t) that the step's change of k_t and the unloading rescale take away (both only
  ever lower it: on loading k_t grows, on unloading the force shrinks with a);
- the springs store 2/5 fn d + fs (fs + k_t vt h) / (2 k_t), the linear law's form for the
  shear spring.

The FRAC step rule (thesis 5.2) takes this law's stiffness at an overlap of STEP_OVERLAP of the
lightest disc's radius against a rigid body (the stiffest contact it can have): the stiffness
grows as sqrt(d), so at FRAC 0.2 (a step a fifth of the undamped limit) the step stays stable to
overlaps 25^2 = 625 times larger, far beyond the overlap that stops a run.

`Kernel` holds the law as scalar functions numba compiles into the ball engine's loop; the
module's functions are their numpy reference (tests/test_contact_laws.py holds them together).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import NamedTuple

import numpy as np
from numba.extending import register_jitable

from crushbed.model import Material
from crushbed.physics import contact_laws, linear_law

#: the columns of the parameter tables (Material fields), and their indices
COLUMNS = ("young", "poisson", "friction", "cohesion")
E, NU, MU, COH = range(4)
#: the overlap, as a fraction of the lightest disc's radius, of the step rule's stiffness
STEP_OVERLAP = 0.1


class HertzMindlin(NamedTuple):
    """The law's scalars in compiled code (its type names the law there)."""

    beta: float  # Tsuji's damping factor, sqrt(2) alpha(e)


def tsuji_beta(e: float) -> float:
    """sqrt(2) alpha(e): Marshall's (2009, eq. 53) fit of Tsuji's damping factor for a
    restitution e, as LAMMPS's `damping tsuji` takes it (0 for e >= 1: no dashpot)."""
    if e >= 1.0:
        return 0.0
    alpha = (1.2728 - 4.2783 * e + 11.087 * e**2 - 22.348 * e**3 + 27.467 * e**4
             - 18.022 * e**5 + 4.8218 * e**6)
    return math.sqrt(2.0) * alpha


def _settings(damping) -> HertzMindlin:
    return HertzMindlin(tsuji_beta(linear_law.restitution(float(damping.contact))))


@register_jitable
def _moduli(pa, a, pb, b):
    """-> (E*, G*) of the contact of rows a of pa and b of pb (compiled with the kernel)."""
    ea, na, eb, nb = pa[a, E], pa[a, NU], pb[b, E], pb[b, NU]
    e_star = 1.0 / ((1.0 - na * na) / ea + (1.0 - nb * nb) / eb)
    g_star = 1.0 / (2.0 * (2.0 - na) * (1.0 + na) / ea + 2.0 * (2.0 - nb) * (1.0 + nb) / eb)
    return e_star, g_star


class Kernel:
    """The law for numba: pa, pb are parameter tables (rows of COLUMNS), a and b the rows of
    the contact's two bodies (a the disc, b the disc, wall or roller it touches)."""

    @staticmethod
    def contact(law, pa, a, pb, b, d, reff, vn, vt, mstar, fs_old, fn_old, h):
        """-> (fn, fs, fn_total, fs_total, c_n, c_s, loss), as linear_law.Kernel.contact; loss
        is slip's and the shear spring's (the module's docstring)."""
        e_star, g_star = _moduli(pa, a, pb, b)
        rad = math.sqrt(reff * d)
        fn = 4.0 / 3.0 * e_star * rad * d
        k_t = 8.0 * g_star * rad
        loss = 0.0
        if fn_old > 0.0 and fs_old != 0.0:
            # the contact radius of the step before, from its normal spring
            d0 = (fn_old / (4.0 / 3.0 * e_star * math.sqrt(reff))) ** (2.0 / 3.0)
            rad0 = math.sqrt(reff * d0)
            loss = fs_old * fs_old / (2.0 * 8.0 * g_star * rad0)  # the spring's energy then
            if d <= 0.0:  # (below) all of it goes as the contact does
                return 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, loss
            kept = fs_old * rad / rad0 if rad < rad0 else fs_old
            loss -= kept * kept / (2.0 * k_t)
            fs_old = kept
        if d <= 0.0:
            # two discs whose distance rounds to their radii's sum touch with no area: the
            # law carries nothing (its dashpot's sqrt(m* fn / d) would be 0 / 0)
            return 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, loss
        fs, slip, over = contact_laws.coulomb(fs_old + k_t * vt * h, fn, pa, a, pb, b, MU, COH)
        c_n = law.beta * math.sqrt(mstar * fn / d)
        c_s = 0.0 if slip else law.beta * math.sqrt(mstar * k_t)
        if over > 0.0:
            loss += abs(fs) * over / k_t
        return fn, fs, fn - c_n * vn, fs + c_s * vt, c_n, c_s, loss

    @staticmethod
    def stored(law, pa, a, pb, b, fn, fs, d, reff, vt, h):
        """The energy in the springs of a contact of forces fn, fs at overlap d and shear
        velocity vt now."""
        g_star = _moduli(pa, a, pb, b)[1]
        k_t = 8.0 * g_star * math.sqrt(reff * max(d, 0.0))
        shear = fs * (fs + k_t * vt * h) / (2.0 * k_t) if k_t > 0.0 else 0.0
        return 0.4 * fn * d + shear

    @staticmethod
    def normal_stiffness(law, pa, a, pb, b, d, reff):
        """d fn / d d = 2 E* a."""
        return 2.0 * _moduli(pa, a, pb, b)[0] * math.sqrt(reff * max(d, 0.0))


def moduli(pa, pb) -> tuple[np.ndarray, np.ndarray]:
    """(E*, G*) of contacts of parameter rows pa, pb (..., 4)."""
    pa, pb = np.asarray(pa, float), np.asarray(pb, float)
    ea, na, eb, nb = pa[..., E], pa[..., NU], pb[..., E], pb[..., NU]
    e_star = 1.0 / ((1.0 - na * na) / ea + (1.0 - nb * nb) / eb)
    g_star = 1.0 / (2.0 * (2.0 - na) * (1.0 + na) / ea + 2.0 * (2.0 - nb) * (1.0 + nb) / eb)
    return e_star, g_star


def force(law, pa, pb, d, reff, vn, vt, mstar, fs_old, fn_old, h):
    """Kernel.contact on arrays (the rows pa, pb (..., 4); the rest arrays of the contacts)."""
    pa, pb = np.asarray(pa, float), np.asarray(pb, float)
    e_star, g_star = moduli(pa, pb)
    rad = np.sqrt(reff * d)
    fn = 4.0 / 3.0 * e_star * rad * d
    k_t = 8.0 * g_star * rad
    before = (fn_old > 0.0) & (fs_old != 0.0)
    with np.errstate(divide="ignore", invalid="ignore"):
        d0 = np.where(before, (fn_old / (4.0 / 3.0 * e_star * np.sqrt(reff))) ** (2.0 / 3.0), 1)
        rad0 = np.sqrt(reff * d0)
        kept = np.where(before & (rad < rad0), fs_old * rad / rad0, fs_old)
        loss = np.where(before, fs_old * fs_old / (2.0 * 8.0 * g_star * rad0)
                        - kept * kept / (2.0 * k_t), 0.0)
    trial = kept + k_t * vt * h
    fmax = np.minimum(pa[..., MU], pb[..., MU]) * fn + np.minimum(pa[..., COH], pb[..., COH])
    slip = np.abs(trial) > fmax
    fs = np.where(slip, np.copysign(fmax, trial), trial)
    with np.errstate(divide="ignore", invalid="ignore"):
        c_n = law.beta * np.sqrt(mstar * fn / d)
        c_s = np.where(slip, 0.0, law.beta * np.sqrt(mstar * k_t))
        over = np.abs(trial) - np.abs(fs)
        loss = loss + np.where(over > 0.0, np.abs(fs) * over / k_t, 0.0)
    # no overlap (a distance rounded to the radii's sum): nothing carried, the old shear
    # spring's energy lost (Kernel.contact)
    touch = np.asarray(d, float) > 0.0
    gone = np.where(before, fs_old * fs_old / (2.0 * 8.0 * g_star * rad0), 0.0)
    out = (fn, fs, fn - c_n * vn, fs + c_s * vt, c_n, c_s)
    return (*(np.where(touch, v, 0.0) for v in out), np.where(touch, loss, gone))


def normal_force(pa, pb, d, r_eff):
    d = np.maximum(np.asarray(d, float), 0.0)
    return 4.0 / 3.0 * moduli(pa, pb)[0] * np.sqrt(r_eff * d) * d


def normal_energy(pa, pb, d, r_eff):
    return 0.4 * normal_force(pa, pb, d, r_eff) * np.maximum(np.asarray(d, float), 0.0)


def normal_stiffness(pa, pb, d, r_eff):
    return 2.0 * moduli(pa, pb)[0] * np.sqrt(r_eff * np.maximum(np.asarray(d, float), 0.0))


def shear_stiffness(pa, pb, d, r_eff):
    """Mindlin's k_t = 8 G* a."""
    return 8.0 * moduli(pa, pb)[1] * np.sqrt(r_eff * np.maximum(np.asarray(d, float), 0.0))


def approach_energy(pa, pb, d, d_before, r_eff):
    """The normal spring's energy of a contact the kernel has not evaluated, at overlap d now
    and d_before a step back along its approach: Kernel.stored's 2/5 fn d with the force and
    the overlap a step apart, 2/5 fn(d) d_before."""
    return 0.4 * normal_force(pa, pb, d, r_eff) * d_before


def contact_share(pa, pb, d, r_eff):
    """Each body's part of a Hertz overlap is its share of the compliance (1 - nu^2) / E:
    body a's part is C_a / (C_a + C_b)."""
    pa, pb = np.asarray(pa, float), np.asarray(pb, float)
    ca = (1.0 - pa[..., NU] ** 2) / pa[..., E]
    cb = (1.0 - pb[..., NU] ** 2) / pb[..., E]
    return ca / (ca + cb) * np.ones_like(d, float)


def step_stiffness(materials: Sequence[Material], r: float) -> float:
    """The FRAC rule's k (the module's docstring): 2 E* a of a disc of radius r against a rigid
    body, E* = E / (1 - nu^2) of its material, at an overlap of STEP_OVERLAP r."""
    e_star = max(m.young / (1.0 - m.poisson**2) for m in materials)
    return float(2.0 * e_star * r * math.sqrt(STEP_OVERLAP))


def lammps(pa, pb, zeta: float) -> str:
    """pair_style granular's arguments for this law between bodies of rows pa, pb (each number
    as LAMMPS reads it back exactly). LAMMPS's `hertz/material E e nu` takes one material for
    both bodies of a pair (E / (2 (1 - nu^2))) and for a wall (the same: the wall as the
    disc's material), so the pair's E* is given as E = 2 E*, nu = 0; Mindlin's shear spring
    8 G* a as `mindlin_rescale/force` with its k = 8 G* given; the shear dashpot xt times the
    normal one, xt = sqrt(k_t / (fn / d)) = sqrt(6 G* / E*). The dashpot: LAMMPS's
    `coeff_restitution` for a Hertz law is Tsuji's form with the factor sqrt(5) |ln e'| /
    sqrt(pi^2 + ln^2 e'), so e' = exp(-beta pi / sqrt(5 - beta^2)) gives this law's beta
    exactly (its `tsuji` has taken sqrt(2) alpha(e) only since 2026, and alpha(e) before).
    Without contact damping: a velocity dashpot of 0, since LAMMPS wants a damping model."""
    e_star, g_star = (float(v) for v in moduli(pa, pb))
    beta = tsuji_beta(linear_law.restitution(zeta))
    if beta > 0.0:
        e_lammps, damping = math.exp(-beta * math.pi / math.sqrt(5.0 - beta * beta)), \
            "damping coeff_restitution"
    else:
        e_lammps, damping = 0.0, "damping velocity"
    return (f"hertz/material {2.0 * e_star!r} {e_lammps!r} 0.0 "
            f"tangential mindlin_rescale/force {8.0 * g_star!r} "
            f"{math.sqrt(6.0 * g_star / e_star)!r} {float(min(pa[MU], pb[MU]))!r} {damping}")


def check(materials: Sequence[Material]) -> str | None:
    """What a scene on this law lacks: a material without a Young's modulus."""
    for m in materials:
        if not m.young > 0:
            return (f"materials.{m.name}.young: the hertz_mindlin contact law needs each "
                    f"material's Young's modulus (a positive number), got {m.young:g}")
    return None


HERTZ_MINDLIN = contact_laws.register(contact_laws.ContactLaw(
    name="hertz_mindlin",
    description="Hertz-Mindlin (discs as spheres in a monolayer, as LAMMPS 2-D and PFC2D): "
                "Hertz's normal spring 4/3 E* sqrt(R* d) d, Mindlin's incremental shear "
                "spring 8 G* a held to the Coulomb limit mu fn + c (its force rescaled when "
                "the contact shrinks), Tsuji's dashpots for the linear law's restitution",
    columns=COLUMNS,
    settings=HertzMindlin,
    make_settings=_settings,
    kernel=Kernel,
    force=force,
    normal_force=normal_force,
    normal_energy=normal_energy,
    normal_stiffness=normal_stiffness,
    contact_share=contact_share,
    step_stiffness=step_stiffness,
    restitution=lambda zeta: linear_law.restitution(zeta),
    lammps=lammps,
    shear_stiffness=shear_stiffness,
    approach_energy=approach_energy,
    check=check,
))
