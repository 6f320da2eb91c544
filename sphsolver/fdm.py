"""1D finite-difference (finite-volume, vertex-centred) reference solver for layered bars.

Pure numerics: plain typed functions on numpy arrays, SI units, no config or I/O (the
``mdsph fdm`` stage driver in ``sphsolver/fdm_stage.py`` wraps them). See docs/fdm.md.

Equation (per unit cross-section, no sources)::

    rho(x) c(x) dT/dt = d/dx ( k(x) dT/dx ),   0 < x < L,
    T(0, t) = T_left,  T(L, t) = T_right  (t > 0),   T(x, 0) = T0(x),

with rho, c, k piecewise constant over the layers ``[e_l, e_{l+1}]`` (``e_0 = 0``,
``e_n = L``).

Discretisation (:func:`discretise_bar`): nodes ``x_i = i dx``, ``dx = L/(N-1)``,
``i = 0..N-1``. Node ``i`` owns the control volume ``V_i = [x_i - dx/2, x_i + dx/2]``
clipped to ``[0, L]``; its heat capacity per unit area is the sum over the layer portions
of that volume::

    C_i = sum_l rho_l c_l |V_i  intersect  [e_l, e_{l+1}]|                [J/(m^2 K)]

and the conductance between nodes ``i`` and ``i+1`` is the series (harmonic) combination of
the layer portions of ``[x_i, x_{i+1}]``::

    1/G_{i+1/2} = sum_l |[x_i, x_{i+1}]  intersect  [e_l, e_{l+1}]| / k_l    [m^2 K/W]

**Interface rule.** A node exactly on an interface gets half a cell of capacity from each
side (``C = (rho_1 c_1 + rho_2 c_2) dx/2``) and pure single-layer conductances ``k_1/dx``
to the left and ``k_2/dx`` to the right; an interface between two nodes splits that node
pair's conductance in series and each neighbouring control volume's capacity by length.
Fluxes ``q_{i+1/2} = -G_{i+1/2}(T_{i+1} - T_i)`` are single-valued on every face, so heat
is conserved exactly and the flux is continuous across interfaces by construction; a
piecewise-linear steady state is reproduced exactly for any interface position.
``material_id`` of a node (output only, the numerics use the split capacities) is the
layer that holds the largest part of its control volume, the left one on a tie.

Semi-discrete system for the free nodes ``i = 1..N-2`` (end nodes held)::

    C_i dT_i/dt = G_{i+1/2}(T_{i+1} - T_i) - G_{i-1/2}(T_i - T_{i-1})   =:  (A T + b)_i

Time integration (:func:`solve_bar`), theta-method on a tridiagonal system (LAPACK
``dgttrf`` once per distinct step size, ``dgttrs`` per step)::

    (C/dt - theta A) T^{n+1} = (C/dt + (1 - theta) A) T^n + b

``theta = 1/2`` Crank-Nicolson (second order in dt; the first step from t = 0 is replaced by
``startup_steps`` backward-Euler sub-steps, Rannacher's start, so the jump of the end
temperatures at t = 0 leaves no undamped oscillation), ``theta = 1`` backward Euler
(first order), ``theta = 0`` explicit forward Euler, stable only for
``dt <= 2/lambda_max(C^-1 (-A))`` (:func:`explicit_stability_limit`; for one material
``~ dx^2/(2 D)``). Each output interval is split into equal steps no longer than ``dt``,
so output times are hit exactly.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Literal, Sequence

import numpy as np
from scipy.linalg import eigvalsh_tridiagonal
from scipy.linalg.lapack import dgttrf, dgttrs
from scipy.special import erf

Scheme = Literal["crank_nicolson", "backward_euler", "explicit"]
THETA: dict[str, float] = {"crank_nicolson": 0.5, "backward_euler": 1.0, "explicit": 0.0}


class ExplicitStepTooLarge(ValueError):
    """An explicit time step above the stability limit (``limit`` holds the limit, s)."""

    def __init__(self, dt: float, limit: float):
        self.dt, self.limit = dt, limit
        super().__init__(f"explicit time step {dt:g} s is above the stability limit {limit:.6g} s "
                         f"(2/lambda_max of the assembled operator)")


@dataclass(frozen=True)
class BarGrid:
    """A discretised layered bar (all SI, per unit cross-section)."""

    x: np.ndarray            # (N,) node positions [m]
    dx: float                # node spacing [m]
    edges: np.ndarray        # (n_layers + 1,) layer edges [m], edges[0] = 0, edges[-1] = L
    capacity: np.ndarray     # (N,) C_i = sum rho c * (control-volume portion) [J/(m^2 K)]
    conductance: np.ndarray  # (N-1,) G_{i+1/2} [W/(m^2 K)]
    material_id: np.ndarray  # (N,) layer index holding most of node i's control volume

    @property
    def n(self) -> int:
        return int(self.x.size)

    @property
    def length(self) -> float:
        return float(self.edges[-1])


@dataclass
class BarSolution:
    """Temperatures at the requested times and how they were obtained."""

    times: np.ndarray        # (n_times,) [s], 0 first
    temperature: np.ndarray  # (n_times, N) [K]
    n_steps: int             # time steps taken (Rannacher sub-steps counted singly)
    step_sizes: list[float] = field(default_factory=list)  # distinct step sizes used [s]


# ----------------------------------------------------------------------------- geometry
def layer_edges(thickness: Sequence[float]) -> np.ndarray:
    """Edges ``[0, t_0, t_0 + t_1, ...]`` [m] of layers of the given thicknesses [m]."""
    t = np.asarray(thickness, dtype=float)
    if t.ndim != 1 or t.size == 0 or not np.all(np.isfinite(t)) or np.any(t <= 0):
        raise ValueError("layer thicknesses must be a non-empty list of positive numbers")
    return np.concatenate([[0.0], np.cumsum(t)])


def overlaps(a: np.ndarray, b: np.ndarray, edges: np.ndarray) -> np.ndarray:
    """Lengths [m] of ``[a_j, b_j]`` inside each layer: array (len(a), n_layers)."""
    a = np.asarray(a, dtype=float)[:, None]
    b = np.asarray(b, dtype=float)[:, None]
    lo, hi = edges[None, :-1], edges[None, 1:]
    return np.clip(np.minimum(b, hi) - np.maximum(a, lo), 0.0, None)


def discretise_bar(thickness: Sequence[float], density: Sequence[float],
                   specific_heat: Sequence[float], conductivity: Sequence[float],
                   n_nodes: int) -> BarGrid:
    """Nodes, control-volume capacities and series face conductances of a layered bar.

    ``thickness`` [m], ``density`` [kg/m^3], ``specific_heat`` [J/(kg K)], ``conductivity``
    [W/(m K)] are per layer, left to right; ``n_nodes >= 3`` uniformly spaced nodes span
    the whole bar (ends included). Returns :class:`BarGrid` with
    ``C_i = sum_l rho_l c_l |V_i & layer_l|`` and ``1/G_{i+1/2} = sum_l |[x_i, x_i+1] & layer_l|/k_l``.
    """
    edges = layer_edges(thickness)
    props = [np.asarray(p, dtype=float) for p in (density, specific_heat, conductivity)]
    for p in props:
        if p.shape != (edges.size - 1,) or not np.all(np.isfinite(p)) or np.any(p <= 0):
            raise ValueError("density, specific_heat and conductivity need one positive value per layer")
    rho, c, k = props
    if int(n_nodes) != n_nodes or n_nodes < 3:
        raise ValueError("a bar needs at least 3 nodes (two held ends and one free node)")
    n = int(n_nodes)
    length = float(edges[-1])
    x = np.linspace(0.0, length, n)
    dx = length / (n - 1)
    lo = np.clip(x - 0.5 * dx, 0.0, length)
    hi = np.clip(x + 0.5 * dx, 0.0, length)
    vol = overlaps(lo, hi, edges)                       # (N, L)
    capacity = vol @ (rho * c)
    seg = overlaps(x[:-1], x[1:], edges)                # (N-1, L)
    resistance = seg @ (1.0 / k)
    conductance = 1.0 / resistance
    # largest share; argmax returns the first (left) layer on a tie
    share = np.round(vol / dx, 12)
    material_id = np.argmax(share, axis=1).astype(np.int32)
    return BarGrid(x=x, dx=dx, edges=edges, capacity=capacity, conductance=conductance,
                   material_id=material_id)


# ----------------------------------------------------------------------------- operator
def operator_diagonals(grid: BarGrid) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Sub-, main and super-diagonal of A (free nodes 1..N-2) [W/(m^2 K)]:
    ``(A T)_i = G_{i-1/2} T_{i-1} - (G_{i-1/2} + G_{i+1/2}) T_i + G_{i+1/2} T_{i+1}``."""
    g = grid.conductance
    main = -(g[:-1] + g[1:])
    return g[1:-1].copy(), main, g[1:-1].copy()


