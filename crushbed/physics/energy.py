"""Elastic energy stored in contacts (thesis 3.1: linear springs, SPEC 2).

A contact of normal stiffness k_n (the two bodies' k in series) pressed by an overlap d stores
k_n d^2 / 2; its shear spring, holding Fs, stores Fs^2 / (2 k_s). These are what a break can
inject: fragments laid inside a parent that overlaps its neighbours start with overlaps of
their own (physics.breakage), and their springs start with that energy.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from crushbed.model import Material
from crushbed.physics.contact_laws import ContactLaw, effective_radius
from crushbed.physics.contacts import overlapping_pairs, overlapping_pairs_of
from crushbed.physics.linear_law import LINEAR
from crushbed.physics.walls import segment_offsets

__all__ = ["kinetic_energy", "normal_energy", "series", "shear_energy", "spring_energy"]


def series(a: np.ndarray | float, b: np.ndarray | float) -> np.ndarray:
    """Two springs in series, a b / (a + b) (SPEC 2: a contact's stiffness)."""
    a, b = np.asarray(a, float), np.asarray(b, float)
    return a * b / (a + b)


def normal_energy(x: np.ndarray, r: np.ndarray, material: np.ndarray,
                  materials: Sequence[Material], walls: Sequence[tuple[np.ndarray, np.ndarray]],
                  wall_material: Sequence[int], of: np.ndarray | None = None,
                  law: ContactLaw = LINEAR) -> float:
    """Energy in the normal springs of every contact that involves a disc of `of` (indices;
    None: every disc), from the geometry: sum of k_n d^2 / 2 over disc-disc overlaps (each pair
    once, also when both discs are in `of`) and over disc-wall overlaps.

    Args:
        x, r, material: the bed's centres (N, 2), radii and material indices.
        materials: the scene's materials (their kn).
        walls: each wall's end points (p0, p1), as `engine.wall_segments()` gives them.
        wall_material: each wall's material index.
        of: the discs whose contacts count.
        law: the contact law (its normal_energy; the linear law's is k_n d^2 / 2).
    """
    x, r = np.asarray(x, float).reshape(-1, 2), np.asarray(r, float).reshape(-1)
    rows = law.rows(materials, np.asarray(material, np.int64))
    if of is None:
        of = np.arange(len(r))
        pairs = overlapping_pairs(x, r, tol=0.0)  # on a cell grid: any bed size
    else:
        of = np.asarray(of, np.int64)
        pairs = overlapping_pairs_of(x, r, of)
    i, j = pairs[:, 0], pairs[:, 1]
    d = r[i] + r[j] - np.hypot(*(x[j] - x[i]).T)
    total = float(np.sum(law.normal_energy(rows[i], rows[j], d, effective_radius(r[i], r[j]))))
    for (p0, p1), m in zip(walls, wall_material, strict=True):
        d = r[of] - np.hypot(*segment_offsets(x[of], p0, p1).T)
        e = law.normal_energy(rows[of], law.rows(materials, [m])[0], d, r[of])
        total += float(np.sum(np.where(d > 0, e, 0.0)))
    return total


def shear_energy(contacts, material: np.ndarray, materials: Sequence[Material],
                 wall_material: Sequence[int], of: np.ndarray | None = None) -> float:
    """Energy in the shear springs, Fs^2 / (2 k_s), of every contact (`contacts`, SPEC 4
    records) that involves a disc of `of` (None: every contact), each contact once."""
    c = contacts
    ks = np.array([m.ks for m in materials])
    wks = np.array([materials[m].ks for m in wall_material]) if len(wall_material) else np.zeros(1)
    rows = c.unique()
    if of is not None:
        rows &= np.isin(c.disc, of) | np.isin(c.other, of)
    material = np.asarray(material, np.int64)
    k_this = ks[material[c.disc[rows]]]
    other = c.other[rows]
    k_other = np.where(other >= 0, ks[material[np.maximum(other, 0)]],
                       wks[np.maximum(-1 - other, 0)])
    return float(np.sum(c.fs[rows] ** 2 / (2.0 * series(k_this, k_other))))


def kinetic_energy(mass: np.ndarray, r: np.ndarray, v: np.ndarray, w: np.ndarray) -> float:
    """Translation and rotation of discs (a disc's inertia is m R^2 / 2, SPEC 1)."""
    mass, r = np.asarray(mass, float), np.asarray(r, float)
    v, w = np.asarray(v, float).reshape(-1, 2), np.asarray(w, float)
    return float(0.5 * np.sum(mass * (v[:, 0] ** 2 + v[:, 1] ** 2))
                 + 0.25 * np.sum(mass * r**2 * w**2))


def spring_energy(discs: dict, contacts, materials: Sequence[Material],
                  walls: Sequence[tuple[np.ndarray, np.ndarray]], wall_material: Sequence[int],
                  of: np.ndarray) -> float:
    """Normal (from the geometry) and shear (from the contact records) spring energy of every
    contact of the discs `of`: what a break takes out of the springs with its parents."""
    return (normal_energy(discs["x"], discs["r"], discs["material"], materials, walls,
                          wall_material, of)
            + shear_energy(contacts, discs["material"], materials, wall_material, of))
