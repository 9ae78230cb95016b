"""`crushbed demo`: the animation file, its frames, the break marking, the arguments."""

from __future__ import annotations

import numpy as np
import pytest
from PIL import Image

from crushbed import plot
from crushbed.analysis import demo
from crushbed.cli import demo as demo_cli
from crushbed.plot import animation
from crushbed.scenes.scene import load_scene
from crushbed.sim.writers import Snapshot

# A run that breaks discs early: at strength 1e4 two discs break at the check of cycle 2000.
BREAKING = {"breakage.strength.value": 1e4, "scene.cycles": 2500}


def _frames(path) -> list[np.ndarray]:
    with Image.open(path) as im:
        out = []
        for k in range(im.n_frames):
            im.seek(k)
            out.append(np.asarray(im.convert("RGB"), dtype=int))
    return out


def _count(rgb: np.ndarray, colour: str, tol: int = 40) -> int:
    """Pixels within `tol` (per channel) of a '#rrggbb' colour."""
    ref = np.array([int(colour[k:k + 2], 16) for k in (1, 3, 5)])
    return int(np.all(np.abs(rgb - ref) <= tol, axis=-1).sum())


def _bed(rgb: np.ndarray, box) -> np.ndarray:
    left, top, right, bottom = box
    return rgb[top:bottom, left:right]


@pytest.fixture(scope="module")
def breaking(tmp_path_factory):
    """One short demo in which discs break (strength lowered), written once for several tests."""
    out = tmp_path_factory.mktemp("demo") / "breaks.gif"
    info = demo.make_demo(load_scene("standard", BREAKING), out, frames=10, fps=8, dpi=50)
    return info, _frames(out)


def test_gif_has_the_frames_size_and_rate_asked(tmp_path, monkeypatch):
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    monkeypatch.setattr(demo.sys, "platform", "linux")
    out = tmp_path / "sub" / "short.gif"
    info = demo.make_demo(load_scene("standard", {"scene.cycles": 400}), out, frames=6,
                          fps=5, dpi=40, window=True)
    assert out.is_file() and info["path"] == out and info["format"] == "gif"
    with Image.open(out) as im:
        assert im.n_frames == 6
        assert im.size == (round(animation.FIGSIZE[0] * 40), round(animation.FIGSIZE[1] * 40))
        assert abs(im.info["duration"] - 200) <= 10  # 5 fps, in GIF's 10 ms steps
    assert info["size"] == (400, 160) and info["frames"] == 6
    cyc = info["frame_cycles"]
    assert cyc[0] == 0 and cyc[-1] == 400 and np.all(np.diff(cyc) > 0)
    assert info["cycle"] == 400 and info["status"] == "completed"
    # no display here: the file is written and the window is not opened, and why is said
    assert not info["window"] and "DISPLAY" in info["why_no_window"]
    # frames differ from one another (the bed moves, the title counts cycles)
    frames = _frames(out)
    assert all(np.any(a != b) for a, b in zip(frames, frames[1:], strict=False))


def test_breaks_are_reported_and_marked_in_the_frames_after_them(breaking):
    info, frames = breaking
    assert len(frames) == 10 == info["frames"]
    assert info["breaks"] > 0 and info["break_cycles"] == [2000]
    cyc = np.array(info["frame_cycles"])
    first_after = int(np.searchsorted(cyc, 2000))  # the first frame showing the fragments
    # the frame after the break and the next one (animation.MARK_FRAMES) mark the new discs
    assert info["break_frames"] == list(range(first_after, first_after + animation.MARK_FRAMES))
    box = info["bed_pixels"]
    for k, rgb in enumerate(frames):
        bed = _bed(rgb, box)
        magenta = _count(bed, plot.BROKE_EDGE_ANIMATION)
        orange = _count(bed, plot.FRAGMENT_FACE)
        if k in info["break_frames"]:
            assert magenta > 20, f"frame {k}: the break is not marked in the bed"
        else:
            assert magenta == 0, f"frame {k}: marked, but nothing broke just before it"
        if cyc[k] < 2000:
            assert orange == 0, f"frame {k}: fragments before any break"
        elif k not in info["break_frames"]:
            assert orange > 5, f"frame {k}: the fragments are not orange"


