"""1D layered-bar FDM reference (sphsolver/fdm.py, `mdsph fdm`, sphsolver/compare.py).

References: the slab series (sphsolver.analytical), the exact series-resistance steady state,
the two-semi-infinite-media contact solution (erf profiles, effusivity-weighted contact
temperature), the analytic eigenvalues of the 3-point operator, and an SPH `simulate` run of
the same rod. Tolerances are derived in the comments; nothing is a stored result.
"""
from __future__ import annotations

import math

import h5py
import numpy as np
import pytest

from conftest import CONFIGS, load_yaml, read_summary, run_mdsph, write_yaml
from sphsolver import fdm
from sphsolver.analytical import slab_series
from sphsolver.compare import fdm_profile, max_midline_difference, probe_temperature

# paper Sec. 5 materials, physical values (the cards), SI
AL = dict(rho=2689.008, c=916.3, k=238.005)
PI = dict(rho=1360.0, c=1090.0, k=0.32)
# paper Sec. 4.1 rod (configs/sph/rod1d_heat.yaml)
ROD = dict(L=2.0, rho=2000.0, c=100.0, k=106.0, T0=373.0, TB=273.0)
ROD_D = ROD["k"] / (ROD["rho"] * ROD["c"])


def rod_grid(n: int) -> fdm.BarGrid:
    return fdm.discretise_bar([ROD["L"]], [ROD["rho"]], [ROD["c"]], [ROD["k"]], n)


def rod_error(n: int, times, dt: float, scheme="crank_nicolson") -> list[float]:
    g = rod_grid(n)
    sol = fdm.solve_bar(g, ROD["T0"], ROD["TB"], ROD["TB"], times, dt, scheme)
    return [float(np.abs(sol.temperature[j] - slab_series(g.x, t, ROD["L"], ROD["T0"], ROD["TB"], ROD_D)).max())
            for j, t in enumerate(sol.times) if t > 0]


# ----------------------------------------------------------------------------- (a) single layer
def test_single_layer_vs_slab_series_second_order_in_space():
    """CN with dt = 0.01 s (its time error, measured below, is < 1e-5 K at this dt: far under
    the spatial error) on 51/101/201 nodes vs the series at 10 and 100 s. A second-order
    scheme's error falls 4x per halving of dx; we require 3.5..4.5 (a first-order defect,
    e.g. a wrong end-node treatment, gives ~2)."""
    times = [10.0, 100.0]
    errs = {n: rod_error(n, times, 0.01) for n in (51, 101, 201)}
    for j in range(len(times)):
        for coarse, fine in ((51, 101), (101, 201)):
            ratio = errs[coarse][j] / errs[fine][j]
            assert 3.5 < ratio < 4.5, (times[j], coarse, fine, errs)
    # at the paper rod resolution (201 nodes, dx 0.01) the leading error term
    # (dx^2/12) |T_xxxx| D t is ~0.026 K at 10 s; the SPH docs quote 0.058 K there (explicit).
    assert errs[201][0] < 0.05 and errs[201][1] < 0.005


@pytest.mark.parametrize("scheme,order", [("crank_nicolson", 2), ("backward_euler", 1)])
def test_time_convergence_order(scheme, order):
    """Fixed 201-node grid, error against the same grid at dt = 1e-3 s (isolates the time
    error): halving dt divides it by 2^order (CN with its Rannacher start: 4; BE: 2); accept
    +-15 % (measured 3.96/3.98 and 2.00/2.00)."""
    g = rod_grid(201)
    ref = fdm.solve_bar(g, ROD["T0"], ROD["TB"], ROD["TB"], [10.0], 1e-3).temperature[-1]
    e = [np.abs(fdm.solve_bar(g, ROD["T0"], ROD["TB"], ROD["TB"], [10.0], dt, scheme).temperature[-1] - ref).max()
         for dt in (0.4, 0.2, 0.1)]
    for a, b in zip(e[:-1], e[1:]):
        assert abs(a / b / 2 ** order - 1) < 0.15, e


