"""The registered contact laws in the ball kernel (crushbed.physics.contact_laws).

The kernel calls `contact`, `stored` and `normal_stiffness` with the law's settings as their
first argument; numba compiles each call from the kernel functions of the law whose settings
type that is (ContactLaw.settings), so one loop serves every law and each law's loop is
compiled, and cached, on its first use. Outside compiled code these stubs are not callable.
"""

from __future__ import annotations

from numba.extending import overload

from crushbed.physics import contact_laws


def contact(law, pa, a, pb, b, d, reff, vn, vt, mstar, fs_old, fn_old, h):
    """-> (fn, fs, fn_total, fs_total, c_n, c_s, slip_loss): see linear_law.Kernel.contact."""
    raise TypeError("law.contact runs in compiled code only")


def stored(law, pa, a, pb, b, fn, fs, d, reff, vt, h):
    """The energy in a contact's springs: see linear_law.Kernel.stored."""
    raise TypeError("law.stored runs in compiled code only")


def normal_stiffness(law, pa, a, pb, b, d, reff):
    """d fn / d d of a contact: see linear_law.Kernel.normal_stiffness."""
    raise TypeError("law.normal_stiffness runs in compiled code only")


def _kernel(settings_type):
    """The kernel functions of the law whose settings have numba type `settings_type`."""
    found = contact_laws.law_of(getattr(settings_type, "instance_class", None))
    return None if found is None else found.kernel


@overload(contact, jit_options={"_nrt": False})
def _contact(law, pa, a, pb, b, d, reff, vn, vt, mstar, fs_old, fn_old, h):
    kernel = _kernel(law)
    return None if kernel is None else kernel.contact


@overload(stored, jit_options={"_nrt": False})
def _stored(law, pa, a, pb, b, fn, fs, d, reff, vt, h):
    kernel = _kernel(law)
    return None if kernel is None else kernel.stored


@overload(normal_stiffness, jit_options={"_nrt": False})
def _normal_stiffness(law, pa, a, pb, b, d, reff):
    kernel = _kernel(law)
    return None if kernel is None else kernel.normal_stiffness
