"""The one path rule (docs/architecture.md): a relative input path written in a config file is
relative to that file; one given with ``--set`` is relative to the working directory; absolute
paths are kept; a legacy working-directory path still loads, with a note."""
from __future__ import annotations

import shutil
from pathlib import Path

import pytest
import yaml

from mdsph.config import load_config

ROOT = Path(__file__).resolve().parent.parent


@pytest.fixture
def layout(tmp_path, monkeypatch):
    """A project elsewhere: cfg/bar.yaml names ../cards/al.json; the cwd is an unrelated dir."""
    (tmp_path / "cfg").mkdir()
    (tmp_path / "cards").mkdir()
    shutil.copy(ROOT / "configs" / "materials" / "aluminium.json", tmp_path / "cards" / "al.json")
    data = yaml.safe_load((ROOT / "configs" / "fdm" / "aluminium_bar.yaml").read_text())
    data["layers"][0]["material"]["card"] = "../cards/al.json"
    (tmp_path / "cfg" / "bar.yaml").write_text(yaml.safe_dump(data))
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    monkeypatch.chdir(elsewhere)
    return tmp_path


def _fdm():
    from sphsolver.fdm_config import FDMConfig
    return FDMConfig


def test_config_relative_from_any_working_directory(layout):
    cfg, resolved = load_config(layout / "cfg" / "bar.yaml", _fdm())
    card = cfg.layers[0].material.card
    assert card.is_absolute() and card.resolve() == (layout / "cards" / "al.json").resolve()
    assert resolved["layers"][0]["material"]["card"] == "../cards/al.json"   # recorded as written


def test_command_line_paths_are_relative_to_the_working_directory(layout):
    (layout / "elsewhere" / "mine.json").write_bytes((layout / "cards" / "al.json").read_bytes())
    cfg, _ = load_config(layout / "cfg" / "bar.yaml", _fdm(), ["layers.0.material.card=mine.json"])
    assert cfg.layers[0].material.card == layout / "elsewhere" / "mine.json"


def test_absolute_paths_are_kept(layout):
    p = layout / "cards" / "al.json"
    cfg, _ = load_config(layout / "cfg" / "bar.yaml", _fdm(), [f"layers.0.material.card={p}"])
    assert cfg.layers[0].material.card == p


def test_legacy_working_directory_path_loads_with_a_note(layout, capsys):
    data = yaml.safe_load((layout / "cfg" / "bar.yaml").read_text())
    data["layers"][0]["material"]["card"] = "legacy.json"       # beside the cwd, not the config
    (layout / "cfg" / "bar.yaml").write_text(yaml.safe_dump(data))
    (layout / "elsewhere" / "legacy.json").write_bytes((layout / "cards" / "al.json").read_bytes())
    cfg, _ = load_config(layout / "cfg" / "bar.yaml", _fdm())
    assert cfg.layers[0].material.card == layout / "elsewhere" / "legacy.json"
    err = capsys.readouterr().err
    assert "layers.0.material.card" in err and "legacy" in err


def test_missing_path_is_reported_beside_the_config(layout):
    """A path found nowhere resolves beside the config, so the stage's error names that place."""
    from sphsolver.fdm_stage import resolve_layer_materials
    from mdsph.errors import ConfigError

    cfg, _ = load_config(layout / "cfg" / "bar.yaml", _fdm(), [])
    cfg.layers[0].material.card = Path("nowhere.json")
    from mdsph.config import resolve_input_paths
    resolve_input_paths(cfg, layout / "cfg" / "bar.yaml")
    with pytest.raises(ConfigError, match=str(layout / "cfg" / "nowhere.json")):
        resolve_layer_materials(cfg, str(layout / "cfg" / "bar.yaml"))


@pytest.mark.parametrize("stage, key", [("tensile", "input"), ("fit", "inputs.equilibrate"),
                                         ("insulation-report", "bare"), ("card-uncertainty", "fdm"), ("study", "config"),
                                         ("simulate", "materials.x.card"), ("fdm", "layers.0.material.card")])
def test_every_stage_marks_its_input_paths(stage, key):
    """Each stage's input-path fields carry the rule (documented in the config reference)."""
    from pydantic import BaseModel

    from pipeline.registry import config_model

    model = config_model(stage)
    node = model
    for part in key.split("."):
        if part.isdigit() or part == "x":
            continue
        field = node.model_fields[part]
        ann = field.annotation
        subs = [a for a in getattr(ann, "__args__", (ann,)) if isinstance(a, type) and issubclass(a, BaseModel)]
        if subs and part != key.split(".")[-1]:
            node = subs[0]
    assert (field.json_schema_extra or {}).get("path_rule"), (stage, key)
    assert "relative to the config file" in field.description


def test_a_resolved_path_resolves_to_itself_without_a_note(tmp_path, monkeypatch, capsys):
    """load_config resolves once; a driver that applies the rule again (particles, fdm) must get
    the same file and print nothing (a relative config path once gave a spurious legacy note)."""
    from mdsph.config import resolve_input_path

    (tmp_path / "cfg").mkdir()
    (tmp_path / "cards").mkdir()
    (tmp_path / "cards" / "al.json").write_text("{}")
    monkeypatch.chdir(tmp_path)
    first = resolve_input_path("../cards/al.json", Path("cfg") / "scene.yaml")
    assert first.is_absolute() and first.resolve() == (tmp_path / "cards" / "al.json").resolve()
    assert resolve_input_path(first, Path("cfg") / "scene.yaml") == first
    assert "note" not in capsys.readouterr().err
