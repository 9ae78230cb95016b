"""Ensembles: one function over many tasks (typically seeds), results gathered in task order.

Studies that report a mean and a spread over packings (the thesis's repeatability test, 6.2.2)
run the same simulation for many seeds. `run_many` does that on all local cores, serially in
this process, or on a Dask cluster, with the same call:

    def final_force(seed: int) -> float:            # module level, so workers can import it
        sim = Simulation(load_scene("standard", {"scene.seed": seed})).run()
        return float(sim.history()["top_force"][-1])

    if __name__ == "__main__":                      # needed: workers import this file
        parser = argparse.ArgumentParser()
        add_ensemble_arguments(parser)              # --workers N, --scheduler ADDRESS|local
        args = parser.parse_args()                  # (both from crushbed.cli.common)
        forces = ensemble.run_many(final_force, range(8), **ensemble_kwargs(args))
        print(ensemble.fmt_stats(ensemble.geo_stats(forces), "force"))

`stats`, `geo_stats` and `fmt_stats` summarise the results for a study table.

What a task function must be: a module-level function (or a `functools.partial` of one) in an
importable module or in the script being run; tasks and results must pickle. With
`workers=1` nothing is pickled, which is the place to debug a task.
"""

from __future__ import annotations

import functools
import math
import multiprocessing
import os
import pickle
import re
import sys
import time
from collections.abc import Callable, Iterable
from concurrent.futures import ProcessPoolExecutor, as_completed
from concurrent.futures.process import BrokenProcessPool
from typing import TypeVar

import numpy as np

__all__ = ["EnsembleError", "run_many", "cores", "stats", "geo_stats", "fmt_stats"]

T = TypeVar("T")
R = TypeVar("R")

DASK_HINT = "pip install 'crushbed[dask]'"

# How the local process pool starts its workers. Not "fork" (the Linux default up to Python
# 3.13), although fork itself works with crushbed: checked by experiment (Python 3.11, numba
# 0.68), forked children of a parent that has already run the numba kernel run simulations
# correctly and reuse the compiled kernel, and crushbed starts no numba threading layer (no
# parallel=True). The trouble is threads in the *parent*: fork copies only the calling thread,
# so a lock held by another thread stays locked for ever in the child. The parent is often
# multi-threaded: after one `scheduler="local"` run a "Dask-Offload" thread stays alive,
# Jupyter kernels run several threads, and Python 3.12+ warns (DeprecationWarning) on fork in
# a multi-threaded process; 3.14 made forkserver the default for that reason. "forkserver"
# forks each worker from a clean single-threaded server process instead. Its cost, measured:
# each worker imports crushbed (unless the script did, as the server imports the script) and
# loads the numba kernel from the on-disk cache, 0.2-0.4 s once per worker, not per task
# (4 standard runs on 2 cores: 0.96 s against 0.76 s forked). With an empty cache every
# worker compiles the kernel at once, in the wall time of one compile. It asks what Dask's
# (spawned) workers ask anyway: a picklable function and an `if __name__ == "__main__"` guard
# in scripts, so a script that runs on the pool also runs with --scheduler local.
_START_METHOD = "forkserver" if "forkserver" in multiprocessing.get_all_start_methods() else "spawn"

_URL_SCHEMES = ("tcp", "tls", "ws", "wss", "ucx", "inproc")
_LISTED_FAILURES = 10


class EnsembleError(RuntimeError):
    """Some tasks raised. The others ran to completion and their results are kept.

    Attributes:
        results: one entry per task, in task order: the result, or None where the task failed.
        errors: task index -> the exception it raised.
        tasks: the tasks, in order.
    """

    def __init__(self, message: str, results: list, errors: dict[int, BaseException],
                 tasks: list) -> None:
        super().__init__(message)
        self.results = results
        self.errors = errors
        self.tasks = tasks

    def __reduce__(self):  # picklable, e.g. out of a Dask task that runs an ensemble itself
        return type(self), (str(self), self.results, self.errors, self.tasks)


