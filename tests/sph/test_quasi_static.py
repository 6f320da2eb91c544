"""Quasi-static TMC-SPH (time.mechanics: quasi_static): analytical equilibria, the force
balance, the auto criterion, and the deviation from the explicit dynamic solver on a
reduced plate."""
import math
import tempfile
from pathlib import Path

import h5py
import numpy as np
import pytest

from mdsph.config import validate
from sphsolver.output import read_first_frame
from sphsolver.particles import build_particles
from sphsolver.quasi_static import choose_mechanics
from sphsolver.scene import Scene
from sphsolver.simulate import run_scene


def strip(nx=21, ny=7, L=0.2, E=70e9, nu=0.3, rho=2700.0, c=900.0, alpha=2e-5, dT=50.0, T0=300.0,
          clamp=False, mechanics="quasi_static", **numerics):
    dx = L / (nx - 1)
    d = {
        "name": "strip", "dimension": 2, "resolution": {"dx": dx, "h_over_dx": 1.8},
        "physics": ["thermal", "mechanical"],
        "materials": {"m": {"density": rho, "specific_heat": c, "conductivity": 1e-6, "youngs_modulus": E,
                            "poisson_ratio": nu, "thermal_expansion": alpha}},
        "bodies": [{"name": "b", "material": "m", "box": {"lower": [0.0, 0.0], "upper": [L, (ny - 1) * dx]},
                    "initial_temperature": T0 + dT, "reference_temperature": T0}],
        "time": {"end": 1.0, "outputs": [], "mechanics": mechanics},
        "numerics": {"quasi_static": {"residual_tolerance": 1e-5}, **numerics},
        "output_vtu": False, "checkpoint_interval_s": None,
        "analysis": {"field_snapshots": False},
    }
    if clamp:
        d["velocity_boundaries"] = [
            {"name": "left", "region": {"body": "b", "side": "xmin"}, "velocity": [0.0, None]},
            {"name": "right", "region": {"body": "b", "side": "xmax"}, "velocity": [0.0, None]}]
    return d


def run(d):
    out = Path(tempfile.mkdtemp(prefix="mdsph-qs-"))
    res = run_scene(validate(Scene, d, "<test>"), out, quiet=True)["results"]
    with h5py.File(out / "particles.h5") as f:
        part = f["particles/all"]
        fields = {k: part[f"{k}/value"][-1] for k in ("displacement", "stress", "temperature")}
        fields["initial_position"] = read_first_frame(part, "initial_position")
    return res, fields


@pytest.mark.parametrize("correction,in_plane", [("particle", 0.01), ("lattice", 0.005)])
def test_free_uniform_expansion_is_stress_free_with_the_plane_strain_strain(correction, in_plane):
    """A free plate heated uniformly by dT: in-plane stresses vanish and the in-plane strain
    is (1 + nu) alpha dT_eff (plane strain), dT_eff = dT - 2 beta e from the thermoelastic
    term of the strain increment (beta = 3 K alpha T0/(rho c)); sigma_zz = -E alpha dT_eff.
    Tolerances: 0.5% (the solver is geometrically nonlinear at e ~ 1e-3, the formula
    linear); in-plane stress, the surface truncation of the corrected gradient in a strip of 7
    rows, below 1% of |sigma_zz| with the per-particle momentum correction (the default; measured
    0.67%, the near-face particles' own B) and 0.5% with the lattice factor (measured 0.30%)."""
    E, nu, alpha, dT, rho, c, T0, L = 70e9, 0.3, 2e-5, 50.0, 2700.0, 900.0, 300.0, 0.2
    res, f = run(strip(E=E, nu=nu, alpha=alpha, dT=dT, rho=rho, c=c, T0=T0, L=L, momentum_correction=correction))
    x0, u, s = f["initial_position"], f["displacement"], f["stress"]
    left, right = x0[:, 0] < 1e-9, x0[:, 0] > L - 1e-9
    strain = (u[right, 0].mean() - u[left, 0].mean()) / L
    K = E / (3 * (1 - 2 * nu))
    beta = 3 * K * alpha * T0 / (rho * c)
    e = (1 + nu) * alpha * dT / (1 + 2 * beta * (1 + nu) * alpha)
    assert strain == pytest.approx(e, rel=0.005)
    dT_eff = dT - 2 * beta * e
    assert f["temperature"].mean() - T0 == pytest.approx(dT_eff, rel=1e-3)   # the coupling term is booked
    szz = -E * alpha * dT_eff
    assert np.median(s[:, 2]) == pytest.approx(szz, rel=0.01)
    assert np.max(np.abs(s[:, [0, 1, 3]])) < in_plane * abs(szz)
    q = res["quasi_static"]
    assert res["mechanics"] == "quasi_static" and q["all_converged"]
    assert q["max_residual"] <= 1e-5
    assert q["final"]["net_force_over_gross"] < 1e-10        # pair forces antisymmetric: momentum balance


