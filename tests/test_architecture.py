"""The architecture holds (docs/architecture.md): layering contracts, no cycles, one stage table.

The import-linter contracts live in pyproject.toml and run in ``make test`` (``lint-imports``);
these tests run them again from pytest, prove that the checker catches a wrong-way import and
a cycle in this environment (a synthetic package), and check that every consumer of the stage
list reads the one table ``mdsph.stages``.
"""
from __future__ import annotations

import inspect
import subprocess
import sys
import textwrap
import tomllib
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
LINT = Path(sys.executable).parent / "lint-imports"


def _lint(cwd: Path, config: Path | None = None) -> subprocess.CompletedProcess:
    cmd = [str(LINT), "--no-cache"] + (["--config", str(config)] if config else [])
    env = {"PYTHONPATH": str(cwd), "PATH": "/usr/bin:/bin"}
    return subprocess.run(cmd, cwd=cwd, capture_output=True, text=True, env=env)


def test_project_contracts_are_kept():
    r = _lint(ROOT)
    assert r.returncode == 0, r.stdout[-3000:] + r.stderr[-2000:]
    assert "3 kept, 0 broken" in r.stdout


def _package(tmp: Path, files: dict[str, str]) -> None:
    for rel, text in files.items():
        p = tmp / rel
        p.parent.mkdir(parents=True, exist_ok=True)
        p.write_text(textwrap.dedent(text))


def test_checker_catches_a_wrong_way_import_and_a_cycle(tmp_path):
    """The same three contract kinds, on a package with one violation of each."""
    _package(tmp_path, {
        "top/__init__.py": "", "base/__init__.py": "",
        "top/cmd.py": "import base.util\n",
        "base/util.py": "def f():\n    import top.cmd  # wrong way (lazy imports count)\n",
        "base/kernels/__init__.py": "", "base/kernels/k.py": "import base.util\n",
        "base/a.py": "from . import b\n", "base/b.py": "from . import a\n",
    })
    cfg = tmp_path / "contracts.toml"
    cfg.write_text(textwrap.dedent("""
        [tool.importlinter]
        root_packages = ["top", "base"]
        [[tool.importlinter.contracts]]
        name = "layers"
        type = "layers"
        layers = ["top", "base"]
        [[tool.importlinter.contracts]]
        name = "kernels"
        type = "forbidden"
        source_modules = ["base.kernels"]
        forbidden_modules = ["base.util"]
        [[tool.importlinter.contracts]]
        name = "acyclic"
        type = "acyclic_siblings"
        ancestors = ["base"]
    """))
    r = _lint(tmp_path, cfg)
    assert r.returncode != 0
    assert "0 kept, 3 broken" in r.stdout, r.stdout[-3000:]


def test_kernel_contract_lists_every_sphsolver_module():
    """A new sphsolver module must join the kernels' forbidden list (or the contract goes stale)."""
    doc = tomllib.loads((ROOT / "pyproject.toml").read_text())
    contract = next(c for c in doc["tool"]["importlinter"]["contracts"] if c["id"] == "kernels")
    listed = {m for m in contract["forbidden_modules"] if m.startswith("sphsolver.")}
    have = {f"sphsolver.{p.stem}" for p in (ROOT / "sphsolver").glob("*.py") if p.stem != "__init__"}
    have |= {f"sphsolver.{p.name}" for p in (ROOT / "sphsolver").iterdir()
             if p.is_dir() and (p / "__init__.py").exists() and p.name != "kernels"}
    assert listed == have, f"missing {sorted(have - listed)}, stale {sorted(listed - have)}"


# ----------------------------------------------------------------------------- the stage table
def test_stage_table_resolves_with_the_common_runner_signature():
    from pydantic import BaseModel

    from mdsph.stages import STAGES
    from pipeline import registry

    assert len({s.name for s in STAGES}) == len(STAGES)
    for spec in STAGES:
        model = registry.config_model(spec)
        assert isinstance(model, type) and issubclass(model, BaseModel), spec.name
        fn = registry.runner(spec)
        params = inspect.signature(fn).parameters
        assert list(params)[:5] == ["cfg", "resolved", "out_dir", "config_path", "quiet"], (spec.name, list(params))
        assert {"force", "resume"} <= set(params), spec.name
        assert spec.summary_schema == "mdsph." + spec.name.replace("-", "_")


def test_every_consumer_reads_the_one_table():
    import typer.main

    from cli.main import app
    from mdprops.fit import stage as fit_stage
    from mdsph.stages import MD_STAGES, STUDY_STAGES, names
    from pipeline.study import StudyConfig

    commands = {c.name for c in typer.main.get_command(app).commands.values()}
    assert set(names()) <= commands
    assert commands - set(names()) == {"plan", "config-reference"}
    assert fit_stage.STAGES == MD_STAGES == ("equilibrate", "tensile", "bulk", "conductivity", "expansion")
    literal = StudyConfig.model_fields["stage"].annotation.__args__
    assert tuple(literal) == STUDY_STAGES and "study" not in STUDY_STAGES


def test_study_validates_points_with_the_tables_model(tmp_path):
    """study checks each point against the stage's model from the table (fdm was not reachable
    through the old title-splitting look-up)."""
    from mdsph.errors import ConfigError
    from pipeline.study import StudyConfig, check_points, expand_points

    base = ROOT / "configs" / "fdm"
    base = sorted(base.glob("*.yaml"))[0]
    study = tmp_path / "s.yaml"
    cfg = StudyConfig(name="x", stage="fdm", config=base, sweep={"nodes": [11, -3]}, metrics=["results.n_steps"])
    with pytest.raises(ConfigError, match="point 1"):
        check_points(cfg, study, base, expand_points(cfg.sweep))


def test_unknown_stage_names_the_allowed():
    from mdsph.stages import stage

    with pytest.raises(KeyError, match="allowed: simulate, equilibrate"):
        stage("simulat")
