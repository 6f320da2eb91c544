"""Heat conduction and heat sources in SPH (paper Sec. 3, discrete form of Eq. (temp)).

The paper's discrete heat equation (conduction and source terms; Cleary & Monaghan 1999,
Monaghan et al. 2005) is, with V_j = m_j/rho_j and grad_i W_ij = x_ij W'(r)/r:

    c_i dT_i/dt = sum_j m_j/(rho_i rho_j) 2 k_ij (T_i - T_j) x_ij . grad_i W_ij / |x_ij|^2
                + (1/rho_i) sum_s Q_s zeta_s W(x_i - R_s)

i.e.  dT_i/dt = 1/(rho_i c_i) sum_j k_ij F_ij (T_j - T_i) + ...,  F_ij = 2 V_j (-W'/r),

with k_ij = 2 k_i k_j/(k_i + k_j) (harmonic mean: the flux across an interface between
materials is continuous). ``F`` is the "plain" (paper) Laplacian weight. The corrected
scheme multiplies each pair by ``e_ij . C_i . e_ij`` where the symmetric tensor C_i makes
the operator exact for quadratic fields: 1/2 sum_j F_ij (e.C_i.e) x_ij (x) x_ij = I.
On an interior lattice C_i = I / 1.053 (h/dx = 1.8, 2D); at a free edge it restores the
missing along-edge moment and doubles the normal one (the one-sided half-neighbourhood).

Units: T [K], k [W/(m K)], rho [kg/m^3], c [J/(kg K)], V [m^d], Q_s [W/m^(3-d)].
"""
import math

import numpy as np
from numba import njit, prange

from .lucy import lucy_minus_dwdr_over_r, lucy_w


@njit(cache=True, parallel=True, fastmath=True)
def conduction_pair_factors(x, nbr, cnt, vol, h, dim):
    """Plain Laplacian weights F_ij = 2 V_j (-dW/dr)/r_ij [1/m^2] (>= 0); ``h``: per-particle
    support (N,), pairs use h_ij = (h_i + h_j)/2 (one value everywhere at uniform resolution)."""
    n, width = nbr.shape
    F = np.zeros((n, width))
    for i in prange(n):
        for k in range(cnt[i]):
            j = nbr[i, k]
            r2 = 0.0
            for d in range(dim):
                dd = x[i, d] - x[j, d]
                r2 += dd * dd
            F[i, k] = 2.0 * vol[j] * lucy_minus_dwdr_over_r(math.sqrt(r2), 0.5 * (h[i] + h[j]), dim)
    return F


@njit(cache=True)
def _solve_small(A, b):
    """Gaussian elimination with partial pivoting for tiny systems; returns (x, ok)."""
    m = A.shape[0]
    M = A.copy()
    y = b.copy()
    scale = 0.0
    for a in range(m):
        for c in range(m):
            scale = max(scale, abs(M[a, c]))
    if scale == 0.0:
        return y, False
    for col in range(m):
        piv = col
        for r in range(col + 1, m):
            if abs(M[r, col]) > abs(M[piv, col]):
                piv = r
        if abs(M[piv, col]) < 1e-10 * scale:
            return y, False
        if piv != col:
            for c in range(m):
                M[col, c], M[piv, c] = M[piv, c], M[col, c]
            y[col], y[piv] = y[piv], y[col]
        for r in range(col + 1, m):
            f = M[r, col] / M[col, col]
            for c in range(col, m):
                M[r, c] -= f * M[col, c]
            y[r] -= f * y[col]
    for r in range(m - 1, -1, -1):
        s = y[r]
        for c in range(r + 1, m):
            s -= M[r, c] * y[c]
        y[r] = s / M[r, r]
    return y, True


@njit(cache=True, inline="always")
def _basis(e, dim, out):
    """Components of the symmetric tensor basis evaluated as e.C.e: C = sum_c coef_c B_c."""
    if dim == 1:
        out[0] = e[0] * e[0]
    elif dim == 2:
        out[0] = e[0] * e[0]
        out[1] = e[1] * e[1]
        out[2] = 2.0 * e[0] * e[1]
    else:
        out[0] = e[0] * e[0]
        out[1] = e[1] * e[1]
        out[2] = e[2] * e[2]
        out[3] = 2.0 * e[0] * e[1]
        out[4] = 2.0 * e[0] * e[2]
        out[5] = 2.0 * e[1] * e[2]


