"""The command line as a user meets it: runs, beds, stresses and the errors for bad input."""

from __future__ import annotations

import json
import runpy
import sys
from pathlib import Path

import numpy as np
import pytest

from crushbed.cli import main
from crushbed.sim.history import read_csv

ROOT = Path(__file__).resolve().parents[1]


def test_run_standard_smoke(tmp_path, capsys):
    out = tmp_path / "std"
    assert main(["run", "standard", "--cycles", "300", "--out", str(out)]) == 0
    for name in ("history.csv", "events.csv", "run.json", "bed_final.csv", "force_curve.png",
                 "bed_final.png"):
        assert (out / name).exists(), name
    said = capsys.readouterr().out
    assert "dt = 0.008187" in said and "done" in said


def test_run_standard_on_pymunk_with_the_spring_platen(tmp_path, capsys):
    out = tmp_path / "pm"
    assert main(["run", "standard", "--engine", "pymunk", "--set", "platen.mode=spring",
                 "--cycles", "400", "--out", str(out), "--no-figures"]) == 0
    info = json.loads((out / "run.json").read_text())
    assert info["engine"]["engine"] == "pymunk" and info["engine"]["loading_mode"] == "spring"
    assert "done" in capsys.readouterr().out


def test_bed_then_run_that_bed(tmp_path):
    bed = tmp_path / "bed.csv"
    assert main(["bed", "--seed", "2", "--out", str(bed)]) == 0
    b = read_csv(bed)
    assert len(b["r"]) == 100
    out = tmp_path / "run"
    assert main(["run", "standard", "--bed", str(bed), "--cycles", "100", "--out", str(out),
                 "--quiet", "--no-figures"]) == 0
    info = json.loads((out / "run.json").read_text())
    assert info["n_discs"] == 100 and info["status"] == "completed"


def test_restart_from_a_checkpoint(tmp_path):
    out = tmp_path / "a"
    assert main(["run", "standard", "--cycles", "200", "--out", str(out), "--quiet",
                 "--no-figures"]) == 0
    ckpt = out / "checkpoints" / "cycle_0000200"
    out2 = tmp_path / "b"
    assert main(["run", "standard", "--restart", str(ckpt), "--cycles", "100", "--out",
                 str(out2), "--quiet", "--no-figures"]) == 0
    h = read_csv(out2 / "history.csv")
    np.testing.assert_array_equal(h["cycle"], [0, 100, 200, 300])


def test_stress_of_table_5_1_disc_b(capsys):
    csv = ROOT / "docs" / "examples" / "table_5_1_disc_B.csv"
    assert main(["stress", str(csv), "--radius", "15", "--json"]) == 0
    rep = json.loads(capsys.readouterr().out)
    for key in ("s11_max", "s22_max", "angle_max", "love_weber", "principal"):
        assert key in rep
    # all four contacts are compressive: the Love-Weber mean stress is compressive
    assert rep["principal"]["s1"] + rep["principal"]["s2"] < 0
    assert main(["stress", str(csv), "--radius", "15"]) == 0
    assert "S11MAX" in capsys.readouterr().out


@pytest.mark.parametrize("argv, message", [
    (["run", "standard", "--set", "breakage.critrion=max_shear"], "did you mean"),
    (["run", "standard", "--set", "damping.contact=-1"], "damping"),
    (["run", "standard", "--set", "timestep.dt=1.0"], "stable limit"),
    (["stress", "nowhere.csv", "--radius", "1"], "nowhere.csv"),
    (["stress", str(ROOT / "docs/examples/table_5_1_disc_B.csv"), "--radius", "-1"], "radius"),
])
def test_bad_input_is_named(argv, message, capsys, tmp_path):
    assert main(argv + (["--out", str(tmp_path)] if argv[0] == "run" else [])) == 2
    assert message in capsys.readouterr().err


def test_a_scene_file_with_a_typo(tmp_path, capsys):
    text = (ROOT / "scenarios" / "standard.toml").read_text()
    bad = tmp_path / "bad.toml"
    bad.write_text(text.replace("velocity_cap = 5.0", "velocity_capp = 5.0"))
    assert main(["run", str(bad), "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err
    assert "velocity_capp" in err and "velocity_cap" in err


def test_a_bed_with_a_negative_radius(tmp_path, capsys):
    bed = tmp_path / "bed.csv"
    bed.write_text("x,y,r\n100,100,10\n200,100,-3\n")
    assert main(["run", "standard", "--bed", str(bed), "--out", str(tmp_path / "o")]) == 2
    assert "radius" in capsys.readouterr().err


def test_scenario_script_smoke(tmp_path, monkeypatch):
    monkeypatch.setattr(sys, "argv", ["drlik_standard.py", "--smoke", "--out", str(tmp_path)])
    with pytest.raises(SystemExit) as done:
        runpy.run_path(str(ROOT / "scenarios" / "drlik_standard.py"), run_name="__main__")
    assert done.value.code == 0
    assert (tmp_path / "force_curve.png").exists()
    assert len(read_csv(tmp_path / "history.csv")["cycle"]) == 4
