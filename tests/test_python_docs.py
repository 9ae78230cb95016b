"""docs/python.md runs: its ```python blocks, in order, as one script in an empty folder, at the
sizes written there (a few hundred to a few thousand cycles).

A block that needs what this environment may lack (pandas, which the test extras install; the
`figures=` argument of Simulation) is left out when it is missing, and the test then reports
itself skipped, naming what it left out: it passes only when every block ran.
"""

from __future__ import annotations

import contextlib
import inspect
import io
import os
import re
from pathlib import Path

import pytest

PAGE = Path(__file__).resolve().parent.parent / "docs" / "python.md"
BLOCK = re.compile(r"^```python\n(.*?)^```", re.M | re.S)


def blocks() -> list[str]:
    return BLOCK.findall(PAGE.read_text(encoding="utf-8"))


def missing(code: str) -> str | None:
    """What this environment lacks to run the block, or None."""
    if "import pandas" in code:
        try:
            import pandas  # noqa: F401
        except ImportError:
            return "pandas (not installed)"
    if "figures=True" in code:
        from crushbed.sim.simulation import Simulation

        if "figures" not in inspect.signature(Simulation).parameters:
            return "Simulation(figures=True) (not in this version of Simulation)"
    return None


def test_the_page_has_its_blocks():
    codes = blocks()
    assert len(codes) >= 10
    assert any("SceneBuilder" in c for c in codes) and any("from_checkpoint" in c for c in codes)


def test_every_block_runs_in_order(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    monkeypatch.setenv("MPLBACKEND", "Agg")
    namespace: dict = {"__name__": "python_md"}
    left_out = []
    printed = io.StringIO()
    for k, code in enumerate(blocks()):
        lack = missing(code)
        if lack:
            left_out.append(f"block {k + 1}: {lack}")
            continue
        with contextlib.redirect_stdout(printed):
            exec(compile(code, f"docs/python.md block {k + 1}", "exec"), namespace)
    out = printed.getvalue()
    # what the page says the blocks show
    assert "scene 'rolls': roller 'left': key 'radius': must be positive, got -1.0" in out
    assert "friction 0.05: cycle 1000" in out and "friction 1.0: cycle 1000" in out
    assert os.path.isfile("runs/first/history.csv")
    assert namespace["sim"].contacts() is not None
    if left_out:
        pytest.skip("every other block ran; left out " + "; ".join(left_out))
