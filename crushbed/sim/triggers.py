"""Triggers: when a periodic action fires (after HOOMD's `hoomd.trigger`).

A trigger answers two questions about cycle numbers: does it fire at cycle c, and what is the
next cycle after c at which it fires. The run loop uses the second to advance the engine in one
call up to the next cycle at which anything has to happen.
"""

from __future__ import annotations

import numbers
from dataclasses import dataclass


class Trigger:
    def __call__(self, cycle: int) -> bool:
        raise NotImplementedError

    def next_after(self, cycle: int) -> int | None:
        """The first cycle > `cycle` at which the trigger fires (None: never)."""
        raise NotImplementedError

    def __and__(self, other: Trigger) -> Trigger:
        return And(self, other)

    def __or__(self, other: Trigger) -> Trigger:
        return Or(self, other)


@dataclass(frozen=True)
class Periodic(Trigger):
    """Fires at cycles phase, phase + period, phase + 2 period, ... (cycle >= phase)."""

    period: int
    phase: int = 0

    def __post_init__(self) -> None:
        if self.period < 1:
            raise ValueError(f"a periodic trigger needs a period >= 1, got {self.period}")

    def __call__(self, cycle: int) -> bool:
        return cycle >= self.phase and (cycle - self.phase) % self.period == 0

    def next_after(self, cycle: int) -> int:
        if cycle < self.phase:
            return self.phase
        return cycle + self.period - (cycle - self.phase) % self.period


@dataclass(frozen=True)
class After(Trigger):
    """Fires at every cycle > n (combine with Periodic: `Periodic(250) & After(19000)`)."""

    n: int

    def __call__(self, cycle: int) -> bool:
        return cycle > self.n

    def next_after(self, cycle: int) -> int:
        return max(cycle + 1, self.n + 1)


@dataclass(frozen=True)
class At(Trigger):
    """Fires once, at cycle n."""

    n: int

    def __call__(self, cycle: int) -> bool:
        return cycle == self.n

    def next_after(self, cycle: int) -> int | None:
        return self.n if cycle < self.n else None


class Cycles(Trigger):
    """Fires at each of the given cycles (none: never)."""

    def __init__(self, cycles) -> None:
        self.cycles = tuple(sorted({int(c) for c in cycles}))

    def __call__(self, cycle: int) -> bool:
        return cycle in self.cycles

    def next_after(self, cycle: int) -> int | None:
        return next((c for c in self.cycles if c > cycle), None)

    def __repr__(self) -> str:
        return f"Cycles({list(self.cycles)})"


@dataclass(frozen=True)
class And(Trigger):
    a: Trigger
    b: Trigger

    def __call__(self, cycle: int) -> bool:
        return self.a(cycle) and self.b(cycle)

    def next_after(self, cycle: int) -> int | None:
        c = cycle
        for _ in range(100000):
            na, nb = self.a.next_after(c), self.b.next_after(c)
            if na is None or nb is None:
                return None
            if na == nb:
                return na
            c = max(na, nb) - 1
        raise RuntimeError("trigger search did not converge")


@dataclass(frozen=True)
class Or(Trigger):
    a: Trigger
    b: Trigger

    def __call__(self, cycle: int) -> bool:
        return self.a(cycle) or self.b(cycle)

    def next_after(self, cycle: int) -> int | None:
        nexts = [n for n in (self.a.next_after(cycle), self.b.next_after(cycle)) if n is not None]
        return min(nexts, default=None)


#: Never fires: for operations that act only at the start or end of a run call.
NEVER = Cycles(())


def as_trigger(t: Trigger | int) -> Trigger:
    """An int is shorthand for Periodic(int)."""
    if isinstance(t, Trigger):
        return t
    if isinstance(t, numbers.Integral) and not isinstance(t, bool):
        return Periodic(int(t))
    raise TypeError(f"a trigger is a Trigger or a whole number of cycles, got {t!r}")
