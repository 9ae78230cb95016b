"""Timestep rules of central differences (thesis eq. 3.4-3.5, 5.2; SPEC 3; docs/stability.md).

Pure functions of a disc's mass and a stiffness, shared by both engines and the stability maps.

The ball engine integrates the contact dashpots in one of two ways (engine option
`implicit_dashpots`; engines/ball/step.py). BALL's explicit dashpots act on the
velocities of the half step before, and an explicit dashpot lowers the stable step of central
differences: omega h < 2 (sqrt(1 + z^2) - z) for a mode of damping ratio z. The implicit ones act
on each disc's mid-step velocity, as eq. 3.4-3.5 treat the global damping, with the disc's share
of a disc-disc dashpot weighted by m_i / m* so that the scheme is central differences with
time-centred dashpots and an added inertia that is never negative: then the dashpots do not
lower the stable step at all, omega h < 2 with omega the undamped frequency.
"""

import math


def critical_step(m_min: float, k: float, zeta: float, implicit: bool = True) -> float:
    """Stable limit of central differences for a disc of mass m_min on a spring k with a
    dashpot of `zeta` of critical, omega = sqrt(k / m): 2 / omega with the implicit dashpot,
    (2 / omega) (sqrt(1 + zeta^2) - zeta) with BALL's explicit one.

    k is the single-body stiffness: a contact's series stiffness is at most that, which leaves
    room for a disc held by several contacts.
    """
    lim = 2.0 * math.sqrt(m_min / k)
    return lim if implicit else lim * (math.sqrt(1.0 + zeta * zeta) - zeta)


def stuck_spin_step(m_min: float, k: float, zeta: float, n: int, implicit: bool = True,
                    caged: bool = False) -> float:
    """Stable limit of the spin of the smallest disc held by n >= 2 evenly spaced contacts that
    do not slip, every body of stiffness k (so each contact's springs are k / 2 in series);
    docs/stability.md derives it and checks it against the engine.

    caged: the neighbours are immovable (the caged disc of crushbed.analysis.stability). The
        spin has omega^2 = n k / m and the n shear dashpots give it a damping ratio
        zeta sqrt(2 n), so h < 2 sqrt(m / k) / sqrt(n) with implicit dashpots and
        2 sqrt(m / k) (sqrt(1 + 2 n zeta^2) - zeta sqrt(2 n)) / sqrt(n) with explicit ones
        (checked against the caged disc on the engine to 0.5 %).
    not caged (the default, the worst case in a bed): the neighbours have the disc's mass and
        turn with it, so each contact slides by 2 R w: omega^2 = 2 n k / m, and
        h < 2 sqrt(m / k) / sqrt(2 n) with implicit dashpots (the periodic hexagonal lattice,
        n = 6: FRAC 0.289, i.e. 1.44 times the FRAC 0.2 rule), and
        sqrt(m / k) (sqrt(4 zeta^2 + 2 / n) - 2 zeta) with explicit ones (FRAC 0.077 at
        n = 6, zeta = 0.5).
    """
    s = math.sqrt(m_min / k)
    if implicit:
        return 2.0 * s / math.sqrt(n if caged else 2.0 * n)
    if caged:
        zm = zeta * math.sqrt(2.0 * n)
        return 2.0 * s * (math.sqrt(1.0 + zm * zm) - zm) / math.sqrt(n)
    return s * (math.sqrt(4.0 * zeta * zeta + 2.0 / n) - 2.0 * zeta)


def frac_step(m_min: float, k: float, frac: float) -> float:
    """BALL's automatic timestep dt = FRAC * 2 * sqrt(m_min / k) (thesis 5.2, SPEC 3)."""
    return frac * 2.0 * math.sqrt(m_min / k)


