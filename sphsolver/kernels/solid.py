"""Updated-Lagrangian SPH for solids (paper Sec. 3), numba kernels over plain arrays.

Every tensor is stored as a full 3x3 array per particle (N, 3, 3); in 2D the solver is
**plane strain** (l_zz = 0, sigma_zz carried), in 1D **uniaxial strain**. The pair kernels
take positions and velocities padded to (N, 3) with zero unused components. SI units: m,
s, kg, Pa, K.

Equations (paper numbering by name):
  continuity       drho_i/dt = sum_j m_j v_ij . grad_i W_ij
  velocity grad.   l_i^ab = -sum_j V_j v_ij^a grad_i W_ij^b          (V_j = m_j/rho_j)
  rates            eps_dot = (l + l^T)/2,  omega = (l - l^T)/2
  Jaumann          S_dot = 2 mu (eps_dot - tr(eps_dot)/3 I) + S omega^T + omega S
  EOS              p = K (rho/rho0 - 1)
  Cauchy           sigma = S - [p + 3 K alpha (T - T0)] I
  momentum         dv_i/dt = sum_j m_j (sigma_i/rho_i^2 + sigma_j/rho_j^2 - Pi_ij I - P^a_ij I) grad_i W_ij + g
  viscosity        Pi_ij = (-beta1 cbar mu_ij + beta2 mu_ij^2)/rhobar if v_ij.x_ij <= 0, else 0,
                   mu_ij = h v_ij.x_ij / (|x_ij|^2 + 0.01 h^2)
  art. pressure    P^a_ij = gamma (|p_i|/rho_i^2 + |p_j|/rho_j^2) [W(d_ij)/W(dp)]^nbar, nbar = W(0)/W(dp)
  thermoelastic    c dT_i/dt += sum_j m_j/(rho_i rho_j) 3 K alpha T0 v_ij . grad_i W_ij
"""
import math

import numpy as np
from numba import njit, prange

from .lucy import lucy_alpha, lucy_minus_dwdr_over_r
from .solid_args import Neighbours, ReferenceScratch, SchemeParams, SolidMaterial, SolidState, VelocityBC


@njit(cache=True)
def sym3_inverse_times(l00, l01, l02, l10, l11, l12, l20, l21, l22, m00, m01, m02, m11, m12, m22):
    """l M^-1 for a symmetric 3x3 M (returns l unchanged when M is singular): the gradient
    correction of the continuity / velocity-gradient pass."""
    b00, b01, b02, b11, b12, b22 = sym3_inverse(m00, m01, m02, m11, m12, m22, 1.0)
    return (l00 * b00 + l01 * b01 + l02 * b02, l00 * b01 + l01 * b11 + l02 * b12,
            l00 * b02 + l01 * b12 + l02 * b22,
            l10 * b00 + l11 * b01 + l12 * b02, l10 * b01 + l11 * b11 + l12 * b12,
            l10 * b02 + l11 * b12 + l12 * b22,
            l20 * b00 + l21 * b01 + l22 * b02, l20 * b01 + l21 * b11 + l22 * b12,
            l20 * b02 + l21 * b12 + l22 * b22)


@njit(cache=True, inline="always")
def sym3_inverse(m00, m01, m02, m11, m12, m22, fallback):
    """The entries (b00, b01, b02, b11, b12, b22) of M^-1 for a symmetric 3x3 M; ``fallback``
    times I when M is singular."""
    c00 = m11 * m22 - m12 * m12
    c01 = m02 * m12 - m01 * m22
    c02 = m01 * m12 - m02 * m11
    det = m00 * c00 + m01 * c01 + m02 * c02
    if abs(det) > 1e-12 * (abs(m00) + abs(m11) + abs(m22)) ** 3 and det != 0.0:
        inv = 1.0 / det
        return (c00 * inv, c01 * inv, c02 * inv, (m00 * m22 - m02 * m02) * inv,
                (m01 * m02 - m00 * m12) * inv, (m00 * m11 - m01 * m01) * inv)
    return fallback, 0.0, 0.0, fallback, 0.0, fallback


