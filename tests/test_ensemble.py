"""crushbed.analysis.ensemble: run_many on each backend (serial, process pool, Dask), failures,
the shared flags, and the summary statistics.

The task functions are at module level: worker processes import this module by name to
unpickle them (pytest puts tests/ on sys.path, and the workers inherit it).
"""

from __future__ import annotations

import io
import math
import os
import re
import socket
import sys
import time

import numpy as np
import pytest

from crushbed.analysis.ensemble import EnsembleError, fmt_stats, geo_stats, run_many, stats

SEEDS = [3, 1, 2, 5]


def short_run(seed: int) -> tuple[float, float]:
    """A 300-cycle standard-scene run: the top-wall force and the mean height of the discs at
    the end (the height depends on the packing, so each seed gives a different number)."""
    from crushbed.scenes.scene import load_scene
    from crushbed.sim.simulation import Simulation

    sim = Simulation(load_scene("standard", {"scene.seed": seed, "scene.cycles": 300})).run()
    return float(sim.history()["top_force"][-1]), float(sim.engine.discs()["x"][:, 1].mean())


def square_late(x: int) -> int:
    """x*x, slower the smaller x is: tasks [1, 2, 3, 4] finish in reverse order."""
    time.sleep(0.05 * (5 - x))
    return x * x


def square_but_3(x: int) -> int:
    if x == 3:
        raise ValueError(f"bad seed {x}")
    return x * x


def product_but_3(pair: tuple[int, int]) -> int:
    x, y = pair
    if x == 3:
        raise ValueError(f"bad seed {x}")
    return x * y


def die_on_3(x: int) -> int:
    if x == 3:
        os._exit(1)  # a crash: the worker process dies without a Python exception
    return x


def pid(_task) -> int:
    return os.getpid()


def kernel_threads_here(_task) -> int:
    """The threads the ball kernel's threads = "auto" would take in this process."""
    from crushbed.engines.ball.engine import auto_threads

    return auto_threads()


def require_distributed():
    """Dask's tests fail, never skip, without distributed: it is in the test extras."""
    try:
        import distributed
    except ImportError:
        pytest.fail("Dask distributed is not installed, but the test extras include it: "
                    "pip install -e '.[test]' (or pip install 'distributed>=2024.1')",
                    pytrace=False)
    return distributed


# ------------------------------------------------------------------------- local runs
@pytest.fixture(scope="module")
def serial_results():
    # first, in this process: with an empty numba cache this compiles the kernel and writes
    # the cache the worker processes of the later tests load
    return run_many(short_run, SEEDS, workers=1)


def test_serial_and_pool_give_the_same_crushbed_results_in_task_order(serial_results):
    assert len(set(serial_results)) == len(SEEDS)  # distinct per seed: order is checkable
    assert serial_results == [short_run(s) for s in SEEDS]
    assert run_many(short_run, SEEDS, workers=2) == serial_results


def test_results_follow_task_order_not_completion_order():
    assert run_many(square_late, [1, 2, 3, 4], workers=2) == [1, 4, 9, 16]
    assert run_many(square_late, [4, 1], workers=2) == [16, 1]


def test_pool_workers_give_the_kernel_one_thread_each():
    """The workers already run one task per core: a bed large enough for threads = "auto"
    must not take every core in each of them at once."""
    assert run_many(kernel_threads_here, range(2), workers=2) == [1, 1]


def test_workers_1_and_a_single_task_run_in_this_process():
    me = os.getpid()
    assert run_many(pid, range(3), workers=1) == [me] * 3
    assert run_many(pid, [0]) == [me]
    assert me not in run_many(pid, range(2), workers=2)
    assert run_many(pid, [], workers=2) == []


