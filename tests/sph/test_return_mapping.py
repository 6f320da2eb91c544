"""The quasi-static driver's return mapping of J2 perfect plasticity over a load increment
(kernels.solid_step.increment_return, kernels.quasi_static.commit_return / returned_stress)
against the closed-form solution of the rate equations along a straight strain path: the
exact return (substeps 0, ``straight_path_return``, derived independently in the kernel from
the exit point of the path and a half-angle form) to round-off, and the radially returned
pieces converging to it.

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


def test_a_path_inside_the_sphere_from_a_yielded_start_is_elastic_and_exact():
    """An increment that starts on the yield sphere (a particle that flowed in the last
    increment) and whose trial lies inside it unloads elastically: by convexity the whole
    straight path is inside, so the return is the trial bit for bit, with no plastic strain
    and no flag. (The pieces alone, S_base + k (S - S_base)/m, can round to a hair outside
    the sphere and book a spurious flow of ~1e-16 sigma_y; and they do not add up to S
    exactly.) A trial a hair outside still flows: the shortcut is only for both ends inside."""
    n, t, S_base, _ = _setup(60.0, 0.0)
    S_base[0] *= R / np.linalg.norm(S_base[0])             # on the sphere, to round-off
    for frac in (0.999, 0.5, -0.9):                        # inside: along -s0, or across the sphere
        S = (S_base[0] * frac + 0.3 * (1 - abs(frac)) * R * t)[None].copy()
        assert np.linalg.norm(S[0]) < R
        trial = S.copy()
        out = np.zeros_like(S)
        returned_stress(S, S_base, 8, np.array([SY]), np.array([2]), out)
        assert np.array_equal(out, trial)
        count, deps, flag = _commit(S, S_base.copy(), 8)
        assert count == 0 and deps == 0.0 and flag == 0 and np.array_equal(S, trial)
    S = (S_base[0] * (1 + 1e-9))[None].copy()              # just outside: flows, back onto the sphere
    count, deps, flag = _commit(S, S_base.copy(), 8)
    assert count == 1 and flag == 1 and deps > 0.0
    assert np.linalg.norm(S[0]) == pytest.approx(R, rel=1e-12)


@pytest.mark.parametrize("theta0", [0.0, 30.0, 60.0, 89.0, 120.0, 170.0])
@pytest.mark.parametrize("D_over_R", [0.05, 1.5, 6.0])
def test_the_exact_return_is_the_closed_form(theta0, D_over_R):
    """substeps 0: a path that unloads from theta0 > 90 deg and stays inside the sphere
    (D <= -2 R cos theta0) is elastic and returns the trial; otherwise the end stress's angle to the strain-rate direction within 1e-9 rad of
    tan(theta/2) = tan(theta0/2) exp(-D/R) (after the elastic unloading from theta0 > 90 deg),
    on the sphere and deviatoric to 1e-12, the plastic strain within 1e-9 (relative) of
    sqrt(2/3) (R / 2 mu) ln(sin theta0 / sin theta). The test's formula works from the angles
    (atan, log of sines); the kernel's from the path's exit point and tan^2(theta/2), with no
    angle taken; the independent routes agree where both are exact. With 256 pieces the
    returns agree with it to the pieces' own first-order error (< 2e-3 rad)."""
    n, t, S_base, S = _setup(theta0, D_over_R)
    trial = S.copy()
    count, deps, flag = _commit(S, S_base, 0)
    if D_over_R <= -2.0 * math.cos(math.radians(theta0)):     # it unloads and stays inside: elastic
        assert count == 0 and deps == 0.0 and np.array_equal(S, trial)
        return
    th_exact, deps_exact = _exact(theta0, D_over_R)
    s = S[0]
    assert count == 1 and flag == 1
    assert np.linalg.norm(s) == pytest.approx(R, rel=1e-12)
    assert abs(np.trace(s)) < 1e-12 * R
    th = math.atan2(float(np.sum(s * t)), float(np.sum(s * n)))
    assert abs(th - th_exact) < 1e-9
    assert deps == pytest.approx(deps_exact, rel=1e-9)
    _, _, S_base, S256 = _setup(theta0, D_over_R)
    _commit(S256, S_base, 256)
    th256 = math.atan2(float(np.sum(S256[0] * t)), float(np.sum(S256[0] * n)))
    assert abs(th256 - th) < 2e-3


def test_the_exact_return_from_inside_and_from_a_hair_outside():
    """A start strictly inside the sphere flows only from where the path leaves it: the
    result is the closed form started at the exit point (computed here from the quadratic
    |b + tau Delta| = R by numpy's roots and the angle formula). A start outside by round-off
    (1e-13) is pulled onto the sphere first and books that tiny flow, nothing more."""
    n = _unit_dev(np.diag([1.0, -0.5, -0.5]))
    t = _unit_dev([[0.0, 1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 0.0]])
    b = 0.5 * R * t
    delta = 2.0 * R * n
    roots = np.roots([np.sum(delta * delta), 2 * np.sum(b * delta), np.sum(b * b) - R * R])
    tau1 = float(max(r.real for r in roots))
    s1 = b + tau1 * delta
    th1 = math.acos(float(np.sum(s1 * n)) / R)
    D = (1 - tau1) * 2.0 * R
    th = 2.0 * math.atan(math.tan(th1 / 2) * math.exp(-D / R))
    deps_exact = math.sqrt(2.0 / 3.0) * R / (2.0 * MU) * math.log(math.sin(th1) / math.sin(th))
    S_base, S = b[None].copy(), (b + delta)[None].copy()
    count, deps, flag = _commit(S, S_base, 0)
    assert count == 1
    assert math.atan2(float(np.sum(S[0] * t)), float(np.sum(S[0] * n))) == pytest.approx(th, abs=1e-9)
    assert deps == pytest.approx(deps_exact, rel=1e-9)
    out = (1 + 1e-13) * R * t
    S_base, S = out[None].copy(), (0.5 * R * t)[None].copy()
    count, deps, flag = _commit(S, S_base, 0)
    assert np.allclose(S[0], 0.5 * R * t, rtol=0, atol=1e-9 * R)
    assert deps < 1e-12 * SY / MU