@njit(cache=True, inline="always")
def own_gradient_correction_inverse(x, rho, mass, mech, nbr, width, i, h, dim, kfac, inv_h, fallback):
    """B_i = M_i^-1 with M_i = sum_j V_j x_ij (x) x_ij (-W'/r) over all mechanical neighbours of
    i in the first ``width`` slots of ``nbr[i]`` (a slot holding i itself adds 0); unused
    dimensions get 1 on the diagonal; ``fallback`` I when M is singular."""
    m00 = 0.0; m01 = 0.0; m02 = 0.0; m11 = 0.0; m12 = 0.0; m22 = 0.0
    xi0 = x[i, 0]; xi1 = x[i, 1]; xi2 = x[i, 2]
    for k in range(width):
        j = nbr[i, k]
        if not mech[j]:
            continue
        xij0 = xi0 - x[j, 0]
        xij1 = xi1 - x[j, 1]
        xij2 = xi2 - x[j, 2]
        r2 = xij0 * xij0 + xij1 * xij1 + xij2 * xij2
        omq = max(1.0 - math.sqrt(r2) * inv_h, 0.0)
        wv = mass[j] / rho[j] * kfac * omq * omq
        m00 += wv * xij0 * xij0; m01 += wv * xij0 * xij1; m02 += wv * xij0 * xij2
        m11 += wv * xij1 * xij1; m12 += wv * xij1 * xij2; m22 += wv * xij2 * xij2
    if dim < 2:
        m11 = 1.0; m01 = 0.0; m12 = 0.0
    if dim < 3:
        m22 = 1.0; m02 = 0.0; m12 = 0.0
    return sym3_inverse(m00, m01, m02, m11, m12, m22, fallback)


@njit(cache=True, fastmath=True)
def gradient_correction_inverse(x, rho, mass, mech, held, nbr, width, i, h, dim, kfac, inv_h, fallback):
    """The B_i of the momentum sum's per-particle correction. A free particle: its own
    M_i^-1 (``own_gradient_correction_inverse``, held neighbours included: they are material).
    A particle with a prescribed velocity component (``held``): the kernel-weighted mean of its
    free neighbours' own B (``fallback`` I when it has none). A held particle's own M lacks the
    far side of the wall, and B must not jump between the wall and the particles next to it:
    where B changes from particle to particle the sum has a term sigma sum_j V_j (B_j - B_i)
    grad W that does not vanish for a uniform stress with a normal component on the face (the
    reaction at a held face). With the mean, B next to a flat wall varies only along the wall,
    and that term cancels between the neighbours on either side (clamped strip: sigma_xx
    -0.11 % in 2D and -0.15 % in 3D; the earlier rule, held particles and their neighbours at
    ``fallback``, gave -0.85 % and -1.26 %: docs/tmc-sph.md). The neighbours' B are computed
    over all their slots (``nbr.shape[1]``; padding slots hold the particle itself)."""
    if not (held[i, 0] or held[i, 1] or held[i, 2]):
        return own_gradient_correction_inverse(x, rho, mass, mech, nbr, width, i, h, dim, kfac, inv_h, fallback)
    full = nbr.shape[1]
    a0 = 0.0; a1 = 0.0; a2 = 0.0; a3 = 0.0; a4 = 0.0; a5 = 0.0; ws = 0.0
    xi0 = x[i, 0]; xi1 = x[i, 1]; xi2 = x[i, 2]
    for k in range(full):
        j = nbr[i, k]
        if j == i or not mech[j] or held[j, 0] or held[j, 1] or held[j, 2]:
            continue
        xij0 = xi0 - x[j, 0]
        xij1 = xi1 - x[j, 1]
        xij2 = xi2 - x[j, 2]
        r = math.sqrt(xij0 * xij0 + xij1 * xij1 + xij2 * xij2)
        q = max(1.0 - r * inv_h, 0.0)
        wv = mass[j] / rho[j] * q * q * q * (1.0 + 3.0 * r * inv_h)      # Lucy W up to its constant
        if wv <= 0.0:
            continue
        b0, b1, b2, b3, b4, b5 = own_gradient_correction_inverse(x, rho, mass, mech, nbr, full, j, h, dim, kfac,
                                                                 inv_h, fallback)
        a0 += wv * b0; a1 += wv * b1; a2 += wv * b2; a3 += wv * b3; a4 += wv * b4; a5 += wv * b5
        ws += wv
    if ws <= 0.0:
        return fallback, 0.0, 0.0, fallback, 0.0, fallback
    inv = 1.0 / ws
    return a0 * inv, a1 * inv, a2 * inv, a3 * inv, a4 * inv, a5 * inv


