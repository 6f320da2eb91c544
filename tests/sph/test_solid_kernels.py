"""TMC-SPH terms one by one, against analytical mechanics (kernel level).

Each test drives a kernel with a field whose exact answer is known: a homogeneous velocity
field (exact for the corrected gradient everywhere, including free surfaces), a rigid
rotation, a pure shear, a uniform temperature change.
"""
import math

import numpy as np
import pytest

from sphsolver.kernels.solid import (cauchy_stress, density_rate_and_velocity_gradient,
                                     effective_uniaxial_strain, momentum_rate,
                                     update_deviatoric_stress, von_mises)
from sphsolver.neighbours import build_neighbour_slots


def lattice(n, dim, dx=0.01):
    axes = [np.arange(n) * dx] * dim
    g = np.meshgrid(*axes, indexing="ij")
    return np.stack([a.ravel() for a in g], axis=1)


def pass1(x, v, correct, h_over_dx=1.8, rho=1000.0):
    n, dim = x.shape
    dx = x[1, -1] - x[0, -1]
    h = h_over_dx * dx
    nbr, cnt = build_neighbour_slots(x, h)
    rho_a = np.full(n, rho)
    mass = rho * dx ** dim * np.ones(n)
    drho, L, te = np.zeros(n), np.zeros((n, 3, 3)), np.zeros(n)
    pad = lambda a: np.pad(a, ((0, 0), (0, 3 - dim)))  # noqa: E731  kernels take (N, 3)
    density_rate_and_velocity_gradient(pad(x), pad(v), rho_a, mass, np.ones(n, bool), nbr, cnt, h, dim, correct,
                                     drho, L, te)
    return drho, L, te


@pytest.mark.parametrize("dim", [1, 2, 3])
def test_density_rate_and_velocity_gradient_exact_for_linear_fields(dim):
    """v = G x: the corrected l equals G at every particle (free surfaces included), and
    drho/dt = -rho tr G (continuity), te_sum = -div v."""
    rng = np.random.default_rng(1)
    x = lattice({1: 30, 2: 14, 3: 7}[dim], dim)
    G = rng.normal(size=(dim, dim)) * 0.01
    v = x @ G.T
    drho, L, te = pass1(x, v, correct=True)
    np.testing.assert_allclose(L[:, :dim, :dim], np.broadcast_to(G, (x.shape[0], dim, dim)),
                               atol=1e-12 * 0.01 / 0.01)
    np.testing.assert_allclose(drho, -1000.0 * np.trace(G), rtol=1e-9)
    np.testing.assert_allclose(te, -np.trace(G), rtol=1e-9)


def test_plain_sums_carry_the_lattice_moment():
    """The paper's plain sums give l = G M with M = 1.053 I inside the h/dx = 1.8 lattice."""
    x = lattice(14, 2)
    G = np.array([[0.01, 0.003], [-0.002, -0.004]])
    _, L, te = pass1(x, x @ G.T, correct=False)
    inner = np.all((x > 0.025) & (x < 0.105), axis=1)
    np.testing.assert_allclose(L[inner][:, :2, :2], np.broadcast_to(1.0530350 * G, (inner.sum(), 2, 2)), rtol=1e-6)


def _advance_stress(S0, l, mu, t_end, nsteps, model=0, ys=np.inf, nl=(0.0, 0.0), nu=0.3):
    S = S0[None].copy()
    L = l[None].copy()
    strain = np.zeros((1, 3, 3))
    plastic = np.zeros(1, np.int8)
    eps_p = np.zeros(1)
    dt = t_end / nsteps
    for _ in range(nsteps):
        update_deviatoric_stress(S, L, strain, np.array([mu]), np.array([nu]), np.array([ys]),
                                 np.array([model], np.int8), np.array([nl[0]]), np.array([nl[1]]),
                                 np.ones(1, bool), dt, plastic, eps_p, np.zeros((1, 3, 3)))
    return S[0], strain[0], plastic[0], eps_p[0]


def test_jaumann_rigid_rotation_rotates_the_stress():
    """Pure spin l = [[0, -W], [W, 0]]: S(t) = R(Wt) S0 R(Wt)^T (objectivity), invariants kept."""
    W = 2.0
    l = np.zeros((3, 3))
    l[0, 1], l[1, 0] = -W, W
    S0 = np.array([[3.0, 1.0, 0.0], [1.0, -1.0, 0.0], [0.0, 0.0, -2.0]]) * 1e6
    t = 0.4
    S, *_ = _advance_stress(S0, l, 1e9, t, 20000)
    c, s = math.cos(W * t), math.sin(W * t)
    R = np.array([[c, -s, 0], [s, c, 0], [0, 0, 1.0]])
    np.testing.assert_allclose(S, R @ S0 @ R.T, atol=2e-3 * 1e6)  # first-order in dt: 20000 steps
    assert von_mises(S) == pytest.approx(von_mises(S0), rel=1e-3)


def test_deviatoric_update_pure_shear_and_dilatation():
    mu = 2.0e9
    g = 1e-3  # shear rate
    l = np.zeros((3, 3))
    l[0, 1] = g  # simple shear: eps_xy = g/2
    S, strain, *_ = _advance_stress(np.zeros((3, 3)), l, mu, 1.0, 2000)
    # small strain: S_xy = 2 mu eps_xy = mu g t (rotation effect is O(g^2 t^2))
    assert S[0, 1] == pytest.approx(mu * g, rel=1e-3)
    assert strain[0, 1] == pytest.approx(g / 2, rel=1e-9)
    l = np.eye(3) * 1e-3
    S, *_ = _advance_stress(np.zeros((3, 3)), l, mu, 1.0, 100)
    np.testing.assert_allclose(S, 0.0, atol=1e-6)  # pure dilatation makes no deviatoric stress


