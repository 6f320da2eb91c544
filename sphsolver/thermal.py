"""Thermal SPH: the conduction operator, built once (static particles), its stability limit
and energy terms, and the implicit integration (Crank-Nicolson / backward Euler with a sparse
LU factorisation, scipy). The explicit integration (forward Euler, numba kernels) is driven by
``sphsolver.simulate`` (checkpoints, energy ledger) and ``sphsolver.coupled`` (sub-cycled).

The semi-discrete system is dT/dt = A T + s with A_ij = a_ij (i != j), A_ii = -sum_j a_ij
(a_ij from :func:`~sphsolver.kernels.heat.assemble_conduction_coefficients`) and s the
source rate; rows of fixed-temperature particles are zero.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, Callable

import numpy as np

from mdsph.errors import ConfigError, InstabilityError

from .heat_operator import build_heat_pairs
from .kernels.heat import boundary_heat_power, conduction_rate, heat_source_rate
from .neighbours import slot_pairs
from .particles import ParticleSet

if TYPE_CHECKING:   # scipy is imported where a sparse matrix is built (not on the explicit path)
    import scipy.sparse as sp


@dataclass
class ThermalOperator:
    nbr: np.ndarray       # (N, K) int32 neighbour slots
    cnt: np.ndarray       # (N,) int32
    a: np.ndarray         # (N, K) pair coefficients [1/s]
    src: np.ndarray       # (N,) source rate [K/s]
    fixed: np.ndarray     # (N,) bool
    laplacian: str
    correction_fallbacks: int  # corrected: isotropic fallbacks; conservative: clipped pair weights
    heat_capacity: np.ndarray = None   # (N,) m_i c_i [J/K] on the operator's volumes
    volume: np.ndarray = None          # (N,) volumes the operator balances [m^dim]
    held_rows: np.ndarray = None       # (P, 2) free rows' slots that hold a held neighbour
    source_power: float = 0.0          # total source power [W] (per unit depth in 2D)
    consistency_residual: float = 0.0  # conservative: max relative moment residual
    solver_iterations: int = 0

    def thermal_energy(self, T: np.ndarray) -> float:
        """sum over free particles of m_i c_i T_i [J] (held particles are reservoirs)."""
        free = ~self.fixed
        return float(np.sum(self.heat_capacity[free] * T[free]))

    def boundary_power(self, T: np.ndarray) -> float:
        """Power [W] from held particles into free ones at temperature state ``T``."""
        return float(boundary_heat_power(T, self.nbr, self.cnt, self.a, self.heat_capacity, self.held_rows))

    def matrix(self) -> sp.csr_matrix:
        import scipy.sparse as sp

        n = self.nbr.shape[0]
        rows, cols, mask = slot_pairs(self.nbr, self.cnt)
        vals = self.a[mask]
        A = sp.csr_matrix((vals, (rows, cols)), shape=(n, n))
        A = A - sp.diags(np.asarray(A.sum(axis=1)).ravel())
        return A.tocsr()

    def gershgorin_limit(self) -> float:
        """Safe forward-Euler limit 2/max_i(2 sum_j a_ij) [s] (a bound on |lambda_max|)."""
        lam = 2.0 * self.a.sum(axis=1).max()
        return np.inf if lam <= 0 else 2.0 / lam

    def capacity_symmetric(self) -> bool:
        """True when m_i c_i a_ij = m_j c_j a_ji on every free pair (the conservative operator:
        A is self-adjoint in the heat-capacity inner product, so its eigenvalues are real and
        Lanczos applies)."""
        n = self.nbr.shape[0]
        rows, cols, mask = slot_pairs(self.nbr, self.cnt)
        w = (self.heat_capacity[:, None] * self.a)[mask]
        free = ~self.fixed
        keep = free[rows] & free[cols] & (rows != cols)
        if not keep.any():
            return True
        r, c, w = rows[keep].astype(np.int64), cols[keep].astype(np.int64), w[keep]
        # the pairs (i, j) sorted, and the same pairs' reverses (j, i) sorted: the two orders
        # line w_ij up with w_ji when every pair is listed both ways
        by_ij, by_ji = np.argsort(r * n + c), np.argsort(c * n + r)
        if not np.array_equal((r * n + c)[by_ij], (c * n + r)[by_ji]):
            return False
        return bool(np.all(np.abs(w[by_ij] - w[by_ji]) <= 1e-10 * np.abs(w).max()))

    def stability_limit(self) -> tuple[float, str]:
        """Largest stable forward-Euler step 2/|lambda_max(A)| [s] and how it was found:
        Lanczos in the heat-capacity inner product for a capacity-symmetric operator (the
        default conservative one; numba matrix-vector products, no scipy), ARPACK otherwise,
        the Gershgorin bound when neither converges."""
        n = self.nbr.shape[0]
        free = ~self.fixed
        if int(free.sum()) > 2 and self.heat_capacity is not None and self.capacity_symmetric():
            lam = lanczos_largest_magnitude(self, free)
            if lam is not None and lam > 0:
                return 2.0 / lam, "eigenvalue"
        if n <= 200_000 and n > 2:
            try:
                import scipy.sparse.linalg as spla

                A = self.matrix()
                Af = A[free][:, free]
                if Af.shape[0] > 2:
                    v0 = np.random.default_rng(0).standard_normal(Af.shape[0])  # seeded: deterministic limit
                    lam = spla.eigs(Af, k=1, which="LM", return_eigenvectors=False, tol=1e-6,
                                    maxiter=5000, v0=v0)
                    lam = float(np.abs(lam[0]))
                    if lam > 0:
                        return 2.0 / lam, "eigenvalue"
            except Exception:  # ARPACK did not converge: use the safe bound
                pass
        return self.gershgorin_limit(), "gershgorin"


#: Lanczos for the stability limit: the extreme Ritz pair's residual, relative to its value,
#: below which it has converged; the iterations between checks; the most iterations
LANCZOS_RTOL = 1e-4
LANCZOS_CHECK = 10
LANCZOS_MAX = 800


def lanczos_largest_magnitude(op: "ThermalOperator", free: np.ndarray) -> float | None:
    """|lambda|_max [1/s] of the free-row conduction operator A (dT/dt = A T, held rows at 0),
    A self-adjoint in <u, v> = sum_i m_i c_i u_i v_i (so it has a full set of real
    eigenvalues, all <= 0). Plain Lanczos from a seeded random start (no reorthogonalisation: a
    lost orthogonality duplicates converged Ritz values, it never makes a spurious extreme one);
    the matrix-vector product is the conduction-rate kernel. Converged when the extreme Ritz
    pair's residual r = beta_k |s_k| is below LANCZOS_RTOL of its value theta; returns
    theta + r (some eigenvalue lies within r of theta, and theta itself lies inside the
    spectrum: the returned magnitude errs to the large side, the limit to the safe one).
    None if it did not converge (the caller falls back to ARPACK, then Gershgorin)."""
    n = op.nbr.shape[0]
    d = np.where(free, op.heat_capacity, 0.0)
    q = np.where(free, np.random.default_rng(0).standard_normal(n), 0.0)   # seeded: deterministic limit
    q /= np.sqrt(np.dot(d * q, q))
    held = ~free
    q_prev = np.zeros(n)
    w = np.empty(n)
    alphas, betas = [], []
    beta = 0.0
    for k in range(1, LANCZOS_MAX + 1):
        conduction_rate(q, op.nbr, op.cnt, op.a, w)
        w[held] = 0.0
        alpha = float(np.dot(d * w, q))
        w -= alpha * q + beta * q_prev
        beta = float(np.sqrt(max(np.dot(d * w, w), 0.0)))
        alphas.append(alpha)
        if k % LANCZOS_CHECK == 0 or beta == 0.0:
            vals, vecs = np.linalg.eigh(np.diag(alphas) + np.diag(betas, 1) + np.diag(betas, -1))
            theta = float(-vals[0])
            resid = beta * abs(float(vecs[-1, 0]))
            if theta > 0 and resid <= LANCZOS_RTOL * theta:
                return theta + resid
        if beta == 0.0:
            return None
        betas.append(beta)
        q_prev, q = q, w / beta
    return None


def build_thermal_operator(ps: ParticleSet, sources: list, laplacian: str = "conservative") -> ThermalOperator:
    """The scene's conduction operator (one builder: :func:`sphsolver.heat_operator.build_heat_pairs`)
    and its source rates on the same volumes."""
    hp = build_heat_pairs(ps.x, dim=ps.dim, h_p=ps.h_p, fixed=ps.fixed, conductivity=ps.k, rho=ps.rho, c=ps.c,
                          scheme=laplacian, lattice_vol=ps.vol, cell_vol=ps.cell_vol, ext=ps.cell_ext)
    power = np.zeros(0)
    if sources:
        pos = np.array([s.position for s in sources], dtype=float)
        power = np.array([s.power for s in sources], dtype=float)
        src, zeta = heat_source_rate(ps.x, hp.volume, ps.rho, ps.c, ps.fixed, pos, power, ps.h_p, ps.dim)
        if np.any(zeta == 0.0):
            s_bad = int(np.argmax(zeta == 0.0))
            raise ConfigError(f"key 'heat_sources.{s_bad}.position': source '{sources[s_bad].name}' at "
                              f"{list(sources[s_bad].position)} reaches no free particle (all particles within "
                              f"its kernel support are held or there are none)")
    else:
        src = np.zeros(ps.n)
    return ThermalOperator(hp.nbr, hp.cnt, hp.a, src, ps.fixed, laplacian, hp.fallbacks,
                           heat_capacity=hp.heat_capacity, volume=hp.volume, held_rows=hp.held_rows,
                           source_power=float(power.sum()), consistency_residual=hp.consistency_residual,
                           solver_iterations=hp.solver_iterations)


def output_schedule(end: float, outputs: list[float]) -> list[float]:
    times = sorted({0.0, *[float(t) for t in outputs], float(end)})
    return times


def check_state(T: np.ndarray, step: int, t: float, x: np.ndarray, bounds: tuple[float, float] | None):
    """Stop with a diagnostic on NaN/inf or a maximum-principle violation."""
    bad = ~np.isfinite(T)
    if bad.any():
        i = int(np.argmax(bad))
        raise InstabilityError(f"unstable at step {step} (t = {t:.6g} s): temperature is {T[i]} at particle "
                               f"{i}, position {np.round(x[i], 6).tolist()}; the last good output is kept")
    if bounds is not None:
        lo, hi = bounds
        span = max(hi - lo, 1.0)
        over = (T > hi + 0.05 * span) | (T < lo - 0.05 * span)
        if over.any():
            i = int(np.argmax(over))
            raise InstabilityError(
                f"unstable at step {step} (t = {t:.6g} s): temperature {T[i]:.6g} K at particle {i}, "
                f"position {np.round(x[i], 6).tolist()} left the physical range [{lo:.6g}, {hi:.6g}] K "
                f"(initial and held temperatures, widened by any heat source); reduce dt or check the scene; "
                f"the last good output is kept")


def run_implicit(op: ThermalOperator, T: np.ndarray, times: list[float], *, scheme: str,
                 dt: float | None, steps_per_output: int,
                 on_output: Callable[[int, float, np.ndarray], None], x: np.ndarray,
                 bounds: tuple[float, float] | None,
                 on_progress: Callable[[float], None] | None = None, ledger: dict | None = None) -> dict:
    """theta-scheme with a sparse LU per distinct dt. Crank-Nicolson (theta = 1/2) starts
    with four backward-Euler quarter steps (Rannacher) so a temperature jump at t = 0 does
    not leave undamped oscillations."""
    import scipy.sparse as sp
    import scipy.sparse.linalg as spla

    A = op.matrix()
    n = A.shape[0]
    I = sp.identity(n, format="csc")
    cache: dict = {}

    def solver(h: float, theta: float):
        key = (round(h, 15), theta)
        if key not in cache:
            lhs = (I - theta * h * A).tocsc()
            cache[key] = (spla.splu(lhs, permc_spec="MMD_AT_PLUS_A"), (I + (1 - theta) * h * A).tocsr())
        return cache[key]

    def advance(T, h, theta):
        lu, rhs_m = solver(h, theta)
        T_new = lu.solve(rhs_m @ T + h * op.src)
        if ledger is not None and op.held_rows is not None:
            # theta-scheme energy change through held particles (exact for this update)
            ledger["boundary_J"] = ledger.get("boundary_J", 0.0) + h * (
                theta * op.boundary_power(T_new) + (1.0 - theta) * op.boundary_power(T))
        return T_new

    steps, T = theta_steps(T, times, scheme=scheme, dt=dt, steps_per_output=steps_per_output,
                           advance=lambda T_, t_, h, theta: advance(T_, h, theta), on_output=on_output,
                           check=lambda T_, k, t_: check_state(T_, k, t_, x, bounds), on_progress=on_progress)
    return {"steps": steps, "factorisations": len(cache), "T": T}


def theta_steps(T: np.ndarray, times: list[float], *, scheme: str, dt: float | None, steps_per_output: int,
                advance: Callable[[np.ndarray, float, float, float], np.ndarray],
                on_output: Callable[[int, float, np.ndarray], None],
                check: Callable[[np.ndarray, int, float], None] | None = None,
                on_progress: Callable[[float], None] | None = None, ceil_tol: float = 0.0) -> tuple[int, np.ndarray]:
    """The time loop of the theta-scheme drivers: between outputs, ceil(span / dt) equal steps
    (or ``steps_per_output``); Crank-Nicolson (theta = 1/2) starts with four backward-Euler
    quarter steps (Rannacher) so a temperature jump at t = 0 leaves no undamped oscillation.
    ``advance(T, t_start, h, theta)`` makes one step. Returns (steps, T)."""
    steps = 0
    t = 0.0
    started = False
    theta = 0.5 if scheme == "crank_nicolson" else 1.0
    for k, t_out in enumerate(times):
        if t_out > t:
            span = t_out - t
            nsteps = int(np.ceil(span / dt * (1 - ceil_tol))) if dt is not None else steps_per_output
            h = span / nsteps
            for s in range(nsteps):
                ts = t + s * h
                if not started and theta == 0.5:
                    for q in range(4):
                        T = advance(T, ts + q * h / 4, h / 4, 1.0)
                    started = True
                else:
                    T = advance(T, ts, h, theta)
                steps += 1
                if check is not None:
                    check(T, steps, t + (s + 1) * h)
                if on_progress is not None:
                    on_progress(t + (s + 1) * h)
            t = t_out
        on_output(k, t_out, T)
    return steps, T
