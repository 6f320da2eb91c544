"""The P-wave speed of the solid converges to the analytical value under refinement.

A bar (wide in 2D/3D, measured on its centre line) with nu = 0 (P-wave modulus = E, no
lateral coupling), pushed at one end: the compression front travels at c = sqrt(E/rho)
(with nu = 0 the plane wave leaves the free lateral faces traction-free: no dispersion in
the exact solution). The plain SPH momentum sum carries the kernel's lattice moment (1.053 in
2D, 1.016 in 1D at h/dx 1.8), i.e. c +2.6% / +0.8%, the same at every resolution. One global
lattice factor (``momentum_correction: lattice``) removes it in the interior but leaves the particles near the free lateral faces
soft (their truncated neighbourhoods have a smaller moment): the front then lags by a fraction
that shrinks with the share of near-face particles, first order in dx/width (2D n = 81: -1.0,
-0.7, -0.15% at widths 0.25, 0.5, 1.0; 3D width 0.25: -5.5, -2.9, -2.0% at n = 21/41/61). The
default ``momentum_correction: particle`` corrects each particle's stress with its own M_i^-1,
which gives the faces their stiffness back (the lattice factor's 3D numbers are in
test_a_lattice_factor_leaves_the_free_faces_soft and docs/tmc-sph.md).
"""
import math

import numpy as np
import pytest

from mdsph.config import validate
from sphsolver.coupled import CoupledSystem, initial_state, mechanical_limit
from sphsolver.particles import build_particles
from sphsolver.scene import Scene
from sphsolver.thermal import build_thermal_operator

E, RHO = 1.0e9, 1000.0
C = math.sqrt(E / RHO)


def measured_speed(dim, n, h_over_dx=1.8, correction=None):
    """Front speed: the face x = 0 is pushed at V from t = 0; the point where the centre line's
    velocity crosses V/2 is tracked while the front crosses the middle of the bar, and its speed
    is the slope of a straight-line fit (start-up and end effects drop out)."""
    L = 1.0
    dx = L / (n - 1)
    # a wide bar: the centre line sees full neighbourhoods (free lateral faces are far)
    width = [dx * round(0.25 / dx)] * (dim - 1) if dim == 3 else [dx * round(0.5 / dx)] * (dim - 1)
    V = 1e-3
    d = {"name": "bar", "dimension": dim, "resolution": {"dx": dx, "h_over_dx": h_over_dx},
         "physics": ["thermal", "mechanical"],
         "materials": {"m": {"density": RHO, "specific_heat": 1000.0, "conductivity": 1e-6, "youngs_modulus": E,
                             "poisson_ratio": 0.0, "thermal_expansion": 0.0}},
         "bodies": [{"name": "b", "material": "m", "box": {"lower": [0.0] * dim, "upper": [L] + width},
                     "initial_temperature": 300.0}],
         "velocity_boundaries": [{"name": "piston", "region": {"body": "b", "side": "xmin",
                                                              "layers": int(math.ceil(h_over_dx))},
                                  "velocity": [V] + [None] * (dim - 1)}],
         "numerics": {"beta1": 0.5, "beta2": 0.5, **({"momentum_correction": correction} if correction else {})},
         "time": {"end": 1.0, "outputs": []}, "output_vtu": False}
    sc = validate(Scene, d, "<test>")
    ps = build_particles(sc)
    op = build_thermal_operator(ps, [], sc.numerics.laplacian)
    system = CoupledSystem(ps, sc.numerics, op.src, sc.numerics.laplacian, sc.time.dt_fraction, 1e9)
    st = initial_state(ps)
    system.rebuild(st)
    dt = 0.3 * mechanical_limit(ps, st, sc.numerics.cfl)
    centre = np.all(np.abs(ps.x[:, 1:] - 0.5 * np.asarray(width)) <= 0.51 * dx, axis=1) if dim > 1 else \
        np.ones(ps.n, dtype=bool)
    line = np.flatnonzero(centre)
    line = line[np.argsort(ps.x[line, 0])]
    xs = ps.x[line, 0]
    t = 0.0
    ts, fronts = [], []
    while t < 0.75 * L / C:
        system.step(st, dt, heat_dt_max=1e9, force_heat=False)
        t += dt
        if t < 0.25 * L / C:
            continue
        v = system.synchronized_velocity(st)[line, 0]
        k = int(np.argmax(v < 0.5 * V))          # first particle behind the front
        if k == 0:
            continue
        f = xs[k - 1] + (xs[k] - xs[k - 1]) * (v[k - 1] - 0.5 * V) / (v[k - 1] - v[k])
        ts.append(t)
        fronts.append(f)
    slope = np.polyfit(ts, fronts, 1)[0]
    return float(slope)


