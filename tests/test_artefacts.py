"""Artefact infrastructure: atomic writes keep the last good file; reads refuse wrong kinds."""
import json

import pytest

from mdsph.artefacts import (SCHEMA_VERSIONS, atomic_path, atomic_write_json, read_artefact,
                             write_summary)
from mdsph.errors import ArtefactError


def test_failed_write_keeps_previous_file(tmp_path):
    target = tmp_path / "a.json"
    atomic_write_json(target, {"good": 1})
    with pytest.raises(RuntimeError):
        with atomic_path(target) as tmp:
            tmp.write_text('{"half": ')
            raise RuntimeError("disk full (injected)")
    assert json.loads(target.read_text()) == {"good": 1}
    assert [p.name for p in tmp_path.iterdir()] == ["a.json"]  # no temp file left behind


def _summary(tmp_path, schema="mdsph.simulate"):
    return write_summary(tmp_path, schema=schema, config={"a": 1}, config_path="c.yaml", inputs=[],
                         results={"x": 1.0}, wall_time_s=0.1)


def test_read_artefact_checks(tmp_path):
    p = _summary(tmp_path)
    assert read_artefact(tmp_path, "mdsph.simulate")["results"]["x"] == 1.0
    with pytest.raises(ArtefactError, match="kind 'mdsph.simulate', expected mdsph.tensile"):
        read_artefact(p, "mdsph.tensile")
    doc = json.loads(p.read_text())
    doc["schema_version"] = SCHEMA_VERSIONS["mdsph.simulate"] + 1
    p.write_text(json.dumps(doc))
    with pytest.raises(ArtefactError, match="schema version .* not supported"):
        read_artefact(p, "mdsph.simulate")
    p.write_text(p.read_text()[:40])
    with pytest.raises(ArtefactError, match="corrupt or truncated"):
        read_artefact(p, "mdsph.simulate")
    with pytest.raises(ArtefactError, match="not found"):
        read_artefact(tmp_path / "nothing", "mdsph.simulate")
    doc["schema_version"] = SCHEMA_VERSIONS["mdsph.simulate"]
    doc["status"] = "unstable"
    p.write_text(json.dumps(doc))
    with pytest.raises(ArtefactError, match="unfinished run"):
        read_artefact(p, "mdsph.simulate")


def test_old_simulate_layout_is_refused_with_the_reason(tmp_path):
    """A simulate run of layout 1 (H5MD step = output index, no units) is not misread."""
    p = _summary(tmp_path)
    doc = json.loads(p.read_text())
    doc["schema_version"] = 1
    p.write_text(json.dumps(doc))
    with pytest.raises(ArtefactError, match="written by an older mdsph.*step = output index.*re-run"):
        read_artefact(tmp_path, "mdsph.simulate")
    doc["schema_version"] = SCHEMA_VERSIONS["mdsph.simulate"]
    p.write_text(json.dumps(doc))
    assert read_artefact(tmp_path, "mdsph.simulate")["schema_version"] == 2


def test_summary_records_provenance(tmp_path):
    import platform
    import sys
    from importlib import metadata

    doc = json.loads(_summary(tmp_path).read_text())
    prov = doc["provenance"]
    assert prov["host"] == platform.node() and prov["python"] == platform.python_version()
    assert prov["cpu_count"] >= 1 and prov["os"] and prov["cpu"]
    assert prov["packages"]["numba"] == metadata.version("numba")
    assert prov["packages"]["lammps"] == metadata.version("lammps")
    assert prov["command_line"][1:] == sys.argv[1:]


def test_nonfinite_numbers_stay_valid_json(tmp_path):
    p = atomic_write_json(tmp_path / "n.json", {"v": float("nan"), "w": [float("inf")]})
    assert json.loads(p.read_text()) == {"v": "nan", "w": ["inf"]}
