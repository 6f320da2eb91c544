"""Cell-list neighbour search (numba), output as fixed-width neighbour slots.

``build_neighbour_slots(x, radius)`` returns ``(nbr, cnt)``: ``nbr[i, :cnt[i]]`` are the
indices j != i with |x_i - x_j| < radius (a per-particle radius array: < (r_i + r_j)/2, the
symmetric pair support of mixed resolutions), in increasing j order; slots past ``cnt[i]`` hold
``i`` itself. Fixed-width slots let the
physics kernels run gather loops (one particle per thread, no atomics), which measured
faster than symmetric pair loops under prange.
"""
from __future__ import annotations

import numpy as np
from numba import njit, prange


@njit(cache=True)
def _cell_coords(x3, lo, inv_cell, ncell):
    n = x3.shape[0]
    cid = np.empty(n, dtype=np.int64)
    for i in range(n):
        c = 0
        stride = 1
        for d in range(3):
            k = int((x3[i, d] - lo[d]) * inv_cell)
            if k < 0:
                k = 0
            if k >= ncell[d]:
                k = ncell[d] - 1
            c += k * stride
            stride *= ncell[d]
        cid[i] = c
    return cid


@njit(cache=True, parallel=True)
def _count_or_fill(x3, radius, lo, inv_cell, ncell, order, cell_start, cell_end, cid,
                   fill, nbr, cnt):
    n = x3.shape[0]
    for i in prange(n):
        # cell coordinates of i
        ci = cid[i]
        kx = ci % ncell[0]
        ky = (ci // ncell[0]) % ncell[1]
        kz = ci // (ncell[0] * ncell[1])
        c = 0
        for dz in range(-1, 2):
            z = kz + dz
            if z < 0 or z >= ncell[2]:
                continue
            for dy in range(-1, 2):
                y = ky + dy
                if y < 0 or y >= ncell[1]:
                    continue
                for dx in range(-1, 2):
                    xx = kx + dx
                    if xx < 0 or xx >= ncell[0]:
                        continue
                    cell = xx + ncell[0] * (y + ncell[1] * z)
                    for s in range(cell_start[cell], cell_end[cell]):
                        j = order[s]
                        if j == i:
                            continue
                        d0 = x3[i, 0] - x3[j, 0]
                        d1 = x3[i, 1] - x3[j, 1]
                        d2 = x3[i, 2] - x3[j, 2]
                        rij = 0.5 * (radius[i] + radius[j])
                        if d0 * d0 + d1 * d1 + d2 * d2 < rij * rij:
                            if fill:
                                nbr[i, c] = j
                            c += 1
        cnt[i] = c
        if fill:
            # insertion sort -> deterministic order (increasing j)
            for a in range(1, c):
                v = nbr[i, a]
                b = a - 1
                while b >= 0 and nbr[i, b] > v:
                    nbr[i, b + 1] = nbr[i, b]
                    b -= 1
                nbr[i, b + 1] = v


def slot_pairs(nbr: np.ndarray, cnt: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The used slots of a neighbour list as pairs: (rows, cols, mask), with rows[k] = i and
    cols[k] = nbr[i, s] for each used slot (i, s), and mask the (N, width) used-slot mask
    (``array[mask]`` lines a per-slot array up with rows and cols). Self slots included."""
    mask = np.arange(nbr.shape[1])[None, :] < cnt[:, None]
    return np.repeat(np.arange(nbr.shape[0]), cnt), nbr[mask], mask


def pair_radius_array(radius, n: int) -> np.ndarray:
    """A scalar radius or support [m] as the per-particle (N,) array the kernels take."""
    r = np.asarray(radius, dtype=np.float64)
    return np.full(n, float(r)) if r.ndim == 0 else np.ascontiguousarray(r)


def build_neighbour_slots(x: np.ndarray, radius) -> tuple[np.ndarray, np.ndarray]:
    """All pairs closer than ``radius`` [m] (scalar, or per particle: closer than the mean of
    the two radii). ``x``: (N, dim) positions, dim 1..3."""
    x = np.ascontiguousarray(x, dtype=np.float64)
    n, dim = x.shape
    rad = pair_radius_array(radius, n)
    x3 = np.zeros((n, 3))
    x3[:, :dim] = x
    if n == 0:
        return np.zeros((0, 0), np.int32), np.zeros(0, np.int32)
    if not np.isfinite(x3).all():
        i = int(np.argmax(~np.isfinite(x3).all(axis=1)))
        raise ValueError(f"neighbour search: position of particle {i} is not finite ({x3[i].tolist()})")
    lo = x3.min(axis=0) - 1e-12
    hi = x3.max(axis=0)
    cell = float(rad.max())
    # cap the cell count for very sparse sets: grow the cell size instead. The count is formed
    # in floating point: a particle thrown far away (a run going unstable) made the int64
    # product wrap negative, which passed the cap and indexed out of bounds (a segfault)
    cap = 8.0 * n + 64.0
    with np.errstate(over="ignore"):
        ncell_f = np.maximum(1.0, np.floor((hi - lo) / cell) + 1.0)
        while float(np.prod(ncell_f)) > cap:
            cell *= max(1.5, (float(np.prod(ncell_f)) / cap) ** (1.0 / 3.0))
            ncell_f = np.maximum(1.0, np.floor((hi - lo) / cell) + 1.0)
    ncell = ncell_f.astype(np.int64)
    cid = _cell_coords(x3, lo, 1.0 / cell, ncell)
    order = np.argsort(cid, kind="stable")
    sorted_c = cid[order]
    ncells = int(ncell.prod())
    cell_start = np.searchsorted(sorted_c, np.arange(ncells), side="left").astype(np.int64)
    cell_end = np.searchsorted(sorted_c, np.arange(ncells), side="right").astype(np.int64)
    cnt = np.zeros(n, dtype=np.int32)
    dummy = np.zeros((1, 1), dtype=np.int32)
    # cells larger than radius still only need the 3^d stencil (cell >= radius)
    _count_or_fill(x3, rad, lo, 1.0 / cell, ncell, order, cell_start, cell_end, cid,
                   False, dummy, cnt)
    width = max(int(cnt.max()), 1)
    # unused slots point at the particle itself: a gather loop over the full width then adds
    # a_ii (T_i - T_i) = 0, so hot loops can run a fixed trip count (vectorisable)
    nbr = np.repeat(np.arange(n, dtype=np.int32)[:, None], width, axis=1)
    _count_or_fill(x3, rad, lo, 1.0 / cell, ncell, order, cell_start, cell_end, cid,
                   True, nbr, cnt)
    return nbr, cnt
