"""BALL's law of motion inside LAMMPS's steps (crushbed.engines.lammps.engine): a fix external
callback, compiled by numba, that sets each disc's force and torque after LAMMPS's contact and
wall forces so that its leapfrog velocity is BALL's (eq. 3.4-3.5, the cap of 5.8.3, gravity).

This file and bodies.py are the LAMMPS files numba compiles (crushbed.cache.KERNEL_SOURCES):
the engine's own edits compile nothing.
"""

from __future__ import annotations

import ctypes

import numpy as np
from numba import njit


@njit(cache=True)
def _motion(x, v, f, m, r, tq, w, fext, h, alpha, cap, gx, gy, local, kick, stream, turn):
    """BALL's law of motion (eq. 3.4-3.5, the cap of 5.8.3, gravity) on LAMMPS's arrays: after
    the contact and wall forces f, torques tq of a step, each disc's force is set (fext, which
    fix external adds to f) and its torque replaced so that LAMMPS's next leapfrog velocity is
    BALL's [v (1 - alpha h/2) + h F / m] / (1 + alpha h/2), clamped to +-cap; `kick` is the
    time over which LAMMPS will apply it (h, or h/2 for the half-kick after a run's setup).
    Local damping (damping.local, as the ball kernel's motion.local_damping) first takes
    local |F_c| off each component of F and of the torque against the disc's motion.

    In a straining periodic cell LAMMPS's velocities are whole (fix deform remap v: the
    contacts see the mean field through them); `stream` = (exx, eyy, cx, cy), the mean field
    u = E (x - c) they hold, is taken off before the law, which acts on the velocity relative
    to it as the ball kernel's does, and put back so that the relative velocity read at the
    disc's next centre x + h v is the law's: v = (v_rel + u) / (1 - E h) (zeros in a box: the
    same digits).
    With `turn` false every spin is held at 0 (the engine option rotation = false)."""
    da = 1.0 - 0.5 * alpha * h
    db = 1.0 / (1.0 + 0.5 * alpha * h)
    for i in range(v.shape[0]):
        mi = m[i]
        ux = stream[0] * (x[i, 0] - stream[2])
        uy = stream[1] * (x[i, 1] - stream[3])
        vx = v[i, 0] - ux
        vy = v[i, 1] - uy
        fx = f[i, 0] + mi * gx
        fy = f[i, 1] + mi * gy
        tz = tq[i, 2]
        if local > 0.0:
            fx -= local * abs(fx) * _sign(vx)
            fy -= local * abs(fy) * _sign(vy)
            tz -= local * abs(tz) * _sign(w[i, 2])
        tx = (vx * da + h * fx / mi) * db
        ty = (vy * da + h * fy / mi) * db
        if cap > 0.0:
            tx = min(max(tx, -cap), cap)
            ty = min(max(ty, -cap), cap)
        tx = (tx + ux) / (1.0 - stream[0] * h)
        ty = (ty + uy) / (1.0 - stream[1] * h)
        fext[i, 0] = mi * (tx - v[i, 0]) / kick - f[i, 0]
        fext[i, 1] = mi * (ty - v[i, 1]) / kick - f[i, 1]
        fext[i, 2] = 0.0
        inertia = 0.5 * mi * r[i] * r[i]
        tw = (w[i, 2] * da + h * tz / inertia) * db if turn else 0.0
        tq[i, 2] = inertia * (tw - w[i, 2]) / kick


@njit(cache=True)
def _sign(x):
    return 1.0 if x > 0.0 else (-1.0 if x < 0.0 else 0.0)


@njit(cache=True)
def _untick(v, f, m, r, tq, w, h):
    """After a run (h > 0): LAMMPS's velocities are the mid-step ones, v(n+1/2) + h F / (2 m);
    take the half-kick off, so that the discs carry BALL's v(n+1/2). With -h, put it back."""
    for i in range(v.shape[0]):
        v[i, 0] -= 0.5 * h * f[i, 0] / m[i]
        v[i, 1] -= 0.5 * h * f[i, 1] / m[i]
        w[i, 2] -= 0.5 * h * tq[i, 2] / (0.5 * m[i] * r[i] * r[i])


