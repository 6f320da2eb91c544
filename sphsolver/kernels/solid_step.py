"""The TMC-SPH leapfrog step as fused, dimension-specialised numba kernels (the hot path).

Same equations as ``kernels.solid`` (paper Sec. 3; see that module's header for the list),
which stays the readable per-term reference that the analytical tests drive; this module
reorganises the work of one mechanical step for speed and is tested against the reference
composition to round-off (tests/sph/test_solid_step.py). SI units throughout.

Why it is faster (docs/benchmarks.md, "coupled step"):
* **Packed neighbour data.** Before each pair pass the fields a neighbour j contributes are
  copied into one row per particle: the corrected stress sigma B/rho^2, wave speed, density, mass for the momentum
  pass (``pack_stress_state``); position, half-step velocity, mass, volume for the
  continuity pass (written by the momentum pass's tail). The 1/rho_j^2 division leaves the pair loop and a neighbour's data sit
  in one or two cache lines.
* **Branch-free, fixed-trip pair loops** over all neighbour slots. Slots past ``cnt[i]``
  hold ``i`` itself and contribute exactly zero (x_ii = 0); pairs in the skin beyond h get
  (1 - q) clamped to 0; thermal-only neighbours carry zero mass and volume; the viscosity
  switch v_ij.x_ij < 0 is min(v_ij.x_ij, 0). LLVM then vectorises the loops (AVX gathers).
* **2D/1D kernels without the z components** (plane strain: sigma_zz, sigma_xz, sigma_yz do
  not enter the in-plane momentum; l has no z row or column), a general 3D kernel.
* **Thermal-only particles are skipped**: their rows of the packed arrays, accelerations,
  velocity gradients and rates are never written and must start zeroed (``work_arrays``,
  the system's arrays); zero mass and volume rows are what a neighbour list that includes
  them reads. (Their velocity is zero: only the drift x += dt v runs for them.)
* **Fusion.** EOS, thermal stress and wave speed are computed while packing; the kick and
  the kinematics rows are the tail of the momentum pass; the Jaumann stress update (explicit formulas for the symmetric
  S), the density, thermoelastic temperature and position updates are the tail of the
  continuity pass. Each tail touches only particle i's own state, and the neighbours read
  the packed copies, so fusing does not change any result.
"""
import math

import numpy as np
from numba import njit, prange

from .lucy import lucy_alpha
from .solid import gradient_correction_inverse, sym3_inverse_times
from .solid_args import FusedScratch, Neighbours, ReturnMapping, SchemeParams, SolidMaterial, SolidState, VelocityBC

# packed momentum rows: x, v, A = sigma B/rho^2 (full: not symmetric with the particle correction), |p|/rho^2, c, rho, m
# (m = 0 if thermal-only)
MOM_WIDTH_2D = 12   # x0 x1 v0 v1 a00 a11 a01 ap c rho m a10    (a = sigma B / rho^2)
MOM_WIDTH_3D = 20   # x0 x1 x2 v0 v1 v2 a00 a11 a22 a01 a02 a12 ap c rho m a10 a20 a21 (pad)
# packed kinematics rows: x, v, m, V (both 0 if thermal-only)
KIN_WIDTH_2D = 6    # x0 x1 v0 v1 m V
KIN_WIDTH_3D = 8    # x0 x1 x2 v0 v1 v2 m V


@njit(cache=True, inline="always")
def radial_return(s00, s11, s22, s01, s02, s12, yield_stress):
    """J2 radial return of one deviatoric stress (six components [Pa]) to the yield surface
    sigma_eq = sqrt(3/2 S:S) = sigma_y of an elastic-perfectly plastic material. Returns the six
    components and sigma_eq - sigma_y (0 inside the surface; the equivalent plastic strain grows
    by it over 3 mu)."""
    seq = math.sqrt(1.5 * (s00 * s00 + s11 * s11 + s22 * s22 + 2.0 * (s01 * s01 + s02 * s02 + s12 * s12)))
    if seq > yield_stress:
        sc = yield_stress / seq
        return s00 * sc, s11 * sc, s22 * sc, s01 * sc, s02 * sc, s12 * sc, seq - yield_stress
    return s00, s11, s22, s01, s02, s12, 0.0


@njit(cache=True, inline="always")
def store_symmetric(out, i, s00, s11, s22, s01, s02, s12):
    """Write six components into the symmetric (N, 3, 3) tensor ``out`` at row i."""
    out[i, 0, 0] = s00; out[i, 1, 1] = s11; out[i, 2, 2] = s22
    out[i, 0, 1] = s01; out[i, 1, 0] = s01
    out[i, 0, 2] = s02; out[i, 2, 0] = s02
    out[i, 1, 2] = s12; out[i, 2, 1] = s12