def run_many(func: Callable[[T], R], tasks: Iterable[T], workers: int | None = None,
             scheduler: str | None = None, progress: bool = False) -> list[R]:
    """Run `func(task)` for every task and return the results in the order of `tasks`.

    Args:
        func: a module-level callable taking one task (e.g. a seed). It is pickled by reference
            for worker processes, so not a lambda, a nested function, or a function typed into
            an interactive session (those only run with workers=1).
        tasks: the tasks; any iterable (it is read once, into a list).
        workers: how many run at once. Default: all cores this process may use. With the
            default scheduler, 1 runs the tasks one after another in this process (no pool,
            no pickling: easiest to debug). With scheduler="local", the number of Dask
            workers. Must be left None with a scheduler address (the cluster has its size).
        scheduler: None: a local process pool. "local": a Dask LocalCluster on this machine
            (one single-threaded worker process per core), closed afterwards. Anything else is
            the address of a running Dask scheduler, e.g. "tcp://10.0.0.5:8786"; crushbed and
            the module defining `func` must be importable on its workers. Dask needs
            `pip install 'crushbed[dask]'`.
        progress: draw a one-line counter on stderr (only when stderr is a terminal).

    Returns:
        The results, `results[i] = func(tasks[i])`.

    Raises:
        EnsembleError: one or more tasks raised. The message names each failed task (index and
            value) and its exception; `.results` holds the completed results (None for failed
            tasks), `.errors` the exceptions. Raised after all tasks have finished.
        TypeError: `func` cannot be sent to worker processes.
        ValueError: bad `workers` or a malformed scheduler address.
        ImportError: a scheduler was asked for but Dask distributed is not installed.
        ConnectionError: the scheduler at the address could not be reached (within Dask's
            connect timeout, distributed.comm.timeouts.connect, 30 s unless configured).

    Nothing is retried; a KeyboardInterrupt stops the ensemble and propagates.
    """
    if workers is not None and (isinstance(workers, bool) or not isinstance(workers, int)
                                or workers < 1):
        raise ValueError(f"workers must be a whole number >= 1 (or None: all cores), "
                         f"got {workers!r}")
    if scheduler is not None and (not isinstance(scheduler, str) or not scheduler.strip()):
        raise ValueError(f"scheduler must be 'local' or a scheduler address such as "
                         f"tcp://10.0.0.5:8786, got {scheduler!r}")
    tasks = list(tasks)
    results: list = [None] * len(tasks)
    errors: dict[int, BaseException] = {}
    if not tasks:
        return results
    counter = _Progress(len(tasks), progress)
    try:
        if scheduler is None and (workers == 1 or len(tasks) == 1):
            _run_serial(func, tasks, results, errors, counter)
        elif scheduler is None:
            n = min(workers or cores(), len(tasks))
            _run_pool(func, tasks, n, results, errors, counter)
        else:
            _run_dask(func, tasks, workers, scheduler.strip(), results, errors, counter)
    finally:
        counter.close()
    if errors:
        raise EnsembleError(_failure_message(tasks, errors), results, errors, tasks) \
            from errors[min(errors)]
    return results


def cores() -> int:
    """The CPUs this process may use (its affinity mask, not the whole machine's count)."""
    if hasattr(os, "process_cpu_count"):  # Python 3.13+
        n = os.process_cpu_count()
    elif hasattr(os, "sched_getaffinity"):
        n = len(os.sched_getaffinity(0))
    else:  # pragma: no cover - platforms without affinity
        n = os.cpu_count()
    return n or 1


def _run_serial(func, tasks, results, errors, counter) -> None:
    for i, task in enumerate(tasks):
        try:
            results[i] = func(task)
        except Exception as exc:  # collected, re-raised as EnsembleError
            errors[i] = exc
        counter.update(i in errors)