@njit(cache=True)
def _rebase(x, v, change):
    """The velocities of a new mean field: v += dE (x - c), `change` = (dexx, deyy, cx,
    cy)."""
    for i in range(v.shape[0]):
        v[i, 0] += change[0] * (x[i, 0] - change[2])
        v[i, 1] += change[1] * (x[i, 1] - change[3])


#: the per-atom arrays the callback views
_ARRAYS = (b"x", b"v", b"f", b"rmass", b"radius", b"torque", b"omega")

_CALLBACK = ctypes.CFUNCTYPE(None, ctypes.c_void_p, ctypes.c_int64, ctypes.c_int,
                             ctypes.c_void_p, ctypes.c_void_p, ctypes.c_void_p)


class CallbackMotion:
    """The fix external callback of one LAMMPS instance, on each rank's own atoms.

    Called after the contact and wall forces of every step (and once in a run's setup, when
    the forces are recomputed at unchanged positions and velocities: then LAMMPS applies only a
    half-kick, `kick` = h/2). Numpy views of LAMMPS's arrays are kept until LAMMPS reallocates
    one of them (its pointer moves) or the atom count changes."""

    def __init__(self, lmp) -> None:
        self.lib = ctypes.CDLL(lmp.lib._name)
        self.handle = lmp.lmp
        self.xa = self.lib.lammps_extract_atom
        self.xa.restype = ctypes.c_void_p
        self.xa.argtypes = [ctypes.c_void_p, ctypes.c_char_p]
        self.h = 0.0
        self.alpha = 0.0
        self.local_damping = 0.0
        self.cap = 0.0
        self.gx = self.gy = 0.0
        # the mean field the velocities hold (exx, eyy, cx, cy): zeros but in a straining cell
        self.stream = np.zeros(4)
        # a straining cell's fix deform over this run: (erate x, erate y, the run's first
        # step); the mean field's rates at a step follow from it (cell.py)
        self.deform = None
        self.rollers = None  # the scene's rollers (bodies.RollerDriver), moved every step
        self.platen = None  # the spring platen (bodies.PlatenDriver), moved every step
        self.rotation = True  # false: every spin held at 0
        self.setup = True
        self.key = None
        self.views = None
        self.func = _CALLBACK(self)  # kept alive with the engine
        fn = self.lib.lammps_set_fix_external_callback
        fn.argtypes = [ctypes.c_void_p, ctypes.c_char_p, _CALLBACK, ctypes.c_void_p]
        fn.restype = None
        # a non-null caller pointer: LAMMPS leaves the callback unset with a null one
        self.token = ctypes.c_int(0)
        fn(self.handle, b"motion", self.func, ctypes.addressof(self.token))

    def _array(self, name: bytes, n: int, cols: int):
        ptr = self.xa(self.handle, name)
        if cols == 1:
            return np.ctypeslib.as_array(ctypes.cast(ptr, ctypes.POINTER(ctypes.c_double)),
                                         shape=(n,))
        rows = ctypes.cast(ptr, ctypes.POINTER(ctypes.c_void_p))[0]
        return np.ctypeslib.as_array(ctypes.cast(rows, ctypes.POINTER(ctypes.c_double)),
                                     shape=(n, cols))

    def local(self, n: int, fext_ptr=None):
        """The views (x, v, f, rmass, radius, torque, omega, fext) of this rank's n atoms."""
        # every array's own pointer: LAMMPS grows them one by one (a realloc may move one
        # and leave another), so a view is kept only while none of them has moved
        key = (n, fext_ptr, *(self.xa(self.handle, name) for name in _ARRAYS))
        if key != self.key:
            if n == 0:
                z3, z1 = np.zeros((0, 3)), np.zeros(0)
                self.views = (z3, z3, z3, z1, z1, z3, z3, z3)
            else:
                fext = None
                if fext_ptr is not None:
                    rows = ctypes.cast(fext_ptr, ctypes.POINTER(ctypes.c_void_p))[0]
                    fext = np.ctypeslib.as_array(
                        ctypes.cast(rows, ctypes.POINTER(ctypes.c_double)), shape=(n, 3))
                self.views = (self._array(b"x", n, 3), self._array(b"v", n, 3),
                              self._array(b"f", n, 3), self._array(b"rmass", n, 1),
                              self._array(b"radius", n, 1), self._array(b"torque", n, 3),
                              self._array(b"omega", n, 3), fext)
            self.key = key
        return self.views

    def __call__(self, caller, step, nlocal, tag, x, fext) -> None:
        xl, v, f, m, r, tq, w, fe = self.local(nlocal, fext)
        kick = 0.5 * self.h if self.setup else self.h
        self.setup = False
        if self.deform is not None:  # the box's speed over its length at this step
            ex, ey, first = self.deform
            t = (step - first) * self.h
            self.stream[0] = ex / (1.0 + ex * t)
            self.stream[1] = ey / (1.0 + ey * t)
        if nlocal:
            _motion(xl, v, f, m, r, tq, w, fe, self.h, self.alpha, self.cap, self.gx, self.gy,
                    self.local_damping, kick, self.stream, self.rotation)
        if self.rollers is not None:
            self.rollers.step(nlocal, self._types(nlocal), self.h, self.gx, self.gy)
        if self.platen is not None:
            self.platen.step(nlocal, self._types(nlocal), self.h)

    def _types(self, n: int):
        """This rank's atom types (kept while LAMMPS keeps the array where it was)."""
        ptr = self.xa(self.handle, b"type") if n else None
        if getattr(self, "_type_key", None) != (ptr, n):
            self._type_key = (ptr, n)
            self._type_view = np.zeros(0, np.int32) if not n else np.ctypeslib.as_array(
                ctypes.cast(ptr, ctypes.POINTER(ctypes.c_int32)), shape=(n,))
        return self._type_view

    def untick(self, nlocal: int, sign: float = 1.0) -> None:
        """Take LAMMPS's half-kick off the velocities (sign -1: put it back)."""
        _, v, f, m, r, tq, w, _ = self.local(nlocal, None)
        self.key = None  # the next callback rebuilds its views with its force array
        if nlocal:
            _untick(v, f, m, r, tq, w, sign * self.h)

    def rebase(self, nlocal: int, exx: float, eyy: float) -> None:
        """Make this rank's velocities hold the mean field of rates (exx, eyy) about the
        centre in `stream` instead of the one they hold (the relative velocities kept)."""
        xl, v = self.local(nlocal, None)[:2]
        self.key = None
        change = np.array([exx - self.stream[0], eyy - self.stream[1], self.stream[2],
                           self.stream[3]])
        if nlocal:
            _rebase(xl, v, change)
        self.stream[0], self.stream[1] = exx, eyy