@njit(cache=True, parallel=True)
def laplacian_correction(x, nbr, cnt, F, dim):
    """Per-pair factor e_ij.C_i.e_ij of the corrected (quadratically consistent) Laplacian.

    Returns ``(corr, status)``; status 0: tensor correction, 1: isotropic fallback (the
    neighbourhood could not determine C, e.g. collinear neighbours), 2: no neighbours.
    """
    n, width = nbr.shape
    m = 1 if dim == 1 else (3 if dim == 2 else 6)
    corr = np.ones((n, width))
    status = np.zeros(n, dtype=np.int8)
    for i in prange(n):
        if cnt[i] == 0:
            status[i] = 2
            continue
        G = np.zeros((m, m))
        rhs = np.zeros(m)
        for a in range(dim):
            rhs[a] = 1.0
        e = np.zeros(3)
        bas = np.zeros(m)
        trace = 0.0
        for k in range(cnt[i]):
            j = nbr[i, k]
            r2 = 0.0
            for d in range(dim):
                e[d] = x[j, d] - x[i, d]
                r2 += e[d] * e[d]
            r = math.sqrt(r2)
            for d in range(dim):
                e[d] /= r
            _basis(e, dim, bas)
            w = 0.5 * F[i, k] * r2
            trace += w
            # row index enumerates tensor components in the same order as the basis
            for row in range(m):
                if row < dim:
                    comp = e[row] * e[row]
                elif dim == 2:
                    comp = e[0] * e[1]
                elif row == 3:
                    comp = e[0] * e[1]
                elif row == 4:
                    comp = e[0] * e[2]
                else:
                    comp = e[1] * e[2]
                for col in range(m):
                    G[row, col] += w * comp * bas[col]
        # components no neighbour direction can see (e.g. xy with only axis-aligned
        # neighbours at h/dx < sqrt(2)) are set to zero instead of making G singular
        gmax = 0.0
        for r in range(m):
            for c2 in range(m):
                gmax = max(gmax, abs(G[r, c2]))
        for r in range(m):
            rowmax = 0.0
            for c2 in range(m):
                rowmax = max(rowmax, abs(G[r, c2]), abs(G[c2, r]))
            if rowmax <= 1e-12 * gmax:
                for c2 in range(m):
                    G[r, c2] = 0.0
                    G[c2, r] = 0.0
                G[r, r] = 1.0
                rhs[r] = 0.0
        coef, ok = _solve_small(G, rhs)
        if ok:
            for k in range(cnt[i]):
                j = nbr[i, k]
                r2 = 0.0
                for d in range(dim):
                    e[d] = x[j, d] - x[i, d]
                    r2 += e[d] * e[d]
                r = math.sqrt(r2)
                for d in range(dim):
                    e[d] /= r
                _basis(e, dim, bas)
                v = 0.0
                for col in range(m):
                    v += coef[col] * bas[col]
                if not (v > 0.0):  # negative weights would break the maximum principle
                    ok = False
                    break
                corr[i, k] = v
        if not ok:
            status[i] = 1
            iso = dim / trace if trace > 0.0 else 1.0
            for k in range(cnt[i]):
                corr[i, k] = iso
    return corr, status


@njit(cache=True, parallel=True)
def assemble_conduction_coefficients(F, corr, nbr, cnt, conductivity, rho, c, fixed):
    """a_ij = k_ij F_ij corr_ij / (rho_i c_i) [1/s], k_ij the harmonic mean; 0 for fixed rows."""
    n, width = nbr.shape
    a = np.zeros((n, width))
    for i in prange(n):
        if fixed[i]:
            continue
        ki = conductivity[i]
        inv = 1.0 / (rho[i] * c[i])
        for k in range(cnt[i]):
            j = nbr[i, k]
            kj = conductivity[j]
            kij = 2.0 * ki * kj / (ki + kj) if (ki + kj) > 0.0 else 0.0
            a[i, k] = kij * F[i, k] * corr[i, k] * inv
    return a


