"""The quasi-static driver's return mapping of J2 perfect plasticity over a load increment
(kernels.solid_step.increment_return, kernels.quasi_static.commit_return / returned_stress)
against the closed-form solution of the rate equations along a straight strain path.

Closed form. On the yield sphere |s| = R = sqrt(2/3) sigma_y, under a constant deviatoric
strain rate e' (direction n), the flow rule ds/dt = 2 mu (e' - (s:e'/R^2) s) keeps s in the
plane of s_0 and n, and the angle theta between s and n obeys d theta / d tau = -(2 mu / R)
sin theta (tau = |e'| t). Hence tan(theta/2) = tan(theta_0/2) exp(-D/R) with D = 2 mu |De| the
trial increment, and the equivalent plastic strain grows by sqrt(2/3) (R / 2 mu)
ln(sin theta_0 / sin theta) (sqrt(2/3) |De| when theta_0 = 0: proportional loading). From
theta_0 > 90 deg the path first unloads into the sphere and flows once it is back on it.
"""
import math

import numpy as np
import pytest

from sphsolver.kernels.quasi_static import commit_return, returned_stress

MU = 26e9          # Pa (aluminium)
SY = 30e6          # Pa
R = math.sqrt(2.0 / 3.0) * SY


def _unit_dev(a):
    a = np.asarray(a, float)
    a = a - np.trace(a) / 3.0 * np.eye(3)
    return a / np.linalg.norm(a)


def _setup(theta0_deg, D_over_R):
    """S_base on the yield sphere at angle theta0 from the strain-rate direction n; trial
    S = S_base + D n with D = D_over_R R."""
    n = _unit_dev(np.diag([1.0, -0.5, -0.5]))
    t = _unit_dev([[0.0, 1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 0.0]])      # orthogonal to n
    th = math.radians(theta0_deg)
    s0 = R * (math.cos(th) * n + math.sin(th) * t)
    S_base = s0[None].copy()
    S = (s0 + D_over_R * R * n)[None].copy()
    return n, t, S_base, S


def _exact(theta0_deg, D_over_R):
    """Angle and equivalent plastic strain after the trial increment D = D_over_R R. From
    theta0 > 90 deg the path first unloads elastically (s:e' < 0) and re-reaches the sphere
    after D' = -2 R cos theta0, at theta = 180 deg - theta0; it then flows as above."""
    th0 = math.radians(theta0_deg)
    if math.cos(th0) < 0.0:
        D_over_R -= -2.0 * math.cos(th0)
        th0 = math.pi - th0
    th = 2.0 * math.atan(math.tan(th0 / 2.0) * math.exp(-D_over_R))
    if th0 == 0.0:
        deps = math.sqrt(2.0 / 3.0) * D_over_R * R / (2.0 * MU)
    else:
        deps = math.sqrt(2.0 / 3.0) * R / (2.0 * MU) * math.log(math.sin(th0) / math.sin(th))
    return th, deps


def _commit(S, S_base, m):
    eps_p = np.zeros(1)
    plastic = np.zeros(1, dtype=np.int8)
    count = commit_return(S, S_base, m, eps_p, plastic, np.array([MU]), np.array([SY]), np.array([2]))
    return count, eps_p[0], plastic[0]


@pytest.mark.parametrize("theta0", [0.0, 60.0, 120.0])
def test_increment_return_converges_to_the_closed_form_along_the_straight_strain_path(theta0):
    """The substepped return converges to the closed form at first order in the number of
    pieces (each piece is a backward-Euler radial return): from 16 to 64 to 256 pieces each 4x
    cuts the angle error by a factor of 3.3 or more (first order: 4; measured 3.9 at 60 deg, 3.8
    at 120 deg), it ends below 1e-3 rad, and the plastic strain is within 0.1 % (measured
    0.037 %, 0.033 %). The stress stays on the yield sphere and deviatoric. Proportional loading
    (theta0 = 0) is exact with any number of pieces."""
    D_over_R = 1.5
    th_exact, deps_exact = _exact(theta0, D_over_R)
    errs, deps = {}, {}
    for m in (1, 16, 64, 256):
        n, t, S_base, S = _setup(theta0, D_over_R)
        count, deps[m], flag = _commit(S, S_base, m)
        s = S[0]
        assert count == 1 and flag == 1
        assert np.linalg.norm(s) == pytest.approx(R, rel=1e-12)
        assert np.trace(s) == pytest.approx(0.0, abs=1e-9 * R)
        th = math.atan2(float(np.sum(s * t)), float(np.sum(s * n)))
        errs[m] = abs(th - th_exact)
        assert np.array_equal(S_base, S)                 # the next increment starts here
    if theta0 == 0.0:
        assert max(errs.values()) < 1e-12
        assert deps[1] == pytest.approx(deps_exact, rel=1e-12)
    else:
        assert errs[64] < errs[16] / 3.3 and errs[256] < errs[64] / 3.3
        assert errs[256] < 1e-3
        assert deps[256] == pytest.approx(deps_exact, rel=1e-3)


def test_elastic_increments_and_other_models_are_untouched():
    """A trial inside the yield sphere, or any stress of a non-plastic model, is the stress
    itself: no plastic strain, no flag, and returned_stress gives S."""
    rng = np.random.default_rng(3)
    S_base = np.zeros((4, 3, 3))
    S = np.zeros((4, 3, 3))
    for i in range(4):
        a = rng.normal(size=(3, 3))
        a = 0.5 * (a + a.T)
        a -= np.trace(a) / 3 * np.eye(3)
        S[i] = a / np.linalg.norm(a) * (0.9 * R if i < 2 else 3.0 * R)
    model = np.array([2, 0, 1, 0])           # particle 0 plastic but elastic trial; 2, 3 beyond R, not plastic models
    out = np.zeros_like(S)
    returned_stress(S, S_base, 8, np.full(4, SY), model, out)
    assert np.allclose(out, S, rtol=1e-14, atol=1e-6)
    eps_p = np.zeros(4)
    plastic = np.zeros(4, dtype=np.int8)
    S0 = S.copy()
    count = commit_return(S, S_base, 8, eps_p, plastic, np.full(4, MU), np.full(4, SY), model)
    assert count == 0 and not plastic.any() and not eps_p.any()
    assert np.array_equal(S, S0) and np.array_equal(S_base, S0)


def test_returned_stress_is_what_commit_books():
    """The stress the forces see during the relaxation (returned_stress) is the stress the
    increment commits: the residual of the equilibrium does not jump at the commit."""
    n, t, S_base, S = _setup(60.0, 0.7)
    out = np.zeros_like(S)
    returned_stress(S, S_base, 8, np.array([SY]), np.array([2]), out)
    _commit(S, S_base, 8)
    assert np.allclose(out, S, rtol=0, atol=1e-9 * R)
