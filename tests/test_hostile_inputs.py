"""Bad output paths get a one-line error naming the path and exit 2, never a traceback."""

from __future__ import annotations

import pytest

from crushbed.cli import main


@pytest.mark.parametrize("make, args, says", [
    (lambda d: (d / "f").write_text("x"), ["run", "standard", "--cycles", "10", "--quiet",
                                           "--out", "{d}/f"], "{d}/f: File exists"),
    (lambda d: (d / "f").write_text("x"), ["run", "standard", "--cycles", "10", "--quiet",
                                           "--out", "{d}/f/sub"], "{d}/f/sub: Not a directory"),
    (lambda d: (d / "beds").mkdir(), ["bed", "--out", "{d}/beds"], "{d}/beds: Is a directory"),
])
def test_an_output_path_that_cannot_be_written_is_named(tmp_path, capsys, make, args, says):
    make(tmp_path)
    before = sorted(p.name for p in tmp_path.rglob("*"))
    code = main([a.format(d=tmp_path) for a in args])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2 and err == [f"crushbed: error: {says.format(d=tmp_path)}"]
    assert sorted(p.name for p in tmp_path.rglob("*")) == before  # nothing else written
