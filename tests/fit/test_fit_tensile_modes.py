"""fit with the two tension protocols: E and nu from uniaxial stress (nu from the lateral strain)
with the E = 3K(1 - 2nu) consistency, and the paper's uniaxial strain (the slope is C11)."""
import json

import numpy as np
import pytest

from fit_helpers import K_SIGMA, make_inputs, ols_stderr
from mdprops.fit import fitting as F
from mdprops.fit.config import FitConfig
from mdprops.fit.stage import build_card, compute, read_inputs
from mdsph.config import load_config
from support.synthetic_md import Synthetic


def _card(tmp_path, syn):
    _, cfg_path = make_inputs(tmp_path, syn)
    cfg, _ = load_config(cfg_path, FitConfig)
    ins = read_inputs(cfg, str(cfg_path))
    r = compute(cfg, ins)
    return build_card(cfg, ins, r, str(cfg_path)), r, ins


def test_uniaxial_stress_gives_nu_from_the_lateral_strain(tmp_path):
    syn = Synthetic(seed=11, tensile_mode="uniaxial_stress", smoke=False)
    card, r, _ = _card(tmp_path, syn)
    nu = card["properties"]["poisson_ratio"]
    eps = np.linspace(0.0, syn.max_strain, syn.tensile_points)
    # the average of 2 axes x n_seeds: noise lateral_noise / sqrt(2 n_seeds) per point
    se = ols_stderr(eps, 1, syn.lateral_noise / np.sqrt(2 * syn.n_seeds))[0]
    assert abs(nu["value"] - syn.poisson) < K_SIGMA * se
    assert 0 < nu["uncertainty"] < 10 * se
    assert "lateral" in nu["method"]
    assert "Young's modulus" in card["properties"]["youngs_modulus"]["method"]
    assert "youngs_modulus_is_C11" not in card["flags"]
    ec = card["elastic_consistency"]
    assert ec["tensile_mode"] == "uniaxial_stress"
    # the synthetic E, K, nu obey E = 3K(1 - 2nu): consistent within the propagated errors
    assert ec["youngs_modulus_from_K_nu"] == pytest.approx(3 * card["properties"]["bulk_modulus"]["value"]
                                                           * (1 - 2 * nu["value"]), rel=1e-12)
    assert abs(ec["z_score"]) < 3 and ec["consistent_within_2_sigma"] in (True, False)
    assert abs(ec["relative_difference"]) < 0.05


def test_inconsistent_E_K_nu_is_flagged(tmp_path):
    """nu = 0.35 with the paper's E = 6.39 and K = 3.8 GPa: 3K(1 - 2nu) = 3.4 GPa, far from E."""
    syn = Synthetic(seed=12, tensile_mode="uniaxial_stress", poisson=0.35, smoke=False)
    card, r, _ = _card(tmp_path, syn)
    ec = card["elastic_consistency"]
    assert ec["consistent_within_2_sigma"] is False and abs(ec["z_score"]) > 5
    assert "E_K_nu_inconsistent" in card["flags"]
    assert card["properties"]["poisson_ratio"]["value"] == pytest.approx(0.35, abs=0.01)


def test_paper_mode_labels_the_modulus_C11_derived(tmp_path):
    syn = Synthetic(seed=13, smoke=False)
    card, r, _ = _card(tmp_path, syn)
    E = card["properties"]["youngs_modulus"]
    assert "C11" in E["method"] and E["tensile_mode"] == "uniaxial_strain"
    assert "youngs_modulus_is_C11" in card["flags"]
    K = card["properties"]["bulk_modulus"]["value"]
    assert card["properties"]["poisson_ratio"]["value"] == pytest.approx((3 * K - E["value"]) / (6 * K), rel=1e-12)
    iso = card["elastic_consistency"]["isotropic_from_C11_and_K"]
    # C11 = K + 4G/3 and E = 9KG/(3K + G) of the isotropic solid, back-substituted
    G = iso["shear_modulus"]
    assert E["value"] == pytest.approx(K + 4 * G / 3, rel=1e-12)
    assert iso["youngs_modulus"] == pytest.approx(9 * K * G / (3 * K + G), rel=1e-12)
    assert iso["youngs_modulus"] < E["value"]          # E < C11 for nu > 0


def test_schema_version_1_tensile_is_read_as_uniaxial_strain(tmp_path):
    syn = Synthetic(seed=14)
    dirs, cfg_path = make_inputs(tmp_path, syn)
    p = dirs["tensile"] / "summary.json"
    doc = json.loads(p.read_text())
    doc["schema_version"] = 1
    doc["results"].pop("mode")
    p.write_text(json.dumps(doc))
    cfg, _ = load_config(cfg_path, FitConfig)
    ins = read_inputs(cfg, str(cfg_path))
    r = compute(cfg, ins)
    assert r["tensile"]["mode"] == "uniaxial_strain"


