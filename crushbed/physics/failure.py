"""Failure criteria: which discs break at a check (thesis Sec. 4.2; SPEC 6).

The criteria live in one registry, `CRITERIA` (name -> `Criterion`); the scene schema's allowed
`breakage.criterion` values, the command line's `--criterion` choices and the labels and
colours of the criteria study all read it, so a new criterion is one function and one
`register(Criterion(...))` here (or in a user's own module, at run time). Each criterion yields
one value per disc in the units of its strength, and a disc fails when value >= strength:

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

Why the registry is here and not in `crushbed.model`: a criterion is its physics (the functions
below), and the model layer may not import physics. `model.Breakage.criterion` is therefore a
plain name, checked where the registry is visible: by the scene loader (an unknown name in a
scene file or override is an error naming the key), by `--criterion`, and by `criterion()`,
which `evaluate` and `could_fail` call (SceneError naming the registered criteria). The engine
name is handled the same way (`Scene.engine`, checked by `crushbed.engines.make_engine`).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from crushbed.model import Breakage
from crushbed.physics.contacts import Contacts
from crushbed.physics.registry import add, look_up
from crushbed.physics.stress import love_weber, plane_sweep

#: (contacts, x (N, 2), radius (N,), settings) -> the criterion's value per disc, shape (N,).
ValueFn = Callable[[Contacts, np.ndarray, np.ndarray, Breakage], np.ndarray]
#: (contacts, x (N, 2), radius (N,), settings) -> discs the criterion lets break, bool (N,).
EligibleFn = Callable[[Contacts, np.ndarray, np.ndarray, Breakage], np.ndarray]
#: (contacts, radius (N,), settings) -> an upper bound of the value per disc, shape (N,).
BoundFn = Callable[[Contacts, np.ndarray, Breakage], np.ndarray]

UNITS = ("stress", "force")


@dataclass(frozen=True)
class Criterion:
    """One failure criterion (thesis Sec. 4.2, SPEC 6) and all that crushbed needs to know of it.

    Attributes:
        name: its key in CRITERIA and its value of `breakage.criterion` in a scene file.
        value: the criterion's value per disc (ValueFn); a disc fails when value >= strength.
        bound: a cheap upper bound of `value` (BoundFn), one pass over the contacts, so that a
            check at which no disc can reach its strength skips `value`; it must never be below
            `value`, or a break is missed. None: not bounded (`value` runs at every check).
        eligible: which discs may break at all (EligibleFn), besides the size cut-off of
            4.2.3 that applies to every criterion; None: every disc.
        unit: "stress" or "force", the unit of the value and so of the strength.
        description: the rule in words and symbols, with the thesis's equation.
        label: how figures and tables name it (lower case, no strength).
        colour: its colour in figures (a matplotlib colour).
        strength: the thesis's symbol for its strength (sigma_yp, sigma_c, F_mat).
    """

    name: str
    value: ValueFn
    unit: str
    description: str
    label: str
    colour: str
    strength: str
    bound: BoundFn | None = None
    eligible: EligibleFn | None = None

    def __post_init__(self) -> None:
        if not (isinstance(self.name, str) and self.name.isidentifier()):
            raise ValueError(f"criterion name must be an identifier, got {self.name!r}")
        if self.unit not in UNITS:
            raise ValueError(f"criterion {self.name!r}: unit must be one of {', '.join(UNITS)}; "
                             f"got {self.unit!r}")
        for key in ("description", "label", "colour", "strength"):
            if not (isinstance(getattr(self, key), str) and getattr(self, key)):
                raise ValueError(f"criterion {self.name!r}: {key} must be a non-empty string")
        for key in ("value", "bound", "eligible"):
            fn = getattr(self, key)
            if (fn is not None or key == "value") and not callable(fn):
                raise ValueError(f"criterion {self.name!r}: {key} must be a function")


#: The registered criteria, in the order tables and figures list them. Add with `register`.
CRITERIA: dict[str, Criterion] = {}


def register(crit: Criterion, *, replace: bool = False) -> Criterion:
    """Add `crit` to CRITERIA; from then on scenes, the command line and `evaluate` accept its
    name. A name already registered is an error unless `replace`. Returns `crit`."""
    return add(CRITERIA, crit, Criterion, "criterion", replace=replace)


def unregister(name: str) -> Criterion:
    """Remove a criterion from CRITERIA (e.g. one a test registered); returns it."""
    return CRITERIA.pop(criterion(name).name)


def criterion(name: str) -> Criterion:
    """The registered criterion called `name`.

    Raises:
        SceneError: no criterion has that name (the message lists those that do).
    """
    return look_up(CRITERIA, name, "criterion")


@dataclass(frozen=True)
class Evaluation:
    """The failure test of every disc at one check.

    Attributes:
        value: the criterion's value per disc, shape (N,) (stress, or force for contact_force).
        strength: the strength it is compared with, shape (N,).
        fails: eligible & (value >= strength), shape (N,), bool.
        criterion: the criterion's name, a key of CRITERIA.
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


# --------------------------------------------------------------- the criteria of Sec. 4.2
def max_normal_stress(contacts: Contacts, x: np.ndarray, r: np.ndarray,
                      settings: Breakage) -> np.ndarray:
    """|S11MAX| of the STRESS2 plane sweep (thesis 4.2.1, eq. 4.5); `settings.s11_max` selects
    the algebraic or absolute S11MAX test."""
    return np.abs(plane_sweep(contacts, r, mode=settings.s11_max).s11_max)