def _check_sendable(func) -> None:
    """Fail early, with advice, for a function that worker processes could not import."""
    target = func
    while isinstance(target, functools.partial):
        target = target.func
    if getattr(target, "__module__", None) == "__main__":
        main_file = getattr(sys.modules.get("__main__"), "__file__", None)
        if main_file is None or not os.path.isfile(main_file):
            raise TypeError(
                f"{getattr(target, '__qualname__', target)!r} was defined interactively (in "
                "__main__ without a script file), so worker processes cannot import it: put it "
                "in a module, or use workers=1 (in this process) or scheduler='local' (Dask "
                "sends such functions by value)"
            )
    try:
        pickle.dumps(func)
    except Exception as exc:  # pickling raises many kinds
        raise TypeError(
            f"{func!r} cannot be sent to worker processes ({type(exc).__name__}: {exc}): it "
            "must be a module-level function, not a lambda or a nested function; "
            "workers=1 runs anything, in this process"
        ) from exc


def _one_kernel_thread() -> None:
    """In a worker: the ball kernel's threads = "auto" takes one thread, as the workers
    already run one task per core."""
    from crushbed.engines import KERNEL_THREADS_CAP

    os.environ[KERNEL_THREADS_CAP] = "1"


def _run_pool(func, tasks, n, results, errors, counter) -> None:
    _check_sendable(func)
    context = multiprocessing.get_context(_START_METHOD)
    with ProcessPoolExecutor(max_workers=n, mp_context=context,
                             initializer=_one_kernel_thread) as pool:
        futures = {pool.submit(func, task): i for i, task in enumerate(tasks)}
        try:
            for future in as_completed(futures):
                i = futures[future]
                exc = future.exception()
                if exc is None:
                    results[i] = future.result()
                else:
                    errors[i] = exc
                counter.update(exc is not None)
        except BaseException:  # Ctrl-C: start nothing more
            pool.shutdown(wait=False, cancel_futures=True)
            raise


def _check_address(address: str) -> None:
    scheme = address.split("://", 1)[0].lower() if "://" in address else None
    if scheme in ("http", "https"):
        raise ValueError(
            f"scheduler address {address!r} looks like the Dask dashboard (a web page); give "
            "the scheduler's own address, usually tcp://HOST:8786"
        )
    if scheme is not None and scheme not in _URL_SCHEMES:
        raise ValueError(f"scheduler address {address!r}: unknown protocol {scheme!r}; "
                         "expected e.g. tcp://10.0.0.5:8786, or 'local'")
    rest = address.split("://", 1)[-1]
    if scheme != "inproc" and not re.fullmatch(r".+:\d+", rest):
        raise ValueError(f"scheduler address {address!r} has no port; expected "
                         "e.g. tcp://10.0.0.5:8786, or 'local' for a cluster on this machine")


def _run_dask(func, tasks, workers, scheduler, results, errors, counter) -> None:
    try:
        import distributed
    except ImportError as exc:
        raise ImportError(f"scheduler={scheduler!r} needs Dask distributed: {DASK_HINT}") from exc
    if scheduler.lower() == "local":
        cluster = distributed.LocalCluster(
            n_workers=min(workers or cores(), len(tasks)), threads_per_worker=1,
            processes=True, dashboard_address=None,
        )
        with cluster, distributed.Client(cluster) as client:
            client.run(_one_kernel_thread)
            _gather_dask(distributed, client, func, tasks, results, errors, counter)
        return
    if workers is not None:
        raise ValueError(f"workers={workers} has no effect with the scheduler at {scheduler}: "
                         "the cluster's size is set by the workers started on it")
    _check_address(scheduler)
    try:
        client = distributed.Client(scheduler)
    except OSError as exc:  # includes TimeoutError
        raise ConnectionError(
            f"could not reach the Dask scheduler at {scheduler} ({exc}). Is it running? Start "
            "one with `dask scheduler` and workers with `dask worker ADDRESS`, or use "
            "scheduler='local' for a cluster on this machine"
        ) from exc
    with client:
        _gather_dask(distributed, client, func, tasks, results, errors, counter)


