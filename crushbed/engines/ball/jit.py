"""How the ball kernel's parts are compiled (numba), in one place.

No part is inlined by numba (inline="always"): LLVM inlines the small ones, and numba's own
inliner, which re-types each inlined body at each call, mis-compiled the kernel (a law's
contact function inlined twice into one loop lost a loop of its caller, with a warning from
numba's SSA check).

The parts that allocate nothing are compiled without numba's reference counting (NRT): it
increments and decrements, atomically, the count of every array a function touches, at entry
and exit, and in a per-contact helper that costs 50-100 times the helper's arithmetic (measured
for issue 24: a disc-wall test took 70 ns with it, 1.1 ns without). The arrays they touch are
their caller's, alive for the call. What allocates (the loop itself, the Verlet list's builds)
keeps it.

The parts are not cached on their own: they are compiled, and cached, inside the loops that
use them (step.kernels). numba links a part's LLVM code into its caller and inlines it there
only when the part was compiled in the same process; a part loaded from its own cache is
object code, called (measured for issue 24: a dense bed of 30,000 discs stepped 2.4 times
slower on one thread when the loop was compiled against cached parts). And a part that takes
the contact law could not have a cache of its own anyway: it would list every law's settings
type, and numba cannot read a cache index whose types it cannot import (a law a test or a
script registered).
"""

from __future__ import annotations

from numba import njit

#: a part of the kernel that allocates nothing
part = njit(_nrt=False)
#: a part that takes the contact law
law_part = njit(_nrt=False)