@pytest.mark.parametrize("workers", [1, 2])
def test_a_failing_task_is_named_and_the_others_are_kept(workers):
    with pytest.raises(EnsembleError) as info:
        run_many(square_but_3, [1, 2, 3, 4], workers=workers)
    err = info.value
    assert isinstance(err, RuntimeError)
    assert "1 of 4 tasks failed" in str(err)
    assert "task 2 (3): ValueError: bad seed 3" in str(err)
    assert err.results == [1, 4, None, 16]
    assert list(err.errors) == [2] and isinstance(err.errors[2], ValueError)
    assert isinstance(err.__cause__, ValueError)


def test_a_worker_that_dies_is_reported_not_hung():
    with pytest.raises(EnsembleError, match="a worker process died") as info:
        run_many(die_on_3, [1, 3], workers=2)  # never workers=1 here: it would end pytest
    assert "task 1 (3): BrokenProcessPool" in str(info.value)
    assert info.value.results[1] is None


def test_the_error_pickles():
    import pickle

    with pytest.raises(EnsembleError) as info:
        run_many(square_but_3, [3, 4], workers=1)
    copy = pickle.loads(pickle.dumps(info.value))
    assert str(copy) == str(info.value) and copy.results == [None, 16]


def test_progress_counter_on_a_terminal(monkeypatch):
    class Terminal(io.StringIO):
        def isatty(self):
            return True

    monkeypatch.setattr(sys, "stderr", Terminal())
    with pytest.raises(EnsembleError):
        run_many(square_but_3, [1, 3, 2], workers=1, progress=True)
    text = sys.stderr.getvalue()
    assert "\rensemble: 1/3 done, 0 s, ~0 s left" in text
    assert "\rensemble: 3/3 done, 1 failed, 0 s" in text and text.endswith("\n")


def test_a_function_workers_cannot_import_is_refused_up_front():
    with pytest.raises(TypeError, match="module-level function"):
        run_many(lambda x: x, [1, 2], workers=2)
    assert run_many(lambda x: x + 1, [1, 2], workers=1) == [2, 3]


@pytest.mark.parametrize("workers", [0, -1, 1.5, True])
def test_bad_workers(workers):
    with pytest.raises(ValueError, match="workers"):
        run_many(pid, [1], workers=workers)


# ------------------------------------------------------------------------- Dask
def test_dask_local_cluster_gives_the_serial_results(serial_results):
    require_distributed()
    assert run_many(short_run, SEEDS, workers=2, scheduler="local") == serial_results
    assert run_many(kernel_threads_here, range(2), workers=2, scheduler="local") == [1, 1]


def test_dask_collects_failures_and_passes_tuple_tasks_whole():
    require_distributed()
    pairs = [(1, 10), (2, 20), (3, 30), (4, 40)]
    expected = re.escape("task 2 ((3, 30)): ValueError: bad seed 3")
    with pytest.raises(EnsembleError, match=expected) as info:
        run_many(product_but_3, pairs, workers=2, scheduler="local")
    assert info.value.results == [10, 40, None, 160]


def test_a_running_scheduler_by_its_address():
    distributed = require_distributed()
    # a cluster in this process (threads), reached over TCP like a remote one
    with distributed.LocalCluster(n_workers=1, threads_per_worker=2, processes=False,
                                  protocol="tcp", dashboard_address=None) as cluster:
        assert cluster.scheduler_address.startswith("tcp://")
        assert run_many(square_late, [1, 2, 3], scheduler=cluster.scheduler_address) == [1, 4, 9]


def test_an_unreachable_scheduler_is_a_clear_error_within_seconds():
    require_distributed()
    import dask

    with socket.socket() as s:  # a local port that nothing listens on
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    address = f"tcp://127.0.0.1:{port}"
    started = time.perf_counter()
    expected = re.escape(f"could not reach the Dask scheduler at {address}")
    with dask.config.set({"distributed.comm.timeouts.connect": "2s"}), \
            pytest.raises(ConnectionError, match=expected):
        run_many(pid, [1, 2], scheduler=address)
    assert time.perf_counter() - started < 10


