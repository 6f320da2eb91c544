"""Quasi-static mechanics kernels: dynamic relaxation with kinetic damping on the solver's own
discrete momentum balance (``kernels.solid_step.leapfrog_step``), and the equilibrium
residual of that balance. SI units.

Kinetic damping (Cundall 1976; Topping & Khan): the explicit leapfrog of the solid is run in
pseudo-time from rest; whenever the total kinetic energy sum_i m_i |v_i|^2 / 2 passes a peak,
every velocity is set to zero. The state then descends the strain energy until the
discrete momentum balance sum_j m_j (sigma_i/rho_i^2 + sigma_j/rho_j^2 - Pi_ij I) grad_i W_ij
+ g = 0 holds. Because the relaxation integrates the same rate equations (continuity,
corrected velocity gradient, Jaumann, thermoelastic temperature term) along its pseudo-time
path, the equilibrium it reaches carries the same stress update and the same zero-energy-mode
control (the artificial viscosity) as the explicit solver; the thermoelastic term integrates to
3 K alpha T0/(rho c) (-Delta tr eps), i.e. it comes from the strain increment of the macro-step.

Plasticity is the one place where the pseudo-time path must not matter: a relaxation
overshoots its equilibrium, and a J2 return at every pseudo-step turns the overshoot into
plastic flow that the slow load never makes (a load-path error of 20 % of the von Mises peak
on the insulation plates: docs/speed-accuracy.md). With the deferred return (``ReturnMapping``
deferred, the default ``return_mapping: increment``) S holds the increment's elastic trial
stress, the forces are those of its return integrated along the increment's straight stress
path (``kernels.solid_step.increment_return``), and ``commit_return`` books it once the
increment is in equilibrium: the return mapping of an implicit solver, whose equilibrium
depends on the increment's end state only.
"""
import math

from numba import njit, prange

from .solid_args import (Neighbours, ReturnMapping, SchemeParams, SolidMaterial, SolidState, VelocityBC,
                         without_damping)
from .solid_step import increment_return, leapfrog_step, momentum_corrections, store_symmetric


@njit(cache=True, parallel=True, fastmath=True)
def kinetic_energy(v, mass):
    """sum_i m_i |v_i|^2 / 2 [J per unit depth^(3-d)] over (N, 3) velocities."""
    n = v.shape[0]
    e = 0.0
    for i in prange(n):
        e += 0.5 * mass[i] * (v[i, 0] * v[i, 0] + v[i, 1] * v[i, 1] + v[i, 2] * v[i, 2])
    return e


@njit(cache=True)
def relax_kinetic_damping(state, material, neighbours, scheme, bc, dt, scratch, ret, nsteps, ke_prev,
                          kinetic_damping=True):
    """``nsteps`` leapfrog steps (``leapfrog_step``'s groups; the mass-proportional damping of
    ``scheme`` is not applied) with kinetic damping: after a step whose kinetic energy is below
    the previous one, all velocities are zeroed.
    Returns (kinetic energy after the last step, number of resets). ``ke_prev``: the kinetic
    energy before the first step (0 when starting from rest). ``kinetic_damping`` False:
    plain explicit dynamics (the artificial viscosity the only damping). ``ret``: the
    ReturnMapping group (deferred: S is the load increment's elastic trial stress, the forces
    are those of its return, booked by ``commit_return`` once the increment is in equilibrium;
    frozen_B: the momentum correction B_i is computed once here, at the positions of the first
    step, and held over the ``nsteps`` steps)."""
    resets = 0
    undamped = without_damping(scheme)
    st = SolidState(*state)
    mat = SolidMaterial(*material)
    v, mass = st.v, mat.mass
    b = VelocityBC(*bc)
    rm = ReturnMapping(*ret)
    sp = SchemeParams(*scheme)
    if rm.frozen_B and sp.particle:
        momentum_corrections(st.x, st.rho, mass, mat.mech, b.fixed_mask, Neighbours(*neighbours).nbr, sp.h, sp.dim,
                             sp.gnorm, rm.B)
    n = v.shape[0]
    for s in range(nsteps):
        leapfrog_step(state, material, neighbours, undamped, bc, dt, scratch, ret)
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


@njit(cache=True, parallel=True, fastmath=True)
def returned_stress(S, S_base, substeps, yield_stress, model, out):
    """The increment's return (``kernels.solid_step.increment_return``) of the trial deviatoric
    stresses S (N, 3, 3) [Pa] from S_base into ``out`` for the elastic-perfectly plastic
    particles (model 2); S for the others."""
    n = S.shape[0]
    for i in prange(n):
        if model[i] == 2:
            s00, s11, s22, s01, s02, s12, _ = increment_return(S, S_base, yield_stress[i], substeps, i)
            store_symmetric(out, i, s00, s11, s22, s01, s02, s12)
        else:
            for a in range(3):
                for b in range(3):
                    out[i, a, b] = S[i, a, b]


@njit(cache=True, parallel=True, fastmath=True)
def commit_return(S, S_base, substeps, eps_p, plastic, mu, yield_stress, model):
    """End of a load increment (return mapping of J2 perfect plasticity over the increment):
    the trial stress S of the increment, at equilibrium, is replaced in place by its return
    from S_base (``increment_return``), the equivalent plastic strain grows by
    sum_k (sigma_eq,k - sigma_y) / (3 mu) and the plastic flag is set; then S_base = S, the
    next increment's start. Returns the number of particles that yielded in the increment."""
    n = S.shape[0]
    count = 0
    for i in prange(n):
        if model[i] == 2:
            s00, s11, s22, s01, s02, s12, flow = increment_return(S, S_base, yield_stress[i], substeps, i)
            if flow > 0.0:
                store_symmetric(S, i, s00, s11, s22, s01, s02, s12)
                eps_p[i] += flow / (3.0 * mu[i])
                plastic[i] = 1
                count += 1
        for a in range(3):
            for b in range(3):
                S_base[i, a, b] = S[i, a, b]
    return count


@njit(cache=True)
def relaxation_check(sigma, sigma_th, res, x, x_build, S, dim):
    """One pass over the state for the relaxation's check: (largest in-plane |sigma| [Pa],
    largest |thermal stress| [Pa], largest out-of-balance force density ``res`` [N/m^3],
    largest displacement since the neighbour build [m], all of x and S finite)."""
    n = x.shape[0]
    s_max = 0.0
    th_max = 0.0
    r_max = 0.0
    d2_max = 0.0
    finite = True
    for i in range(n):
        for a in range(dim):
            for b in range(dim):
                s_max = max(s_max, abs(sigma[i, a, b]))
        th_max = max(th_max, abs(sigma_th[i]))
        r_max = max(r_max, res[i])
        d2 = 0.0
        for a in range(3):
            d = x[i, a] - x_build[i, a]
            d2 += d * d
            if not math.isfinite(x[i, a]):
                finite = False
            for b in range(3):
                if not math.isfinite(S[i, a, b]):
                    finite = False
        d2_max = max(d2_max, d2)
    return s_max, th_max, r_max, math.sqrt(d2_max), finite