@njit(cache=True, fastmath=True, inline="always")
def _conduction_row(T, nbr, cnt, a, i):
    """sum_j a_ij (T_j - T_i) [K/s] of row i."""
    Ti = T[i]
    s = 0.0
    for k in range(cnt[i]):
        s += a[i, k] * (T[nbr[i, k]] - Ti)
    return s


@njit(cache=True, parallel=True, fastmath=True)
def heat_conduction_rate(T, nbr, cnt, a, out):
    """out_i = sum_j a_ij (T_j - T_i) = dT_i/dt from conduction [K/s]."""
    for i in prange(T.shape[0]):
        out[i] = _conduction_row(T, nbr, cnt, a, i)
    return out


#: explicit steps run single-threaded below this many particles (see explicit_heat_steps)
PARALLEL_MIN_PARTICLES = 100_000


@njit(cache=True, fastmath=True)
def _heat_conduction_rate_serial(T, nbr, cnt, a, out):
    for i in range(T.shape[0]):
        out[i] = _conduction_row(T, nbr, cnt, a, i)
    return out


def conduction_rate(T, nbr, cnt, a, out):
    """:func:`heat_conduction_rate`, single-threaded below PARALLEL_MIN_PARTICLES (one sweep
    is too short there for a parallel region to pay for waking the second thread)."""
    if T.shape[0] < PARALLEL_MIN_PARTICLES:
        return _heat_conduction_rate_serial(T, nbr, cnt, a, out)
    return heat_conduction_rate(T, nbr, cnt, a, out)


@njit(cache=True, parallel=True, fastmath=True)
def _explicit_step(T, Tn, nbr, a, src, dt):
    # full-width gather: padded slots point at i itself and contribute 0
    n, width = nbr.shape
    for i in prange(n):
        Ti = T[i]
        s = 0.0
        for k in range(width):
            s += a[i, k] * (T[nbr[i, k]] - Ti)
        Tn[i] = Ti + dt * (s + src[i])


@njit(cache=True, fastmath=True)
def _explicit_step_serial(T, Tn, nbr, a, src, dt):
    n, width = nbr.shape
    for i in range(n):
        Ti = T[i]
        s = 0.0
        for k in range(width):
            s += a[i, k] * (T[nbr[i, k]] - Ti)
        Tn[i] = Ti + dt * (s + src[i])


@njit(cache=True)
def explicit_heat_steps(T, work, nbr, cnt, a, src, dt, nsteps):
    """Advance ``nsteps`` forward-Euler steps of dT/dt = A T + src in place (T updated).

    ``work`` is a scratch array like T. Rows with a_ij = 0 and src = 0 (fixed-temperature
    particles) keep their value. (:func:`explicit_heat_steps_ledger` without a ledger.)
    """
    explicit_heat_steps_ledger(T, work, nbr, cnt, a, src, dt, nsteps, np.zeros(1),  # no rows: not read
                               np.zeros((0, 2), dtype=np.int64))
    return T


@njit(cache=True, parallel=True)
def heat_source_rate(x, vol, rho, c, fixed, src_pos, src_power, h, dim):
    """dT_i/dt [K/s] from point sources: Q_s zeta_s W(x_i - R_s, h_i)/(rho_i c_i).

    zeta_s = 1/sum_{free j} V_j W(x_j - R_s, h_j) (Monaghan et al. 2005), summed over the
    particles that receive heat (held particles take none), so sum_i V_i rho_i c_i dT_i/dt =
    Q_s exactly wherever the source sits (centre, face, corner, next to a held boundary).
    ``h``: per-particle support (N,). zeta_s = 0 flags a source that reaches no free particle.
    """
    n = x.shape[0]
    ns = src_pos.shape[0]
    zeta = np.zeros(ns)
    for s in range(ns):
        tot = 0.0
        for j in range(n):
            if fixed[j]:
                continue
            r2 = 0.0
            for d in range(dim):
                dd = x[j, d] - src_pos[s, d]
                r2 += dd * dd
            tot += vol[j] * lucy_w(math.sqrt(r2), h[j], dim)
        zeta[s] = 1.0 / tot if tot > 0.0 else 0.0
    rate = np.zeros(n)
    for i in prange(n):
        if fixed[i]:
            continue
        q = 0.0
        for s in range(ns):
            r2 = 0.0
            for d in range(dim):
                dd = x[i, d] - src_pos[s, d]
                r2 += dd * dd
            q += src_power[s] * zeta[s] * lucy_w(math.sqrt(r2), h[i], dim)
        rate[i] = q / (rho[i] * c[i])
    return rate, zeta


