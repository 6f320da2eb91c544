"""Cross-stage catalogue of bad inputs (issue 7, "Trust").

Every case runs the real console script in a subprocess and checks what a user sees:
exit status != 0, no traceback, exactly one ``error:`` message that names the file (the
config, or the artefact at fault) and the key or value, and no partial artefact: the output
directory does not exist afterwards (or, where it existed, is unchanged) and the input
artefacts are untouched.

Stages covered: simulate, fit, equilibrate, tensile, bulk, conductivity, expansion, study.
The fit and MD developers keep their own, deeper bad-input tests next to their code; this
file is the one place that checks the same contract across all of them.
"""
from __future__ import annotations

import copy
import hashlib
import json
import os
import shutil
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable

import numpy as np
import pytest

from conftest import CONFIGS, ROOT, load_yaml, run_mdsph, write_yaml

PLATE = CONFIGS / "sph" / "plate2d_heat.yaml"
ALU = CONFIGS / "materials" / "aluminium.json"


# ----------------------------------------------------------------------------- fixtures
def small_plate() -> dict:
    sc = copy.deepcopy(load_yaml(PLATE))
    sc["resolution"] = {"dx": 0.05, "h_over_dx": 1.8}
    sc["time"] = {**sc["time"], "end": 20.0, "outputs": [10.0]}
    sc["output_vtu"] = False
    return sc


@pytest.fixture(scope="module")
def world(tmp_path_factory):
    """Good inputs the cases corrupt: a finished small simulate run, a material card, and
    synthetic MD artefacts for fit (written by tests/support/synthetic_md.py)."""
    from support.synthetic_md import Synthetic, fit_config_text, write_all

    root = tmp_path_factory.mktemp("catalogue")
    scene = write_yaml(root / "good_scene.yaml", small_plate())
    done = root / "finished_run"
    r = run_mdsph("simulate", scene, "--out", done, "--quiet")
    assert r.returncode == 0, r.stderr
    fdm = root / "fdm_run"
    r = run_mdsph("fdm", CONFIGS / "fdm" / "aluminium_bar.yaml", "--out", fdm, "--quiet", "--set", "nodes=21",
                  "--set", "time.dt=0.05", cwd=ROOT)
    assert r.returncode == 0, r.stderr
    dirs = write_all(root / "md", Synthetic(seed=11))
    fit_cfg = root / "fit.yaml"
    fit_cfg.write_text(fit_config_text(dirs))
    yield {"root": root, "scene": scene, "finished": done, "md": dirs, "fit_cfg": fit_cfg, "fdm": fdm}


@dataclass
class Ctx:
    tmp: Path
    world: dict
    out: Path
    inputs: list[Path] = field(default_factory=list)   # artefacts the case reads (must stay intact)

    def scene(self, mutate: Callable[[dict], None] | None = None, name="scene.yaml") -> Path:
        sc = small_plate()
        if mutate:
            mutate(sc)
        return write_yaml(self.tmp / name, sc)

    def copy_md(self, stage: str) -> Path:
        dst = self.tmp / "md" / stage
        shutil.copytree(self.world["md"][stage], dst)
        self.inputs.append(dst)
        return dst

    def fit_cfg(self, **replace) -> Path:
        from support.synthetic_md import fit_config_text

        dirs = dict(self.world["md"])
        dirs.update(replace)
        p = self.tmp / "fit.yaml"
        p.write_text(fit_config_text(dirs))
        return p

    def card(self, doc_or_text) -> Path:
        p = self.tmp / "card.json"
        p.write_text(doc_or_text if isinstance(doc_or_text, str) else json.dumps(doc_or_text))
        self.inputs.append(p)
        return p

    def watch(self, path: Path) -> Path:
        """A file outside --out that must not be touched (nothing written outside --out)."""
        self.inputs.append(path)
        return path

    def md_cfg(self, stage_cfg: str, text_edit: Callable[[dict], None] | None = None) -> Path:
        doc = load_yaml(CONFIGS / "md" / stage_cfg)
        if text_edit:
            text_edit(doc)
        return write_yaml(self.tmp / stage_cfg, doc)


def alu() -> dict:
    return json.loads(ALU.read_text())


def with_card(card_path: Path) -> Callable[[dict], None]:
    def mutate(sc):
        sc["materials"]["plate"] = {"card": str(card_path)}
    return mutate


# ----------------------------------------------------------------------------- the cases
@dataclass
class Case:
    id: str
    build: Callable[[Ctx], list]          # -> argv after 'mdsph'
    fragments: list                        # strings (or callables of ctx) the message must hold
    xfail: str | None = None
    out_exists: bool = False               # the case targets an existing --out (kept unchanged)
    code: int = 2                          # the documented exit code (README "Exit codes")
    max_seconds: float | None = None       # refusals of hangs / runaway costs must come this fast
    quiet: bool = True                     # the command takes --quiet


def _set_plate(ctx, mutate):
    return ["simulate", ctx.scene(mutate), "--out", ctx.out]


def _simulate_card(ctx, doc_or_text):
    card = ctx.card(doc_or_text)
    return ["simulate", ctx.scene(with_card(card)), "--out", ctx.out]


def _card_nan(ctx):
    doc = alu()
    doc["properties"]["conductivity"]["value"] = float("nan")
    return _simulate_card(ctx, json.dumps(doc))          # json.dumps writes the NaN literal


def _card_newer(ctx):
    doc = alu()
    doc["schema_version"] = 99
    return _simulate_card(ctx, doc)


