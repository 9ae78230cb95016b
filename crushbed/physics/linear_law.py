"""The BALL contact law (Cundall & Strack 1979; thesis ch. 3, eq. 3.1-3.3; SPEC 2): the default
contact law of crushbed.physics.contact_laws.

For bodies a and b at overlap d with relative normal and shear velocities vn, vt (SPEC 2's sign
conventions: crushbed.engines.ball.step), over a step h:

- the normal spring fn = k_n d, k_n = k_na k_nb / (k_na + k_nb), the series stiffness;
- the shear spring, incremental: fs = fs_old + k_s vt h, held to the Coulomb limit
  |fs| <= mu fn + c (mu, c: the smaller friction and cohesion of the two), where it slips and
  loses |fs| (|trial| - |fs|) / k_s;
- dashpots in parallel, c_n = 2 zeta sqrt(m* k_n) and c_s = 2 zeta sqrt(m* k_s) (none while
  slipping), on the relative velocities: the forces that move the bodies are fn - c_n vn and
  fs + c_s vt;
- the springs store fn d / 2 + fs (fs + k_s vt h) / (2 k_s) (as their steps' work telescopes:
  crushbed.engines.ball.engine, BallEngine._springs);
- a normal impact of the spring and dashpot alone rebounds with e = exp(-pi z / sqrt(1 - z^2)).

`Kernel` holds the law as scalar functions numba compiles into the ball engine's loop; the
functions of this module are their numpy reference.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import NamedTuple

import numpy as np
from numba.extending import register_jitable

from crushbed.model import Material
from crushbed.physics import contact_laws

#: the columns of the parameter tables (Material fields), and their indices
COLUMNS = ("kn", "ks", "friction", "cohesion")
KN, KS, MU, COH = range(4)


class Linear(NamedTuple):
    """The linear law's scalars in compiled code (its type names the law there)."""

    zeta: float  # the contact dashpots, as a fraction of critical damping


class Kernel:
    """The BALL law for numba: pa, pb are parameter tables (rows of COLUMNS), a and b the rows
    of the contact's two bodies (a the disc, b the disc, wall or roller it touches)."""

    @staticmethod
    def contact(law, pa, a, pb, b, d, reff, vn, vt, mstar, fs_old, fn_old, h):
        """-> (fn, fs, fn_total, fs_total, c_n, c_s, slip_loss): the springs' forces (stored,
        and what the contact records report), those plus the dashpots on the relative
        velocities vn, vt (what moves the bodies, before the implicit correction), the two
        dashpot coefficients (c_s = 0 while the contact slips) and what slip lost in the step.
        reff is the contact's effective radius (geometry.effective_radius), fs_old and fn_old
        its springs at the step before (0 for a new contact); this law needs neither reff nor
        fn_old."""
        k_n = pa[a, KN] * pb[b, KN] / (pa[a, KN] + pb[b, KN])
        k_s = pa[a, KS] * pb[b, KS] / (pa[a, KS] + pb[b, KS])
        fn = k_n * d
        trial = fs_old + k_s * vt * h
        fs, slip, over = contact_laws.coulomb(trial, fn, pa, a, pb, b, MU, COH)
        c_n = 2.0 * law.zeta * math.sqrt(mstar * k_n)
        c_s = 0.0 if slip else 2.0 * law.zeta * math.sqrt(mstar * k_s)
        loss = slip_loss(fs, fs_old, trial, k_s) if over > 0.0 and k_s > 0.0 else 0.0
        return fn, fs, fn - c_n * vn, fs + c_s * vt, c_n, c_s, loss

    @staticmethod
    def stored(law, pa, a, pb, b, fn, fs, d, reff, vt, h):
        """The energy in the springs of a contact of forces fn, fs at overlap d and shear
        velocity vt now (the shear spring's share as its steps telescope)."""
        k_s = pa[a, KS] * pb[b, KS] / (pa[a, KS] + pb[b, KS])
        return 0.5 * fn * d + fs * (fs + k_s * vt * h) / (2.0 * k_s)

    @staticmethod
    def normal_stiffness(law, pa, a, pb, b, d, reff):
        """d fn / d d: the series stiffness."""
        return pa[a, KN] * pb[b, KN] / (pa[a, KN] + pb[b, KN])


@register_jitable
def slip_loss(fs, fs_old, trial, k_s):
    """What a slip takes from an incremental shear spring of stiffness k_s held at fs from its
    trial fs_old + k_s vt h: the spring's work over the step, h fs (vt_before + vt_after) / 2,
    less the change of its stored energy in the form that work telescopes to, fs (fs + k_s vt
    h) / (2 k_s) (springs.stored). Worked out: (trial - fs) (fs + fs_old) / (2 k_s). While the
    spring slides steadily (fs_old = fs) that is |fs| (|trial| - |fs|) / k_s; where it has just
    turned (a spin reversing each step, as a constant rolling torque makes it at rest) the
    steady form would miss the budget by (trial - fs) (fs - fs_old) / (2 k_s) a step."""
    return (trial - fs) * (fs + fs_old) / (2.0 * k_s)


