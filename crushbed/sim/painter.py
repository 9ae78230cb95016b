"""A run's figures drawn in worker processes, started when the run starts (issue 22 item 10).

Importing matplotlib (0.6-0.9 s in a fresh process here) and drawing four PNGs took 1.4-1.6 s
of a 3 s `crushbed run standard`, after the run. `Painter` starts its workers (fresh
interpreters that import crushbed.plot) at once, so that their imports overlap the run on
another core, and at the end the figures are shared out among them:

    painter = Painter()                       # at the start of the run
    painter.draw("force_curve", columns, path, title=...)     # at the end: queued
    painter.draw("bed", x, r, walls, path, ...)
    painter.wait()                            # every PNG written (or its error raised)

A job is a crushbed.plot function's name and its arguments (numpy arrays, dicts, Contacts:
plain data, pickled down a pipe to a process of our own). A worker that cannot start or dies
leaves its jobs to the calling process, which then draws them itself. Workers ignore SIGINT and
SIGTERM (the run itself stops at an exact cycle on them and still draws its figures) and exit
when their pipe closes, with the process that started them.
"""

from __future__ import annotations

import os
import pickle
import subprocess
import sys
from pathlib import Path

__all__ = ["Painter"]

_PACKAGE_ROOT = str(Path(__file__).resolve().parents[2])


class Painter:
    """Worker processes that draw crushbed.plot figures.

    Args:
        workers: how many (writers.Figures chooses: one on 2 cores, where a second one's
            import slows the run as much as it saves); 0 draws every figure in this process.
    """

    def __init__(self, workers: int = 2) -> None:
        self._procs: list[subprocess.Popen] = []
        self._jobs: list[tuple[str, tuple, dict]] = []
        # the workers import this crushbed, first on their path whatever their folder holds
        code = (f"import sys; sys.path.insert(0, {_PACKAGE_ROOT!r}); "
                "from crushbed.sim.painter import serve; serve()")
        for _ in range(workers):
            try:
                self._procs.append(subprocess.Popen(
                    [sys.executable, "-c", code], stdin=subprocess.PIPE,
                    stdout=subprocess.PIPE))
            except OSError:  # no process to be had: draw here
                break

    def draw(self, name: str, *args, **kwargs) -> None:
        """Queue crushbed.plot.`name`(*args, **kwargs); `wait` draws it."""
        self._jobs.append((name, args, kwargs))

    def wait(self) -> None:
        """Draw every queued job, shared out among the workers (in this process where none
        is alive), and return once all are written; the first job's error is raised."""
        jobs, self._jobs = self._jobs, []
        alive = [p for p in self._procs if p.poll() is None]
        sent: list[tuple[subprocess.Popen, tuple]] = []
        here = []
        for k, job in enumerate(jobs):
            proc = alive[k % len(alive)] if alive else None
            try:
                if proc is None:
                    raise BrokenPipeError
                pickle.dump(job, proc.stdin)
                proc.stdin.flush()
                sent.append((proc, job))
            except (BrokenPipeError, OSError):
                here.append(job)
        failed = None
        for proc, job in sent:
            try:
                error = pickle.load(proc.stdout)
            except (EOFError, OSError, pickle.UnpicklingError):  # the worker died: draw here
                here.append(job)
                continue
            if error is not None and failed is None:
                failed = RuntimeError(f"drawing {job[0]}: {error}")
        for name, args, kwargs in here:
            _draw(name, args, kwargs)
        if failed is not None:
            raise failed

    def close(self) -> None:
        """End the workers (they exit when their pipe closes)."""
        for p in self._procs:
            try:
                p.stdin.close()
            except OSError:
                pass
        for p in self._procs:
            try:
                p.wait(timeout=5)
            except subprocess.TimeoutExpired:
                p.kill()
        self._procs = []

    def __del__(self) -> None:
        try:
            self.close()
        except Exception:  # noqa: BLE001 - at interpreter exit anything may be gone
            pass


def _draw(name: str, args: tuple, kwargs: dict):
    from crushbed import plot

    return getattr(plot, name)(*args, **kwargs)


def serve() -> None:
    """A worker: draw each job read from stdin, answer None or the error's text on stdout."""
    import signal

    for s in (signal.SIGINT, signal.SIGTERM):
        signal.signal(s, signal.SIG_IGN)
    # the answers go down the pipe that was stdout; anything a library prints goes to stderr
    stdout = os.fdopen(os.dup(1), "wb")
    os.dup2(2, 1)
    import crushbed.plot  # noqa: F401 - the import is what the run's other core pays for

    stdin = sys.stdin.buffer
    while True:
        try:
            name, args, kwargs = pickle.load(stdin)
        except EOFError:
            return
        try:
            _draw(name, args, kwargs)
            answer = None
        except Exception as exc:  # noqa: BLE001 - told to the caller, which raises it
            answer = f"{type(exc).__name__}: {exc}"
        pickle.dump(answer, stdout)
        stdout.flush()