def test_clamped_strip_stress_and_reactions():
    """A strip clamped in x at both ends (free in y), heated uniformly, linear elastic: eps_xx =
    eps_zz = 0, sigma_yy = 0 give sigma_xx = sigma_zz = -E alpha dT/(1 - nu) (a huge c makes the
    thermoelastic term negligible). The clamps' reactions balance each other (sum of internal
    forces = reactions = 0) and the left one carries -sigma_xx x height within the SPH
    surface truncation (8%: two layers of the lattice of 7 rows lack neighbours)."""
    E, nu, alpha, dT, L = 70e9, 0.3, 2e-5, 50.0, 0.2
    nx, ny = 21, 7
    res, f = run(strip(nx=nx, ny=ny, E=E, nu=nu, alpha=alpha, dT=dT, c=1e9, clamp=True))
    x0, s = f["initial_position"], f["stress"]
    dx = L / (nx - 1)
    interior = (x0[:, 0] > 3 * dx) & (x0[:, 0] < L - 3 * dx)
    expected = -E * alpha * dT / (1 - nu)
    np.testing.assert_allclose(np.median(s[interior, 0]), expected, rtol=0.01)
    np.testing.assert_allclose(np.median(s[interior, 2]), expected, rtol=0.01)
    assert np.max(np.abs(s[interior, 1])) < 0.02 * abs(expected)
    q = res["quasi_static"]
    assert q["all_converged"]
    reac = np.array(q["final"]["reaction_sum"])
    assert abs(reac[0]) < 1e-9 * abs(expected) * dx         # both clamps: equal and opposite
    assert q["final"]["net_force_over_gross"] < 1e-10


@pytest.mark.parametrize("dim", [2, 3])
@pytest.mark.parametrize("correction", ["particle", "lattice"])
def test_clamped_strip_stress_with_each_momentum_correction(dim, correction):
    """The clamped, uniformly heated strip (21 x 7 (x 7) particles) with each momentum sum:
    interior sigma_xx = -E alpha dT/(1 - nu) in plane strain, -E alpha dT in 3D (sigma_yy =
    sigma_zz = 0, eps_xx = 0). Measured (median): particle -0.11 % (2D) / -0.15 % (3D), lattice
    -0.04 % / -0.05 %. The earlier wall rule of the particle correction (held particles and
    their neighbours at the lattice factor) gave -0.85 % / -1.26 %: the 0.5 % bound tells the
    two apart. The largest |sigma_yy| is the surface truncation of 7 rows (1.3 % in 3D)."""
    E, nu, alpha, dT, L = 70e9, 0.3, 2e-5, 50.0, 0.2
    nx, ny = 21, 7
    d = strip(nx=nx, ny=ny, E=E, nu=nu, alpha=alpha, dT=dT, c=1e9, clamp=True, momentum_correction=correction)
    dx = L / (nx - 1)
    expected = -E * alpha * dT / (1 - nu)
    if dim == 3:
        d["dimension"] = 3
        d["bodies"][0]["box"] = {"lower": [0.0, 0.0, 0.0], "upper": [L, (ny - 1) * dx, (ny - 1) * dx]}
        for b in d["velocity_boundaries"]:
            b["velocity"] = [0.0, None, None]
        expected = -E * alpha * dT
    res, f = run(d)
    x0, s = f["initial_position"], f["stress"]
    interior = (x0[:, 0] > 3 * dx) & (x0[:, 0] < L - 3 * dx)
    assert np.median(s[interior, 0]) == pytest.approx(expected, rel=0.005)
    assert np.max(np.abs(s[interior, 1])) < 0.02 * abs(expected)
    assert res["quasi_static"]["all_converged"]
    assert res["momentum_correction"] == correction


