"""The errors a user sees: a scene that cannot be simulated, a run that went unphysical, and a
run stopped by a signal."""

from pathlib import Path


class SceneError(ValueError):
    """A scene, bed or setting that cannot be simulated; the message names the problem."""


class SimulationError(RuntimeError):
    """The run went unphysical or numerically unstable; the message says what and where.

    `kind` names the detector that fired (crushbed.sim.checks.KINDS): "nan", "escape",
    "overlap", "energy", "wall_force", "step" (timestep above the stable limit), "options".
    """

    def __init__(self, message: str, kind: str = "unphysical") -> None:
        super().__init__(message)
        self.kind = kind
        #: set by an engine that stopped inside a stretch of cycles: the cycle of the stretch
        #: (1 = its first) in which it stopped, so the run reports the exact cycle
        self.cycle_in_stretch: int | None = None


class Interrupted(KeyboardInterrupt):
    """The run was stopped by a signal (SIGINT, SIGTERM) at an exact cycle: the stretch under
    way was finished, and the outputs (a checkpoint included) are those of that cycle."""

    def __init__(self, signal: str, cycle: int, out: Path | None = None) -> None:
        super().__init__(f"{signal} at cycle {cycle}")
        self.signal = signal
        self.cycle = cycle
        #: the checkpoint of that cycle, where the run had an output folder
        self.checkpoint = out / "checkpoints" / f"cycle_{cycle:07d}" if out else None