@pytest.mark.parametrize("dim,correction", [(2, "lattice"), (1, None), (2, None), (3, None)])
def test_p_wave_speed_converges_to_analytical(dim, correction):
    """Measured: 1D -0.36, -0.13, -0.05% at n = 41/81/161 (both corrections: no lateral faces;
    plain sums +0.4, +0.7, +0.75%, toward the +0.8% bias); 2D -1.6, -0.7% (lattice)
    and -0.59, -0.23% (particle, the default) at n = 41/81; 3D -0.95, -0.36% at n = 21/41 with the particle
    correction (the lattice factor: -5.5, -2.9%, the next test). 1% is the floor of the
    acceptance; the front's measurement (a V/2 crossing interpolated between particles) is
    itself first order, ~0.1-0.5% at these sizes."""
    ns = {1: (41, 81, 161), 2: (41, 81), 3: (21, 41)}[dim]
    errs = [abs(measured_speed(dim, n, correction=correction) / C - 1.0) for n in ns]
    assert errs[-1] <= 0.01, errs
    assert all(b < a for a, b in zip(errs, errs[1:])), errs      # converging


def test_plain_sums_carry_the_lattice_bias():
    """The test can fail: the paper's plain momentum sum in 2D runs fast, toward +2.6%."""
    err = measured_speed(2, 81, correction="none") / C - 1.0
    assert 0.01 < err < 0.04, err


def test_a_lattice_factor_leaves_the_free_faces_soft():
    """The test can fail: with one global lattice factor the 3D bar's front lags (its near-face
    particles, a large share at 21 particles across 6 in the width, are soft), -5.5% measured;
    the particle correction brings it within 1% (test above)."""
    err = measured_speed(3, 21, correction="lattice") / C - 1.0
    assert -0.08 < err < -0.03, err


@pytest.mark.parametrize("correction", ["lattice", "particle"])
@pytest.mark.parametrize("h_over_dx", [1.5, 2.0, 2.5])
def test_p_wave_speed_across_the_validated_support_range(h_over_dx, correction):
    """n = 121 in 2D: lattice -0.13 / -0.48 / -0.71%, particle -0.09 / -0.14 / -0.24% at h/dx
    1.5 / 2.0 / 2.5 (measured)."""
    err = abs(measured_speed(2, 121, h_over_dx=h_over_dx, correction=correction) / C - 1.0)
    assert err <= 0.01, err


@pytest.mark.parametrize("h_over_dx", [1.5, 2.5])
def test_3d_p_wave_speed_at_the_ends_of_the_validated_support_range(h_over_dx):
    """3D (default correction), width 0.25 L: at n = 21 -1.06 / -0.82 / -1.03 % at h/dx 1.5 / 2.0 /
    2.5 (-0.95 % at 1.8), at n = 31 -0.66 / -0.61 % at 1.5 / 2.5 (measured 2026-12-21): within
    1 % once the bar is 8 particles wide, and converging."""
    err = abs(measured_speed(3, 31, h_over_dx=h_over_dx) / C - 1.0)
    assert err <= 0.01, err


@pytest.mark.parametrize("dim,n,h_over_dx", [(2, 121, 4.0), (3, 31, 3.0)])
def test_p_wave_speed_up_to_the_largest_accepted_support(dim, n, h_over_dx):
    """The schema accepts h/dx up to 4 for mechanical scenes: 2D n = 121 -0.33 / -0.50 % at h/dx
    3 / 4, 3D n = 31 -0.78 % at 3 (measured 2026-12-21, default correction)."""
    err = abs(measured_speed(dim, n, h_over_dx=h_over_dx) / C - 1.0)
    assert err <= 0.01, err
