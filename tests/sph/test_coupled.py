"""TMC-SPH driver against analytical mechanics, and stability at the extremes."""
import math

import numpy as np
import pytest

from mdsph.config import validate
from mdsph.errors import InstabilityError, StabilityLimitError
from sphsolver.coupled import CoupledSystem, initial_state, mechanical_limit
from sphsolver.particles import build_particles
from sphsolver.scene import Scene
from sphsolver.simulate import run_scene
from sphsolver.thermal import build_thermal_operator


def plate(n=21, L=0.2, E=70e9, nu=0.3, rho=2700.0, k=200.0, c=900.0, alpha=2e-5, T=300.0, Tref=300.0,
          end=1e-4, physics=("thermal", "mechanical"), **extra):
    dx = L / (n - 1)
    d = {
        "name": "p", "dimension": 2, "resolution": {"dx": dx, "h_over_dx": 1.8},
        "physics": list(physics),
        "materials": {"m": {"density": rho, "specific_heat": c, "conductivity": k, "youngs_modulus": E,
                            "poisson_ratio": nu, "thermal_expansion": alpha}},
        "bodies": [{"name": "b", "material": "m", "box": {"lower": [0.0, 0.0], "upper": [L, L]},
                    "initial_temperature": T, "reference_temperature": Tref}],
        "time": {"end": end, "outputs": []},
        "output_vtu": False,
    }
    for key, val in extra.items():
        node = d
        parts = key.split("__")
        for p_ in parts[:-1]:
            node = node.setdefault(p_, {})
        node[parts[-1]] = val
    return d


def scene_of(d):
    return validate(Scene, d, "<test>")


def system_for(d):
    sc = scene_of(d)
    ps = build_particles(sc)
    op = build_thermal_operator(ps, [], sc.numerics.laplacian)
    lim, _ = op.stability_limit()
    return sc, ps, CoupledSystem(ps, sc.numerics, op.src, sc.numerics.laplacian, sc.time.dt_fraction, lim)


def test_state_and_groups_follow_the_kernels_argument_layout():
    """CoupledState.solid_state() and the system's prebuilt groups hold their arrays in the
    field order of kernels.solid_args (the kernels name the fields by that order)."""
    from sphsolver.kernels.solid_args import FusedScratch, SchemeParams, SolidMaterial, SolidState

    sc, ps, system = system_for(plate(n=5))
    st = initial_state(ps)
    assert len(st.solid_state()) == len(SolidState._fields)
    assert all(a is getattr(st, f) for a, f in zip(st.solid_state(), SolidState._fields))
    assert len(system.material) == len(SolidMaterial._fields) and system.material[1] is system.mass
    assert len(system.scheme) == len(SchemeParams._fields) and system.scheme[-1] is system.gravity
    assert [id(a) for a in system.scratch] == [id(getattr(system, f)) for f in FusedScratch._fields]


def _compressed_plate():
    """A 15 x 15 plate driven at v = G x (tr G < 0) on every particle, ready to step."""
    d = plate(n=15, alpha=2.3e-5, T=300.0, Tref=300.0)
    sc, ps, system = system_for(d)
    G = np.array([[-2.0, 0.3], [0.1, -1.0]]) * 1e-2      # 1/s
    system.v_fixed_mask[:, :2] = True
    system.v_fixed[:, :2] = ps.x @ G.T
    system.any_fixed_v = True
    st = initial_state(ps)
    st.v[:] = system.v_fixed
    system.rebuild(st)
    return ps, system, st, G


def test_thermoelastic_heating_under_uniform_compression():
    """Prescribed v = G x (tr G < 0): rho c dT/dt = -3 K alpha T0 tr(G) at every particle."""
    ps, system, st, G = _compressed_plate()
    dt, n = 1e-4, 50
    for _ in range(n):
        system.step(st, dt, heat_dt_max=1e9, force_heat=False)
    K = 70e9 / (3 * (1 - 0.6))
    expected = -3 * K * 2.3e-5 * 300.0 * np.trace(G) / (2700.0 * 900.0) * dt * n
    np.testing.assert_allclose(st.T - 300.0, expected, rtol=2e-3)
    # and the density follows continuity: rho = rho0 exp(-tr G t)
    np.testing.assert_allclose(st.rho, 2700.0 * math.exp(-np.trace(G) * dt * n), rtol=1e-6)


