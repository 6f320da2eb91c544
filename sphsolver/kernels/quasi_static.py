"""Quasi-static mechanics kernels: dynamic relaxation with kinetic damping on the solver's own
discrete momentum balance (``kernels.solid_step.leapfrog_step``), and the equilibrium
residual of that balance. SI units.

Kinetic damping (Cundall 1976; Topping & Khan): the explicit leapfrog of the solid is run in
pseudo-time from rest; whenever the total kinetic energy sum_i m_i |v_i|^2 / 2 passes a peak,
every velocity is set to zero. The state then descends the strain energy until the
discrete momentum balance sum_j m_j (sigma_i/rho_i^2 + sigma_j/rho_j^2 - Pi_ij I) grad_i W_ij
+ g = 0 holds. Because the relaxation integrates the same rate equations (continuity,
corrected velocity gradient, Jaumann, J2 radial return, thermoelastic temperature term)
along its pseudo-time path, the equilibrium it reaches carries the same stress update and
the same zero-energy-mode control (the artificial viscosity) as the explicit solver; the
thermoelastic term integrates to 3 K alpha T0/(rho c) (-Delta tr eps), i.e. it comes from the
strain increment of the macro-step.
"""
import math

from numba import njit, prange

from .solid_args import SolidMaterial, SolidState, VelocityBC, without_damping
from .solid_step import leapfrog_step


@njit(cache=True, parallel=True, fastmath=True)
def kinetic_energy(v, mass):
    """sum_i m_i |v_i|^2 / 2 [J per unit depth^(3-d)] over (N, 3) velocities."""
    n = v.shape[0]
    e = 0.0
    for i in prange(n):
        e += 0.5 * mass[i] * (v[i, 0] * v[i, 0] + v[i, 1] * v[i, 1] + v[i, 2] * v[i, 2])
    return e


@njit(cache=True)
def relax_kinetic_damping(state, material, neighbours, scheme, bc, dt, scratch, nsteps, ke_prev,
                          kinetic_damping=True):
    """``nsteps`` leapfrog steps (``leapfrog_step``'s groups; the mass-proportional damping of
    ``scheme`` is not applied) with kinetic damping: after a step whose kinetic energy is below
    the previous one, all velocities are zeroed.
    Returns (kinetic energy after the last step, number of resets). ``ke_prev``: the kinetic
    energy before the first step (0 when starting from rest). ``kinetic_damping`` False:
    plain explicit dynamics (the artificial viscosity the only damping)."""
    resets = 0
    undamped = without_damping(scheme)
    v, mass = SolidState(*state).v, SolidMaterial(*material).mass
    b = VelocityBC(*bc)
    n = v.shape[0]
    for s in range(nsteps):
        leapfrog_step(state, material, neighbours, undamped, bc, dt, scratch)
        if not kinetic_damping:
            continue
        ke = kinetic_energy(v, mass)
        if ke < ke_prev:
            for i in range(n):
                for d in range(3):
                    if not (b.any_fixed and b.fixed_mask[i, d]):
                        v[i, d] = 0.0
            ke_prev = 0.0
            resets += 1
        else:
            ke_prev = ke
    return ke_prev, resets


@njit(cache=True, parallel=True, fastmath=True)
def force_residual(acc, rho, s_m, fixed_mask, out):
    """Out-of-balance force density |f_i| = rho_i s_m |a_i| [N/m^3] of each particle's free
    components (``acc`` evaluated at rest: elastic, thermal and body-force terms only)."""
    n = acc.shape[0]
    for i in prange(n):
        s = 0.0
        for d in range(3):
            if not fixed_mask[i, d]:
                s += acc[i, d] * acc[i, d]
        out[i] = rho[i] * s_m * math.sqrt(s)
