"""Feed and discharge: inlets that add a charge, outlets that take the product out (model.Inlet,
model.Outlet; thesis Ch. 7's "charge of particles fed through a pair of pinch rollers").

`Feed` and `Discharge` are updaters: they change the bed at their cycles, as breakage does, so
the run loop re-reads the state after them and every operation hears `bed_changed`. What each
brings in or takes out of the energy budget (the discs' kinetic and spring energy, as the
engine counts it) is summed in Records.feed_energy, the budget's energy_feed column. The
discharged discs go to discharge.csv (`Discharged`), so the product's size distribution and
the throughput are outputs.
"""

from __future__ import annotations

import math

import numpy as np

from crushbed.model import Inlet, Outlet, Scene
from crushbed.physics.breakage import surviving_order
from crushbed.physics.walls import segment_offsets
from crushbed.sim.history import DISCHARGE_UNITS
from crushbed.sim.operations import Updater
from crushbed.sim.state import State
from crushbed.sim.triggers import After, Periodic
from crushbed.sim.writers import RecordRows

#: random places a fed disc tries before it waits for the next feed
TRIES = 200
#: discs in a row that find no room before a feed stops (the region is full for now)
MISSES = 10


def _energy(engine) -> float:
    e = engine.energy()
    return float(e["kinetic"]) + float(e.get("elastic", 0.0))


def _inside(x: np.ndarray, region) -> np.ndarray:
    x0, x1, y0, y1 = region
    return (x[:, 0] >= x0) & (x[:, 0] < x1) & (x[:, 1] >= y0) & (x[:, 1] < y1)


class Feed(Updater):
    """One inlet: every `interval` cycles from `start` (to `stop`) it adds discs (model.Inlet).

    Args:
        scene: the walls, rollers and breakage strengths the new discs must respect.
        inlet: the inlet.
        rng: the random stream of the places and sizes (the run's own, so a run repeats).
    """

    needs = frozenset({"discs", "walls", "rollers"})

    def __init__(self, scene: Scene, inlet: Inlet, rng: np.random.Generator) -> None:
        trigger = Periodic(inlet.interval) & After(inlet.start - 1)
        super().__init__(trigger)
        self.scene, self.inlet, self.rng = scene, inlet, rng
        self.owed = 0.0  # discs a rate owes, carried to the next feed
        self.last_time: float | None = None
        self.most = inlet.most_discs()  # the most one feed could ever place
        self.warnings: list[str] = []  # said once: the feed cannot keep up with its rate

    def state(self) -> dict:
        """What this feed carries from one feed to the next (a checkpoint's)."""
        return {"owed": self.owed, "last_time": self.last_time}

    def restore(self, state: dict) -> None:
        """Continue from `state` (a checkpoint's `state()`, checked by its loader)."""
        self.owed, self.last_time = float(state["owed"]), state["last_time"]

    def update(self, state: State, engine) -> bool:
        inlet = self.inlet
        if inlet.stop >= 0 and state.cycle > inlet.stop:
            return False
        d = state.discs
        x0, x1, y0, y1 = inlet.region
        if inlet.rate > 0:
            elapsed = state.time - (self.last_time if self.last_time is not None
                                    else state.time - inlet.interval * state.dt)
            self.last_time = state.time
            self.owed += inlet.rate * elapsed
            want = int(self.owed)
        else:  # keep the region filled to `fill`
            have = float(np.sum(np.pi * d["r"][_inside(d["x"], inlet.region)] ** 2))
            mean = float(np.sum(inlet.weights() * np.pi * inlet.radii() ** 2))
            want = max(0, math.ceil((inlet.fill * (x1 - x0) * (y1 - y0) - have) / mean))
        want = min(want, self.most)
        if want == 0:
            return False
        x, r = self._place(want, d["x"], d["r"], state)
        if inlet.rate > 0:
            self.owed -= len(r)  # what found no room stays owed, up to one region's worth
            if self.owed > self.most:
                self._cannot_keep_up(state)
                self.owed = float(self.most)
        if len(r) == 0:
            return False
        rec = state.records
        m = len(r)
        before = _energy(engine)
        engine.replace_discs(np.zeros(0, np.int64), x, r, np.tile(inlet.velocity, (m, 1)),
                             np.zeros(m), np.full(m, inlet.material, np.int64))
        rec.feed_energy += _energy(engine) - before
        rec.strength = np.concatenate([rec.strength,
                                       self.scene.breakage.strength.sample(2.0 * r, self.rng)])
        rec.generation = np.concatenate([rec.generation, np.zeros(m, np.int64)])
        rec.disc_id = np.concatenate([rec.disc_id, np.arange(rec.next_id, rec.next_id + m)])
        rec.parent = np.concatenate([rec.parent, np.full(m, -1, np.int64)])
        rec.next_id += m
        rec.n_fed += m
        return True

    def _cannot_keep_up(self, state: State) -> None:
        if self.warnings:
            return
        inlet = self.inlet
        self.warnings.append(
            f"inlet {inlet.name!r} cannot keep up with its rate of {inlet.rate:g} discs per "
            f"unit time: by cycle {state.cycle} {self.owed:.0f} discs were waiting for room in "
            f"its region (fed {state.records.n_fed} so far); what it owes is capped at what "
            f"the region holds ({self.most}), so the feed is set by the room the bed leaves, "
            "not by the rate")

    def _place(self, want: int, x: np.ndarray, r: np.ndarray, state: State):
        """Up to `want` new discs at random in the region, clear of every disc (the new ones
        too), wall and roller; MISSES discs in a row that find no room in TRIES tries each end
        the feed (the region is full for now), so that its work is bounded.

        Each disc's TRIES places are drawn at once and judged together; the random stream is
        then set back to just after the place taken, so it is the one the same tries made one
        at a time would leave (two draws a place: numpy's uniform takes one 64-bit output a
        double)."""
        inlet = self.inlet
        x0, x1, y0, y1 = inlet.region
        radii, weights = inlet.radii(), inlet.weights()
        pad = 2.0 * float(radii.max())
        near = np.flatnonzero((x[:, 0] + r > x0 - pad) & (x[:, 0] - r < x1 + pad)
                              & (x[:, 1] + r > y0 - pad) & (x[:, 1] - r < y1 + pad))
        px, pr = x[near], r[near]
        walls = state.walls
        rollers = [(np.array([ro["x"], ro["y"]]), ro["radius"]) for ro in state.rollers]
        bits = self.rng.bit_generator
        out_x, out_r = [], []
        missed = 0
        for _ in range(want):
            rad = float(self.rng.choice(radii, p=weights))
            before = bits.state
            c = self.rng.uniform([x0 + rad, y0 + rad], [x1 - rad, y1 - rad], size=(TRIES, 2))
            free = np.ones(TRIES, bool)
            if len(pr):
                gap = np.hypot(c[:, None, 0] - px[None, :, 0], c[:, None, 1] - px[None, :, 1])
                free &= ~np.any(gap < pr[None, :] + rad, axis=1)
            for a, b in walls:
                free &= np.hypot(*segment_offsets(c, a, b).T) >= rad
            for centre, radius in rollers:
                free &= np.hypot(*(c - centre).T) >= radius + rad
            hit = np.flatnonzero(free)
            if len(hit) == 0:
                missed += 1
                if missed == MISSES:
                    break
                continue
            missed = 0
            k = int(hit[0])
            bits.state = before
            bits.advance(2 * (k + 1))
            px, pr = np.vstack([px, c[k]]), np.append(pr, rad)
            out_x.append(c[k])
            out_r.append(rad)
        return np.array(out_x).reshape(-1, 2), np.array(out_r)


