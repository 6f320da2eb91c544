"""``mdsph study``: grid expansion, tables equal to the points' summaries, resume, failing
points, bad study files (one clear message, nothing written). Runs the real console script on
a coarse rod (41 particles, 100 s) so the whole file stays well under a minute."""
import csv
import json
import math

import pytest

from conftest import CONFIGS, read_summary, run_mdsph, write_yaml
from pipeline.study import (StudyConfig, expand_points, extract_metric, format_value, overrides_for,
                         overrides_match, to_markdown)
from mdsph.config import _parse_value

ROD = CONFIGS / "sph" / "rod1d_heat.yaml"
ERR = "results.errors_vs_reference.axis.1.max_abs_temperature_error_K"
FIXED = {"numerics.threads": 1, "time.end": 100.0, "time.outputs": [10.0, 100.0], "output_vtu": False}


def study_doc(**kw):
    doc = {
        "name": "rod_test", "stage": "simulate", "config": str(ROD), "fixed": dict(FIXED),
        "sweep": {"resolution.dx": [0.1, 0.05], "resolution.h": [0.18, 0.09]},
        "linked": [["resolution.dx", "resolution.h"]],
        "metrics": [{"name": "err_100s_K", "path": ERR},
                    {"name": "err_max_K", "path": "max:results.errors_vs_reference.axis.*.max_abs_temperature_error_K"},
                    "results.steps", {"name": "err_100s_mK", "path": ERR, "scale": 1e3}],
        "plots": [{"x": "wall_time_s", "y": "err_100s_K", "logy": True}],
    }
    doc.update(kw)
    return doc


# ------------------------------------------------------------------------ pure parts
def test_grid_linked_and_zip_expansion():
    sweep = {"a": [1, 2], "b": [10, 20], "c": ["x", "y", "z"]}
    grid = expand_points(sweep, "grid", [["a", "b"]])
    assert grid == [{"a": 1, "b": 10, "c": "x"}, {"a": 1, "b": 10, "c": "y"}, {"a": 1, "b": 10, "c": "z"},
                    {"a": 2, "b": 20, "c": "x"}, {"a": 2, "b": 20, "c": "y"}, {"a": 2, "b": 20, "c": "z"}]
    full = expand_points(sweep, "grid")
    assert len(full) == 12 and len({json.dumps(p, sort_keys=True) for p in full}) == 12
    assert expand_points({"a": [1, 2], "b": [3, 4]}, "zip") == [{"a": 1, "b": 3}, {"a": 2, "b": 4}]


@pytest.mark.parametrize("value", [0.05, 1e-5, 2.5e10, 3, True, None, "paper", "auto", [1.0, 2e-7], -0.0, float("inf")])
def test_override_values_round_trip_through_set_parsing(value):
    text = format_value(value)
    back = _parse_value(text)
    assert back == value and type(back) is type(value), (value, text, back)


def test_metric_paths_and_override_matching():
    summary = {"wall_time_s": 1.5, "results": {"e": {"axis": [{"v": 3.0}, {"v": 1.0}, {"v": 2.0}], "bad": "nan"}},
               "config": {"resolution": {"dx": 0.05, "h": None}, "numerics": {"laplacian": "paper"}}}
    assert extract_metric(summary, "results.e.axis.1.v") == 1.0
    assert extract_metric(summary, "results.e.axis.-1.v") == 2.0
    assert math.isnan(extract_metric(summary, "results.e.bad"))      # the JSON writer's 'nan' string
    assert extract_metric(summary, "max:results.e.axis.*.v") == 3.0
    assert extract_metric(summary, "mean:results.e.axis.*.v") == 2.0
    with pytest.raises(LookupError, match="no index 5"):
        extract_metric(summary, "results.e.axis.5.v")
    assert extract_metric(summary, "wall_time_s") == 1.5
    cfg = summary["config"]
    assert overrides_match(cfg, ["resolution.dx=0.05", "resolution.h=null", 'numerics.laplacian="paper"'])
    assert not overrides_match(cfg, ["resolution.dx=0.04"])
    assert not overrides_match(cfg, ["resolution.nope=1"])
    assert overrides_for({"a": 1}, {"b": "x"}) == ["a=1", 'b="x"']
    md = to_markdown([{"point": 0, "v": 0.123456789, "error": None}], ["point", "v", "error"])
    assert md.splitlines()[0] == "| point | v |" and "0.1235" in md


