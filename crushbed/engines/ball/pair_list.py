"""What the ball kernel's two Verlet-list builds share (kernel.build_pairs in a box,
cell_kernel.build_pairs_cell in a periodic cell): growing the pair arrays as pairs are found,
and sorting the found pairs with the shear history of those that were already listed.

numba's cache of the kernels is kept in a folder named by every kernel file's contents
(crushbed.cache), so an edit here compiles the kernels anew: nothing to touch or clear.
"""

from __future__ import annotations

import numpy as np
from numba import njit


@njit(cache=True)
def grow(pi, pj, m):
    """The pair arrays with room for twice as many, their first m pairs kept."""
    cap = 2 * pi.shape[0]
    pi2 = np.empty(cap, np.int64)
    pj2 = np.empty(cap, np.int64)
    pi2[:m] = pi[:m]
    pj2[:m] = pj[:m]
    return pi2, pj2


@njit(cache=True)
def sorted_with_history(pi, pj, m, n, old_i, old_j, old_fs, old_n):
    """The m pairs found (i < j), sorted by i * n + j, with the shear spring of each pair that
    was in the old list (also sorted) carried over by a merge: (pi, pj, fs)."""
    key = pi[:m] * n + pj[:m]
    srt = np.argsort(key)
    out_i = pi[:m][srt]
    out_j = pj[:m][srt]
    out_fs = np.zeros(m)
    a = 0
    for b in range(m):
        kb = out_i[b] * n + out_j[b]
        while a < old_n and old_i[a] * n + old_j[a] < kb:
            a += 1
        if a < old_n and old_i[a] * n + old_j[a] == kb:
            out_fs[b] = old_fs[a]
    return out_i, out_j, out_fs
