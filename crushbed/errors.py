"""The two errors a user sees: a scene that cannot be simulated, and a run that went unphysical."""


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
