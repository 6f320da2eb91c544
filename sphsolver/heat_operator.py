"""One builder for the SPH conduction operator (thermal and coupled drivers alike).

Schemes (``numerics.laplacian``):

- ``conservative`` (default): symmetric pair conductances made finite-volume consistent for
  linear and quadratic fields on every free particle (free faces, edges, corners, material
  interfaces, mixed spacings), on particle cells that tile the bodies
  (:mod:`sphsolver.cells`). Energy is conserved to round-off; see docs/thermal-solver.md.
- ``corrected``: the earlier per-particle tensor correction (accurate, *not* conservative
  where neighbourhoods are incomplete); kept for comparison.
- ``paper``: the plain Cleary-Monaghan sum of the paper on uniform lattice volumes (= LAMMPS
  ``sph/heatconduction``); conservative, biased at h/dx = 1.8 and at free faces.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .cells import free_surface_moments
from .kernels.heat import (assemble_conduction_coefficients, conduction_pair_factors,
                           consistent_pair_weights, laplacian_correction, moment_residual, moment_size,
                           multiplier_diagonal_blocks, multiplier_matvec, symmetric_base_weights)
from .neighbours import build_neighbour_slots

SCHEMES = ("conservative", "corrected", "paper")

#: Tikhonov damping of the multiplier system (relative to its unit Jacobi-scaled diagonal):
#: measured on the layered bars (tests/sph/test_conservation.py), 1e-2 keeps irregular
#: (mixed-spacing) neighbourhoods from driving weights negative while the conditions that can be
#: met converge over the passes
DAMPING = 1e-2
#: a weight that would fall below this fraction of its previous value is held there (positivity)
POSITIVITY_FLOOR = 0.05
#: entropic (multiplicative, positive by construction) Newton passes, per dimension: used where
#: the least-change solution needs negative weights, i.e. at the edges and corners of 3D boxes
#: (measured on benchmarks/scenes/box3d_thin.yaml: the proximal passes clip 192 weights and stop
#: at 3.6e-2; the conditions are met with positive weights, see docs/thermal-solver.md)
ENTROPIC_PASSES = {1: 0, 2: 0, 3: 14}
#: Levenberg damping of the entropic passes: starts at ENTROPIC_DAMPING, x ENTROPIC_DECAY per pass
ENTROPIC_DAMPING = 1e-2
ENTROPIC_DECAY = 0.5
ENTROPIC_DAMPING_MIN = 1e-4
#: inexact Newton: CG tolerance of each entropic pass
ENTROPIC_RTOL = 3e-3
#: largest change of log(weight) in one entropic pass (step length control)
ENTROPIC_STEP = 1.0
#: the entropic passes stop when the relative residual (as reported) is below this
ENTROPIC_TARGET = 2e-3
#: passes of the proximal least-change solve
PROXIMAL_PASSES = 8
#: a free particle joins the solve when a moment condition misses by more than this (relative)
ACTIVE_TOL = 1e-6
#: the passes stop when every condition is met to this (relative)
CONVERGED_TOL = 1e-13
#: neighbour rings added around those particles
ACTIVE_RINGS = 4
#: largest multiplier matrix (non-zeros) factorised directly, per dimension (else matrix-free CG)
LU_MAX_NNZ = {1: 10**8, 2: 4 * 10**7, 3: 2 * 10**6}


@dataclass
class HeatPairs:
    nbr: np.ndarray            # (N, K) neighbour slots (padded with i)
    cnt: np.ndarray            # (N,)
    a: np.ndarray              # (N, K) rate coefficients [1/s]: dT_i/dt = sum_k a_ik (T_j - T_i)
    heat_capacity: np.ndarray  # (N,) m_i c_i [J/K] (per unit depth in 2D, per unit area in 1D)
    volume: np.ndarray         # (N,) cell volumes the operator balances [m^dim]
    held_rows: np.ndarray      # (P, 2) (i, slot) of free particles' pairs with a held neighbour
    fallbacks: int             # corrected: isotropic fallbacks; conservative: clipped weights
    consistency_residual: float  # conservative: max relative moment residual after the solve
    solver_iterations: int


def _held_rows(nbr, cnt, fixed) -> np.ndarray:
    n, width = nbr.shape
    slots = np.arange(width)[None, :] < cnt[:, None]
    held_nb = fixed[nbr] & slots & ~fixed[:, None] & (nbr != np.arange(n)[:, None])
    i, k = np.nonzero(held_nb)
    return np.stack([i, k], axis=1).astype(np.int64) if i.size else np.zeros((0, 2), np.int64)


def _voigt_targets(vol, area_vec, B, dim) -> np.ndarray:
    """Per-particle targets in the moment_vector layout: Voigt_sqrt2(V I - B), then -a."""
    n = vol.shape[0]
    m = moment_size(dim)
    t = np.zeros((n, m))
    S = -B.copy()
    for d in range(dim):
        S[:, d, d] += vol
    if dim == 1:
        t[:, 0] = S[:, 0, 0]
    elif dim == 2:
        t[:, 0], t[:, 1], t[:, 2] = S[:, 0, 0], S[:, 1, 1], np.sqrt(2.0) * S[:, 0, 1]
    else:
        t[:, 0], t[:, 1], t[:, 2] = S[:, 0, 0], S[:, 1, 1], S[:, 2, 2]
        t[:, 3], t[:, 4], t[:, 5] = np.sqrt(2.0) * S[:, 0, 1], np.sqrt(2.0) * S[:, 0, 2], np.sqrt(2.0) * S[:, 1, 2]
    t[:, m - dim:] = -area_vec
    return t


def consistent_weights(x, nbr, cnt, vol, ext, h_p, fixed, dim, *, rtol: float = 1e-10, maxiter: int = 2000):
    """Symmetric geometric weights omega_ij [m^(dim-2)] satisfying the cell-balance moment
    conditions (see kernels.heat) on every free particle. Returns (omega, residual, iterations,
    clipped)."""
    x = np.ascontiguousarray(x[:, :dim], dtype=float)
    n = x.shape[0]
    m = moment_size(dim)
    free = ~np.asarray(fixed, dtype=bool)
    w0 = symmetric_base_weights(x, nbr, cnt, vol, h_p, dim)
    area_vec, B = free_surface_moments(ext)
    target = _voigt_targets(vol, area_vec, B, dim)
    # proximal iterations: each solves the damped least-change problem around the previous
    # weights; conditions the pairs can meet converge geometrically (by ~DAMPING per pass),
    # conditions they cannot meet (irregular neighbourhoods) move a bounded step per pass
    slots = np.arange(nbr.shape[1])[None, :] < cnt[:, None]
    real = slots & (nbr != np.arange(n)[:, None])
    # isotropic pre-scaling: each pair scaled by the mean of its particles' trace ratios; on a
    # regular interior lattice this alone meets every condition, so the least-change solve only
    # has to act in bands around faces, held particles, interfaces and spacing changes
    nt = m - dim
    r2 = np.zeros_like(w0)
    for d_ in range(dim):
        off = x[nbr, d_] - x[:, d_][:, None]
        r2 += off * off
    have = 0.5 * np.sum(np.where(real, w0 * r2, 0.0), axis=1)
    want = dim * vol - np.trace(B, axis1=1, axis2=2)
    s_iso = np.where(free & (have > 0), want / np.where(have > 0, have, 1.0), 1.0)
    w = w0 * 0.5 * (s_iso[:, None] + s_iso[nbr])
    w = np.where(real, w, 0.0)
    clipped = 0
    solver = None
    active = np.zeros(n, dtype=bool)
    scale = np.maximum(np.abs(target).max(axis=1), 1e-300)
    base = w.copy()
    # entropic passes on single-spacing scenes; at a spacing change the conditions cannot be met
    # (least squares) and the entropic passes overshoot them (3D 2:1 layered bar: flux 1.6 % above
    # the series value, against < 1 % with the proximal passes), so mixed spacings keep those
    hp_ = np.asarray(h_p, dtype=float)
    mixed = bool(np.any(real & ~np.isclose(hp_[nbr], hp_[:, None], rtol=1e-9, atol=0.0)))
    entropic = ENTROPIC_PASSES[dim] if not mixed else 0
    for _ in range(0 if entropic else PROXIMAL_PASSES):
        rhs = moment_residual(x, nbr, cnt, w, target, free, dim)
        miss = np.abs(rhs).max(axis=1) / scale
        if not free.any() or miss[free].max() <= CONVERGED_TOL:
            break
        off = free & (miss > ACTIVE_TOL)
        if solver is None:   # one band, fixed: growing it every pass spreads the solve over the body
            grow = active | off
            for _ring in range(ACTIVE_RINGS):
                grow = grow | np.any(grow[nbr] & real, axis=1)
            active = grow & free
            solver = _MultiplierSolver(x, nbr, cnt, base, active, dim, m, rtol, maxiter,
                                       iterations=solver.iterations if solver is not None else 0)
        z = solver.solve(np.where(active[:, None], rhs, 0.0))
        w_new = w + (consistent_pair_weights(x, nbr, cnt, base, z, dim) - base)
        bad = real & (w_new <= POSITIVITY_FLOOR * w)
        clipped = int(np.count_nonzero(bad))
        # keep symmetry (both slots of a pair go the same way) and positivity (maximum principle)
        w = np.where(bad, POSITIVITY_FLOOR * w, w_new)
    its = solver.iterations if solver is not None else 0
    if entropic and free.any():
        # multiplicative updates w <- w exp(g_ij(z)) (the Newton step of the relative-entropy
        # projection onto the conditions): symmetric (g_ij = g_ji) and positive by construction
        ones = np.where(real, 1.0, 0.0)
        if not active.any():   # the same band as the proximal passes
            r0 = moment_residual(x, nbr, cnt, w, target, free, dim)
            grow = free & (np.abs(r0).max(axis=1) / scale > ACTIVE_TOL)
            for _ring in range(ACTIVE_RINGS):
                grow = grow | np.any(grow[nbr] & real, axis=1)
            active = grow & free
        for k_ in range(entropic):
            rhs = moment_residual(x, nbr, cnt, w, target, free, dim)
            if _relative_residual(rhs, vol, free, dim) <= ENTROPIC_TARGET:
                break
            sol = _MultiplierSolver(x, nbr, cnt, w, active, dim, m, ENTROPIC_RTOL, maxiter, iterations=its, direct=False,
                                    damping=max(ENTROPIC_DAMPING * ENTROPIC_DECAY ** k_, ENTROPIC_DAMPING_MIN))
            z = sol.solve(np.where(active[:, None], rhs, 0.0))
            its = sol.iterations
            g = np.where(real, consistent_pair_weights(x, nbr, cnt, ones, z, dim) - 1.0, 0.0)
            gmax = np.abs(g).max()
            step = 1.0 if gmax <= ENTROPIC_STEP else ENTROPIC_STEP / gmax
            w = w * np.exp(step * g)
    resid = _relative_residual(moment_residual(x, nbr, cnt, w, target, free, dim), vol, free, dim)
    return w, resid, its, clipped


def _relative_residual(res, vol, free, dim) -> float:
    """Max relative moment residual over the free particles, relative to the size of each
    particle's target moments (V for the second, V^((dim-1)/dim) for the first)."""
    nt = res.shape[1] - dim
    sec = np.abs(res[:, :nt]).max(axis=1) / np.maximum(vol, 1e-300)
    first_scale = np.maximum(vol ** ((dim - 1) / dim), 1e-300)
    fst = np.abs(res[:, nt:]).max(axis=1) / first_scale
    return float(max(sec[free].max(initial=0.0), fst[free].max(initial=0.0)))


