"""Rolling resistance in the ball kernel: a torque at each contact against the two bodies'
relative rolling, which any contact law carries (issue 25 item 2; docs/contact-laws.md).

Two models, after Ai, Chen, Rotter and Ooi (Powder Technology 206, 2011), with the rolling
radius R* the contact's effective radius (r_a r_b / (r_a + r_b); a flat wall's, the disc's own)
and mu_r the smaller rolling friction of the two materials (as the Coulomb friction is):

- EPSD2 (their type C without its dashpot; Iwashita and Oda 1998): a rolling spring of
  stiffness k_r = 2.25 k_n mu_r^2 R*^2 (k_n the law's normal stiffness at the overlap),
  incremental, M = M_old - k_r w_rel h, held to |M| <= mu_r R* F_n, where it yields and loses
  (trial - M) (M + M_old) / (2 k_r), |M| (|trial| - |M|) / k_r while it rolls steadily (as
  the Coulomb slider of the shear spring does: linear_law.slip_loss). A spring: it stores
  M (M - k_r w_rel h) / (2 k_r), the form its steps' work telescopes to.
- CDT (their type A): a constant torque M = -mu_r R* F_n sign(w_rel), against the relative
  rolling of the half step before; nothing stored, all its work lost. At rest it chatters
  (its sign flips each step; Ai et al.'s reason for EPSD2).

w_rel = w_a - w_b, the spin of body a (a disc) less body b's (a disc, a wall's spin or a
roller's); a gets M and b -M. F_n is the law's normal spring force (its dashpot left out, as
in the Coulomb limit).
"""

from __future__ import annotations

import math

from crushbed.engines.ball import jit

#: the models, as Settings.rolling holds them (0: no rolling resistance in the scene)
NONE, EPSD2, CDT = 0, 1, 2
MODELS = {"epsd2": EPSD2, "cdt": CDT}


@jit.helper
def torque(model, col, pa, a, pb, b, fn, k_n, reff, w_rel, m_old, h):
    """-> (M, loss): the rolling torque on body a in this step (b gets -M) and what the EPSD2
    spring's yield lost in it (0 for CDT, whose loss the energy budget takes from its work).
    pa[a, col], pb[b, col] are the two bodies' rolling friction; m_old the spring's torque at
    the step before (EPSD2)."""
    mu_r = min(pa[a, col], pb[b, col])
    if mu_r <= 0.0 or fn <= 0.0:
        return 0.0, 0.0
    m_max = mu_r * reff * fn
    if model == CDT:
        if w_rel > 0.0:
            return -m_max, 0.0
        if w_rel < 0.0:
            return m_max, 0.0
        return 0.0, 0.0
    k_r = 2.25 * k_n * mu_r * mu_r * reff * reff
    trial = m_old - k_r * w_rel * h
    if abs(trial) > m_max:
        m = math.copysign(m_max, trial)
        # the spring's work less the change of what it stores (stored), as the shear spring's
        # slip (linear_law.slip_loss): m_max (|trial| - m_max) / k_r while it rolls steadily
        return m, (trial - m) * (m + m_old) / (2.0 * k_r)
    return trial, 0.0


@jit.helper
def stored(model, col, pa, a, pb, b, m, k_n, reff, w_rel, h):
    """The energy in an EPSD2 rolling spring of torque m at relative spin w_rel now (0 for
    CDT, or no rolling friction)."""
    if model != EPSD2 or m == 0.0:
        return 0.0
    mu_r = min(pa[a, col], pb[b, col])
    k_r = 2.25 * k_n * mu_r * mu_r * reff * reff
    return m * (m - k_r * w_rel * h) / (2.0 * k_r)
