"""Surface heat (flux, convection, radiation) and time-dependent held temperatures against
analytical solutions, and the energy ledger's closure with each of them.

Tolerances (measured on this scheme, see docs/thermal-solver.md "Boundary conditions"): the
conservative operator with a boundary particle on the face and half cells is second order in
dx for these 1D problems, so every analytical comparison checks both a level and the order
(the error must fall by >= 3.5x when dx halves; 4x is second order). Levels are about twice
the measured errors, a few 1e-5 of the temperature change: a wrong area, a sign, a factor
2 in the face cell, or a time table read at the wrong instant fails them by orders of magnitude.
"""
from __future__ import annotations

import math

import h5py
import numpy as np
import pytest
from scipy.integrate import solve_ivp
from scipy.optimize import brentq
from scipy.special import erfc

from mdsph.errors import ConfigError
from sphsolver.boundary_conditions import build_boundary_conditions, run_implicit_bc
from sphsolver.kernels.boundary_flux import STEFAN_BOLTZMANN
from sphsolver.particles import build_particles
from sphsolver.scene import Scene
from sphsolver.thermal import build_thermal_operator

MAT = {"density": 1000.0, "specific_heat": 1000.0, "conductivity": 1.0}   # alpha = 1e-6 m^2/s
ALPHA = 1e-6


def _doc(dim, upper, dx, T0=300.0, mat=None, **kw):
    d = {"name": "bc", "dimension": dim, "resolution": {"dx": dx, "h_over_dx": 1.8},
         "materials": {"m": mat or MAT},
         "bodies": [{"name": "b", "material": "m", "box": {"lower": [0.0] * dim, "upper": list(upper)},
                     "initial_temperature": T0}],
         "time": {"end": 1.0}}
    d.update(kw)
    return d


def _setup(doc):
    sc = Scene.model_validate(doc)
    ps = build_particles(sc, None)
    op = build_thermal_operator(ps, sc.heat_sources, sc.numerics.laplacian)
    bcs = build_boundary_conditions(sc, ps)
    return sc, ps, op, bcs


def _run_explicit(ps, op, bcs, t_end, frac=0.5):
    """Forward Euler to t_end at frac x the stability limit; returns (T, relative ledger residual)."""
    lim, _ = op.stability_limit()
    lim = bcs.stability_limit(lim, op.heat_capacity)
    n = max(1, int(math.ceil(t_end / (frac * lim))))
    T = ps.T_init.copy()
    e0 = op.thermal_energy(T)
    e_held, e_surf = bcs.explicit_steps(T, np.empty_like(T), op, t_end / n, n, 0.0)
    resid = (op.thermal_energy(T) - e0 - e_held - e_surf) / max(abs(e_held + e_surf), 1e-300)
    return T, resid


# ------------------------------------------------------------------ slab with convection (Biot)
def biot_slab(x, t, L, Bi, T0, Tinf, alpha, terms=60):
    """Slab 0..L, adiabatic at x = 0, h (T_inf - T) at x = L: theta/theta0 = sum C_n exp(-z_n^2 Fo)
    cos(z_n x/L), z_n tan z_n = Bi, C_n = 4 sin z_n/(2 z_n + sin 2 z_n)."""
    Fo = alpha * t / L ** 2
    th = np.zeros_like(x)
    for n in range(terms):
        z = brentq(lambda s: s * math.tan(s) - Bi, n * math.pi + 1e-12, n * math.pi + math.pi / 2 - 1e-12)
        th += 4 * math.sin(z) / (2 * z + math.sin(2 * z)) * math.exp(-z * z * Fo) * np.cos(z * x / L)
    return Tinf + (T0 - Tinf) * th