def boundary_vector(grid: BarGrid, t_left: float, t_right: float) -> np.ndarray:
    """b of ``C dT/dt = A T + b`` for the free nodes: the held end temperatures' coupling [W/m^2]."""
    b = np.zeros(grid.n - 2)
    b[0] += grid.conductance[0] * t_left
    b[-1] += grid.conductance[-1] * t_right
    return b


def explicit_stability_limit(grid: BarGrid) -> float:
    """Largest stable forward-Euler step [s]: ``2/lambda_max`` of ``C^-1 (-A)``.

    ``C^-1 (-A)`` is similar to the symmetric tridiagonal ``C^-1/2 (-A) C^-1/2``, whose
    largest eigenvalue is computed exactly (LAPACK ``stebz``). For one material and many
    nodes it tends to ``dx^2 / (2 D)``, ``D = k/(rho c)``.
    """
    sub, main, _ = operator_diagonals(grid)
    cf = grid.capacity[1:-1]
    d = -main / cf
    e = -sub / np.sqrt(cf[:-1] * cf[1:])
    if d.size == 1:
        lam = float(d[0])
    else:
        lam = float(eigvalsh_tridiagonal(d, e, select="i", select_range=(d.size - 1, d.size - 1))[0])
    return 2.0 / lam


def face_fluxes(grid: BarGrid, temperature: np.ndarray) -> np.ndarray:
    """Heat flux through each face between nodes ``i`` and ``i+1``, positive along +x [W/m^2]:
    ``q_{i+1/2} = -G_{i+1/2} (T_{i+1} - T_i)``. ``temperature`` (..., N)."""
    T = np.asarray(temperature, dtype=float)
    return -grid.conductance * np.diff(T, axis=-1)