def test_the_curve_grows_frame_by_frame(breaking):
    info, frames = breaking
    # the force curve's colour in the right-hand panel: legend and labels only at cycle 0
    right = info["bed_pixels"][2]
    blue = [_count(rgb[:, right:], "#1f77b4", tol=30) for rgb in frames]
    assert blue[-1] > blue[0] + 50


def _snap(cycle: int, ids: list[int], next_id: int, n_broken: int) -> Snapshot:
    n = len(ids)
    x = np.column_stack([np.linspace(1.0, 9.0, n), np.full(n, 2.0)]).astype(np.float32)
    return Snapshot(
        cycle=cycle, x=x, r=np.full(n, 0.5, np.float32),
        generation=(np.array(ids) >= 3).astype(np.int16), disc_id=np.array(ids),
        next_id=next_id, strength=np.ones(n),
        walls=np.array([[[0.0, 0.0], [10.0, 0.0]]], np.float32), contacts=None,
        top_force=1.0, n_broken=n_broken)


def test_painter_draws_the_history_up_to_each_frame_and_marks_new_discs():
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.colors import to_rgba
    from matplotlib.figure import Figure

    history = {"cycle": np.arange(0, 1001, 100), "top_force": np.r_[0.0, np.logspace(3, 6, 10)],
               "n_discs": np.r_[np.full(6, 3), np.full(5, 6)]}
    # disc 2 breaks between cycles 400 and 600 into fragments 3-6 (3 - 1 + 4 = 6 discs)
    before, after = [0, 1, 2], [0, 1, 3, 4, 5, 6]
    snaps = [_snap(0, before, 3, 0), _snap(400, before, 3, 0), _snap(600, after, 7, 1),
             _snap(800, after, 7, 1), _snap(1000, after, 7, 1)]
    events = [{"cycle": 500, "x": 5.0, "y": 2.0, "r": 1.0}]
    fig = Figure(figsize=animation.FIGSIZE, dpi=30)
    FigureCanvasAgg(fig)
    p = animation.Painter(fig, snaps, history, events, "test")
    lengths, marked, ringed, titles = [], [], [], []
    magenta, orange = to_rgba(plot.BROKE_EDGE_ANIMATION), to_rgba(plot.FRAGMENT_FACE)
    for i in range(len(snaps)):
        p.draw(i)
        fig.canvas.draw()
        lengths.append(len(p.force_line.get_xdata()))
        edge = [tuple(c) == magenta for c in p.discs.get_edgecolor()]
        face = [tuple(c) == orange for c in p.discs.get_facecolor()]
        assert edge == list(p.marked(i)) and face == list(snaps[i].generation > 0)
        marked.append(int(p.marked(i).sum()))
        ringed.append(p.rings is not None)
        titles.append(p.title.get_text())
    assert lengths == [1, 5, 7, 9, 11]  # history rows up to each frame's cycle
    assert list(p.force_line.get_xdata()) == list(history["cycle"] / 1e3)
    assert marked == [0, 0, 4, 4, 0]  # the 4 fragments, in the 2 frames that follow the break
    assert ringed == [False, False, True, True, False]
    assert "cycle 600 of 1,000" in titles[2] and "1 disc just broke" in titles[2]
    assert "just broke" not in titles[4]


def test_frame_schedule_puts_frames_where_things_happen():
    cycles = np.arange(0, 1001, 10)
    flat = animation.frame_schedule(cycles, np.zeros(len(cycles)), np.zeros(len(cycles)), 11)
    assert list(cycles[flat]) == list(range(0, 1001, 100))  # nothing happens: even spacing
    force = np.where(cycles < 800, 1e6, 1e6 * 10 ** ((cycles - 800) / 50.0))
    broken = np.where(cycles >= 900, 4, 0)
    idx = animation.frame_schedule(cycles, force, broken, 21)
    assert len(idx) == 21 and idx[0] == 0 and idx[-1] == len(cycles) - 1
    assert np.all(np.diff(idx) > 0)
    late = int(np.sum(cycles[idx] > 800))
    assert late >= 12, f"only {late} of 21 frames in the last fifth, where the force rises"
    # as many frames as snapshots: every snapshot
    assert list(animation.frame_schedule(cycles[:5], force[:5], broken[:5], 5)) == [0, 1, 2, 3, 4]


