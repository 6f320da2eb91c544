"""The fused leapfrog step (kernels.solid_step) against the per-term reference kernels
(kernels.solid, each tested against analytical mechanics in test_solid_kernels.py).

Both implement the same equations; the fused one reorders floating-point sums (fastmath,
packed rows, clamped instead of skipped pairs), so agreement is to round-off: after 20 steps
of a strongly deformed, rotating, yielding body the largest difference, relative to each
field's scale, must stay below 1e-10 (round-off growth over 20 steps of a well-conditioned
explicit scheme is ~1e-14; a wrong term shows up at 1e-3 or more).
"""
import numpy as np
import pytest

from sphsolver.kernels.lucy import lucy_w
from sphsolver.kernels.solid import mechanical_step
from sphsolver.kernels.solid_args import (FusedScratch, ReferenceScratch, SchemeParams, SolidMaterial, SolidState,
                                          VelocityBC, step_return_mapping)
from sphsolver.kernels.solid_step import leapfrog_step, work_arrays
from sphsolver.neighbours import build_neighbour_slots


def body(dim, seed, model_mix, thermal_only):
    rng = np.random.default_rng(seed)
    n1 = {1: 40, 2: 12, 3: 6}[dim]
    dx = 0.01
    g = np.meshgrid(*([np.arange(n1) * dx] * dim), indexing="ij")
    x = np.stack([a.ravel() for a in g], axis=1)
    n = x.shape[0]
    x = x + rng.normal(scale=0.05 * dx, size=x.shape)        # irregular: no lattice symmetry
    x3 = np.zeros((n, 3)); x3[:, :dim] = x
    h = 1.8 * dx
    nbr, cnt = build_neighbour_slots(x, h * 1.1)              # with a skin: some slots beyond h
    v = np.zeros((n, 3))
    G = rng.normal(size=(dim, dim)) * 0.5                    # large gradients: rotation and shear
    v[:, :dim] = x @ G.T + rng.normal(scale=1e-3, size=(n, dim))
    rho = 1000.0 * (1 + rng.normal(scale=1e-3, size=n))
    E = np.full(n, 2e5)
    nu = np.full(n, 0.3)
    K = E / (3 * (1 - 2 * nu))
    mu = E / (2 * (1 + nu))
    mech = np.ones(n, bool)
    if thermal_only:
        mech[rng.random(n) < 0.2] = False
    model = np.zeros(n, np.int64)
    if model_mix:
        model[:] = rng.integers(0, 3, size=n)
    S = np.zeros((n, 3, 3))
    A = rng.normal(scale=50.0, size=(n, 3, 3))
    S[:] = A + A.transpose(0, 2, 1)
    if dim < 3:
        S[:, 2, :2] = S[:, :2, 2] = 0.0
    S -= np.trace(S, axis1=1, axis2=2)[:, None, None] / 3 * np.eye(3)
    S[~mech] = 0.0
    strain = np.zeros((n, 3, 3))
    state = dict(x=x3, v=v, rho=rho, S=S, strain=strain, T=300 + rng.normal(scale=20, size=n),
                 plastic=np.zeros(n, np.int8), eps_p=np.zeros(n))
    fixed_mask = np.zeros((n, 3), bool)
    fixed_mask[:5, 0] = True
    # as sphsolver.particles sets them: thermal-only particles neither move nor carry a BC
    fixed_mask[~mech] = False
    v[~mech] = 0.0
    fixed_v = np.zeros((n, 3)); fixed_v[:5, 0] = 0.01
    w_dp = lucy_w(dx, h, dim)
    par = dict(mass=rho * dx ** dim, rho0=np.full(n, 1000.0), K=np.where(mech, K, 0.0), alpha=np.full(n, 1e-4),
               T0=np.full(n, 300.0), E=np.where(mech, E, 0.0), nu=nu, mu=mu, c_v=np.full(n, 900.0),
               yield_stress=np.full(n, 150.0), model=model, nl_a=np.full(n, -4e5), nl_b=E.copy(), mech=mech,
               nbr=nbr, cnt=cnt, h=h, dim=dim, w_dp=w_dp, nbar=lucy_w(0.0, h, dim) / w_dp,
               fixed_mask=fixed_mask, fixed_v=fixed_v, te_coef=np.where(mech, 3 * K * 1e-4 * 300 / (rho * 900), 0.0))
    return state, par


def groups(st, p, correct, beta, gamma, damping, s_m, gravity, particle=False, gnorm=1.0):
    """The step kernels' argument groups (kernels.solid_args), as plain tuples."""
    state = tuple(SolidState(**st))
    material = tuple(SolidMaterial(**{f: p[f] for f in SolidMaterial._fields}))
    scheme = tuple(SchemeParams(h=p["h"], dim=p["dim"], correct=correct, gnorm=gnorm, particle=particle,
                                beta1=beta, beta2=beta,
                                gamma=gamma, nbar=p["nbar"], w_dp=p["w_dp"], damping=damping, s_m=s_m,
                                gravity=gravity))
    bc = tuple(VelocityBC(fixed_mask=p["fixed_mask"], fixed_v=p["fixed_v"], any_fixed=True))
    return state, material, (p["nbr"], p["cnt"]), scheme, bc


def run_reference(st, p, steps, dt, correct, beta, gamma, damping, s_m, gravity, **kw):
    n = st["x"].shape[0]
    w = ReferenceScratch(p=np.zeros(n), sigma=np.zeros((n, 3, 3)), sigma_th=np.zeros(n), cs=np.zeros(n),
                         acc=np.zeros((n, 3)), drho=np.zeros(n), L=np.zeros((n, 3, 3)), te_sum=np.zeros(n),
                         rate=np.zeros((n, 3, 3)), A=np.zeros((n, 3, 3)))
    args = groups(st, p, correct, beta, gamma, damping, s_m, gravity, **kw)
    for _ in range(steps):
        mechanical_step(*args, dt, tuple(w))
    return w.acc


