"""Kill a running `simulate` with SIGKILL, re-run the same command, and compare with an
uninterrupted run: every stored field must agree to 1e-12 relative (the issue's bar; the
integrators are deterministic and the checkpoint holds their whole state, so in practice
the files are bitwise equal)."""
import json
import os
import signal
import subprocess
import time

import h5py
import numpy as np
import pytest

from conftest import CONFIGS, MDSPH, load_yaml, read_summary, write_yaml


def _checkpoint_time(out):
    p = out / "checkpoint.h5"
    try:
        with h5py.File(p, "r") as f:
            return json.loads(f.attrs["meta"])["t"]
    except Exception:
        return None


def _kill_when(cfg, out, t_kill, timeout=120):
    proc = subprocess.Popen([str(MDSPH), "simulate", str(cfg), "--out", str(out), "--quiet"],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    t0 = time.time()
    try:
        while time.time() - t0 < timeout:
            if proc.poll() is not None:
                pytest.fail(f"run finished before it could be killed: {proc.stderr.read().decode()[-500:]}")
            t = _checkpoint_time(out)
            if t is not None and t >= t_kill:
                os.kill(proc.pid, signal.SIGKILL)
                proc.wait()
                return t
            time.sleep(0.05)
        pytest.fail("no checkpoint appeared in time")
    finally:
        if proc.poll() is None:
            proc.kill()


def _compare(a, b):
    with h5py.File(a / "particles.h5") as fa, h5py.File(b / "particles.h5") as fb:
        names = []
        fa["particles/all"].visit(lambda n: names.append(n) if n.endswith("/value") else None)
        assert names
        for n in names:
            va, vb = fa["particles/all"][n][...], fb["particles/all"][n][...]
            assert va.shape == vb.shape, n
            scale = max(float(np.max(np.abs(va))), 1e-300)
            assert np.max(np.abs(va.astype(float) - vb.astype(float))) <= 1e-12 * scale, n


def _resume_roundtrip(tmp_path, scene, t_kill):
    cfg = write_yaml(tmp_path / "scene.yaml", scene)
    ref = tmp_path / "ref"
    r = subprocess.run([str(MDSPH), "simulate", str(cfg), "--out", str(ref), "--quiet"], capture_output=True,
                       text=True)
    assert r.returncode == 0, r.stderr
    out = tmp_path / "killed"
    t_ck = _kill_when(cfg, out, t_kill)
    assert not (out / "summary.json").exists()          # the killed run left no summary
    r = subprocess.run([str(MDSPH), "simulate", str(cfg), "--out", str(out), "--quiet"], capture_output=True,
                       text=True)
    assert r.returncode == 0, r.stderr
    s = read_summary(out)
    # a later checkpoint may land between reading t_ck and the kill taking effect
    assert s["results"]["resumed_from_s"] >= t_ck * (1 - 1e-12)
    assert s["results"]["resumed_from_s"] < scene["time"]["end"]
    assert not (out / "checkpoint.h5").exists()
    _compare(ref, out)
    assert s["results"]["steps"] == read_summary(ref)["results"]["steps"]


def test_kill_and_resume_thermal_explicit(tmp_path):
    sc = load_yaml(CONFIGS / "sph" / "plate2d_heat.yaml")
    sc["time"] = {**sc["time"], "end": 150.0, "outputs": [10.0, 100.0]}
    sc["checkpoint_interval_s"] = 0.0
    sc["numerics"] = {"chunk_steps": 10}
    sc["output_vtu"] = True
    _resume_roundtrip(tmp_path, sc, t_kill=40.0)


def test_kill_and_resume_thermal_with_surface_heat_and_tables(tmp_path):
    """Surface heat and a ramped hold are functions of time: a resumed run must pick them up at
    the checkpoint's time (and carry the ledger's surface term) to stay bitwise equal."""
    sc = load_yaml(CONFIGS / "sph" / "plate2d_heat.yaml")
    sc["time"] = {**sc["time"], "end": 150.0, "outputs": [10.0, 100.0]}
    sc["temperature_boundaries"][0]["temperature"] = [[0.0, 273.0], [150.0, 400.0]]
    sc["surface_heat"] = [
        {"name": "gas", "kind": "convection", "region": {"body": "plate", "side": "ymax"},
         "heat_transfer_coefficient": [[0.0, 10.0], [100.0, 200.0]], "ambient_temperature": 500.0},
        {"name": "sky", "kind": "radiation", "region": {"body": "plate", "side": "ymin"},
         "emissivity": 0.8, "ambient_temperature": 250.0}]
    sc["checkpoint_interval_s"] = 0.0
    sc["numerics"] = {"chunk_steps": 10}
    sc["output_vtu"] = False
    _resume_roundtrip(tmp_path, sc, t_kill=40.0)


def test_kill_and_resume_coupled(tmp_path):
    sc = load_yaml(CONFIGS / "sph" / "plate2d_thermal_deformation.yaml")
    sc["resolution"] = {"dx": 0.02, "h_over_dx": 1.8}
    sc["time"] = {**sc["time"], "end": 1.0, "outputs": [0.25, 0.5]}
    sc["checkpoint_interval_s"] = 0.0
    sc["numerics"] = {**sc.get("numerics", {}), "chunk_steps": 5}
    sc["output_vtu"] = False
    _resume_roundtrip(tmp_path, sc, t_kill=0.4)


def test_checkpoint_of_another_config_is_refused(tmp_path):
    sc = load_yaml(CONFIGS / "sph" / "plate2d_heat.yaml")
    sc["time"] = {**sc["time"], "end": 150.0, "outputs": [10.0]}
    sc["checkpoint_interval_s"] = 0.0
    sc["numerics"] = {"chunk_steps": 10}
    sc["output_vtu"] = False
    cfg = write_yaml(tmp_path / "scene.yaml", sc)
    out = tmp_path / "o"
    _kill_when(cfg, out, 20.0)
    r = subprocess.run([str(MDSPH), "simulate", str(cfg), "--out", str(out), "--set", "time.dt_fraction=0.4"],
                       capture_output=True, text=True)
    assert r.returncode != 0 and "different scene config" in r.stderr and "Traceback" not in r.stderr
    r = subprocess.run([str(MDSPH), "simulate", str(cfg), "--out", str(out), "--quiet", "--force",
                        "--set", "time.end=20"], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr


def test_kill_and_resume_coupled_inside_a_continuous_heat_step(tmp_path):
    """numerics.heat_coupling continuous: a heat step's frozen rate and boundary power live in
    the checkpoint, so a run killed between heat-step ends (heat step ~0.75 s here, killed after
    0.3 s) resumes bitwise equal to an uninterrupted one."""
    sc = load_yaml(CONFIGS / "sph" / "aluminium_plate.yaml")
    for m in sc["materials"].values():               # the card paths are relative to configs/sph
        m["card"] = str((CONFIGS / "sph" / m["card"]).resolve())
    sc["resolution"] = {"dx": 0.02, "h_over_dx": 1.8}
    sc["time"] = {**sc["time"], "end": 2.0, "outputs": [1.0], "mechanics": "dynamic"}
    sc["checkpoint_interval_s"] = 0.0
    sc["numerics"] = {**sc.get("numerics", {}), "chunk_steps": 5, "heat_coupling": "continuous"}
    sc["output_vtu"] = False
    sc["analysis"] = {"plot_probes": [], "field_snapshots": False}
    sc["materials"]["aluminium"]["card"] = str(CONFIGS / "materials" / "aluminium.json")
    _resume_roundtrip(tmp_path, sc, t_kill=0.3)


def test_kill_and_resume_quasi_static(tmp_path):
    """The quasi-static driver (the insulation plates' mechanics) checkpoints after every
    macro-step and every output: killed inside an output interval and re-run, it continues from
    the checkpoint (the relaxation's own state with it: pseudo-step, neighbour build positions,
    predictor increment, the interval's heat-step plan) and every field is bitwise equal to the
    uninterrupted run's, with the same number of relaxation steps. One thread: the relaxation's
    kinetic-energy sum is a parallel reduction, whose order depends on the thread count."""
    sc = load_yaml(CONFIGS / "sph" / "aluminium_plate.yaml")
    for m in sc["materials"].values():               # the card paths are relative to configs/sph
        m["card"] = str((CONFIGS / "sph" / m["card"]).resolve())
    sc["resolution"] = {"dx": 0.02, "h_over_dx": 1.8}
    sc["time"] = {**sc["time"], "end": 50.0, "outputs": [2.0, 50.0], "mechanics": "quasi_static"}
    sc["checkpoint_interval_s"] = 0.0
    # a tight tolerance: ~0.1 s of relaxation per macro-step, so the kill lands well before
    # the last checkpoint (with the default the rest of the run took < 0.3 s and could finish first)
    sc["numerics"] = {**sc.get("numerics", {}), "threads": 1, "quasi_static": {"residual_tolerance": 1e-5}}
    sc["output_vtu"] = False
    sc["analysis"] = {"plot_probes": [], "plot_fields": [], "field_snapshots": False}
    _resume_roundtrip(tmp_path, sc, t_kill=2.5)
    s = read_summary(tmp_path / "killed")
    assert s["results"]["mechanics"] == "quasi_static"
    assert 2.0 < s["results"]["resumed_from_s"] < 50.0          # inside the second output interval
    ref = read_summary(tmp_path / "ref")["results"]["quasi_static"]
    got = s["results"]["quasi_static"]
    assert got["relaxation_steps"] == ref["relaxation_steps"] and got["macro_steps"] == ref["macro_steps"]