def _moment_matrix(x, nbr, cnt, w0, free, dim, m):
    """The multiplier system J D J^T as a sparse matrix over the free particles' unknowns."""
    import scipy.sparse as sp
    n, width = nbr.shape
    rows_i = np.repeat(np.arange(n), width)
    cols_j = nbr.ravel()
    wv = w0.ravel()
    keep = (wv != 0.0) & free[rows_i] & (cols_j != rows_i)
    i, j, wv = rows_i[keep], cols_j[keep], wv[keep]
    d = x[j] - x[i]
    Q = np.zeros((i.size, m))
    nt = m - dim
    if dim == 1:
        Q[:, 0] = 0.5 * d[:, 0] ** 2
    elif dim == 2:
        Q[:, 0], Q[:, 1], Q[:, 2] = 0.5 * d[:, 0] ** 2, 0.5 * d[:, 1] ** 2, np.sqrt(0.5) * d[:, 0] * d[:, 1]
    else:
        Q[:, 0], Q[:, 1], Q[:, 2] = 0.5 * d[:, 0] ** 2, 0.5 * d[:, 1] ** 2, 0.5 * d[:, 2] ** 2
        Q[:, 3], Q[:, 4], Q[:, 5] = (np.sqrt(0.5) * d[:, 0] * d[:, 1], np.sqrt(0.5) * d[:, 0] * d[:, 2],
                                     np.sqrt(0.5) * d[:, 1] * d[:, 2])
    Q[:, nt:] = d
    Qr = Q.copy()
    Qr[:, nt:] = -d                      # q_ji = (m_ij, x_ij)
    blocks_ii = wv[:, None, None] * Q[:, :, None] * Q[:, None, :]
    blocks_ij = wv[:, None, None] * Q[:, :, None] * Qr[:, None, :]
    a_idx = np.arange(m)
    r_ii = (i[:, None, None] * m + a_idx[None, :, None]).repeat(m, axis=2)
    c_ii = (i[:, None, None] * m + a_idx[None, None, :]).repeat(m, axis=1)
    fj = free[j]
    r_ij = r_ii[fj]
    c_ij = (j[fj][:, None, None] * m + a_idx[None, None, :]).repeat(m, axis=1)
    R = np.concatenate([r_ii.ravel(), r_ij.ravel()])
    C = np.concatenate([c_ii.ravel(), c_ij.ravel()])
    V = np.concatenate([blocks_ii.ravel(), blocks_ij[fj].ravel()])
    return sp.csr_matrix((V, (R, C)), shape=(n * m, n * m))


