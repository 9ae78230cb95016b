"""What loads the bed in a scene, in words and as a figure: the run's summary line and its
force_curve.png say what was measured, not "top-wall force" for every scene (issue 22).

    loaded_by(scene)                 ("rollers", None) | ("cell", None) | ("wall", name) |
                                     ("none", None)
    summary(scene, row)              the load part of the run's last line, from a history row
    short_load(scene, row)           the same in a few characters, for the progress bar
    load_figure(scene, columns, breaks, path)   force_curve.png for that load (a plot call)
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from pathlib import Path

import numpy as np

from crushbed.model import Scene


def loaded_by(scene: Scene) -> tuple[str, str | None]:
    """What puts the work into the bed: its rollers (a roll press, a roller drawn across), the
    periodic cell's strain, a wall that moves (a loading step or its own velocity; the top
    wall first), or nothing (a bed settling, a feed alone)."""
    if scene.rollers:
        return "rollers", None
    if scene.cell is not None and scene.cell.path != "none":
        return "cell", None
    names = [w.name for w in scene.walls]
    moved = ([s.wall for s in scene.loading if s.wall in names]
             + [w.name for w in scene.walls if np.any(w.velocity) or w.spin])
    if moved:
        return "wall", scene.top_wall if scene.top_wall in moved else moved[0]
    return "none", None


def _roller_force(row: Mapping[str, float], name: str) -> float:
    """The magnitude of the bed's force on roller `name` at a history row."""
    return math.hypot(row[f"roller_{name}_fx"], row[f"roller_{name}_fy"])


def volumetric_strain(columns: Mapping[str, np.ndarray]) -> np.ndarray:
    """1 - A / A0 of the periodic cell's area A = lx ly, from the first row."""
    area = np.asarray(columns["cell_lx"], float) * np.asarray(columns["cell_ly"], float)
    return 1.0 - area / area[0]


def summary(scene: Scene, row: Mapping[str, float]) -> str:
    """The load at a history row, in words: "force on wall 'top' 8.08e+09", "cell stress syy
    2.7e+04 (sxx 1.1e+04) at volumetric strain 0.11", each roller's force, torque and power,
    and with a feed what it fed and discharged."""
    kind, wall = loaded_by(scene)
    parts = []
    if kind == "wall":
        parts.append(f"force on wall '{wall}' {row[f'force_{wall}'] + 0.0:.3g}")
    elif kind == "cell":
        strain = 1.0 - row["cell_lx"] * row["cell_ly"] / (
            (scene.cell.x1 - scene.cell.x0) * (scene.cell.y1 - scene.cell.y0))
        parts.append(f"cell stress syy {row['cell_syy'] + 0.0:.3g} (sxx "
                     f"{row['cell_sxx'] + 0.0:.3g}) at volumetric strain {strain:.3g}")
    elif kind == "rollers":
        for ro in scene.rollers:
            c = f"roller_{ro.name}_"
            parts.append(f"roller '{ro.name}' force {_roller_force(row, ro.name):.3g}"
                         f", torque {row[c + 'torque'] + 0.0:.3g}, power "
                         f"{row[c + 'power'] + 0.0:.3g}")
    else:
        parts.append("no wall, roller or cell loads the bed")
    if "n_fed" in row:  # a feed from the run's start (a restart that adds one has no columns)
        rate = row["discharged_area"] / row["time"] if row["time"] > 0 else 0.0
        parts.append(f"fed {row['n_fed']}, discharged {row['n_discharged']} (area "
                     f"{row['discharged_area']:.3g}, {rate:.3g} per unit time)")
    return "; ".join(parts)


def short_load(scene: Scene, row: Mapping[str, float]) -> str:
    """The load at a history row in a few characters, for the progress bar ("top 3.1e+06",
    "syy 41", "left_roll 1.3e+09 right_roll 8.8e+08", "" when nothing loads the bed)."""
    kind, wall = loaded_by(scene)
    if kind == "wall":
        return f"{wall} {row[f'force_{wall}'] + 0.0:.2g}"
    if kind == "cell":
        return f"syy {row['cell_syy'] + 0.0:.2g}"
    if kind == "rollers":
        return " ".join(f"{ro.name} {_roller_force(row, ro.name):.2g}" for ro in scene.rollers)
    return ""


def load_figure(scene: Scene, columns: Mapping[str, np.ndarray], breaks: Sequence[int],
                path: Path) -> tuple[str, tuple, dict]:
    """force_curve.png for what loads the bed (`loaded_by`), as a crushbed.plot call (name,
    args, kwargs: sim.painter.Painter draws it), with the disc count and the break checks
    that broke discs (`breaks`: events.csv's cycles): the wall's force against cycles (thesis
    Fig. 5.5), the cell's stress against its volumetric strain, or the rollers' force, torque
    and power (and the throughput) against time; a bed nothing loads shows its kinetic energy
    and says so."""
    kind, wall = loaded_by(scene)
    name = scene.name
    if kind == "rollers":
        return "roller_loads", (columns, [ro.name for ro in scene.rollers], path), dict(
            title=f"{name}: the rollers' loads" + (" and the throughput" if scene.outlets
                                                   else ""),
            breaks=breaks, feed=bool(scene.outlets) and "discharged_area" in columns)
    if kind == "cell":
        cols = dict(columns, volumetric_strain=volumetric_strain(columns))
        return "force_curve", (cols, path), dict(
            x="volumetric_strain", y="cell_syy", breaks=breaks,
            title=f"{name}: cell stress against volumetric strain")
    if kind == "wall":
        y, label = ("top_force", None) if wall == scene.top_wall else (
            f"force_{wall}", f"Force on wall '{wall}' (force units)")
        return "force_curve", (columns, path), dict(
            y=y, label=label, breaks=breaks,
            title=f"{name}: {'top-wall' if y == 'top_force' else wall} force and disc count")
    return "force_curve", (columns, path), dict(
        y="kinetic_energy", breaks=breaks, label="Kinetic energy (force*length)",
        title=f"{name}: nothing loads the bed; its kinetic energy")
