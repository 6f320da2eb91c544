"""Bad inputs of `mdsph fit`: one clear message each (exit 2, no traceback) and nothing written."""
import json
import shutil

import pytest

from fit_helpers import make_inputs, run_mdsph
from support.synthetic_md import Synthetic, fit_config_text


@pytest.fixture(scope="module")
def good(tmp_path_factory):
    root = tmp_path_factory.mktemp("fit_bad")
    dirs, cfg = make_inputs(root, Synthetic(seed=7))
    return root, dirs, cfg


def _copy(good, tmp_path):
    _, dirs, _ = good
    new = {}
    for s, d in dirs.items():
        new[s] = tmp_path / "md" / s
        shutil.copytree(d, new[s])
    cfg = tmp_path / "fit.yaml"
    cfg.write_text(fit_config_text(new))
    return new, cfg


def _fails(cfg, tmp_path, *needles, extra=()):
    out = tmp_path / "out"
    r = run_mdsph("fit", cfg, "--out", out, "--quiet", *extra)
    text = r.stderr + r.stdout
    assert r.returncode == 2, text
    assert "Traceback" not in text
    assert text.count("error:") == 1, text
    for n in needles:
        assert n in text, (n, text)
    assert not out.exists(), "nothing may be written on a bad input"
    return text


def test_missing_artefact(good, tmp_path):
    dirs, cfg = _copy(good, tmp_path)
    shutil.rmtree(dirs["expansion"])
    _fails(cfg, tmp_path, "expansion", "artefact not found")


def test_missing_data_file(good, tmp_path):
    dirs, cfg = _copy(good, tmp_path)
    (dirs["conductivity"] / "data.h5").unlink()
    _fails(cfg, tmp_path, "conductivity", "data.h5", "not found")


def test_artefact_of_the_wrong_stage(good, tmp_path):
    _, dirs, cfg = good
    _fails(cfg, tmp_path, "mdsph.bulk", "expected mdsph.tensile",
           extra=("--set", f"inputs.tensile={dirs['bulk']}"))


def test_newer_schema_version(good, tmp_path):
    dirs, cfg = _copy(good, tmp_path)
    p = dirs["tensile"] / "summary.json"
    doc = json.loads(p.read_text())
    doc["schema_version"] = 99
    p.write_text(json.dumps(doc))
    _fails(cfg, tmp_path, "schema version 99", "not supported")


def test_unfinished_run(good, tmp_path):
    dirs, cfg = _copy(good, tmp_path)
    p = dirs["bulk"] / "summary.json"
    doc = json.loads(p.read_text())
    doc["status"] = "unstable"
    p.write_text(json.dumps(doc))
    _fails(cfg, tmp_path, "unfinished run")


def test_data_changed_after_the_run(good, tmp_path):
    import h5py

    dirs, cfg = _copy(good, tmp_path)
    with h5py.File(dirs["tensile"] / "data.h5", "a") as h5:
        h5["average/stress_xx"][0] = 0.0
    _fails(cfg, tmp_path, "sha256 differs")


def test_too_few_points_for_a_fit(good, tmp_path):
    _, _, cfg = good
    # 101 points over 0..0.05: 0.0015 keeps 4 points < min_points 6
    _fails(cfg, tmp_path, "too few points", "tensile", "window",
           extra=("--set", "tensile.window.upper=0.0015"))


def test_too_few_temperatures(good, tmp_path):
    _, _, cfg = good
    _fails(cfg, tmp_path, "too few points", "L(T)", extra=("--set", "expansion.window.upper=330"))


def test_negative_youngs_modulus(tmp_path):
    syn = Synthetic(seed=3, stress_coef=(0.0, -6.39e9, 0.0), smoke=False)
    _, cfg = make_inputs(tmp_path, syn)
    _fails(cfg, tmp_path, "E0", "not positive")


def test_negative_bulk_modulus(tmp_path):
    # compression-positive pressure that *rises* on dilatation: a sign error upstream
    syn = Synthetic(seed=4, bulk_coef=(-3.8e9, 0.0), smoke=False)
    _, cfg = make_inputs(tmp_path, syn)
    _fails(cfg, tmp_path, "bulk modulus", "not positive")


def test_inconsistent_poisson_ratio(tmp_path):
    syn = Synthetic(seed=5, stress_coef=(0.0, 40e9, 0.0), smoke=False)      # E0 > 9K: nu < -1
    _, cfg = make_inputs(tmp_path, syn)
    _fails(cfg, tmp_path, "Poisson ratio", "outside (-1, 0.5)")


def test_unknown_config_key(good, tmp_path):
    _, _, cfg = good
    _fails(cfg, tmp_path, "tensile.windw", "unknown key", extra=("--set", "tensile.windw.upper=1"))


def test_bad_window_value(good, tmp_path):
    _, _, cfg = good
    _fails(cfg, tmp_path, "bulk.window.trim_start", extra=("--set", "bulk.window.trim_start=0.7"))


def test_smoke_inputs_with_an_unphysical_modulus_give_a_flagged_card(tmp_path):
    """Reduced (smoke) MD runs are noise-dominated: a negative K there is expected, not an
    input error. The card leaves K (and the Poisson ratio built from it) out and says so."""
    import json

    syn = Synthetic(seed=4, bulk_coef=(-3.8e9, 0.0), smoke=True)
    _, cfg = make_inputs(tmp_path, syn)
    out = tmp_path / "card_out"
    r = run_mdsph("fit", cfg, "--out", out, "--quiet")
    assert r.returncode == 0, r.stderr
    card = json.loads((out / "card.json").read_text())
    assert "bulk_modulus" not in card["properties"] and "poisson_ratio" not in card["properties"]
    assert "smoke" in card["flags"]
    assert any(f.startswith("omitted_bulk_modulus") for f in card["flags"])
    assert card["properties"]["youngs_modulus"]["value"] > 0