def _card_truncated(ctx):
    text = ALU.read_text()
    return _simulate_card(ctx, text[: len(text) // 2])


def _card_wrong_stage(ctx):
    # a simulate summary given where a material card is expected
    return _simulate_card(ctx, (ctx.world["finished"] / "summary.json").read_text())


def _card_negative(ctx):
    doc = alu()
    doc["properties"]["density"]["value"] = -2700.0
    return _simulate_card(ctx, doc)


def _unwritable(ctx):
    blocker = ctx.tmp / "a_file"
    blocker.write_text("not a directory")
    ctx.out = blocker / "out"
    return ["simulate", ctx.scene(), "--out", ctx.out]


def _finished(ctx):
    ctx.out = ctx.world["finished"]
    return ["simulate", ctx.world["scene"], "--out", ctx.out]


def _fit_truncated(ctx):
    d = ctx.copy_md("tensile")
    s = d / "summary.json"
    s.write_text(s.read_text()[:200])
    return ["fit", ctx.fit_cfg(tensile=d), "--out", ctx.out]


def _fit_corrupt(ctx):
    d = ctx.copy_md("bulk")
    (d / "summary.json").write_bytes(b"\x00\xff\xfe garbage \x89HDF")
    return ["fit", ctx.fit_cfg(bulk=d), "--out", ctx.out]


def _fit_not_artefact(ctx):
    d = ctx.copy_md("expansion")
    (d / "summary.json").write_text(json.dumps({"hello": "world"}))
    return ["fit", ctx.fit_cfg(expansion=d), "--out", ctx.out]


def _fit_wrong_stage(ctx):
    return ["fit", ctx.fit_cfg(conductivity=ctx.world["finished"]), "--out", ctx.out]


def _fit_newer(ctx):
    d = ctx.copy_md("equilibrate")
    s = d / "summary.json"
    doc = json.loads(s.read_text())
    doc["schema_version"] = 7
    s.write_text(json.dumps(doc))
    return ["fit", ctx.fit_cfg(equilibrate=d), "--out", ctx.out]


def _fit_truncated_h5(ctx):
    d = ctx.copy_md("conductivity")
    h5 = d / "data.h5"
    data = h5.read_bytes()
    h5.write_bytes(data[: len(data) // 3])
    return ["fit", ctx.fit_cfg(conductivity=d), "--out", ctx.out]


def _fit_missing(ctx):
    return ["fit", ctx.fit_cfg(tensile=ctx.tmp / "no_such_run"), "--out", ctx.out]


def _tensile_wrong_stage(ctx):
    return ["tensile", ctx.md_cfg("tensile_smoke.yaml"), "--set", f"input={ctx.world['finished']}", "--out", ctx.out]


def _conductivity_missing(ctx):
    return ["conductivity", ctx.md_cfg("conductivity_smoke.yaml"), "--set", f"input={ctx.tmp / 'nowhere'}",
            "--out", ctx.out]


def _expansion_fit_artefact(ctx):
    # an artefact of another stage (a synthetic tensile run) where equilibrate is expected
    return ["expansion", ctx.md_cfg("expansion_smoke.yaml"), "--set", f"input={ctx.copy_md('tensile')}",
            "--out", ctx.out]


def _md_malformed(ctx):
    p = ctx.tmp / "equilibrate.yaml"
    p.write_text("name: x\nsegments:\n  - {name: a, steps: 10\n  - {name: b}\n")
    return ["equilibrate", p, "--out", ctx.out]


def _study_missing_base(ctx):
    p = write_yaml(ctx.tmp / "study.yaml", {
        "name": "s", "stage": "simulate", "config": "no_such_scene.yaml",
        "sweep": {"resolution.dx": [0.1]}, "metrics": ["results.steps"]})
    return ["study", p, "--out", ctx.out]


def _study_bad_point(ctx):
    p = write_yaml(ctx.tmp / "study.yaml", {
        "name": "s", "stage": "simulate", "config": str(ctx.scene()),
        "sweep": {"resolution.h_over_dx": [1.8, 0.5]}, "metrics": ["results.steps"]})
    return ["study", p, "--out", ctx.out]


CASES = [
    # --- simulate: the scene file
    Case("simulate/malformed-yaml", lambda c: ["simulate", _raw(c, "scene.yaml", "name: p\ntime: {end: 1\n"), "--out", c.out],
         ["scene.yaml", "malformed YAML", "line"]),
    Case("simulate/not-a-mapping", lambda c: ["simulate", _raw(c, "scene.yaml", "- 1\n- 2\n"), "--out", c.out],
         ["scene.yaml", "top level must be a mapping"]),
    Case("simulate/missing-config", lambda c: ["simulate", c.tmp / "nope.yaml", "--out", c.out],
         ["nope.yaml", "not found"]),
    Case("simulate/unknown-key", lambda c: _set_plate(c, lambda d: d["materials"]["plate"].update(conductivty=5.0)),
         ["scene.yaml", "materials.plate.conductivty", "unknown key", "conductivity"]),
    Case("simulate/wrong-type", lambda c: _set_plate(c, lambda d: d["resolution"].update(dx="fine")),
         ["scene.yaml", "resolution.dx", "'fine'", "number"]),
    Case("simulate/zero-density", lambda c: _set_plate(c, lambda d: d["materials"]["plate"].update(density=0.0)),
         ["scene.yaml", "materials.plate.density", "0.0", "greater than 0"]),
    Case("simulate/negative-specific-heat", lambda c: _set_plate(c, lambda d: d["materials"]["plate"].update(specific_heat=-106.0)),
         ["scene.yaml", "materials.plate.specific_heat", "-106.0", "greater than 0"]),
    Case("simulate/zero-end-time", lambda c: _set_plate(c, lambda d: d["time"].update(end=0.0, outputs=[])),
         ["scene.yaml", "time.end", "0.0", "greater than 0"]),
    Case("simulate/negative-temperature", lambda c: _set_plate(c, lambda d: d["bodies"][0].update(initial_temperature=-10.0)),
         ["scene.yaml", "bodies.0.initial_temperature", "-10.0", "greater than 0"]),
    Case("simulate/poisson-0.5", lambda c: _set_plate(c, lambda d: d["materials"]["plate"].update(poisson_ratio=0.5)),
         ["scene.yaml", "materials.plate.poisson_ratio", "0.5", "less than 0.5"]),
    Case("simulate/h-below-dx", lambda c: _set_plate(c, lambda d: d.update(resolution={"dx": 0.05, "h": 0.04})),
         ["scene.yaml", "resolution", "h = 0.04", "must exceed dx = 0.05"]),
    Case("simulate/h-over-dx-too-large", lambda c: _set_plate(c, lambda d: d.update(resolution={"dx": 0.05, "h_over_dx": 6.0})),
         ["scene.yaml", "resolution", "h/dx = 6", "(1, 4]"]),
    Case("simulate/overlapping-bodies", lambda c: _set_plate(c, lambda d: d["bodies"].append(
        {**d["bodies"][0], "name": "patch", "box": {"lower": [0.5, 0.1], "upper": [1.0, 0.3]}})),
         ["scene.yaml", "bodies", "'plate' and 'patch' overlap"]),
    Case("simulate/own-dx-on-a-mechanical-body", lambda c: [
        "simulate", CONFIGS / "sph" / "aluminium_polyimide_plate.yaml", "--out", c.out, "--set", "bodies.1.dx=0.001"],
         ["aluminium_polyimide_plate.yaml", "bodies.1.dx", "0.001", "solves mechanics", "thermal-only"]),
    Case("simulate/body-mismatched-box", lambda c: _set_plate(c, lambda d: d["bodies"][0].update(box={"lower": [0.0, 0.0], "upper": [2.0]})),
         ["scene.yaml", "bodies.0.box", "same number of coordinates"]),
    Case("simulate/body-of-zero-size", lambda c: _set_plate(c, _zero_body),
         ["scene.yaml", "bodies.0.box"]),
    Case("simulate/region-selects-nothing", lambda c: _set_plate(c, lambda d: d["temperature_boundaries"][1].update(
        region={"box": {"lower": [5.0, 5.0], "upper": [6.0, 6.0]}})),
         ["scene.yaml", "temperature_boundaries.1.region", "selects no particle"]),
    Case("simulate/probe-outside-domain", lambda c: _set_plate(c, lambda d: d["probes"][1].update(start=[0.0, 3.0], end=[2.0, 3.0])),
         ["scene.yaml", "probes.1", "meets no particle"]),
    Case("simulate/point-probe-outside-domain", lambda c: _set_plate(c, lambda d: d["probes"].append(
        {"name": "far", "kind": "point", "point": [50.0, 50.0]})),
         ["scene.yaml", "probes.2.point", "[50.0, 50.0]", "outside the bodies"]),
    Case("simulate/dt-above-stability-limit", lambda c: _set_plate(c, lambda d: d["time"].update(dt=50.0)),
         ["scene.yaml", "time.dt", "50", "stability limit", "force_dt"]),
    Case("simulate/set-nonexistent-index", lambda c: ["simulate", c.scene(), "--out", c.out, "--set", "bodies.4.material=plate"],
         ["bodies.4", "index 0..0"]),
    Case("simulate/set-names-the-file", lambda c: ["simulate", c.scene(), "--out", c.out, "--set", "bodies.4.material=plate"],
         ["scene.yaml", "bodies.4"]),
    Case("simulate/set-not-a-section", lambda c: ["simulate", c.scene(), "--out", c.out, "--set", "name.x=1"],
         ["name.x=1", "is a value, not a section"]),
    Case("simulate/unwritable-out", _unwritable, ["a_file/out", "not writable"]),
    Case("simulate/finished-run-kept", _finished, ["finished_run", "holds a finished run", "--force"], out_exists=True),
    # --- simulate: material cards (materials.X.card)
    Case("card/missing", lambda c: _set_plate(c, with_card(c.tmp / "no_card.json")),
         ["scene.yaml", "materials.plate.card", "no_card.json", "not found"]),
    Case("card/truncated", _card_truncated, ["scene.yaml", "materials.plate.card", "card.json", "corrupt or truncated"]),
    Case("card/corrupt-bytes", lambda c: _simulate_card(c, "\x00\x01{{{not json"),
         ["materials.plate.card", "card.json"]),
    Case("card/wrong-stage", _card_wrong_stage, ["materials.plate.card", "card.json", "mdsph.simulate", "mdsph.material_card"]),
    Case("card/newer-schema", _card_newer, ["materials.plate.card", "card.json", "schema version 99", "not supported"]),
    Case("card/nan-property", _card_nan, ["materials.plate.card", "card.json", "conductivity", "nan"]),
    Case("card/negative-density", _card_negative,
         ["scene.yaml", "materials.plate.card", "card.json", "'density'", "-2700", "> 0"]),
    # --- fit: its MD artefact inputs and its config
    Case("fit/input-missing", _fit_missing, ["no_such_run", "artefact not found", "mdsph.tensile"]),
    Case("fit/input-truncated", _fit_truncated, ["tensile/summary.json", "corrupt or truncated"]),
    Case("fit/input-corrupt", _fit_corrupt, ["bulk/summary.json"]),
    Case("fit/input-not-an-artefact", _fit_not_artefact, ["expansion/summary.json", "not an mdsph artefact"]),
    Case("fit/input-wrong-stage", _fit_wrong_stage, ["finished_run/summary.json", "mdsph.simulate", "expected mdsph.conductivity"]),
    Case("fit/input-newer-schema", _fit_newer, ["equilibrate/summary.json", "schema version 7"]),
    Case("fit/input-data-truncated", _fit_truncated_h5, ["conductivity", "data.h5"]),
    Case("fit/zero-specific-heat", lambda c: ["fit", c.world["fit_cfg"], "--out", c.out, "--set", "specific_heat.value=0"],
         ["fit.yaml", "specific_heat.value", "0", "greater than 0"]),
    Case("fit/wrong-type", lambda c: ["fit", c.world["fit_cfg"], "--out", c.out, "--set", "density.tail_fraction=most"],
         ["fit.yaml", "density.tail_fraction", "'most'"]),
    # --- MD stages
    Case("equilibrate/malformed-yaml", _md_malformed, ["equilibrate.yaml", "malformed YAML", "line"]),
    Case("equilibrate/unknown-key", lambda c: ["equilibrate", c.md_cfg("equilibrate_smoke.yaml"), "--out", c.out,
                                               "--set", "minimize.max_iter=5"],
         ["equilibrate_smoke.yaml", "minimize.max_iter", "unknown key", "maxiter"]),
    Case("equilibrate/zero-timestep", lambda c: ["equilibrate", c.md_cfg("equilibrate_smoke.yaml"), "--out", c.out,
                                                 "--set", "segments.0.timestep_s=0"],
         ["equilibrate_smoke.yaml", "segments.0.timestep_s", "0"]),
    Case("equilibrate/unknown-ff-element", lambda c: ["equilibrate", c.md_cfg("equilibrate_smoke.yaml"), "--out", c.out,
                                                      "--set", "force_field.elements=[C, H, O, N, Xx]"],
         ["equilibrate_smoke.yaml", "force_field.elements", "Xx"]),
    Case("tensile/input-wrong-stage", _tensile_wrong_stage, ["finished_run/summary.json", "mdsph.simulate", "expected mdsph.equilibrate"]),
    Case("tensile/negative-strain-rate", lambda c: ["tensile", c.md_cfg("tensile_smoke.yaml"), "--out", c.out,
                                                    "--set", "strain_rate_per_s=-1e9"],
         ["tensile_smoke.yaml", "strain_rate_per_s", "-1e9", "greater than 0"]),
    Case("bulk/wrong-type", lambda c: ["bulk", c.md_cfg("bulk_smoke.yaml"), "--out", c.out, "--set", "seeds=many"],
         ["bulk_smoke.yaml", "seeds", "'many'"]),
    Case("conductivity/input-missing", _conductivity_missing, ["nowhere", "artefact not found", "mdsph.equilibrate"]),
    Case("expansion/input-wrong-stage", _expansion_fit_artefact, ["tensile/summary.json", "mdsph.tensile", "expected mdsph.equilibrate"]),
    # --- study
    Case("study/missing-base-config", _study_missing_base, ["study.yaml", "config", "no_such_scene.yaml", "not found"]),
    Case("study/point-invalid", _study_bad_point, ["study.yaml", "point 1", "resolution", "h/dx = 0.5"]),
]


# ----------------------------------------------------------------------------- issue 13 cases
def _bytes(ctx, name, data: bytes) -> Path:
    p = ctx.tmp / name
    p.write_bytes(data)
    return p


def _scene_text(ctx, edit) -> str:
    import yaml
    sc = small_plate()
    return edit(yaml.safe_dump(sc, sort_keys=False))


ALIAS_BOMB = "\n".join(["a: &a [x, x, x, x, x, x, x, x, x]"] +
                       [f"{chr(98 + i)}: &{chr(98 + i)} [{', '.join(['*' + chr(97 + i)] * 9)}]" for i in range(8)]) + "\n"


def _fifo(ctx, name="scene.yaml"):
    p = ctx.tmp / name
    os.mkfifo(p)
    return p


def _sim_raw(ctx, data: bytes):
    return ["simulate", _bytes(ctx, "scene.yaml", data), "--out", ctx.out]


def _sim_set(ctx, *sets):
    argv = ["simulate", ctx.scene(), "--out", ctx.out]
    for a in sets:
        argv += ["--set", a]
    return argv


def _name_outside(ctx, value):
    victim = ctx.tmp / "X.pvd"
    ctx.watch(ctx.tmp)          # nothing may appear beside --out
    return _sim_set(ctx, f"name={value}")


def _with_nul_name(ctx):
    text = _scene_text(ctx, lambda t: t.replace("name: plate2d_heat", 'name: "plate\\0x"', 1))
    return _sim_raw(ctx, text.encode())


def _card_fifo(ctx):
    return _set_plate(ctx, with_card(_fifo(ctx, "card.json")))


def _card_value(ctx, key, value):
    doc = alu()
    doc["properties"][key]["value"] = value
    return _simulate_card(ctx, json.dumps(doc))


def _card_duplicate(ctx):
    text = ALU.read_text()
    text = text.replace('"schema": "mdsph.material_card",', '"schema": "mdsph.material_card", "name": "a", "name": "b",', 1)
    return _simulate_card(ctx, text)


def _card_non_utf8(ctx):
    p = ctx.tmp / "card.json"
    p.write_bytes(ALU.read_bytes().replace(b'"name"', b'"n\xe9me"', 1))
    ctx.inputs.append(p)
    return ["simulate", ctx.scene(with_card(p)), "--out", ctx.out]


def _out_is_file(ctx):
    f = ctx.tmp / "plainfile"
    f.write_text("user data")
    ctx.watch(f)
    ctx.out = f
    return ["simulate", ctx.scene(), "--out", f]


def _locked(ctx):
    import fcntl
    ctx.out.mkdir()
    fd = os.open(ctx.out / ".mdsph.lock", os.O_RDWR | os.O_CREAT)
    fcntl.flock(fd, fcntl.LOCK_EX)
    ctx.world.setdefault("_fds", []).append(fd)   # held for the whole case (closed at module end)
    return ["simulate", ctx.scene(), "--out", ctx.out]


def _planted_link(ctx, name):
    victim = ctx.tmp / "victim.txt"
    victim.write_text("precious")
    ctx.watch(victim)
    ctx.out.mkdir()
    (ctx.out / name).symlink_to(victim)
    return ["simulate", ctx.scene(), "--out", ctx.out]


def _linked_subdir(ctx, name):
    outside = ctx.tmp / "elsewhere"
    outside.mkdir()
    (outside / "keep.txt").write_text("user")
    ctx.watch(outside)
    ctx.out.mkdir()
    (ctx.out / name).symlink_to(outside, target_is_directory=True)
    return ["simulate", ctx.scene(), "--out", ctx.out]


def _study_huge(ctx):
    p = write_yaml(ctx.tmp / "study.yaml", {
        "name": "s", "stage": "simulate", "config": str(ctx.scene()),
        "sweep": {"time.dt_fraction": [0.1 + i * 1e-3 for i in range(100)],
                  "numerics.beta1": [i * 1e-3 for i in range(100)],
                  "numerics.beta2": [i * 1e-3 for i in range(100)],
                  "numerics.damping": [i * 1e-3 for i in range(100)]},
        "metrics": ["results.steps"]})
    return ["study", p, "--out", ctx.out]


def _fdm(ctx, *sets):
    argv = ["fdm", CONFIGS / "fdm" / "aluminium_bar.yaml", "--out", ctx.out]
    for a in sets:
        argv += ["--set", a]
    return argv


def _rewrite_h5(ctx, stage, edit):
    """Copy an MD artefact, edit its data.h5 and record the new sha256 (a consistent artefact
    whose *contents* are wrong)."""
    import h5py
    d = ctx.copy_md(stage)
    with h5py.File(d / "data.h5", "a") as f:
        edit(f)
    s = d / "summary.json"
    doc = json.loads(s.read_text())
    for rec in doc.get("files", []):
        if rec["path"] == "data.h5":
            rec["sha256"] = hashlib.sha256((d / "data.h5").read_bytes()).hexdigest()
    s.write_text(json.dumps(doc))
    return d


def _fit_dataset_strings(ctx):
    def edit(f):
        n = f["trace/density"].shape[0]
        del f["trace/density"]
        f.create_dataset("trace/density", data=[b"dense"] * n)
    return ["fit", ctx.fit_cfg(equilibrate=_rewrite_h5(ctx, "equilibrate", edit)), "--out", ctx.out]


def _fit_dataset_short(ctx):
    def edit(f):
        v = f["average/stress_xx"][...]
        attrs = dict(f["average/stress_xx"].attrs)
        del f["average/stress_xx"]
        ds = f.create_dataset("average/stress_xx", data=v[: len(v) // 2])
        ds.attrs.update(attrs)
    return ["fit", ctx.fit_cfg(tensile=_rewrite_h5(ctx, "tensile", edit)), "--out", ctx.out]


def _fit_dataset_2d(ctx):
    def edit(f):
        v = f["profile/z"][...]
        attrs = dict(f["profile/z"].attrs)
        del f["profile/z"]
        ds = f.create_dataset("profile/z", data=np.stack([v, v], axis=1))
        ds.attrs.update(attrs)
    return ["fit", ctx.fit_cfg(conductivity=_rewrite_h5(ctx, "conductivity", edit)), "--out", ctx.out]


def _report_wrong_runs(ctx):
    fdm_dir = ctx.world["fdm"]
    p = write_yaml(ctx.tmp / "report.yaml", {
        "bare": str(ctx.world["finished"]), "insulated": str(ctx.world["finished"]),
        "fdm_bare": str(fdm_dir), "fdm_insulated": str(fdm_dir)})
    return ["insulation-report", p, "--out", ctx.out]


def _report_simulate_as_fdm(ctx):
    p = write_yaml(ctx.tmp / "report.yaml", {
        "bare": str(ctx.world["finished"]), "insulated": str(ctx.world["finished"]),
        "fdm_bare": str(ctx.world["finished"]), "fdm_insulated": str(ctx.world["finished"])})
    return ["insulation-report", p, "--out", ctx.out]


def _config_reference_dir(ctx):
    ctx.out.mkdir()
    return ["config-reference", "--out", ctx.out]


CASES += [
    # --- one loader: encoding, duplicates, aliases, non-regular files
    Case("loader/non-utf8-config", lambda c: _sim_raw(c, b"name: caf\xe9\n"), ["scene.yaml", "not UTF-8", "offset"]),
    Case("loader/utf16-config", lambda c: _sim_raw(c, "name: x\n".encode("utf-16")), ["scene.yaml", "not UTF-8"]),
    Case("loader/duplicate-key", lambda c: _sim_raw(c, _scene_text(c, lambda t: t + "name: other\n").encode()),
         ["scene.yaml", "duplicate key 'name'", "first at line"]),
    Case("loader/duplicate-nested-key", lambda c: _sim_raw(c, b"name: p\ntime: {end: 1, end: 2}\n"),
         ["scene.yaml", "duplicate key 'end'"]),
    Case("loader/alias-bomb", lambda c: _sim_raw(c, ALIAS_BOMB.encode()), ["scene.yaml", "alias bomb"], max_seconds=5),
    Case("loader/deep-nesting", lambda c: _sim_raw(c, ("a: " + "[" * 200 + "]" * 200 + "\n").encode()),
         ["scene.yaml", "nested"], max_seconds=5),
    Case("loader/config-is-a-fifo", lambda c: ["simulate", _fifo(c), "--out", c.out], ["scene.yaml", "FIFO"], max_seconds=5),
    Case("loader/config-is-dev-zero", lambda c: ["simulate", "/dev/zero", "--out", c.out], ["/dev/zero", "device"], max_seconds=5),
    Case("loader/config-is-a-directory", lambda c: ["simulate", c.tmp, "--out", c.out], ["is a directory"]),
    Case("loader/set-alias-bomb", lambda c: _sim_set(c, "name=" + "[" * 300 + "]" * 300), ["nested"], max_seconds=5),
    # --- every number finite
    Case("finite/time-end-inf", lambda c: _sim_set(c, "time.end=.inf"), ["scene.yaml", "time.end", "inf", "finite"]),
    Case("finite/output-time-nan", lambda c: _sim_set(c, "time.outputs=[.nan]"), ["scene.yaml", "time.outputs.0", "nan", "finite"]),
    Case("finite/dt-inf", lambda c: _sim_set(c, "time.dt=.inf"), ["scene.yaml", "time.dt", "inf"]),
    Case("finite/modulus-inf", lambda c: _sim_set(c, "materials.plate.youngs_modulus=.inf"),
         ["scene.yaml", "materials.plate.youngs_modulus", "inf", "finite"]),
    Case("finite/conductivity-inf", lambda c: _sim_set(c, "materials.plate.conductivity=.inf"),
         ["scene.yaml", "materials.plate.conductivity", "inf"]),
    Case("finite/expansion-nan", lambda c: _sim_set(c, "materials.plate.thermal_expansion=.nan"),
         ["scene.yaml", "materials.plate.thermal_expansion", "nan"]),
    Case("finite/mass-scaling-inf", lambda c: _sim_set(c, "numerics.mass_scaling=.inf"),
         ["scene.yaml", "numerics.mass_scaling", "inf", "finite"]),
    Case("finite/inertia-scaling-inf", lambda c: _sim_set(c, "numerics.inertia_scaling=.inf"),
         ["scene.yaml", "numerics.inertia_scaling", "inf"]),
    Case("enum/heat-coupling", lambda c: _sim_set(c, "numerics.heat_coupling=smooth"),
         ["scene.yaml", "numerics.heat_coupling", "smooth", "continuous", "stepped"]),
    Case("range/ramp-transits-negative", lambda c: _sim_set(c, "numerics.quasi_static.ramp_transits=-1"),
         ["scene.yaml", "numerics.quasi_static.ramp_transits", "-1"]),
    Case("finite/ramp-transits-inf", lambda c: _sim_set(c, "numerics.quasi_static.ramp_transits=.inf"),
         ["scene.yaml", "numerics.quasi_static.ramp_transits", "inf", "finite"]),
    Case("enum/return-mapping", lambda c: _sim_set(c, "numerics.quasi_static.return_mapping=implicit"),
         ["scene.yaml", "numerics.quasi_static.return_mapping", "implicit", "increment", "path"]),
    Case("range/return-substeps-negative", lambda c: _sim_set(c, "numerics.quasi_static.return_substeps=-1"),
         ["scene.yaml", "numerics.quasi_static.return_substeps", "-1"]),
    Case("types/frozen-correction-word", lambda c: _sim_set(c, "numerics.quasi_static.frozen_correction=sometimes"),
         ["scene.yaml", "numerics.quasi_static.frozen_correction", "sometimes"]),
    Case("finite/initial-velocity-nan", lambda c: _sim_set(c, "bodies.0.initial_velocity=[.nan, 0.0]"),
         ["scene.yaml", "bodies.0.initial_velocity.0", "nan", "finite"]),
    Case("finite/initial-temperature-inf", lambda c: _sim_set(c, "bodies.0.initial_temperature=.inf"),
         ["scene.yaml", "bodies.0.initial_temperature", "inf"]),
    Case("finite/source-power-nan", lambda c: _sim_set(c, "heat_sources=[{name: s, position: [1.0, 0.25], power: .nan}]"),
         ["scene.yaml", "heat_sources.0.power", "nan"]),
    Case("finite/box-inf", lambda c: _sim_set(c, "bodies.0.box.upper=[.inf, 0.5]"), ["scene.yaml", "bodies.0.box"]),
    Case("finite/fdm-dt-nan", lambda c: _fdm(c, "time.dt=.nan"), ["aluminium_bar.yaml", "time.dt", "nan"]),
    Case("finite/md-timestep-inf", lambda c: ["equilibrate", c.md_cfg("equilibrate_smoke.yaml"), "--out", c.out,
                                              "--set", "segments.0.timestep_s=.inf"],
         ["equilibrate_smoke.yaml", "segments.0.timestep_s", "inf"]),
    Case("finite/md-temperature-1e9", lambda c: ["equilibrate", c.md_cfg("equilibrate_smoke.yaml"), "--out", c.out,
                                                 "--set", "segments.0.temperature_K=1e9"],
         ["equilibrate_smoke.yaml", "segments.0", "1e+09 K is outside"]),
    Case("finite/tensile-temperature-1e9", lambda c: ["tensile", c.md_cfg("tensile_smoke.yaml"), "--out", c.out,
                                                      "--set", "temperature_K=1e9"],
         ["tensile_smoke.yaml", "temperature_K", "less than or equal"]),
    # --- strict types: a YAML boolean is not a number
    Case("types/bool-as-dx", lambda c: _sim_set(c, "resolution.dx=true"), ["scene.yaml", "resolution.dx", "True", "YAML boolean"]),
    Case("types/bool-in-outputs", lambda c: _sim_set(c, "time.outputs=[10.0, true]"), ["scene.yaml", "time.outputs", "YAML boolean"]),
    Case("types/bool-as-density", lambda c: _sim_set(c, "materials.plate.density=true"),
         ["scene.yaml", "materials.plate.density", "YAML boolean"]),
    Case("types/bool-as-fdm-nodes", lambda c: _fdm(c, "nodes=true"), ["aluminium_bar.yaml", "nodes", "YAML boolean"]),
    Case("types/bool-as-study-workers", lambda c: ["study", write_yaml(c.tmp / "study.yaml", {
        "name": "s", "stage": "simulate", "config": str(c.scene()), "workers": True,
        "sweep": {"time.dt_fraction": [0.5]}, "metrics": ["results.steps"]}), "--out", c.out],
         ["study.yaml", "workers", "YAML boolean"]),
    # --- material cards
    Case("card/bool-value", lambda c: _card_value(c, "density", True), ["card.json", "'density'", "boolean"]),
    Case("card/string-value", lambda c: _card_value(c, "conductivity", "237"), ["card.json", "'conductivity'", "non-numeric"]),
    Case("card/infinite-modulus", lambda c: _card_value(c, "youngs_modulus", float("inf")),
         ["card.json", "'youngs_modulus'", "inf", "finite"]),
    Case("card/duplicate-key", _card_duplicate, ["card.json", "duplicate key 'name'"]),
    Case("card/non-utf8", _card_non_utf8, ["card.json", "not UTF-8"]),
    Case("card/fifo", _card_fifo, ["materials.plate.card", "card.json", "FIFO"], max_seconds=5),
    Case("card/dev-zero", lambda c: _set_plate(c, with_card(Path("/dev/zero"))), ["materials.plate.card", "/dev/zero", "device"],
         max_seconds=5),
    Case("card/directory", lambda c: _set_plate(c, with_card(c.tmp)), ["materials.plate.card", "artefact not found"]),
    # --- names that become file / HDF5 names
    Case("names/scene-name-traversal", lambda c: _name_outside(c, "../../X"), ["scene.yaml", "key 'name'", "not a usable name"]),
    Case("names/scene-name-absolute", lambda c: _name_outside(c, str(c.tmp / "abs")), ["scene.yaml", "key 'name'", "not a usable name"]),
    Case("names/scene-name-nul", _with_nul_name, ["scene.yaml", "key 'name'", "not a usable name"]),
    Case("names/scene-name-long", lambda c: _sim_set(c, "name=" + "n" * 300), ["scene.yaml", "key 'name'", "not a usable name"]),
    Case("names/scene-name-empty", lambda c: _sim_set(c, "name=''"), ["scene.yaml", "key 'name'"]),
    Case("names/probe-slash", lambda c: _sim_set(c, "probes.0.name=a/b"), ["scene.yaml", "probes.0.name", "'a/b'", "not a usable name"]),
    Case("names/probe-dotdot", lambda c: _sim_set(c, "probes.0.name=.."), ["scene.yaml", "probes.0.name", "not a usable name"]),
    Case("names/probe-long", lambda c: _sim_set(c, "probes.0.name=" + "p" * 5000), ["scene.yaml", "probes.0.name"]),
    Case("names/plot-field-slash", lambda c: _sim_set(c, "analysis.plot_fields=[../x]"),
         ["scene.yaml", "analysis.plot_fields.0", "not a usable name"]),
    Case("names/study-plot-name", lambda c: ["study", write_yaml(c.tmp / "study.yaml", {
        "name": "s", "stage": "simulate", "config": str(c.scene()), "sweep": {"time.dt_fraction": [0.5]},
        "metrics": ["results.steps"], "plots": [{"x": "time.dt_fraction", "y": "results.steps", "name": "../../p"}]}),
        "--out", c.out], ["study.yaml", "plots.0.name", "not a usable name"]),
    # --- the output directory
    Case("out/empty-string", lambda c: ["simulate", c.scene(), "--out", ""], ["--out ''", "empty"]),
    Case("out/empty-string-equals", lambda c: ["simulate", c.scene(), "--out="], ["--out ''", "empty"]),
    Case("out/is-a-file", _out_is_file, ["plainfile", "not a directory"], out_exists=True),
    Case("out/locked-by-another-run", _locked, ["another mdsph run", "out"], out_exists=True, code=6, max_seconds=10),
    Case("out/planted-partial-link", lambda c: _planted_link(c, ".particles.h5.partial"),
         ["symbolic link", ".particles.h5.partial"], out_exists=True),
    Case("out/planted-summary-link", lambda c: _planted_link(c, "summary.json"), ["symbolic link", "summary.json"],
         out_exists=True),
    Case("out/vtu-dir-is-a-link", lambda c: _linked_subdir(c, "vtu"), ["symbolic link", "vtu"], out_exists=True),
    Case("out/plots-dir-is-a-link", lambda c: _linked_subdir(c, "plots"), ["symbolic link", "plots"], out_exists=True),
    # --- up-front cost guards (exit 5, within seconds, the estimate in the message)
    Case("cost/1e8-particles", lambda c: _sim_set(c, "resolution={dx: 1.0e-4, h_over_dx: 1.8}"),
         ["scene.yaml", "1e+08 particles", "limits.max_particles"], code=5, max_seconds=5),
    Case("cost/1e12-particles", lambda c: _sim_set(c, "resolution={dx: 1.0e-6, h_over_dx: 1.8}"),
         ["scene.yaml", "1e+12 particles", "limits.max_particles"], code=5, max_seconds=5),
    Case("cost/2e13-steps", lambda c: _sim_set(c, "time.dt=1e-12"), ["scene.yaml", "time.dt", "2e+13 steps", "limits.max_steps"],
         code=5, max_seconds=5),
    Case("cost/memory", lambda c: _sim_set(c, "limits.max_memory_bytes=1000"), ["scene.yaml", "memory", "limits.max_memory_bytes"],
         code=5),
    Case("cost/output-size", lambda c: _sim_set(c, "limits.max_output_bytes=1000"),
         ["scene.yaml", "output", "limits.max_output_bytes"], code=5),
    Case("cost/particle-steps", lambda c: _sim_set(c, "limits.max_particle_steps=10"),
         ["scene.yaml", "particle-steps", "limits.max_particle_steps"], code=5),
    Case("cost/study-1e8-points", _study_huge, ["study.yaml", "sweep", "1e+08 points", "max_points"], code=5, max_seconds=5),
    Case("cost/fdm-1e9-nodes", lambda c: _fdm(c, "nodes=1000000000"), ["aluminium_bar.yaml", "nodes", "1e+09", "limits.max_nodes"],
         code=5, max_seconds=5),
    Case("cost/fdm-steps", lambda c: _fdm(c, "time.dt=1e-12"), ["aluminium_bar.yaml", "time.dt", "steps", "limits.max_steps"],
         code=5, max_seconds=5),
    # --- artefacts with wrong contents
    Case("fit/dataset-wrong-type", _fit_dataset_strings, ["equilibrate", "data.h5", "trace/density", "expected numbers"]),
    Case("fit/datasets-differ-in-length", _fit_dataset_short, ["tensile", "data.h5", "average", "differ in length"]),
    Case("fit/dataset-2d", _fit_dataset_2d, ["conductivity", "data.h5", "profile/z", "1-D"]),
    Case("report/thermal-only-runs", _report_wrong_runs, ["key 'bare'", "finished_run", "thermal-only"]),
    Case("report/simulate-as-fdm", _report_simulate_as_fdm, ["finished_run/summary.json", "mdsph.simulate", "mdsph.fdm"]),
    Case("config-reference/out-is-a-directory", _config_reference_dir, ["is a directory", "config-reference"],
         out_exists=True, quiet=False),
]


def _raw(ctx, name, text) -> Path:
    p = ctx.tmp / name
    p.write_text(text)
    return p


def _zero_body(d):
    d["bodies"][0]["box"] = {"lower": [1.0, 0.25], "upper": [1.0, 0.25]}
    d["temperature_boundaries"] = []
    d["probes"] = []
    d["analysis"] = {"plot_probes": [], "reference": None}


def _snapshot(paths) -> dict:
    snap = {}
    for root in paths:
        root = Path(root)
        files = [root] if root.is_file() else sorted(p for p in root.rglob("*") if p.is_file())
        for f in files:
            snap[str(f)] = hashlib.sha256(f.read_bytes()).hexdigest()
    return snap


def _listing(root: Path) -> list[str]:
    """Every path under ``root`` except inside ``out`` (files written beside --out show up)."""
    return sorted(str(p) for p in Path(root).rglob("*") if "out" not in p.relative_to(root).parts[:1])


def _params():
    out = []
    for case in CASES:
        marks = [pytest.mark.xfail(strict=True, reason=case.xfail)] if case.xfail else []
        out.append(pytest.param(case, id=case.id, marks=marks))
    return out


def test_catalogue_has_the_issue_floor():
    assert len([c for c in CASES if not c.xfail]) >= 100
    stages = {c.id.split("/")[0] for c in CASES}
    assert {"simulate", "card", "fit", "equilibrate", "tensile", "bulk", "conductivity", "expansion", "study"} <= stages


@pytest.mark.parametrize("case", _params())
def test_bad_input(case: Case, world, tmp_path):
    ctx = Ctx(tmp=tmp_path, world=world, out=tmp_path / "out")
    argv = case.build(ctx)
    watched = list(ctx.inputs) + [world["finished"]]
    before = _snapshot(watched)
    outside = _listing(tmp_path)
    t0 = time.monotonic()
    try:
        r = run_mdsph(*argv, *(["--quiet"] if case.quiet else []), cwd=ROOT, timeout=300)
    finally:
        for fd in world.pop("_fds", []):
            os.close(fd)
    took = time.monotonic() - t0
    text = " ".join((r.stderr + r.stdout).split())
    assert r.returncode != 0, text
    assert r.returncode == case.code, (r.returncode, text)
    if case.max_seconds is not None:
        assert took < case.max_seconds, f"took {took:.1f} s (a refusal must come within {case.max_seconds} s)"
    assert _listing(tmp_path) == outside, "something was written outside --out"
    assert "Traceback" not in text and "Error:" not in text.replace("error:", ""), text
    assert text.count("error:") == 1, text
    for frag in case.fragments:
        assert frag in text, (frag, text)
    if not case.out_exists:
        assert not ctx.out.exists(), f"partial output left in {ctx.out}: {sorted(p.name for p in ctx.out.iterdir())}"
    assert _snapshot(watched) == before, "an input artefact (or a finished run) was modified"
