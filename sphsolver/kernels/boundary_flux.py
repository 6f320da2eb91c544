"""Heat exchanged through free cell faces: prescribed flux, convection, radiation (numba).

A surface boundary acts on "faces": (particle i, exposed area A_f, boundary b). The exposed
area is the free face of the particle's cell (:mod:`sphsolver.cells`; per unit depth in 2D,
per unit cross-section in 1D, where A = 1). The power into particle i is

    P_i = sum_f A_f q_b(T_i, t)      [W]  (W/m in 2D, W/m^2 in 1D)

    heat_flux   q = q_b(t)                              (positive into the body)
    convection  q = h_b(t) (T_inf,b(t) - T_i)
    radiation   q = eps_b(t) sigma (T_inf,b(t)^4 - T_i^4)

and enters m_i c_i dT_i/dt. Every (t, value) table is interpolated linearly in time and held
constant outside its rows. Each boundary carries two table channels: channel 0 is q, h or
eps; channel 1 is T_inf (unused by heat_flux).

Units: T [K], t [s], A [m^(dim-1)], q [W/m^2], h [W/(m^2 K)], m c [J/K].
"""
from __future__ import annotations

import numpy as np
from numba import njit

from .heat import PARALLEL_MIN_PARTICLES, _explicit_step, _explicit_step_serial, boundary_heat_power

#: Stefan-Boltzmann constant sigma [W/(m^2 K^4)] (CODATA 2018, exact)
STEFAN_BOLTZMANN = 5.670374419e-8

KIND_HEAT_FLUX = 0
KIND_CONVECTION = 1
KIND_RADIATION = 2


@njit(cache=True, fastmath=True)
def table_value(tab_t, tab_v, n, t):
    """Linear interpolation of the first ``n`` rows of (tab_t, tab_v) at time t; the end values
    outside [tab_t[0], tab_t[n-1]]."""
    if n <= 1 or t <= tab_t[0]:
        return tab_v[0]
    if t >= tab_t[n - 1]:
        return tab_v[n - 1]
    lo = 0
    hi = n - 1
    while hi - lo > 1:
        mid = (lo + hi) // 2
        if tab_t[mid] <= t:
            lo = mid
        else:
            hi = mid
    w = (t - tab_t[lo]) / (tab_t[hi] - tab_t[lo])
    return tab_v[lo] + w * (tab_v[hi] - tab_v[lo])


@njit(cache=True, fastmath=True)
def _channel_values(t, tab_t, tab_v, tab_n, out0, out1):
    for b in range(tab_n.shape[0]):
        out0[b] = table_value(tab_t[b, 0], tab_v[b, 0], tab_n[b, 0], t)
        out1[b] = table_value(tab_t[b, 1], tab_v[b, 1], tab_n[b, 1], t)


@njit(cache=True, fastmath=True)
def surface_heat_power(T, t, face_particle, face_area, face_bc, bc_kind, tab_t, tab_v, tab_n, power):
    """Add each face's power A_f q(T_i, t) [W] to ``power[i]``; return the total [W]."""
    nb = bc_kind.shape[0]
    v0 = np.empty(nb)
    v1 = np.empty(nb)
    _channel_values(t, tab_t, tab_v, tab_n, v0, v1)
    total = 0.0
    for f in range(face_particle.shape[0]):
        i = face_particle[f]
        b = face_bc[f]
        kind = bc_kind[b]
        if kind == KIND_HEAT_FLUX:
            q = v0[b]
        elif kind == KIND_CONVECTION:
            q = v0[b] * (v1[b] - T[i])
        else:
            Ti2 = T[i] * T[i]
            Ta2 = v1[b] * v1[b]
            q = v0[b] * STEFAN_BOLTZMANN * (Ta2 * Ta2 - Ti2 * Ti2)
        p = face_area[f] * q
        power[i] += p
        total += p
    return total


