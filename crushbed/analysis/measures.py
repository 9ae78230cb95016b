"""Measures of a run that the thesis's Chapter 5 reads off its figures by eye (Drlik 1987).

Each function turns what a run records (history, break events, contact records at a cycle) into
a number, so that a finding such as "max-shear breaks happen near the walls" (5.4) or "the
strongest columns bear the brunt of the load" (5.6) can be tested over many packings instead of
being seen in one picture.

- `load_cycle`: first cycle the top-wall force reaches a level (5.3: "significant levels
  (greater than 1.0 x 10^9)").
- `falls`, `force_drops`: the falls of the force/deflection curve, each from a peak to the
  next trough (5.3 "peak-to-peak excursions", 5.7).
- `spikes`: tall narrow peaks, one or two samples above both neighbours (5.8.3, Fig. 5.17),
  and `peak_ratio` / `narrow_peaks` for a force read every cycle (an impact on the wall lasts
  a few cycles, so a history sampled every 100 misses most of them).
- `wall_gaps`, `break_positions`: where discs break, against where the discs are (5.4).
- `strong_network`, `load_persistence`, `half_shares`: the load-bearing columns (5.6).
- `opposedness`: how much a disc's contact forces are concentrated on two opposite sides
  (5.5, "contacts concentrated in two diametrically opposed regions").
- `out_of_balance`: each disc's net contact force against its contact forces (5.8.1).
- `size_distribution`, `fractal_dimension`: fragment sizes (beyond the thesis, SPEC 10).
- `hump_correlation`: whether the force humps of different packings line up (thesis 6.2.2).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import numpy as np

from crushbed.physics.contacts import Contacts


# --------------------------------------------------------------- the force/deflection curve
def load_cycle(cycle: np.ndarray, force: np.ndarray, level: float) -> float:
    """The first sampled cycle at which the force reaches `level` (NaN if it never does)."""
    cycle, force = np.asarray(cycle, float), np.asarray(force, float)
    above = np.flatnonzero(force >= level)
    return float(cycle[above[0]]) if len(above) else float("nan")


def value_at(cycle: np.ndarray, values: np.ndarray, at: float) -> float:
    """The sample at exactly cycle `at` (NaN if the run did not reach it)."""
    cycle = np.asarray(cycle, float)
    k = int(np.searchsorted(cycle, at))
    return float(values[k]) if k < len(cycle) and cycle[k] == at else float("nan")


def falls(force: np.ndarray, floor: float = 0.0) -> list[tuple[int, int]]:
    """Every fall of the curve as (peak index, trough index), for peaks at or above `floor`
    (and above 0). A fall is a maximal run of decreasing samples; flat samples continue it."""
    f = np.asarray(force, float)
    out = []
    k = 0
    n = len(f)
    while k < n - 1:
        if f[k + 1] < f[k]:
            j = k + 1
            while j < n - 1 and f[j + 1] <= f[j]:
                j += 1
            if f[k] >= floor and f[k] > 0:
                out.append((k, j))
            k = j
        else:
            k += 1
    return out


def force_drops(force: np.ndarray, floor: float = 0.0) -> np.ndarray:
    """Relative size of every fall of the curve (`falls`), from a local peak to the trough that
    follows it, as 1 - trough / peak, for peaks at or above `floor` (thesis 5.3 and 5.7:
    "every time the force starts to build up, breakage occurs causing the force to drop")."""
    f = np.asarray(force, float)
    return np.array([1.0 - f[j] / f[i] for i, j in falls(f, floor)])


def spikes(force: np.ndarray, ratio: float = 2.0, width: int = 2) -> int:
    """Tall narrow peaks (thesis 5.8.3, Fig. 5.17: without the cap "a series of high, narrow,
    off-scale peaks"): runs of at most `width` samples each more than `ratio` times both the
    sample before the run and the sample after it."""
    f = np.asarray(force, float)
    count = 0
    n = len(f)
    k = 1
    while k < n - 1:
        found = False
        for w in range(1, width + 1):
            if k + w >= n:
                break
            run = f[k:k + w]
            base = max(f[k - 1], f[k + w])
            if base > 0 and np.all(run > ratio * base):
                count += 1
                k += w
                found = True
                break
        if not found:
            k += 1
    return count


def _running_mean(v: np.ndarray, window: int) -> np.ndarray:
    if window <= 1:
        return v
    kernel = np.ones(window) / window
    pad = np.pad(v, (window // 2, window - 1 - window // 2), mode="edge")
    return np.convolve(pad, kernel, mode="valid")


def peak_ratio(force: np.ndarray, half: int = 50) -> np.ndarray:
    """Each sample over the median of the samples within `half` either side (itself left out;
    fewer at the ends). A flat or slowly varying curve gives ~1 everywhere; a peak narrower
    than `half` samples stands out by its height over the curve around it."""
    f = np.asarray(force, float)
    if len(f) < 2:
        return np.full(len(f), np.nan)
    pad = np.concatenate([np.full(half, np.nan), f, np.full(half, np.nan)])
    win = np.lib.stride_tricks.sliding_window_view(pad, 2 * half + 1).copy()
    win[:, half] = np.nan
    med = np.nanmedian(win, axis=1)
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.where(med > 0, f / med, np.nan)


def narrow_peaks(force: np.ndarray, half: int = 50, ratio: float = 2.0,
                 where: np.ndarray | None = None) -> int:
    """Number of separate runs of samples more than `ratio` times their neighbourhood's median
    (`peak_ratio`): the "high, narrow" peaks of thesis Fig. 5.17. `where` (bool, one per
    sample) limits the count to part of the curve; the medians still use every sample."""
    high = np.nan_to_num(peak_ratio(force, half)) > ratio
    if where is not None:
        high &= np.asarray(where, bool)
    return int(np.sum(high[1:] & ~high[:-1]) + (1 if len(high) and high[0] else 0))


def hump_correlation(curves: Sequence[np.ndarray], window: int = 20, smooth: int = 1
                     ) -> np.ndarray:
    """Pairwise correlation of the humps of several force curves sampled on one grid (thesis
    6.2.2: do the humps repeat when only the packing changes?).

    Each curve is taken as log10 force, smoothed over `smooth` samples (to drop what is
    shorter than a hump, e.g. the saw-tooth of breakage checks that every run shares because
    the checks fall on the same cycles), minus its running mean over `window` samples (to drop
    the common rise); returns the correlation coefficient of every pair (i < j). Values near 1
    would mean the humps come at the same displacements in every packing."""
    fl = []
    for c in curves:
        lc = _running_mean(np.log10(np.maximum(np.asarray(c, float), 1.0)), smooth)
        fl.append(lc - _running_mean(lc, window))
    out = []
    for i in range(len(fl)):
        for j in range(i + 1, len(fl)):
            a, b = fl[i], fl[j]
            if a.std() == 0 or b.std() == 0:
                out.append(np.nan)
            else:
                out.append(float(np.corrcoef(a, b)[0, 1]))
    return np.array(out)


# --------------------------------------------------------------- where discs break
def wall_gaps(x: np.ndarray, r: np.ndarray, walls: Sequence[tuple[np.ndarray, np.ndarray]]
              ) -> np.ndarray:
    """Gap between each disc's rim and the nearest wall segment, in units of its radius (0 or
    less: the disc touches the wall). `walls` as end points, e.g. engine.wall_segments()."""
    x = np.asarray(x, float).reshape(-1, 2)
    r = np.asarray(r, float).reshape(-1)
    best = np.full(len(r), np.inf)
    for p0, p1 in walls:
        p0, p1 = np.asarray(p0, float), np.asarray(p1, float)
        d = p1 - p0
        t = np.clip(((x - p0) @ d) / (d @ d), 0.0, 1.0)
        dist = np.linalg.norm(x - (p0 + t[:, None] * d), axis=1)
        best = np.minimum(best, dist)
    return (best - r) / r


#: A disc whose rim is within this fraction of its radius of a wall counts as at the wall.
AT_WALL = 0.1


def break_positions(events: Sequence[Mapping], history: Mapping[str, np.ndarray],
                    walls: Sequence[tuple[np.ndarray, np.ndarray]], top: int) -> np.ndarray:
    """Wall gap (see `wall_gaps`) of each broken disc at its break, with the top wall where it
    was at that cycle (from the history's `top_wall_y`)."""
    out = []
    for e in events:
        segs = [(np.array(a, float), np.array(b, float)) for a, b in walls]
        y = float(np.interp(e["cycle"], history["cycle"], history["top_wall_y"]))
        a, b = segs[top]
        shift = y - 0.5 * (a[1] + b[1])
        segs[top] = (a + [0.0, shift], b + [0.0, shift])
        out.append(wall_gaps(np.array([[e["x"], e["y"]]]), np.array([e["r"]]), segs)[0])
    return np.array(out)


# --------------------------------------------------------------- load-bearing columns
def strong_network(contacts: Contacts) -> dict:
    """The strong force network (thesis 5.6: "certain discrete load-bearing columns ... bear
    the brunt of the load"; Radjai et al. 1998 name the contacts above the mean normal force
    the strong network).

    Returns, over the physical contacts carrying a compressive force: `n_contacts`,
    `strong_fraction` (share of contacts above the mean force), `strong_share` (share of the
    total normal force they carry), `top10_share` (share carried by the strongest 10 % of
    contacts) and `idle_discs` (share of discs none of whose contacts reaches 10 % of the
    largest force: the "relatively unstressed" discs outside the columns)."""
    keep = contacts.unique() & (contacts.fn > 0)
    fn = contacts.fn[keep]
    nan = float("nan")
    if len(fn) == 0:
        return {"n_contacts": 0, "strong_fraction": nan, "strong_share": nan,
                "top10_share": nan, "idle_discs": nan}
    strong = fn > fn.mean()
    top = np.sort(fn)[::-1][: max(1, int(round(0.1 * len(fn))))]
    per_disc = np.zeros(contacts.n_discs)
    np.maximum.at(per_disc, contacts.disc, np.where(contacts.fn > 0, contacts.fn, 0.0))
    return {
        "n_contacts": int(len(fn)),
        "strong_fraction": float(strong.mean()),
        "strong_share": float(fn[strong].sum() / fn.sum()),
        "top10_share": float(top.sum() / fn.sum()),
        "idle_discs": float(np.mean(per_disc < 0.1 * fn.max())),
    }


def disc_loads(contacts: Contacts) -> np.ndarray:
    """Sum of the compressive normal forces on each disc, shape (N,)."""
    return np.bincount(contacts.disc, weights=np.maximum(contacts.fn, 0.0),
                       minlength=contacts.n_discs)


def load_persistence(ids_a: np.ndarray, load_a: np.ndarray, ids_b: np.ndarray,
                     load_b: np.ndarray) -> dict:
    """How much of the load structure survives between two moments (thesis 5.6: "the shift or
    fracture of a single disc can cause the entire load-bearing structure to radically
    rearrange itself"). Discs are matched by id; a disc that broke in between is gone.

    Returns `kept` (share of the first moment's most loaded tenth of discs still in the most
    loaded tenth at the second, counting broken ones as lost) and `correlation` (of the two
    loads over the discs present at both)."""
    ids_a, ids_b = np.asarray(ids_a), np.asarray(ids_b)
    k_a = max(1, int(round(0.1 * len(ids_a))))
    k_b = max(1, int(round(0.1 * len(ids_b))))
    top_a = set(ids_a[np.argsort(load_a)[::-1][:k_a]].tolist())
    top_b = set(ids_b[np.argsort(load_b)[::-1][:k_b]].tolist())
    common, ia, ib = np.intersect1d(ids_a, ids_b, return_indices=True)
    la, lb = np.asarray(load_a)[ia], np.asarray(load_b)[ib]
    corr = (float(np.corrcoef(la, lb)[0, 1])
            if len(common) > 2 and la.std() > 0 and lb.std() > 0 else float("nan"))
    return {"kept": len(top_a & top_b) / len(top_a), "correlation": corr}


def half_shares(x: np.ndarray, contacts: Contacts, x_mid: float) -> tuple[float, float]:
    """Share of the total contact normal force carried by discs left and right of `x_mid`
    (thesis 5.6: "in the course of 500 cycles the entire load structure in the left half of
    the bed virtually disappears")."""
    load = disc_loads(contacts)
    total = load.sum()
    if total <= 0:
        return float("nan"), float("nan")
    left = float(load[np.asarray(x)[:, 0] < x_mid].sum() / total)
    return left, 1.0 - left


# --------------------------------------------------------------- one disc's contacts
def opposedness(contacts: Contacts) -> np.ndarray:
    """For each disc, how much its contact normal forces act along one line: with
    F = sum Fn n (x) n over its contacts (n the unit vector to the contact), the anisotropy
    (l1 - l2) / (l1 + l2) of F's eigenvalues: 1 for two diametrically opposed contacts (or
    one line of them), 0 for forces spread evenly around the rim (thesis 5.5: disc C's
    "contacts ... concentrated in two diametrically opposed regions"). NaN for a disc with no
    compressive contact."""
    fn = np.maximum(contacts.fn, 0.0)
    b = np.radians(contacts.beta)
    c, s = np.cos(b), np.sin(b)
    n = contacts.n_discs
    fxx = np.bincount(contacts.disc, fn * c * c, minlength=n)
    fyy = np.bincount(contacts.disc, fn * s * s, minlength=n)
    fxy = np.bincount(contacts.disc, fn * c * s, minlength=n)
    tr = fxx + fyy
    diff = np.sqrt((fxx - fyy) ** 2 + 4 * fxy ** 2)
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.where(tr > 0, diff / tr, np.nan)


def net_contact_force(contacts: Contacts) -> np.ndarray:
    """Each disc's out-of-balance force: |sum of its contact forces|, shape (N,)."""
    f = contacts.force_on_disc()
    n = contacts.n_discs
    net = np.stack([np.bincount(contacts.disc, f[:, 0], minlength=n),
                    np.bincount(contacts.disc, f[:, 1], minlength=n)], axis=1)
    return np.linalg.norm(net, axis=1)


def out_of_balance(contacts: Contacts) -> np.ndarray:
    """Each disc's net contact force over the mean magnitude of its contact forces (thesis
    5.8.1: contact forces 1e7-1e8 against out-of-balance forces 1e5-1e6, "fairly close to
    equilibrium"). NaN for discs without contacts."""
    f = contacts.force_on_disc()
    n = contacts.n_discs
    mag = np.bincount(contacts.disc, np.linalg.norm(f, axis=1), minlength=n)
    count = np.bincount(contacts.disc, minlength=n)
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.where(count > 0, net_contact_force(contacts) / (mag / count), np.nan)


# --------------------------------------------------------------- fragment sizes
def size_distribution(r: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Cumulative area fraction of the discs finer than each size: (diameters sorted
    ascending, area fraction at or below each), the 2-D analogue of a sieve curve."""
    d = np.sort(2.0 * np.asarray(r, float))
    a = d ** 2
    return d, np.cumsum(a) / a.sum()


def fractal_dimension(r: np.ndarray, min_count: int = 3) -> float:
    """The slope D of log N(diameter >= d) against log d over the distinct sizes present
    (Turcotte 1986: N ~ d^-D for fragmentation). Over a whole bed the few original sizes
    dominate the fit (the standard unbroken bed gives D near 4), so fit fragments only to
    read a fragmentation. NaN when fewer than `min_count` distinct sizes."""
    d = np.round(2.0 * np.asarray(r, float), 6)
    sizes = np.unique(d)
    if len(sizes) < min_count:
        return float("nan")
    counts = np.array([(d >= s).sum() for s in sizes])
    slope = np.polyfit(np.log(sizes), np.log(counts), 1)[0]
    return float(-slope)