@njit(cache=True, parallel=True, fastmath=True)
def corrected_stress_over_rho2(x, rho, mass, sigma, mech, nbr, cnt, h, dim, particle, gnorm, held, A):
    """A_i = sigma_i B_i / rho_i^2 (N, 3, 3), the stress the momentum sum pairs with grad W:
    ``particle`` True: B_i = M_i^-1, the particle's own gradient correction (the free faces'
    particles get their own, larger B: right stiffness at free faces, edges and corners);
    False: B = gnorm I (the lattice normalisation of a full neighbourhood; gnorm = 1: the
    paper's plain sum). Particles with a prescribed velocity component (``held`` (N, 3) bool)
    get the mean B of their free neighbours (``gradient_correction_inverse``).
    Not symmetric in general. Thermal-only rows: 0."""
    n = x.shape[0]
    kfac = 12.0 * lucy_alpha(h, dim) / (h * h)
    inv_h = 1.0 / h
    for i in prange(n):
        if not mech[i]:
            for a in range(3):
                for b in range(3):
                    A[i, a, b] = 0.0
            continue
        if particle:
            b00, b01, b02, b11, b12, b22 = gradient_correction_inverse(x, rho, mass, mech, held, nbr, cnt[i], i, h,
                                                                       dim, kfac, inv_h, gnorm)
        else:
            b00 = gnorm; b01 = 0.0; b02 = 0.0; b11 = gnorm; b12 = 0.0; b22 = gnorm
        ri2 = 1.0 / (rho[i] * rho[i])
        for a in range(3):
            s0 = sigma[i, a, 0]; s1 = sigma[i, a, 1]; s2 = sigma[i, a, 2]
            A[i, a, 0] = (s0 * b00 + s1 * b01 + s2 * b02) * ri2
            A[i, a, 1] = (s0 * b01 + s1 * b11 + s2 * b12) * ri2
            A[i, a, 2] = (s0 * b02 + s1 * b12 + s2 * b22) * ri2