def max_shear_stress(contacts: Contacts, x: np.ndarray, r: np.ndarray,
                     settings: Breakage) -> np.ndarray:
    """|S11MAX - S22MAX|, both at the angle of S11MAX (thesis 4.2.1, eq. 4.6): no failure under
    hydrostatic load."""
    sw = plane_sweep(contacts, r, mode=settings.s11_max)
    return np.abs(sw.s11_max - sw.s22_max)


def hertz_pressure(contacts: Contacts, x: np.ndarray, r: np.ndarray,
                   settings: Breakage) -> np.ndarray:
    """P_c - P_h, the 2-D analogue of the Hertz-like criterion the thesis proposes (4.2.2,
    eq. 4.7-4.9): P_c = F_max / 2a on the chord 2a = 2 sqrt(delta (2R - delta)) of the largest
    contact's indent delta, P_h = the other contacts' Fn over the perimeter 2 pi R."""
    fmax, delta = _largest_contact(contacts)
    delta = np.clip(delta, 0.0, r)
    chord = 2.0 * np.sqrt(delta * (2.0 * r - delta))
    # A contact with no recorded indent would give an infinite pressure; floor the chord.
    chord = np.maximum(chord, 1e-9 * r)
    total = np.bincount(contacts.disc.astype(np.int64), weights=contacts.fn,
                        minlength=contacts.n_discs)
    p_c = fmax / chord
    p_h = (total - fmax) / (2.0 * np.pi * r)
    return p_c - p_h


def largest_contact_force(contacts: Contacts, x: np.ndarray, r: np.ndarray,
                          settings: Breakage) -> np.ndarray:
    """The largest Fn on the disc (thesis 4.2.2, eq. 4.10: any Fn >= F_mat)."""
    return _largest_contact(contacts)[0]


def not_hydrostatic(contacts: Contacts, x: np.ndarray, r: np.ndarray,
                    settings: Breakage) -> np.ndarray:
    """Discs not loaded hydrostatically (eq. 4.10's exception): Love-Weber maximum shear at
    least `settings.hydrostatic_tol` times the mean stress magnitude."""
    lw = love_weber(contacts, x, r)
    return ~(lw.max_shear < settings.hydrostatic_tol * np.abs(lw.mean))


def force_sum_bound(contacts: Contacts, r: np.ndarray, settings: Breakage) -> np.ndarray:
    """sum |F| / R per disc, which |S11| never exceeds at any angle: |S11| <= (|F1| + |F2|) / 2R
    <= sum |F| / R (SPEC 5.1)."""
    f = contacts.force_on_disc()
    total = np.bincount(contacts.disc.astype(np.int64), weights=np.hypot(f[:, 0], f[:, 1]),
                        minlength=contacts.n_discs)
    return total / r


def twice_force_sum_bound(contacts: Contacts, r: np.ndarray, settings: Breakage) -> np.ndarray:
    """2 sum |F| / R: |S11 - S22| is at most twice the bound of |S11|."""
    return force_sum_bound(contacts, r, settings) * 2.0


register(Criterion(
    "max_normal", max_normal_stress, "stress",
    "maximum normal stress: |S11MAX| >= sigma_yp (thesis 4.2.1, eq. 4.5)",
    "max normal stress", "#1f77b4", "sigma_yp", bound=force_sum_bound))
register(Criterion(
    "max_shear", max_shear_stress, "stress",
    "maximum shear stress: |S11MAX - S22MAX| >= sigma_yp (thesis 4.2.1, eq. 4.6)",
    "max shear stress", "#d62728", "sigma_yp", bound=twice_force_sum_bound))
register(Criterion(
    "hertz", hertz_pressure, "stress",
    "Hertz-like contact pressure: (P_c - P_h) / sigma_c >= 1 (thesis 4.2.2, eq. 4.7-4.9)",
    "Hertz-like contact pressure", "#2ca02c", "sigma_c"))
register(Criterion(
    "contact_force", largest_contact_force, "force",
    "contact force: any Fn >= F_mat unless loaded hydrostatically (thesis 4.2.2, eq. 4.10)",
    "max contact force", "#9467bd", "F_mat", eligible=not_hydrostatic))


# --------------------------------------------------------------- applying a criterion
def could_fail(contacts: Contacts, radius: np.ndarray, strength: np.ndarray,
               settings: Breakage) -> np.ndarray:
    """Discs whose criterion value could reach their strength, by the criterion's `bound`,
    which costs one pass over the contacts (so a check at which no disc can fail skips the
    sweep). Criteria without a bound: every disc above the size cut-off (thesis 4.2.3).
    """
    crit = criterion(settings.criterion)
    r = np.asarray(radius, dtype=float).reshape(-1)
    eligible = 2.0 * r >= settings.min_diameter
    if crit.bound is None:
        return eligible
    return eligible & (crit.bound(contacts, r, settings) >= np.asarray(strength, dtype=float))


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

    Raises:
        SceneError: `settings.criterion` is not registered.
    """
    crit = criterion(settings.criterion)
    r = np.asarray(radius, dtype=float).reshape(-1)
    strength = np.broadcast_to(np.asarray(strength, dtype=float), r.shape)
    # Thesis 4.2.3: below the grinding limit a disc no longer breaks.
    eligible = 2.0 * r >= settings.min_diameter
    value = crit.value(contacts, x, r, settings)
    if crit.eligible is not None:
        eligible = eligible & crit.eligible(contacts, x, r, settings)
    fails = eligible & (value >= strength)
    return Evaluation(
        value=value, strength=np.array(strength), fails=fails, criterion=crit.name,
        eligible=eligible,
    )