@njit(cache=True, inline="always")
def straight_path_return(b00, b11, b22, b01, b02, b12, t00, t11, t22, t01, t02, t12, yield_stress):
    """The exact solution of J2 perfect plasticity (associated flow, elastic-perfectly plastic)
    along the straight deviatoric trial path from b (the increment's start, inside or on the
    yield sphere |s| = R = sqrt(2/3) sigma_y, |s|^2 = s:s) to the trial t [Pa]; the limit of
    ``increment_return``'s pieces as their number grows (tests/sph/test_return_mapping.py).

    Elastic until the path leaves the sphere, at s1 = b + tau1 (t - b), tau1 the root in [0, 1]
    of |b + tau (t - b)|^2 = R^2 (none: the whole path is elastic). From there the flow rule
    ds = Delta dtau - (s:Delta / R^2) s dtau keeps s on the sphere, in the plane of s1 and
    n = Delta/|Delta|, and the angle theta to n obeys d theta = -(|Delta|/R) sin theta dtau:
    tan(theta/2) = tan(theta1/2) e^(-D/R), D = (1 - tau1) |Delta|. With u = tan(theta/2) and
    w = s1 - (s1:n) n (|w| = R sin theta1), the end stress is R cos(theta) n +
    2 e^(-D/R) w / ((1 + cos theta1)(1 + u^2)) (no division by sin theta1: proportional
    loading, w = 0, is the same formula), and sum (sigma_eq - sigma_y) (the equivalent
    plastic strain times 3 mu) is sigma_y ln(sin theta1 / sin theta) = sigma_y (D/R +
    ln((1 + u^2)/(1 + u1^2))). A start outside the sphere (round-off) is first radially
    returned. Returns the six components and that sum."""
    R2 = yield_stress * yield_stress / 1.5
    bb = b00 * b00 + b11 * b11 + b22 * b22 + 2.0 * (b01 * b01 + b02 * b02 + b12 * b12)
    flow = 0.0
    if bb > R2:
        sc = math.sqrt(R2 / bb)
        flow = yield_stress * (1.0 / sc - 1.0)
        b00 *= sc; b11 *= sc; b22 *= sc; b01 *= sc; b02 *= sc; b12 *= sc
        bb = R2
    d00 = t00 - b00; d11 = t11 - b11; d22 = t22 - b22; d01 = t01 - b01; d02 = t02 - b02; d12 = t12 - b12
    dd = d00 * d00 + d11 * d11 + d22 * d22 + 2.0 * (d01 * d01 + d02 * d02 + d12 * d12)
    bd = b00 * d00 + b11 * d11 + b22 * d22 + 2.0 * (b01 * d01 + b02 * d02 + b12 * d12)
    tt = t00 * t00 + t11 * t11 + t22 * t22 + 2.0 * (t01 * t01 + t02 * t02 + t12 * t12)
    if tt <= R2 or dd <= 0.0:
        return t00, t11, t22, t01, t02, t12, flow
    tau1 = (math.sqrt(max(bd * bd - dd * (bb - R2), 0.0)) - bd) / dd
    tau1 = min(max(tau1, 0.0), 1.0)
    R = math.sqrt(R2)
    dn = math.sqrt(dd)
    # the exit point s1 and its split along n and across it
    s00 = b00 + tau1 * d00; s11 = b11 + tau1 * d11; s22 = b22 + tau1 * d22
    s01 = b01 + tau1 * d01; s02 = b02 + tau1 * d02; s12 = b12 + tau1 * d12
    c1 = (s00 * d00 + s11 * d11 + s22 * d22 + 2.0 * (s01 * d01 + s02 * d02 + s12 * d12)) / (dn * R)   # cos theta1
    c1 = min(max(c1, 0.0), 1.0)                       # >= 0 where a path leaves the sphere (round-off)
    a = c1 * R / dn                                   # s1:n n = a Delta
    w00 = s00 - a * d00; w11 = s11 - a * d11; w22 = s22 - a * d22
    w01 = s01 - a * d01; w02 = s02 - a * d02; w12 = s12 - a * d12
    D = (1.0 - tau1) * dn
    e = math.exp(-D / R)
    u1sq = max(1.0 - c1, 0.0) / (1.0 + c1)          # tan^2(theta1/2) = (1 - cos)/(1 + cos)
    usq = u1sq * e * e
    cth = (1.0 - usq) / (1.0 + usq)
    fn = R * cth / dn                                 # coefficient of Delta
    fw = 2.0 * e / ((1.0 + c1) * (1.0 + usq))         # coefficient of w
    flow += yield_stress * (D / R + math.log((1.0 + usq) / (1.0 + u1sq)))
    return (fn * d00 + fw * w00, fn * d11 + fw * w11, fn * d22 + fw * w22, fn * d01 + fw * w01,
            fn * d02 + fw * w02, fn * d12 + fw * w12, flow)


@njit(cache=True, inline="always")
def increment_return(S, S_base, yield_stress, substeps, i):
    """J2 perfect plasticity integrated along the straight deviatoric-stress path of a load
    increment, from the increment's start S_base[i] to its elastic trial S[i]: exactly
    (``straight_path_return``) when ``substeps`` is 0, else in ``substeps`` equal pieces each
    radially returned (1: the backward-Euler return of the whole increment; the pieces converge
    to the exact path at first order). Returns the six components s00 s11 s22 s01 s02 s12 [Pa]
    and sum_k (sigma_eq,k - sigma_y) [Pa] (the equivalent plastic strain grows by it over 3 mu).

    A path whose two ends lie inside the yield surface lies inside it (the surface is
    convex): it is elastic, and the trial is returned as it is, without the pieces (most
    particles of a plastic scene in most increments)."""
    b00 = S_base[i, 0, 0]; b11 = S_base[i, 1, 1]; b22 = S_base[i, 2, 2]
    b01 = S_base[i, 0, 1]; b02 = S_base[i, 0, 2]; b12 = S_base[i, 1, 2]
    t00 = S[i, 0, 0]; t11 = S[i, 1, 1]; t22 = S[i, 2, 2]
    t01 = S[i, 0, 1]; t02 = S[i, 0, 2]; t12 = S[i, 1, 2]
    y2 = yield_stress * yield_stress / 1.5
    if (t00 * t00 + t11 * t11 + t22 * t22 + 2.0 * (t01 * t01 + t02 * t02 + t12 * t12) <= y2 and
            b00 * b00 + b11 * b11 + b22 * b22 + 2.0 * (b01 * b01 + b02 * b02 + b12 * b12) <= y2):
        return t00, t11, t22, t01, t02, t12, 0.0
    if substeps == 0:
        return straight_path_return(b00, b11, b22, b01, b02, b12, t00, t11, t22, t01, t02, t12, yield_stress)
    f = 1.0 / substeps
    d00 = (t00 - b00) * f; d11 = (t11 - b11) * f; d22 = (t22 - b22) * f
    d01 = (t01 - b01) * f; d02 = (t02 - b02) * f; d12 = (t12 - b12) * f
    flow = 0.0
    for k in range(substeps):
        b00, b11, b22, b01, b02, b12, f_k = radial_return(b00 + d00, b11 + d11, b22 + d22, b01 + d01, b02 + d02,
                                                          b12 + d12, yield_stress)
        flow += f_k
    return b00, b11, b22, b01, b02, b12, flow