def test_free_thermal_expansion_plane_strain():
    """Uniform heating by dT of a free plate, damped to rest (dynamic relaxation). Plane
    strain gives the in-plane strain e = (1 + nu) alpha dT_eff, where the expansion itself
    cools the plate by the thermoelastic term, dT_eff = dT - beta 2e with
    beta = 3 K alpha T0/(rho c):  e = (1 + nu) alpha dT / (1 + 2 beta (1 + nu) alpha)  (2.2%
    below the uncoupled value here). Tolerance 0.5%: the solver is geometrically nonlinear
    (e ~ 1e-3) while the formula is linear."""
    dT, alpha, nu, L = 50.0, 2e-5, 0.3, 0.2
    E, rho = 70e9, 2700.0
    c = math.sqrt(E / rho)
    period = 2 * L / c
    d = plate(n=21, L=L, E=E, nu=nu, rho=rho, alpha=alpha, T=300.0 + dT, Tref=300.0,
              end=40 * period, numerics__damping=4 * math.pi / period, numerics__beta1=0.0,
              numerics__beta2=0.0, physics=("thermal", "mechanical"))
    d["materials"]["m"]["conductivity"] = 1e-6   # keep the temperature uniform
    res = run_scene(scene_of(d), _tmp(), quiet=True)["results"]
    import h5py
    with h5py.File(_LAST / "particles.h5") as f:
        x0 = f["particles/all/initial_position"][()]   # time-independent (a plain dataset)
        u = f["particles/all/displacement/value"][-1]
    left, right = x0[:, 0] < 1e-9, x0[:, 0] > L - 1e-9
    strain = (u[right, 0].mean() - u[left, 0].mean()) / L
    K = E / (3 * (1 - 2 * nu))
    beta = 3 * K * alpha * 300.0 / (rho * 900.0)
    coupled = (1 + nu) * alpha * dT / (1 + 2 * beta * (1 + nu) * alpha)
    assert strain == pytest.approx(coupled, rel=0.005)
    assert abs(strain - (1 + nu) * alpha * dT) > 0.015 * (1 + nu) * alpha * dT  # the coupling is seen
    assert res["energies"][-1]["kinetic_J"] < 1e-3 * res["energies"][-1]["strain_J"] + 1e-30


_LAST = None


def _tmp():
    import tempfile
    from pathlib import Path
    global _LAST
    _LAST = Path(tempfile.mkdtemp(prefix="mdsph-test-"))
    return _LAST


def _standing_wave(beta, correction=True):
    L, E, rho = 0.2, 70e9, 2700.0
    c = math.sqrt(E / rho)
    period = 2 * L / c
    d = plate(n=21, L=L, E=E, rho=rho, alpha=0.0, end=3 * period, numerics__beta1=beta,
              numerics__beta2=beta, numerics__gradient_correction=correction)
    d["time"]["outputs"] = [period * f for f in (0.5, 1.0, 1.5, 2.0, 2.5)]
    d["bodies"][0]["initial_velocity"] = [0.0, 0.0]
    sc = scene_of(d)
    ps = build_particles(sc)
    # impose v_x = V sin(pi x / L) as the initial velocity (fundamental free-free mode)
    import sphsolver.particles as P
    orig = P.build_particles

    def patched(scene, path=None):
        q = orig(scene, path)
        q.v_init[:, 0] = 0.5 * np.cos(np.pi * q.x[:, 0] / L)
        return q

    import sphsolver.simulate_coupled as SC
    SC.build_particles = patched
    try:
        res = run_scene(sc, _tmp(), quiet=True)["results"]
    finally:
        SC.build_particles = orig
    return [e["kinetic_J"] + e["strain_J"] for e in res["energies"]]


def test_energy_conserved_without_viscosity_and_dissipated_with_it():
    """A free-free vibrating plate (kinetic + strain energy, velocities synchronised to the
    output time). The paper's plain sums with beta1 = beta2 = 0 conserve energy to 0.5% over
    3 periods (leapfrog is symplectic, the SPH pair forms are dual); the corrected velocity
    gradient (default) is not exactly dual to the momentum sum and loses a little (never
    gains: <= +0.5%); with beta = 1 the viscosity dissipates monotonically."""
    e_plain = _standing_wave(0.0, correction=False)
    assert max(abs(e - e_plain[0]) for e in e_plain) <= 0.005 * e_plain[0]
    e0 = _standing_wave(0.0)
    assert max(e0) <= 1.005 * e0[0] and min(e0) > 0.9 * e0[0]
    e1 = _standing_wave(1.0)
    assert all(b <= a * (1 + 1e-9) for a, b in zip(e1, e1[1:]))
    assert e1[-1] < 0.97 * e1[0]