def _biot_error(nx, dim=1, t_fo=0.05):
    L, h, Tinf, T0 = 0.1, 10.0, 400.0, 300.0          # Bi = h L / k = 1
    dx = L / (nx - 1)
    upper = [L] + [4 * dx] * (dim - 1)                  # adiabatic in y, z: still the 1D solution
    doc = _doc(dim, upper, dx, T0, surface_heat=[{
        "name": "conv", "kind": "convection", "region": {"body": "b", "side": "xmax"},
        "heat_transfer_coefficient": h, "ambient_temperature": Tinf}])
    _, ps, op, bcs = _setup(doc)
    assert math.isclose(sum(bcs.area_by_boundary().values()), float(np.prod(upper[1:])), rel_tol=1e-12)
    t = t_fo * L ** 2 / ALPHA
    T, resid = _run_explicit(ps, op, bcs, t)
    ref = biot_slab(ps.x[:, 0], t, L, h * L / MAT["conductivity"], T0, Tinf, ALPHA)
    return float(np.abs(T - ref).max()), resid


def test_convective_slab_matches_biot_series_second_order():
    e21, r21 = _biot_error(21)
    e41, r41 = _biot_error(41)
    # measured: 0.0152 K and 0.0038 K of a 100 K change (Fo 0.05, Bi 1)
    assert e41 < 8e-3, e41
    assert e21 / e41 > 3.5, (e21, e41)
    assert abs(r21) < 1e-12 and abs(r41) < 1e-12


@pytest.mark.parametrize("dim,tol", [(2, 0.08), (3, 0.2)])
def test_convective_slab_2d_and_3d(dim, tol):
    """The same slab as a 5-particle-wide bar: exposed areas exact (asserted in _biot_error); the
    error is the conduction operator's own at the bar's edges (its moment residual there is
    1e-2 in 2D, 4e-2 in 3D; with a held face instead of convection the cross-section spreads by
    0.004 K / 0.014 K): measured 0.037 K (2D), 0.089 K (3D) of 100 K."""
    e, resid = _biot_error(21, dim)
    assert e < tol, (dim, e)
    assert abs(resid) < 1e-12


def test_convective_slab_implicit_crank_nicolson():
    L, h, Tinf, T0, nx = 0.1, 10.0, 400.0, 300.0, 41
    doc = _doc(1, [L], L / (nx - 1), T0, surface_heat=[{
        "name": "conv", "kind": "convection", "region": {"body": "b", "side": "xmax"},
        "heat_transfer_coefficient": h, "ambient_temperature": Tinf}])
    _, ps, op, bcs = _setup(doc)
    t = 0.3 * L ** 2 / ALPHA
    out = {}
    ledger = {}
    e0 = op.thermal_energy(ps.T_init)
    res = run_implicit_bc(op, bcs, ps.T_init.copy(), [0.0, t], scheme="crank_nicolson", dt=t / 200,
                          steps_per_output=200, on_output=lambda k, tt, T: out.__setitem__(tt, T.copy()),
                          ledger=ledger)
    T = res["T"]
    ref = biot_slab(ps.x[:, 0], t, L, h * L, T0, Tinf, ALPHA)
    assert np.abs(T - ref).max() < 5e-3          # measured explicit: 0.0018 K; CN at dt = t/200 adds < 1e-3
    assert res["factorisations"] <= 3             # constant h: the factorisation is reused
    assert abs(op.thermal_energy(T) - e0 - ledger["boundary_J"]) < 1e-12 * abs(ledger["boundary_J"])


# ------------------------------------------------------------------ semi-infinite solid, constant flux
def semi_infinite_flux(x, t, q, k, alpha, T0):
    """T - T0 = (2 q/k) sqrt(alpha t/pi) exp(-x^2/(4 alpha t)) - (q x/k) erfc(x/(2 sqrt(alpha t)))."""
    s = math.sqrt(alpha * t)
    return T0 + 2 * q / k * s / math.sqrt(math.pi) * np.exp(-x ** 2 / (4 * s * s)) - q * x / k * erfc(x / (2 * s))


def _flux_error(nx):
    L, q, T0, t = 0.2, 5000.0, 300.0, 600.0   # 4 sqrt(alpha t) = 0.098 m < L/2: the far end sees nothing
    doc = _doc(1, [L], L / (nx - 1), T0, surface_heat=[{
        "name": "q", "kind": "heat_flux", "region": {"body": "b", "side": "xmin"}, "heat_flux": q}])
    _, ps, op, bcs = _setup(doc)
    T, resid = _run_explicit(ps, op, bcs, t)
    ref = semi_infinite_flux(ps.x[:, 0], t, q, MAT["conductivity"], ALPHA, T0)
    return float(np.abs(T - ref).max()), resid, float(ref.max() - T0)


