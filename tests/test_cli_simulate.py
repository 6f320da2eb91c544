"""The `simulate` command end to end through the real console script: artefacts, overrides,
bad configs (one clear message, exit != 0, no traceback, nothing written)."""
import json

import h5py
import meshio
import numpy as np
import pytest

from conftest import CONFIGS, read_summary, run_mdsph, write_yaml


def small_plate(plate_scene):
    sc = plate_scene
    sc["resolution"] = {"dx": 0.05, "h_over_dx": 1.8}
    sc["time"] = {**sc["time"], "end": 20.0, "outputs": [5.0, 10.0]}
    return sc


def test_simulate_writes_h5md_vtu_pvd_and_summary(plate_scene, tmp_path):
    cfg = write_yaml(tmp_path / "plate.yaml", small_plate(plate_scene))
    out = tmp_path / "out"
    r = run_mdsph("simulate", cfg, "--out", out, "--quiet", "--set", "time.dt_fraction=0.25")
    assert r.returncode == 0, r.stderr
    s = read_summary(out)
    assert s["schema"] == "mdsph.simulate" and s["schema_version"] == 2 and s["status"] == "complete"
    assert s["config"]["time"]["dt_fraction"] == 0.25          # the override is recorded
    assert s["code_version"] and s["config_path"] == str(cfg)
    n = s["results"]["particles"]
    assert n == 41 * 11
    with h5py.File(out / "particles.h5") as f:
        assert list(f["h5md"].attrs["version"]) == [1, 1]
        T = f["particles/all/temperature"]
        np.testing.assert_allclose(T["time"][...], [0.0, 5.0, 10.0, 20.0])
        assert T["value"].shape == (4, n)
        assert f["particles/all/position/value"].shape == (4, n, 2)
        assert "constrained_thermal_stress" in f["particles/all"]
        mid = f["observables/probes/midline"]
        assert mid["temperature/value"].shape[0] == 4
        stored = {e["path"] for e in s["files"]}
        assert "particles.h5" in stored
    pvd = (out / "plate2d_heat.pvd").read_text()
    files = [line.split('file="')[1].split('"')[0] for line in pvd.splitlines() if "file=" in line]
    assert len(files) == 4
    mesh = meshio.read(out / files[-1])
    assert mesh.points.shape == (n, 3)
    assert {"temperature_K", "constrained_thermal_stress_Pa", "material_id"} <= set(mesh.point_data)
    with h5py.File(out / "particles.h5") as f:
        np.testing.assert_allclose(mesh.point_data["temperature_K"], f["particles/all/temperature/value"][-1])
    assert (out / "plots" / "midline_temperature.png").stat().st_size > 1000
    # a finished run is not overwritten without --force
    again = run_mdsph("simulate", cfg, "--out", out, "--quiet")
    assert again.returncode != 0 and "--force" in again.stderr
    assert run_mdsph("simulate", cfg, "--out", out, "--quiet", "--force").returncode == 0


BAD = [
    # (description, mutation of the scene dict or raw text, expected fragments)
    ("unknown key", lambda d: d["time"].update(ends=3), ["time.ends", "unknown key", "allowed keys here", "end"]),
    ("wrong type", lambda d: d["time"].update(end="long"), ["time.end", "'long'", "number"]),
    ("negative conductivity", lambda d: d["materials"]["plate"].update(conductivity=-1.0),
     ["materials.plate.conductivity", "-1.0", "greater than 0"]),
    ("h below dx", lambda d: d.update(resolution={"dx": 0.01, "h": 0.005}), ["resolution", "must exceed dx"]),
    ("bad laplacian", lambda d: d.update(numerics={"laplacian": "fancy"}),
     ["numerics.laplacian", "'fancy'", "'corrected' or 'paper'"]),
    ("unknown material", lambda d: d["bodies"][0].update(material="steel"), ["material 'steel'", "have: plate"]),
    ("region selects nothing", lambda d: d["temperature_boundaries"][0].update(
        region={"box": {"lower": [5.0, 5.0], "upper": [6.0, 6.0]}}),
     ["temperature_boundaries.0.region", "selects no particle"]),
    ("probe outside", lambda d: d["probes"][0].update(start=[3.0, 3.0], end=[4.0, 3.0]),
     ["probes.0", "meets no particle"]),
    ("overlapping bodies", lambda d: d["bodies"].append({**d["bodies"][0], "name": "second"}),
     ["bodies", "overlap"]),
    ("empty body", lambda d: d["bodies"][0].update(box={"lower": [0.0, 0.0], "upper": [2.0]}),
     ["bodies.0.box", "same number of coordinates"]),
    ("output after end", lambda d: d["time"].update(outputs=[900.0]), ["time", "after end"]),
    ("dt above limit", lambda d: d["time"].update(dt=100.0), ["time.dt", "stability limit", "force_dt"]),
    ("missing card", lambda d: d["materials"]["plate"].update(card="nope.json"),
     ["materials.plate.card", "not found"]),
]


@pytest.mark.parametrize("desc,mutate,fragments", BAD, ids=[b[0] for b in BAD])
def test_bad_scene_one_clear_message_nothing_written(plate_scene, tmp_path, desc, mutate, fragments):
    sc = small_plate(plate_scene)
    mutate(sc)
    cfg = write_yaml(tmp_path / "bad.yaml", sc)
    out = tmp_path / "out"
    r = run_mdsph("simulate", cfg, "--out", out)
    assert r.returncode != 0
    text = " ".join((r.stderr + r.stdout).split())
    assert "Traceback" not in text
    assert "bad.yaml" in text
    for frag in fragments:
        assert frag in text, (frag, text)
    assert not out.exists()


def test_malformed_yaml_and_bad_override(tmp_path):
    bad = tmp_path / "broken.yaml"
    bad.write_text("name: x\ntime: {end: 1\nbodies: [\n")
    r = run_mdsph("simulate", bad, "--out", tmp_path / "o")
    assert r.returncode != 0 and "malformed YAML" in r.stderr and "line" in r.stderr
    assert "Traceback" not in r.stderr
    r = run_mdsph("simulate", CONFIGS / "sph" / "rod1d_heat.yaml", "--out", tmp_path / "o",
                  "--set", "time.dt_fraction=2")
    assert r.returncode != 0 and "time.dt_fraction" in r.stderr and "less than or equal to 1" in r.stderr
    r = run_mdsph("simulate", CONFIGS / "sph" / "rod1d_heat.yaml", "--out", tmp_path / "o",
                  "--set", "bodies.3.material=x")
    assert r.returncode != 0 and "index" in r.stderr
    assert not (tmp_path / "o").exists()


def test_unwritable_output_dir(tmp_path):
    """An --out that cannot be created (its parent is a file; mode bits would not stop root)."""
    blocker = tmp_path / "afile"
    blocker.write_text("x")
    r = run_mdsph("simulate", CONFIGS / "sph" / "rod1d_heat.yaml", "--out", blocker / "out")
    assert r.returncode != 0 and "not writable" in r.stderr and "Traceback" not in r.stderr
