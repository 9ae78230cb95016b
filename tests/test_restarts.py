"""A restart reproduces the run it continues (issue 23): every packaged scene on ball, from a
checkpoint after its first break (and feed), gives every output byte for byte; what a run
carries from cycle to cycle (the feed's random stream, its owed fraction and its clock) is in
the checkpoint."""

from __future__ import annotations

import json

import pytest

from crushbed.cli import main

#: scene: (cycles, checkpoint cycle): the checkpoint after the scene's first break (standard
#: 22,250, roller_across 21,750) and, in pinch_rolls, after feeds, breaks and discharges; the
#: periodic cell breaks nothing by 23,000 cycles and is restarted mid-strain.
CASES = {"standard": (23000, 22500), "periodic": (12000, 6000),
         "roller_across": (22500, 22000), "pinch_rolls": (9000, 5000)}
OUTPUTS = ("history.csv", "events.csv", "bed_final.csv", "psd.csv", "discharge.csv")


@pytest.mark.parametrize("name", sorted(CASES))
def test_a_restart_gives_the_uninterrupted_runs_outputs_byte_for_byte(tmp_path, name):
    cycles, at = CASES[name]
    whole, part = tmp_path / "whole", tmp_path / "part"
    args = ["run", name, "--no-figures", "--quiet", "--set", f"scene.cycles={cycles}"]
    assert main([*args, "--out", str(whole), "--checkpoint-every", str(at)]) == 0
    ck = whole / "checkpoints" / f"cycle_{at:07d}"
    assert main([*args, "--restart", str(ck), "--out", str(part)]) == 0
    for f in OUTPUTS:
        if (whole / f).exists() or (part / f).exists():
            assert (part / f).read_bytes() == (whole / f).read_bytes(), f"{name}: {f} differs"
    a, b = (json.loads((p / "run.json").read_text()) for p in (whole, part))
    for key in ("cycle", "time", "n_discs", "n_broken", "warnings"):
        assert a[key] == b[key], key
    final = f"cycle_{cycles:07d}.npz"
    assert (part / "checkpoints" / final).read_bytes() == (
        whole / "checkpoints" / final).read_bytes()
