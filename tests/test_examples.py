"""Every script in examples/ runs at its smoke size and prints what it promises."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

EXAMPLES = Path(__file__).resolve().parent.parent / "examples"
#: What each example must print (a new example gets its line here).
PRINTS = {
    "attach_writer.py": ["peak top-wall force"],
    "branch_checkpoint.py": ["low friction: top-wall force", "high friction: top-wall force"],
    "ensemble.py": ["over 2 seeds"],
    "own_scene.py": ["narrow_box: 60 discs, top-wall force"],
}


@pytest.mark.parametrize("script", sorted(p.name for p in EXAMPLES.glob("*.py")))
def test_example_runs_at_smoke_size(script, tmp_path):
    env = dict(os.environ, MPLBACKEND="Agg")
    done = subprocess.run([sys.executable, str(EXAMPLES / script), "--smoke"], cwd=tmp_path,
                          capture_output=True, text=True, timeout=600, env=env)
    assert done.returncode == 0, done.stderr[-2000:]
    for line in PRINTS[script]:
        assert line in done.stdout, f"{script} did not print {line!r}: {done.stdout!r}"
    assert "Traceback" not in done.stderr