@njit(cache=True, parallel=True, fastmath=True, error_model="numpy")
def pack_stress_state(x, v, rho, mass, S, T, rho0, K, alpha, T0, E, c_v, mech, s_m, wide, P,
                      nbr, h, dim, particle, gnorm, held, yield_stress, model, deferred_return, S_base, substeps,
                      frozen_B, B):
    """Cauchy stress sigma = S - [K (rho/rho0 - 1) + 3 K alpha (T - T0)] I (paper EOS and
    thermal term) as A = sigma B / rho^2 (B = M_i^-1, the particle's gradient correction, when
    ``particle``; else gnorm I: see ``kernels.solid.corrected_stress_over_rho2``), the adiabatic
    wave speed c = sqrt([E + (3 K alpha)^2 T0/(rho c_v)]/(rho s_m)) and |p|/rho^2, packed per
    particle (particles with a prescribed velocity, ``held``: the mean B of their free neighbours). ``wide``
    False: the 2D layout (MOM_WIDTH_2D), True: 3D (MOM_WIDTH_3D). ``deferred_return``: S holds the
    elastic trial stress of a load increment (``advance_particles`` with ``deferred_return``) and
    the stress packed for the elastic-perfectly plastic particles (model 2) is its return,
    ``increment_return`` from S_base in ``substeps`` pieces. ``frozen_B``: B_i is read from
    ``B`` (N, 6; ``momentum_corrections``) instead of computed here (one neighbour sweep less)."""
    n = x.shape[0]
    width = nbr.shape[1]
    kfac = 12.0 * lucy_alpha(h, dim) / (h * h)
    inv_h = 1.0 / h
    for i in prange(n):
        if not mech[i]:
            continue            # thermal-only rows stay zero (m = 0: no contribution)
        if rho[i] > 0.0:
            ri2 = 1.0 / (rho[i] * rho[i])
            p = K[i] * (rho[i] / rho0[i] - 1.0)
            te = 3.0 * K[i] * alpha[i]
            iso = p + te * (T[i] - T0[i])
            c = math.sqrt((E[i] + te * te * T0[i] / (rho[i] * c_v[i])) / (rho[i] * s_m))
            m = mass[i]
        else:
            ri2 = 0.0
            p = 0.0
            iso = 0.0
            c = 0.0
            m = 0.0
        if particle and frozen_B:
            b00 = B[i, 0]; b01 = B[i, 1]; b02 = B[i, 2]; b11 = B[i, 3]; b12 = B[i, 4]; b22 = B[i, 5]
        elif particle:
            b00, b01, b02, b11, b12, b22 = gradient_correction_inverse(x, rho, mass, mech, held, nbr, width, i, h,
                                                                       dim, kfac, inv_h, gnorm)
        else:
            b00 = gnorm; b01 = 0.0; b02 = 0.0; b11 = gnorm; b12 = 0.0; b22 = gnorm
        if deferred_return and model[i] == 2:          # the increment's return of the trial S
            r00, r11, r22, r01, r02, r12, _ = increment_return(S, S_base, yield_stress[i], substeps, i)
        else:
            r00 = S[i, 0, 0]; r11 = S[i, 1, 1]; r22 = S[i, 2, 2]
            r01 = S[i, 0, 1]; r02 = S[i, 0, 2]; r12 = S[i, 1, 2]
        s00 = (r00 - iso) * ri2
        s11 = (r11 - iso) * ri2
        s01 = r01 * ri2
        if wide:
            s22 = (r22 - iso) * ri2
            s02 = r02 * ri2
            s12 = r12 * ri2
            P[i, 0] = x[i, 0]; P[i, 1] = x[i, 1]; P[i, 2] = x[i, 2]
            P[i, 3] = v[i, 0]; P[i, 4] = v[i, 1]; P[i, 5] = v[i, 2]
            P[i, 6] = s00 * b00 + s01 * b01 + s02 * b02           # a00
            P[i, 7] = s01 * b01 + s11 * b11 + s12 * b12           # a11
            P[i, 8] = s02 * b02 + s12 * b12 + s22 * b22           # a22
            P[i, 9] = s00 * b01 + s01 * b11 + s02 * b12           # a01
            P[i, 10] = s00 * b02 + s01 * b12 + s02 * b22          # a02
            P[i, 11] = s01 * b02 + s11 * b12 + s12 * b22          # a12
            P[i, 12] = abs(p) * ri2
            P[i, 13] = c
            P[i, 14] = rho[i]
            P[i, 15] = m
            P[i, 16] = s01 * b00 + s11 * b01 + s12 * b02          # a10
            P[i, 17] = s02 * b00 + s12 * b01 + s22 * b02          # a20
            P[i, 18] = s02 * b01 + s12 * b11 + s22 * b12          # a21
            P[i, 19] = 0.0
        else:
            # plane strain / 1D: the in-plane block of sigma B (B's z row and column do not enter)
            P[i, 0] = x[i, 0]; P[i, 1] = x[i, 1]
            P[i, 2] = v[i, 0]; P[i, 3] = v[i, 1]
            P[i, 4] = s00 * b00 + s01 * b01                       # a00
            P[i, 5] = s01 * b01 + s11 * b11                       # a11
            P[i, 6] = s00 * b01 + s01 * b11                       # a01
            P[i, 7] = abs(p) * ri2
            P[i, 8] = c
            P[i, 9] = rho[i]
            P[i, 10] = m
            P[i, 11] = s01 * b00 + s11 * b01                      # a10