def test_rannacher_start_damps_the_initial_jump():
    """Early time, large steps (t = 2 s, 4 CN steps of 0.5 s, r = D dt/dx^2 = 2.65): the jump of
    the end temperatures at t = 0 excites the grid's shortest modes, which plain CN damps only
    by |(1 - 2r)/(1 + 2r)| per step; the 4 backward-Euler quarter steps remove them. Measured
    error vs dt = 1e-3 s: 0.13 K with the start, 2.06 K without; require a 5x reduction."""
    g = rod_grid(201)
    ref = fdm.solve_bar(g, ROD["T0"], ROD["TB"], ROD["TB"], [2.0], 1e-3).temperature[-1]
    err = {s: np.abs(fdm.solve_bar(g, ROD["T0"], ROD["TB"], ROD["TB"], [2.0], 0.5, startup_steps=s)
                     .temperature[-1] - ref).max() for s in (4, 0)}
    assert err[0] > 5 * err[4], err


# ----------------------------------------------------------------------------- (b) two layers
def two_layer(n: int, scale: float = 1.0, thickness=(0.05, 0.45)) -> fdm.BarGrid:
    return fdm.discretise_bar(list(thickness), [PI["rho"], AL["rho"] * scale], [PI["c"], AL["c"]],
                              [PI["k"], AL["k"] * scale], n)


@pytest.mark.parametrize("scale", [1.0, 100.0], ids=["physical", "mass_scaled"])
@pytest.mark.parametrize("n", [251, 150], ids=["interface_on_node", "interface_between_nodes"])
def test_two_layer_steady_state_is_the_series_resistance_solution(n, scale):
    """Backward Euler with a step far above every time scale (dt = 1e6 s; BE then solves
    A T = -b) must give the piecewise-linear series-resistance profile, written out here:
    q = (T_L - T_R)/(t1/k1 + t2/k2). The finite-volume form is exact for it whatever the
    interface position, so only round-off remains: 1e-9 relative (contrast 0.32 : 238 and
    0.32 : 23,800.5; condition numbers ~1e5..1e7 leave >= 1e-9 of 1e-16 round-off)."""
    g = two_layer(n, scale)
    k1, k2 = PI["k"], AL["k"] * scale
    TL, TR = 500.0, 50.0
    q = (TL - TR) / (0.05 / k1 + 0.45 / k2)
    exact = np.where(g.x <= 0.05, TL - q * g.x / k1, TL - q * 0.05 / k1 - q * (g.x - 0.05) / k2)
    T = fdm.solve_bar(g, 404.0, TL, TR, [1e7], 1e6, "backward_euler").temperature[-1]
    assert np.abs(T - exact).max() < 1e-9 * (TL - TR)
    # every face carries q. In the mass-scaled aluminium a face's temperature difference is
    # only q dx/k = 2.4e-4 K on ~50 K, so round-off (~1e-11 K after the solve) is ~1e-7 of it
    fluxes = fdm.face_fluxes(g, T)
    np.testing.assert_allclose(fluxes, q, rtol=1e-7)
    ref, q_ref = fdm.series_steady_state(g.x, [0.05, 0.45], [k1, k2], TL, TR)
    np.testing.assert_allclose(ref, exact, rtol=1e-12)
    assert q_ref == pytest.approx(q, rel=1e-12)
    if n == 251:   # node 25 sits on the interface: half cells from each side
        i = 25
        assert g.x[i] == pytest.approx(0.05)
        C = g.capacity[i]
        assert C == pytest.approx((PI["rho"] * PI["c"] + AL["rho"] * scale * AL["c"]) * g.dx / 2, rel=1e-12)
        assert g.conductance[i - 1] == pytest.approx(k1 / g.dx, rel=1e-12)
        assert g.conductance[i] == pytest.approx(k2 / g.dx, rel=1e-12)
        assert g.material_id[i] == 0 and g.material_id[i + 1] == 1 and g.material_id[i - 1] == 0
    else:          # interface inside [x_i, x_i+1]: series conductance of the two portions
        i = int(np.searchsorted(g.x, 0.05)) - 1
        a, b = 0.05 - g.x[i], g.x[i + 1] - 0.05
        assert 0 < a < g.dx and g.conductance[i] == pytest.approx(1 / (a / k1 + b / k2), rel=1e-12)


