"""`mdsph fit` on synthetic MD-like artefacts made from the paper's published fits (Eq. 5,
Eq. bmod, L(T)) with seeded Gaussian noise: the fit must recover the coefficients.

Tolerances: K_SIGMA (= 5) analytic standard errors of ordinary least squares for the noise
injected, sigma^2 (X^T X)^-1 over the points inside the fit window (numpy.polyfit's
unscaled covariance), with sigma the per-point noise of the seed average
(noise / sqrt(n_seeds)). alpha additionally has the issue's absolute 1 % criterion.
"""
import h5py
import numpy as np
import pytest

from fit_helpers import K_SIGMA, card, make_inputs, ols_cov, ols_stderr, run_mdsph, window_points
from mdprops.fit import fitting as F
from mdprops.fit.config import PAPER_ALPHA_TEMPERATURE
from support.synthetic_md import Synthetic
from mdsph.artefacts import sha256_file
from mdsph.cards import read_card

SYN = Synthetic(seed=20240611)


@pytest.fixture(scope="module")
def fitted(tmp_path_factory):
    root = tmp_path_factory.mktemp("fit_syn")
    dirs, cfg = make_inputs(root, SYN)
    out = root / "out"
    r = run_mdsph("fit", cfg, "--out", out, "--quiet")
    assert r.returncode == 0, r.stderr + r.stdout
    return {"dirs": dirs, "cfg": cfg, "out": out, "card": card(out), "root": root}


def _within(got, true, se, k=K_SIGMA):
    got, true, se = map(np.asarray, (got, true, se))
    assert np.all(np.abs(got - true) <= k * se), f"|{got} - {true}| > {k} x {se}"


def test_stress_strain_coefficients_recovered(fitted):
    c = fitted["card"]
    ss = c["stress_strain"]
    eps = window_points(np.linspace(0, SYN.max_strain, SYN.tensile_points))   # default window: all
    se = ols_stderr(eps, 2, SYN.stress_noise / np.sqrt(SYN.n_seeds))
    _within([ss["a"], ss["b"], ss["c"]], SYN.stress_coef, se)
    # E0 = b, E(eps) = 2 a eps + b
    assert c["properties"]["youngs_modulus"]["value"] == ss["b"]
    # the fit's own standard errors agree with the analytic ones (dof 98: s/sigma within 7 sd)
    rep = np.array([ss["fit_stderr"][k] for k in "abc"])
    assert np.all((rep > 0.5 * se) & (rep < 2.0 * se)), (rep, se)
    # quoted uncertainty is never below the fit standard error
    assert all(ss["uncertainty"][k] >= ss["fit_stderr"][k] for k in "abc")
    assert ss["n_seeds"] == SYN.n_seeds


def test_bulk_modulus_recovered_with_endpoints_excluded(fitted):
    c = fitted["card"]
    ev = np.linspace(0, SYN.max_volumetric_strain, SYN.bulk_points)
    xw = window_points(ev, trim_start=0.05, trim_end=0.05)        # FitConfig default window
    assert xw.size == SYN.bulk_points - 2 * 5 and SYN.endpoint_points < 5
    se = ols_stderr(xw, 1, SYN.pressure_noise / np.sqrt(SYN.n_seeds))
    _within([c["eos"]["bulk_modulus"], c["eos"]["p0"]], SYN.bulk_coef, se)
    assert c["properties"]["bulk_modulus"]["value"] == c["eos"]["bulk_modulus"]
    assert c["eos"]["rho0"] == c["properties"]["density"]["value"]


