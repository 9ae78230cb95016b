"""How far a run is, on stderr: a bar on a terminal, plain lines in a batch log (issue 22).

On a terminal the bar is redrawn at most 10 times a second:

    [#########.....................] 31% cycle 7100/23000  0:02 elapsed, 3,550 cycles/s,
    0:04 left  top 3.1e+06  discs 100 (0 broken)

When stderr is not a terminal (a batch job, nohup, a pipe), a line is written each time the run
has gone both another tenth of its cycles and another 30 s (whichever is rarer), and one at the
end, so that a log shows a long run's progress without a line per sample.
"""

from __future__ import annotations

import sys
import time
from typing import TextIO

from crushbed.model import Scene
from crushbed.sim.loads import short_load
from crushbed.sim.operations import Writer
from crushbed.sim.state import State
from crushbed.sim.writers import History


def clock(seconds: float) -> str:
    """h:mm:ss, or m:ss under an hour."""
    s = int(round(max(seconds, 0.0)))
    h, m = divmod(s // 60, 60)
    return f"{h}:{m:02d}:{s % 60:02d}" if h else f"{m}:{s % 60:02d}"


class Progress(Writer):
    """The run's progress at every stop: the fraction done, elapsed time, cycles per second,
    time left, the current load (crushbed.sim.loads.short_load, from the history's last row)
    and the disc count.

    Args:
        scene: what loads the bed.
        history: the run's history writer (its last row gives the load).
        stream: where to write (default stderr).
        fraction, seconds: a non-terminal stream gets a line when the run has gone both
            `fraction` of its cycles and `seconds` since the last line.
    """

    def __init__(self, scene: Scene, history: History, stream: TextIO | None = None,
                 fraction: float = 0.1, seconds: float = 30.0) -> None:
        super().__init__(None)
        self.scene = scene
        self.history = history
        self.stream = stream if stream is not None else sys.stderr
        self.terminal = bool(getattr(self.stream, "isatty", lambda: False)())
        self.fraction, self.seconds = fraction, seconds
        self._t0 = self._cycle0 = None
        self._last_t = self._last_frac = 0.0
        self._drawn = self._written = -1.0

    def start(self, state: State) -> None:
        self._t0, self._cycle0 = time.perf_counter(), state.cycle
        self._last_t, self._last_frac = self._t0, 0.0

    def line(self, state: State, now: float) -> str:
        """What the bar or a log line says at `state`."""
        done, total = state.cycle - self._cycle0, max(state.target - self._cycle0, 1)
        elapsed = now - self._t0
        rate = done / elapsed if elapsed > 0 else 0.0
        left = f"{clock((total - done) / rate)} left" if rate > 0 else "time left unknown"
        load = short_load(self.scene, self.history.rows[-1]) if self.history.rows else ""
        return (f"{100.0 * done / total:3.0f}% cycle {state.cycle}/{state.target}  "
                f"{clock(elapsed)} elapsed, {rate:,.0f} cycles/s, {left}"
                + (f"  {load}" if load else "")
                + f"  discs {state.n_discs} ({state.records.n_broken} broken)")

    def write(self, state: State) -> None:
        if self._t0 is None:
            self.start(state)
        now = self._written = time.perf_counter()
        frac = (state.cycle - self._cycle0) / max(state.target - self._cycle0, 1)
        if self.terminal:
            if now - self._drawn < 0.1 and frac < 1.0:
                return
            self._drawn = now
            bar = "#" * int(30 * frac)
            self.stream.write(f"\r[{bar:<30}] {self.line(state, now)}\033[K")
            self.stream.flush()
        elif (frac - self._last_frac >= self.fraction - 1e-12
              and now - self._last_t >= self.seconds):
            self._last_frac, self._last_t = frac, now
            self.stream.write(f"crushbed: {self.line(state, now)}\n")
            self.stream.flush()

    def finish(self, state: State, status: str) -> None:
        if self._t0 is None:
            return
        if self.terminal:
            self.stream.write("\n")
        elif self._last_frac < 1.0 and state.cycle > self._cycle0:
            # as of the last cycle's stop, not after the figures the other writers draw now
            self.stream.write(f"crushbed: {self.line(state, self._written)} "
                              f"({status.split(':')[0]})\n")
        self.stream.flush()
        self._t0 = None