@njit(cache=True, parallel=True, fastmath=True, error_model="numpy")
def momentum_corrections(x, rho, mass, mech, held, nbr, h, dim, gnorm, out):
    """The momentum sum's per-particle correction B_i (``gradient_correction_inverse``) of every
    mechanical particle at the positions x, as rows b00 b01 b02 b11 b12 b22 of ``out`` (N, 6),
    for steps with a frozen B (``ReturnMapping.frozen_B``)."""
    n = x.shape[0]
    width = nbr.shape[1]
    kfac = 12.0 * lucy_alpha(h, dim) / (h * h)
    inv_h = 1.0 / h
    for i in prange(n):
        if not mech[i]:
            continue
        b00, b01, b02, b11, b12, b22 = gradient_correction_inverse(x, rho, mass, mech, held, nbr, width, i, h,
                                                                   dim, kfac, inv_h, gnorm)
        out[i, 0] = b00; out[i, 1] = b01; out[i, 2] = b02
        out[i, 3] = b11; out[i, 4] = b12; out[i, 5] = b22


@njit(cache=True, parallel=True, fastmath=True, error_model="numpy")
def momentum_and_kick_2d(P, nbr, mech, h, dim, beta1, beta2, gamma, nbar, w_dp, gravity, damping, s_m,
                         v, fixed_mask, fixed_v, any_fixed, dt, acc, Q, gnorm=1.0):
    """Momentum equation (paper), 1D/2D: dv_i/dt = sum_j m_j (A_i + A_j - gnorm (Pi_ij + P^a_ij) I)
    grad_i W_ij + g with A = sigma B / rho^2 packed by ``pack_stress_state`` (B = gnorm I: the
    paper's sigma/rho^2 sum with the lattice normalisation), with inertia scaling s_m (elastic and artificial
    pressure terms and g over s_m, viscosity and damping -damping v_i not: a mechanics-only
    mass scaling), then the kick and particle i's kinematics row ``Q`` (KIN_WIDTH_2D) for
    the continuity pass. ``P``: MOM_WIDTH_2D rows from ``pack_stress_state``."""
    n = P.shape[0]
    w = nbr.shape[1]
    alpha_d = lucy_alpha(h, dim)
    kfac = 12.0 * alpha_d / (h * h)           # stress: A carries the correction; gnorm: Pi and P^a
    inv_h = 1.0 / h
    eps_h2 = 0.01 * h * h
    inv_s = 1.0 / s_m
    b1 = beta1 * s_m
    b2 = beta2 * s_m
    use_ap = gamma > 0.0
    for i in prange(n):
        if not mech[i]:
            continue            # thermal-only: acc, v and the Q row stay zero
        a0 = 0.0
        a1 = 0.0
        xi0 = P[i, 0]; xi1 = P[i, 1]
        vi0 = P[i, 2]; vi1 = P[i, 3]
        si00 = P[i, 4]; si11 = P[i, 5]; si01 = P[i, 6]; si10 = P[i, 11]
        api = P[i, 7]; ci = P[i, 8]; rhoi = P[i, 9]
        # two loops: the artificial-pressure power inside a branch stops vectorisation
        if use_ap:
            for k in range(w):
                j = nbr[i, k]
                xij0 = xi0 - P[j, 0]
                xij1 = xi1 - P[j, 1]
                r2 = xij0 * xij0 + xij1 * xij1
                q = math.sqrt(r2) * inv_h
                omq = max(1.0 - q, 0.0)
                f = -kfac * omq * omq * P[j, 10]          # m_j (dW/dr)/r, 0 beyond h
                vx = min((vi0 - P[j, 2]) * xij0 + (vi1 - P[j, 3]) * xij1, 0.0)
                # Pi_ij = (-b1 cbar mu + b2 mu^2)/rhobar, mu = h vx/d: one division
                hv = h * vx
                d = r2 + eps_h2
                iso = hv * (b2 * hv - b1 * 0.5 * (ci + P[j, 8]) * d) / (d * d * 0.5 * (rhoi + P[j, 9]))
                fw = alpha_d * (1.0 + 3.0 * q) * omq * omq * omq / w_dp
                iso += gamma * (api + P[j, 7]) * fw ** nbar
                iso *= gnorm
                s00 = si00 + P[j, 4] - iso
                s11 = si11 + P[j, 5] - iso
                s01 = si01 + P[j, 6]
                s10 = si10 + P[j, 11]
                a0 += f * (s00 * xij0 + s01 * xij1)
                a1 += f * (s10 * xij0 + s11 * xij1)
        else:
            for k in range(w):
                j = nbr[i, k]
                xij0 = xi0 - P[j, 0]
                xij1 = xi1 - P[j, 1]
                r2 = xij0 * xij0 + xij1 * xij1
                q = math.sqrt(r2) * inv_h
                omq = max(1.0 - q, 0.0)
                f = -kfac * omq * omq * P[j, 10]          # m_j (dW/dr)/r, 0 beyond h
                vx = min((vi0 - P[j, 2]) * xij0 + (vi1 - P[j, 3]) * xij1, 0.0)
                # Pi_ij = (-b1 cbar mu + b2 mu^2)/rhobar, mu = h vx/d: one division
                hv = h * vx
                d = r2 + eps_h2
                iso = gnorm * hv * (b2 * hv - b1 * 0.5 * (ci + P[j, 8]) * d) / (d * d * 0.5 * (rhoi + P[j, 9]))
                s00 = si00 + P[j, 4] - iso
                s11 = si11 + P[j, 5] - iso
                s01 = si01 + P[j, 6]
                s10 = si10 + P[j, 11]
                a0 += f * (s00 * xij0 + s01 * xij1)
                a1 += f * (s10 * xij0 + s11 * xij1)
        a0 = (a0 + gravity[0] - damping * s_m * vi0) * inv_s
        a1 = (a1 + gravity[1] - damping * s_m * vi1) * inv_s
        acc[i, 0] = a0
        acc[i, 1] = a1
        acc[i, 2] = 0.0
        if any_fixed:           # kick: v^{n+1/2} = v^{n-1/2} + dt a^n, prescribed components imposed
            v[i, 0] = fixed_v[i, 0] if fixed_mask[i, 0] else v[i, 0] + dt * a0
            v[i, 1] = fixed_v[i, 1] if fixed_mask[i, 1] else v[i, 1] + dt * a1
        else:
            v[i, 0] += dt * a0
            v[i, 1] += dt * a1
        # kinematics rows for the continuity pass: x^n, v^{n+1/2}, m, V
        m = P[i, 10]
        Q[i, 0] = P[i, 0]; Q[i, 1] = P[i, 1]
        Q[i, 2] = v[i, 0]; Q[i, 3] = v[i, 1]
        Q[i, 4] = m; Q[i, 5] = m / P[i, 9] if m > 0.0 else 0.0


