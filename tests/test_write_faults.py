"""A write that fails midway (disk full, I/O error) leaves the last good artefact intact.

- at the ``mdsph.artefacts`` level (in process): an error injected while the temporary file is
  written, at its fsync, or at the rename, for ``summary.json`` and a material card;
- through the stages (the real console script): ``simulate --force`` and ``fit --force`` over
  a finished run, with the rename of ``summary.json`` / ``card.json`` made to fail by a
  ``sitecustomize`` on ``PYTHONPATH`` (an injected ENOSPC).
"""
from __future__ import annotations

import errno
import hashlib
import json
import os
import pathlib
import subprocess
from pathlib import Path

import pytest

from conftest import CONFIGS, MDSPH, ROOT, load_yaml, read_summary, run_mdsph, write_yaml
from mdsph import artefacts
from mdsph.artefacts import atomic_write_json, read_artefact, sha256_file, write_summary
from mdsph.cards import read_card


def _enospc(*_a, **_k):
    raise OSError(errno.ENOSPC, "No space left on device (injected)")


def _inject(monkeypatch, where: str):
    """Make the next atomic write fail at ``where``."""
    if where == "write":
        real = pathlib.Path.write_text

        def half_then_fail(self, data, *a, **k):
            real(self, data[: len(data) // 2], *a, **k)     # a truncated temp file, then the error
            _enospc()
        monkeypatch.setattr(pathlib.Path, "write_text", half_then_fail)
    elif where == "fsync":
        monkeypatch.setattr(artefacts.os, "fsync", _enospc)
    elif where == "replace":
        monkeypatch.setattr(artefacts.os, "replace", _enospc)
    else:  # pragma: no cover
        raise ValueError(where)


def _listing(d: Path) -> list[str]:
    return sorted(p.name for p in d.iterdir())


@pytest.mark.parametrize("where", ["write", "fsync", "replace"])
def test_failed_summary_write_keeps_the_last_good_summary(tmp_path, monkeypatch, where):
    data = tmp_path / "data.txt"
    data.write_text("payload")
    good = write_summary(tmp_path, schema="mdsph.simulate", config={"a": 1}, config_path="x.yaml",
                         inputs=[], results={"value": 1.0}, wall_time_s=0.1, files=[data])
    before = good.read_bytes()
    listing = _listing(tmp_path)
    with monkeypatch.context() as m:
        _inject(m, where)
        with pytest.raises(OSError, match="injected"):
            write_summary(tmp_path, schema="mdsph.simulate", config={"a": 2}, config_path="x.yaml",
                          inputs=[], results={"value": 2.0}, wall_time_s=0.2, files=[data])
    assert good.read_bytes() == before
    doc = read_artefact(tmp_path, "mdsph.simulate")
    assert doc["results"] == {"value": 1.0} and doc["config"] == {"a": 1}
    assert _listing(tmp_path) == listing, "the temporary file was left behind"
    # and a later write still works
    write_summary(tmp_path, schema="mdsph.simulate", config={"a": 3}, config_path="x.yaml",
                  inputs=[], results={"value": 3.0}, wall_time_s=0.3)
    assert read_artefact(tmp_path, "mdsph.simulate")["results"] == {"value": 3.0}


@pytest.mark.parametrize("where", ["write", "fsync", "replace"])
def test_failed_card_write_keeps_the_last_good_card(tmp_path, monkeypatch, where):
    card = json.loads((CONFIGS / "materials" / "aluminium.json").read_text())
    path = atomic_write_json(tmp_path / "card.json", card)
    before = path.read_bytes()
    props = read_card(path)
    assert props["conductivity"] == card["properties"]["conductivity"]["value"]
    new = json.loads(json.dumps(card))
    new["properties"]["conductivity"]["value"] = 1.0
    with monkeypatch.context() as m:
        _inject(m, where)
        with pytest.raises(OSError, match="injected"):
            atomic_write_json(path, new)
    assert path.read_bytes() == before
    assert read_card(path) == props
    assert _listing(tmp_path) == ["card.json"]


def test_unserialisable_card_touches_nothing(tmp_path):
    card = json.loads((CONFIGS / "materials" / "aluminium.json").read_text())
    path = atomic_write_json(tmp_path / "card.json", card)
    before = path.read_bytes()
    with pytest.raises(TypeError):
        atomic_write_json(path, {**card, "provenance": {"bad": object()}})
    assert path.read_bytes() == before and _listing(tmp_path) == ["card.json"]


# ------------------------------------------------------------------ through the stages
SITECUSTOMIZE = '''
import os
_target = os.environ.get("MDSPH_FAULT_REPLACE")
if _target:
    _real = os.replace

    def _replace(src, dst, *a, **k):
        if os.path.basename(os.fspath(dst)) == _target:
            raise OSError(28, "No space left on device (injected)", os.fspath(dst))
        return _real(src, dst, *a, **k)

    os.replace = _replace
'''


def _run_with_fault(target: str, tmp_path: Path, *args):
    inject = tmp_path / "inject"
    inject.mkdir(exist_ok=True)
    (inject / "sitecustomize.py").write_text(SITECUSTOMIZE)
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(inject), os.environ.get("PYTHONPATH", "")]),
           "MDSPH_FAULT_REPLACE": target}
    return subprocess.run([str(MDSPH), *map(str, args)], capture_output=True, text=True, env=env,
                          cwd=ROOT, timeout=300)


