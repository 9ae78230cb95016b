"""Properties of the linear spring-dashpot contact (BALL / Cundall-Strack, SPEC 2) that a rigid
engine needs to mimic it."""

import math


def restitution(zeta: float) -> float:
    """Coefficient of restitution of a linear spring-dashpot contact at `zeta` of critical."""
    return math.exp(-math.pi * zeta / math.sqrt(1.0 - zeta * zeta)) if zeta > 0 else 1.0