# ---------------------------------------------------------------------------------------------
# Conservative and consistent conduction (default scheme "conservative", docs/thermal-solver.md)
#
# Heat flows between particle pairs with one symmetric conductance per pair,
#     m_i c_i dT_i/dt = sum_j k_ij omega_ij (T_j - T_i),   omega_ij = omega_ji,
# so every pair's flow leaves one particle and enters the other: total energy changes only
# through held particles and sources (to round-off). The geometric weights omega_ij [m^(dim-2)]
# are the plain weights omega0_ij = 2 V_i V_j (-W'/r) changed as little as possible (least
# squares, relative) so that every free particle's cell balance is exact for linear and
# quadratic temperature fields (finite-volume consistency, free faces adiabatic):
#     sum_j omega_ij x_ji            = -a_i             (a_i: outward free-surface area vector)
#     1/2 sum_j omega_ij x_ji (x) x_ji = V_i I - B_i    (B_i = sym int_free (x - x_i) (x) n dS)
# Lagrange multipliers z_i = (Lambda_i, mu_i) give omega_ij = omega0_ij (1 + z_i.q_ij + z_j.q_ji)
# with q_ij = (m_ij, x_ji), m_ij = 1/2 x_ij (x) x_ij in Voigt form with sqrt(2) on the shear
# components (so that tensor contractions are dot products); the multipliers solve a sparse
# symmetric positive semi-definite system (J D J^T), assembled in sphsolver/heat_operator.py.
# ---------------------------------------------------------------------------------------------

@njit(cache=True, inline="always")
def _moment_vector(dxv, dim, q):
    """q = (m, x_ji) for the pair offset dxv = x_j - x_i: m = Voigt_sqrt2(1/2 dxv (x) dxv)."""
    if dim == 1:
        q[0] = 0.5 * dxv[0] * dxv[0]
        q[1] = dxv[0]
    elif dim == 2:
        q[0] = 0.5 * dxv[0] * dxv[0]
        q[1] = 0.5 * dxv[1] * dxv[1]
        q[2] = 0.7071067811865476 * dxv[0] * dxv[1]
        q[3] = dxv[0]
        q[4] = dxv[1]
    else:
        q[0] = 0.5 * dxv[0] * dxv[0]
        q[1] = 0.5 * dxv[1] * dxv[1]
        q[2] = 0.5 * dxv[2] * dxv[2]
        q[3] = 0.7071067811865476 * dxv[0] * dxv[1]
        q[4] = 0.7071067811865476 * dxv[0] * dxv[2]
        q[5] = 0.7071067811865476 * dxv[1] * dxv[2]
        q[6] = dxv[0]
        q[7] = dxv[1]
        q[8] = dxv[2]


@njit(cache=True, inline="always")
def _pair_moments(x, i, j, dim, dxv, q):
    """dxv = x_j - x_i and its moment vector q (see _moment_vector)."""
    for d in range(dim):
        dxv[d] = x[j, d] - x[i, d]
    _moment_vector(dxv, dim, q)


def moment_size(dim: int) -> int:
    """Unknowns per particle: sym. tensor components + vector components."""
    return {1: 2, 2: 5, 3: 9}[dim]


@njit(cache=True, parallel=True)
def symmetric_base_weights(x, nbr, cnt, vol, h, dim):
    """omega0_ij = 2 V_i V_j (-dW/dr)/r at h_ij = (h_i + h_j)/2 [m^(dim-2)], symmetric in i, j."""
    n, width = nbr.shape
    w = np.zeros((n, width))
    for i in prange(n):
        for k in range(cnt[i]):
            j = nbr[i, k]
            if j == i:
                continue
            r2 = 0.0
            for d in range(dim):
                dd = x[i, d] - x[j, d]
                r2 += dd * dd
            w[i, k] = 2.0 * vol[i] * vol[j] * lucy_minus_dwdr_over_r(math.sqrt(r2), 0.5 * (h[i] + h[j]), dim)
    return w