def series(ka, kb):
    """Two springs in series, k_a k_b / (k_a + k_b)."""
    return ka * kb / (ka + kb)


def force(law, pa, pb, d, reff, vn, vt, mstar, fs_old, fn_old, h):
    """Kernel.contact on arrays: pa, pb (..., 4) rows, the rest arrays of the contacts."""
    zeta = law.zeta
    pa, pb = np.asarray(pa, float), np.asarray(pb, float)
    k_n, k_s = series(pa[..., KN], pb[..., KN]), series(pa[..., KS], pb[..., KS])
    fn = k_n * d
    trial = fs_old + k_s * vt * h
    fmax = np.minimum(pa[..., MU], pb[..., MU]) * fn + np.minimum(pa[..., COH], pb[..., COH])
    slip = np.abs(trial) > fmax
    fs = np.where(slip, np.copysign(fmax, trial), trial)
    c_n = 2.0 * zeta * np.sqrt(mstar * k_n)
    c_s = np.where(slip, 0.0, 2.0 * zeta * np.sqrt(mstar * k_s))
    over = np.abs(trial) - np.abs(fs)
    loss = np.where((over > 0) & (k_s > 0), (trial - fs) * (fs + fs_old)
                    / np.where(k_s > 0, 2.0 * k_s, 1.0), 0.0)
    return fn, fs, fn - c_n * vn, fs + c_s * vt, c_n, c_s, loss


def normal_force(pa, pb, d, r_eff):
    return series(np.asarray(pa)[..., KN], np.asarray(pb)[..., KN]) * d


def normal_energy(pa, pb, d, r_eff):
    return 0.5 * series(np.asarray(pa)[..., KN], np.asarray(pb)[..., KN]) * d**2


def normal_stiffness(pa, pb, d, r_eff):
    return series(np.asarray(pa)[..., KN], np.asarray(pb)[..., KN]) * np.ones_like(d, float)


def shear_stiffness(pa, pb, d, r_eff):
    return series(np.asarray(pa)[..., KS], np.asarray(pb)[..., KS]) * np.ones_like(d, float)


def approach_energy(pa, pb, d, d_before, r_eff):
    """The normal spring's energy of a contact the kernel has not evaluated, at overlap d now
    and d_before a step back along its approach: k d d_before / 2, what the steps' work
    telescopes to (crushbed.engines.ball.engine, BallEngine._springs)."""
    return 0.5 * normal_force(pa, pb, d, r_eff) * d_before


def contact_share(pa, pb, d, r_eff):
    """Springs in series carry one force, so each body's part of the overlap is the other's
    stiffness share: body a's part is k_nb / (k_na + k_nb)."""
    ka, kb = np.asarray(pa)[..., KN], np.asarray(pb)[..., KN]
    return kb / (ka + kb) * np.ones_like(d, float)


def step_stiffness(materials: Sequence[Material], r: float) -> float:
    """The FRAC rule's k (thesis 5.2): the largest normal or shear stiffness of any body (the
    lightest disc's radius r does not enter)."""
    return float(max(max(m.kn, m.ks) for m in materials))


def restitution(zeta: float) -> float:
    """Coefficient of restitution of a linear spring-dashpot contact at `zeta` of critical."""
    return math.exp(-math.pi * zeta / math.sqrt(1.0 - zeta * zeta)) if zeta > 0 else 1.0


def lammps(pa, pb, zeta: float) -> str:
    """pair_style granular's arguments for this law between bodies of rows pa, pb (each number
    as LAMMPS reads it back exactly): a hooke normal spring of the series stiffness damped to
    this law's restitution, a linear_history shear spring of the series ks with xt =
    sqrt(k_s / k_n), and the smaller friction (without contact damping: a velocity dashpot of
    0, since LAMMPS wants a damping model)."""
    kn, ks = series(float(pa[KN]), float(pb[KN])), series(float(pa[KS]), float(pb[KS]))
    e = restitution(zeta) if zeta > 0 else 0.0
    damping = "damping coeff_restitution" if zeta > 0 else "damping velocity"
    return (f"hooke {float(kn)!r} {float(e)!r} tangential linear_history {float(ks)!r} "
            f"{math.sqrt(ks / kn)!r} {float(min(pa[MU], pb[MU]))!r} {damping}")


LINEAR = contact_laws.register(contact_laws.ContactLaw(
    name="linear",
    description="BALL's law (Cundall & Strack 1979; thesis ch. 3): linear normal and shear "
                "springs of the series stiffness, the shear spring incremental and held to "
                "the Coulomb limit mu fn + c, dashpots at a fraction of critical damping "
                "(none on a slipping shear spring)",
    columns=COLUMNS,
    settings=Linear,
    make_settings=lambda damping: Linear(float(damping.contact)),
    kernel=Kernel,
    force=force,
    normal_force=normal_force,
    normal_energy=normal_energy,
    normal_stiffness=normal_stiffness,
    contact_share=contact_share,
    step_stiffness=step_stiffness,
    restitution=restitution,
    lammps=lammps,
    shear_stiffness=shear_stiffness,
    approach_energy=approach_energy,
))