class _MultiplierSolver:
    """Solves (J D J^T + DAMPING diag(J D J^T)) z = r for the pair weights D (one operator for
    every proximal pass) by conjugate gradients, matrix-free (:func:`kernels.heat.multiplier_matvec`:
    one sweep over the pairs, ~1/5 of the work of the assembled product in 3D and no assembly),
    preconditioned by the inverse of each particle's damped m x m diagonal block (the unknowns
    of one particle mix units, 1/m^2 and 1/m, and are strongly coupled: block Jacobi). Equations no
    pair can change are dropped (their multipliers stay 0). ``iterations`` counts the CG
    iterations (each one operator application), the build's work measure."""

    def __init__(self, x, nbr, cnt, w0, free, dim, m, rtol, maxiter, iterations=0, direct=True, damping=None):
        self.x, self.nbr, self.cnt, self.w0, self.dim = x, nbr, cnt, w0, dim
        self.active = np.asarray(free, dtype=bool)
        self.n, self.m, self.rtol, self.maxiter = x.shape[0], m, rtol, maxiter
        blocks = multiplier_diagonal_blocks(x, nbr, cnt, w0, self.active, dim, m)
        diag = np.einsum("naa->na", blocks)
        dmax = diag.max() if diag.size else 0.0
        self.live = diag > 1e-14 * dmax if dmax > 0 else np.zeros((self.n, m), bool)
        damping = DAMPING if damping is None else damping
        self.damp = damping * np.where(self.live, diag, 0.0)
        # damped blocks on the live unknowns; dead ones decoupled with a unit diagonal
        lv = self.live.astype(float)
        Bd = blocks * lv[:, :, None] * lv[:, None, :]
        Bd[:, np.arange(m), np.arange(m)] += self.damp + (1.0 - lv)
        # symmetric scaling before the inversion (the units of the components differ by 1/m)
        sc = 1.0 / np.sqrt(np.einsum("naa->na", Bd))
        self.pinv = np.linalg.inv(Bd * sc[:, :, None] * sc[:, None, :]) * sc[:, :, None] * sc[:, None, :]
        self.iterations = iterations
        self._out = np.zeros((self.n, m))
        self.lu = None
        real = (np.arange(nbr.shape[1])[None, :] < cnt[:, None]) & (nbr != np.arange(self.n)[:, None])
        nnz = int(np.sum(self.active) + np.sum(real & self.active[:, None] & self.active[nbr])) * m * m
        if direct and nnz <= LU_MAX_NNZ[dim]:   # small systems: one sparse LU for every pass
            import scipy.sparse as sp
            import scipy.sparse.linalg as spla

            A = _moment_matrix(x, nbr, cnt, w0, self.active, dim, m)
            self.idx = np.flatnonzero(self.live.ravel())
            Al = A[self.idx][:, self.idx].tocsr()
            self.s = 1.0 / np.sqrt(Al.diagonal())
            S = sp.diags(self.s)
            # symmetric positive definite: no pivoting, a symmetric ordering (15 % faster than the
            # default COLAMD on the paper's heat plate, 21 % less fill)
            self.lu = spla.splu((S @ Al @ S + damping * sp.identity(Al.shape[0])).tocsc(),
                                permc_spec="MMD_AT_PLUS_A", diag_pivot_thresh=0.0,
                                options={"SymmetricMode": True})

    def _apply(self, z):
        multiplier_matvec(self.x, self.nbr, self.cnt, self.w0, self.active, z, self.dim, self._out)
        return np.where(self.live, self._out + self.damp * z, 0.0)

    def solve(self, rhs):
        z = np.zeros((self.n, self.m))
        if self.lu is not None:
            zf = z.ravel()
            if self.idx.size:
                zf[self.idx] = self.s * self.lu.solve(rhs.ravel()[self.idx] * self.s)
            self.iterations += 1
            return z
        b = np.where(self.live, rhs, 0.0)
        bnorm = np.sqrt(np.sum(b * b))
        if bnorm == 0.0:
            return z
        r = b.copy()
        y = np.einsum("nab,nb->na", self.pinv, r)
        p = y.copy()
        ry = np.sum(r * y)
        for _ in range(self.maxiter):
            Ap = self._apply(p)
            alpha = ry / np.sum(p * Ap)
            z += alpha * p
            r -= alpha * Ap
            self.iterations += 1
            if np.sqrt(np.sum(r * r)) <= self.rtol * bnorm:
                break
            y = np.einsum("nab,nb->na", self.pinv, r)
            ry_new = np.sum(r * y)
            p = y + (ry_new / ry) * p
            ry = ry_new
        return z


