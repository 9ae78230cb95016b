"""The figures drawn in worker processes (crushbed.sim.painter): the same PNGs as drawn here,
an error named, and a worker that is gone replaced by this process."""

from __future__ import annotations

import signal

import numpy as np
import pytest

from crushbed.sim.painter import Painter


def _history(n: int = 50) -> dict[str, np.ndarray]:
    c = np.arange(n) * 100.0
    return {"cycle": c, "top_force": 1e3 * (1.0 + c), "n_discs": 100 + (c > 2500)}


def test_workers_draw_the_same_png_as_this_process(tmp_path):
    here, there = Painter(0), Painter(2)
    try:
        for p, name in ((here, "a"), (there, "b")):
            for k in range(3):  # more jobs than workers: shared out
                p.draw("force_curve", _history(), tmp_path / f"{name}{k}.png", title=f"run {k}")
            p.wait()
        for k in range(3):
            assert (tmp_path / f"a{k}.png").read_bytes() == (tmp_path / f"b{k}.png").read_bytes()
    finally:
        there.close()


def test_a_failing_figure_is_named(tmp_path):
    p = Painter(1)
    try:
        p.draw("force_curve", {"cycle": np.arange(3)}, tmp_path / "x.png")
        with pytest.raises(RuntimeError, match="drawing force_curve: KeyError: .*top_force"):
            p.wait()
        # the worker lives on for the next figures
        p.draw("force_curve", _history(), tmp_path / "y.png")
        p.wait()
        assert (tmp_path / "y.png").exists()
    finally:
        p.close()


def test_a_dead_worker_leaves_its_figures_to_this_process(tmp_path):
    p = Painter(2)
    try:
        for proc in p._procs:
            proc.kill()
            proc.wait()
        p.draw("force_curve", _history(), tmp_path / "z.png")
        p.wait()
        assert (tmp_path / "z.png").stat().st_size > 10_000
    finally:
        p.close()


def test_a_signal_to_the_workers_does_not_lose_the_figures(tmp_path):
    """Ctrl-C reaches every process of the terminal's group: the run stops at an exact cycle
    and still draws its figures, so the workers must outlive SIGINT and SIGTERM."""
    p = Painter(1)
    try:
        p.draw("force_curve", _history(), tmp_path / "warm.png")
        p.wait()  # the worker is up (its import done, its handlers set)
        for s in (signal.SIGINT, signal.SIGTERM):
            p._procs[0].send_signal(s)
        p.draw("force_curve", _history(), tmp_path / "after.png")
        p.wait()
        assert p._procs[0].poll() is None and (tmp_path / "after.png").exists()
    finally:
        p.close()
    assert p._procs == []
