"""`crushbed figures`: every study's figures and the gallery, at smoke size."""

from __future__ import annotations

from crushbed.studies import figures


def test_figures_and_gallery_at_smoke_size(tmp_path):
    paths = figures.write_all(tmp_path, workers=1, smoke=True)
    names = {p.name for p in paths}
    # what a smoke run can draw (nothing breaks in a few hundred cycles, so not 5.12-5.14)
    for n in ("fig_5_1_initial_bed.png", "fig_5_5_force_low_friction.png",
              "fig_5_7_three_discs.png", "fig_5_10_force_low_friction_shear.png",
              "fig_5_15_load_bearing_columns.png", "fig_5_16_watermelon_seed.png",
              "fig_repeatability_force_humps.png", "fig_7_1_periodic_cell.png"):
        assert n in names
    for p in paths:
        assert p.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    g = figures.gallery(tmp_path, paths).read_text()
    assert "## Fig. 5.1: the initial bed" in g and "(fig_5_1_initial_bed.png)" in g
    assert g.index("Fig. 5.1:") < g.index("Fig. 5.16:") < g.index("Fig. 7.1:")