@njit(cache=True, parallel=True, fastmath=True)
def density_rate_and_velocity_gradient(x, v, rho, mass, mech, nbr, cnt, h, dim, correct, drho, L, te_sum):
    """The continuity pass over pairs: drho/dt, velocity gradient l (N,3,3) and te_sum_i = -div v_i
    (the reference form; the fused step has its own over packed rows).

    ``x``, ``v``: (N, 3) -- in 1D/2D the unused components are zero (the drivers pad them),
    which keeps the pair loop free of dimension branches.

    ``correct`` False: the paper's forms, drho_i = sum_j m_j v_ij.gradW, l = -sum_j V_j v_ij gradW,
    te_sum = sum_j V_j v_ij.gradW. ``correct`` True: l is multiplied by M_i^-1 with
    M_i = sum_j V_j r^2 (-W'/r) e(x)e (Bonet-Lok / Randles-Libersky normalisation, exact for
    linear velocity fields also at free surfaces; M = 1.053 I inside a lattice at h/dx = 1.8),
    and drho_i = -rho_i tr(l_i), te_sum_i = -tr(l_i).
    """
    n = x.shape[0]
    kfac = 12.0 * lucy_alpha(h, dim) / (h * h)     # -(dW/dr)/r = kfac (1 - q)^2
    inv_h = 1.0 / h
    h2 = h * h
    vol = np.empty(n)
    for i in prange(n):
        vol[i] = mass[i] / rho[i]
    for i in prange(n):
        dr = 0.0
        ts = 0.0
        l00 = 0.0; l01 = 0.0; l02 = 0.0
        l10 = 0.0; l11 = 0.0; l12 = 0.0
        l20 = 0.0; l21 = 0.0; l22 = 0.0
        m00 = 0.0; m01 = 0.0; m02 = 0.0; m11 = 0.0; m12 = 0.0; m22 = 0.0
        if mech[i]:
            xi0 = x[i, 0]; xi1 = x[i, 1]; xi2 = x[i, 2]
            vi0 = v[i, 0]; vi1 = v[i, 1]; vi2 = v[i, 2]
            for k in range(cnt[i]):
                j = nbr[i, k]
                xij0 = xi0 - x[j, 0]
                xij1 = xi1 - x[j, 1]
                xij2 = xi2 - x[j, 2]
                r2 = xij0 * xij0 + xij1 * xij1 + xij2 * xij2
                if r2 >= h2 or not mech[j]:
                    continue
                omq = 1.0 - math.sqrt(r2) * inv_h
                mf = kfac * omq * omq                     # -(dW/dr)/r >= 0
                g0 = -xij0 * mf
                g1 = -xij1 * mf
                g2 = -xij2 * mf
                vij0 = vi0 - v[j, 0]
                vij1 = vi1 - v[j, 1]
                vij2 = vi2 - v[j, 2]
                vdg = vij0 * g0 + vij1 * g1 + vij2 * g2
                dr += mass[j] * vdg
                Vj = vol[j]
                ts += Vj * vdg
                a0 = Vj * vij0; a1 = Vj * vij1; a2 = Vj * vij2
                l00 -= a0 * g0; l01 -= a0 * g1; l02 -= a0 * g2
                l10 -= a1 * g0; l11 -= a1 * g1; l12 -= a1 * g2
                l20 -= a2 * g0; l21 -= a2 * g1; l22 -= a2 * g2
                if correct:
                    w = Vj * mf
                    m00 += w * xij0 * xij0; m01 += w * xij0 * xij1; m02 += w * xij0 * xij2
                    m11 += w * xij1 * xij1; m12 += w * xij1 * xij2; m22 += w * xij2 * xij2
            if correct:
                # unused dimensions: identity; invert the symmetric 3x3 M
                if dim < 2:
                    m11 = 1.0; m01 = 0.0; m12 = 0.0
                if dim < 3:
                    m22 = 1.0; m02 = 0.0; m12 = 0.0
                l00, l01, l02, l10, l11, l12, l20, l21, l22 = sym3_inverse_times(
                    l00, l01, l02, l10, l11, l12, l20, l21, l22, m00, m01, m02, m11, m12, m22)
                trl = l00 + l11 + l22
                dr = -rho[i] * trl
                ts = -trl
        drho[i] = dr
        te_sum[i] = ts
        L[i, 0, 0] = l00; L[i, 0, 1] = l01; L[i, 0, 2] = l02
        L[i, 1, 0] = l10; L[i, 1, 1] = l11; L[i, 1, 2] = l12
        L[i, 2, 0] = l20; L[i, 2, 1] = l21; L[i, 2, 2] = l22


@njit(cache=True, inline="always")
def jaumann_stress_rate(S, l, mu, out):
    """S_dot = 2 mu dev(eps_dot) + S omega^T + omega S (3x3 arrays)."""
    tr = l[0, 0] + l[1, 1] + l[2, 2]
    for a in range(3):
        for b in range(3):
            eps = 0.5 * (l[a, b] + l[b, a])
            val = 2.0 * mu * (eps - (tr / 3.0 if a == b else 0.0))
            for c in range(3):
                om_bc = 0.5 * (l[b, c] - l[c, b])
                om_ac = 0.5 * (l[a, c] - l[c, a])
                val += S[a, c] * om_bc + S[c, b] * om_ac
            out[a, b] = val


@njit(cache=True, inline="always")
def von_mises(S):
    """Equivalent stress sqrt(3/2 S:S) of a deviatoric tensor [Pa]."""
    s = 0.0
    for a in range(3):
        for b in range(3):
            s += S[a, b] * S[a, b]
    return math.sqrt(1.5 * s)


@njit(cache=True, inline="always")
def effective_uniaxial_strain(E3, nu):
    """Signed uniaxial-equivalent strain of an accumulated small-strain tensor:
    sign(tr eps) * 3/(2(1+nu)) * sqrt(2/3 e:e), e = dev(eps). Equals eps for uniaxial stress."""
    tr = E3[0, 0] + E3[1, 1] + E3[2, 2]
    s = 0.0
    for a in range(3):
        for b in range(3):
            d = E3[a, b] - (tr / 3.0 if a == b else 0.0)
            s += d * d
    mag = 1.5 / (1.0 + nu) * math.sqrt(2.0 / 3.0 * s)
    return mag if tr >= 0.0 else -mag


