"""``mdsph card-uncertainty`` (issue 14 item 6): a card's uncertainties carried to the insulation
study's headline results. Checked against closed forms: the hot-face temperature profile of a
semi-infinite slab (erf solution) for the conductivity's contribution, the exact moments of a
product of independent normals for the stress, and the linear estimate against Monte Carlo."""
from __future__ import annotations

import copy
import json
import math

import numpy as np
import pytest
from scipy.special import erf

from conftest import CONFIGS, read_summary, run_mdsph, write_yaml

PAPER = CONFIGS / "materials" / "polyimide_paper.json"
ALU = CONFIGS / "materials" / "aluminium.json"
T_HOT, T0 = 500.0, 404.0


def _card(tmp_path, rel: dict, name="synthetic"):
    doc = json.loads(PAPER.read_text())
    for k, r in rel.items():
        doc["properties"][k]["uncertainty"] = doc["properties"][k]["value"] * r
    doc["name"] = name
    path = tmp_path / f"{name}.json"
    path.write_text(json.dumps(doc))
    return path, {k: v["value"] for k, v in doc["properties"].items()}


def _bar(tmp_path, nodes=801, dt=0.002, end=5.0):
    # 10 mm of polyimide on aluminium: at 5 s the polyimide's diffusion length is 1 mm, so its
    # first millimetres are a semi-infinite slab held at 500 K (the aluminium side stays at T0)
    return write_yaml(tmp_path / "bar.yaml", {
        "name": "bar", "nodes": nodes, "initial_temperature": T0, "left_temperature": T_HOT,
        "right_temperature": 50.0, "time": {"end": end, "dt": dt, "outputs": [end]},
        "layers": [{"name": "polyimide", "thickness": 0.01, "material": {"card": str(PAPER)}},
                   {"name": "aluminium", "thickness": 0.09, "material": {"card": str(ALU)}}]})


def _run(tmp_path, cfg: dict, *extra, expect=0):
    path = write_yaml(tmp_path / "cu.yaml", cfg)
    out = tmp_path / "out"
    r = run_mdsph("card-uncertainty", path, "--out", out, "--quiet", *extra)
    assert r.returncode == expect, r.stdout + r.stderr
    return (read_summary(out) if expect == 0 else r), out


def _erf_T(x, t, k, rho, c):
    return T_HOT + (T0 - T_HOT) * erf(x / (2.0 * math.sqrt(k / (rho * c) * t)))


def test_conductivity_contribution_matches_the_semi_infinite_slab(tmp_path):
    card, p = _card(tmp_path, {"conductivity": 0.15, "density": 0.02})
    s, out = _run(tmp_path, {"fdm": str(_bar(tmp_path)), "cards": [{"label": "synth", "card": str(card)}],
                             "depths": [0.0005, 0.001], "samples": 0})
    res = s["results"]["cards"]["synth"]
    k, rho, c = p["conductivity"], p["density"], p["specific_heat"]
    for d in (0.0005, 0.001):
        name = f"T_midline_{d * 1e3:g}mm_K"
        centre = res["centre"][name][0]
        assert centre == pytest.approx(_erf_T(d, 5.0, k, rho, c), abs=0.1)       # FDM vs erf: 0.06 K (docs/fdm.md)
        for prop, u in (("conductivity", 0.15 * k), ("density", 0.02 * rho)):
            kw = dict(k=k, rho=rho, c=c)
            key = {"conductivity": "k", "density": "rho"}[prop]
            hi = _erf_T(d, 5.0, **dict(kw, **{key: kw[key] + u}))
            lo = _erf_T(d, 5.0, **dict(kw, **{key: kw[key] - u}))
            want = (hi - lo) / 2.0
            got = res["linear"][prop]["contribution"][name][0]
            # the FDM's 0.06 K error cancels in the difference (measured 1e-4 relative at dx 0.125 mm):
            # 0.5 % still fails a wrong sign, a one-sided difference (curvature ~10 %) or a lost factor
            assert got == pytest.approx(want, rel=5e-3), (prop, d, got, want)
    assert res["held"] == ["specific_heat", "bulk_modulus", "thermal_expansion"]
    assert (out / "plots" / "midline_temperature_band.png").stat().st_size > 10_000
    assert "T_midline_0.5mm [K]" in (out / "table.md").read_text()


def test_stress_spread_equals_the_product_of_independent_normals(tmp_path):
    rk, ra = 0.08, 0.05
    card, p = _card(tmp_path, {"bulk_modulus": rk, "thermal_expansion": ra})
    n = 20000
    s, _ = _run(tmp_path, {"fdm": str(_bar(tmp_path, nodes=201, dt=0.05)),
                           "cards": [{"label": "synth", "card": str(card)}],
                           "properties": ["bulk_modulus", "thermal_expansion"], "samples": n, "seed": 7})
    res = s["results"]["cards"]["synth"]
    K, a, dT = p["bulk_modulus"], p["thermal_expansion"], T_HOT - T0
    sigma = -3.0 * K * a * dT
    assert res["centre"]["stress_hot_end_Pa"][0] == pytest.approx(sigma, rel=1e-12)
    # linear: each contribution exactly 3 u alpha dT (K) and 3 K u dT (alpha)
    assert res["linear"]["bulk_modulus"]["contribution"]["stress_hot_end_Pa"][0] == pytest.approx(
        -3.0 * rk * K * a * dT, rel=1e-12)
    assert res["linear"]["thermal_expansion"]["contribution"]["stress_hot_end_Pa"][0] == pytest.approx(
        -3.0 * K * ra * a * dT, rel=1e-12)
    assert res["linear_uncertainty"]["stress_hot_end_Pa"][0] == pytest.approx(abs(sigma) * math.hypot(rk, ra),
                                                                              rel=1e-12)
    # Monte Carlo: sd of a product of independent normals = |sigma| sqrt(rk^2 + ra^2 + rk^2 ra^2);
    # the sample sd's relative standard error is ~1/sqrt(2 n) = 0.5 %: 2 % is four of them
    st = res["monte_carlo"]["statistics"]["stress_hot_end_Pa"]
    assert st["std"][0] == pytest.approx(abs(sigma) * math.sqrt(rk**2 + ra**2 + (rk * ra) ** 2), rel=0.02)
    assert st["mean"][0] == pytest.approx(sigma, rel=0.005)        # se of the mean 0.07 %: 7 of them
    # no thermal property sampled: the temperatures carry no spread
    assert max(res["linear_uncertainty"]["T_midline_1mm_K"]) == 0.0