def contact_run(nodes_per_mm: int, scale: float, t: float = 1.0):
    """0.005 m polyimide (left, 500 K) against 0.1 m aluminium (right, 404 K), ends held at those
    temperatures: up to t = 1 s the diffusion lengths sqrt(D t) (0.46 mm, 9.8 mm) are < 1/10 of
    each layer, so the bar is two semi-infinite media (erfc(5) ~ 1e-12 of the jump at the ends)."""
    th = (0.005, 0.1)
    dx = 1e-3 / nodes_per_mm
    n = int(round(sum(th) / dx)) + 1
    g = two_layer(n, scale, th)
    i = int(round(0.005 / g.dx))
    assert g.x[i] == pytest.approx(0.005)
    rc1, rc2 = PI["rho"] * PI["c"], AL["rho"] * scale * AL["c"]
    T0 = np.where(g.x < 0.005, 500.0, 404.0)
    T0[i] = (rc1 * 500.0 + rc2 * 404.0) / (rc1 + rc2)   # energy-consistent projection of the jump
    T = fdm.solve_bar(g, T0, 500.0, 404.0, [t], 1e-3).temperature[-1]
    exact = fdm.contact_solution(g.x, t, 0.005, 500.0, 404.0, PI["rho"], PI["c"], PI["k"],
                                 AL["rho"] * scale, AL["c"], AL["k"] * scale)
    e1, e2 = math.sqrt(PI["k"] * rc1), math.sqrt(AL["k"] * scale * rc2)
    q_exact = e1 * e2 / (e1 + e2) * 96.0 / math.sqrt(math.pi * t)   # interface flux, W/m^2
    return g, i, T, exact, (e1 * 500.0 + e2 * 404.0) / (e1 + e2), q_exact


@pytest.mark.parametrize("scale", [1.0, 100.0], ids=["0.32_vs_238", "0.32_vs_23800.5"])
def test_interface_flux_continuity_contact_solution(scale):
    """Transient interface check: two media in contact reach the effusivity-weighted contact
    temperature T_c (406.65 K physical, 404.027 K mass-scaled) and carry the flux
    e1 e2/(e1+e2) dT/sqrt(pi t) through the interface. That only happens if the flux leaving
    the polyimide equals the flux entering the aluminium. Checks at 10 and 20 nodes/mm
    (the polyimide's diffusion length is 9 and 18 dx):
    - profile error vs the erf solution falls ~4x per halving (3.5..4.5) and is < 0.1 % of
      the 96 K jump at 20 nodes/mm (measured 0.015 K);
    - the interface node holds T_c to 1e-6 K (the scheme is symmetric about it; measured 1e-9);
    - both faces of the interface carry the exact flux to second order: the relative error
      falls ~4x and is < 0.2 % at 20 nodes/mm (measured 0.07 %)."""
    runs = [contact_run(n, scale) for n in (10, 20)]
    errs = [np.abs(T - ex).max() for _, _, T, ex, _, _ in runs]
    assert 3.5 < errs[0] / errs[1] < 4.5, errs
    assert errs[1] < 1e-3 * 96.0
    flux_err = []
    for g, i, T, ex, tc, q in runs:
        assert abs(T[i] - tc) < 1e-6
        f = fdm.face_fluxes(g, T)
        flux_err.append(max(abs(f[i - 1] / q - 1), abs(f[i] / q - 1)))
    assert 3.5 < flux_err[0] / flux_err[1] < 4.5, flux_err
    assert flux_err[1] < 2e-3


