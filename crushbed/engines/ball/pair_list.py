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
    for k in range(m):  # not pi2[:m] = pi[:m]: its shape checks cost seconds of compile
        pi2[k] = pi[k]
        pj2[k] = pj[k]
    return pi2, pj2


@njit(cache=True)
def sorted_with_history(pi, pj, m, n, old_i, old_j, old_fs, old_n):
    """The m pairs found (i < j), sorted by i * n + j, with the shear spring of each pair that
    was in the old list (also sorted) carried over by a merge: (pi, pj, fs)."""
    key = np.empty(m, np.int64)
    for k in range(m):
        key[k] = pi[k] * n + pj[k]
    srt = _argsort_unique(key)
    out_i = np.empty(m, np.int64)
    out_j = np.empty(m, np.int64)
    for k in range(m):
        out_i[k] = pi[srt[k]]
        out_j[k] = pj[srt[k]]
    out_fs = np.zeros(m)
    a = 0
    for b in range(m):
        kb = out_i[b] * n + out_j[b]
        while a < old_n and old_i[a] * n + old_j[a] < kb:
            a += 1
        if a < old_n and old_i[a] * n + old_j[a] == kb:
            out_fs[b] = old_fs[a]
    return out_i, out_j, out_fs


@njit(cache=True)
def _argsort_unique(key):
    """The order that sorts `key` (its values all different, so any sort gives this one): a
    bottom-up merge sort, which numba compiles in a fraction of the time np.argsort's two
    quicksorts take."""
    m = key.shape[0]
    idx = np.arange(m)
    tmp = np.empty(m, np.int64)
    width = 1
    while width < m:
        for lo in range(0, m, 2 * width):
            mid = min(lo + width, m)
            hi = min(lo + 2 * width, m)
            a, b, k = lo, mid, lo
            while a < mid and b < hi:
                if key[idx[a]] <= key[idx[b]]:
                    tmp[k] = idx[a]
                    a += 1
                else:
                    tmp[k] = idx[b]
                    b += 1
                k += 1
            while a < mid:
                tmp[k] = idx[a]
                a += 1
                k += 1
            while b < hi:
                tmp[k] = idx[b]
                b += 1
                k += 1
        idx, tmp = tmp, idx
        width *= 2
    return idx


@njit(cache=True)
def by_cell(cid, ncells):
    """The discs grouped by grid cell: (order, start), the discs of cell c being
    order[start[c]:start[c + 1]], each cell's in increasing index (a counting sort: the pair
    lists come out sorted whatever the order within a cell, and it compiles in a fraction of
    np.argsort's time)."""
    n = cid.shape[0]
    start = np.zeros(ncells + 1, np.int64)
    for i in range(n):
        start[cid[i] + 1] += 1
    for c in range(ncells):
        start[c + 1] += start[c]
    fill = np.empty(ncells, np.int64)
    for c in range(ncells):
        fill[c] = start[c]
    order = np.empty(n, np.int64)
    for i in range(n):
        order[fill[cid[i]]] = i
        fill[cid[i]] += 1
    return order, start