PLASTIC_STRIP = dict(E=70e9, nu=0.3, alpha=2e-5, dT=50.0, L=0.2, Y=30e6, nx=21, ny=7)


def plastic_strip(dim=2, **qs):
    """The clamped strip, elastic-perfectly plastic (PLASTIC_STRIP), heated by 50 K at once and
    relaxed quasi-statically from rest to 1e-6 (no shock phase; ``qs`` further
    numerics.quasi_static keys). Returns (results, stress, equivalent plastic strain,
    interior mask) of the last frame."""
    p = PLASTIC_STRIP
    L, nx, ny = p["L"], p["nx"], p["ny"]
    dx = L / (nx - 1)
    d = strip(nx=nx, ny=ny, E=p["E"], nu=p["nu"], alpha=p["alpha"], dT=p["dT"], c=1e9, clamp=True)
    d["materials"]["m"].update(yield_stress=p["Y"], model="elastic_plastic")
    d["numerics"]["quasi_static"].update(shock_transits=0.0, residual_tolerance=1e-6, max_relaxation_steps=200000,
                                        **qs)
    if dim == 3:
        d["dimension"] = 3
        d["bodies"][0]["box"] = {"lower": [0.0, 0.0, 0.0], "upper": [L, (ny - 1) * dx, (ny - 1) * dx]}
        for b in d["velocity_boundaries"]:
            b["velocity"] = [0.0, None, None]
    out = Path(tempfile.mkdtemp(prefix="mdsph-qs-"))
    res = run_scene(validate(Scene, d, "<test>"), out, quiet=True)["results"]
    with h5py.File(out / "particles.h5") as f:
        part = f["particles/all"]
        stress = part["stress/value"][-1]
        eps_p = part["equivalent_plastic_strain/value"][-1]
        x0 = read_first_frame(part, "initial_position")
    interior = (x0[:, 0] > 3 * dx) & (x0[:, 0] < L - 3 * dx)
    return res, stress, eps_p, interior


@pytest.mark.parametrize("dim", [2, 3])
def test_clamped_strip_yields_to_the_perfectly_plastic_state(dim):
    """The clamped strip, elastic-perfectly plastic (yield 30 MPa), heated by 50 K at once and
    relaxed quasi-statically from rest (no shock phase): the elastic answer (-E alpha dT / (1 -
    nu) = 100 MPa in plane strain, -E alpha dT = 70 MPa in 3D) is beyond yield, so the
    interior sits on the yield surface. Plane strain: x and z are both held (eps_xx = eps_zz =
    0) and alike, so sigma_xx = sigma_zz = -sigma_y, sigma_yy = 0, and the plastic strain
    (-a, 2a, -a), a = alpha dT - sigma_y (1 - nu)/E, has the equivalent value 2a (unique: eps_zz
    = 0 holds at every particle). 3D (uniaxial): sigma_xx = -sigma_y; the plastic strain of a
    perfectly plastic bar in uniaxial stress is not unique (it may gather anywhere along the
    bar), so only the stress is checked. With the increment return mapping (the default) the
    relaxation ends there: stress within 0.5 % (measured -0.14 % in 2D, -0.05 % in 3D) and the
    2D plastic strain within 2 % (measured 0.05 %). With the return at every relaxation step
    (``path``) the relaxation's overshoot flows plastically and its rebound unloads
    elastically: the stress ends at -11 MPa (2D) / -7 MPa (3D), off the yield surface, the
    failure this mapping removes."""
    E, nu, alpha, dT, L, Y, nx = (PLASTIC_STRIP[k] for k in ("E", "nu", "alpha", "dT", "L", "Y", "nx"))
    dx = L / (nx - 1)
    got = {}
    for mode in ("increment", "path"):
        res, stress, eps_p, interior = plastic_strip(dim, return_mapping=mode)
        q = res["quasi_static"]
        assert q["all_converged"]
        # momentum balance with the deferred return: the pair forces stay antisymmetric and the
        # two clamps' reactions cancel (as in the elastic strip tests)
        assert q["final"]["net_force_over_gross"] < 1e-10
        assert abs(q["final"]["reaction_sum"][0]) < 1e-9 * Y * dx
        got[mode] = (np.median(stress[interior, 0]), np.median(stress[interior, 2]), np.median(eps_p[interior]))
    print(got)
    sxx, szz, ep = got["increment"]
    if dim == 2:
        a_p = alpha * dT - Y * (1 - nu) / E
        assert szz == pytest.approx(-Y, rel=0.005)
        assert ep == pytest.approx(2 * a_p, rel=0.02)
    assert sxx == pytest.approx(-Y, rel=0.005)
    assert abs(got["path"][0] + Y) > 5 * abs(sxx + Y)