@njit(cache=True, parallel=True, fastmath=True)
def update_deviatoric_stress(S, L, strain, mu, nu, yield_stress, model, nl_a, nl_b, mech, dt,
                             plastic, eps_p, scratch):
    """Advance S by dt with the Jaumann rate; model 0 linear elastic, 1 nonlinear elastic
    (E(eps) = 2 a eps + b from sigma = a eps^2 + b eps + c, floored at 0.05 b), 2 elastic-
    perfectly plastic (J2 radial return to yield_stress). Also integrates the small-strain
    tensor ``strain`` += dt eps_dot and the equivalent plastic strain."""
    n = S.shape[0]
    for i in prange(n):
        if not mech[i]:
            continue
        rate = scratch[i]   # (3, 3) per-particle scratch: no allocation inside the loop
        m = mu[i]
        if model[i] == 1:
            e_eff = effective_uniaxial_strain(strain[i], nu[i])
            E = 2.0 * nl_a[i] * e_eff + nl_b[i]
            if E < 0.05 * nl_b[i]:
                E = 0.05 * nl_b[i]
            m = E / (2.0 * (1.0 + nu[i]))
        jaumann_stress_rate(S[i], L[i], m, rate)
        for a in range(3):
            for b in range(3):
                S[i, a, b] += dt * rate[a, b]
                strain[i, a, b] += dt * 0.5 * (L[i, a, b] + L[i, b, a])
        # keep S exactly deviatoric and symmetric against round-off drift
        tr = (S[i, 0, 0] + S[i, 1, 1] + S[i, 2, 2]) / 3.0
        for a in range(3):
            S[i, a, a] -= tr
        if model[i] == 2:
            seq = von_mises(S[i])
            if seq > yield_stress[i]:
                scale = yield_stress[i] / seq
                for a in range(3):
                    for b in range(3):
                        S[i, a, b] *= scale
                eps_p[i] += (seq - yield_stress[i]) / (3.0 * m)
                plastic[i] = 1


@njit(cache=True, parallel=True, fastmath=True)
def momentum_rate(x, v, rho, mass, A, p, cs, mech, nbr, cnt, h, dim, beta1, beta2,
                  gamma, nbar, w_dp, gravity, damping, acc, gnorm=1.0):
    """Pass 2 over pairs: dv_i/dt = sum_j m_j (A_i + A_j - (Pi_ij + P^a_ij) gnorm I) grad_i W_ij
    with A = sigma B / rho^2 from ``corrected_stress_over_rho2`` (full 3x3, not symmetric with
    the particle correction), viscosity Pi_ij and artificial pressure P^a_ij (normalised with
    the lattice factor gnorm, 1 = paper), plus the optional mass-proportional damping
    -damping * v_i (dynamic relaxation; 0 = off). ``x``, ``v``, ``acc``: (N, 3), unused
    components zero."""
    n = x.shape[0]
    alpha_d = lucy_alpha(h, dim)
    kfac = 12.0 * alpha_d / (h * h)
    inv_h = 1.0 / h
    h2 = h * h
    eps_h2 = 0.01 * h2
    use_av = beta1 > 0.0 or beta2 > 0.0
    use_ap = gamma > 0.0
    for i in prange(n):
        a0 = 0.0
        a1 = 0.0
        a2 = 0.0
        if mech[i]:
            ri2 = 1.0 / (rho[i] * rho[i])
            api = abs(p[i]) * ri2
            xi0 = x[i, 0]; xi1 = x[i, 1]; xi2 = x[i, 2]
            vi0 = v[i, 0]; vi1 = v[i, 1]; vi2 = v[i, 2]
            for k in range(cnt[i]):
                j = nbr[i, k]
                xij0 = xi0 - x[j, 0]
                xij1 = xi1 - x[j, 1]
                xij2 = xi2 - x[j, 2]
                r2 = xij0 * xij0 + xij1 * xij1 + xij2 * xij2
                if r2 >= h2 or not mech[j]:
                    continue
                q = math.sqrt(r2) * inv_h
                omq = 1.0 - q
                f = -kfac * omq * omq            # (dW/dr)/r
                g0 = xij0 * f
                g1 = xij1 * f
                g2 = xij2 * f
                rj2 = 1.0 / (rho[j] * rho[j])
                iso = 0.0
                if use_av:
                    vx = (vi0 - v[j, 0]) * xij0 + (vi1 - v[j, 1]) * xij1 + (vi2 - v[j, 2]) * xij2
                    if vx < 0.0:
                        muij = h * vx / (r2 + eps_h2)
                        iso += (-beta1 * 0.5 * (cs[i] + cs[j]) * muij + beta2 * muij * muij) / (0.5 * (rho[i] + rho[j]))
                if use_ap:
                    fw = alpha_d * (1.0 + 3.0 * q) * omq * omq * omq / w_dp
                    iso += gamma * (api + abs(p[j]) * rj2) * fw ** nbar
                mj = mass[j]
                iso *= gnorm
                a0 += mj * ((A[i, 0, 0] + A[j, 0, 0] - iso) * g0 + (A[i, 0, 1] + A[j, 0, 1]) * g1
                            + (A[i, 0, 2] + A[j, 0, 2]) * g2)
                a1 += mj * ((A[i, 1, 0] + A[j, 1, 0]) * g0 + (A[i, 1, 1] + A[j, 1, 1] - iso) * g1
                            + (A[i, 1, 2] + A[j, 1, 2]) * g2)
                a2 += mj * ((A[i, 2, 0] + A[j, 2, 0]) * g0 + (A[i, 2, 1] + A[j, 2, 1]) * g1
                            + (A[i, 2, 2] + A[j, 2, 2] - iso) * g2)
            acc[i, 0] = a0 + gravity[0] - damping * vi0
            acc[i, 1] = a1 + gravity[1] - damping * vi1
            acc[i, 2] = a2 + gravity[2] - damping * vi2
        else:
            acc[i, 0] = 0.0
            acc[i, 1] = 0.0
            acc[i, 2] = 0.0