def test_bulk_without_trim_is_biased_by_the_endpoints(fitted, tmp_path):
    """The window key matters: fitting every point lets the endpoint artefact pull K off."""
    out = tmp_path / "notrim"
    r = run_mdsph("fit", fitted["cfg"], "--out", out, "--quiet", "--set", "bulk.window.trim_start=0",
                  "--set", "bulk.window.trim_end=0", "--set", "plots=false")
    assert r.returncode == 0, r.stderr
    ev = np.linspace(0, SYN.max_volumetric_strain, SYN.bulk_points)
    se = ols_stderr(ev, 1, SYN.pressure_noise / np.sqrt(SYN.n_seeds))
    K = card(out)["eos"]["bulk_modulus"]
    assert abs(K - SYN.bulk_coef[0]) > K_SIGMA * se[0]


def test_poisson_ratio_is_consistent(fitted):
    p = fitted["card"]["properties"]
    E, K = p["youngs_modulus"]["value"], p["bulk_modulus"]["value"]
    nu = p["poisson_ratio"]["value"]
    assert nu == pytest.approx((3 * K - E) / (6 * K), rel=1e-12)
    sE, sK = p["youngs_modulus"]["uncertainty"], p["bulk_modulus"]["uncertainty"]
    assert p["poisson_ratio"]["uncertainty"] == pytest.approx(np.hypot(sE / (6 * K), sK * E / (6 * K * K)))
    # and the truth is inside K_SIGMA of the propagated uncertainty
    E_true, K_true = SYN.stress_coef[1], SYN.bulk_coef[0]
    _within(nu, (3 * K_true - E_true) / (6 * K_true), p["poisson_ratio"]["uncertainty"])


def test_length_fit_and_alpha_at_documented_temperature(fitted):
    c = fitted["card"]
    tx = c["thermal_expansion_fit"]
    with h5py.File(fitted["dirs"]["expansion"] / "data.h5") as h5:
        T = h5["series/temperature"][()]
    cov = ols_cov(T, 2, SYN.length_noise)
    _within([tx["a"], tx["b"], tx["c"]], SYN.length_coef, np.sqrt(np.diag(cov)))
    # alpha at the documented default temperature
    assert tx["alpha_temperature"] == PAPER_ALPHA_TEMPERATURE
    alpha = c["properties"]["thermal_expansion"]["value"]
    assert abs(alpha / 4.723e-5 - 1) < 0.01                           # the criterion
    true = float(F.alpha_secant(SYN.length_coef, PAPER_ALPHA_TEMPERATURE, 300.0))
    se_alpha = F.alpha_secant_uncertainty(SYN.length_coef, cov, PAPER_ALPHA_TEMPERATURE, 300.0)
    _within(alpha, true, se_alpha)
    assert c["properties"]["thermal_expansion"]["uncertainty"] == pytest.approx(se_alpha, rel=1.0)


def test_density_conductivity_specific_heat(fitted):
    p = fitted["card"]["properties"]
    n_tail = int(np.ceil(0.2 * SYN.trace_points))
    _within(p["density"]["value"], SYN.density, SYN.density_noise / np.sqrt(n_tail))
    assert 0.5 * SYN.density_noise < p["density"]["uncertainty"] < 2 * SYN.density_noise   # std of the tail
    assert p["conductivity"]["value"] == SYN.kappa and p["conductivity"]["uncertainty"] == SYN.kappa_std
    assert p["specific_heat"]["value"] == 1090.0