def _gather_dask(distributed, client, func, tasks, results, errors, counter) -> None:
    # pure=False: every task is run, even two equal ones (func may draw random numbers)
    futures = client.map(func, tasks, pure=False)
    index = {future.key: i for i, future in enumerate(futures)}
    try:
        for future in distributed.as_completed(futures):
            i = index[future.key]
            try:
                results[i] = future.result()
            except Exception as exc:  # collected, re-raised as EnsembleError
                errors[i] = exc
            counter.update(i in errors)
    except BaseException:
        client.cancel(futures)
        raise


def _failure_message(tasks: list, errors: dict[int, BaseException]) -> str:
    lines = [f"{len(errors)} of {len(tasks)} tasks failed (the others' results are in "
             ".results):"]
    for i in sorted(errors)[:_LISTED_FAILURES]:
        task = repr(tasks[i])
        task = task if len(task) <= 60 else task[:57] + "..."
        exc = errors[i]
        lines.append(f"  task {i} ({task}): {type(exc).__name__}: {exc}")
    if len(errors) > _LISTED_FAILURES:
        lines.append(f"  ... and {len(errors) - _LISTED_FAILURES} more (see .errors)")
    if any(isinstance(e, BrokenProcessPool) for e in errors.values()):
        lines.append("  (a worker process died: it crashed, was killed (e.g. for memory), could "
                     "not unpickle the function or task, or the script that calls run_many "
                     "lacks `if __name__ == \"__main__\":`; its own traceback, if any, is "
                     "printed above. workers=1 runs the tasks in this process.)")
    return "\n".join(lines)


class _Progress:
    """`ensemble: 3/8 done, 1 failed, 12 s, ~20 s left` on one stderr line."""

    def __init__(self, total: int, enabled: bool) -> None:
        self.total = total
        self.enabled = enabled and sys.stderr.isatty()
        self.done = 0
        self.failed = 0
        self.started = time.perf_counter()
        self._draw()

    def update(self, failed: bool) -> None:
        self.done += 1
        self.failed += bool(failed)
        self._draw()

    def _draw(self) -> None:
        if not self.enabled:
            return
        elapsed = time.perf_counter() - self.started
        text = f"ensemble: {self.done}/{self.total} done"
        if self.failed:
            text += f", {self.failed} failed"
        text += f", {elapsed:.0f} s"
        if 0 < self.done < self.total:
            text += f", ~{elapsed / self.done * (self.total - self.done):.0f} s left"
        sys.stderr.write("\r" + text + "\x1b[K")
        sys.stderr.flush()

    def close(self) -> None:
        if self.enabled:
            sys.stderr.write("\n")
            sys.stderr.flush()


# ------------------------------------------------------------------------- statistics
def _floats(values: Iterable) -> np.ndarray:
    """Values as a flat float array; None (a failed run in EnsembleError.results) -> NaN."""
    if not isinstance(values, np.ndarray):
        values = [np.nan if v is None else v for v in values]
    return np.asarray(values, dtype=float).ravel()


def _summary(x: np.ndarray) -> dict[str, float]:
    if x.size == 0:
        return dict.fromkeys(("mean", "std", "min", "max", "median"), math.nan)
    return {
        "mean": float(np.mean(x)),
        "std": float(np.std(x, ddof=1)) if x.size > 1 else 0.0,
        "min": float(np.min(x)),
        "max": float(np.max(x)),
        "median": float(np.median(x)),
    }


def stats(values: Iterable) -> dict[str, float | int]:
    """Summary of a quantity over an ensemble; NaN and None (failed runs) are left out.

    Returns:
        n (values used), n_missing (NaN or None), mean, std (sample standard deviation, ddof=1;
        0.0 for a single value), min, max, median. With no values, all but the counts are NaN.
    """
    a = _floats(values)
    missing = np.isnan(a)
    x = a[~missing]
    return {"n": int(x.size), "n_missing": int(missing.sum()), **_summary(x)}