@pytest.mark.parametrize("address, message", [
    ("10.0.0.5", "has no port"),
    ("http://10.0.0.5:8787", "dashboard"),
    ("ftp://10.0.0.5:8786", "unknown protocol"),
])
def test_a_malformed_scheduler_address_is_refused_at_once(address, message):
    require_distributed()
    with pytest.raises(ValueError, match=message):
        run_many(pid, [1, 2], scheduler=address)


def test_workers_with_a_remote_scheduler_is_refused():
    require_distributed()
    with pytest.raises(ValueError, match="no effect"):
        run_many(pid, [1, 2], workers=3, scheduler="tcp://10.0.0.5:8786")


def test_without_distributed_the_error_names_it(monkeypatch):
    monkeypatch.setitem(sys.modules, "distributed", None)  # import distributed -> ImportError
    for scheduler in ("local", "tcp://10.0.0.5:8786"):
        with pytest.raises(ImportError, match=r"needs Dask distributed: pip install "
                                              r"'crushbed\[dask\]'"):
            run_many(pid, [1, 2], scheduler=scheduler)


# ------------------------------------------------------------------------- statistics
def test_stats_by_hand():
    s = stats([4.0, 1.0, math.nan, 3.0, None, 2.0])
    assert s["n"] == 4 and s["n_missing"] == 2
    assert s["mean"] == 2.5 and s["median"] == 2.5
    assert s["min"] == 1.0 and s["max"] == 4.0
    # deviations -1.5 -0.5 0.5 1.5: squares sum to 5, over n - 1 = 3
    assert s["std"] == pytest.approx(math.sqrt(5 / 3))
    one = stats(np.array([7.0]))
    assert one["n"] == 1 and one["std"] == 0.0 and one["mean"] == 7.0
    empty = stats([math.nan, None])
    assert empty["n"] == 0 and empty["n_missing"] == 2 and math.isnan(empty["mean"])


def test_geo_stats_by_hand():
    g = geo_stats([1.0, 100.0, math.nan, 10.0, 0.0, -5.0])
    assert (g["n"], g["n_missing"], g["n_nonpositive"]) == (3, 1, 2)
    # log10: 0, 2, 1 -> mean 1, sample std 1
    assert g["mean"] == pytest.approx(10.0) and g["median"] == pytest.approx(10.0)
    assert g["factor"] == pytest.approx(10.0) and g["log10_std"] == pytest.approx(1.0)
    assert (g["min"], g["max"]) == (1.0, 100.0)
    two = geo_stats([1e9, 1e10])  # log10 9, 10: mean 9.5, std sqrt(0.5)
    assert two["mean"] == pytest.approx(10**9.5)
    assert two["factor"] == pytest.approx(10 ** math.sqrt(0.5))


def test_fmt_stats():
    assert fmt_stats(stats([21000, 21400, 21800]), "cycles") == "21.4K ± 0.4K (21.0–21.8K)"
    assert fmt_stats(stats([0.34, 0.42, 0.50])) == "0.42 ± 0.08 (0.34–0.50)"
    assert fmt_stats(stats([0.3, 0.4, 0.5, 0.6])) == "0.45 ± 0.13 (0.30–0.60)"  # std 0.129
    assert fmt_stats(geo_stats([1e9, 1e10])) == "3.2e9 ×/÷ 5.09 (1.0e9–1.0e10)"
    assert fmt_stats(geo_stats([6.7e9, 6.7e9]), "force") == "6.7e9 ×/÷ 1 (6.7e9–6.7e9)"
    assert fmt_stats(stats([21400, None]), "cycles") == "21.4K [n=1, 1 missing]"
    assert fmt_stats(geo_stats([2e9, 0.0, 8e9])) == "4.0e9 ×/÷ 2.67 (2.0e9–8.0e9) [1 ≤ 0 left out]"
    assert fmt_stats(stats([None])) == "n/a [1 missing]"
    with pytest.raises(ValueError, match="geo_stats"):
        fmt_stats(stats([1.0, 2.0]), "force")
