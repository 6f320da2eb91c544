"""Argument groups of the solid-mechanics step kernels (``kernels.solid.mechanical_step``,
``kernels.solid_step.leapfrog_step``, ``kernels.quasi_static.relax_kinetic_damping``), by
physics meaning. Each namedtuple class fixes its group's field order and names.

The step kernels take each group as a **plain tuple** and name its fields inside with
``Group(*group)`` (resolved at compile time, no run-time cost). Plain tuples at the Python
boundary because numba's dispatcher types a tuple of arrays in C but a namedtuple in Python:
per call of a 45-argument kernel, 2.5 us flat, 4.0 us as plain-tuple groups, 9.1 us as
namedtuple groups (docs/benchmarks.md, "Kernel argument groups"). So a caller builds a group
by name and strips the class once: ``tuple(SolidMaterial(mass=..., ...))``.

The per-term kernels the steps call (``pack_stress_state``, the momentum and continuity
passes, the stress update) keep flat argument lists: they are the vectorised loops, and
their arguments are what each loop reads.
"""
from collections import namedtuple

import numpy as np
from numba import njit

# Evolving per-particle state, advanced in place by a step (sphsolver.coupled.CoupledState):
# x, v (N, 3) positions and half-step velocities (unused components zero), rho (N,), deviatoric
# stress S and accumulated small strain (N, 3, 3), temperature T (N,), plastic flag (N,) int8,
# equivalent plastic strain eps_p (N,).
SolidState = namedtuple("SolidState", "x v rho S strain T plastic eps_p")

# Per-particle constants: mech (N,) bool (mechanical particle), mass, reference density rho0,
# bulk modulus K, expansion alpha, reference temperature T0, Young's modulus E, Poisson ratio
# nu, shear modulus mu, specific heat c_v, yield stress, model (0 elastic, 1 nonlinear elastic,
# 2 elastic-perfectly plastic) with the nonlinear coefficients nl_a, nl_b, and the
# thermoelastic coefficient te_coef = 3 K alpha T0/(rho c) (0 where T is held).
SolidMaterial = namedtuple("SolidMaterial",
                           "mech mass rho0 K alpha T0 E nu mu c_v yield_stress model nl_a nl_b te_coef")

# Neighbour slots (N, width) int32 and counts (N,): the fused step loops over all slots (slots
# past cnt[i] hold i itself and add zero), the reference kernels over the first cnt[i].
Neighbours = namedtuple("Neighbours", "nbr cnt")

# Scheme parameters: smoothing length h, dimension, corrected velocity gradient (bool), lattice
# normalisation gnorm of the momentum sum's grad W (1 = paper), particle (bool: the momentum
# sum's stress is corrected with each particle's own M_i^-1, gnorm then normalises only the
# viscosity and artificial pressure), viscosity beta1, beta2,
# artificial pressure gamma with its exponent nbar and W(dx) w_dp, mass-proportional damping
# [1/s], inertia scaling s_m, and the body-force acceleration gravity (3,) [m/s^2].
SchemeParams = namedtuple("SchemeParams", "h dim correct gnorm particle beta1 beta2 gamma nbar w_dp damping s_m gravity")

# Prescribed velocity components: fixed_mask (N, 3) bool, fixed_v (N, 3) [m/s], any_fixed (bool:
# False skips the mask in the kick).
VelocityBC = namedtuple("VelocityBC", "fixed_mask fixed_v any_fixed")

# J2 return of the elastic-perfectly plastic particles (model 2): deferred (bool: False, the
# return at every step; True, S holds a load increment's elastic trial stress, and the stress
# the forces see is the return integrated along the straight path from the increment's start
# S_base (N, 3, 3) to S, exactly (substeps 0) or in ``substeps`` equal pieces, each radially
# returned: the quasi-static driver's return mapping), S_base and substeps (int >= 0; unused
# when not deferred);
# frozen_B (bool) and B (N, 6: b00 b01 b02 b11 b12 b22): the momentum sum's per-particle
# correction B_i read from B instead of recomputed at each step (the quasi-static relaxation
# refreshes B once per ``relax_kinetic_damping`` call, from the positions at its start).
ReturnMapping = namedtuple("ReturnMapping", "deferred S_base substeps frozen_B B")


def step_return_mapping():
    """The ReturnMapping group of a step that returns at every step (the dynamic solver), as a
    plain tuple."""
    return tuple(ReturnMapping(deferred=False, S_base=np.zeros((1, 3, 3)), substeps=1, frozen_B=False,
                               B=np.zeros((1, 6))))


# Work arrays and outputs of the fused step (contents on return: acc = a^n, drho/dt, l and
# -div v of the step): packed momentum rows P and kinematics rows Q (kernels.solid_step
# work_arrays), acc (N, 3), drho (N,), L (N, 3, 3), te_sum (N,). Thermal-only rows must start
# zeroed (the fused kernels never write them).
FusedScratch = namedtuple("FusedScratch", "P Q acc drho L te_sum")

# Work arrays and outputs of the reference step: pressure p (N,), Cauchy stress sigma (N, 3, 3),
# thermal stress sigma_th (N,), wave speed cs (N,), acc, drho, L, te_sum as above, and a
# (N, 3, 3) per-particle scratch for the stress rate, and A (N, 3, 3) the corrected stress over
# rho^2 of the momentum sum (kernels.solid.corrected_stress_over_rho2).
ReferenceScratch = namedtuple("ReferenceScratch", "p sigma sigma_th cs acc drho L te_sum rate A")


@njit(cache=True)
def without_damping(scheme):
    """``scheme`` with the mass-proportional damping set to 0 (as a SchemeParams)."""
    sp = SchemeParams(*scheme)
    return SchemeParams(h=sp.h, dim=sp.dim, correct=sp.correct, gnorm=sp.gnorm, particle=sp.particle, beta1=sp.beta1,
                        beta2=sp.beta2, gamma=sp.gamma, nbar=sp.nbar, w_dp=sp.w_dp, damping=0.0,
                        s_m=sp.s_m, gravity=sp.gravity)