def test_auto_picks_quasi_static_for_the_plates_and_dynamic_for_the_paper_plate():
    from conftest import CONFIGS, load_yaml

    for name, want in (("aluminium_plate", "quasi_static"), ("aluminium_polyimide_plate", "quasi_static"),
                       ("plate2d_thermal_deformation", "dynamic")):
        path = CONFIGS / "sph" / f"{name}.yaml"
        d = load_yaml(path)
        d.setdefault("time", {})["mechanics"] = "auto"
        d["resolution"]["dx"] = d["resolution"]["dx"] * (4 if name != "plate2d_thermal_deformation" else 2)
        for b in d["bodies"]:
            if "dx" in b:
                b["dx"] = b["dx"] * 4
        sc = validate(Scene, d, str(path))
        mode, crit = choose_mechanics(sc, build_particles(sc, str(path)))
        assert mode == want, (name, crit)
        assert (crit["ratio"] > 100) == (want == "quasi_static")


def _plate_pair(tmp_path, dx, end, outputs, dynamic_inertia=None, qs_tolerance=None, **material):
    """The bare aluminium plate at resolution dx, run quasi-statically and dynamically with
    the heat step at 0.05 of its limit (with the default 0.5 the two drivers' different
    heat-step sequences alone move the temperature by ~1% at these coarse resolutions)."""
    from conftest import CONFIGS, load_yaml

    path = str(CONFIGS / "sph" / "aluminium_plate.yaml")
    base = load_yaml(path)
    base["resolution"]["dx"] = dx
    base["time"].update({"end": end, "outputs": outputs, "dt_fraction": 0.05})
    base.update({"output_vtu": False, "checkpoint_interval_s": None})
    base["analysis"].update({"field_snapshots": False, "plot_probes": []})
    base["materials"]["aluminium"].update(material)
    if dynamic_inertia is not None:
        base["numerics"]["inertia_scaling"] = dynamic_inertia
    if qs_tolerance is not None:
        base["numerics"]["quasi_static"] = {"residual_tolerance": qs_tolerance}
    runs = {}
    for mode in ("quasi_static", "dynamic"):
        d = {**base, "time": {**base["time"], "mechanics": mode}}
        runs[mode] = tmp_path / mode
        runs[mode].mkdir()
        res = run_scene(validate(Scene, d, path), runs[mode], scene_path=path, quiet=True)["results"]
        assert res["mechanics"] == mode
    return runs