class Discharge(Updater):
    """One outlet: every `interval` cycles it takes out the discs whose centres are in its
    region, each recorded in Records.discharges (model.Outlet); but never the bed's last disc,
    which waits in the region until another comes."""

    needs = frozenset({"discs"})

    def __init__(self, outlet: Outlet, index: int) -> None:
        super().__init__(Periodic(outlet.interval))
        self.outlet, self.index = outlet, index

    def update(self, state: State, engine) -> bool:
        d = state.discs
        out = np.flatnonzero(_inside(d["x"], self.outlet.region))
        if len(out) == len(d["r"]):  # a run holds one disc at least (an empty bed has
            out = out[1:]  # nothing to advance): the first waits for more to come
        if len(out) == 0:
            return False
        rec = state.records
        rec.discharges += [{
            "cycle": state.cycle, "time": state.time, "outlet": self.index,
            "disc_id": int(rec.disc_id[i]), "r": float(d["r"][i]),
            "generation": int(rec.generation[i]), "parent": int(rec.parent[i]),
            "x": float(d["x"][i, 0]), "y": float(d["x"][i, 1]),
            "vx": float(d["v"][i, 0]), "vy": float(d["v"][i, 1]),
        } for i in out]
        keep = surviving_order(len(d["r"]), out)
        before = _energy(engine)
        engine.replace_discs(out, np.zeros((0, 2)), np.zeros(0), np.zeros((0, 2)), np.zeros(0),
                             np.zeros(0, np.int64))
        rec.feed_energy += _energy(engine) - before
        rec.strength, rec.generation = rec.strength[keep], rec.generation[keep]
        rec.disc_id, rec.parent = rec.disc_id[keep], rec.parent[keep]
        rec.n_discharged += len(out)
        return True


class Discharged(RecordRows):
    """discharge.csv: one row per disc an outlet took out (sim.history.DISCHARGE_UNITS),
    written as they go, as events.csv is written."""

    filename, units, field = "discharge.csv", DISCHARGE_UNITS, "discharges"
