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

A part that takes the contact law is compiled, and cached, inside each law's loop
(step.kernels), not on its own: its own cache would list every law's settings type, and numba
cannot read a cache index whose types it cannot import (a law a test or a script registered).
The other parts that run over a range of discs or pairs are cached on their own (compiled
afresh with each loop instead, LLVM inlined them into it, and the standard scene's loop ran
20-30 % slower: 0.28-0.32 s against 0.23-0.24 s, issue 24). The small per-contact helpers are
not: they are compiled with the part that calls them and inlined there.
"""

from __future__ import annotations

from numba import njit

#: a part of the kernel that allocates nothing
part = njit(cache=True, _nrt=False)
#: a small per-contact or per-disc helper: not cached on its own, so that it is compiled with
#: the part that calls it, and LLVM inlines it there (a helper loaded from its own cache is
#: object code, and its every use a call)
helper = njit(_nrt=False)
#: a part that takes the contact law
law_part = njit(_nrt=False)