@njit(cache=True, parallel=True, fastmath=True, error_model="numpy")
def momentum_and_kick_3d(P, nbr, mech, h, dim, beta1, beta2, gamma, nbar, w_dp, gravity, damping, s_m,
                         v, fixed_mask, fixed_v, any_fixed, dt, acc, Q, gnorm=1.0):
    """As ``momentum_and_kick_2d`` with all three components (``P``: MOM_WIDTH_3D rows,
    ``Q``: KIN_WIDTH_3D)."""
    n = P.shape[0]
    w = nbr.shape[1]
    alpha_d = lucy_alpha(h, dim)
    kfac = 12.0 * alpha_d / (h * h)           # stress: A carries the correction; gnorm: Pi and P^a
    inv_h = 1.0 / h
    eps_h2 = 0.01 * h * h
    inv_s = 1.0 / s_m
    b1 = beta1 * s_m
    b2 = beta2 * s_m
    use_ap = gamma > 0.0
    for i in prange(n):
        if not mech[i]:
            continue            # thermal-only: acc, v and the Q row stay zero
        a0 = 0.0
        a1 = 0.0
        a2 = 0.0
        xi0 = P[i, 0]; xi1 = P[i, 1]; xi2 = P[i, 2]
        vi0 = P[i, 3]; vi1 = P[i, 4]; vi2 = P[i, 5]
        si00 = P[i, 6]; si11 = P[i, 7]; si22 = P[i, 8]
        si01 = P[i, 9]; si02 = P[i, 10]; si12 = P[i, 11]
        si10 = P[i, 16]; si20 = P[i, 17]; si21 = P[i, 18]
        api = P[i, 12]; ci = P[i, 13]; rhoi = P[i, 14]
        # two loops: the artificial-pressure power inside a branch stops vectorisation
        if use_ap:
            for k in range(w):
                j = nbr[i, k]
                xij0 = xi0 - P[j, 0]
                xij1 = xi1 - P[j, 1]
                xij2 = xi2 - P[j, 2]
                r2 = xij0 * xij0 + xij1 * xij1 + xij2 * xij2
                q = math.sqrt(r2) * inv_h
                omq = max(1.0 - q, 0.0)
                f = -kfac * omq * omq * P[j, 15]
                vx = min((vi0 - P[j, 3]) * xij0 + (vi1 - P[j, 4]) * xij1 + (vi2 - P[j, 5]) * xij2, 0.0)
                # Pi_ij = (-b1 cbar mu + b2 mu^2)/rhobar, mu = h vx/d: one division
                hv = h * vx
                d = r2 + eps_h2
                iso = hv * (b2 * hv - b1 * 0.5 * (ci + P[j, 13]) * d) / (d * d * 0.5 * (rhoi + P[j, 14]))
                fw = alpha_d * (1.0 + 3.0 * q) * omq * omq * omq / w_dp
                iso += gamma * (api + P[j, 12]) * fw ** nbar
                iso *= gnorm
                s00 = si00 + P[j, 6] - iso
                s11 = si11 + P[j, 7] - iso
                s22 = si22 + P[j, 8] - iso
                s01 = si01 + P[j, 9]
                s02 = si02 + P[j, 10]
                s12 = si12 + P[j, 11]
                s10 = si10 + P[j, 16]
                s20 = si20 + P[j, 17]
                s21 = si21 + P[j, 18]
                a0 += f * (s00 * xij0 + s01 * xij1 + s02 * xij2)
                a1 += f * (s10 * xij0 + s11 * xij1 + s12 * xij2)
                a2 += f * (s20 * xij0 + s21 * xij1 + s22 * xij2)
        else:
            for k in range(w):
                j = nbr[i, k]
                xij0 = xi0 - P[j, 0]
                xij1 = xi1 - P[j, 1]
                xij2 = xi2 - P[j, 2]
                r2 = xij0 * xij0 + xij1 * xij1 + xij2 * xij2
                q = math.sqrt(r2) * inv_h
                omq = max(1.0 - q, 0.0)
                f = -kfac * omq * omq * P[j, 15]
                vx = min((vi0 - P[j, 3]) * xij0 + (vi1 - P[j, 4]) * xij1 + (vi2 - P[j, 5]) * xij2, 0.0)
                # Pi_ij = (-b1 cbar mu + b2 mu^2)/rhobar, mu = h vx/d: one division
                hv = h * vx
                d = r2 + eps_h2
                iso = gnorm * hv * (b2 * hv - b1 * 0.5 * (ci + P[j, 13]) * d) / (d * d * 0.5 * (rhoi + P[j, 14]))
                s00 = si00 + P[j, 6] - iso
                s11 = si11 + P[j, 7] - iso
                s22 = si22 + P[j, 8] - iso
                s01 = si01 + P[j, 9]
                s02 = si02 + P[j, 10]
                s12 = si12 + P[j, 11]
                s10 = si10 + P[j, 16]
                s20 = si20 + P[j, 17]
                s21 = si21 + P[j, 18]
                a0 += f * (s00 * xij0 + s01 * xij1 + s02 * xij2)
                a1 += f * (s10 * xij0 + s11 * xij1 + s12 * xij2)
                a2 += f * (s20 * xij0 + s21 * xij1 + s22 * xij2)
        a0 = (a0 + gravity[0] - damping * s_m * vi0) * inv_s
        a1 = (a1 + gravity[1] - damping * s_m * vi1) * inv_s
        a2 = (a2 + gravity[2] - damping * s_m * vi2) * inv_s
        acc[i, 0] = a0
        acc[i, 1] = a1
        acc[i, 2] = a2
        if any_fixed:           # kick: v^{n+1/2} = v^{n-1/2} + dt a^n, prescribed components imposed
            v[i, 0] = fixed_v[i, 0] if fixed_mask[i, 0] else v[i, 0] + dt * a0
            v[i, 1] = fixed_v[i, 1] if fixed_mask[i, 1] else v[i, 1] + dt * a1
            v[i, 2] = fixed_v[i, 2] if fixed_mask[i, 2] else v[i, 2] + dt * a2
        else:
            v[i, 0] += dt * a0
            v[i, 1] += dt * a1
            v[i, 2] += dt * a2
        m = P[i, 15]
        Q[i, 0] = P[i, 0]; Q[i, 1] = P[i, 1]; Q[i, 2] = P[i, 2]
        Q[i, 3] = v[i, 0]; Q[i, 4] = v[i, 1]; Q[i, 5] = v[i, 2]
        Q[i, 6] = m; Q[i, 7] = m / P[i, 14] if m > 0.0 else 0.0