def after_breakage(policy: str, dt: float, substeps: int, h_need: float) -> tuple[float, int]:
    """Thesis 4.2.3: fragments are lighter, so the step the bed started with may be too large
    for them. The scene's after_breakage policy (model.Timestep) on a cycle of length `dt` cut
    into `substeps`, where the lightest disc needs steps of at most `h_need`: "substep" cuts
    the cycle into more steps (cycles keep their length), "shrink" shortens the cycle, "fixed"
    keeps both (the thesis's step). Returns (dt, substeps)."""
    if policy == "substep":
        substeps = max(substeps, math.ceil(dt / h_need - 1e-9))
    elif policy == "shrink":
        dt = min(dt, h_need)
    return dt, substeps


def step_above_limit(h: float, limit: float, r_min: float) -> str | None:
    """What a run stopped by a step above its stable limit after breakage says (None when the
    step is within it)."""
    if h <= limit:
        return None
    return (f"after breakage the step {h:.4g} is above the stable limit {limit:.4g} for the "
            f"smallest disc (radius {r_min:.4g}); after_breakage = 'fixed' keeps the thesis's "
            "step: use 'substep' or 'shrink', or a size cut-off (min_diameter)")


def stuck_spin_warning(engine: str, mu: float, dt: float, substeps: int, m_min: float,
                       k_max: float, zeta: float, implicit: bool) -> str | None:
    """Friction makes contacts stick, and the spin of a small disc with stuck contacts has a
    lower stable step than one disc on one spring (`critical_step`): what run.json says of it,
    with the sub-steps of `engine` (its option engine.<engine>.substeps) that fix it, or None
    (docs/stability.md, `stuck_spin_step`).

    Implicit dashpots: the worst case is the smallest disc held by six stuck contacts (the most
    a disc among equal ones has) whose neighbours turn with it, h < 2 sqrt(m / k) / sqrt(12),
    FRAC 0.289: the standard scene (FRAC 0.2) passes. Explicit dashpots (BALL's, LAMMPS's):
    four stuck contacts of a caged disc are unstable above FRAC 0.159 (measured: the
    high-friction standard scene's force came out 3x low at FRAC 0.2), and six need FRAC
    0.109, which the sub-steps asked for give."""
    h = dt / substeps
    what, lim, need = _stuck_spin_limits(m_min, k_max, zeta, implicit)
    if not (mu > 0.2 and h > lim):
        return None
    return (f"friction {mu:g} with a step of {h:.4g}: a disc held by {what} is unstable above "
            f"{lim:.4g} (docs/stability.md), so results depend on the step; use "
            f"engine.{engine}.substeps = {math.ceil(dt / need)} or more")


def _stuck_spin_limits(m_min: float, k_max: float, zeta: float,
                       implicit: bool) -> tuple[str, float, float]:
    """(the case, the step it is unstable above, the step that is safe) of stuck_spin_warning."""
    if implicit:
        lim = stuck_spin_step(m_min, k_max, zeta, 6)
        return "6 stuck contacts whose neighbours turn with it", lim, lim
    return ("4 or more stuck contacts (explicit dashpots)",
            stuck_spin_step(m_min, k_max, zeta, 4, False, True),
            stuck_spin_step(m_min, k_max, zeta, 6, False, True))


def stuck_spin_substeps(mu: float, dt: float, m_min: float, k_max: float, zeta: float,
                        implicit: bool) -> tuple[int, str]:
    """The sub-steps of a cycle dt that keep a small disc's spin stable under stuck contacts
    (stuck_spin_warning's remedy; 1 where friction is 0.2 or less or dt is safe), and why."""
    what, lim, need = _stuck_spin_limits(m_min, k_max, zeta, implicit)
    if not (mu > 0.2 and dt > lim):
        return 1, f"the cycle's step: friction {mu:g} with a step of {dt:.4g} is stable"
    n = math.ceil(dt / need)
    return n, (f"{n} sub-steps: friction {mu:g} with a step of {dt:.4g} makes a disc held by "
               f"{what} unstable above {lim:.4g} (docs/stability.md); {n} bring it under "
               f"{need:.4g}")
