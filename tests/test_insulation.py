"""The paper's insulation study (Sec. 5) on a coarse grid and a 10 s window: both plates
through TMC-SPH with the default fast settings, the fine FDM references and the report.

Tolerances: the issue's floor is 1 K between the SPH midline and the fine FDM. At dx = 10
mm the thermal discretisation error of the bare plate is 0.79 K at 10 s (measured thermal-
only against the same FDM, docs/insulation.md), so 1 K is also the bound here; the insulated
plate is compared in its aluminium (the polyimide's 1 mm diffusion length is not resolved
at 10 mm, see docs/insulation.md). Thermal stress checks are relative to 3 K alpha dT.
"""
import json

import numpy as np
import pytest

from conftest import CONFIGS, run_mdsph
from sphsolver.compare import fdm_profile, probe_temperature


@pytest.fixture(scope="module")
def study(tmp_path_factory):
    root = tmp_path_factory.mktemp("insulation")
    common = ["--quiet", "--set", "time.end=10", "--set", "time.outputs=[5.0]", "--set", "output_vtu=false",
              "--set", "resolution.dx=0.01", "--set", "probes.0.tolerance=0.0051"]
    for sc in ("aluminium_plate", "aluminium_polyimide_plate"):
        r = run_mdsph("simulate", CONFIGS / "sph" / f"{sc}.yaml", "--out", root / sc, *common)
        assert r.returncode == 0, r.stderr
    for f in ("aluminium_bar_fine", "aluminium_polyimide_bar_fine"):
        r = run_mdsph("fdm", CONFIGS / "fdm" / f"{f}.yaml", "--out", root / f"fdm_{f}", "--quiet",
                      "--set", "time.end=10", "--set", "time.outputs=[5.0, 10.0]")
        assert r.returncode == 0, r.stderr
    r = run_mdsph("insulation-report", CONFIGS / "reports" / "insulation.yaml", "--out", root / "report", "--quiet",
                  "--set", f"bare={root / 'aluminium_plate'}", "--set", f"insulated={root / 'aluminium_polyimide_plate'}",
                  "--set", f"fdm_bare={root / 'fdm_aluminium_bar_fine'}",
                  "--set", f"fdm_insulated={root / 'fdm_aluminium_polyimide_bar_fine'}",
                  "--set", "times=[5.0, 10.0]")
    assert r.returncode == 0, r.stderr
    return root


def test_bare_plate_midline_within_1K_of_fdm(study):
    res = json.loads((study / "report" / "summary.json").read_text())["results"]
    assert res["midline_max_abs_dT_vs_fdm_K"]["bare"]["10.0"] <= 1.0


def test_insulated_plate_aluminium_within_1K_of_fdm(study):
    xs, Ts = probe_temperature(study / "aluminium_polyimide_plate", "midline", 10.0)
    xf, Tf = fdm_profile(study / "fdm_aluminium_polyimide_bar_fine", 10.0)
    al = xs >= 0.05
    assert np.max(np.abs(Ts[al] - np.interp(xs[al], xf, Tf))) <= 1.0


def test_the_papers_statements(study):
    res = json.loads((study / "report" / "summary.json").read_text())["results"]
    # insulation: the aluminium next to the polyimide has not felt the hot side (nor, at 10 s,
    # the cold front from the far end): far below 5 kPa of thermal stress
    assert res["insulated_interface_band_max_abs_constrained_thermal_stress_Pa"] < 5e3
    # ... compared with the same expression of the FDM temperature (the reference), which the
    # report prints beside it
    K = 68.3e9 / (3 * (1 - 2 * 0.34))
    xf, Tf = fdm_profile(study / "fdm_aluminium_polyimide_bar_fine", 10.0)
    band = (xf >= 0.05) & (xf <= 0.06)
    expected = np.max(np.abs(3 * K * 23.5e-6 * (Tf[band] - 404.0)))
    assert res["insulated_interface_band_fdm_constrained_thermal_stress_Pa"] == pytest.approx(expected, rel=0.02)
    # bare plate hot end: 3 K alpha (500 - T0), K = E/(3(1 - 2 nu)) from the aluminium card
    assert res["bare_hot_end_abs_constrained_thermal_stress_Pa"] == pytest.approx(3 * K * 23.5e-6 * (500 - 404),
                                                                                  rel=0.02)
    # the free plate's mechanical stress is far below the fully constrained estimate
    assert 0 < res["bare_hot_end_von_mises_stress_Pa"] < 0.5 * res["bare_hot_end_abs_constrained_thermal_stress_Pa"]
    # right ends agree (1% of the peak there: same grid, the insulation does not reach them)
    assert res["right_end_max_constrained_thermal_stress_difference_Pa"] <= \
        0.01 * res["right_end_max_abs_constrained_thermal_stress_Pa"]
    text = (study / "report" / "report.md").read_text()
    assert text.count("![") >= 5 and "from the FDM temperature" in text and "von Mises" in text
    assert "3 K alpha" not in text


def test_default_settings_stay_quasi_static(study):
    s = json.loads((study / "aluminium_plate" / "summary.json").read_text())["results"]
    assert s["max_kinetic_to_strain_energy"] < 1e-3
    assert s["mass_scaling"] == 100.0


def test_insulated_plate_with_a_fine_polyimide_body_within_1K_everywhere(study, tmp_path):
    """Per-body resolution: the thermal-only polyimide at dx = 0.625 mm (its 1 mm diffusion
    length resolved), the aluminium at 2.5 mm, pairs across the interface on (h_i + h_j)/2.
    The whole midline, hot face included, within the issue's 1 K of the fine FDM at 5 and 10 s
    (uniform 2.5 mm: 5.5 K at 5 s; uniform 0.625 mm: 0.38 K, docs/insulation.md)."""
    out = tmp_path / "mixed"
    r = run_mdsph("simulate", CONFIGS / "sph" / "aluminium_polyimide_plate.yaml", "--out", out, "--quiet",
                  "--set", "physics=[thermal]", "--set", "bodies.0.physics=null", "--set", "bodies.0.dx=0.000625",
                  "--set", "time.end=10", "--set", "time.outputs=[5.0, 10.0]", "--set", "output_vtu=false")
    assert r.returncode == 0, r.stderr
    for t in (5.0, 10.0):
        xs, Ts = probe_temperature(out, "midline", t)
        xf, Tf = fdm_profile(study / "fdm_aluminium_polyimide_bar_fine", t)
        assert np.sum(xs < 0.05) == 80                      # the probe sees the fine lattice
        assert np.max(np.abs(Ts - np.interp(xs, xf, Tf))) <= 1.0