def compile_first(comm) -> None:
    """Under MPI: rank 0 compiles (or loads) the callback's kernels and the bodies' before the
    other ranks do, which wait at a barrier. numba's on-disk cache is not safe to write from
    two processes at once (a rank can load another's half-written file and crash: numba issue
    4807), and every rank would otherwise compile the same kernels at the same moment. The
    arrays here have the types of LAMMPS's (float64 rows, int32 types), so the run compiles
    nothing more."""
    from crushbed.engines.lammps import bodies

    def warm() -> None:
        a3, a1 = np.zeros((1, 3)), np.ones(1)
        _motion(a3, a3.copy(), a3.copy(), a1, a1.copy(), a3.copy(), a3.copy(), a3.copy(), 1.0,
                0.0, 0.0, 0.0, 0.0, 0.0, 1.0, np.zeros(4), True)
        _untick(a3, a3.copy(), a1, a1.copy(), a3.copy(), a3.copy(), 1.0)
        _rebase(a3, a3.copy(), np.zeros(4))
        load = np.zeros((1, 3))
        bodies._load(np.zeros((1, 8)), np.zeros(1, np.int32), 1, 0.0, 0.0, load[0])
        bodies._advance(np.zeros((1, bodies.SIZE)), np.ones((1, bodies.SETTINGS)), load, 1.0,
                        0.0, 0.0)

    if comm.rank == 0:
        warm()
    comm.Barrier()
    if comm.rank != 0:
        warm()