def test_semi_infinite_solid_constant_flux_erfc():
    e41, r41, rise = _flux_error(41)
    e81, r81, _ = _flux_error(81)
    assert rise > 100.0
    # measured: 0.180 K and 0.045 K of a 138 K surface rise
    assert e81 < 0.09, e81
    assert e41 / e81 > 3.5, (e41, e81)
    assert abs(r41) < 1e-12 and abs(r81) < 1e-12


# ------------------------------------------------------------------ radiating body
def test_radiating_cube_follows_lumped_ode_to_equilibrium():
    """A small aluminium cube (Bi ~ 2e-3) heated by a flux on its top face and radiating from all
    faces: its mean temperature follows m c dT/dt = q A_top - eps sigma A (T^4 - T_inf^4) and settles
    at T_eq = (T_inf^4 + q A_top/(eps sigma A))^(1/4)."""
    k, rho, c = 200.0, 2700.0, 900.0
    eps, Tinf, T0, q = 0.8, 300.0, 800.0, 2.0e4
    Lc, n = 0.01, 5
    doc = _doc(3, [Lc] * 3, Lc / (n - 1), T0, mat={"density": rho, "specific_heat": c, "conductivity": k},
               surface_heat=[
                   {"name": "rad", "kind": "radiation", "region": {"box": {"lower": [-1] * 3, "upper": [1] * 3}},
                    "emissivity": eps, "ambient_temperature": Tinf},
                   {"name": "sun", "kind": "heat_flux", "region": {"body": "b", "side": "zmax"}, "heat_flux": q}])
    _, ps, op, bcs = _setup(doc)
    areas = bcs.area_by_boundary()
    A, A_top, V = areas["rad"], areas["sun"], float(op.volume.sum())
    assert math.isclose(A, 6 * Lc * Lc, rel_tol=1e-12) and math.isclose(A_top, Lc * Lc, rel_tol=1e-12)
    T_eq = (Tinf ** 4 + q * A_top / (eps * STEFAN_BOLTZMANN * A)) ** 0.25
    rhs = lambda t, y: (q * A_top - eps * STEFAN_BOLTZMANN * A * (y ** 4 - Tinf ** 4)) / (rho * c * V)
    for t in (100.0, 400.0, 3000.0):
        Ts, resid = _run_explicit(ps, op, bcs, t)
        Tm = float(np.sum(op.heat_capacity * Ts) / op.heat_capacity.sum())
        ode = solve_ivp(rhs, (0, t), [T0], rtol=1e-12, atol=1e-9).y[0, -1]
        # lumped error: the faces differ from the mean by the internal spread (0.6 K here, with
        # the one-sided flux); measured 0.027 K at 100 s, 0.006 K at 400 s, 1e-4 K at 3000 s
        assert abs(Tm - ode) < 0.05, (t, Tm, ode, Ts.max() - Ts.min())
        assert abs(resid) < 1e-12
    assert abs(Tm - T_eq) < 0.01, (Tm, T_eq)      # 20 time constants: settled (measured 1e-4 K)
    assert T_eq > Tinf + 100


def test_radiation_implicit_linearised_matches_explicit():
    k, rho, c = 50.0, 8000.0, 500.0
    doc = _doc(2, [0.02, 0.01], 0.0025, 900.0, mat={"density": rho, "specific_heat": c, "conductivity": k},
               surface_heat=[{"name": "rad", "kind": "radiation", "region": {"body": "b", "side": "ymax"},
                              "emissivity": [[0, 1.0], [200, 0.5]], "ambient_temperature": 300.0}])
    _, ps, op, bcs = _setup(doc)
    t_end = 200.0
    Te, _ = _run_explicit(ps, op, bcs, t_end, frac=0.2)
    ledger = {}
    e0 = op.thermal_energy(ps.T_init)
    res = run_implicit_bc(op, bcs, ps.T_init.copy(), [0.0, t_end], scheme="crank_nicolson", dt=1.0,
                          steps_per_output=1, on_output=lambda *a: None, ledger=ledger)
    drop = float(ps.T_init.mean() - Te.mean())
    assert drop > 20
    # CN with radiation linearised per step (dt = 1 s, tau ~ 100s of s): agree to 1e-3 of the drop
    assert np.abs(res["T"] - Te).max() < 1e-3 * drop
    assert abs(op.thermal_energy(res["T"]) - e0 - ledger["boundary_J"]) < 1e-12 * abs(ledger["boundary_J"])


