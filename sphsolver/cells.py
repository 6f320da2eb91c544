"""Particle cells: the volume each particle owns and the free surface it carries.

The heat operator is a finite-volume balance over particle cells (docs/thermal-solver.md), so
its volumes must tile the body: a lattice particle on a free face owns half a cell, one on an
edge a quarter, one on a corner an eighth. The cells are found per lattice axis by a midpoint
rule: along +-e_d, a particle's cell reaches half way to the nearest particle on that side
(same or other body, any spacing) whose own cell column covers the particle (within half of
that neighbour's spacing of the axis line) and within
1.5 spacings along it; with no such particle the particle sits on a free face on that side and
its cell stops there. This tiles unions of box lattices exactly, including boxes of different
spacing that meet face to face (a coarse face column owns the half gap to the fine body's last
column) and boxes separated by one spacing (treated as in contact).

Units: m, m^dim.
"""
from __future__ import annotations

import numpy as np
from .neighbours import build_neighbour_slots, slot_pairs


def unique_pairs(x: np.ndarray, radius: float) -> tuple[np.ndarray, np.ndarray]:
    """Index arrays (i, j), i < j, of the particle pairs closer than ``radius`` [m] (the numba
    cell-list search of :mod:`sphsolver.neighbours`)."""
    n = x.shape[0]
    if n == 0:
        return np.zeros(0, np.int64), np.zeros(0, np.int64)
    rows, cols, _ = slot_pairs(*build_neighbour_slots(x, radius))
    keep = cols > rows
    return rows[keep], cols[keep].astype(np.int64)


def cell_extents(x: np.ndarray, dx_p: np.ndarray) -> np.ndarray:
    """(N, dim, 2) distances [m] from each particle to its cell's lower and upper face per axis
    (0 where the particle lies on a free face on that side)."""
    x = np.asarray(x, dtype=float)
    n, dim = x.shape
    dx_p = np.asarray(dx_p, dtype=float)
    ext = np.zeros((n, dim, 2))
    if n == 0:
        return ext
    rmax = 1.5 * float(dx_p.max()) * (1 + 1e-9)
    i, j = unique_pairs(x, rmax)
    if i.size == 0:
        return ext
    d = x[j] - x[i]
    spacing = np.maximum(dx_p[i], dx_p[j])
    best = np.full((n, dim, 2), np.inf)
    for a in range(dim):
        along = d[:, a]
        perp2 = np.einsum("ij,ij->i", d, d) - along * along
        near = (np.abs(along) > 1e-9 * spacing) & (np.abs(along) <= 1.5 * spacing * (1 + 1e-9))
        gap = np.abs(along)
        up = along > 0
        # i sees j on its line when j's own cell column covers i (perp <= dx_j / 2), and vice versa
        i_sees = near & (perp2 <= (0.5 * dx_p[j]) ** 2 * (1 + 1e-9))
        j_sees = near & (perp2 <= (0.5 * dx_p[i]) ** 2 * (1 + 1e-9))
        for sees, me, side_up in ((i_sees, i, up), (j_sees, j, ~up)):
            sel_up = sees & side_up
            sel_dn = sees & ~side_up
            np.minimum.at(best[:, a, 1], me[sel_up], gap[sel_up])
            np.minimum.at(best[:, a, 0], me[sel_dn], gap[sel_dn])
    ext = np.where(np.isfinite(best), 0.5 * best, 0.0)
    return ext


def cell_volumes(ext: np.ndarray) -> np.ndarray:
    """V_i = prod_d (lower_d + upper_d) [m^dim]."""
    return np.prod(ext.sum(axis=2), axis=1)


def free_surface_moments(ext: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Free-surface area vector a_i = int n dS [m^(dim-1)] (outward) and the symmetric tensor
    B_i = sym int (x - x_i) (x) n dS [m^dim] over the free faces of each particle's cell.

    A free face on side s of axis d is the cell's cross-section through the particle (the
    particle lies on the face): area A = prod_{a != d} (lower_a + upper_a), centroid offset
    c_a = (upper_a - lower_a)/2 along the other axes (non-zero only at edges and corners).
    """
    n, dim, _ = ext.shape
    area_vec = np.zeros((n, dim))
    B = np.zeros((n, dim, dim))
    width = ext.sum(axis=2)
    for d in range(dim):
        others = [a for a in range(dim) if a != d]
        A = np.prod(width[:, others], axis=1) if others else np.ones(n)
        for side, sign in ((0, -1.0), (1, 1.0)):
            free = ext[:, d, side] == 0.0
            if not free.any():
                continue
            area_vec[free, d] += sign * A[free]
            for a in others:
                c = 0.5 * (ext[free, a, 1] - ext[free, a, 0])
                val = 0.5 * sign * A[free] * c
                B[free, a, d] += val
                B[free, d, a] += val
    return area_vec, B
