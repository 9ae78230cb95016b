"""The run loop: one Simulation, its operations on triggers (docs/architecture.md).

Everything periodic is an operation attached to `Simulation.operations` (checks, updaters,
writers: crushbed.sim.operations); nothing outside this loop advances the engine in chunks. A
tool that looks at a run every N cycles attaches a writer.
"""

from __future__ import annotations

import contextlib
import signal
import threading
import time as _time
import weakref
from dataclasses import asdict
from pathlib import Path

import numpy as np

from crushbed.engines import (
    PORTABLE,
    ROLLER_PORTABLE,
    Engine,
    loading_choice,
    make_engine,
    resolve_loading,
)
from crushbed.errors import Interrupted, SceneError, SimulationError
from crushbed.model import Scene
from crushbed.scenes.checks import scene_warnings
from crushbed.scenes.scene import scene_data
from crushbed.sim import checkpoint as ckpt
from crushbed.sim import run_folder
from crushbed.sim.checks import EnergyCheck, EscapeCheck, WallForceCheck
from crushbed.sim.feed import Discharge, Discharged, Feed
from crushbed.sim.history import numerical_losses
from crushbed.sim.operations import Operations
from crushbed.sim.progress import Progress
from crushbed.sim.psd import SizeDistribution
from crushbed.sim.state import NEEDS, Records, State
from crushbed.sim.updaters import Breakage, Loading
from crushbed.sim.writers import (
    Checkpoints,
    Events,
    Figures,
    FinalBed,
    History,
    RunInfo,
    Snapshot,
    snapshot,
    write_bed,
)


