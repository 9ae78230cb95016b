"""threads = "auto": which of the ball engine's two kernels runs a stretch, chosen by timing them.

The serial kernel (step.kernels(law).advance) and the threaded one (.advance_threads) give the same
results to the bit (tests/test_threads.py), so which one runs a stretch changes only how long it
takes. Whether the threads pay depends on the machine (its cores, their caches and memory), the
bed's size and how many contacts it has, none of which a fixed rule knows: on the 2-core machine
measured (benchmarks/bench_threads.py, docs/scaling.md) two threads lose below 30,000 discs and
on loose beds at every size, and win or lose by 15 % around 100,000 dense discs, where a machine
with more cores would gain more. So on a bed of FLOOR discs or more the chooser times both: it
runs the first stretches on each in turn (1, n, n, 1, after one untimed stretch on n threads,
which loads the threaded kernel), keeps the faster per cycle (medians),
and times the other again every RECHECK stretches, and whenever the bed's size has changed by a
tenth (breakage) since the choice. Below FLOOR a stretch is too short to time and the threads'
start and join at each of a cycle's parts cost more than they can save: one thread.
"""

from __future__ import annotations

import statistics

#: below this many discs "auto" is one thread, untimed
FLOOR = 20_000
#: stretches timed on each kernel per comparison
TRIALS = 2
#: after a choice, stretches before the other kernel is timed again
RECHECK = 200


class KernelChoice:
    """Chooses 1 or `threads` threads for each stretch by the per-cycle time of the last trials.

    `pick(n)` names the thread count for the next stretch of a bed of n discs; `record(threads,
    seconds, cycles, n)` reports how long it took (the caller's clock).
    """

    def __init__(self, threads: int) -> None:
        self.threads = threads
        self.choice = 1
        self._times: dict[int, list[float]] = {1: [], threads: []}
        self._plan: list[tuple[int, bool]] = []  # the stretches to come: threads, timed?
        self._since = 0  # stretches since the last choice
        self._n_chosen = 0  # the bed's size at the last choice

    def pick(self, n: int) -> int:
        if self.threads < 2 or n < FLOOR:
            return 1
        if not self._plan and (self._n_chosen == 0 or self._since >= RECHECK
                               or abs(n - self._n_chosen) > 0.1 * self._n_chosen):
            self._times = {1: [], self.threads: []}
            pairs = [(1, self.threads) if k % 2 == 0 else (self.threads, 1)
                     for k in range(TRIALS)]
            self._plan = [(t, True) for pair in pairs for t in pair]
            if self._n_chosen == 0:  # the threaded kernel's first stretch loads it: untimed
                self._plan.insert(0, (self.threads, False))
        return self._plan[0][0] if self._plan else self.choice

    def record(self, threads: int, seconds: float, cycles: int, n: int) -> None:
        if cycles <= 0 or n < FLOOR or self.threads < 2:
            return
        if self._plan and self._plan[0][0] == threads:
            _, timed = self._plan.pop(0)
            if timed:
                self._times[threads].append(seconds / cycles)
            if not self._plan:
                one, many = (statistics.median(self._times[t]) for t in (1, self.threads))
                self.choice = self.threads if many < one else 1
                self._since, self._n_chosen = 0, n
            return
        self._since += 1

    def summary(self) -> dict:
        """The last comparison's medians (s a cycle) and the choice, for run.json."""
        return {"choice": self.choice,
                "s_per_cycle": {str(t): statistics.median(v) if v else None
                                for t, v in self._times.items()}}