def test_study_config_rejects_inconsistent_sweeps():
    with pytest.raises(ValueError, match="different lengths"):
        StudyConfig.model_validate(study_doc(sweep={"resolution.dx": [0.1, 0.05], "resolution.h": [0.18]}))
    with pytest.raises(ValueError, match="not a sweep key"):
        StudyConfig.model_validate(study_doc(linked=[["resolution.dx", "resolution.hh"]]))
    with pytest.raises(ValueError, match="column 'nope'"):
        StudyConfig.model_validate(study_doc(plots=[{"x": "nope", "y": "err_100s_K"}]))


# ------------------------------------------------------------------------ end to end
def _rows(out):
    with open(out / "points.csv") as fh:
        return list(csv.DictReader(fh))


def test_study_table_equals_point_summaries_and_resume_skips_done_points(tmp_path):
    doc = study_doc(sweep={"resolution.dx": [0.1, 0.05], "resolution.h": [0.18, 0.09],
                           "numerics.laplacian": ["paper", "corrected"]})
    study = write_yaml(tmp_path / "study.yaml", doc)
    out = tmp_path / "st"
    r = run_mdsph("study", study, "--out", out, "--quiet")
    assert r.returncode == 0, r.stderr
    rows = _rows(out)
    assert len(rows) == 4
    assert [(float(x["resolution.dx"]), x["numerics.laplacian"]) for x in rows] == [
        (0.1, "paper"), (0.1, "corrected"), (0.05, "paper"), (0.05, "corrected")]
    for row in rows:
        assert row["status"] == "complete"
        s = read_summary(out / "points" / f"{int(row['point']):03d}")
        # the point really ran with the swept values
        assert s["config"]["resolution"]["dx"] == float(row["resolution.dx"])
        assert s["config"]["resolution"]["h"] == float(row["resolution.h"])
        assert s["config"]["numerics"]["laplacian"] == row["numerics.laplacian"]
        assert s["config"]["time"]["end"] == 100.0
        # and the table holds exactly its numbers
        errs = s["results"]["errors_vs_reference"]["axis"]
        assert float(row["err_100s_K"]) == errs[1]["max_abs_temperature_error_K"]
        assert float(row["err_max_K"]) == max(e["max_abs_temperature_error_K"] for e in errs)
        assert int(row["results.steps"]) == s["results"]["steps"]
        assert float(row["err_100s_mK"]) == pytest.approx(1e3 * errs[1]["max_abs_temperature_error_K"], rel=1e-12)
        assert float(row["wall_time_s"]) == s["wall_time_s"]
        assert float(row["point_wall_s"]) >= s["wall_time_s"]
    # corrected beats paper at the same resolution (a sanity check that rows are not shuffled)
    assert float(rows[1]["err_100s_K"]) < float(rows[0]["err_100s_K"])
    md = (out / "points.md").read_text().splitlines()
    assert len(md) == 2 + 4 and md[0].startswith("| point | status | resolution.dx")
    assert f"{float(rows[3]['err_100s_K']):.4g}" in md[-1]
    assert (out / "plots" / "err_100s_K_vs_wall_time_s.png").stat().st_size > 1000
    ss = read_summary(out)
    assert ss["schema"] == "mdsph.study" and ss["status"] == "complete"
    assert ss["results"]["n_points"] == 4 and ss["results"]["n_complete"] == 4
    assert ss["results"]["points"][2]["err_100s_K"] == float(rows[2]["err_100s_K"])

    # re-run: nothing reruns, the point artefacts are untouched
    stamps = {p.name: (p / "summary.json").stat().st_mtime_ns for p in (out / "points").iterdir()}
    r = run_mdsph("study", study, "--out", out, "--quiet")
    assert r.returncode == 0, r.stderr
    again = _rows(out)
    assert [x["status"] for x in again] == ["resumed"] * 4
    assert [x["err_100s_K"] for x in again] == [x["err_100s_K"] for x in rows]
    assert stamps == {p.name: (p / "summary.json").stat().st_mtime_ns for p in (out / "points").iterdir()}

    # change one value: only the points whose overrides changed rerun (into their slot, replaced)
    doc["sweep"]["numerics.laplacian"] = ["corrected", "paper"]
    write_yaml(study, doc)
    r = run_mdsph("study", study, "--out", out, "--quiet")
    assert r.returncode == 0, r.stderr
    third = _rows(out)
    assert [x["status"] for x in third] == ["complete"] * 4  # every slot now holds a different point
    assert [x["numerics.laplacian"] for x in third] == ["corrected", "paper", "corrected", "paper"]
    assert third[0]["err_100s_K"] == rows[1]["err_100s_K"]  # same physics as the old point 1
    assert read_summary(out / "points" / "000")["config"]["numerics"]["laplacian"] == "corrected"


