"""The contact laws, in one registry (`LAWS`, name -> `ContactLaw`), as the failure criteria are.

A contact law says, for one contact between two bodies a and b at overlap d, what force its
springs and dashpots carry and what they store (thesis ch. 3, SPEC 2: the BALL law is the first,
`crushbed.physics.linear_law`). Everything outside the ball kernel that once assumed Hooke's
spring asks the scene's law instead: the FRAC step rule (`step_stiffness`), the springs' energy
from the geometry (`normal_energy`), the wall-force check (`normal_force`), the contact point
(`contact_share`), the periodic cell's servo (`normal_stiffness`) and the rigid and LAMMPS
engines' mappings (`restitution`, `lammps`).

A law's parameters are columns of the materials (`columns`, Material fields): an engine hands
its compiled code one table of them per kind of body (discs; walls and rollers), a row a body,
and the law reads the two rows of a contact. The numpy functions here take such rows as arrays
(`pa[..., c]` the column c of body a), so they are the law's reference, vectorised over
contacts; `kernel` is the same law as scalar functions that numba compiles into an engine's loop
(crushbed.engines.ball.law), and tests/test_contact_laws.py holds the two to each other.

Adding a law is one file (the reference, the kernel functions and a `settings` type, as
linear_law.py) and one `register`; the scene key `scene.contact_law` then accepts its name.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from numba.extending import register_jitable

from crushbed.model import Material
from crushbed.physics.registry import add, look_up

Rows = np.ndarray  # (..., len(columns)): the parameter rows of one side of many contacts


@dataclass(frozen=True)
class ContactLaw:
    """One contact law and all that crushbed needs of it.

    Attributes:
        name: its key in LAWS and its value of `scene.contact_law`.
        description: the law in words, with its source (run.json and the docs).
        columns: the Material fields its parameter tables hold, in order.
        settings: a NamedTuple class of the law's scalars in compiled code (`make_settings`
            gives the instance); numba tells the laws apart by this type, so each law has its
            own.
        make_settings: the settings of a scene, from its Damping.
        kernel: the law as numba-compilable scalar functions (an object with `contact`,
            `stored` and `normal_stiffness`; see linear_law.Kernel for their arguments).
        force: the reference of kernel.contact on arrays (same arguments, rows for pa, pb).
        normal_force, normal_energy, normal_stiffness: the normal spring's force, stored
            energy and stiffness d(force)/dd at overlap d, (pa, pb, d, r_eff) -> array; r_eff
            is the contact's effective radius (r_a r_b / (r_a + r_b), a wall's r_a).
        contact_share: where the contact point is: the part of the overlap d on body a's side,
            (pa, pb, d, r_eff) -> fraction in [0, 1].
        step_stiffness: the stiffness the FRAC step rule takes for these materials (thesis
            5.2: the stiffest body's) and the lightest disc's radius r, (materials, r) ->
            float.
        restitution: the coefficient of restitution at `zeta` of critical damping.
        lammps: LAMMPS's pair_style granular arguments for the contact of rows pa, pb at
            damping zeta, (pa, pb, zeta) -> str; None where LAMMPS has no such law.
        shear_stiffness: the shear spring's stiffness at overlap d, (pa, pb, d, r_eff) ->
            array, for an engine that knows a contact's shear force but not its spring's
            energy (LAMMPS: fs^2 / (2 k_s)); None: such an engine leaves it to the residual.
        approach_energy: the normal spring's energy of a contact the kernel has not yet
            evaluated (at the start, a fragment's after a break), at overlap d now and
            d_before a step back along its approach, (pa, pb, d, d_before, r_eff) -> array, in
            the form of the kernel's `stored`; None: normal_energy at d.
        check: what a scene's materials lack for this law, (materials) -> a one-line problem
            or None (the scene checks and the engines raise it as a SceneError); None: none.
    """

    name: str
    description: str
    columns: tuple[str, ...]
    settings: type
    make_settings: Callable[[Any], Any]
    kernel: Any
    force: Callable[..., tuple]
    normal_force: Callable[[Rows, Rows, np.ndarray, np.ndarray], np.ndarray]
    normal_energy: Callable[[Rows, Rows, np.ndarray, np.ndarray], np.ndarray]
    normal_stiffness: Callable[[Rows, Rows, np.ndarray, np.ndarray], np.ndarray]
    contact_share: Callable[[Rows, Rows, np.ndarray, np.ndarray], np.ndarray]
    step_stiffness: Callable[[Sequence[Material], float], float]
    restitution: Callable[[float], float]
    lammps: Callable[[Rows, Rows, float], str] | None = None
    shear_stiffness: Callable[[Rows, Rows, np.ndarray, np.ndarray], np.ndarray] | None = None
    approach_energy: Callable[..., np.ndarray] | None = None
    check: Callable[[Sequence[Material]], str | None] | None = None

    def problem(self, materials: Sequence[Material]) -> str | None:
        """What the scene's materials lack for this law (its `check`), or None."""
        return None if self.check is None else self.check(materials)

    def __post_init__(self) -> None:
        if not (isinstance(self.name, str) and self.name.isidentifier()):
            raise ValueError(f"contact law name must be an identifier, got {self.name!r}")
        fields = {f for f in Material.__dataclass_fields__}
        unknown = [c for c in self.columns if c not in fields]
        if not self.columns or unknown:
            raise ValueError(f"contact law {self.name!r}: columns must be Material fields, "
                             f"got {unknown or list(self.columns)}")
        for key in ("contact", "stored", "normal_stiffness"):
            if not callable(getattr(self.kernel, key, None)):
                raise ValueError(f"contact law {self.name!r}: kernel.{key} must be a function")

    @property
    def rolling_column(self) -> int:
        """The column of `rows` that holds the rolling friction (after the law's own: rolling
        resistance is a part any law carries, crushbed.engines.ball.rolling)."""
        return len(self.columns)

    def rows(self, materials: Sequence[Material], index: np.ndarray) -> np.ndarray:
        """The parameter table of bodies of materials `index` (one row a body), float64: the
        law's columns, then the rolling friction (rolling_column)."""
        names = (*self.columns, "rolling_friction")
        table = np.array([[float(getattr(m, c)) for c in names] for m in materials],
                         dtype=float).reshape(len(materials), len(names))
        return np.ascontiguousarray(table[np.asarray(index, np.int64)])


#: The registered laws (DEFAULT names the default). Add with `register`.
LAWS: dict[str, ContactLaw] = {}


def register(law: ContactLaw, *, replace: bool = False) -> ContactLaw:
    """Add `law` to LAWS; from then on scenes accept its name. A name already registered is an
    error unless `replace`. Returns `law`."""
    if isinstance(law, ContactLaw):  # (add refuses anything else)
        taken = [o.name for o in LAWS.values() if o.settings is law.settings and o.name != law.name]
        if taken:
            raise ValueError(f"contact law {law.name!r}: its settings type is {taken[0]!r}'s; "
                             "each law needs its own (compiled code tells them apart by it)")
    return add(LAWS, law, ContactLaw, "contact law", replace=replace)


def unregister(name: str) -> ContactLaw:
    """Remove a law from LAWS (e.g. one a test registered); returns it."""
    return LAWS.pop(law_named(name).name)


def law_named(name: str) -> ContactLaw:
    """The registered law called `name`.

    Raises:
        SceneError: no law has that name (the message lists those that do).
    """
    return look_up(LAWS, name, "contact_law")


def law_of(settings: Any) -> ContactLaw | None:
    """The registered law whose settings type is `settings` (a class), or None."""
    return next((law for law in LAWS.values() if law.settings is settings), None)


@register_jitable
def coulomb(trial, fn, pa, a, pb, b, mu, coh):
    """A shear spring's trial force held to the Coulomb limit min(mu_a, mu_b) fn + min(c_a,
    c_b) (SPEC 2; columns mu, coh of the rows a of pa and b of pb), for a law's kernel (numba
    compiles it into the law's contact): -> (fs, slipping, |trial| - |fs|)."""
    fmax = min(pa[a, mu], pb[b, mu]) * fn + min(pa[a, coh], pb[b, coh])
    if abs(trial) > fmax:
        fs = math.copysign(fmax, trial)
        return fs, True, abs(trial) - abs(fs)
    return trial, False, 0.0


def effective_radius(ra: np.ndarray, rb: np.ndarray | None) -> np.ndarray:
    """r_a r_b / (r_a + r_b), or r_a against a flat wall (rb None)."""
    ra = np.asarray(ra, float)
    return ra if rb is None else ra * rb / (ra + rb)



DEFAULT = "linear"  # linear_law.LINEAR (a literal: linear_law may be the one importing)

# the packaged laws register themselves (here, at the end, so that whichever module is
# imported first finds `register`)
from crushbed.physics import hertz_law, linear_law  # noqa: E402, F401