class Simulation:
    """A scene advanced by an engine, with its operations.

    Made with the scene's own operations: the checks `EscapeCheck`, `EnergyCheck` and
    `WallForceCheck`; the updaters `Loading` and `Breakage` (when the scene breaks discs);
    the writer `History` (rows in memory, and history.csv with `out`) and, with `out`, the
    writers `Events`, `FinalBed`, `RunInfo` and `Checkpoints`, and `Figures` with `figures`;
    `Progress` with `progress`. Attach more to `operations.checks / updaters / writers`.

    Args:
        scene: what to simulate.
        engine: engine name; default the scene's.
        out: output folder (history.csv, events.csv, run.json, bed_final.csv, checkpoints/).
            None keeps everything in memory (`rows`, `events`).
        progress: report progress on stderr (a bar on a terminal, else a line now and then).
        figures: with `out`, draw the figures at the end of each run call (force_curve.png,
            energy.png, bed_final.png, psd.png; crushbed.sim.writers.Figures).
    """

    def __init__(self, scene: Scene, engine: str | None = None, out: str | Path | None = None,
                 progress: bool = False, figures: bool = False) -> None:
        # platen.mode "auto" made the engine's own (kinematic on ball, spring on pymunk)
        self.loading_choice = loading_choice(scene, engine)
        self.scene = scene = resolve_loading(scene, engine)
        self.engine: Engine = make_engine(scene, engine)
        self.cycle = 0
        self.time = 0.0
        self.out = Path(out) if out is not None else None
        self.status = "ready"
        self.wall_seconds = 0.0
        self.report = None
        # doubtful but maybe meant (an open box): run.json lists them with the engine's
        self.scene_warnings: list[str] = scene_warnings(scene)
        self.restarted_from: dict | None = None  # set by from_checkpoint, for run.json
        # Random strengths have their own stream, so the bed (scene.seed) and the strengths
        # can be varied apart.
        self.rng = np.random.default_rng([scene.seed, 1])
        self.records = Records.fresh(scene.breakage.strength.sample(2.0 * scene.bed.r, self.rng),
                                     scene.bed.area())
        self.operations = ops = Operations()
        self.history_writer = History(scene, scene.sample_interval, self.out)
        self.loading = Loading(scene)
        breakage = Breakage(scene, self.rng) if scene.breakage.enabled else None
        # the wall-force check reads the contacts: where breakage reads them anyway, or at
        # samples when nothing breaks
        ops.checks += [EscapeCheck(), EnergyCheck(scene),
                       WallForceCheck(scene, (breakage or self.history_writer).trigger)]
        ops.updaters += [self.loading] + ([breakage] if breakage else [])
        # the charge fed in and the product taken out (their own random stream)
        self.feed_rng = np.random.default_rng([scene.seed, 2])
        self.feeds = [Feed(scene, inlet, self.feed_rng) for inlet in scene.inlets]
        ops.updaters += self.feeds
        ops.updaters += [Discharge(outlet, k) for k, outlet in enumerate(scene.outlets)]
        if self.out is not None:
            self.out.mkdir(parents=True, exist_ok=True)
            ops.writers.append(Events(self.out))
            if scene.outlets:
                ops.writers.append(Discharged(self.out))
        ops.writers.append(self.history_writer)
        if self.out is not None:
            ops.writers += [
                FinalBed(scene, self.out / "bed_final.csv"),
                RunInfo(self.out / "run.json", _weakly(self.run_info)),
                Checkpoints(self.out / "checkpoints", _weakly(self.save_checkpoint),
                            scene.checkpoint_interval or None),
            ]
        if self.out is not None:  # psd.csv always, psd.png with the other figures
            ops.writers.append(SizeDistribution(scene, self.out))
        if figures and self.out is not None:
            ops.writers.append(Figures(scene, self.history_writer, self.out))
        if progress:
            ops.writers.append(Progress(scene, self.history_writer))
        self.loading.apply_through(self.engine, 0)
        self._target = 0

    # ------------------------------------------------------------------ running
    def run(self, cycles: int | None = None) -> Simulation:
        """Advance `cycles` cycles (default: the scene's).

        The loop advances the engine in one call up to the next cycle at which an operation is
        due (or the end), then, at that cycle, in this fixed order:

            1. engine.step(k); cycle += k; time += k * dt
            2. the state the due operations need is fetched from the engine, once
            3. checks judge it and stop the run on an unphysical one (crushbed.sim.checks)
            4. updaters change the run, in order: loading (ALTWALL wall and roller velocities),
               breakage (thesis 4.2-4.3, every 250 cycles), the inlets' feeds and the outlets'
               discharges; after one that changed the discs, every operation hears
               `bed_changed` and the state is fetched again
            5. writers observe, in order: events, history (every sample interval and at the
               last cycle), then the others (checkpoints, progress, snapshots, user writers)

        Before the first stretch every operation's `start` runs (the history's cycle-0 row),
        and after the last its `finish` (final bed, run.json, the last checkpoint), also when
        the run stops. On an unphysical state the run stops with SimulationError (its `kind`
        names the check, crushbed.sim.checks.KINDS); the outputs keep everything up to there.
        """
        cycles = self.scene.cycles if cycles is None else int(cycles)
        target = self.cycle + cycles
        self._target = target
        with run_folder.lock(self.out), _signals_stop_the_loop() as signalled:
            self._run(target, signalled)
        return self

    def _run(self, target: int, signalled: list) -> None:
        self.status = "running"
        started = _time.perf_counter()
        try:
            self._start()
            while self.cycle < target and not signalled:
                self._advance(target)
            if signalled:  # the stretch under way has finished: this cycle is exact
                raise Interrupted(signalled[0], self.cycle, self.out)
        except SimulationError as exc:
            self.status = f"failed at cycle {self.cycle}: {exc}"
            self._finish_after(exc, started)
            stopped = SimulationError(
                f"{exc} (stopped at cycle {self.cycle}; "
                + (f"history and run.json in {self.out})" if self.out else "no outputs)"),
                exc.kind)
            for note in getattr(exc, "__notes__", []):
                stopped.add_note(note)
            raise stopped from exc
        except Interrupted as exc:
            self.status = f"interrupted at cycle {self.cycle}: {exc.signal}"
            self._finish_after(exc, started)
            raise
        except BaseException as exc:
            # raised inside a stretch: the engine may be past self.cycle, so no checkpoint
            # is written (Checkpoints.finish), only the files that say where it stopped
            self.status = f"crashed at cycle {self.cycle}: {type(exc).__name__}"
            self._finish_after(exc, started)
            raise
        self.status = "completed"
        self._finish(started)

    def _start(self) -> None:
        state = self.state()
        for op in self.operations:
            op.start(state)

    def _advance(self, target: int) -> None:
        ops = self.operations
        stop = target
        for op in ops:
            c = op.next_after(self.cycle)
            if c is not None and c <= self.cycle:
                raise RuntimeError(f"{type(op).__name__}: its trigger {op.trigger!r} gave "
                                   f"cycle {c} as the next after {self.cycle}")
            if c is not None:
                stop = min(stop, c)
        k = stop - self.cycle
        dt = self.engine.dt
        try:
            self.report = self.engine.step(k)
        except SimulationError as exc:
            if exc.cycle_in_stretch is not None:  # where in the stretch the engine stopped
                self.cycle += exc.cycle_in_stretch
                self.time += exc.cycle_in_stretch * dt
            raise
        self.cycle = stop
        self.time += k * dt
        elapsed = k * dt
        checks = [op for op in ops.checks if op.due(stop, target)]
        updaters = [op for op in ops.updaters if op.due(stop, target)]
        writers = [op for op in ops.writers if op.due(stop, target)]
        state = self.state(_union(checks + updaters + writers), elapsed)
        for op in checks:
            op.check(state.view(op.needs))
        for op in updaters:
            before = state.fetched("discs")
            if before is None:
                before = self.engine.discs()
            if op.update(state.view(op.needs), self.engine):
                state = self.state(NEEDS, elapsed)  # the discs changed: read everything anew
                for other in ops:
                    other.bed_changed(state, before)
        for op in writers:
            op.write(state.view(op.needs))

    def _finish(self, started: float) -> None:
        """Every operation's `finish`, each even when another one failed, run.json's last (it
        lists the files the others wrote); the first failure is raised after all have run."""
        self.wall_seconds += _time.perf_counter() - started
        state = self.state()
        failed = None
        for op in sorted(self.operations, key=lambda op: isinstance(op, RunInfo)):
            try:
                op.finish(state, self.status)
            except Exception as exc:
                failed = failed or exc
        if failed is not None:
            raise failed

    def _finish_after(self, exc: BaseException, started: float) -> None:
        """_finish on the way out of a failed run: a failure there is noted on `exc`, which
        stays the error the caller sees."""
        try:
            self._finish(started)
        except Exception as err:
            exc.add_note(f"and then writing the outputs failed: {type(err).__name__}: {err}")

    def state(self, needs=NEEDS, elapsed: float = 0.0) -> State:
        """The run now, with `needs` (default: everything) read from the engine."""
        return State.fetch(self.engine, set(needs), cycle=self.cycle, time=self.time,
                           dt=self.engine.dt, elapsed=elapsed, report=self.report,
                           records=self.records, target=self._target,
                           substeps=self.engine.substeps, n_discs=self.engine.n)

    # ------------------------------------------------------------------ reading
    @property
    def rows(self) -> list[dict]:
        """The history rows so far (crushbed.sim.history.HISTORY_UNITS)."""
        return self.history_writer.rows

    @property
    def events(self) -> list[dict]:
        """One dict per break so far (crushbed.sim.history.EVENT_UNITS)."""
        return self.records.events

    def history(self) -> dict[str, np.ndarray]:
        """The history rows as column arrays."""
        return self.history_writer.columns()

    def sample(self) -> dict:
        """The history row for the current state (not recorded)."""
        return self.history_writer.row(self.state(self.history_writer.needs))

    def contacts(self):
        """The engine's contact records now (SPEC 4)."""
        return self.engine.contacts()

    def wall_normal_forces(self) -> np.ndarray:
        """The bed's force on each wall along the wall's outward normal (+ compressive)."""
        return self.state({"wall_forces", "walls"}).wall_normal_forces.copy()

    # the bed's records (crushbed.sim.state.Records), read as the run's attributes
    @property
    def generation(self) -> np.ndarray:
        return self.records.generation

    @property
    def disc_id(self) -> np.ndarray:
        return self.records.disc_id

    @property
    def strength(self) -> np.ndarray:
        return self.records.strength

    @property
    def n_broken(self) -> int:
        return self.records.n_broken

    @property
    def next_id(self) -> int:
        return self.records.next_id

    @property
    def fines_area(self) -> float:
        return self.records.fines_area

    @property
    def initial_area(self) -> float:
        return self.records.initial_area

    def snapshot(self, contacts: bool = True) -> Snapshot:
        """A copy of the bed now (crushbed.sim.writers.Snapshot)."""
        return snapshot(self.state(), self.scene.top_index, contacts)

    def write_bed(self, path: str | Path) -> Path:
        """The current bed as CSV: x,y,r, material (name), vx,vy,w when moving, then
        generation (0 = original disc), disc_id and strength. `crushbed run --bed` reads it."""
        return write_bed(path, self.state({"discs"}), [m.name for m in self.scene.materials])

    def run_warnings(self) -> list[str]:
        """What the run found doubtful by now: the engine's, an inlet that cannot keep up with
        its rate, and the budget's (`budget_warnings`); the scene's are `scene_warnings`."""
        return [*self.engine.warnings, *(w for f in self.feeds for w in f.warnings),
                *self.budget_warnings()]

    def budget_warnings(self) -> list[str]:
        """Where the velocity cap or global damping took more than 5 % of the work put in by
        now (crushbed.sim.history.numerical_losses)."""
        return numerical_losses(self.rows[-1]) if self.rows else []

    def run_info(self, status: str | None = None) -> dict:
        """What run.json holds: the status, counters, warnings, the scene that ran (every
        setting, as the scene file's keys), the engine's settings and the output files."""
        return {
            "status": status or self.status,
            "cycle": self.cycle,
            "time": self.time,
            "wall_seconds": self.wall_seconds,
            "n_discs": self.engine.n,
            "n_broken": self.records.n_broken,
            "warnings": [*self.scene_warnings, *self.run_warnings()],
            # the whole scene, as a scene file's keys: parse_scene(run.json's "scene") runs it
            # again (crushbed.scenes.scene.scene_data); the bed's counts by radius beside it
            "scene": scene_data(self.scene),
            "bed": scene_summary(self.scene)["bed"],
            **({"loading_choice": self.loading_choice} if self.loading_choice else {}),
            **({"restarted_from": self.restarted_from} if self.restarted_from else {}),
            "engine": self.engine.settings(),
            "outputs": run_folder.outputs(self.out) if self.out is not None else [],
        }

    # ------------------------------------------------------------------ checkpoints
    def save_checkpoint(self, path: str | Path) -> Path:
        """Write the full state as `path`.npz (arrays) + `path`.json (the rest). Plain data:
        loading never executes code."""
        return ckpt.save(path, ckpt.Checkpoint(
            self.engine.name, self.engine.get_state(), self.cycle, self.time, self.records,
            self.rng.bit_generator.state, self.rows, scene_summary(self.scene),
            self.out / "history.csv" if self.history_writer.out is not None else None,
            discharges=(self.out / "discharge.csv"
                        if self.operations.find(Discharged) is not None else None),
            feed={"rng": self.feed_rng.bit_generator.state,
                  "inlets": [f.state() for f in self.feeds]} if self.feeds else None))

    @classmethod
    def from_checkpoint(cls, path: str | Path, scene: Scene, out: str | Path | None = None,
                        progress: bool = False, engine: str | None = None,
                        redraw_strengths: bool = False, figures: bool = False) -> Simulation:
        """Continue from a checkpoint. `scene` gives the settings (it may differ from the one
        that wrote the checkpoint, to branch a consolidated bed into variants, thesis 5.3); the
        discs, walls, contacts and counters come from the checkpoint. `engine` (default: the
        checkpoint's) may name another engine, which then starts from the same discs and walls
        with no contact history, so that engines can be compared from one consolidated bed.
        `redraw_strengths` draws every disc's strength anew from the scene's strength model (a
        branch with another criterion's units, or Weibull strengths)."""
        ck = ckpt.load(path, scene)  # checked against the scene that continues it
        if ((engine or ck.engine) != ck.engine and scene.rollers
                and "portable/roller_x" not in ck.engine_state):
            raise SceneError(f"checkpoint {ck.where('.npz')}: array 'engine/portable/roller_x' "
                             "is missing: it was written before rollers moved between engines;"
                             f" continue it on the {ck.engine} engine")
        sim = cls(scene, engine=engine or ck.engine, out=out, progress=progress,
                  figures=figures)
        if sim.engine.name == ck.engine:
            sim.engine.set_state(ck.engine_state)
        else:  # another engine's checkpoint: start from its discs and walls
            sim.engine.load_portable({k: ck.engine_state[f"portable/{k}"]
                                      for k in (*PORTABLE, *ROLLER_PORTABLE)
                                      if f"portable/{k}" in ck.engine_state})
        sim.records = ck.records
        sim.cycle, sim.time = ck.cycle, ck.time
        # the discs and walls are the checkpoint's, whatever the scene's [bed] says
        sim.restarted_from = {"checkpoint": str(ck.path), "cycle": ck.cycle,
                              "engine": ck.engine, "scene": ck.scene.get("name"),
                              "bed": f"the checkpoint's {sim.engine.n} discs (the scene's "
                                     "[bed] is not used)"}
        changed = ckpt.changed_settings(ck.scene, scene_summary(scene))
        if changed:  # applied: the discs and rollers are the checkpoint's, the settings these
            sim.restarted_from["changed"] = changed
        # a roller's drive the scene changes (or a part it makes kinematic) is the scene's,
        # else the one the run had reached
        was = ck.scene.get("rollers")
        now = scene_data(scene, bed=False)["roller"]
        if isinstance(was, list) and len(was) == len(now):
            for k, (old, new) in enumerate(zip(was, now, strict=True)):
                if isinstance(old, dict) and any(old.get(key) != new[key] for key in
                                                 ("velocity", "spin", "translate", "rotate")):
                    sim.engine.set_roller_motion(k, new["velocity"], new["spin"])
        ckpt.restore_rng(sim.rng, ck)
        sim._restore_feed(ck)
        sim.history_writer.rows = ck.rows
        if ck.history_missing:  # the checkpoint's last row carries the history on
            sim.history_writer.continue_after(ck.rows[-1])
            said = (f"the history before cycle {ck.cycle} is gone ({ck.history_missing} is "
                    f"missing): this run's history.csv starts at cycle {ck.cycle}, from the "
                    "row the checkpoint carries")
            sim.restarted_from["history"] = said
            sim.scene_warnings.append(said)
        if sim.out is not None and ck.records.discharges and not scene.outlets:
            # a restart without the outlets still keeps the discharges so far
            sim.operations.writers.insert(1, Discharged(sim.out))
        if sim.engine.name != ck.engine:
            sim.history_writer.engine_changed(sim.state({"energy"}))
        # Loading steps already passed stay in force: re-apply the latest one for each wall.
        sim.loading.apply_through(sim.engine, sim.cycle)
        if redraw_strengths:
            sim.records.strength = scene.breakage.strength.sample(
                2.0 * sim.engine.discs()["r"], sim.rng)
        return sim


    def _restore_feed(self, ck: ckpt.Checkpoint) -> None:
        """The inlets go on where the checkpoint's left off: their random stream, what each
        rate still owes and when each last fed. A scene with other inlets than the checkpoint's
        run starts their feed afresh, and run.json's restarted_from says so."""
        if not self.feeds:
            return
        saved = ck.feed["inlets"] if ck.feed is not None else []
        if len(saved) != len(self.feeds):
            self.restarted_from["feed"] = (
                f"the scene's {len(self.feeds)} inlet(s) start their feed afresh (the "
                f"checkpoint's run had {len(saved)})")
            return
        self.feed_rng.bit_generator.state = ck.feed["rng"]
        for feed, state in zip(self.feeds, saved, strict=True):
            feed.restore(state)