# ------------------------------------------------------------------ time-ramped held temperature
def ramped_face_slab(x, t, L, r, T0, alpha, terms=200):
    """Slab 0..L at T0, face x = 0 held at T0 + r t, x = L adiabatic (Duhamel / eigenfunctions):
    T = T0 + r t + r/(2 alpha) (x^2 - 2 L x) + sum 2 r/(L alpha lam^3) sin(lam x) exp(-alpha lam^2 t),
    lam_n = (2n+1) pi/(2L)."""
    out = T0 + r * t + r / (2 * alpha) * (x ** 2 - 2 * L * x)
    for n in range(terms):
        lam = (2 * n + 1) * math.pi / (2 * L)
        out = out + 2 * r / (L * alpha * lam ** 3) * np.sin(lam * x) * math.exp(-alpha * lam ** 2 * t)
    return out


def _ramp_error(nx, t_end=2000.0):
    L, r, T0 = 0.1, 0.05, 300.0
    doc = _doc(1, [L], L / (nx - 1), T0, temperature_boundaries=[{
        "name": "ramp", "region": {"body": "b", "side": "xmin"},
        "temperature": [[0.0, T0], [t_end, T0 + r * t_end], [2 * t_end, T0 + r * t_end]]}])
    _, ps, op, bcs = _setup(doc)
    T, resid = _run_explicit(ps, op, bcs, t_end)
    assert T[np.argmin(ps.x[:, 0])] == pytest.approx(T0 + r * t_end, abs=1e-9)
    return float(np.abs(T - ramped_face_slab(ps.x[:, 0], t_end, L, r, T0, ALPHA)).max()), resid


def test_time_ramped_held_temperature_series():
    e21, r21 = _ramp_error(21)
    e41, r41 = _ramp_error(41)
    # measured: 0.0189 K and 0.0047 K of a 100 K ramp
    assert e41 < 1e-2, e41
    assert e21 / e41 > 3.5, (e21, e41)
    assert abs(r21) < 1e-12 and abs(r41) < 1e-12


# ------------------------------------------------------------------ ledger through the driver
@pytest.mark.parametrize("integrator", ["explicit", "implicit"])
def test_energy_ledger_closes_with_every_boundary_kind(tmp_path, integrator):
    from sphsolver.simulate import run_scene

    doc = _doc(2, [0.1, 0.05], 0.01, 300.0, temperature_boundaries=[
        {"name": "ramp", "region": {"body": "b", "side": "xmin"}, "temperature": [[0, 300], [50, 400]]}],
        surface_heat=[
            {"name": "q", "kind": "heat_flux", "region": {"body": "b", "side": "ymax"},
             "heat_flux": [[0, 1000], [100, -500]]},
            {"name": "c", "kind": "convection", "region": {"body": "b", "side": "xmax"},
             "heat_transfer_coefficient": [[0, 50], [60, 10]], "ambient_temperature": [[0, 350], [100, 250]]},
            {"name": "r", "kind": "radiation", "region": {"box": {"lower": [0.02, -1], "upper": [0.08, 0.001]}},
             "emissivity": 0.9, "ambient_temperature": 200}])
    doc["time"] = {"end": 100.0, "outputs": [25, 50], "integrator": integrator}
    doc.update(output_vtu=False, checkpoint_interval_s=None)
    res = run_scene(Scene.model_validate(doc), tmp_path, quiet=True)["results"]
    eb = res["energy_balance"]
    assert eb["max_relative_residual"] < 1e-12, eb
    with h5py.File(tmp_path / "particles.h5") as f:
        surf = f["observables/energy/surface_heat_energy_J/value"][...]
        bnd = f["observables/energy/boundary_energy_J/value"][...]
    assert surf[0] == 0.0 and abs(surf[-1]) > 1e3 and abs(bnd[-1] - surf[-1]) > 1e3   # both terms at work