@njit(cache=True, parallel=True, fastmath=True, error_model="numpy")
def density_rate_and_velocity_gradient_packed(Q, rho, nbr, mech, h, dim, correct, L, drho, te_sum):
    """Second pair pass (the continuity pass), on (x^n, v^{n+1/2}) packed in ``Q`` by the
    momentum pass (KIN_WIDTH_2D rows for dim <= 2, KIN_WIDTH_3D for 3D; the pair loop without z
    components in 1D/2D); the fused form of ``kernels.solid.density_rate_and_velocity_gradient``:
    continuity drho_i/dt = sum_j m_j v_ij.grad W, velocity gradient l_i = -sum_j V_j v_ij (x)
    grad W (times M_i^-1 when ``correct``: then drho = -rho tr l, -div v = -tr l), into ``L``,
    ``drho``, ``te_sum``."""
    n = Q.shape[0]
    w = nbr.shape[1]
    kfac = 12.0 * lucy_alpha(h, dim) / (h * h)
    inv_h = 1.0 / h
    for i in prange(n):
        if not mech[i]:
            continue            # thermal-only: l, drho/dt, div v stay zero
        if dim == 3:
            xi0 = Q[i, 0]; xi1 = Q[i, 1]; xi2 = Q[i, 2]
            vi0 = Q[i, 3]; vi1 = Q[i, 4]; vi2 = Q[i, 5]
            dr = 0.0; ts = 0.0
            l00 = 0.0; l01 = 0.0; l02 = 0.0
            l10 = 0.0; l11 = 0.0; l12 = 0.0
            l20 = 0.0; l21 = 0.0; l22 = 0.0
            m00 = 0.0; m01 = 0.0; m02 = 0.0; m11 = 0.0; m12 = 0.0; m22 = 0.0
            for k in range(w):
                j = nbr[i, k]
                xij0 = xi0 - Q[j, 0]
                xij1 = xi1 - Q[j, 1]
                xij2 = xi2 - Q[j, 2]
                r2 = xij0 * xij0 + xij1 * xij1 + xij2 * xij2
                omq = max(1.0 - math.sqrt(r2) * inv_h, 0.0)
                mf = kfac * omq * omq
                g0 = -xij0 * mf
                g1 = -xij1 * mf
                g2 = -xij2 * mf
                vij0 = vi0 - Q[j, 3]
                vij1 = vi1 - Q[j, 4]
                vij2 = vi2 - Q[j, 5]
                vdg = vij0 * g0 + vij1 * g1 + vij2 * g2
                Vj = Q[j, 7]
                dr += Q[j, 6] * vdg
                ts += Vj * vdg
                a0 = Vj * vij0; a1 = Vj * vij1; a2 = Vj * vij2
                l00 -= a0 * g0; l01 -= a0 * g1; l02 -= a0 * g2
                l10 -= a1 * g0; l11 -= a1 * g1; l12 -= a1 * g2
                l20 -= a2 * g0; l21 -= a2 * g1; l22 -= a2 * g2
                wv = Vj * mf
                m00 += wv * xij0 * xij0; m01 += wv * xij0 * xij1; m02 += wv * xij0 * xij2
                m11 += wv * xij1 * xij1; m12 += wv * xij1 * xij2; m22 += wv * xij2 * xij2
            if correct:
                l00, l01, l02, l10, l11, l12, l20, l21, l22 = sym3_inverse_times(
                    l00, l01, l02, l10, l11, l12, l20, l21, l22, m00, m01, m02, m11, m12, m22)
                trl = l00 + l11 + l22
                dr = -rho[i] * trl
                ts = -trl
        else:
            xi0 = Q[i, 0]; xi1 = Q[i, 1]
            vi0 = Q[i, 2]; vi1 = Q[i, 3]
            dr = 0.0; ts = 0.0
            l00 = 0.0; l01 = 0.0; l10 = 0.0; l11 = 0.0
            l02 = 0.0; l12 = 0.0; l20 = 0.0; l21 = 0.0; l22 = 0.0
            m00 = 0.0; m01 = 0.0; m11 = 0.0
            for k in range(w):
                j = nbr[i, k]
                xij0 = xi0 - Q[j, 0]
                xij1 = xi1 - Q[j, 1]
                r2 = xij0 * xij0 + xij1 * xij1
                omq = max(1.0 - math.sqrt(r2) * inv_h, 0.0)
                mf = kfac * omq * omq                         # -(dW/dr)/r >= 0, 0 beyond h
                g0 = -xij0 * mf
                g1 = -xij1 * mf
                vij0 = vi0 - Q[j, 2]
                vij1 = vi1 - Q[j, 3]
                vdg = vij0 * g0 + vij1 * g1
                Vj = Q[j, 5]
                dr += Q[j, 4] * vdg
                ts += Vj * vdg
                a0 = Vj * vij0
                a1 = Vj * vij1
                l00 -= a0 * g0; l01 -= a0 * g1
                l10 -= a1 * g0; l11 -= a1 * g1
                wv = Vj * mf
                m00 += wv * xij0 * xij0; m01 += wv * xij0 * xij1; m11 += wv * xij1 * xij1
            if correct:
                if dim < 2:
                    m11 = 1.0; m01 = 0.0
                l00, l01, l02, l10, l11, l12, l20, l21, l22 = sym3_inverse_times(
                    l00, l01, 0.0, l10, l11, 0.0, 0.0, 0.0, 0.0, m00, m01, 0.0, m11, 0.0, 1.0)
                trl = l00 + l11
                dr = -rho[i] * trl
                ts = -trl
        L[i, 0, 0] = l00; L[i, 0, 1] = l01; L[i, 0, 2] = l02
        L[i, 1, 0] = l10; L[i, 1, 1] = l11; L[i, 1, 2] = l12
        L[i, 2, 0] = l20; L[i, 2, 1] = l21; L[i, 2, 2] = l22
        drho[i] = dr
        te_sum[i] = ts