@contextlib.contextmanager
def _signals_stop_the_loop():
    """While the loop runs, SIGINT and SIGTERM only ask it to stop: the handler records the
    signal, the engine finishes the stretch under way (a signal inside compiled code must not
    raise there), and the loop stops at that exact cycle. The handlers are put back after.
    In a thread other than the main one (where signals cannot be handled) nothing changes."""
    signalled: list[str] = []
    if threading.current_thread() is not threading.main_thread():
        yield signalled
        return

    def ask_to_stop(signum, frame):
        signalled.append(signal.Signals(signum).name)

    old = {s: signal.signal(s, ask_to_stop) for s in (signal.SIGINT, signal.SIGTERM)}
    try:
        yield signalled
    finally:
        for s, handler in old.items():
            signal.signal(s, handler)


def _weakly(method):
    """`method` without a reference to its object: a writer holding it keeps no cycle with the
    Simulation (pymunk's Space is then freed with it, not at interpreter exit)."""
    ref = weakref.WeakMethod(method)
    return lambda *args: ref()(*args)


def _union(ops) -> set[str]:
    out: set[str] = set()
    for op in ops:
        out |= set(op.needs)
    return out


def scene_summary(scene: Scene) -> dict:
    """The scene's parameters for run.json (the bed as counts by radius, not every disc)."""
    radii, counts = np.unique(np.round(scene.bed.r, 9), return_counts=True)
    data = scene_data(scene, bed=False)
    return {
        "name": scene.name,
        "seed": scene.seed,
        "engine": scene.engine,
        "cycles": scene.cycles,
        "sample_interval": scene.sample_interval,
        "checkpoint_interval": scene.checkpoint_interval,
        "bed": {"n_discs": scene.bed.n, "radius_counts": {repr(float(r)): int(c)
                                                          for r, c in zip(radii, counts,
                                                                          strict=True)},
                "area": scene.bed.area()},
        "walls": [{"name": w.name, "point": w.point.tolist(), "angle": w.angle,
                   "length": w.length, "material": scene.materials[w.material].name,
                   "velocity": w.velocity.tolist(), "spin": w.spin} for w in scene.walls],
        "materials": [asdict(m) for m in scene.materials],
        "timestep": asdict(scene.timestep),
        "damping": {"global": scene.damping.global_, "contact": scene.damping.contact},
        "breakage": asdict(scene.breakage),
        "velocity_cap": scene.velocity_cap,
        "gravity": list(scene.gravity),
        "loading": [asdict(s) for s in scene.loading],
        "top_wall": scene.top_wall,
        "engine_options": scene.engine_options,
        # what a restart compares (checkpoint.changed_settings), as a scene file gives them
        "rollers": data["roller"],
        "inlets": data["inlet"],
        "outlets": data["outlet"],
        "cell": data.get("cell"),
    }