def test_reduced_elastic_plate_matches_the_dynamic_quasi_static_path(tmp_path):
    """Linear elastic plate (no path dependence), dx 20 mm, 1 s, equilibrium residual 1e-3 (at the
    default 1e-2: von Mises 0.85%, u 3.4%): the quasi-static equilibria
    reproduce the dynamic solver at inertia x1e2 (itself within 0.8% of the paper's inertia
    at dx 10 mm, docs/speed-accuracy.md) along the midline: von Mises within 1% of its peak
    (measured 0.4%), displacement within 3% of its peak (1.5%), each stress component within
    3.5% of the peak stress (2.6%: sigma_xx at the particle next to the 50 K face, where
    T drops 354 K over one dx; 1.0% at dx 10 mm)."""
    from sphsolver.compare_runs import probe_deviation

    runs = _plate_pair(tmp_path, 0.02, 1.0, [0.5], dynamic_inertia=100.0, qs_tolerance=1e-3, model="linear_elastic")
    dev = probe_deviation(runs["quasi_static"], runs["dynamic"])
    print({k: round(v["relative_to_peak"], 4) for k, v in dev.items()})
    peak = dev["von_mises_stress"]["peak_ref"]
    assert dev["von_mises_stress"]["relative_to_peak"] < 0.01
    for comp in ("stress_xx", "stress_yy", "stress_zz"):
        assert dev[comp]["max_abs"] < 0.035 * peak, comp
    assert dev["displacement_x"]["relative_to_peak"] < 0.03


def test_reduced_bare_plate_quasi_static_vs_dynamic(tmp_path):
    """The elastic-plastic bare plate at dx 20 mm to 5 s, quasi-static vs the explicit dynamic
    solver at its default inertia x1e4: midline temperature and thermal stress within 1% of
    the peak (the thermoelastic term is tiny, so both see the same heat equation; measured
    0.1%). The plastic stress field is path dependent (the dynamic solver's answer moves by
    tens of % with its own heat step and inertia scaling: docs/speed-accuracy.md); here only
    a loose bound on the displacement (measured 4.8%) guards against a broken equilibrium."""
    from sphsolver.compare_runs import probe_deviation

    runs = _plate_pair(tmp_path, 0.02, 5.0, [2.5])
    dev = probe_deviation(runs["quasi_static"], runs["dynamic"])
    print({k: round(v["relative_to_peak"], 4) for k, v in dev.items()})
    assert dev["temperature"]["relative_to_peak"] < 0.01
    assert dev["constrained_thermal_stress"]["relative_to_peak"] < 0.01
    assert dev["displacement_x"]["relative_to_peak"] < 0.15


def test_quasi_static_without_artificial_viscosity_is_refused_and_auto_stays_dynamic():
    """Without viscosity the relaxation has no control of the zero-energy modes (a run with
    beta1 = beta2 = 0 did not converge): refused when asked for, dynamic under auto."""
    from mdsph.errors import ConfigError

    with pytest.raises((ValueError, ConfigError), match="artificial viscosity"):
        validate(Scene, strip(beta1=0.0, beta2=0.0), "<test>")
    sc = validate(Scene, strip(mechanics="auto", beta1=0.0, beta2=0.0), "<test>")
    mode, crit = choose_mechanics(sc, build_particles(sc))
    assert mode == "dynamic" and crit["ratio"] > 100


def _bare_plate(tmp_path, tag, sets):
    from conftest import CONFIGS
    from mdsph.config import load_config

    path = CONFIGS / "sph" / "aluminium_plate.yaml"
    sc, _ = load_config(path, Scene, ["resolution.dx=0.01", "time.end=0.5", "time.outputs=[0.5]",
                                      "time.dt_fraction=0.05", "output_vtu=false", "analysis.plot_probes=[]",
                                      "analysis.field_snapshots=false", "checkpoint_interval_s=null", *sets])
    out = tmp_path / tag
    out.mkdir()
    res = run_scene(sc, out, scene_path=str(path), quiet=True)["results"]
    return out, res


