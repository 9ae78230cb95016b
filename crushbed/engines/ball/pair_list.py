"""The ball kernel's Verlet list: its build in a box (`build_pairs`; cell_kernel.build_pairs_cell
builds it in a periodic cell) and what the two builds share (growing the pair arrays as pairs are
found, sorting the found pairs with the shear history of those that were already listed), and
`pair_index`, where each disc's pairs are in the list, for the per-disc sums.

numba's cache of the kernels is kept in a folder named by every kernel file's contents
(crushbed.cache), so an edit here compiles the kernels anew: nothing to touch or clear.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from crushbed.engines.ball import jit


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
    return out_i, out_j, carried(out_i, out_j, n, old_i, old_j, old_fs, old_n)


@njit(cache=True)
def carried(pi, pj, n, old_i, old_j, old_v, old_n):
    """Per pair of the sorted list (pi, pj), its value in the old sorted list's old_v (its
    first old_n pairs), 0 for a pair that is new: a merge of the two lists."""
    out = np.zeros(pi.shape[0])
    a = 0
    for b in range(pi.shape[0]):
        kb = pi[b] * n + pj[b]
        while a < old_n and old_i[a] * n + old_j[a] < kb:
            a += 1
        if a < old_n and old_i[a] * n + old_j[a] == kb:
            out[b] = old_v[a]
    return out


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


@njit(cache=True)
def build_pairs(x, r, skin, old_i, old_j, old_fs, old_n):
    """Verlet list: all pairs closer than r_i + r_j + skin, from a uniform cell grid (O(N)).

    Returns new (pi, pj, fs) sorted by key i * N + j, with the shear history of pairs that were
    already in the old list (also sorted) carried over by a merge.
    """
    n = x.shape[0]
    rmax = 0.0
    xmin = x[0, 0]
    ymin = x[0, 1]
    xmax = xmin
    ymax = ymin
    for i in range(n):
        rmax = max(rmax, r[i])
        xmin = min(xmin, x[i, 0])
        xmax = max(xmax, x[i, 0])
        ymin = min(ymin, x[i, 1])
        ymax = max(ymax, x[i, 1])
    cell = 2.0 * rmax + skin
    # A disc flung far away must not blow the grid up: keep it to about 16 cells a disc
    # (the run's detectors then stop the run for the escape).
    cell = max(cell, math.sqrt((xmax - xmin) * (ymax - ymin) / (16.0 * n + 16.0)))
    nx = int((xmax - xmin) / cell) + 1
    ny = int((ymax - ymin) / cell) + 1
    cx = np.empty(n, np.int64)
    cy = np.empty(n, np.int64)
    cid = np.empty(n, np.int64)
    for i in range(n):
        cx[i] = int((x[i, 0] - xmin) / cell)
        cy[i] = int((x[i, 1] - ymin) / cell)
        cid[i] = cx[i] * ny + cy[i]
    order, start = by_cell(cid, nx * ny)
    cap = 8 * n + 16
    pi = np.empty(cap, np.int64)
    pj = np.empty(cap, np.int64)
    m = 0
    for i in range(n):
        for ax in range(max(cx[i] - 1, 0), min(cx[i] + 2, nx)):
            for ay in range(max(cy[i] - 1, 0), min(cy[i] + 2, ny)):
                c = ax * ny + ay
                for q in range(start[c], start[c + 1]):
                    j = order[q]
                    if j <= i:
                        continue
                    dx = x[j, 0] - x[i, 0]
                    dy = x[j, 1] - x[i, 1]
                    cut = r[i] + r[j] + skin
                    if dx * dx + dy * dy < cut * cut:
                        if m == cap:
                            pi, pj = grow(pi, pj, m)
                            cap = pi.shape[0]
                        pi[m] = i
                        pj[m] = j
                        m += 1
    return sorted_with_history(pi, pj, m, n, old_i, old_j, old_fs, old_n)


@njit(cache=True)
def pair_index(pi, pj, n):
    """Where each disc's pairs are in the sorted list (pi, pj), for the per-disc sums: its pairs
    as the second disc j (`jlist[jstart[d]:jstart[d + 1]]`, in list order) and as the first
    disc i (the run `istart[d]:istart[d + 1]`: the list is sorted by i). Summing a disc's
    forces over the first and then the second in that order adds them in the list's order,
    as one sweep over the pairs would (the list is sorted by i * N + j, and every pair (i, d)
    with i < d comes before every pair (d, j))."""
    npair = pi.shape[0]
    jstart = np.zeros(n + 1, np.int64)
    istart = np.zeros(n + 1, np.int64)
    for p in range(npair):
        jstart[pj[p] + 1] += 1
        istart[pi[p] + 1] += 1
    for d in range(n):
        jstart[d + 1] += jstart[d]
        istart[d + 1] += istart[d]
    fill = jstart[:n].copy()
    jlist = np.empty(npair, np.int64)
    for p in range(npair):
        d = pj[p]
        jlist[fill[d]] = p
        fill[d] += 1
    return jstart, jlist, istart


# element by element, not dst[:] = src: numba's slice assignment compiles its shape checks
# and their error messages (string formatting), seconds of a first run's compile
@jit.part
def copy2(src, dst):
    for i in range(src.shape[0]):
        for k in range(src.shape[1]):
            dst[i, k] = src[i, k]


@jit.part
def copy1(src, dst):
    for i in range(src.shape[0]):
        dst[i] = src[i]