@njit(cache=True, fastmath=True)
def surface_heat_linearised(T_lin, t, face_particle, face_area, face_bc, bc_kind, tab_t, tab_v, tab_n, g, b_out):
    """The face powers as P_i = g_i - b_i T_i (b_i >= 0) for the implicit scheme: exact for flux and
    convection; radiation linearised about ``T_lin`` (one Newton step):
    g = A eps sigma (T_inf^4 + 3 T*^4), b = 4 A eps sigma T*^3. Adds to ``g`` [W] and ``b_out`` [W/K]."""
    nb = bc_kind.shape[0]
    v0 = np.empty(nb)
    v1 = np.empty(nb)
    _channel_values(t, tab_t, tab_v, tab_n, v0, v1)
    for f in range(face_particle.shape[0]):
        i = face_particle[f]
        bc = face_bc[f]
        kind = bc_kind[bc]
        A = face_area[f]
        if kind == KIND_HEAT_FLUX:
            g[i] += A * v0[bc]
        elif kind == KIND_CONVECTION:
            g[i] += A * v0[bc] * v1[bc]
            b_out[i] += A * v0[bc]
        else:
            Ts = T_lin[i]
            Ts3 = Ts * Ts * Ts
            Ta2 = v1[bc] * v1[bc]
            es = A * v0[bc] * STEFAN_BOLTZMANN
            g[i] += es * (Ta2 * Ta2 + 3.0 * Ts3 * Ts)
            b_out[i] += 4.0 * es * Ts3


@njit(cache=True, fastmath=True)
def apply_held_temperatures(T, t, hold_idx, hold_grp, tab_t, tab_v, tab_n):
    """Set each held particle to its boundary's table value at time t [K]."""
    ng = tab_n.shape[0]
    vals = np.empty(ng)
    for g in range(ng):
        vals[g] = table_value(tab_t[g], tab_v[g], tab_n[g], t)
    for r in range(hold_idx.shape[0]):
        T[hold_idx[r]] = vals[hold_grp[r]]


@njit(cache=True)
def explicit_heat_steps_surface(T, work, nbr, cnt, a, src, dt, nsteps, t0, heat_capacity, held_rows,
                                hold_idx, hold_grp, hold_t, hold_v, hold_n,
                                face_particle, face_area, face_bc, bc_kind, tab_t, tab_v, tab_n, rate, power):
    """``nsteps`` forward-Euler steps from time t0 with time-dependent held temperatures and surface
    heat, T updated in place. Returns (energy in through held particles, energy in through the
    surface boundaries) [J]: forward Euler changes sum m c T by exactly dt x (held power + surface
    power + source power) at each old state, so both sums close the ledger to round-off.
    ``work``, ``rate``, ``power``: scratch arrays like T."""
    n = T.shape[0]
    cur = T
    nxt = work
    serial = n < PARALLEL_MIN_PARTICLES
    e_held = 0.0
    e_surf = 0.0
    for s in range(nsteps):
        t = t0 + s * dt
        apply_held_temperatures(cur, t, hold_idx, hold_grp, hold_t, hold_v, hold_n)
        e_held += dt * boundary_heat_power(cur, nbr, cnt, a, heat_capacity, held_rows)
        power[:] = 0.0
        e_surf += dt * surface_heat_power(cur, t, face_particle, face_area, face_bc, bc_kind, tab_t, tab_v,
                                          tab_n, power)
        for i in range(n):
            rate[i] = src[i] + power[i] / heat_capacity[i]
        if serial:
            _explicit_step_serial(cur, nxt, nbr, a, rate, dt)
        else:
            _explicit_step(cur, nxt, nbr, a, rate, dt)
        cur, nxt = nxt, cur
    if nsteps % 2 == 1:
        T[:] = cur
    apply_held_temperatures(T, t0 + nsteps * dt, hold_idx, hold_grp, hold_t, hold_v, hold_n)
    return e_held, e_surf