def build_heat_pairs(x, *, dim, h_p, fixed, conductivity, rho, c, scheme: str,
                     lattice_vol, cell_vol=None, ext=None) -> HeatPairs:
    """Neighbour slots and rate coefficients of the conduction operator for positions ``x``.

    ``lattice_vol``: dx^dim per particle (paper and corrected schemes); ``cell_vol``/``ext``:
    particle cells (:func:`sphsolver.cells.cell_extents`), required by ``conservative``.
    """
    if scheme not in SCHEMES:
        raise ValueError(f"unknown conduction scheme {scheme!r}; allowed: {', '.join(SCHEMES)}")
    x = np.ascontiguousarray(x[:, :dim], dtype=float)
    fixed = np.asarray(fixed, dtype=bool)
    nbr, cnt = build_neighbour_slots(x, h_p)
    resid, iters, fallbacks = 0.0, 0, 0
    if scheme == "conservative":
        vol = np.asarray(cell_vol, dtype=float)
        w, resid, iters, fallbacks = consistent_weights(x, nbr, cnt, vol, ext, h_p, fixed, dim)
        # a_ij = k_ij omega_ij / (rho_i V_i c_i): m_i c_i a_ij = k_ij omega_ij is symmetric (energy conserving)
        a = assemble_conduction_coefficients(w, np.ones_like(w), nbr, cnt, conductivity, rho * vol, c, fixed)
    else:
        vol = np.asarray(lattice_vol, dtype=float)
        F = conduction_pair_factors(x, nbr, cnt, vol, h_p, dim)
        if scheme == "corrected":
            corr, status = laplacian_correction(x, nbr, cnt, F, dim)
            fallbacks = int(np.count_nonzero((status > 0) & ~fixed))
        else:
            corr = np.ones_like(F)
        a = assemble_conduction_coefficients(F, corr, nbr, cnt, conductivity, rho, c, fixed)
    heat_capacity = rho * vol * c
    return HeatPairs(nbr, cnt, a, heat_capacity, vol, _held_rows(nbr, cnt, fixed), fallbacks, resid, iters)
