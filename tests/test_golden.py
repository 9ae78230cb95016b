"""Refactors keep behaviour: the golden outputs recorded by tests/golden/record.py.

Ball is deterministic, so its files must match byte for byte. pymunk is byte-repeatable on
one build too (tests/test_repeatability.py), but its rounding belongs to the Chipmunk wheel
(compiler, pymunk version), so its numbers are compared to 1e-9 relative, its integers and
headers exactly.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from golden.record import ENGINES, FILES, HERE, RUNS, micro_arrays, run_case

from crushbed.sim.history import read_csv

#: events.csv's columns that numpy's transcendental functions give (the plane sweep's cos and
#: sin weights): numpy picks their SIMD kernel by the processor (AVX-512's SVML or libm), so
#: their last bits are the machine's. Everything the kernel computes stays byte for byte.
SIMD_COLUMNS = ("value", "angle")


@pytest.mark.parametrize("case", [c for c in RUNS if c.startswith("ball")])
def test_ball_standard_runs_are_byte_identical(case, tmp_path):
    run_case(case, tmp_path)
    for f in _files(case, tmp_path):
        got, want = (tmp_path / f).read_bytes(), (HERE / case / f).read_bytes()
        if f == "events.csv" and got != want:
            g, w = read_csv(tmp_path / f), read_csv(HERE / case / f)
            assert list(g) == list(w), f"{case}/{f}: columns differ"
            for col in w:
                if col in SIMD_COLUMNS:
                    np.testing.assert_allclose(g[col], w[col], rtol=1e-13, atol=0,
                                               err_msg=f"{case}/{f}:{col}")
                else:
                    assert np.array_equal(g[col], w[col]), f"{case}/{f}:{col} differs"
            continue
        assert got == want, f"{case}/{f} differs from the golden file"


@pytest.mark.parametrize("case", [c for c in RUNS if not c.startswith("ball")])
def test_pymunk_standard_run_matches_within_its_repeatability(case, tmp_path):
    run_case(case, tmp_path)
    for f in _files(case, tmp_path):
        got, want = read_csv(tmp_path / f), read_csv(HERE / case / f)
        assert list(got) == list(want), f"{case}/{f}: columns differ"
        for col in want:
            _close(got[col], want[col], f"{case}/{f}:{col}")


@pytest.mark.parametrize("engine", ENGINES)
def test_micro_scenes_match(engine):
    got = micro_arrays(engine)
    with np.load(Path(HERE) / f"micro_{engine}.npz") as z:
        assert sorted(got) == sorted(z.files)
        for k in z.files:
            if engine == "ball":
                assert np.array_equal(got[k], z[k]), f"micro-scene {engine} {k} differs"
            else:
                _close(got[k], z[k], f"micro-scene {engine} {k}")


def _files(case: str, out: Path) -> list[str]:
    """The outputs of FILES the golden case holds; the run must have written the same ones."""
    want = [f for f in FILES if (HERE / case / f).exists()]
    assert [f for f in FILES if (out / f).exists()] == want, f"{case}: other output files"
    return want


def _close(got, want, what: str) -> None:
    assert np.shape(got) == np.shape(want), f"{what}: shape differs"
    if want.dtype.kind in "US":
        assert np.array_equal(got, want), what
    else:
        np.testing.assert_allclose(got, want, rtol=1e-9, atol=1e-9 * np.max(np.abs(want),
                                                                           initial=0.0),
                                   err_msg=what)