# ----------------------------------------------------------------------------- stepping
def _step_counts(times: np.ndarray, dt: float) -> list[int]:
    out = []
    for a, b in zip(times[:-1], times[1:]):
        out.append(max(1, int(math.ceil((b - a) / dt * (1.0 - 1e-12)))))
    return out


def solve_bar(grid: BarGrid, initial_temperature: float | np.ndarray, t_left: float, t_right: float,
              times: Sequence[float], dt: float, scheme: Scheme = "crank_nicolson",
              startup_steps: int = 4) -> BarSolution:
    """Integrate ``C dT/dt = A T + b`` from t = 0 and return T at ``times`` (0 prepended).

    ``initial_temperature`` [K]: a number or an (N,) array (its end values are replaced by
    the held ``t_left``/``t_right`` [K] for t > 0; the t = 0 row keeps them as given).
    ``times`` [s] must be increasing; each interval between consecutive times is divided
    into ``ceil(interval/dt)`` equal steps. ``scheme``: ``crank_nicolson`` (the first step
    replaced by ``startup_steps`` backward-Euler sub-steps; 0 disables), ``backward_euler``
    or ``explicit`` (raises :class:`ExplicitStepTooLarge` when a step exceeds
    :func:`explicit_stability_limit`).
    """
    if scheme not in THETA:
        raise ValueError(f"unknown scheme {scheme!r} (allowed: {', '.join(THETA)})")
    if not (dt > 0 and math.isfinite(dt)):
        raise ValueError("dt must be a positive number")
    t_out = np.asarray(sorted(set(float(t) for t in times) | {0.0}), dtype=float)
    if t_out[0] < 0:
        raise ValueError("output times must be >= 0")
    n = grid.n
    T0 = np.broadcast_to(np.asarray(initial_temperature, dtype=float), (n,)).copy()
    counts = _step_counts(t_out, dt) if t_out.size > 1 else []
    theta = THETA[scheme]
    if scheme == "explicit":
        limit = explicit_stability_limit(grid)
        worst = max(((b - a) / m for a, b, m in zip(t_out[:-1], t_out[1:], counts)), default=0.0)
        if worst > limit * (1.0 + 1e-12):
            raise ExplicitStepTooLarge(worst, limit)

    sub, main, sup = operator_diagonals(grid)
    bvec = boundary_vector(grid, t_left, t_right)
    cap = grid.capacity[1:-1]
    factors: dict[tuple[float, float], tuple] = {}

    def apply_A(u: np.ndarray) -> np.ndarray:
        out = main * u
        out[1:] += sub * u[:-1]
        out[:-1] += sup * u[1:]
        return out

    def implicit_step(u: np.ndarray, h: float, th: float) -> np.ndarray:
        key = (h, th)
        if key not in factors:
            lu = dgttrf(-th * sub, cap / h - th * main, -th * sup)
            if lu[-1] != 0:
                raise RuntimeError(f"tridiagonal factorisation failed (info {lu[-1]})")
            factors[key] = lu[:-1]
        rhs = cap / h * u + bvec
        if th < 1.0:
            rhs += (1.0 - th) * apply_A(u)
        x, info = dgttrs(*factors[key], rhs[:, None])
        if info != 0:
            raise RuntimeError(f"tridiagonal solve failed (info {info})")
        return x[:, 0]

    out = np.empty((t_out.size, n))
    out[0] = T0
    u = T0[1:-1].copy()
    n_steps = 0
    sizes: set[float] = set()
    first = True
    for j, m in enumerate(counts):
        h = (t_out[j + 1] - t_out[j]) / m
        sizes.add(h)
        for _ in range(m):
            if scheme == "explicit":
                u = u + h / cap * (apply_A(u) + bvec)
            elif first and theta < 1.0 and startup_steps > 0:
                hs = h / startup_steps
                sizes.add(hs)
                for _ in range(startup_steps):
                    u = implicit_step(u, hs, 1.0)
                n_steps += startup_steps - 1
            else:
                u = implicit_step(u, h, theta)
            first = False
            n_steps += 1
        out[j + 1, 0], out[j + 1, -1] = t_left, t_right
        out[j + 1, 1:-1] = u
    if not np.all(np.isfinite(out)):
        raise FloatingPointError("non-finite temperature in the FDM solution")
    return BarSolution(times=t_out, temperature=out, n_steps=n_steps, step_sizes=sorted(sizes))