def run_fused(st, p, steps, dt, correct, beta, gamma, damping, s_m, gravity, **kw):
    n = st["x"].shape[0]
    P, Q = work_arrays(n, p["dim"])
    w = FusedScratch(P=P, Q=Q, acc=np.zeros((n, 3)), drho=np.zeros(n), L=np.zeros((n, 3, 3)), te_sum=np.zeros(n))
    args = groups(st, p, correct, beta, gamma, damping, s_m, gravity, **kw)
    for _ in range(steps):
        leapfrog_step(*args, dt, tuple(w), step_return_mapping())
    return w.acc


CASES = [
    # dim, correct, beta, gamma, damping, s_m, models mixed, thermal-only particles
    (1, True, 0.5, 0.0, 0.0, 1.0, False, False),
    (1, False, 0.5, 0.3, 2.0, 10.0, True, True),
    (2, True, 0.5, 0.0, 0.0, 1.0, False, False),
    (2, True, 1.0, 0.3, 0.0, 100.0, True, True),
    (2, False, 0.5, 0.0, 5.0, 1.0, True, False),
    (3, True, 0.5, 0.3, 1.0, 4.0, True, True),
    (3, False, 0.0, 0.0, 0.0, 1.0, False, False),
]


# the momentum corrections apply with the corrected velocity gradient only
CASES_BY_CORRECTION = [c + (k,) for c in CASES for k in (("plain", "lattice", "particle") if c[1] else ("plain",))]


@pytest.mark.parametrize("dim,correct,beta,gamma,damping,s_m,mix,thermal_only,correction", CASES_BY_CORRECTION)
def test_fused_step_equals_reference_terms(dim, correct, beta, gamma, damping, s_m, mix, thermal_only, correction):
    """Both step compositions agree to round-off with each momentum correction: the plain sum
    (gnorm 1), a lattice factor (gnorm 1.05 on the stress, viscosity and artificial pressure)
    and the particle's own M_i^-1 on the stress (gnorm on the viscosity and artificial
    pressure), whose non-symmetric sigma B the fused kernels pack in their extra slots."""
    kw = {"plain": {}, "lattice": {"gnorm": 1.05}, "particle": {"gnorm": 1.05, "particle": True}}[correction]
    st_ref, par = body(dim, 7 + dim, mix, thermal_only)
    st_new = {k: a.copy() for k, a in st_ref.items()}
    x_init = st_ref["x"].copy()
    gravity = np.array([0.0, -9.81, 0.0]) if dim >= 2 else np.array([-9.81, 0.0, 0.0])
    dt = 2e-5
    acc_ref = run_reference(st_ref, par, 20, dt, correct, beta, gamma, damping, s_m, gravity, **kw)
    acc_new = run_fused(st_new, par, 20, dt, correct, beta, gamma, damping, s_m, gravity, **kw)
    moved = np.abs(st_ref["x"] - x_init).max()
    assert moved > 1e-6                                       # the body really deformed
    if mix:
        assert st_ref["plastic"].sum() > 0                    # and yielded somewhere
    for name in ("x", "v", "rho", "S", "strain", "T", "eps_p"):
        a, b = st_ref[name], st_new[name]
        scale = max(np.abs(a).max(), 1e-300)
        if name == "x":
            a, b, scale = a - x_init, b - x_init, moved
        assert np.abs(a - b).max() <= 1e-10 * scale, name
    np.testing.assert_array_equal(st_ref["plastic"], st_new["plastic"])
    np.testing.assert_allclose(acc_new, acc_ref, rtol=0, atol=1e-10 * np.abs(acc_ref).max())


@pytest.mark.parametrize("dim", [2, 3])
@pytest.mark.parametrize("correction", ["lattice", "particle"])
def test_momentum_sum_conserves_linear_momentum(dim, correction):
    """sum_i m_i a_i = 0 for a free body (no gravity, damping or held particles) on an irregular
    lattice with strained, plastic and viscous particles: each pair force of the momentum sum is
    equal and opposite, with the lattice factor and with each particle's own M_i^-1 (whose
    sigma B is not symmetric). Tolerance: round-off of the pair sums, 1e-12 of sum |m a|."""
    st, par = body(dim, 30 + dim, True, False)
    par = dict(par, fixed_mask=np.zeros_like(par["fixed_mask"]))
    kw = {"gnorm": 1.05, "particle": correction == "particle"}
    n = st["x"].shape[0]
    w = ReferenceScratch(p=np.zeros(n), sigma=np.zeros((n, 3, 3)), sigma_th=np.zeros(n), cs=np.zeros(n),
                         acc=np.zeros((n, 3)), drho=np.zeros(n), L=np.zeros((n, 3, 3)), te_sum=np.zeros(n),
                         rate=np.zeros((n, 3, 3)), A=np.zeros((n, 3, 3)))
    args = groups(st, par, True, 0.5, 0.3, 0.0, 1.0, np.zeros(3), **kw)
    for _ in range(5):                          # stresses and velocities develop first
        mechanical_step(*args, 2e-5, tuple(w))
    f = par["mass"][:, None] * w.acc
    assert np.abs(f).sum() > 0
    np.testing.assert_allclose(f.sum(axis=0), 0.0, atol=1e-12 * np.abs(f).sum())