def test_monte_carlo_agrees_with_the_linear_estimate_on_the_temperature(tmp_path):
    card, _ = _card(tmp_path, {"conductivity": 0.10, "density": 0.02, "specific_heat": 0.05})
    n = 400
    s, _ = _run(tmp_path, {"fdm": str(_bar(tmp_path, nodes=201, dt=0.05)),
                           "cards": [{"label": "synth", "card": str(card)}], "depths": [0.001],
                           "properties": ["density", "specific_heat", "conductivity"], "samples": n})
    res = s["results"]["cards"]["synth"]
    lin = res["linear_uncertainty"]["T_midline_1mm_K"][0]
    mc = res["monte_carlo"]["statistics"]["T_midline_1mm_K"]["std"][0]
    assert lin > 0.5
    # 1/sqrt(2 n) = 3.5 % sampling error of the sd, plus the response's curvature over +-1 u
    # (reported: curv / contribution ~ 5 % for the conductivity here): 15 %
    assert mc == pytest.approx(lin, rel=0.15), (mc, lin)
    assert res["monte_carlo"]["samples"] == n


def test_a_card_without_uncertainties_is_held_and_said_so(tmp_path):
    s, _ = _run(tmp_path, {"fdm": str(_bar(tmp_path, nodes=201, dt=0.05)),
                           "cards": [{"label": "paper", "card": str(PAPER)}]})
    res = s["results"]["cards"]["paper"]
    assert sorted(res["held"]) == sorted(["density", "specific_heat", "conductivity", "bulk_modulus",
                                          "thermal_expansion"])
    assert res["linear"] == {} and "monte_carlo" not in res
    assert all(v == 0.0 for vals in res["linear_uncertainty"].values() for v in vals)


@pytest.mark.parametrize("change, key", [({"layer": "kapton"}, "layer"), ({"depths": [0.02]}, "depths")])
def test_bad_report_configs_are_refused_with_the_key(tmp_path, change, key):
    cfg = {"fdm": str(_bar(tmp_path, nodes=201, dt=0.05)), "cards": [{"label": "paper", "card": str(PAPER)}]}
    r, _ = _run(tmp_path, dict(copy.deepcopy(cfg), **change), expect=2)
    assert f"key '{key}'" in r.stderr, r.stderr


def test_a_card_without_moduli_has_no_layer_stress_rows():
    """An MD card whose K, E and nu were not resolved (fit.omit_unphysical): K is None, the
    layer's stress rows are left out (not computed from a made-up K), the other side's stay."""
    import numpy as np

    from sphsolver.card_uncertainty import bulk_modulus_of, headline_stresses

    assert bulk_modulus_of({"youngs_modulus": None, "poisson_ratio": None, "bulk_modulus": None}) is None
    assert bulk_modulus_of({"youngs_modulus": 6.0e9, "poisson_ratio": 0.25}) == 4.0e9
    t_int = np.array([404.0, 403.9])
    out = headline_stresses(t_int, 500.0, 404.0, {"bulk_modulus": None, "thermal_expansion": 3e-6},
                            {"bulk_modulus": 70e9, "thermal_expansion": 23.5e-6})
    assert set(out) == {"stress_interface_other_Pa"}
    np.testing.assert_allclose(out["stress_interface_other_Pa"], -3 * 70e9 * 23.5e-6 * (t_int - 404.0))


def test_an_unresolved_property_gets_a_one_sided_contribution(tmp_path):
    """alpha with an uncertainty larger than its value (the MD card's 3e-6 +- 2e-5): value - u is
    not a material, so the linear contribution is y(value + u) - y(value), which for the
    constrained stress -3 K alpha dT is exactly -3 K u dT; the Monte Carlo draws are truncated
    at zero (``draw_positive``) and still run."""
    doc = json.loads(PAPER.read_text())
    a = doc["properties"]["thermal_expansion"]["value"]
    doc["properties"]["thermal_expansion"]["uncertainty"] = 3.0 * a
    doc["properties"]["bulk_modulus"]["uncertainty"] = 0.1 * doc["properties"]["bulk_modulus"]["value"]
    card = tmp_path / "unresolved.json"
    card.write_text(json.dumps(doc))
    s, _ = _run(tmp_path, {"fdm": str(_bar(tmp_path, nodes=201, dt=0.05)),
                           "cards": [{"label": "u", "card": str(card)}],
                           "properties": ["bulk_modulus", "thermal_expansion"], "samples": 50, "seed": 3})
    res = s["results"]["cards"]["u"]
    K, dT = doc["properties"]["bulk_modulus"]["value"], T_HOT - T0
    lin = res["linear"]["thermal_expansion"]
    assert lin["one_sided"] is True and lin["curvature"] is None
    assert lin["contribution"]["stress_hot_end_Pa"][0] == pytest.approx(-3.0 * K * 3.0 * a * dT, rel=1e-12)
    assert res["linear"]["bulk_modulus"]["one_sided"] is False
    assert res["monte_carlo"]["samples"] == 50
