"""Figures (SPEC 9): force curve, bed with force network, shear curve."""

from __future__ import annotations

import threading

import numpy as np
import pytest
from matplotlib.image import imread

from crushbed import plot
from crushbed.physics.contacts import Contacts, build


def _three_discs():
    x = np.array([[0.0, 1.0], [2.0, 1.0], [1.0, 2.7]])
    r = np.array([1.0, 1.0, 1.0])
    walls = [(np.array([-1.5, 0.0]), np.array([3.5, 0.0])),
             (np.array([-1.5, 3.7]), np.array([3.5, 3.7]))]
    return x, r, walls


def _contacts() -> Contacts:
    """Disc-disc 0-1 (Fn 10), 1-2 (Fn 0.5, weak), and disc 0 on the bottom wall (Fn 4).

    Each disc-disc contact is listed under both discs, as `build` does.
    """
    return Contacts(
        disc=np.array([0, 0, 1, 1, 2]),
        other=np.array([1, -1, 0, 2, 1]),
        fn=np.array([10.0, 4.0, 10.0, 0.5, 0.5]),
        fs=np.array([1.0, 0.2, 1.0, 0.0, 0.0]),
        beta=np.array([0.0, -90.0, 180.0, 120.0, -60.0]),
        point=np.array([[1.0, 1.0], [0.0, 0.0], [1.0, 1.0], [1.5, 1.85], [1.5, 1.85]]),
        indent=np.zeros(5),
        n_discs=3,
    )


def _history(rows: int = 30) -> dict[str, np.ndarray]:
    cycle = np.arange(rows) * 100.0
    n = np.full(rows, 20)
    n[10:] = 23
    n[22:] = 27
    force = np.concatenate([[0.0], np.geomspace(1.0, 500.0, rows - 1)])
    force[10] *= 0.3  # a drop at the break
    return {
        "cycle": cycle,
        "top_force": force,
        "n_discs": n,
        "top_wall_y": 10.0 - 0.001 * cycle,
    }


def _check_png(path, min_px: int = 200):
    assert path.exists() and path.suffix == ".png"
    assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    img = imread(path)
    assert img.ndim == 3 and img.shape[2] in (3, 4)
    assert img.shape[0] >= min_px and img.shape[1] >= min_px
    assert img.shape[0] < 3000 and img.shape[1] < 3000
    flat = img[..., :3].reshape(-1, 3)
    assert np.ptp(flat, axis=0).max() > 0.5  # not a blank single colour
    return img


def test_network_segments_exact():
    x, _, _ = _three_discs()
    segs, widths, dotted = plot.network_segments(x, _contacts())
    # unique rows in SORT order: (0,1), (0,wall 0), (1,2)
    assert segs.shape == (3, 2, 2)
    np.testing.assert_allclose(segs[0], [[0.0, 1.0], [2.0, 1.0]])
    np.testing.assert_allclose(segs[1], [[0.0, 1.0], [0.0, 0.0]])
    np.testing.assert_allclose(segs[2], [[2.0, 1.0], [1.0, 2.7]])
    np.testing.assert_allclose(widths, [4.0, 1.6, 0.3])  # 4*10/10, 4*4/10, max(4*0.05, 0.3)
    assert dotted.tolist() == [False, False, True]


def test_ten_percent_boundary():
    """Exactly 10 % of the maximum is not dotted; just under is."""
    x = np.array([[0.0, 0.0], [2.0, 0.0], [4.0, 0.0], [6.0, 0.0]])
    c = build(
        x, np.ones(4), np.ones(4),
        pair_i=[0, 1, 2], pair_j=[1, 2, 3], pair_fn=[10.0, 1.0, 0.999], pair_fs=[0, 0, 0],
        wall_disc=[], wall_index=[], wall_fn=[], wall_fs=[], wall_point=np.zeros((0, 2)),
        wall_params=np.ones(1),
    )
    _, widths, dotted = plot.network_segments(x, c)
    assert dotted.tolist() == [False, False, True]
    np.testing.assert_allclose(widths, [4.0, 0.4, 0.3996])