@njit(cache=True, parallel=True)
def moment_residual(x, nbr, cnt, w, target, free, dim):
    """target_i - sum_j w_ij q_ij for free particles (0 for held ones): (N, moment_size)."""
    n, width = nbr.shape
    m = target.shape[1]
    out = np.zeros((n, m))
    for i in prange(n):
        if not free[i]:
            continue
        q = np.zeros(m)
        dxv = np.zeros(3)
        for a in range(m):
            out[i, a] = target[i, a]
        for k in range(cnt[i]):
            j = nbr[i, k]
            if j == i:
                continue
            _pair_moments(x, i, j, dim, dxv, q)
            for a in range(m):
                out[i, a] -= w[i, k] * q[a]
    return out


@njit(cache=True, inline="always")
def _pair_multiplier(z, i, j, q, dim, m):
    """g_ij = z_i.q_ij + z_j.q_ji with q_ji = (m_ij, -x_ji)."""
    s = 0.0
    nt = m - dim
    for a in range(nt):
        s += (z[i, a] + z[j, a]) * q[a]
    for a in range(nt, m):
        s += (z[i, a] - z[j, a]) * q[a]
    return s


@njit(cache=True, parallel=True)
def consistent_pair_weights(x, nbr, cnt, w0, z, dim):
    """omega_ij = omega0_ij (1 + g_ij(z)) [m^(dim-2)] (symmetric: g_ij = g_ji)."""
    n, width = nbr.shape
    m = z.shape[1]
    w = np.zeros((n, width))
    for i in prange(n):
        q = np.zeros(m)
        dxv = np.zeros(3)
        for k in range(cnt[i]):
            j = nbr[i, k]
            if j == i:
                continue
            _pair_moments(x, i, j, dim, dxv, q)
            w[i, k] = w0[i, k] * (1.0 + _pair_multiplier(z, i, j, q, dim, m))
    return w


@njit(cache=True)
def boundary_heat_power(T, nbr, cnt, a, heat_capacity, held_rows):
    """Power [W] (per unit depth in 2D, per unit area in 1D) flowing from held particles into
    free ones: sum over free rows i with a held neighbour j of m_i c_i a_ij (T_j - T_i)."""
    p = 0.0
    for r in range(held_rows.shape[0]):
        i = held_rows[r, 0]
        k = held_rows[r, 1]
        j = nbr[i, k]
        p += heat_capacity[i] * a[i, k] * (T[j] - T[i])
    return p


@njit(cache=True)
def explicit_heat_steps_ledger(T, work, nbr, cnt, a, src, dt, nsteps, heat_capacity, held_rows):
    """Advance ``nsteps`` forward-Euler steps of dT/dt = A T + src in place (T updated) and return
    the energy [J] that entered through held particles (``held_rows``: (i, slot) pairs) during
    the steps: forward Euler changes the energy by exactly dt x the boundary power at each old
    state. ``work`` is a scratch array like T.
    """
    cur = T
    nxt = work
    # measured (docs/benchmarks.md): below ~1e5 particles one step is too short for a
    # parallel region to pay for waking the second thread
    serial = T.shape[0] < PARALLEL_MIN_PARTICLES
    e_in = 0.0
    for _ in range(nsteps):
        e_in += dt * boundary_heat_power(cur, nbr, cnt, a, heat_capacity, held_rows)
        if serial:
            _explicit_step_serial(cur, nxt, nbr, a, src, dt)
        else:
            _explicit_step(cur, nxt, nbr, a, src, dt)
        cur, nxt = nxt, cur
    if nsteps % 2 == 1:
        T[:] = cur
    return e_in