def test_card_provenance_files_and_flags(fitted):
    out, c, dirs = fitted["out"], fitted["card"], fitted["dirs"]
    assert c["schema"] == "mdsph.material_card" and c["schema_version"] == 1
    assert "smoke" in c["flags"]
    recs = {r["stage"]: r for r in c["provenance"]["inputs"]}
    assert set(recs) == set(dirs)
    for stage, d in dirs.items():
        assert recs[stage]["sha256"] == sha256_file(d / "summary.json")
        assert recs[stage]["data"]["sha256"] == sha256_file(d / "data.h5")
        assert recs[stage]["schema"] == f"mdsph.{stage}"
    for key in ("stress_strain", "bulk", "thermal_expansion"):
        res = c["fit_residuals"][key]
        assert res["n_points"] > 0 and res["rms"] > 0
    # residual RMS of the stress fit ~ the injected average noise (dof 98)
    rms = c["fit_residuals"]["stress_strain"]["rms"]
    assert 0.7 < rms / (SYN.stress_noise / np.sqrt(SYN.n_seeds)) < 1.3
    import json
    s = json.loads((out / "summary.json").read_text())
    assert s["schema"] == "mdsph.fit" and s["status"] == "complete" and len(s["inputs"]) == 10
    assert {f["path"] for f in s["files"]} >= {"card.json", "data.h5", "plots/stress_strain.png",
                                                "plots/pressure_volume.png", "plots/length_temperature.png",
                                                "plots/conductivity_profile.png"}
    with h5py.File(out / "data.h5") as h5:
        for name in ("tensile/strain", "tensile/fit", "tensile/residual", "tensile/fit_linear", "bulk/p_r",
                     "expansion/length", "expansion/alpha", "conductivity/temperature", "density/density"):
            assert "unit" in h5[name].attrs, name
    props = read_card(out / "card.json")
    assert props["stress_strain"]["b"] == c["stress_strain"]["b"]


def test_weighted_length_fit_uses_the_points_standard_errors(tmp_path):
    """Points with their own standard errors (series/length_error, heteroscedastic: the middle
    points 5x noisier): the L(T) fit weights them by 1/sigma^2, and alpha's uncertainty is the
    delta method on (X^T W X)^-1 times the Birge factor max(1, chi^2/dof), computed here with
    numpy's weighted polyfit (independent of mdprops.fit.fitting). ``expansion.weighted: false``
    gives the ordinary fit back."""
    errs = tuple(2e-13 * (5.0 if 330 <= t <= 380 else 1.0) for t in SYN.temperatures)
    syn = Synthetic(seed=99, length_errors=errs)
    dirs, cfg = make_inputs(tmp_path / "w", syn)
    r = run_mdsph("fit", cfg, "--out", tmp_path / "w" / "out", "--quiet")
    assert r.returncode == 0, r.stderr + r.stdout
    c = card(tmp_path / "w" / "out")
    tx = c["thermal_expansion_fit"]
    with h5py.File(dirs["expansion"] / "data.h5") as h5:
        T, L = h5["series/temperature"][()], h5["series/length"][()]
    sig = np.asarray(errs)
    coef, cov = np.polyfit(T, L, 2, w=1 / sig, cov="unscaled")
    chi2 = float(np.sum(((L - np.polyval(coef, T)) / sig) ** 2)) / (T.size - 3)
    assert tx["weighted"] is True and tx["chi2_per_dof"] == pytest.approx(chi2, rel=1e-6)
    assert [tx["a"], tx["b"], tx["c"]] == pytest.approx(list(coef), rel=1e-6)
    se = F.alpha_secant_uncertainty(coef, cov * max(1.0, chi2), PAPER_ALPHA_TEMPERATURE, 300.0)
    assert c["properties"]["thermal_expansion"]["uncertainty"] == pytest.approx(se, rel=1e-6)
    _within(c["properties"]["thermal_expansion"]["value"],
            float(F.alpha_secant(SYN.length_coef, PAPER_ALPHA_TEMPERATURE, 300.0)), se)
    # unweighted on request: numpy's ordinary fit
    cfg.write_text(cfg.read_text() + "expansion: {weighted: false}\n")
    r = run_mdsph("fit", cfg, "--out", tmp_path / "w" / "out2", "--quiet")
    assert r.returncode == 0, r.stderr + r.stdout
    tx2 = card(tmp_path / "w" / "out2")["thermal_expansion_fit"]
    assert tx2["weighted"] is False and tx2["chi2_per_dof"] is None
    assert [tx2["a"], tx2["b"], tx2["c"]] == pytest.approx(list(np.polyfit(T, L, 2)), rel=1e-6)
