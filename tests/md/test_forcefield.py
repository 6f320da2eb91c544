"""force_field.file: a ReaxFF parameter file shipped with the lammps wheel (bare name) or the
user's own (path rule: relative to the config file), recorded with its sha256 and used unchanged
by every stage downstream of equilibrate."""
import json
import shutil

import pytest

from mdprops.forcefield import ReaxFF, setup_commands, shipped_reaxff_files
from mdprops.lammps_env import potentials_dir
from mdprops.stages.common import EquilibratedState
from mdprops.stages.equilibrate import EquilibrateConfig
from mdsph.artefacts import sha256_file, write_summary
from mdsph.config import load_config
from mdsph.errors import ArtefactError, ConfigError


def _cfg(tmp_path, ff_line):
    p = tmp_path / "cfg" / "eq.yaml"
    p.parent.mkdir(parents=True, exist_ok=True)
    p.write_text("name: t\nsmoke: true\nstructure: {kind: polyimide}\n"
                 f"force_field: {ff_line}\n"
                 "segments:\n  - {name: a, ensemble: nvt, steps: 10, temperature_K: 300}\n")
    return p


def test_default_and_shipped_names():
    assert ReaxFF().path() == potentials_dir() / "ffield.reax.lg"
    assert {"ffield.reax.lg", "ffield.reax.rdx"} <= set(shipped_reaxff_files())
    ff = ReaxFF(file="ffield.reax.rdx")
    assert ff.path() == potentials_dir() / "ffield.reax.rdx" and ff.source() == "shipped"
    assert f"pair_coeff * * {potentials_dir() / 'ffield.reax.rdx'} C H O N" in setup_commands(ff)
    assert not any("lgvdw" in c for c in setup_commands(ff))     # lgvdw only for the .lg file
    rec = ReaxFF().record()
    assert rec["name"] == "ffield.reax.lg" and rec["source"] == "shipped"
    assert rec["sha256"] == sha256_file(potentials_dir() / "ffield.reax.lg")


def test_a_bare_name_in_config_stays_a_shipped_name(tmp_path):
    cfg, dumped = load_config(_cfg(tmp_path, "{kind: reaxff, file: ffield.reax.budzien}"), EquilibrateConfig)
    assert cfg.force_field.file == "ffield.reax.budzien"
    assert cfg.force_field.path() == potentials_dir() / "ffield.reax.budzien"
    assert dumped["force_field"]["file"] == "ffield.reax.budzien"


def test_a_user_file_is_relative_to_the_config_file(tmp_path):
    path = _cfg(tmp_path, "{kind: reaxff, file: ffield/my_kapton.reax, lgvdw: true}")
    (path.parent / "ffield").mkdir()
    shutil.copyfile(potentials_dir() / "ffield.reax.lg", path.parent / "ffield" / "my_kapton.reax")
    cfg, dumped = load_config(path, EquilibrateConfig)
    assert cfg.force_field.path().resolve() == (path.parent / "ffield" / "my_kapton.reax").resolve()
    assert cfg.force_field.source() == "user"
    assert dumped["force_field"]["file"] == "ffield/my_kapton.reax"      # the summary keeps it as written
    assert any("lgvdw yes" in c for c in setup_commands(cfg.force_field))
    # a bare name beside the config file is that file (the path rule first)
    shutil.copyfile(potentials_dir() / "ffield.reax.lg", path.parent / "mine.ff")
    cfg2, _ = load_config(_cfg(tmp_path, "{kind: reaxff, file: mine.ff}"), EquilibrateConfig)
    assert cfg2.force_field.path().resolve() == (path.parent / "mine.ff").resolve()


def test_an_unknown_file_names_the_shipped_ones(tmp_path):
    cfg, _ = load_config(_cfg(tmp_path, "{kind: reaxff, file: ffield.reax.kapton}"), EquilibrateConfig)
    with pytest.raises(ConfigError) as exc:
        setup_commands(cfg.force_field)
    assert "ffield.reax.kapton" in str(exc.value) and "ffield.reax.lg" in str(exc.value)


def _equilibrated(tmp_path, ff_file):
    d = tmp_path / "eq"
    d.mkdir()
    (d / "final.data").write_text("state\n")
    ff = ReaxFF(file=str(ff_file))
    write_summary(d, schema="mdsph.equilibrate",
                  config={"force_field": {"kind": "reaxff", "file": "relative/as_written.reax"}},
                  config_path=None, inputs=[], results={"n_atoms": 1, "force_field_file": ff.record()},
                  wall_time_s=0.0, files=[d / "final.data"])
    return d


def test_downstream_stages_use_the_recorded_file_and_check_it(tmp_path):
    user = tmp_path / "my.reax"
    shutil.copyfile(potentials_dir() / "ffield.reax.lg", user)
    d = _equilibrated(tmp_path, user)
    st = EquilibratedState(d)
    assert st.force_field.path().resolve() == user.resolve()
    rec = [r for r in st.inputs() if r["path"].endswith("my.reax")]
    assert rec and rec[0]["sha256"] == sha256_file(user) and rec[0]["schema"] == "reaxff.parameter_file"
    user.write_text(user.read_text() + "\n! edited\n")
    with pytest.raises(ArtefactError) as exc:
        EquilibratedState(d)
    assert "changed since the equilibrate run" in str(exc.value)


def test_old_equilibrate_artefacts_without_a_record_still_load(tmp_path):
    d = tmp_path / "eq"
    d.mkdir()
    (d / "final.data").write_text("state\n")
    write_summary(d, schema="mdsph.equilibrate", config={"force_field": {"kind": "reaxff", "file": None}},
                  config_path=None, inputs=[], results={"n_atoms": 1}, wall_time_s=0.0, files=[d / "final.data"])
    st = EquilibratedState(d)
    assert st.force_field.path() == potentials_dir() / "ffield.reax.lg"
    assert json.loads((d / "summary.json").read_text())["config"]["force_field"]["file"] is None