@njit(cache=True, parallel=True, fastmath=True)
def _tiled_heat_block(T_in, T_out, idx, size, core, nbr, a, src, held, held_n, hc, dt, nsteps, buf, power):
    """``nsteps`` forward-Euler steps on each tile's own copy (its core and a halo of at least
    ``nsteps`` neighbour hops), one tile per thread, then each core written to T_out: the
    cores' values are those of the whole-array step, bit for bit (same rows, same order; a
    wrong value at the halo's cut edge travels one hop a step and never reaches the core).
    power[t, s]: the held-neighbour power into tile t's core rows at step s [W]."""
    tiles = idx.shape[0]
    width = nbr.shape[2]
    for t in prange(tiles):
        m = size[t]
        cur = buf[t, 0]
        nxt = buf[t, 1]
        for q in range(m):
            cur[q] = T_in[idx[t, q]]
        for s in range(nsteps):
            p = 0.0
            for r in range(held_n[t]):
                i = held[t, r, 0]
                k = held[t, r, 1]
                p += hc[t, r] * a[t, i, k] * (cur[nbr[t, i, k]] - cur[i])
            power[t, s] = p
            for q in range(m):
                Ti = cur[q]
                acc = 0.0
                for k in range(width):
                    acc += a[t, q, k] * (cur[nbr[t, q, k]] - Ti)
                nxt[q] = Ti + dt * (acc + src[t, q])
            tmp = cur
            cur = nxt
            nxt = tmp
        for q in range(core[t]):
            T_out[idx[t, q]] = cur[q]


@njit(cache=True)
def explicit_heat_steps_tiled(T, work, tiles, dt, nsteps):
    """As :func:`explicit_heat_steps_ledger` (T advanced in place, the held-neighbour energy
    [J] returned) on the particle tiles of ``sphsolver.heat_tiles.HeatTiles`` (``tiles``: its
    ``arrays()``), in blocks of ``block`` steps with one parallel region per block instead of
    one per step. T is bitwise the whole-array result; the energy is summed tile by tile in a
    fixed order (the same for any thread count)."""
    idx, size, core, nbr, a, src, held, held_n, hc, block, buf, power = tiles
    cur = T
    nxt = work
    e_in = 0.0
    done = 0
    swapped = False
    while done < nsteps:
        kk = min(block, nsteps - done)
        _tiled_heat_block(cur, nxt, idx, size, core, nbr, a, src, held, held_n, hc, dt, kk, buf, power)
        for s in range(kk):
            p = 0.0
            for t in range(idx.shape[0]):
                p += power[t, s]
            e_in += dt * p
        tmp = cur
        cur = nxt
        nxt = tmp
        swapped = not swapped
        done += kk
    if swapped:
        T[:] = cur
    return e_in


@njit(cache=True, parallel=True)
def multiplier_matvec(x, nbr, cnt, w, active, z, dim, out):
    """out_i = sum_j w_ij g_ij(z) q_ij for active i (0 elsewhere): the multiplier system
    J diag(w) J^T z applied without assembling it (z is read on active particles only)."""
    n, width = nbr.shape
    m = z.shape[1]
    for i in prange(n):
        for a in range(m):
            out[i, a] = 0.0
        if not active[i]:
            continue
        q = np.zeros(m)
        dxv = np.zeros(3)
        nt = m - dim
        for k in range(cnt[i]):
            j = nbr[i, k]
            if j == i or w[i, k] == 0.0:
                continue
            _pair_moments(x, i, j, dim, dxv, q)
            g = 0.0
            if active[j]:
                for a in range(nt):
                    g += (z[i, a] + z[j, a]) * q[a]
                for a in range(nt, m):
                    g += (z[i, a] - z[j, a]) * q[a]
            else:
                for a in range(m):
                    g += z[i, a] * q[a]
            g *= w[i, k]
            for a in range(m):
                out[i, a] += g * q[a]
    return out


@njit(cache=True, parallel=True)
def multiplier_diagonal_blocks(x, nbr, cnt, w, active, dim, m):
    """Per-particle diagonal blocks sum_j w_ij q_ij q_ij^T (m x m) of J diag(w) J^T."""
    n, width = nbr.shape
    blocks = np.zeros((n, m, m))
    for i in prange(n):
        if not active[i]:
            continue
        q = np.zeros(m)
        dxv = np.zeros(3)
        for k in range(cnt[i]):
            j = nbr[i, k]
            if j == i or w[i, k] == 0.0:
                continue
            _pair_moments(x, i, j, dim, dxv, q)
            for a in range(m):
                for b in range(m):
                    blocks[i, a, b] += w[i, k] * q[a] * q[b]
    return blocks
