"""The run loop: cycles, triggers, breakage, sampling, checkpoints (ARCHITECTURE 1-3).

`Simulation.run` advances the engine in one call up to the next cycle at which something has to
happen, then, at that cycle, in this fixed order:

    1. engine.step(k), cycle += k, time += k * dt; the detectors judge the new state and stop
       the run on an unphysical one (crushbed.sim.checks)
    2. loading: wall velocity changes due at this cycle (ALTWALL)
    3. breakage check, if its trigger fires (changes the bed: thesis 4.2-4.3, every 250 cycles)
    4. observers, which never change the bed: history sample (every 100 cycles), checkpoint

A history row holds the forces of the last step before the check and the disc count after it,
so a break shows as a step in n_discs at its check cycle and its force drop in later rows.
"""

from __future__ import annotations

import json
import sys
import time as _time
from dataclasses import asdict
from pathlib import Path

import numpy as np

from crushbed.engines import PORTABLE, Engine, make_engine
from crushbed.errors import SimulationError
from crushbed.model import Scene
from crushbed.physics import breakage as breakage_mod
from crushbed.physics import failure, stress
from crushbed.physics.breakage import surviving_order
from crushbed.sim.checks import Detectors
from crushbed.sim.history import EVENT_UNITS, HISTORY_UNITS, CsvLog
from crushbed.sim.triggers import After, Periodic, Trigger

CHECKPOINT_FORMAT = 1