def _tree(d: Path) -> dict:
    return {str(p.relative_to(d)): hashlib.sha256(p.read_bytes()).hexdigest()
            for p in sorted(d.rglob("*")) if p.is_file()}


def _small_plate(tmp_path) -> Path:
    sc = load_yaml(CONFIGS / "sph" / "plate2d_heat.yaml")
    sc["resolution"] = {"dx": 0.05, "h_over_dx": 1.8}
    sc["time"] = {**sc["time"], "end": 20.0, "outputs": [10.0]}
    sc["output_vtu"] = False
    return write_yaml(tmp_path / "plate.yaml", sc)


@pytest.fixture
def finished_simulate(tmp_path):
    cfg = _small_plate(tmp_path)
    out = tmp_path / "run"
    r = run_mdsph("simulate", cfg, "--out", out, "--quiet")
    assert r.returncode == 0, r.stderr
    return cfg, out


def test_simulate_summary_write_fault_keeps_the_finished_summary(finished_simulate, tmp_path):
    cfg, out = finished_simulate
    before = (out / "summary.json").read_bytes()
    r = _run_with_fault("summary.json", tmp_path, "simulate", cfg, "--out", out, "--quiet", "--force",
                        "--set", "time.dt_fraction=0.25")
    assert r.returncode != 0
    assert "injected" in r.stderr + r.stdout            # the fault really fired
    assert (out / "summary.json").read_bytes() == before
    doc = read_artefact(out, "mdsph.simulate")
    assert doc["config"]["time"]["dt_fraction"] == load_yaml(cfg)["time"]["dt_fraction"] != 0.25  # the finished run's
    leftovers = [p.name for p in out.iterdir() if p.name.endswith((".tmp", ".partial"))]
    assert leftovers == []


def test_simulate_write_fault_leaves_a_consistent_run(finished_simulate, tmp_path):
    cfg, out = finished_simulate
    r = _run_with_fault("summary.json", tmp_path, "simulate", cfg, "--out", out, "--quiet", "--force",
                        "--set", "time.dt_fraction=0.25")
    assert r.returncode != 0 and "injected" in r.stderr + r.stdout
    doc = read_summary(out)
    for rec in doc["files"]:
        assert sha256_file(out / rec["path"]) == rec["sha256"], rec["path"]


def test_fit_card_write_fault_keeps_the_finished_card(tmp_path):
    from support.synthetic_md import Synthetic, fit_config_text, write_all

    dirs = write_all(tmp_path / "md", Synthetic(seed=5))
    cfg = tmp_path / "fit.yaml"
    cfg.write_text(fit_config_text(dirs))
    out = tmp_path / "fit"
    r = run_mdsph("fit", cfg, "--out", out, "--quiet", cwd=ROOT)
    assert r.returncode == 0, r.stderr
    card_before = (out / "card.json").read_bytes()
    summary_before = (out / "summary.json").read_bytes()
    props = read_card(out / "card.json")
    r = _run_with_fault("card.json", tmp_path, "fit", cfg, "--out", out, "--quiet", "--force",
                        "--set", "specific_heat.value=2000")
    assert r.returncode != 0 and "injected" in r.stderr + r.stdout
    assert (out / "card.json").read_bytes() == card_before
    assert read_card(out / "card.json") == props and props["specific_heat"] != 2000.0
    assert (out / "summary.json").read_bytes() == summary_before
    assert not [p.name for p in out.iterdir() if p.name.endswith(".tmp")]