def geo_stats(values: Iterable) -> dict[str, float | int]:
    """Summary of a positive quantity that varies by factors (forces, stresses), on log10.

    NaN and None are left out and counted in n_missing; zero and negative values have no
    logarithm, so they are left out too and counted in n_nonpositive.

    Returns:
        n, n_missing, n_nonpositive; mean: the geometric mean, 10**mean(log10 x); factor: the
        spread as a factor, 10**std(log10 x) (ddof=1; 1.0 for a single value), so about
        two-thirds of runs lie within mean/factor .. mean*factor; min, max; median
        (10**median(log10 x)); log10_mean, log10_std: the same on the log scale.
    """
    a = _floats(values)
    missing = np.isnan(a)
    nonpositive = ~missing & (a <= 0)
    x = a[~missing & ~nonpositive]
    s = _summary(np.log10(x))
    return {
        "n": int(x.size), "n_missing": int(missing.sum()),
        "n_nonpositive": int(nonpositive.sum()),
        "mean": 10.0 ** s["mean"], "factor": 10.0 ** s["std"],
        "min": float(np.min(x)) if x.size else math.nan,
        "max": float(np.max(x)) if x.size else math.nan,
        "median": 10.0 ** s["median"],
        "log10_mean": s["mean"], "log10_std": s["std"],
    }


def _sci(x: float) -> str:
    """Two significant figures, short exponent: 6.7e9, 5.0e-3."""
    mantissa, exponent = f"{x:.1e}".split("e")
    return f"{mantissa}e{int(exponent)}"


def _decimals(std: float) -> int | None:
    """Decimals that show the spread to one significant figure (two if it starts with 1)."""
    if not (std > 0 and math.isfinite(std)):
        return None
    e = math.floor(math.log10(std))
    lead = int(std / 10.0**e + 1e-9)
    return max(0, min(8, -e + (lead == 1)))


def fmt_stats(s: dict, kind: str | None = None) -> str:
    """A short, table-ready string for `stats` or `geo_stats` output.

    kind:
        "plain": mean ± std (min–max), the std to one significant figure and the rest to the
            same decimals: "0.42 ± 0.08 (0.34–0.50)".
        "cycles": in thousands, to 0.1K (the history samples every 100 cycles):
            "21.4K ± 0.3K (21.0–22.0K)".
        "force": a geo_stats summary: geometric mean ×/÷ factor (min–max), two significant
            figures: "6.7e9 ×/÷ 1.2 (5.6e9–7.5e9)".
        None (default): "force" for geo_stats output, else "plain".

    A single value is shown alone with "[n=1]"; missing and non-positive values left out are
    noted in brackets, e.g. "21.4K ± 0.3K (21.0–22.0K) [1 missing]"; no values: "n/a".
    """
    geometric = "factor" in s
    kind = kind or ("force" if geometric else "plain")
    if kind not in ("plain", "cycles", "force"):
        raise ValueError(f"kind must be 'plain', 'cycles' or 'force', got {kind!r}")
    if (kind == "force") != geometric:
        raise ValueError("kind='force' formats geo_stats(...) output, and geo_stats output "
                         "only formats as kind='force'")
    notes = []
    if s["n"] == 1:
        notes.append("n=1")
    if s.get("n_missing"):
        notes.append(f"{s['n_missing']} missing")
    if s.get("n_nonpositive"):
        notes.append(f"{s['n_nonpositive']} ≤ 0 left out")
    if s["n"] == 0:
        text = "n/a"
    elif kind == "force":
        text = _sci(s["mean"])
        if s["n"] > 1:
            text += f" ×/÷ {s['factor']:.3g} ({_sci(s['min'])}–{_sci(s['max'])})"
    elif kind == "cycles":
        def k(v: float) -> str:
            return f"{v / 1e3:.1f}"
        text = f"{k(s['mean'])}K"
        if s["n"] > 1:
            text += f" ± {k(s['std'])}K ({k(s['min'])}–{k(s['max'])}K)"
    else:
        d = _decimals(s["std"]) if s["n"] > 1 else None

        def p(v: float) -> str:
            return f"{v:.3g}" if d is None else f"{v:.{d}f}"
        text = p(s["mean"])
        if s["n"] > 1:
            text += f" ± {p(s['std']) if d is not None else '0'} ({p(s['min'])}–{p(s['max'])})"
    return text + (f" [{', '.join(notes)}]" if notes else "")