def test_heat_balance_backward_euler_is_exact():
    """BE step: sum_i C_i (T_i^{n+1} - T_i^n) = dt (q_in^{n+1} - q_out^{n+1}) exactly (the fluxes
    are single-valued on every face); checked to 1e-10 of the stored heat change on the
    insulated paper bar (interface at a node)."""
    g = two_layer(251, 100.0)
    dt = 1e-3
    sol = fdm.solve_bar(g, 404.0, 500.0, 50.0, [dt, 2 * dt], dt, "backward_euler")
    T1, T2 = sol.temperature[1], sol.temperature[2]
    stored = fdm.heat_content(g, T2) - fdm.heat_content(g, T1)
    f = fdm.face_fluxes(g, T2)
    assert abs(stored - dt * (f[0] - f[-1])) < 1e-10 * abs(stored)


# ----------------------------------------------------------------------------- (c) explicit vs implicit
def test_explicit_agrees_with_crank_nicolson():
    """Insulated paper bar (251 nodes, mass-scaled aluminium) to 5 s. CN at dt 1e-3 s has a
    time error ~(dt/dt_FE)^2 smaller than forward Euler's, so the difference is the explicit
    scheme's first-order time error: it halves when dt halves (ratio 1.8..2.2), and at the
    paper's dt = 1e-3 s (0.05 of the 0.0207 s limit) it is below 0.05 K (measured 0.0097 K)."""
    g = two_layer(251, 100.0)
    lim = fdm.explicit_stability_limit(g)
    cn = fdm.solve_bar(g, 404.0, 500.0, 50.0, [5.0], 1e-3).temperature[-1]
    d = [np.abs(fdm.solve_bar(g, 404.0, 500.0, 50.0, [5.0], f * lim, "explicit").temperature[-1] - cn).max()
         for f in (0.9, 0.45)]
    assert 1.8 < d[0] / d[1] < 2.2, d
    paper = fdm.solve_bar(g, 404.0, 500.0, 50.0, [5.0], 1e-3, "explicit").temperature[-1]
    assert np.abs(paper - cn).max() < 0.05


# ----------------------------------------------------------------------------- (d) stability limit
@pytest.mark.parametrize("n", [11, 151])
def test_stability_limit_matches_the_analytic_eigenvalue(n):
    """One material, N-2 free nodes: lambda_max = (4D/dx^2) sin^2(pi (N-2) / (2 (N-1))), so
    dt_max = 2/lambda_max exactly (1e-10 relative), -> dx^2/(2D) for many nodes."""
    g = fdm.discretise_bar([0.5], [AL["rho"]], [AL["c"]], [AL["k"]], n)
    D = AL["k"] / (AL["rho"] * AL["c"])
    lam = 4 * D / g.dx ** 2 * math.sin(math.pi * (n - 2) / (2 * (n - 1))) ** 2
    assert fdm.explicit_stability_limit(g) == pytest.approx(2 / lam, rel=1e-10)


def test_explicit_refused_above_limit_and_bounded_below():
    g = two_layer(251)
    lim = fdm.explicit_stability_limit(g)
    with pytest.raises(fdm.ExplicitStepTooLarge, match="above the stability limit") as info:
        fdm.solve_bar(g, 404.0, 500.0, 50.0, [1.0], 1.01 * lim, "explicit")
    assert info.value.limit == pytest.approx(lim)
    # just below the limit: stable. A maximum principle is guaranteed only up to
    # min C_i/(G_i-1/2 + G_i+1/2) (about half the limit), so allow 1 % (4.5 K) of the data range
    T = fdm.solve_bar(g, 404.0, 500.0, 50.0, [200 * 0.99 * lim], 0.99 * lim, "explicit").temperature[-1]
    assert np.all(np.isfinite(T)) and T.min() > 50.0 - 4.5 and T.max() < 500.0 + 4.5


