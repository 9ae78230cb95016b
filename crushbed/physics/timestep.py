"""Timestep rules of central differences (thesis eq. 3.4-3.5, 5.2; SPEC 3; docs/stability.md).

Pure functions of a disc's mass and a stiffness, shared by both engines and the stability maps.
"""

import math


def critical_step(m_min: float, k: float, zeta: float) -> float:
    """Stable limit of central differences for a disc of mass m_min on a spring k with a
    dashpot of `zeta` of critical: (2 / omega) * (sqrt(1 + zeta^2) - zeta), omega = sqrt(k/m).

    k is the single-body stiffness: a contact's series stiffness is at most that, which leaves
    room for a disc held by several contacts.
    """
    return 2.0 * math.sqrt(m_min / k) * (math.sqrt(1.0 + zeta * zeta) - zeta)


def stuck_spin_step(m_min: float, k: float, zeta: float, n: int) -> float:
    """Stable limit of the spin of the smallest disc held by n >= 2 evenly spaced contacts that
    do not slip (docs/stability.md; checked against a caged disc on this engine to 0.5 %):
    omega^2 = n k / m with the n shear dashpots giving a damping ratio zeta sqrt(2 n), so
    h < 2 sqrt(m / k) (sqrt(1 + 2 n zeta^2) - zeta sqrt(2 n)) / sqrt(n). Far below
    `critical_step` (one disc on one spring): FRAC 0.2 passes it from n = 4 at zeta = 0.5."""
    zm = zeta * math.sqrt(2.0 * n)
    return 2.0 * math.sqrt(m_min / k) * (math.sqrt(1.0 + zm * zm) - zm) / math.sqrt(n)


def frac_step(m_min: float, k: float, frac: float) -> float:
    """BALL's automatic timestep dt = FRAC * 2 * sqrt(m_min / k) (thesis 5.2, SPEC 3)."""
    return frac * 2.0 * math.sqrt(m_min / k)