def test_bare_plate_plastic_field_quasi_static_increment_return_matches_the_converged_dynamic_run(tmp_path):
    """The elastic-plastic bare plate, dx 10 mm, 0-0.5 s (its largest plastic transient).
    Reference: the explicit dynamic solver at the paper's inertia with the continuous heat
    coupling, converged in the heat step (dt_fraction 0.05 against 0.02: 0.68 % von Mises,
    docs/speed-accuracy.md). With the increment return mapping (the default: each increment's
    trial stress returned once at equilibrium, so the relaxation's overshoot does not flow) the
    quasi-static path with 2 K increments and residual 1e-3 stays within 1.5 % of the von Mises
    peak (measured 0.65 %); with the return at every relaxation step (return_mapping path)
    the same increments are more than twice as far (measured 5.4 %): the relaxation's
    overshoot is plastic flow the slow load never makes. A ramp over 3 transits brings the path
    mode back (measured 0.69 %), at twice the steps."""
    from sphsolver.compare_runs import probe_deviation

    ref, _ = _bare_plate(tmp_path, "dynamic", ["time.mechanics=dynamic", "numerics.inertia_scaling=1"])
    common = ["time.mechanics=quasi_static", "numerics.quasi_static.temperature_increment=2",
              "numerics.quasi_static.residual_tolerance=1e-3"]
    inc, res = _bare_plate(tmp_path, "increment", common)
    path, _ = _bare_plate(tmp_path, "path", common + ["numerics.quasi_static.return_mapping=path"])
    ramp, _ = _bare_plate(tmp_path, "ramp", common + ["numerics.quasi_static.return_mapping=path",
                                                      "numerics.quasi_static.ramp_transits=3"])
    d_inc, d_path, d_ramp = (probe_deviation(r, ref) for r in (inc, path, ramp))
    for d in (d_inc, d_path, d_ramp):
        print({k: round(v["relative_to_peak"], 4) for k, v in d.items()})
    assert res["quasi_static"]["all_converged"]
    assert d_inc["temperature"]["relative_to_peak"] < 1e-3
    for d in (d_inc, d_ramp):
        assert d["von_mises_stress"]["relative_to_peak"] < 0.015
        peak = d["von_mises_stress"]["peak_ref"]
        for comp in ("stress_xx", "stress_yy", "stress_zz"):
            assert d[comp]["max_abs"] < 0.02 * peak, comp
    assert d_path["von_mises_stress"]["relative_to_peak"] > 2 * d_inc["von_mises_stress"]["relative_to_peak"]