@njit(cache=True, parallel=True)
def cauchy_stress(S, rho, rho0, K, alpha, T, T0, mech, p, sigma, sigma_th):
    """EOS p = K (rho/rho0 - 1); sigma = S - (p + 3 K alpha (T - T0)) I. Also returns the
    thermal stress -3 K alpha (T - T0) [Pa]."""
    n = S.shape[0]
    for i in prange(n):
        if not mech[i]:
            p[i] = 0.0
            sigma_th[i] = -3.0 * K[i] * alpha[i] * (T[i] - T0[i])
            for a in range(3):
                for b in range(3):
                    sigma[i, a, b] = 0.0
            continue
        p[i] = K[i] * (rho[i] / rho0[i] - 1.0)
        th = 3.0 * K[i] * alpha[i] * (T[i] - T0[i])
        sigma_th[i] = -th
        for a in range(3):
            for b in range(3):
                sigma[i, a, b] = S[i, a, b]
            sigma[i, a, a] -= p[i] + th


@njit(cache=True, parallel=True, fastmath=True)
def adiabatic_sound_speed(E, K, alpha, T0, c_v, rho, s_m, mech, out):
    """c = sqrt([E + (3 K alpha)^2 T0/(rho c_v)]/(rho s_m)) [m/s]; 0 for thermal-only particles."""
    n = rho.shape[0]
    for i in prange(n):
        if mech[i] and rho[i] > 0.0:
            te = 3.0 * K[i] * alpha[i]
            out[i] = math.sqrt((E[i] + te * te * T0[i] / (rho[i] * c_v[i])) / (rho[i] * s_m))
        else:
            out[i] = 0.0


@njit(cache=True, parallel=True, fastmath=True)
def _kick(v, acc, dt, fixed_mask, fixed_v, any_fixed):
    n = v.shape[0]
    for i in prange(n):
        for d in range(3):
            if any_fixed and fixed_mask[i, d]:
                v[i, d] = fixed_v[i, d]
            else:
                v[i, d] += dt * acc[i, d]


@njit(cache=True, parallel=True, fastmath=True)
def _drift_and_heat(x, v, rho, drho, T, te_coef, te_sum, dt):
    n = x.shape[0]
    for i in prange(n):
        rho[i] += dt * drho[i]
        T[i] += dt * te_coef[i] * te_sum[i]
        for d in range(3):
            x[i, d] += dt * v[i, d]