def test_network_skips_non_compressive_and_empty():
    x, _, _ = _three_discs()
    c = _contacts()
    c = Contacts(c.disc, c.other, np.where(c.other == 2, 0.0, c.fn) * np.where(
        c.disc == 2, 0.0, 1.0), c.fs, c.beta, c.point, c.indent, 3)
    segs, widths, dotted = plot.network_segments(x, c)
    assert len(segs) == 2 and not dotted.any()
    segs, widths, dotted = plot.network_segments(x, Contacts.empty(3))
    assert segs.shape == (0, 2, 2) and widths.shape == (0,) and dotted.shape == (0,)


def test_break_cycles():
    h = _history()
    np.testing.assert_allclose(plot.break_cycles(h["cycle"], h["n_discs"]), [1000.0, 2200.0])


def test_force_curve(tmp_path):
    out = plot.force_curve(_history(), tmp_path / "sub" / "force.png", title="test run")
    assert out == tmp_path / "sub" / "force.png"
    img = _check_png(out)
    assert img.shape[1] > img.shape[0]  # landscape, ~8x5 in


def test_force_curve_without_positive_force_or_wall(tmp_path):
    h = _history()
    h["top_force"] = np.zeros(30)
    del h["top_wall_y"]
    _check_png(plot.force_curve(h, str(tmp_path / "flat.png")), min_px=100)


def test_force_curve_missing_column(tmp_path):
    with pytest.raises(KeyError, match="top_force"):
        plot.force_curve({"cycle": np.arange(3)}, tmp_path / "x.png")


def test_bed_with_network(tmp_path):
    x, r, walls = _three_discs()
    out = plot.bed(
        x, r, walls, tmp_path / "bed.png", contacts=_contacts(),
        fragment=np.array([False, True, True]), broke_now=np.array([False, False, True]),
        title="three discs",
    )
    img = _check_png(out)
    # the fragment orange is present
    rgb = img[..., :3]
    orange = (rgb[..., 0] > 0.9) & (np.abs(rgb[..., 1] - 0.61) < 0.08) & (rgb[..., 2] < 0.35)
    assert orange.sum() > 100


def test_bed_plain_and_bad_mask(tmp_path):
    x, r, walls = _three_discs()
    _check_png(plot.bed(x, r, walls, tmp_path / "plain.png"))
    with pytest.raises(ValueError):
        plot.bed(x, r, walls, tmp_path / "bad.png", fragment=np.array([True]))


def test_shear_curve(tmp_path):
    a = np.arange(0.0, 181.0, 5.0)
    curves = {
        "Disc A": 2.0 * np.sin(np.radians(2 * (a - 41))),
        "Disc B": 1.8 * np.sin(np.radians(2 * (a - 48))),
        "Disc C": 4.0 * np.sin(np.radians(2 * (a - 10))),
    }
    _check_png(plot.shear_curve(a, curves, tmp_path / "shear.png", title="Fig 5.14"))
    with pytest.raises(ValueError):
        plot.shear_curve(a, {"bad": np.zeros(3)}, tmp_path / "bad.png")


def test_threads(tmp_path):
    """No pyplot state: figures can be drawn from several threads at once."""
    errors: list[BaseException] = []

    def work(k: int) -> None:
        try:
            plot.force_curve(_history(), tmp_path / f"f{k}.png")
        except BaseException as e:
            errors.append(e)

    threads = [threading.Thread(target=work, args=(k,)) for k in range(4)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert not errors
    for k in range(4):
        _check_png(tmp_path / f"f{k}.png")


def test_log_axis_labels_are_plain_text_and_never_all_empty():
    """The force curve's log axis is labelled without mathtext (plot.log_labels): decades as
    10 with superscript digits, and, on an axis showing less than a decade, its minor ticks."""
    assert plot._power_of_ten(1e9) == "10\u2079"
    assert plot._power_of_ten(1e-3) == "10\u207b\u00b3"
    assert plot._power_of_ten(3e9) == ""
    fig = plot.new_figure(4, 3)
    ax = fig.add_subplot()
    ax.set_yscale("log")
    plot.log_labels(ax.yaxis)
    ax.set_ylim(2e9, 6e9)
    fig.canvas.draw()
    labels = [t.get_text() for t in ax.yaxis.get_ticklabels(which="both") if t.get_text()]
    assert "2x10\u2079" in labels and all("$" not in t for t in labels)
    ax.set_ylim(1e3, 1e10)
    fig.canvas.draw()
    labels = [t.get_text() for t in ax.yaxis.get_ticklabels(which="both") if t.get_text()]
    assert "10\u2076" in labels and not any("x10" in t for t in labels)
