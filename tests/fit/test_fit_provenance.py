"""fit refuses MD inputs that do not descend from one equilibrated state (the sha256 of the
equilibrate input's final.data, recorded in each downstream stage's summary inputs), unless
allow_mixed_provenance: true."""
import json
import shutil

from fit_helpers import card, make_inputs, run_mdsph
from support.synthetic_md import Synthetic, fit_config_text


def _state_record(summary_path):
    doc = json.loads(summary_path.read_text())
    return doc, next(r for r in doc["inputs"] if r["path"].endswith("final.data"))


def test_one_state_is_accepted_and_recorded(tmp_path):
    dirs, cfg = make_inputs(tmp_path, Synthetic(seed=21))
    r = run_mdsph("fit", cfg, "--out", tmp_path / "out", "--quiet")
    assert r.returncode == 0, r.stderr + r.stdout
    c = card(tmp_path / "out")
    prov = c["provenance"]["equilibrated_state"]
    eq = json.loads((dirs["equilibrate"] / "summary.json").read_text())
    ref = next(f["sha256"] for f in eq["files"] if f["path"] == "final.data")
    assert prov["consistent"] is True and prov["equilibrate_final_data_sha256"] == ref
    assert set(prov["stages"]) == {"tensile", "bulk", "conductivity", "expansion"}
    assert all(v["same_state"] and v["final_data_sha256"] == ref for v in prov["stages"].values())
    assert "mixed_provenance" not in c["flags"]


def test_a_stage_from_another_state_is_refused_then_allowed(tmp_path):
    dirs, cfg = make_inputs(tmp_path, Synthetic(seed=22))
    p = dirs["bulk"] / "summary.json"
    doc, rec = _state_record(p)
    other = "ab" * 32
    rec["sha256"] = other
    p.write_text(json.dumps(doc))
    eq = json.loads((dirs["equilibrate"] / "summary.json").read_text())
    ref = next(f["sha256"] for f in eq["files"] if f["path"] == "final.data")
    out = tmp_path / "out"
    r = run_mdsph("fit", cfg, "--out", out, "--quiet")
    text = r.stderr + r.stdout
    assert r.returncode == 2 and "Traceback" not in text and text.count("error:") == 1, text
    for needle in ("do not descend from one equilibrated state", ref[:12], other[:12], "bulk",
                   "allow_mixed_provenance"):
        assert needle in text, (needle, text)
    assert "tensile (" not in text                  # only the stage at fault is named
    assert not out.exists()
    r = run_mdsph("fit", cfg, "--out", out, "--quiet", "--set", "allow_mixed_provenance=true")
    assert r.returncode == 0, r.stderr + r.stdout
    c = card(out)
    assert "mixed_provenance" in c["flags"]
    st = c["provenance"]["equilibrated_state"]
    assert st["consistent"] is False and st["allowed_mixed"] is True
    assert st["stages"]["bulk"]["final_data_sha256"] == other and not st["stages"]["bulk"]["same_state"]
    assert st["stages"]["tensile"]["same_state"]


def test_a_stage_recording_no_state_is_refused(tmp_path):
    dirs, cfg = make_inputs(tmp_path, Synthetic(seed=23))
    p = dirs["expansion"] / "summary.json"
    doc = json.loads(p.read_text())
    doc["inputs"] = []
    p.write_text(json.dumps(doc))
    r = run_mdsph("fit", cfg, "--out", tmp_path / "out", "--quiet")
    text = r.stderr + r.stdout
    assert r.returncode == 2 and "expansion" in text and "records no final.data input" in text, text


def test_inputs_from_two_equilibrate_runs_are_refused(tmp_path):
    """A real mix: tensile taken from a second, otherwise identical synthetic set whose
    equilibrated state differs."""
    a, _ = make_inputs(tmp_path / "a", Synthetic(seed=24))
    b, _ = make_inputs(tmp_path / "b", Synthetic(seed=25))
    mixed = dict(a, tensile=b["tensile"])
    cfg = tmp_path / "mixed.yaml"
    cfg.write_text(fit_config_text(mixed))
    r = run_mdsph("fit", cfg, "--out", tmp_path / "out", "--quiet")
    text = r.stderr + r.stdout
    assert r.returncode == 2 and "tensile" in text and "equilibrated state" in text, text
    shutil.rmtree(tmp_path / "b")


def test_the_card_states_its_distance_from_the_reference_card(tmp_path):
    """reference_card: every property common to both cards gets value - reference, the relative
    difference and z = difference / the fitted uncertainty, from the two cards' own numbers."""
    from fit_helpers import ROOT

    paper = ROOT / "configs" / "materials" / "polyimide_paper.json"
    _, cfg = make_inputs(tmp_path, Synthetic(seed=23))
    r = run_mdsph("fit", cfg, "--out", tmp_path / "out", "--quiet", "--set", f"reference_card={paper}")
    assert r.returncode == 0, r.stderr + r.stdout
    c = card(tmp_path / "out")
    ref = json.loads(paper.read_text())["properties"]
    rows = c["comparison"]["properties"]
    assert set(rows) == set(c["properties"]) & set(ref)
    for k, row in rows.items():
        v, u, rv = c["properties"][k]["value"], c["properties"][k]["uncertainty"], ref[k]["value"]
        assert row["value"] == v and row["reference"] == rv
        assert row["difference"] == v - rv and row["relative_difference"] == (v - rv) / rv
        assert row["z"] == ((v - rv) / u if u else None)
    assert json.loads((tmp_path / "out" / "summary.json").read_text())["results"]["comparison"] == c["comparison"]
    bad = run_mdsph("fit", cfg, "--out", tmp_path / "bad", "--quiet", "--set", f"reference_card={tmp_path / 'no.json'}")
    assert bad.returncode != 0 and "reference_card" in bad.stderr, bad.stderr
