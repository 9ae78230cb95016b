"""The product's size distribution: psd.csv and psd.png at the end of each run call.

Sizes are disc diameters in classes a factor sqrt 2 apart on one fixed series (2^(k/2) length
units), so that the classes of any two runs line up, as a sieve series does. Amounts are areas:
a 2-D bed's mass per unit thickness, for discs of one density. Cumulative % passing a size is
the share of the total area in discs smaller than it, the mineral-processing convention
(thesis 7: the product's size against the energy put in). Populations:

    feed        the bed the run started with (the scene's, before any break)
    bed         the discs in the bed now, with the tracked fines (breakage.fines = "tracked":
                5/18 of each broken disc's area, thesis 4.2.3) as a class below the smallest
    discharged  what the outlets took out (a scene with [[outlet]])
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from crushbed.model import Scene
from crushbed.sim.history import row_lines, units_line
from crushbed.sim.operations import Writer
from crushbed.sim.state import State
from crushbed.sim.triggers import NEVER

PSD_UNITS = {
    "population": "feed | bed | discharged",
    "size_lower": "length (disc diameter; 0: the tracked fines' class)",
    "size_upper": "length (disc diameter)",
    "count": "- (discs in the class)",
    "area": "length^2 (their area: mass per unit thickness / density)",
    "passing": "% (of the population's area, in discs smaller than size_upper)",
}


def class_edges(diameters: np.ndarray) -> np.ndarray:
    """The sqrt-2 series 2^(k/2) from below the smallest diameter to above the largest."""
    d = np.asarray(diameters, float)
    d = d[d > 0]
    if not len(d):
        return np.array([1.0, math.sqrt(2.0)])
    lo = math.floor(2.0 * math.log2(d.min()) + 1e-9)
    hi = math.floor(2.0 * math.log2(d.max()) + 1e-9) + 1
    return 2.0 ** (np.arange(lo, hi + 1) / 2.0)


def table(population: str, diameters: np.ndarray, generation: np.ndarray, edges: np.ndarray,
          fines_area: float = 0.0, max_generation: int = 0) -> list[dict]:
    """One row per size class (PSD_UNITS, then count_gen<g> and area_gen<g> for each
    generation up to `max_generation`), finest first; `fines_area` > 0 adds a class below the
    smallest edge that holds area but no discs."""
    d = np.asarray(diameters, float)
    gen = np.asarray(generation, int)
    area = np.pi * d ** 2 / 4.0
    k = np.clip(np.searchsorted(edges, d, side="right") - 1, 0, len(edges) - 2)
    total = float(area.sum()) + fines_area
    rows, passing = [], 0.0
    classes = [(0.0, float(edges[0]), None)] if fines_area > 0 else []
    classes += [(float(edges[i]), float(edges[i + 1]), i) for i in range(len(edges) - 1)]
    for lower, upper, i in classes:
        inside = k == i if i is not None else np.zeros(len(d), bool)
        a = float(area[inside].sum()) if i is not None else fines_area
        passing += a
        row = {"population": population, "size_lower": lower, "size_upper": upper,
               "count": int(inside.sum()), "area": a,
               "passing": 100.0 * passing / total if total > 0 else 0.0}
        for g in range(max_generation + 1):
            row[f"count_gen{g}"] = int((inside & (gen == g)).sum())
            row[f"area_gen{g}"] = float(area[inside & (gen == g)].sum())
        rows.append(row)
    return rows


def populations(scene: Scene, state: State) -> dict[str, tuple[np.ndarray, np.ndarray, float]]:
    """Each population's (diameters, generations, tracked fines' area)."""
    rec = state.records
    out = {"feed": (2.0 * np.asarray(scene.bed.r, float), np.zeros(scene.bed.n, int), 0.0),
           "bed": (2.0 * np.asarray(state.discs["r"], float), np.asarray(rec.generation, int),
                   float(rec.fines_area) if scene.breakage.fines == "tracked" else 0.0)}
    if scene.outlets or rec.discharges:
        out["discharged"] = (np.array([2.0 * e["r"] for e in rec.discharges], float),
                             np.array([e["generation"] for e in rec.discharges], int), 0.0)
    return out


def rows(scene: Scene, state: State) -> tuple[list[dict], dict[str, str]]:
    """psd.csv's rows for every population (finest class first) and its columns' units."""
    pops = populations(scene, state)
    edges = class_edges(np.concatenate([d for d, _, _ in pops.values()]))
    top = max(int(g.max(initial=0)) for _, g, _ in pops.values())
    out = [r for name, (d, g, fines) in pops.items() for r in table(name, d, g, edges, fines, top)]
    units = dict(PSD_UNITS, **{f"count_gen{g}": "- (of generation g: 0 original or fed)"
                               for g in range(top + 1)},
                 **{f"area_gen{g}": "length^2" for g in range(top + 1)})
    return out, units


LABELS = {"feed": "feed (the bed at the start)", "bed": "bed at the end",
          "discharged": "discharged product"}


def curves(table_rows: list[dict]) -> list[tuple[str, np.ndarray, np.ndarray]]:
    """psd.png's curves (label, class upper sizes, % passing): the bed, and the feed and the
    discharged product where they hold discs."""
    out = []
    for name, label in LABELS.items():
        mine = [r for r in table_rows if r["population"] == name]
        if mine and (sum(r["count"] for r in mine) or name == "bed"):
            out.append((label, np.array([r["size_upper"] for r in mine]),
                        np.array([r["passing"] for r in mine])))
    return out


class SizeDistribution(Writer):
    """psd.csv in `out` at the end of each run call (psd.png is drawn with the other figures,
    crushbed.sim.writers.Figures)."""

    def __init__(self, scene: Scene, out: Path) -> None:
        super().__init__(NEVER)
        self.scene = scene
        self.out = Path(out)

    def finish(self, state: State, status: str) -> None:
        from crushbed.sim.checkpoint import atomic

        table_rows, units = rows(self.scene, state)
        with atomic(self.out / "psd.csv") as f:
            f.write("\n".join([units_line(list(table_rows[0]), units), *row_lines(table_rows),
                               ""]).encode())
