"""Failure criteria: which discs break at a check (thesis Sec. 4.2; SPEC 6).

Four criteria, chosen by `Breakage.criterion`; each yields one value per disc in the units of its
strength, and a disc fails when value >= strength:

- "max_normal" (eq. 4.5): |S11MAX|, from the STRESS2 plane sweep (`crushbed.physics.stress`).
- "max_shear" (eq. 4.6): |S11MAX - S22MAX|, both at the angle of S11MAX. It gives no failure
  under hydrostatic load (the listing's revision of 10/16/86, STUPID = S11MAX - S22MAX).
- "hertz" (eq. 4.7-4.9, proposed but not implemented in the thesis; here its 2-D analogue):
  P_c - P_h, with P_c = F_max / 2a the mean pressure on the flat spot of the largest contact,
  2a = 2 sqrt(delta (2R - delta)) the chord cut off the rim by that contact's indent delta, and
  P_h = (sum of the other contacts' Fn) / 2 pi R, the confinement spread over the perimeter.
- "contact_force" (eq. 4.10): the largest Fn, unless the disc is loaded hydrostatically (its
  Love-Weber maximum shear is below `hydrostatic_tol` times its mean stress magnitude).

For all criteria a disc with diameter below `min_diameter` never breaks (Sec. 4.2.3). Only what
the chosen criterion needs is computed.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from crushbed.model import CRITERIA, Breakage
from crushbed.physics.contacts import Contacts
from crushbed.physics.stress import love_weber, plane_sweep


@dataclass(frozen=True)
class Evaluation:
    """The failure test of every disc at one check.

    Attributes:
        value: the criterion's value per disc, shape (N,) (stress, or force for contact_force).
        strength: the strength it is compared with, shape (N,).
        fails: eligible & (value >= strength), shape (N,), bool.
        criterion: the criterion's name, one of CRITERIA.
        eligible: discs allowed to break (size cut-off, and for contact_force not hydrostatic).
    """

    value: np.ndarray
    strength: np.ndarray
    fails: np.ndarray
    criterion: str
    eligible: np.ndarray


def _largest_contact(contacts: Contacts) -> tuple[np.ndarray, np.ndarray]:
    """Per disc, the largest Fn and the indent of that contact, shape (N,); 0 with no contacts."""
    n = contacts.n_discs
    fmax = np.zeros(n)
    indent = np.zeros(n)
    if len(contacts) == 0:
        return fmax, indent
    # Sort by disc, then Fn: the last row of each disc's run is its largest contact.
    order = np.lexsort((contacts.fn, contacts.disc))
    d = contacts.disc[order]
    last = np.flatnonzero(np.r_[d[1:] != d[:-1], True])
    fmax[d[last]] = contacts.fn[order][last]
    indent[d[last]] = contacts.indent[order][last]
    return fmax, indent


def could_fail(contacts: Contacts, radius: np.ndarray, strength: np.ndarray,
               settings: Breakage) -> np.ndarray:
    """Discs whose criterion value could reach their strength, by a bound that costs one pass
    over the contacts (so a check at which no disc can fail skips the sweep).

    For the stress criteria |S11| <= (|F1| + |F2|) / 2R <= sum|F| / R at every angle, and
    |S11 - S22| is at most twice that. The other criteria are not bounded here (all True).
    """
    r = np.asarray(radius, dtype=float).reshape(-1)
    eligible = 2.0 * r >= settings.min_diameter
    if settings.criterion not in ("max_normal", "max_shear"):
        return eligible
    f = contacts.force_on_disc()
    total = np.bincount(contacts.disc.astype(np.int64), weights=np.hypot(f[:, 0], f[:, 1]),
                        minlength=contacts.n_discs)
    bound = total / r * (2.0 if settings.criterion == "max_shear" else 1.0)
    return eligible & (bound >= np.asarray(strength, dtype=float))


def evaluate(
    contacts: Contacts,
    x: np.ndarray,
    radius: np.ndarray,
    strength: np.ndarray,
    settings: Breakage,
) -> Evaluation:
    """Evaluate `settings.criterion` for every disc (thesis 4.2.1-4.2.3; SPEC 6).

    Args:
        contacts: per-disc contact records.
        x: disc centres, shape (N, 2) (Love-Weber lever arms, contact_force only).
        radius: disc radii, shape (N,).
        strength: per-disc strength, shape (N,), in the criterion's units.
        settings: the breakage settings; `s11_max` selects the STRESS2 S11MAX test.
    """
    criterion = settings.criterion
    if criterion not in CRITERIA:
        raise ValueError(f"criterion must be one of {', '.join(CRITERIA)}; got {criterion!r}")
    r = np.asarray(radius, dtype=float).reshape(-1)
    strength = np.broadcast_to(np.asarray(strength, dtype=float), r.shape)
    # Thesis 4.2.3: below the grinding limit a disc no longer breaks.
    eligible = 2.0 * r >= settings.min_diameter

    if criterion in ("max_normal", "max_shear"):
        sw = plane_sweep(contacts, r, mode=settings.s11_max)
        if criterion == "max_normal":
            value = np.abs(sw.s11_max)
        else:
            value = np.abs(sw.s11_max - sw.s22_max)
    elif criterion == "hertz":
        fmax, delta = _largest_contact(contacts)
        delta = np.clip(delta, 0.0, r)
        chord = 2.0 * np.sqrt(delta * (2.0 * r - delta))
        # A contact with no recorded indent would give an infinite pressure; floor the chord.
        chord = np.maximum(chord, 1e-9 * r)
        total = np.bincount(contacts.disc.astype(np.int64), weights=contacts.fn,
                            minlength=contacts.n_discs)
        p_c = fmax / chord
        p_h = (total - fmax) / (2.0 * np.pi * r)
        value = p_c - p_h
    else:  # contact_force
        value, _ = _largest_contact(contacts)
        lw = love_weber(contacts, x, r)
        hydrostatic = lw.max_shear < settings.hydrostatic_tol * np.abs(lw.mean)
        eligible = eligible & ~hydrostatic

    fails = eligible & (value >= strength)
    return Evaluation(
        value=value, strength=np.array(strength), fails=fails, criterion=criterion,
        eligible=eligible,
    )