# ----------------------------------------------------------------------------- (e) CLI
ROD_FDM = {
    "name": "rod_fdm",
    "layers": [{"name": "rod", "thickness": ROD["L"],
                "material": {"density": ROD["rho"], "specific_heat": ROD["c"], "conductivity": ROD["k"]}}],
    "nodes": 201, "initial_temperature": ROD["T0"], "left_temperature": ROD["TB"],
    "right_temperature": ROD["TB"],
    "time": {"end": 10.0, "dt": 0.01, "scheme": "crank_nicolson", "outputs": [1.0, 10.0]},
}


def test_cli_writes_artefacts(tmp_path):
    cfg = write_yaml(tmp_path / "rod.yaml", ROD_FDM)
    out = tmp_path / "out"
    r = run_mdsph("fdm", cfg, "--out", out, "--quiet", "--set", "time.outputs=[1.0, 5.0]")
    assert r.returncode == 0, r.stderr
    s = read_summary(out)
    assert s["schema"] == "mdsph.fdm" and s["schema_version"] == 1 and s["status"] == "complete"
    assert s["config"]["time"]["outputs"] == [1.0, 5.0]
    assert {e["path"] for e in s["files"]} == {"data.h5", "plots/temperature.png"}
    assert s["results"]["nodes"] == 201 and s["results"]["n_steps"] == 1003   # 1000 + 3 Rannacher extra
    with h5py.File(out / "data.h5") as f:
        assert f["x"].attrs["unit"] == "m" and f["time"].attrs["unit"] == "s"
        assert f["temperature"].attrs["unit"] == "K"
        np.testing.assert_allclose(f["time"][...], [0.0, 1.0, 5.0, 10.0])
        assert f["temperature"].shape == (4, 201) and f["material_id"].shape == (201,)
        x, T = f["x"][...], f["temperature"][-1]
    # the stored profile is the solver's: same error vs the series as the direct call
    assert np.abs(T - slab_series(x, 10.0, ROD["L"], ROD["T0"], ROD["TB"], ROD_D)).max() == pytest.approx(
        rod_error(201, [10.0], 0.01)[0], rel=1e-9)
    assert (out / "plots" / "temperature.png").stat().st_size > 1000
    assert not list(out.glob(".*.tmp"))
    again = run_mdsph("fdm", cfg, "--out", out, "--quiet")
    assert again.returncode != 0 and "--force" in again.stderr


BAD = [
    ("unknown key", lambda d: d["time"].update(ends=3), ["time.ends", "unknown key", "allowed keys here"]),
    ("negative thickness", lambda d: d["layers"][0].update(thickness=-0.1), ["layers.0.thickness", "greater than 0"]),
    ("empty layers", lambda d: d.update(layers=[]), ["layers", "at least one layer"]),
    ("output after end", lambda d: d["time"].update(outputs=[20.0]), ["time", "after end"]),
    ("too few nodes", lambda d: d.update(nodes=2), ["nodes", "greater than or equal to 3"]),
    ("bad scheme", lambda d: d["time"].update(scheme="rk4"), ["time.scheme", "'rk4'"]),
    ("incomplete inline material", lambda d: d["layers"][0]["material"].pop("conductivity"),
     ["layers.0.material", "conductivity"]),
    ("missing card", lambda d: d["layers"][0].update(material={"card": "nope.json"}),
     ["layers.0.material.card", "not found"]),
    ("unknown scaled layer", lambda d: d.update(mass_scaling={"factor": 100, "layers": ["steel"]}),
     ["mass_scaling", "steel", "have: rod"]),
    ("explicit dt above limit", lambda d: d["time"].update(scheme="explicit", dt=1.0),
     ["time.dt", "stability limit", "0.0943"]),
]