def test_frozen_momentum_correction_packs_the_same_stress_and_reaches_the_same_equilibrium(tmp_path):
    """numerics.quasi_static.frozen_correction: the relaxation reads the per-particle momentum
    correction B_i from an array refreshed once per relaxation call (kernels.solid_step.
    momentum_corrections) instead of recomputing it at every step. (1) At the positions it was
    computed from, the packed stress rows are the ones of the per-step B (to rounding), also
    next to a held face. (2) On the bare plate (dx 10 mm, 0-0.5 s, 2 K increments) the
    equilibrium is the per-step one to well inside the residual tolerance (the residual check
    always uses the current B): measured 1e-7 of the stress peak; the bound is 1e-4."""
    from sphsolver.kernels.solid_step import MOM_WIDTH_2D, momentum_corrections, pack_stress_state
    from sphsolver.neighbours import build_neighbour_slots

    rng = np.random.default_rng(5)
    dx, h = 0.01, 0.018
    g = np.arange(9) * dx
    xy = np.array([(a, b) for a in g for b in g]) + rng.normal(0, 0.05 * dx, (81, 2))
    n = xy.shape[0]
    x = np.zeros((n, 3))
    x[:, :2] = xy
    nbr, _ = build_neighbour_slots(xy, 2 * h)
    rho = np.full(n, 2700.0) * (1 + 1e-3 * rng.random(n))
    mass = np.full(n, 2700.0 * dx * dx)
    S = rng.normal(0, 1e6, (n, 3, 3))
    S = 0.5 * (S + S.transpose(0, 2, 1))
    held = np.zeros((n, 3), dtype=np.bool_)
    held[xy[:, 0] < 0.5 * dx, 0] = True                 # a held face: its B is the free neighbours' mean
    mech = np.ones(n, dtype=np.bool_)
    one = np.ones(n)
    args = lambda P, frozen, B: (x, np.zeros((n, 3)), rho, mass, S, 300.0 * one, 2700.0 * one, 70e9 * one,  # noqa: E731
                                 2e-5 * one, 300.0 * one, 70e9 * one, 900.0 * one, mech, 1.0, False, P, nbr, h, 2,
                                 True, 1.0, held, 30e6 * one, np.full(n, 2), False, S.copy(), 1, frozen, B)
    P_step, P_frozen = np.zeros((n, MOM_WIDTH_2D)), np.zeros((n, MOM_WIDTH_2D))
    pack_stress_state(*args(P_step, False, np.zeros((1, 6))))
    B = np.zeros((n, 6))
    momentum_corrections(x, rho, mass, mech, held, nbr, h, 2, 1.0, B)
    pack_stress_state(*args(P_frozen, True, B))
    assert np.abs(B).max() > 0.5                         # B ~ I, not left at zero
    assert np.allclose(P_frozen, P_step, rtol=1e-12, atol=1e-12 * np.abs(P_step).max())

    common = ["time.mechanics=quasi_static", "numerics.quasi_static.temperature_increment=2",
              "numerics.quasi_static.residual_tolerance=1e-3"]
    out_f, res_f = _bare_plate(tmp_path, "frozen", common + ["numerics.quasi_static.frozen_correction=true"])
    out_s, res_s = _bare_plate(tmp_path, "per_step", common + ["numerics.quasi_static.frozen_correction=false"])
    assert res_f["quasi_static"]["all_converged"] and res_s["quasi_static"]["all_converged"]
    with h5py.File(out_f / "particles.h5") as a, h5py.File(out_s / "particles.h5") as b:
        sf, ss = a["particles/all/stress/value"][-1], b["particles/all/stress/value"][-1]
        vf, vs = a["particles/all/von_mises_stress/value"][-1], b["particles/all/von_mises_stress/value"][-1]
    assert np.abs(vf - vs).max() < 1e-4 * np.abs(vs).max()
    assert np.abs(sf - ss).max() < 1e-4 * np.abs(vs).max()


def test_dynamic_mechanics_with_scaled_inertia_on_a_plastic_body_is_flagged(tmp_path):
    """The inertia-scaled explicit solver gets the plastic field wrong (17 % of the von Mises
    peak at x1e4 on the bare plate: docs/speed-accuracy.md): such a run says so on the console
    and in results.notices; the quasi-static run and the paper-inertia run of the same plate do not."""
    short = ["time.end=0.02", "time.outputs=[0.02]"]
    _, dyn = _bare_plate(tmp_path, "dyn1e4", ["time.mechanics=dynamic", *short])
    _, dyn1 = _bare_plate(tmp_path, "dyn1", ["time.mechanics=dynamic", "numerics.inertia_scaling=1",
                                             "time.end=2e-4", "time.outputs=[2e-4]"])
    _, qs = _bare_plate(tmp_path, "qs", ["time.mechanics=quasi_static", *short])
    assert len(dyn["notices"]) == 1 and "inertia_scaling 10000" in dyn["notices"][0]
    assert dyn1["notices"] == [] and qs["notices"] == []


def test_a_diverging_relaxation_stops_with_its_diagnostic():
    """Too little artificial viscosity (beta 0.05) and the relaxation's pseudo-step at its CFL
    limit: the clamped strip's zero-energy modes grow and the particles run off while the state
    is still finite. The relaxation stops with the particle and the distance named (before,
    the neighbour search saw the thrown particle: a wrapped cell count and a segfault on the
    insulated plate, a 'density <= 0 at step 0' message on this strip)."""
    from mdsph.errors import InstabilityError

    d = strip(clamp=True, beta1=0.05, beta2=0.05)
    d["numerics"]["quasi_static"]["cfl"] = 1.0
    with pytest.raises(InstabilityError, match=r"relaxation at t = 0 s diverged: particle \d+ moved .* m since the "
                                               r"neighbour build \(the bodies span 0.21 m\)"):
        run(d)
    # the same strip with the default viscosity relaxes
    res, _ = run(strip(clamp=True))
    assert res["quasi_static"]["all_converged"]