# ------------------------------------------------------------------ config errors
def test_surface_heat_config_errors():
    base = _doc(2, [0.1, 0.05], 0.01)
    bad = dict(base, surface_heat=[{"name": "c", "kind": "convection", "region": {"body": "b", "side": "xmax"},
                                    "heat_flux": 3.0}])
    with pytest.raises(Exception, match="heat_transfer_coefficient"):
        Scene.model_validate(bad)
    bad = dict(base, surface_heat=[{"name": "r", "kind": "radiation", "region": {"body": "b", "side": "xmax"},
                                    "emissivity": 1.5, "ambient_temperature": 300}])
    with pytest.raises(Exception, match=r"\[0, 1\]"):
        Scene.model_validate(bad)
    bad = dict(base, temperature_boundaries=[{"name": "t", "region": {"body": "b", "side": "xmin"},
                                              "temperature": [[0, 300], [0, 310]]}])
    with pytest.raises(Exception, match="increase strictly"):
        Scene.model_validate(bad)
    inside = dict(base, surface_heat=[{"name": "q", "kind": "heat_flux", "heat_flux": 10.0,
                                       "region": {"box": {"lower": [0.03, 0.02], "upper": [0.05, 0.03]}}}])
    sc = Scene.model_validate(inside)
    with pytest.raises(ConfigError, match="free"):
        build_boundary_conditions(sc, build_particles(sc, None))


# ------------------------------------------------------------------ time-dependent prescribed velocity
def test_time_dependent_prescribed_velocity_integrates_to_its_displacement():
    """velocity_boundaries[].scale: the right end of a bar moves at f(t) v0 (f ramps 0 -> 1 over t1,
    then holds): its displacement is v0 (t1/2 + t - t1), exact for the midpoint velocity on
    linear segments (the step grid hits t1); the held left end does not move."""
    from sphsolver.coupled import CoupledSystem, initial_state, mechanical_limit

    L, n, v0 = 0.1, 11, 0.02
    dx = L / (n - 1)
    doc = _doc(2, [L, 0.3 * L], dx, 300.0,
               mat={"density": 2700.0, "specific_heat": 900.0, "conductivity": 200.0, "youngs_modulus": 70e9,
                    "poisson_ratio": 0.3, "thermal_expansion": 0.0},
               physics=["thermal", "mechanical"],
               velocity_boundaries=[{"name": "left", "region": {"body": "b", "side": "xmin"}, "velocity": [0.0, 0.0]},
                                    {"name": "pull", "region": {"body": "b", "side": "xmax"}, "velocity": [v0, None],
                                     "scale": [[0.0, 0.0], [2e-5, 1.0]]}])
    sc = Scene.model_validate(doc)
    ps = build_particles(sc, None)
    op = build_thermal_operator(ps, [], sc.numerics.laplacian)
    system = CoupledSystem(ps, sc.numerics, op.src, sc.numerics.laplacian, sc.time.dt_fraction,
                           op.stability_limit()[0])
    st = initial_state(ps)
    system.rebuild(st)
    dt_lim = mechanical_limit(ps, st, sc.numerics.cfl)
    t1, t_end = 2e-5, 5e-5
    nsteps = int(math.ceil(t_end / (0.5 * dt_lim) / 5.0)) * 5      # t1 = 2/5 t_end on the step grid
    dt = t_end / nsteps
    x0 = st.x.copy()
    for _ in range(nsteps):
        system.step(st, dt, np.inf, False)
    right = np.isclose(ps.x[:, 0], L)
    left = np.isclose(ps.x[:, 0], 0.0)
    want = v0 * (0.5 * t1 + (t_end - t1))
    assert np.allclose(st.x[right, 0] - x0[right, 0], want, rtol=1e-9, atol=0)
    assert np.all(st.x[left, :2] == x0[left, :2])
    assert ps.v_init[right, 0].max() == 0.0                           # f(0) = 0: starts at rest