def test_isotropic_relations_round_trip():
    K, G = 3.8e9, 1.5e9
    C11 = K + 4 * G / 3
    iso = F.isotropic_from_c11_and_bulk(C11, K, 0.01 * C11, 0.01 * K)
    E = 9 * K * G / (3 * K + G)
    nu = (3 * K - 2 * G) / (2 * (3 * K + G))
    assert iso["youngs_modulus"] == pytest.approx(E, rel=1e-9)
    assert iso["poisson_ratio"] == pytest.approx(nu, rel=1e-9)
    assert F.youngs_from_bulk_and_poisson(K, nu)[0] == pytest.approx(E, rel=1e-9)
    assert iso["youngs_modulus_uncertainty"] > 0


def test_uniaxial_stress_card_and_data_through_the_cli(tmp_path):
    import h5py

    from fit_helpers import card, run_mdsph

    _, cfg = make_inputs(tmp_path, Synthetic(seed=15, tensile_mode="uniaxial_stress", smoke=False))
    r = run_mdsph("fit", cfg, "--out", tmp_path / "out", "--quiet")
    assert r.returncode == 0, r.stderr + r.stdout
    c = card(tmp_path / "out")
    assert c["fit_residuals"]["lateral_strain"]["n_points"] == 101
    with h5py.File(tmp_path / "out" / "data.h5") as h5:
        assert h5["tensile/strain_lateral"].attrs["unit"] == "1"
        assert h5["tensile"].attrs["poisson_ratio"] == pytest.approx(c["properties"]["poisson_ratio"]["value"])
    s = json.loads((tmp_path / "out" / "summary.json").read_text())
    assert s["results"]["tensile_mode"] == "uniaxial_stress"
    assert s["results"]["elastic_consistency"]["relation"] == "E = 3K(1 - 2 nu)"


def _card_with(tmp_path, syn, **top):
    _, cfg_path = make_inputs(tmp_path, syn, **top)
    cfg, _ = load_config(cfg_path, FitConfig)
    ins = read_inputs(cfg, str(cfg_path))
    r = compute(cfg, ins)
    return build_card(cfg, ins, r, str(cfg_path)), r


def test_linear_tensile_fit_has_the_smaller_error_of_a_line(tmp_path):
    """degree 1 over a window where the curve is a line: E from the slope, with the standard
    error of a line's slope (the quadratic's b at eps -> 0 has ~4x that on a 0-D window)."""
    syn = Synthetic(seed=21, tensile_mode="uniaxial_stress", smoke=False, stress_coef=(0.0, 4.0e9, 0.0),
                    stress_noise=200e6)
    card2, _ = _card_with(tmp_path / "q", syn)
    card1, r1 = _card_with(tmp_path / "l", syn, tensile={"degree": 1})
    e1, e2 = card1["properties"]["youngs_modulus"], card2["properties"]["youngs_modulus"]
    eps = np.linspace(0.0, syn.max_strain, syn.tensile_points)
    se_line = ols_stderr(eps, 1, syn.stress_noise / np.sqrt(syn.n_seeds))[0]
    assert abs(e1["value"] - 4.0e9) < K_SIGMA * se_line
    assert card1["stress_strain"]["a"] == 0.0 and "linear" in e1["method"]
    assert 3.0 < e2["uncertainty"] / e1["uncertainty"] < 5.0      # quadratic b: ~4x a line's slope


def test_unphysical_nu_is_omitted_only_when_the_config_allows_it(tmp_path):
    """A lateral contraction of 0.8 (nu outside (-1, 0.5), e.g. a barostat transient in a short
    run) fails the fit, unless fit.omit_unphysical names poisson_ratio: then the card leaves nu
    out and says so in its flags with the fitted value."""
    from mdprops.fit.stage import FitError

    syn = Synthetic(seed=22, tensile_mode="uniaxial_stress", smoke=False, poisson=0.8)
    with pytest.raises(FitError, match="outside"):
        _card_with(tmp_path / "a", syn)
    card, _ = _card_with(tmp_path / "b", syn, omit_unphysical=["poisson_ratio"])
    assert "poisson_ratio" not in card["properties"]
    flag = [f for f in card["flags"] if f.startswith("omitted_poisson_ratio")]
    assert flag and "0.8" in flag[0] and "not resolved" in flag[0]
    assert "youngs_modulus" in card["properties"] and "bulk_modulus" in card["properties"]


def test_linear_expansion_fit_gives_one_alpha(tmp_path):
    syn = Synthetic(seed=23, smoke=False, length_coef=(0.0, 2.5e-3 * 1e-10, 131.8 * 1e-10))
    card, r = _card_with(tmp_path, syn, expansion={"degree": 1})
    a = card["properties"]["thermal_expansion"]
    L0 = 2.5e-3 * 1e-10 * 300.0 + 131.8 * 1e-10
    assert a["value"] == pytest.approx(2.5e-3 * 1e-10 / L0, rel=0.02) and "linear" in a["method"]
    assert card["thermal_expansion_fit"]["a"] == 0.0