def heat_content(grid: BarGrid, temperature: np.ndarray) -> np.ndarray:
    """Heat content of the free nodes, ``sum_i C_i T_i`` over i = 1..N-2 [J/m^2]."""
    T = np.asarray(temperature, dtype=float)
    return T[..., 1:-1] @ grid.capacity[1:-1]


# ----------------------------------------------------------------------------- references
def series_steady_state(x: np.ndarray, thickness: Sequence[float], conductivity: Sequence[float],
                        t_left: float, t_right: float) -> tuple[np.ndarray, float]:
    """Exact steady state of the layered bar: piecewise-linear T(x) [K] and the flux q [W/m^2]
    from the series resistance ``R = sum_l t_l / k_l``: ``q = (T_left - T_right)/R``,
    ``T(x) = T_left - q * integral_0^x dx'/k(x')``."""
    edges = layer_edges(thickness)
    k = np.asarray(conductivity, dtype=float)
    resistance = float(np.sum(np.diff(edges) / k))
    q = (t_left - t_right) / resistance
    x = np.asarray(x, dtype=float)
    r_of_x = overlaps(np.zeros_like(x), x, edges) @ (1.0 / k)
    return t_left - q * r_of_x, q


def contact_solution(x: np.ndarray, t: float, x_interface: float, t1: float, t2: float,
                     rho1: float, c1: float, k1: float, rho2: float, c2: float, k2: float) -> np.ndarray:
    """Two semi-infinite media in perfect contact at ``x_interface`` [m], initially at ``t1``
    (left) and ``t2`` (right) [K]: the contact temperature is constant,
    ``T_c = (e1 t1 + e2 t2)/(e1 + e2)`` with effusivities ``e = sqrt(k rho c)``, and
    ``T = T_c + (t_side - T_c) erf(|x - x_i| / (2 sqrt(D_side t)))`` on each side.
    Valid for a finite bar while both diffusion lengths are far below the distances to its ends."""
    x = np.asarray(x, dtype=float)
    e1, e2 = math.sqrt(k1 * rho1 * c1), math.sqrt(k2 * rho2 * c2)
    tc = (e1 * t1 + e2 * t2) / (e1 + e2)
    d1, d2 = k1 / (rho1 * c1), k2 / (rho2 * c2)
    left = tc + (t1 - tc) * erf((x_interface - x) / (2.0 * math.sqrt(d1 * t)))
    right = tc + (t2 - tc) * erf((x - x_interface) / (2.0 * math.sqrt(d2 * t)))
    return np.where(x < x_interface, left, right)