@njit(cache=True, parallel=True, fastmath=True, error_model="numpy")
def advance_particles(L, drho, te_sum, dt, mech, x, v, rho, S, strain, T, plastic, eps_p, mu, nu, yield_stress,
                      model, nl_a, nl_b, te_coef, deferred_return):
    """What each particle does with its own velocity gradient l_i: the Jaumann update
    S += dt [2 mu dev(eps_dot) + S omega^T + omega S] (explicit formulas for the symmetric S)
    with the model's modulus / J2 return (as ``kernels.solid.update_deviatoric_stress``),
    strain += dt eps_dot, rho += dt drho/dt, T += dt 3 K alpha T0/(rho c) (-div v), x += dt v.
    Thermal-only particles only drift. (A separate pass: fused into the pair pass it measured
    slower, 1.8 vs 1.2 + 0.36 ms on the 171 x 171 scene.) ``deferred_return``: no J2 return here;
    S accumulates the elastic trial stress of a load increment, whose return the stress pack
    applies and ``kernels.quasi_static.commit_return`` books (the return mapping of the
    increment: the quasi-static driver)."""
    n = x.shape[0]
    for i in prange(n):
        if mech[i]:
            l00 = L[i, 0, 0]; l01 = L[i, 0, 1]; l02 = L[i, 0, 2]
            l10 = L[i, 1, 0]; l11 = L[i, 1, 1]; l12 = L[i, 1, 2]
            l20 = L[i, 2, 0]; l21 = L[i, 2, 1]; l22 = L[i, 2, 2]
            e00 = l00; e11 = l11; e22 = l22
            e01 = 0.5 * (l01 + l10); e02 = 0.5 * (l02 + l20); e12 = 0.5 * (l12 + l21)
            w01 = 0.5 * (l01 - l10); w02 = 0.5 * (l02 - l20); w12 = 0.5 * (l12 - l21)
            s00 = S[i, 0, 0]; s11 = S[i, 1, 1]; s22 = S[i, 2, 2]
            s01 = S[i, 0, 1]; s02 = S[i, 0, 2]; s12 = S[i, 1, 2]
            m = mu[i]
            if model[i] == 1:
                # E(eps) = 2 a eps + b on the signed uniaxial-equivalent strain, floored at 0.05 b
                g00 = strain[i, 0, 0]; g11 = strain[i, 1, 1]; g22 = strain[i, 2, 2]
                tr = g00 + g11 + g22
                d00 = g00 - tr / 3.0; d11 = g11 - tr / 3.0; d22 = g22 - tr / 3.0
                ss = (d00 * d00 + d11 * d11 + d22 * d22 + strain[i, 0, 1] ** 2 + strain[i, 1, 0] ** 2
                      + strain[i, 0, 2] ** 2 + strain[i, 2, 0] ** 2 + strain[i, 1, 2] ** 2 + strain[i, 2, 1] ** 2)
                mag = 1.5 / (1.0 + nu[i]) * math.sqrt(2.0 / 3.0 * ss)
                e_eff = mag if tr >= 0.0 else -mag
                Emod = 2.0 * nl_a[i] * e_eff + nl_b[i]
                if Emod < 0.05 * nl_b[i]:
                    Emod = 0.05 * nl_b[i]
                m = Emod / (2.0 * (1.0 + nu[i]))
            tr3 = (e00 + e11 + e22) / 3.0
            r00 = 2.0 * m * (e00 - tr3) + 2.0 * (s01 * w01 + s02 * w02)
            r11 = 2.0 * m * (e11 - tr3) + 2.0 * (-s01 * w01 + s12 * w12)
            r22 = 2.0 * m * (e22 - tr3) + 2.0 * (-s02 * w02 - s12 * w12)
            r01 = 2.0 * m * e01 - s00 * w01 + s02 * w12 + w01 * s11 + w02 * s12
            r02 = 2.0 * m * e02 - s00 * w02 - s01 * w12 + w01 * s12 + w02 * s22
            r12 = 2.0 * m * e12 - s01 * w02 - s11 * w12 - w01 * s02 + w12 * s22
            s00 += dt * r00; s11 += dt * r11; s22 += dt * r22
            s01 += dt * r01; s02 += dt * r02; s12 += dt * r12
            trs = (s00 + s11 + s22) / 3.0   # keep S exactly deviatoric against round-off drift
            s00 -= trs; s11 -= trs; s22 -= trs
            if model[i] == 2 and not deferred_return:
                s00, s11, s22, s01, s02, s12, flow = radial_return(s00, s11, s22, s01, s02, s12, yield_stress[i])
                if flow > 0.0:
                    eps_p[i] += flow / (3.0 * m)
                    plastic[i] = 1
            store_symmetric(S, i, s00, s11, s22, s01, s02, s12)
            strain[i, 0, 0] += dt * e00; strain[i, 1, 1] += dt * e11; strain[i, 2, 2] += dt * e22
            strain[i, 0, 1] += dt * e01; strain[i, 1, 0] += dt * e01
            strain[i, 0, 2] += dt * e02; strain[i, 2, 0] += dt * e02
            strain[i, 1, 2] += dt * e12; strain[i, 2, 1] += dt * e12
        rho[i] += dt * drho[i]
        T[i] += dt * te_coef[i] * te_sum[i]
        x[i, 0] += dt * v[i, 0]
        x[i, 1] += dt * v[i, 1]
        x[i, 2] += dt * v[i, 2]