@njit(cache=True)
def scaled_accelerations(x, v, rho, mass, sigma, p, E, K, alpha, T0, c_v, mech, nbr, cnt, h, dim, beta1,
                         beta2, gamma, nbar, w_dp, gravity, damping, s_m, cs, acc, gnorm, particle, held, A):
    """dv/dt with inertia scaling s_m, reproducing a mechanics-only mass scaling m' = s_m m:
    elastic and artificial-pressure terms carry 1/s_m; the viscosity Pi' = (...)/(s_m rhobar)
    times m'_j = s_m m_j does not, and mass-proportional damping stays -damping v, so both are
    pre-multiplied by s_m before the global division. Fills the wave speeds ``cs`` too."""
    adiabatic_sound_speed(E, K, alpha, T0, c_v, rho, s_m, mech, cs)
    corrected_stress_over_rho2(x, rho, mass, sigma, mech, nbr, cnt, h, dim, particle, gnorm, held, A)
    momentum_rate(x, v, rho, mass, A, p, cs, mech, nbr, cnt, h, dim, beta1 * s_m, beta2 * s_m,
                  gamma, nbar, w_dp, gravity, damping * s_m, acc, gnorm)
    if s_m != 1.0:
        inv = 1.0 / s_m
        for i in range(acc.shape[0]):
            acc[i, 0] *= inv
            acc[i, 1] *= inv
            acc[i, 2] *= inv


@njit(cache=True)
def mechanical_step(state, material, neighbours, scheme, bc, dt, scratch):
    """One leapfrog step of the solid composed from the per-term kernels above: the readable
    reference that ``kernels.solid_step.leapfrog_step`` (the solver's fused hot path) is
    tested against (tests/sph/test_solid_step.py). The same groups as that step
    (``kernels.solid_args``) except ``scratch``, a ReferenceScratch.
    sigma^n -> a^n -> v^{n+1/2} -> (l, drho, div v) -> rho, S, T, x at n+1. In place."""
    st = SolidState(*state)
    mat = SolidMaterial(*material)
    nb = Neighbours(*neighbours)
    sp = SchemeParams(*scheme)
    b = VelocityBC(*bc)
    w = ReferenceScratch(*scratch)
    mech, h, dim = mat.mech, sp.h, sp.dim
    cauchy_stress(st.S, st.rho, mat.rho0, mat.K, mat.alpha, st.T, mat.T0, mech, w.p, w.sigma, w.sigma_th)
    scaled_accelerations(st.x, st.v, st.rho, mat.mass, w.sigma, w.p, mat.E, mat.K, mat.alpha, mat.T0, mat.c_v, mech,
                         nb.nbr, nb.cnt, h, dim, sp.beta1, sp.beta2, sp.gamma, sp.nbar, sp.w_dp, sp.gravity,
                         sp.damping, sp.s_m, w.cs, w.acc, sp.gnorm, sp.particle, b.fixed_mask, w.A)
    _kick(st.v, w.acc, dt, b.fixed_mask, b.fixed_v, b.any_fixed)
    density_rate_and_velocity_gradient(st.x, st.v, st.rho, mat.mass, mech, nb.nbr, nb.cnt, h, dim, sp.correct,
                                       w.drho, w.L, w.te_sum)
    update_deviatoric_stress(st.S, w.L, st.strain, mat.mu, mat.nu, mat.yield_stress, mat.model, mat.nl_a,
                             mat.nl_b, mech, dt, st.plastic, st.eps_p, w.rate)
    _drift_and_heat(st.x, st.v, st.rho, w.drho, st.T, mat.te_coef, w.te_sum, dt)


def lattice_gradient_normalisation(dx: float, h: float, dim: int) -> float:
    """g = 1 / (tr M / dim) of a full square/cubic lattice neighbourhood at spacing dx and
    support h, M = sum_j V_j x_ji (x) grad_j W: the factor that makes the momentum sum's kernel
    gradient exact for linear stress fields in the interior (at h/dx 1.8: M = 1.053 I in 2D,
    1.016 in 1D). A global scalar, so pair forces stay antisymmetric (momentum conserved)."""
    m = int(math.ceil(h / dx)) + 1
    ax = np.arange(-m, m + 1) * dx
    grids = np.meshgrid(*([ax] * dim), indexing="ij")
    pts = np.stack([g.ravel() for g in grids], axis=1)
    r = np.linalg.norm(pts, axis=1)
    r = r[(r > 0) & (r < h)]
    # tr M / dim = (1/dim) sum_j V r^2 (-W'/r)
    tr = sum(dx ** dim * rr * rr * lucy_minus_dwdr_over_r(float(rr), h, dim) for rr in r) / dim
    return 1.0 / tr if tr > 0 else 1.0
