"""Checks on an engine's state arrays read from a checkpoint, before any of it reaches
compiled code; engine-neutral, so every engine's `check_state` uses them.

A checkpoint is untrusted input: an array of the wrong length or an index out of range would
be read out of bounds by the ball engine's kernel (no bounds checks there), and a zero radius
stops Chipmunk. `StateArrays` reads each array an engine's `set_state` uses and checks its
dtype kind, shape, range and finiteness; the sizes (N discs, W walls, P pairs, M materials)
are fixed by the scene (W, M) or by the first array that has them, and every later array must
agree. Every failure is a SceneError that names the array ("array 'engine/pi': ...").
"""

from __future__ import annotations

import numpy as np

from crushbed.errors import SceneError
from crushbed.model import Scene, disc_masses

#: Sizes, as they are named in messages.
_SIZE_NAMES = {"N": "discs", "W": "walls", "P": "pairs", "M": "materials", "K": "rollers"}

#: The largest number of sub-steps a state may ask for (breakage raises it to keep the step
#: stable for the smallest fragment: a few hundred at most in practice).
MAX_SUBSTEPS = 1_000_000

#: No float in a state is larger than this (squares and sums of such values overflow).
MAX_ABS = 1e100


class StateArrays:
    """Reads checked arrays out of `state`.

    Args:
        state: the arrays (keys without the prefix).
        prefix: how the keys are named in messages ("engine/" in a checkpoint).
        scene: the scene that takes the state, if known: then W is its number of walls, and
            the material indices must name its materials.
        sizes: other sizes known beforehand, e.g. {"N": 100}.
        why: why each of those is what it is, for messages, e.g. {"N": "'engine/r'"}.
    """

    def __init__(self, state, prefix: str = "engine/", scene: Scene | None = None,
                 sizes: dict | None = None, why: dict | None = None) -> None:
        self.state = state
        self.prefix = prefix
        self.scene = scene
        self.sizes = dict(sizes or {})
        self._from = {k: (why or {}).get(k, "?") for k in self.sizes}
        if scene is not None:
            self.sizes["W"] = len(scene.walls)
            self.sizes["M"] = len(scene.materials)
            self.sizes["K"] = len(scene.rollers)
            self._from["W"] = self._from["M"] = self._from["K"] = f"scene {scene.name!r}"

    def name(self, key: str) -> str:
        return f"{self.prefix}{key}"

    def fail(self, key: str, what: str):
        raise SceneError(f"array {self.name(key)!r}: {what}")

    def has(self, key: str) -> bool:
        return key in self.state

    def get(self, key: str, kind: str, shape: tuple, *, low: float | None = None,
            low_open: bool = False, finite: bool = True) -> np.ndarray:
        """The array `key` as float64 (kind "f") or int64 (kind "i"), C-contiguous, a copy.

        `shape` holds ints and size names ("N", "W", "P"); a name seen for the first time is
        set by this array. Floats are never NaN, and finite within +-MAX_ABS (finite=False
        lets +-inf through); `low` bounds the values from below (strictly with `low_open`)."""
        if key not in self.state:
            raise SceneError(f"array {self.name(key)!r} is missing")
        a = np.asarray(self.state[key])
        if kind == "f" and a.dtype.kind != "f":
            self.fail(key, f"dtype {a.dtype}, expected floating point")
        if kind == "i" and a.dtype.kind not in "iu":
            self.fail(key, f"dtype {a.dtype}, expected integers")
        if a.ndim != len(shape):
            self.fail(key, f"shape {a.shape}, expected {self._shape(shape)}")
        bind = {}
        for axis, want in enumerate(shape):
            have = a.shape[axis]
            if isinstance(want, str):
                if want in self.sizes and self.sizes[want] != have:
                    self.fail(key, f"shape {a.shape} disagrees with {self._from[want]} "
                                   f"({self.sizes[want]} {_SIZE_NAMES.get(want, want)}): "
                                   f"expected {self._shape(shape)}")
                bind[want] = have
            elif want != have:
                self.fail(key, f"shape {a.shape}, expected {self._shape(shape)}")
        for want, have in bind.items():
            if want not in self.sizes:
                self.sizes[want] = have
                self._from[want] = repr(self.name(key))
        if kind == "f":
            a = np.array(a, dtype=np.float64, order="C")
            if np.isnan(a).any():
                self.fail(key, f"NaN at {self._at(np.isnan(a))}")
            if finite and not np.isfinite(a).all():
                bad = ~np.isfinite(a)
                self.fail(key, f"{a[bad].flat[0]} at {self._at(bad)}: not finite")
            huge = np.isfinite(a) & (np.abs(a) > MAX_ABS)
            if huge.any():
                self.fail(key, f"{a[huge].flat[0]:g} at {self._at(huge)} is beyond "
                               f"+-{MAX_ABS:g} (it would overflow)")
        else:
            if a.dtype.kind == "u" and a.size and a.max() > np.iinfo(np.int64).max:
                self.fail(key, "values beyond int64")
            a = np.array(a, dtype=np.int64, order="C")
        if low is not None:
            bad = a <= low if low_open else a < low
            if bad.any():
                rel = ">" if low_open else ">="
                self.fail(key, f"{a[bad].flat[0]} at {self._at(bad)}: must be {rel} {low:g}")
        return a

    def index(self, key: str, shape: tuple, size: str, what: str) -> np.ndarray:
        """An int array of indices into `size` ("N", ...): 0 <= value < that size."""
        a = self.get(key, "i", shape)
        n = self.sizes[size]
        bad = (a < 0) | (a >= n)
        if bad.any():
            v = int(a[bad].flat[0])
            self.fail(key, f"{what} {v} out of range ({n} {_SIZE_NAMES.get(size, size)})")
        return a

    def size(self, name: str) -> int:
        return self.sizes[name]

    def _shape(self, shape: tuple) -> str:
        inner = ", ".join(str(self.sizes.get(s, s)) for s in shape)
        return f"({inner},)" if len(shape) == 1 else f"({inner})"

    @staticmethod
    def _at(bad: np.ndarray) -> str:
        """Where the first True of `bad` is: "7", or "[7, 1]"."""
        where = [int(i) for i in np.argwhere(bad)[0]]
        return str(where[0]) if len(where) == 1 else str(where)