@njit(cache=True)
def leapfrog_step(state, material, neighbours, scheme, bc, dt, scratch, ret):
    """One leapfrog step of the solid (docs/tmc-sph.md), in place:
    sigma^n -> a^n -> v^{n+1/2} -> (l, drho, div v) on (x^n, v^{n+1/2}) -> rho, S, T, x at n+1.
    The groups (plain tuples, fields as named in ``kernels.solid_args``): ``state``
    SolidState (advanced in place), ``material`` SolidMaterial, ``neighbours`` Neighbours (all
    slots are read: ``cnt`` is not used), ``scheme`` SchemeParams, ``bc`` VelocityBC,
    ``scratch`` FusedScratch (``P``, ``Q``: work arrays of MOM_WIDTH_* / KIN_WIDTH_* columns, 3D
    widths when dim = 3; see ``work_arrays``), ``ret`` ReturnMapping (deferred: the J2 return
    of the elastic-perfectly plastic particles is integrated over the load increment's trial
    stress, see ``advance_particles``, instead of step by step)."""
    st = SolidState(*state)
    mat = SolidMaterial(*material)
    nbr = Neighbours(*neighbours).nbr
    sp = SchemeParams(*scheme)
    b = VelocityBC(*bc)
    w = FusedScratch(*scratch)
    rm = ReturnMapping(*ret)
    deferred_return = rm.deferred
    mech, h, dim = mat.mech, sp.h, sp.dim
    wide = dim == 3
    pack_stress_state(st.x, st.v, st.rho, mat.mass, st.S, st.T, mat.rho0, mat.K, mat.alpha, mat.T0, mat.E,
                      mat.c_v, mech, sp.s_m, wide, w.P, nbr, h, dim, sp.particle, sp.gnorm, b.fixed_mask,
                      mat.yield_stress, mat.model, deferred_return, rm.S_base, rm.substeps, rm.frozen_B, rm.B)
    if wide:
        momentum_and_kick_3d(w.P, nbr, mech, h, dim, sp.beta1, sp.beta2, sp.gamma, sp.nbar, sp.w_dp, sp.gravity,
                             sp.damping, sp.s_m, st.v, b.fixed_mask, b.fixed_v, b.any_fixed, dt, w.acc, w.Q,
                             sp.gnorm)
    else:
        momentum_and_kick_2d(w.P, nbr, mech, h, dim, sp.beta1, sp.beta2, sp.gamma, sp.nbar, sp.w_dp, sp.gravity,
                             sp.damping, sp.s_m, st.v, b.fixed_mask, b.fixed_v, b.any_fixed, dt, w.acc, w.Q,
                             sp.gnorm)
    density_rate_and_velocity_gradient_packed(w.Q, st.rho, nbr, mech, h, dim, sp.correct, w.L, w.drho, w.te_sum)
    advance_particles(w.L, w.drho, w.te_sum, dt, mech, st.x, st.v, st.rho, st.S, st.strain, st.T, st.plastic,
                      st.eps_p, mat.mu, mat.nu, mat.yield_stress, mat.model, mat.nl_a, mat.nl_b, mat.te_coef,
                      deferred_return)


def work_arrays(n: int, dim: int) -> tuple[np.ndarray, np.ndarray]:
    """The packed rows ``leapfrog_step`` needs for n particles in ``dim`` dimensions (the
    ``P``, ``Q`` of its FusedScratch)."""
    if dim == 3:
        return np.zeros((n, MOM_WIDTH_3D)), np.zeros((n, KIN_WIDTH_3D))
    return np.zeros((n, MOM_WIDTH_2D)), np.zeros((n, KIN_WIDTH_2D))