@pytest.mark.parametrize("desc,mutate,fragments", BAD, ids=[b[0] for b in BAD])
def test_bad_config_one_clear_message_nothing_written(tmp_path, desc, mutate, fragments):
    import copy

    d = copy.deepcopy(ROD_FDM)
    mutate(d)
    cfg = write_yaml(tmp_path / "bad.yaml", d)
    out = tmp_path / "out"
    r = run_mdsph("fdm", cfg, "--out", out)
    text = " ".join((r.stderr + r.stdout).split())
    assert r.returncode != 0
    assert "Traceback" not in text and text.count("error:") == 1
    assert "bad.yaml" in text
    for frag in fragments:
        assert frag in text, (frag, text)
    assert not out.exists()


# ----------------------------------------------------------------------------- (f) paper configs
def test_paper_configs_bare_vs_insulated_at_5s(tmp_path):
    """Both paper configs to 5 s (short --set time.end). Physics, from the diffusion lengths
    l = sqrt(D t) at 5 s: aluminium 22 mm, polyimide 1.04 mm.
    - bare bar: the hot end heats a semi-infinite-like region (the cold end is 0.5 m = 23 l
      away), T = T0 + (500 - T0) erfc(x/(2 l)); at x = l that is +46 K. The 151-node grid has
      6.6 nodes per l, second order: error ~ (dx/l)^2/12 ~ 0.2 % of 96 K; allow 1 K.
    - insulated bar: heat crosses the 50 mm polyimide only as erfc(50/(2*1.04)) ~ 1e-250, and
      the aluminium's cold front is 0.45 m = 20 l from the interface: aluminium within 3 l
      (66 mm) of the interface stays at T0 (allow 1e-6 K).
    - both right (cold) ends are the same aluminium against 50 K: the erfc solution there
      holds in both to the same 1 K."""
    outs = {}
    for name in ("aluminium_bar", "aluminium_polyimide_bar"):
        out = tmp_path / name
        r = run_mdsph("fdm", CONFIGS / "fdm" / f"{name}.yaml", "--out", out, "--quiet",
                      "--set", "time.end=5", "--set", "time.outputs=[5]")
        assert r.returncode == 0, r.stderr
        outs[name] = out
        cfg = load_yaml(CONFIGS / "fdm" / f"{name}.yaml")
        assert cfg["time"]["dt"] == 1e-3 and cfg["initial_temperature"] == 404.0
        assert cfg["time"]["outputs"] == [5.0, 10.0, 25.0, 50.0]
    assert read_summary(outs["aluminium_bar"])["results"]["nodes"] == 151
    s_ins = read_summary(outs["aluminium_polyimide_bar"])
    assert s_ins["results"]["nodes"] == 251 and s_ins["results"]["interfaces"] == [pytest.approx(0.05)]
    assert {i["path"].rsplit("/", 1)[-1] for i in s_ins["inputs"]} == {"aluminium.json", "polyimide_paper.json"}

    T0, t = 404.0, 5.0
    D_al = AL["k"] / (AL["rho"] * AL["c"])
    ell = math.sqrt(D_al * t)
    from scipy.special import erfc

    xb, Tb = fdm_profile(outs["aluminium_bar"], t)
    hot = T0 + (500.0 - T0) * erfc(ell / (2 * ell))
    assert np.interp(ell, xb, Tb) == pytest.approx(hot, abs=1.0)
    assert np.interp(ell, xb, Tb) - T0 > 40.0
    xi, Ti = fdm_profile(outs["aluminium_polyimide_bar"], t)
    near = (xi >= 0.05) & (xi <= 0.05 + 3 * ell)
    assert near.sum() > 30 and np.abs(Ti[near] - T0).max() < 1e-6
    for x, T in ((xb, Tb), (xi, Ti)):
        xr = 0.5 - ell
        cold = T0 + (50.0 - T0) * erfc((0.5 - xr) / (2 * ell))
        assert np.interp(xr, x, T) == pytest.approx(cold, abs=1.0)