def whole(arrays: StateArrays, key: str, value: float, what: str, low: int,
          high: int | None = None) -> int:
    """`value` (an entry of the float array `key`) as a whole number in [low, high]."""
    value = float(value)
    if value != int(value) or value < low or (high is not None and value > high):
        bound = f">= {low}" if high is None else f"in [{low}, {high}]"
        arrays.fail(key, f"{what} {value!r} must be a whole number {bound}")
    return int(value)


def check_discs(arrays: StateArrays, angle: bool = False) -> dict:
    """The disc arrays every engine has: x (N,2), r (N,) > 0, v (N,2), w (N,), mat (N,)
    material indices (and pymunk's angle (N,)); at least one disc. With the arrays' scene,
    every index must name one of its materials and every mass and moment of inertia be
    positive and finite."""
    out = {"x": arrays.get("x", "f", ("N", 2))}
    if arrays.size("N") < 1:
        arrays.fail("x", "no discs")
    out["r"] = arrays.get("r", "f", ("N",), low=0.0, low_open=True)
    out["v"] = arrays.get("v", "f", ("N", 2))
    out["w"] = arrays.get("w", "f", ("N",))
    if arrays.scene is None:
        out["mat"] = arrays.get("mat", "i", ("N",), low=0)
    else:
        out["mat"] = arrays.index("mat", ("N",), "M", "material index")
        mass = disc_masses(arrays.scene.materials, out["r"], out["mat"])
        inertia = 0.5 * mass * out["r"] ** 2
        bad = ~(np.isfinite(inertia) & (inertia > 0) & np.isfinite(mass) & (mass > 0))
        if bad.any():
            k = int(np.flatnonzero(bad)[0])
            arrays.fail("r", f"disc {k} (radius {float(out['r'][k])!r}) has mass "
                             f"{float(mass[k])!r} and moment of inertia "
                             f"{float(inertia[k])!r}: both must be positive")
    if angle:
        out["angle"] = arrays.get("angle", "f", ("N",))
    return out
