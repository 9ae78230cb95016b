"""`crushbed figures`: regenerate every figure of the thesis into docs/figures/.

The thesis's Figs. 5.1-5.17 (the beds, force networks and force/deflection curves of chapter
5) and 7.1 (the periodic cell), and the figures of the studies that go beyond it. Each figure
comes from the study that reproduces it (`crushbed study NAME`), run on the ball engine from
seed 0 (or a few seeds where a figure averages), plus the micro-scenes of Figs. 5.7 and 5.16
(`crushbed microscenes`). Every PNG is captioned in its title with the thesis figure it
corresponds to; GALLERY.md lists them with their captions. (standard_*.png are the
README's `crushbed run standard` figures, stability_*.png come from `crushbed stability`.)

Fig. 7.1 (the periodic cell, the thesis's first recommendation in Ch. 7) is drawn from a real
run: the packaged periodic scene (crushbed/data/periodic.toml, docs/periodic.md), seed 0, to
31,000 cycles, where its bed carries the box's stress and has begun to break.

    crushbed figures                       # into docs/figures/, about a minute
    crushbed figures --out /tmp/figs --engine pymunk
    crushbed microscenes /tmp/figs         # Figs. 5.7 and 5.16 only
"""

from __future__ import annotations

from pathlib import Path

#: Seeds each study is drawn from (most figures use the first; repeatability, loading and the
#: fragment sizes average over several, and Figs. 5.12-5.14 need a seed in which a disc breaks
#: in the 500 cycles after 23.5K).
SEEDS = {"repeatability": 10, "contact_configuration": 3, "loading": 5, "all_criteria": 5}

#: The thesis figures, in order, with what each shows; `crushbed figures` checks that each file
#: was written.
CAPTIONS = {
    "fig_5_1_initial_bed.png": "Fig. 5.1: the initial bed, 100 discs placed at random",
    "fig_5_2_consolidated_19k.png": "Fig. 5.2: the bed at 19K cycles, consolidated under low "
                                    "friction",
    "fig_5_3_bed_low_friction.png": "Fig. 5.3: the bed at 23K cycles, low friction, max normal "
                                    "stress",
    "fig_5_4_bed_high_friction.png": "Fig. 5.4: the bed at 23K cycles, high friction, max "
                                     "normal stress",
    "fig_5_5_force_low_friction.png": "Fig. 5.5: force/deflection, low friction, max normal "
                                      "stress",
    "fig_5_6_force_high_friction.png": "Fig. 5.6: force/deflection, high friction, max normal "
                                       "stress",
    "fig_5_7_three_discs.png": "Fig. 5.7: three discs under a load, with and without friction",
    "fig_5_8_bed_low_friction_shear.png": "Fig. 5.8: the bed at 23K cycles, low friction, max "
                                          "shear stress",
    "fig_5_9_bed_high_friction_shear.png": "Fig. 5.9: the bed at 23K cycles, high friction, max "
                                           "shear stress",
    "fig_5_10_force_low_friction_shear.png": "Fig. 5.10: force/deflection, low friction, max "
                                             "shear stress",
    "fig_5_11_force_high_friction_shear.png": "Fig. 5.11: force/deflection, high friction, max "
                                              "shear stress",
    "fig_5_12_network_23_5k.png": "Fig. 5.12: the force network at 23.5K cycles, discs A, B, C",
    "fig_5_13_network_24k.png": "Fig. 5.13: the same network 500 cycles later",
    "fig_5_14_shear_vs_angle.png": "Fig. 5.14: shear resultant against plane angle, discs A, "
                                   "B, C",
    "fig_5_14_from_table_5_1.png": "Fig. 5.14 recomputed from the thesis's Table 5.1",
    "fig_5_15_load_bearing_columns.png": "Fig. 5.15: load-bearing columns",
    "fig_5_16_watermelon_seed.png": "Fig. 5.16: a disc squeezed out of a column (watermelon "
                                    "seed)",
    "fig_5_17_velocity_cap.png": "Fig. 5.17: force/deflection with and without the velocity "
                                 "cap",
    "fig_repeatability_force_humps.png": "Beyond the thesis (6.2.2): the force humps of 10 "
                                         "packings",
    "velocity_cap_speeds.png": "5.8.3: the fastest disc, with and without the velocity cap",
    "loading_speed_interval.png": "5.8.1-5.8.2: out-of-balance forces against wall speed; "
                                  "breaks and peak force against breakage interval",
    "loading_force_curves.png": "5.8.1-5.8.2: force curves at each wall speed and breakage "
                                "interval",
    "fig_criteria_fragment_sizes.png": "Beyond the thesis: fragment sizes under every failure "
                                       "criterion",
    "fig_criteria_beds.png": "Beyond the thesis: the bed at 23K under every failure criterion",
    "fig_7_1_periodic_cell.png": "Fig. 7.1: the periodic cell and its eight images, from a run "
                                 "of the standard bed (31K cycles)",
}

#: Fig. 7.1's run: the periodic scene to where its bed carries the box's stress (docs/periodic.md)
PERIODIC_CYCLES = 31_000


def periodic_figure(out: Path, smoke: bool = False) -> Path:
    """Fig. 7.1 from a run of the packaged periodic scene (seed 0)."""
    from crushbed import plot
    from crushbed.scenes.scene import load_scene
    from crushbed.sim.simulation import Simulation

    cycles = 600 if smoke else PERIODIC_CYCLES
    sim = Simulation(load_scene("periodic", {"scene.cycles": cycles})).run()
    d = sim.engine.discs()
    return plot.periodic_cell(d["x"], d["r"], sim.engine.cell(),
                              out / "fig_7_1_periodic_cell.png",
                              fragment=sim.generation > 0,
                              title=f"Thesis Fig. 7.1: the periodic cell and its eight images "
                                    f"({cycles / 1e3:.0f}K cycles)")


def write_all(out: Path, engine: str = "ball", workers: int | None = None,
              scheduler: str | None = None, progress: bool = False,
              smoke: bool = False) -> list[Path]:
    """Every study's figures (and the micro-scenes') into `out`; returns the paths. `smoke`
    runs the studies a few hundred cycles only (the code paths; the figures show nothing)."""
    from crushbed import studies
    from crushbed.studies import common, microscenes

    out.mkdir(parents=True, exist_ok=True)
    paths: list[Path] = []
    for name in studies.STUDIES:
        study = studies.load(name)
        seeds = range(SEEDS.get(name, 1))
        plan = common.SMOKE if smoke else common.FULL
        results = common.run_study(study.task, seeds, engine, plan, workers=workers,
                                   scheduler=scheduler)
        made = study.figures(results, plan, out)
        paths += [p for p in made if p.suffix == ".png"]
        if progress:
            print(f"crushbed figures: {name}: {len(made)} files")
    paths += microscenes.write_figures(out, engine=engine)
    if engine == "ball":  # the one engine with a periodic cell
        paths.append(periodic_figure(out, smoke=smoke))
    return paths


def gallery(out: Path, paths: list[Path]) -> Path:
    """GALLERY.md: every figure written, thesis figures first, with its caption."""
    names = [p.name for p in paths]
    lines = ["# Figures", "", "Regenerate with `crushbed figures` (ball engine, seed 0; a few "
             "seeds where a figure averages). Each title names the thesis figure.", ""]
    for name in list(CAPTIONS) + sorted(set(names) - set(CAPTIONS)):
        if name in names:
            lines += [f"## {CAPTIONS.get(name, name)}", "", f"![{name}]({name})", ""]
    path = out / "GALLERY.md"
    path.write_text("\n".join(lines))
    return path