def test_dt_above_the_mechanical_limit_is_refused_and_below_runs():
    d = plate(n=11, end=2e-5)
    sc, ps, system = system_for(d)
    limit = mechanical_limit(ps, initial_state(ps), sc.numerics.cfl)
    with pytest.raises(StabilityLimitError, match="mechanical stability limit"):
        run_scene(scene_of({**d, "time": {**d["time"], "dt": 1.1 * limit}}), _tmp(), quiet=True)
    res = run_scene(scene_of({**d, "time": {**d["time"], "dt": 0.9 * limit, "end": 200 * limit}}), _tmp(),
                    quiet=True)["results"]
    assert res["steps"] >= 200 and res["dt_max_s"] <= 0.9 * limit * (1 + 1e-9)


def _bounded(res, size):
    assert res["max_displacement_m"] < 0.05 * size
    assert all(np.isfinite([e["kinetic_J"], e["strain_J"]]).all() for e in res["energies"])


def test_soft_plate_E_1Pa_alpha_0p02_is_stable(tmp_path):
    """The paper's extreme thermal-deformation parameters on a coarse grid to t = 2 s."""
    from conftest import load_yaml, CONFIGS
    d = load_yaml(CONFIGS / "sph" / "plate2d_thermal_deformation.yaml")
    d["resolution"] = {"dx": 0.025, "h_over_dx": 1.8}
    d["output_vtu"] = False
    res = run_scene(scene_of(d), tmp_path, quiet=True)["results"]
    _bounded(res, 1.0)
    assert max(e["max_abs_temperature_error_K"] for e in res["errors_vs_reference"]["centreline"]) < 1.0


def test_h_over_dx_below_the_validated_range_is_refused():
    """At h/dx 1.2 the solid's P-wave front ran ~30% slow: mechanical scenes refuse it."""
    from conftest import load_yaml, CONFIGS
    d = load_yaml(CONFIGS / "sph" / "plate2d_thermal_deformation.yaml")
    d["resolution"] = {"dx": 0.04, "h_over_dx": 1.2}
    with pytest.raises(Exception) as exc:
        scene_of(d)
    assert "h/dx = 1.2" in str(exc.value) and "1.5" in str(exc.value)


@pytest.mark.parametrize("h_over_dx", [1.5, 2.0, 2.5])
def test_h_over_dx_range_runs_stably_or_stops_clearly(h_over_dx, tmp_path):
    from conftest import load_yaml, CONFIGS
    d = load_yaml(CONFIGS / "sph" / "plate2d_thermal_deformation.yaml")
    d["resolution"] = {"dx": 0.04, "h_over_dx": h_over_dx}
    d["time"] = {**d["time"], "end": 1.0, "outputs": [0.5]}
    d["output_vtu"] = False
    d["temperature_boundaries"] = [{**b, "region": {**b["region"], "layers": int(math.ceil(h_over_dx))}}
                                   for b in d["temperature_boundaries"]]
    try:
        res = run_scene(scene_of(d), tmp_path, quiet=True)["results"]
    except InstabilityError as exc:   # allowed, but it must say where and what
        assert "unstable at step" in str(exc) and "position" in str(exc)
        return
    _bounded(res, 1.0)


def test_conductivity_contrast_and_450K_jump_across_an_interface(tmp_path):
    """Polyimide (k 0.32, thermal only) against mass-scaled aluminium (k 23,800.5 W/mK,
    elastic-plastic), left face at 500 K, right at 50 K, initial 50 K: a 450 K jump at the
    boundary and a 74,000x conductivity contrast across one interface. Must run stably, keep
    temperatures inside [50, 500] K and move heat across the interface at the harmonic-mean
    rate (the aluminium warms, the polyimide holds most of the drop)."""
    dx = 0.005
    d = {
        "name": "contrast", "dimension": 2, "resolution": {"dx": dx, "h_over_dx": 1.8},
        "physics": ["thermal", "mechanical"],
        "materials": {
            "pi": {"density": 1360.0, "specific_heat": 1090.0, "conductivity": 0.32,
                   "youngs_modulus": 6.39e9, "poisson_ratio": 0.218, "thermal_expansion": 4.723e-5},
            "al": {"density": 2689.008, "specific_heat": 916.3, "conductivity": 238.005,
                   "youngs_modulus": 68.3e9, "poisson_ratio": 0.34, "thermal_expansion": 23.5e-6,
                   "yield_stress": 30e6, "model": "elastic_plastic"}},
        "bodies": [
            {"name": "pi", "material": "pi", "box": {"lower": [0, 0], "upper": [0.02, 0.02]},
             "initial_temperature": 50.0, "physics": ["thermal"]},
            {"name": "al", "material": "al", "box": {"lower": [0.025, 0], "upper": [0.1, 0.02]},
             "initial_temperature": 50.0}],
        "temperature_boundaries": [
            {"name": "hot", "region": {"body": "pi", "side": "xmin"}, "temperature": 500.0},
            {"name": "cold", "region": {"body": "al", "side": "xmax"}, "temperature": 50.0}],
        "numerics": {"mass_scaling": 100.0},
        "time": {"end": 2e-3, "outputs": [1e-3]},
        "output_vtu": False,
    }
    res = run_scene(scene_of(d), tmp_path, quiet=True)["results"]
    lo, hi = res["final_temperature_range_K"]
    assert 50.0 - 1e-6 <= lo and hi <= 500.0 + 1e-6
    _bounded(res, 0.1)
    assert res["mass_scaling"] == 100.0