@pytest.mark.parametrize("argv, words", [
    (["--frames", "0"], ["--frames", "at least 2", "0"]),
    (["--fps", "-3"], ["--fps", "> 0", "-3"]),
    (["--fps", "nan"], ["--fps", "nan"]),
    (["--cycles", "0"], ["--cycles", "at least 1"]),
    (["--engine", "nope"], ["--engine", "nope"]),
    (["--format", "avi"], ["--format", "avi"]),
])
def test_bad_command_line_is_refused_by_name(argv, words, capsys):
    with pytest.raises(SystemExit) as exc:
        demo_cli.main(argv + ["--no-window"])
    assert exc.value.code == 2
    err = capsys.readouterr().err
    assert "crushbed demo" in err
    for w in words:
        assert w in err


def test_bad_values_raise_errors_that_name_them(tmp_path):
    scene = load_scene("standard", {"scene.cycles": 100})
    gif = tmp_path / "x.gif"
    with pytest.raises(ValueError, match="frames must be an integer >= 2, got 0"):
        demo.make_demo(scene, gif, frames=0)
    with pytest.raises(ValueError, match="fps must be a positive number, got -1"):
        demo.make_demo(scene, gif, fps=-1)
    with pytest.raises(ValueError, match=r"must end in \.gif or \.mp4, not \.png"):
        demo.make_demo(scene, tmp_path / "x.png")
    with pytest.raises(ValueError, match="is a .gif file but the format asked is mp4"):
        demo.make_demo(scene, gif, fmt="mp4")
    with pytest.raises(ValueError, match=r"frames \(500\) must be at most the 101"):
        demo.make_demo(scene, gif, frames=500)
    with pytest.raises(ValueError, match="unknown engine 'nope'"):
        demo.make_demo(scene, gif, engine="nope")
    assert not gif.exists()


def test_mp4_without_ffmpeg_says_so(tmp_path, monkeypatch, capsys):
    monkeypatch.setattr(demo, "ffmpeg", lambda: None)
    scene = load_scene("standard", {"scene.cycles": 100})
    with pytest.raises(ValueError, match="mp4 output needs ffmpeg, and no ffmpeg is on PATH"):
        demo.make_demo(scene, tmp_path / "x.mp4")
    code = demo_cli.main(["--format", "mp4", "--out", str(tmp_path / "y.mp4"), "--no-window",
                      "--cycles", "100"])
    assert code == 2 and "ffmpeg" in capsys.readouterr().err
    assert not (tmp_path / "y.mp4").exists()


def test_main_writes_the_file_and_reports(tmp_path, capsys):
    out = tmp_path / "d.gif"
    code = demo_cli.main(["--cycles", "300", "--frames", "3", "--dpi", "30", "--out", str(out),
                      "--no-window", "--seed", "2", "--friction", "0.5"])
    assert code == 0
    text = capsys.readouterr().out
    assert f"wrote {out}" in text and "3 frames" in text
    assert "0 broke" in text and "took" in text
    with Image.open(out) as im:
        assert im.n_frames == 3


@pytest.mark.filterwarnings("ignore:Animation was deleted")
def test_with_a_display_the_animation_is_shown_after_the_file_is_written(tmp_path, monkeypatch):
    import matplotlib.pyplot as plt

    shown = []
    monkeypatch.setattr(demo, "display_backend", lambda: ("tkagg", ""))
    monkeypatch.setattr(plt, "show", lambda: shown.append(
        (len(plt.get_fignums()), (tmp_path / "w.gif").is_file())))
    info = demo.make_demo(load_scene("standard", {"scene.cycles": 200}), tmp_path / "w.gif",
                          frames=3, dpi=20, window=True)
    assert shown == [(1, True)] and info["window"] and info["why_no_window"] == ""
    assert plt.get_fignums() == []  # the window's figure is closed afterwards
    info = demo.make_demo(load_scene("standard", {"scene.cycles": 200}), tmp_path / "w.gif",
                          frames=3, dpi=20, window=False)
    assert len(shown) == 1 and not info["window"]


def test_no_display_means_no_window(monkeypatch):
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    monkeypatch.setattr(demo.sys, "platform", "linux")
    backend, why = animation.display_backend()
    assert backend is None and "DISPLAY" in why and "WAYLAND_DISPLAY" in why