def test_plastic_return_caps_von_mises_at_yield():
    mu, ys = 26e9, 30e6
    g = 1e-2
    l = np.zeros((3, 3))
    l[0, 1] = l[1, 0] = g / 2   # pure shear rate, no spin
    S, _, plastic, eps_p = _advance_stress(np.zeros((3, 3)), l, mu, 0.5, 5000, model=2, ys=ys)
    assert plastic == 1
    assert von_mises(S) == pytest.approx(ys, rel=1e-9)
    # equivalent plastic strain: total equivalent strain minus the elastic part at yield
    eq_total = (2 / math.sqrt(3)) * (g / 2) * 0.5
    assert eps_p == pytest.approx(eq_total - ys / (3 * mu), rel=2e-3)
    S_el, _, p_el, _ = _advance_stress(np.zeros((3, 3)), l, mu, 0.5, 5000, model=0)
    assert p_el == 0 and von_mises(S_el) == pytest.approx(math.sqrt(3) * mu * g * 0.5, rel=1e-6)


def test_nonlinear_elastic_uses_the_md_tangent_modulus():
    """sigma = a eps^2 + b eps (paper Eq. 5, GPa): E(eps) = 2 a eps + b."""
    a, b, nu = -66.7e9, 6.39e9, 0.218
    eps = 0.01
    E3 = np.diag([eps, -nu * eps, -nu * eps])          # uniaxial stress state
    assert effective_uniaxial_strain(E3, nu) == pytest.approx(eps, rel=1e-12)
    assert effective_uniaxial_strain(-E3, nu) == pytest.approx(-eps, rel=1e-12)
    # drive a shear increment at that strain state: shear stiffness is E(eps)/(2(1+nu))
    S = np.zeros((1, 3, 3))
    L = np.zeros((1, 3, 3))
    L[0, 0, 1] = L[0, 1, 0] = 1e-6
    strain = E3[None].copy()
    update_deviatoric_stress(S, L, strain, np.array([b / (2 * (1 + nu))]), np.array([nu]),
                             np.array([np.inf]), np.array([1], np.int8), np.array([a]), np.array([b]),
                             np.ones(1, bool), 1.0, np.zeros(1, np.int8), np.zeros(1), np.zeros((1, 3, 3)))
    mu_eps = (2 * a * eps + b) / (2 * (1 + nu))
    assert S[0, 0, 1] == pytest.approx(2 * mu_eps * 1e-6, rel=1e-6)


def test_cauchy_stress_eos_and_thermal_term():
    K, alpha = 3.8e9, 4.723e-5
    S = np.zeros((2, 3, 3))
    S[0, 0, 1] = S[0, 1, 0] = 1e5
    rho0 = np.array([1360.0, 1360.0])
    rho = rho0 * np.array([1.001, 1.0])
    T = np.array([300.0, 350.0])
    T0 = np.array([300.0, 300.0])
    p, sig, sth = np.zeros(2), np.zeros((2, 3, 3)), np.zeros(2)
    cauchy_stress(S, rho, rho0, np.full(2, K), np.full(2, alpha), T, T0, np.ones(2, bool), p, sig, sth)
    assert p[0] == pytest.approx(K * 0.001, rel=1e-9)      # EOS p = K (rho/rho0 - 1)
    np.testing.assert_allclose(np.diag(sig[0]), -K * 0.001, rtol=1e-9)
    assert sig[0, 0, 1] == 1e5
    np.testing.assert_allclose(np.diag(sig[1]), -3 * K * alpha * 50.0, rtol=1e-12)
    assert sth[1] == pytest.approx(-3 * K * alpha * 50.0)


def test_artificial_viscosity_only_resists_approach():
    """Two particles approaching feel a repulsive Pi; separating ones feel none."""
    x = np.array([[0.0, 0.0, 0.0], [0.01, 0.0, 0.0]])
    nbr, cnt = build_neighbour_slots(x[:, :2], 0.018)
    args = dict(rho=np.full(2, 1000.0), mass=np.full(2, 0.1), sigma=np.zeros((2, 3, 3)), p=np.zeros(2),
                cs=np.full(2, 5000.0), mech=np.ones(2, bool), nbr=nbr, cnt=cnt, h=0.018, dim=2)
    for sign, expect in ((+1, "repel"), (-1, "none")):
        v = np.array([[sign * 1.0, 0.0, 0.0], [-sign * 1.0, 0.0, 0.0]])
        acc = np.zeros((2, 3))
        momentum_rate(x, v, args["rho"], args["mass"], args["sigma"], args["p"], args["cs"], args["mech"],
                      nbr, cnt, 0.018, 2, 0.5, 0.5, 0.0, 0.0, 1.0, np.zeros(3), 0.0, acc)
        if expect == "repel":
            assert acc[0, 0] < 0 and acc[1, 0] > 0          # decelerates the approach
            assert acc[0, 0] == pytest.approx(-acc[1, 0])   # momentum conserved
        else:
            np.testing.assert_array_equal(acc, 0.0)
