"""What operations see: the engine's state at one cycle, fetched once, and the bed's records.

OpenMM's reporters each say what they need at their next report and the simulation fetches the
union once; here each operation lists its `needs` (a subset of NEEDS) and the run loop fetches
their union from the engine at a due cycle into a `State`. Each operation then gets a view of it
that holds only its own `needs`: reading a field it did not ask for is an error that names it,
so an operation cannot silently depend on what another one fetched.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field

import numpy as np

from crushbed.engines import StepReport
from crushbed.physics.contacts import Contacts
from crushbed.physics.walls import wall_normal_forces

#: What an operation may ask of the engine: the discs (x, r, v, w, material), the contact
#: records (SPEC 4), the wall forces (W, 2), the walls' end points and the energy budget's
#: terms (`Engine.energy`).
NEEDS = frozenset({"discs", "contacts", "wall_forces", "walls", "energy", "cell", "rollers"})


@dataclass
class Records:
    """The bed's bookkeeping beside the engine's discs, in the engine's disc order.

    Breakage appends fragments after the surviving discs (physics.breakage.surviving_order),
    and these arrays follow the same rule.

    Attributes:
        strength: each disc's strength, in the criterion's unit (N,).
        generation: 0 for an original disc, k for a fragment of generation k (N,).
        disc_id: ids only grow; a fragment gets the next one (N,).
        next_id: the id the next fragment gets.
        n_broken: parents broken so far.
        fines_area: area lost to fines so far (5/18 of each broken disc), length^2; 0 with
            breakage.fines = "explicit", whose fines are discs.
        initial_area: the bed's area at cycle 0, length^2.
        events: one dict per break (sim.history.EVENT_UNITS).
        breakage_energy: what the breaks so far added to the contact springs (the fragments'
            spring energy just after each break less the parents' just before; negative
            when, as usual, a break releases stored energy), force*length.
        fines_energy: what the breaks so far added to the kinetic energy (the fragments' less
            the parents': the fines' share of each parent's motion leaves with them; with
            explicit fines it stays, and only the spin's share moves between the pieces).
        parent: the id of the disc each disc broke from (-1: an original or a fed disc) (N,).
        feed_energy: the energy the inlets' discs brought in, less what the outlets' took out
            (kinetic and spring), force*length.
        n_fed, n_discharged: discs fed in and taken out so far.
        discharges: one dict per disc taken out (sim.history.DISCHARGE_UNITS).
    """

    strength: np.ndarray
    generation: np.ndarray
    disc_id: np.ndarray
    next_id: int
    n_broken: int = 0
    fines_area: float = 0.0
    initial_area: float = 0.0
    events: list[dict] = field(default_factory=list)
    breakage_energy: float = 0.0
    fines_energy: float = 0.0
    parent: np.ndarray | None = None
    feed_energy: float = 0.0
    n_fed: int = 0
    n_discharged: int = 0
    discharges: list[dict] = field(default_factory=list)

    def __post_init__(self) -> None:
        if self.parent is None:  # originals (and records from before parents were kept)
            self.parent = np.full(len(self.disc_id), -1, np.int64)

    @classmethod
    def fresh(cls, strength: np.ndarray, area: float) -> Records:
        n = len(strength)
        return cls(strength, np.zeros(n, np.int64), np.arange(n, dtype=np.int64), n,
                   initial_area=area)


@dataclass
class State:
    """The run at one cycle, as the due operations asked for it.

    Attributes:
        cycle, time: where the run is (time = cycles * dt, summed over changes of dt).
        dt: the engine's cycle length now, time.
        elapsed: simulated time since the loop's previous stop, time.
        report: what the engine saw in its last advance (None before the first).
        records: the bed's bookkeeping (mutable: updaters change it, writers only read).
        target: the cycle the current `Simulation.run` call ends at.
        substeps: the engine's integration steps per cycle now.
        n_discs: the number of discs.
    """

    cycle: int
    time: float
    dt: float
    elapsed: float
    report: StepReport | None
    records: Records
    target: int
    substeps: int
    n_discs: int
    _fetched: dict = field(default_factory=dict, repr=False)
    _allowed: frozenset | None = field(default=None, repr=False)

    @classmethod
    def fetch(cls, engine, needs: set[str], **kw) -> State:
        """Read `needs` from `engine` once."""
        unknown = set(needs) - NEEDS
        if unknown:
            raise ValueError(f"unknown state field(s) {sorted(unknown)}; known: {sorted(NEEDS)}")
        got = {}
        if "discs" in needs:
            got["discs"] = engine.discs()
        if "contacts" in needs:
            got["contacts"] = engine.contacts()
        if "wall_forces" in needs:
            got["wall_forces"] = engine.wall_forces()
        if "walls" in needs:
            got["walls"] = engine.wall_segments()
        if "energy" in needs:
            got["energy"] = engine.energy()
        if "cell" in needs:  # the periodic cell (None: none, or an engine without cells)
            got["cell"] = engine.cell()
        if "rollers" in needs:
            got["rollers"] = engine.rollers()
        return cls(_fetched=got, **kw)

    def fetched(self, name: str):
        """Field `name` if it was fetched, else None."""
        return self._fetched.get(name)

    def view(self, needs) -> State:
        """This state for an operation that asked for `needs` only (the fetched data shared)."""
        return dataclasses.replace(self, _allowed=frozenset(needs))

    def _get(self, name: str):
        if self._allowed is not None and name not in self._allowed:
            raise LookupError(f"state field {name!r} was not asked for: add it to the "
                              "operation's `needs`")
        try:
            return self._fetched[name]
        except KeyError:
            raise LookupError(f"state field {name!r} was not fetched: add it to the "
                              "operation's `needs`") from None

    @property
    def discs(self) -> dict[str, np.ndarray]:
        """x (N, 2), r (N,), v (N, 2), w (N,), material (N,) as the engine gives them."""
        return self._get("discs")

    @property
    def contacts(self) -> Contacts:
        return self._get("contacts")

    @property
    def rollers(self) -> list[dict]:
        """Each roller now (BallEngine.rollers), [] without any."""
        return self._get("rollers")

    @property
    def cell(self) -> dict | None:
        """The periodic cell (BallEngine.cell), None without one."""
        return self._get("cell")

    @property
    def wall_forces(self) -> np.ndarray:
        """The force the bed exerts on each wall, (W, 2), force."""
        return self._get("wall_forces")

    @property
    def walls(self) -> list[tuple[np.ndarray, np.ndarray]]:
        """Each wall's end points, length."""
        return self._get("walls")

    @property
    def energy(self) -> dict:
        """The engine's energy terms now (`Engine.energy`: kinetic, elastic, wall_work, ...)."""
        return self._get("energy")

    @property
    def wall_normal_forces(self) -> np.ndarray:
        """The bed's force on each wall along the wall's outward normal (+ compressive), (W,)."""
        forces, walls = self.wall_forces, self.walls
        if "wall_normal_forces" not in self._fetched:
            self._fetched["wall_normal_forces"] = wall_normal_forces(forces, walls)
        return self._fetched["wall_normal_forces"]