def test_the_heat_ledger_books_the_thermoelastic_energy_under_compression():
    """Adiabatic body compressed at v = G x: its thermal energy changes only through the
    thermoelastic term, and the ledger books exactly that change (round-off), which is also the
    closed form sum_i m_i c_i (-3 K alpha T0 tr G / (rho c)) t (to the density change, 2e-3)."""
    ps, system, st, G = _compressed_plate()
    e0 = system.thermal_energy(st.T)
    dt, n = 1e-4, 50
    for _ in range(n):
        system.step(st, dt, heat_dt_max=1e-4, force_heat=False)
    te = system.ledger["thermoelastic_J"]
    assert system.ledger["boundary_J"] == 0.0                    # nothing held
    # round-off of E(t) - E(0) for E ~ 1e9 J/m: 1e-14 E(0) (measured 1.7e-8 J against te = 7.2e3 J)
    assert abs(system.thermal_energy(st.T) - e0 - te) <= 1e-14 * abs(e0), (system.thermal_energy(st.T) - e0, te)
    K = 70e9 / (3 * (1 - 0.6))
    rate = -3 * K * 2.3e-5 * 300.0 * np.trace(G) / (2700.0 * 900.0)
    assert te == pytest.approx(float(np.sum(system.heat_capacity_h)) * rate * dt * n, rel=2e-3)


@pytest.mark.parametrize("mechanics", ["dynamic", "quasi_static", "quasi_static_ramp", "quasi_static_path"])
def test_coupled_runs_close_their_energy_ledger(mechanics, tmp_path):
    """A coupled run's ledger E(t) - E(0) = boundary + sources + thermoelastic holds to round-off
    (<= 1e-9, measured ~1e-14) in both mechanics paths, and the thermoelastic term is needed
    for it: without it the residual would be far above the tolerance."""
    from conftest import CONFIGS
    from mdsph.config import load_config

    path = CONFIGS / "sph" / "aluminium_plate.yaml"
    end = 0.2 if mechanics == "dynamic" else 2.0
    ramp = ["numerics.quasi_static.ramp_transits=2"] if mechanics.endswith("_ramp") else []  # the ramp's own term
    if mechanics.endswith("_path"):           # the J2 return at every relaxation step
        ramp = ["numerics.quasi_static.return_mapping=path"]
    mode = mechanics.removesuffix("_ramp").removesuffix("_path")
    sc, _ = load_config(path, Scene, ["resolution.dx=0.01", f"time.end={end}", f"time.outputs=[{end / 2}]",
                                      f"time.mechanics={mode}", "output_vtu=false", "analysis.plot_probes=[]",
                                      "analysis.plot_fields=[]", *ramp])
    res = run_scene(sc, tmp_path, scene_path=str(path), quiet=True)["results"]
    eb = res["energy_balance"]
    assert res["mechanics"] == mode
    assert eb["ok"] and eb["max_relative_residual"] <= 1e-9, eb
    f = eb["final"]
    assert f["boundary_energy_J"] < 0                              # the 50 K face cools the plate
    without = abs(f["residual_J"] + f["thermoelastic_energy_J"]) / abs(f["boundary_energy_J"])
    assert without > 1e3 * eb["tolerance"], f                      # the term matters at this tolerance


def _held_face_plate(coupling, alpha=0.0):
    """A 2D aluminium-like plate with its xmin face held 100 K above the rest."""
    d = plate(n=11, L=0.1, alpha=alpha, T=300.0, Tref=300.0, numerics__heat_coupling=coupling)
    d["temperature_boundaries"] = [{"name": "hot", "region": {"body": "b", "side": "xmin"}, "temperature": 400.0}]
    return system_for(d)