# ----------------------------------------------------------------------------- compare with SPH
def test_compare_sph_rod_with_fdm(tmp_path, rod_scene):
    """configs/sph/rod1d_heat.yaml to 10 s (outputs 1, 10 s) against the same rod in the FDM
    (201 nodes, CN, dt 0.01 s). Both are second order in dx and solve the same equation, so
    |T_SPH - T_FDM| <= err_SPH + err_FDM, each their max error vs the series at the probe's
    x (computed here, not stored). A wrong time, x mapping or interpolation in the helper
    breaks the bound by kelvins. Second: the FDM run explicitly at the SPH run's own dt
    reproduces it to 1e-9 K -- in 1D at h/dx = 1.8 the corrected SPH Laplacian reduces to the
    3-point stencil. Its stability limit (Lanczos, theta + residual) lies within 2e-4 below the
    FDM's exact one (the tridiagonal eigenvalue): close, and on the safe side."""
    sim = tmp_path / "sim"
    r = run_mdsph("simulate", CONFIGS / "sph" / "rod1d_heat.yaml", "--out", sim, "--quiet",
                  "--set", "time.end=10", "--set", "time.outputs=[1.0, 10.0]")
    assert r.returncode == 0, r.stderr
    cfg = write_yaml(tmp_path / "rod.yaml", ROD_FDM)
    f_cn = tmp_path / "fdm_cn"
    assert run_mdsph("fdm", cfg, "--out", f_cn, "--quiet").returncode == 0
    times = [1.0, 10.0]
    diff = max_midline_difference(sim, "axis", f_cn, times)
    for t in times:
        xs, Ts = probe_temperature(sim, "axis", t)
        xf, Tf = fdm_profile(f_cn, t)
        series = slab_series(xs, t, ROD["L"], ROD["T0"], ROD["TB"], ROD_D)
        err_sph = np.abs(Ts - series).max()
        err_fdm = np.abs(np.interp(xs, xf, Tf) - series).max()
        assert diff[t] <= err_sph + err_fdm + 1e-12, (t, diff[t], err_sph, err_fdm)
        assert diff[t] < 1.0 if t == 1.0 else diff[t] < 0.1   # 1 % / 0.1 % of the 100 K jump
    sim_summary = read_summary(sim)["results"]
    f_ex = tmp_path / "fdm_ex"
    r = run_mdsph("fdm", cfg, "--out", f_ex, "--quiet", "--set", "time.scheme=explicit",
                  "--set", f"time.dt={sim_summary['dt_s']!r}")
    assert r.returncode == 0, r.stderr
    assert max(max_midline_difference(sim, "axis", f_ex, times).values()) < 1e-9
    exact = read_summary(f_ex)["results"]["explicit_stability_limit_s"]
    assert exact * (1 - 2e-4) <= sim_summary["stability_limit_s"] <= exact * (1 + 1e-12)
    with pytest.raises(Exception, match="no output at t = 5"):
        max_midline_difference(sim, "axis", f_cn, [5.0])


def test_every_fdm_config_validates_and_resolves_its_cards():
    """configs/fdm/*.yaml load under the model and their cards resolve to the physical
    (unscaled) paper values; the layered ones put a node on the 0.05 m interface."""
    from sphsolver.fdm_stage import resolve_layer_materials
    from mdsph.config import load_config
    from sphsolver.fdm_config import FDMConfig

    paths = sorted((CONFIGS / "fdm").glob("*.yaml"))
    assert len(paths) >= 2
    for path in paths:
        cfg, _ = load_config(path, FDMConfig)
        props, inputs = resolve_layer_materials(cfg, str(path))
        assert len(inputs) == len(cfg.layers)
        for layer, p in zip(cfg.layers, props):
            ref = AL if layer.name == "aluminium" else PI
            assert (p["density"], p["specific_heat"], p["conductivity"]) == (ref["rho"], ref["c"], ref["k"])
        if len(cfg.layers) == 2:
            dx = sum(layer.thickness for layer in cfg.layers) / (cfg.nodes - 1)
            assert 0.05 / dx == pytest.approx(round(0.05 / dx), abs=1e-9)