class Simulation:
    """A scene advanced by an engine, with breakage and outputs.

    Args:
        scene: what to simulate.
        engine: engine name; default the scene's.
        out: output folder (history.csv, events.csv, run.json, bed CSVs, checkpoints). None
            keeps everything in memory (`self.rows`, `self.events`).
        progress: draw a progress bar on stderr (only when stderr is a terminal).
    """

    def __init__(self, scene: Scene, engine: str | None = None, out: str | Path | None = None,
                 progress: bool = False) -> None:
        self.scene = scene
        self.engine: Engine = make_engine(scene, engine)
        self.cycle = 0
        self.time = 0.0
        self.out = Path(out) if out is not None else None
        self.progress = progress and sys.stderr.isatty()
        b = scene.breakage
        self.breakage_trigger: Trigger = Periodic(b.interval) & After(b.start - 1)
        self.sample_trigger: Trigger = Periodic(scene.sample_interval)
        self.checkpoint_trigger: Trigger | None = (
            Periodic(scene.checkpoint_interval) if scene.checkpoint_interval > 0 else None
        )
        # Random strengths have their own stream, so the bed (scene.seed) and the strengths
        # can be varied apart.
        self.rng = np.random.default_rng([scene.seed, 1])
        n = scene.bed.n
        self.strength = b.strength.sample(2.0 * scene.bed.r, self.rng)
        self.generation = np.zeros(n, np.int64)
        self.disc_id = np.arange(n, dtype=np.int64)
        self.next_id = n
        self.n_broken = 0
        self.fines_area = 0.0
        self.initial_area = scene.bed.area()
        self.rows: list[dict] = []
        self.events: list[dict] = []
        self.status = "ready"
        self.wall_names = [w.name for w in scene.walls]
        self._top = scene.wall_index(scene.top_wall) if scene.walls else None
        self._history: CsvLog | None = None
        self._events_log: CsvLog | None = None
        self._last_report = None
        self._cache: dict = {}
        self.detectors = Detectors()
        self._apply_loading(0)

    # ------------------------------------------------------------------ running
    def run(self, cycles: int | None = None) -> Simulation:
        """Advance `cycles` cycles (default: the scene's). On an unphysical state the run stops
        with SimulationError (its `kind` names the detector, crushbed.sim.checks.KINDS);
        history, events and run.json keep everything up to that point."""
        cycles = self.scene.cycles if cycles is None else int(cycles)
        target = self.cycle + cycles
        self._open_outputs()
        self.status = "running"
        self._write_run_json()
        started = _time.perf_counter()
        if self.cycle == 0 and not self.rows:
            self._sample()
        if self.detectors.ke0 is None:
            self.detectors.start(self)
        try:
            while self.cycle < target:
                stop = min(x for x in self._next_cycles() + [target] if x is not None)
                k = stop - self.cycle
                dt = self.engine.dt
                self._last_report = self.engine.step(k)
                self._cache = {}
                self.cycle = stop
                self.time += k * dt
                checking = self.scene.breakage.enabled and self.breakage_trigger(self.cycle)
                # the wall-force check reads the contacts: where breakage reads them anyway, or
                # at samples when nothing breaks
                judge = checking or (not self.scene.breakage.enabled
                                     and self.sample_trigger(self.cycle))
                self.detectors.after(self, self._last_report, k * dt, contacts=judge)
                self._apply_loading(self.cycle)
                if checking:
                    self.check_breakage()
                if self.sample_trigger(self.cycle) or self.cycle == target:
                    self._sample()
                if self.checkpoint_trigger is not None and self.checkpoint_trigger(self.cycle):
                    self._auto_checkpoint()
                self._draw_progress(target)
        except SimulationError as exc:
            self.status = f"failed at cycle {self.cycle}: {exc}"
            self._finish(started)
            raise SimulationError(
                f"{exc} (stopped at cycle {self.cycle}; "
                + (f"history and run.json in {self.out})" if self.out else "no outputs)"),
                exc.kind,
            ) from exc
        except BaseException as exc:
            self.status = f"interrupted at cycle {self.cycle}: {type(exc).__name__}"
            self._finish(started)
            raise
        self.status = "completed"
        self._finish(started)
        return self

    def _next_cycles(self) -> list[int | None]:
        c = self.cycle
        nxt = [self.sample_trigger.next_after(c)]
        if self.scene.breakage.enabled:
            nxt.append(self.breakage_trigger.next_after(c))
        if self.checkpoint_trigger is not None:
            nxt.append(self.checkpoint_trigger.next_after(c))
        nxt += [s.cycle for s in self.scene.loading if s.cycle > c]
        return nxt

    def _apply_loading(self, cycle: int) -> None:
        for s in self.scene.loading:
            if s.cycle == cycle:
                self.engine.set_wall_motion(self.scene.wall_index(s.wall), s.velocity, s.spin)

    # ------------------------------------------------------------------ breakage
    def check_breakage(self) -> int:
        """Test the failure criterion on every disc and break those that fail (thesis 4.2-4.3).

        Returns the number of discs broken."""
        b = self.scene.breakage
        c = self.contacts()
        d = self.engine.discs()
        if not failure.could_fail(c, d["r"], self.strength, b).any():
            return 0  # most checks: no disc is near its strength, so no sweep is needed
        ev = failure.evaluate(c, d["x"], d["r"], self.strength, b)
        parents = np.flatnonzero(ev.fails)
        if len(parents) == 0:
            return 0
        major = None
        if b.orientation == "principal":
            major = stress.love_weber(c, d["x"], d["r"]).angle_major[parents]
        angle = breakage_mod.orientation_angles(b.orientation, len(parents), major)
        fx, fr = breakage_mod.cluster(d["x"][parents], d["r"][parents], angle)
        fv, fw = breakage_mod.fragments_velocity(d["v"][parents], d["w"][parents],
                                                 d["x"][parents], fx)
        nf = fr.size
        fmat = np.repeat(d["material"][parents], 4)
        self.engine.replace_discs(parents, fx.reshape(-1, 2), fr.reshape(-1), fv.reshape(-1, 2),
                                  fw.reshape(-1), fmat)
        self._cache = {}
        for k, p in enumerate(parents):
            self._log_event({
                "cycle": self.cycle, "disc_id": int(self.disc_id[p]), "x": d["x"][p, 0],
                "y": d["x"][p, 1], "r": d["r"][p], "generation": int(self.generation[p]),
                "value": ev.value[p], "strength": ev.strength[p], "angle": angle[k],
            })
        keep = surviving_order(len(d["r"]), parents)
        self.strength = np.concatenate([self.strength[keep],
                                        b.strength.sample(2.0 * fr.reshape(-1), self.rng)])
        self.generation = np.concatenate([self.generation[keep],
                                          np.repeat(self.generation[parents] + 1, 4)])
        self.disc_id = np.concatenate([self.disc_id[keep],
                                       np.arange(self.next_id, self.next_id + nf)])
        self.next_id += nf
        self.n_broken += len(parents)
        self.fines_area += float(np.sum(breakage_mod.fines_area(d["r"][parents])))
        self.detectors.rebase(self, d["x"])
        return len(parents)

    # ------------------------------------------------------------------ observing
    def contacts(self):
        """The engine's contact records at this cycle (read once, shared by the actions)."""
        if "contacts" not in self._cache:
            self._cache["contacts"] = self.engine.contacts()
        return self._cache["contacts"]

    def wall_normal_forces(self) -> np.ndarray:
        """Force the bed puts on each wall along the wall's outward normal (+ compressive)."""
        if "walls" not in self._cache:
            self._cache["walls"] = self._wall_normal_forces()
        return self._cache["walls"].copy()

    def wall_forces(self) -> np.ndarray:
        """The engine's wall forces at this cycle, (W, 2) (read once, shared)."""
        if "wall_forces" not in self._cache:
            self._cache["wall_forces"] = self.engine.wall_forces()
        return self._cache["wall_forces"].copy()

    def _wall_normal_forces(self) -> np.ndarray:
        f = self.wall_forces()
        out = np.zeros(len(f))
        for k, (p0, p1) in enumerate(self.engine.wall_segments()):
            u = (p1 - p0) / np.linalg.norm(p1 - p0)
            out[k] = -(f[k] @ np.array([-u[1], u[0]]))
        return out

    def sample(self) -> dict:
        """The history row for the current state (see HISTORY_UNITS)."""
        d = self.engine.discs()
        forces = self.wall_normal_forces()
        segs = self.engine.wall_segments()
        rep = self._last_report
        row = {
            "cycle": self.cycle,
            "time": self.time,
            "top_wall_y": 0.5 * float(segs[self._top][0][1] + segs[self._top][1][1])
            if self._top is not None else 0.0,
            "top_force": float(forces[self._top]) if self._top is not None else 0.0,
            "n_discs": len(d["r"]),
            "n_broken": self.n_broken,
            "fines_area": self.fines_area,
            "disc_area": float(np.pi * np.sum(d["r"] ** 2)),
            "max_overlap": rep.max_overlap if rep else 0.0,
            "kinetic_energy": rep.kinetic_energy if rep else 0.0,
            "substeps": int(getattr(self.engine, "substeps", 1)),
        }
        for name, f in zip(self.wall_names, forces, strict=True):
            row[f"force_{name}"] = float(f)
        return row

    def _sample(self) -> None:
        row = self.sample()
        self.rows.append(row)
        if self._history is None and self.out is not None:
            self._history = self._history_log(list(row))
        if self._history is not None:
            self._history.write(row)

    def _history_log(self, columns: list[str]) -> CsvLog:
        units = dict(HISTORY_UNITS, **{f"force_{n}": "force, + compressive"
                                       for n in self.wall_names})
        return CsvLog(self.out / "history.csv", columns, units)

    def _log_event(self, event: dict) -> None:
        self.events.append(event)
        if self._events_log is not None:
            self._events_log.write(event)

    def history(self) -> dict[str, np.ndarray]:
        """The sampled rows as column arrays."""
        if not self.rows:
            return {}
        return {k: np.array([r[k] for r in self.rows]) for k in self.rows[0]}

    # ------------------------------------------------------------------ outputs
    def _open_outputs(self) -> None:
        if self.out is None:
            return
        self.out.mkdir(parents=True, exist_ok=True)
        if self._events_log is None:
            self._events_log = CsvLog(self.out / "events.csv", list(EVENT_UNITS), EVENT_UNITS)
            for e in self.events:  # events from before a restart
                self._events_log.write(e)
        if self._history is None and self.rows:  # rows from before a restart
            self._history = self._history_log(list(self.rows[0]))
            for r in self.rows:
                self._history.write(r)

    def _finish(self, started: float) -> None:
        self.wall_seconds = getattr(self, "wall_seconds", 0.0) + _time.perf_counter() - started
        if self.progress:
            sys.stderr.write("\n")
        if self.out is None:
            return
        self.write_bed(self.out / "bed_final.csv")
        self._write_run_json()
        if not self.status.startswith("failed"):
            self.save_checkpoint(self.out / "checkpoints" / f"cycle_{self.cycle:07d}")
        for log in (self._history, self._events_log):
            if log is not None:
                log.close()
        self._history = self._events_log = None

    def write_bed(self, path: str | Path) -> Path:
        """The current bed as CSV: x,y,r, material (name), vx,vy,w when moving, then
        generation (0 = original disc), disc_id and strength. `crushbed run --bed` reads it."""
        from crushbed.build.scene import write_bed_csv
        from crushbed.model import Bed

        d = self.engine.discs()
        path = Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        bed = Bed(d["x"], d["r"], d["material"], d["v"], d["w"])
        write_bed_csv(path, bed, materials=[m.name for m in self.scene.materials],
                      extra={"generation": self.generation, "disc_id": self.disc_id,
                             "strength": self.strength})
        return path

    def _write_run_json(self) -> None:
        if self.out is None:
            return
        info = {
            "status": self.status,
            "cycle": self.cycle,
            "time": self.time,
            "wall_seconds": getattr(self, "wall_seconds", 0.0),
            "n_discs": self.engine.n,
            "n_broken": self.n_broken,
            "warnings": list(getattr(self.engine, "warnings", [])),
            "scene": scene_summary(self.scene),
            "engine": self.engine.settings(),
            "outputs": {"history": "history.csv", "events": "events.csv",
                        "bed": "bed_final.csv", "checkpoints": "checkpoints/"},
        }
        tmp = self.out / "run.json.tmp"
        tmp.write_text(json.dumps(info, indent=2, default=_json_default))
        tmp.replace(self.out / "run.json")

    def _draw_progress(self, target: int) -> None:
        if not self.progress:
            return
        frac = self.cycle / max(target, 1)
        bar = "#" * int(30 * frac)
        sys.stderr.write(f"\r[{bar:<30}] cycle {self.cycle}/{target}  discs {self.engine.n}  "
                         f"broken {self.n_broken}")
        sys.stderr.flush()

    # ------------------------------------------------------------------ checkpoints
    def _auto_checkpoint(self) -> None:
        if self.out is not None:
            self.save_checkpoint(self.out / "checkpoints" / f"cycle_{self.cycle:07d}")

    def save_checkpoint(self, path: str | Path) -> Path:
        """Write the full state as `path`.npz (arrays) + `path`.json (the rest). Plain data:
        loading never executes code."""
        path = Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        arrays = {f"engine/{k}": v for k, v in self.engine.get_state().items()}
        arrays.update({"sim/strength": self.strength, "sim/generation": self.generation,
                       "sim/disc_id": self.disc_id})
        np.savez(path.with_suffix(".npz"), **arrays)
        meta = {
            "format": CHECKPOINT_FORMAT,
            "engine": self.engine.name,
            "cycle": self.cycle,
            "time": self.time,
            "next_id": self.next_id,
            "n_broken": self.n_broken,
            "fines_area": self.fines_area,
            "initial_area": self.initial_area,
            "rng": self.rng.bit_generator.state,
            "rows": self.rows,
            "events": self.events,
            "scene": scene_summary(self.scene),
        }
        path.with_suffix(".json").write_text(json.dumps(meta, default=_json_default))
        return path

    @classmethod
    def from_checkpoint(cls, path: str | Path, scene: Scene, out: str | Path | None = None,
                        progress: bool = False, engine: str | None = None) -> Simulation:
        """Continue from a checkpoint. `scene` gives the settings (it may differ from the one
        that wrote the checkpoint, to branch a consolidated bed into variants, thesis 5.3); the
        discs, walls, contacts and counters come from the checkpoint. `engine` (default: the
        checkpoint's) may name another engine, which then starts from the same discs and walls
        with no contact history, so that engines can be compared from one consolidated bed."""
        path = Path(path)
        if path.suffix in (".npz", ".json"):
            path = path.with_suffix("")
        meta_path = path.with_suffix(".json")
        if not meta_path.exists() or not path.with_suffix(".npz").exists():
            raise FileNotFoundError(f"checkpoint {path}: needs both {path}.npz and {path}.json")
        meta = json.loads(meta_path.read_text())
        if meta.get("format") != CHECKPOINT_FORMAT:
            raise ValueError(f"checkpoint {path}: unknown format {meta.get('format')}")
        sim = cls(scene, engine=engine or meta["engine"], out=out, progress=progress)
        with np.load(path.with_suffix(".npz"), allow_pickle=False) as z:
            state = {k[len("engine/"):]: z[k] for k in z.files if k.startswith("engine/")}
            if sim.engine.name == meta["engine"]:
                sim.engine.set_state(state)
            else:  # another engine's checkpoint: start from its discs and walls
                sim.engine.load_portable({k: state[f"portable/{k}"] for k in PORTABLE})
            sim.strength = z["sim/strength"].copy()
            sim.generation = z["sim/generation"].copy()
            sim.disc_id = z["sim/disc_id"].copy()
        sim.cycle = int(meta["cycle"])
        sim.time = float(meta["time"])
        sim.next_id = int(meta["next_id"])
        sim.n_broken = int(meta["n_broken"])
        sim.fines_area = float(meta["fines_area"])
        sim.initial_area = float(meta["initial_area"])
        sim.rng.bit_generator.state = meta["rng"]
        sim.rows = meta["rows"]
        sim.events = meta["events"]
        # Loading steps already passed stay in force: re-apply the latest one for each wall.
        for s in sorted(scene.loading, key=lambda s: s.cycle):
            if s.cycle <= sim.cycle:
                sim.engine.set_wall_motion(scene.wall_index(s.wall), s.velocity, s.spin)
        return sim


def scene_summary(scene: Scene) -> dict:
    """The scene's parameters for run.json (the bed as counts by radius, not every disc)."""
    radii, counts = np.unique(np.round(scene.bed.r, 9), return_counts=True)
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
    }


def _json_default(o):
    if isinstance(o, np.integer):
        return int(o)
    if isinstance(o, np.floating):
        return float(o)
    if isinstance(o, np.ndarray):
        return o.tolist()
    raise TypeError(f"not JSON serialisable: {type(o).__name__}")