def test_failing_point_is_reported_not_fatal(tmp_path):
    # two workers: the process-pool path of the executor (the points are independent)
    doc = study_doc(sweep={"time.dt": ["auto", 100.0]}, linked=[], workers=2,
                    plots=[{"x": "wall_time_s", "y": "err_100s_K"}],
                    fixed={**FIXED, "resolution.dx": 0.1, "resolution.h": 0.18})
    study = write_yaml(tmp_path / "study.yaml", doc)
    out = tmp_path / "st"
    r = run_mdsph("study", study, "--out", out, "--quiet")
    assert r.returncode == 0, r.stderr
    assert "Traceback" not in r.stderr + r.stdout
    ok, bad = _rows(out)
    assert ok["status"] == "complete" and float(ok["err_100s_K"]) > 0
    assert bad["status"] == "failed" and bad["err_100s_K"] == ""
    assert "time.dt" in bad["error"] and "stability limit" in bad["error"]
    assert "failed" in (out / "points.md").read_text() and "stability limit" in (out / "points.md").read_text()
    assert "stability limit" in (out / "logs" / "001.txt").read_text()
    assert read_summary(out)["results"]["n_failed"] == 1
    # a re-run retries only the failed point (and it fails again the same way)
    r = run_mdsph("study", study, "--out", out, "--quiet")
    assert [x["status"] for x in _rows(out)] == ["resumed", "failed"]


BAD_STUDIES = [
    ("unknown key", lambda d: d.update(sweeps={}), ["study.yaml", "sweeps", "unknown key"]),
    ("wrong type", lambda d: d.update(workers="many"), ["study.yaml", "workers", "'many'"]),
    ("zero workers", lambda d: d.update(workers=0), ["study.yaml", "workers", "greater than 0"]),
    ("unknown stage", lambda d: d.update(stage="simulat"), ["study.yaml", "stage", "'simulat'", "'simulate'"]),
    ("empty list", lambda d: d["sweep"].update({"resolution.dx": []}), ["study.yaml", "sweep", "resolution.dx", "empty"]),
    ("linked lengths", lambda d: d["sweep"].update({"resolution.h": [0.18]}), ["study.yaml", "linked", "different lengths"]),
    ("bad aggregate", lambda d: d["metrics"].append("median:results.x.*"), ["study.yaml", "metrics", "median"]),
    ("missing base config", lambda d: d.update(config="nope/rod.yaml"), ["study.yaml", "config", "nope/rod.yaml", "not found"]),
    ("typo in a swept key", lambda d: d["sweep"].update({"resolution.dxx": [0.1, 0.05]}) or d.update(linked=[]),
     ["study.yaml", "point 0", "resolution.dxx", "unknown key"]),
    ("bad swept value", lambda d: d["sweep"].update({"resolution.dx": [0.1, -0.05]}),
     ["study.yaml", "point 1", "resolution.dx", "-0.05", "greater than 0"]),
]


@pytest.mark.parametrize("desc,mutate,fragments", BAD_STUDIES, ids=[b[0] for b in BAD_STUDIES])
def test_bad_study_file_one_clear_message(tmp_path, desc, mutate, fragments):
    doc = study_doc()
    mutate(doc)
    study = write_yaml(tmp_path / "study.yaml", doc)
    out = tmp_path / "st"
    r = run_mdsph("study", study, "--out", out)
    text = " ".join((r.stderr + r.stdout).split())
    assert r.returncode != 0
    assert "Traceback" not in text
    for frag in fragments:
        assert frag in text, (frag, text)
    assert not out.exists()


def test_malformed_study_yaml(tmp_path):
    study = tmp_path / "broken.yaml"
    study.write_text("name: x\nsweep: {a: [1, 2\n")
    r = run_mdsph("study", study, "--out", tmp_path / "st")
    assert r.returncode != 0 and "broken.yaml" in r.stderr and "malformed YAML" in r.stderr
    assert "Traceback" not in r.stderr and not (tmp_path / "st").exists()