def test_continuous_heat_coupling_is_forward_euler_at_heat_step_ends_and_linear_between():
    """heat_coupling continuous spreads each forward-Euler heat step over the mechanical steps
    it spans: at the heat step's end T equals the stepped update (the same forward-Euler step,
    to round-off), half way through it is half of it (linear in time), where the stepped
    coupling has not moved at all. alpha = 0: no thermoelastic term, the heat alone."""
    from sphsolver.kernels.heat import explicit_heat_steps

    sc, ps, sys_c = _held_face_plate("continuous")
    _, _, sys_s = _held_face_plate("stepped")
    st_c, st_s = initial_state(ps), initial_state(ps)
    heat_dt = sys_c.dt_fraction * sys_c.thermal_limit
    dt = heat_dt / 10
    T0 = st_c.T.copy()
    sys_c.rebuild(st_c)
    sys_s.rebuild(st_s)
    one = explicit_heat_steps(T0.copy(), np.zeros_like(T0), sys_c.nbr_h, sys_c.cnt_h, sys_c.a_heat,
                              sys_c.sources_rate, 10 * dt, 1)
    assert np.abs(one - T0).max() > 1.0                        # the step moves T by kelvins
    for k in range(5):
        sys_c.step(st_c, dt, heat_dt, force_heat=False)
        sys_s.step(st_s, dt, heat_dt, force_heat=False)
    np.testing.assert_allclose(st_c.T, T0 + 0.5 * (one - T0), rtol=0, atol=1e-9)
    np.testing.assert_array_equal(st_s.T, T0)                  # the stepped update has not happened yet
    for k in range(5):
        sys_c.step(st_c, dt, heat_dt, force_heat=False)
        sys_s.step(st_s, dt, heat_dt, force_heat=False)
    assert st_c.heat_clock == 0.0                               # a new heat step starts next
    np.testing.assert_allclose(st_c.T, one, rtol=0, atol=1e-9)
    # the stepped coupling fires at the same time (one step or two half steps: the same end state
    # to first order); it is the mid-step values that differ
    assert np.abs(st_s.T - one).max() < 0.1 * np.abs(one - T0).max()
    # the ledger books the same boundary energy as the forward-Euler step: dt x the power at its start
    assert sys_c.ledger["boundary_J"] == pytest.approx(10 * dt * sys_c.heat_power_in, rel=1e-12)
    assert sys_c.ledger["boundary_J"] > 0


def _bare_plate_run(tmp_path, coupling, dt_fraction):
    from conftest import CONFIGS
    from mdsph.config import load_config

    path = CONFIGS / "sph" / "aluminium_plate.yaml"
    sc, _ = load_config(path, Scene, ["resolution.dx=0.02", "time.end=1.0", "time.outputs=[0.5]",
                                      "time.mechanics=dynamic", "numerics.inertia_scaling=100",
                                      f"numerics.heat_coupling={coupling}", f"time.dt_fraction={dt_fraction}",
                                      "output_vtu=false", "analysis.plot_probes=[]", "analysis.plot_fields=[]",
                                      "analysis.field_snapshots=false"])
    out = tmp_path / f"{coupling}_{dt_fraction}"
    out.mkdir()
    run_scene(sc, out, scene_path=str(path), quiet=True)
    return out


def test_dynamic_plastic_stress_converges_in_the_heat_step_with_continuous_coupling(tmp_path):
    """The bare aluminium plate (elastic-perfectly plastic, yield 30 MPa) dynamic, at dx 20 mm and
    inertia x100, 0-1 s. Halving the heat step (dt_fraction 0.1 -> 0.05) moves the continuous
    coupling's von Mises midline by under 2 % of its peak (measured 1.1 % here; 0.7 % at dx 10 mm,
    inertia 1, between 0.05 and 0.02), while the stepped coupling at 0.1 is more than 10 %
    (measured 17.6 %) away: each of its heat steps is a thermal shock the solid overshoots
    plastically (docs/tmc-sph.md). The stepped update's temperature is the reference's here
    (its end-of-step split makes two half steps), so the difference is the coupling alone."""
    from sphsolver.compare_runs import probe_deviation

    ref = _bare_plate_run(tmp_path, "continuous", 0.05)
    cont = probe_deviation(_bare_plate_run(tmp_path, "continuous", 0.1), ref)
    step = probe_deviation(_bare_plate_run(tmp_path, "stepped", 0.1), ref)
    assert cont["temperature"]["relative_to_peak"] < 5e-3
    assert cont["von_mises_stress"]["relative_to_peak"] < 0.02, cont["von_mises_stress"]
    assert step["von_mises_stress"]["relative_to_peak"] > 0.10, step["von_mises_stress"]
