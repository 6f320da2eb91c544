"""Issue 13 guarantees that need more than one command: the output-directory lock (also with
HDF5_USE_FILE_LOCKING=FALSE), --force replacing only what the stage wrote, a file-size limit
(EFBIG) keeping the previous run, stale temporary files cleaned, the runaway-temperature watch
with a heat source, and the MD thermo check."""
from __future__ import annotations

import hashlib
import json
import os
import resource
import subprocess
import time
from pathlib import Path

import pytest

from conftest import CONFIGS, MDSPH, ROOT, load_yaml, read_summary, run_mdsph, write_yaml


def _plate(tmp_path, **time_over) -> Path:
    sc = load_yaml(CONFIGS / "sph" / "plate2d_heat.yaml")
    sc["resolution"] = {"dx": 0.05, "h_over_dx": 1.8}
    sc["time"] = {**sc["time"], "end": 20.0, "outputs": [10.0], **time_over}
    sc["output_vtu"] = True
    return write_yaml(tmp_path / "plate.yaml", sc)


def _tree(d: Path) -> dict:
    return {str(p.relative_to(d)): hashlib.sha256(p.read_bytes()).hexdigest()
            for p in sorted(d.rglob("*")) if p.is_file()}


@pytest.fixture
def finished(tmp_path):
    cfg = _plate(tmp_path)
    out = tmp_path / "run"
    r = run_mdsph("simulate", cfg, "--out", out, "--quiet", cwd=ROOT)
    assert r.returncode == 0, r.stderr
    return cfg, out


def test_force_replaces_only_what_the_stage_wrote(finished, tmp_path):
    cfg, out = finished
    (out / "my_notes.txt").write_text("user's own file")
    (out / "vtu" / "my_mesh.vtu").write_text("user's own file in a stage folder")
    (out / "mine").mkdir()
    (out / "mine" / "data.csv").write_text("1,2,3")
    r = run_mdsph("simulate", cfg, "--out", out, "--quiet", "--force", "--set", "time.outputs=[5.0]", cwd=ROOT)
    assert r.returncode == 0, r.stderr
    assert (out / "my_notes.txt").read_text() == "user's own file"
    assert (out / "vtu" / "my_mesh.vtu").read_text() == "user's own file in a stage folder"
    assert (out / "mine" / "data.csv").read_text() == "1,2,3"
    # the new run is whole (its own three frames)
    assert sorted(p.name for p in (out / "vtu").iterdir() if p.name != "my_mesh.vtu") == \
        ["plate2d_heat_0000.vtu", "plate2d_heat_0001.vtu", "plate2d_heat_0002.vtu"]
    assert read_summary(out)["config"]["time"]["outputs"] == [5.0]
    manifest = json.loads((out / ".mdsph-manifest.json").read_text())
    assert "my_notes.txt" in manifest["foreign"] and "my_notes.txt" not in manifest["written"]
    assert "particles.h5" in manifest["written"] and "summary.json" in manifest["written"]
    assert not [p for p in out.iterdir() if p.name.startswith((".mdsph-staging", ".mdsph-old"))]
    assert not list(tmp_path.glob(".run.*")), "staging must stay inside --out"


def test_second_run_into_a_locked_directory_is_refused(tmp_path):
    """Without HDF5 file locking (as on many clusters) the flock still keeps the second run out."""
    cfg = _plate(tmp_path, end=400.0, outputs=[100.0, 200.0])
    out = tmp_path / "shared"
    env = {**os.environ, "HDF5_USE_FILE_LOCKING": "FALSE"}
    first = subprocess.Popen([str(MDSPH), "simulate", str(cfg), "--out", str(out), "--quiet"], env=env,
                             stdout=subprocess.PIPE, stderr=subprocess.PIPE, cwd=ROOT)
    try:
        t0 = time.time()
        while not (out / ".mdsph.lock").exists() or (out / ".mdsph.lock").stat().st_size == 0:
            assert first.poll() is None and time.time() - t0 < 60, "first run did not start"
            time.sleep(0.02)
        t1 = time.monotonic()
        r = subprocess.run([str(MDSPH), "simulate", str(cfg), "--out", str(out), "--quiet"], env=env,
                           capture_output=True, text=True, cwd=ROOT)
        assert time.monotonic() - t1 < 30
        assert r.returncode == 6, r.stdout + r.stderr
        assert "another mdsph run" in r.stdout + r.stderr and "Traceback" not in r.stdout + r.stderr
    finally:
        _, err = first.communicate(timeout=300)
    assert first.returncode == 0, err.decode()
    assert read_summary(out)["status"] == "complete"
    r = run_mdsph("simulate", cfg, "--out", out, "--quiet", "--force", cwd=ROOT)   # the lock was released
    assert r.returncode == 0, r.stderr


def _limit_fsize(nbytes):
    def pre():
        resource.setrlimit(resource.RLIMIT_FSIZE, (nbytes, nbytes))
    return pre


@pytest.mark.parametrize("limit", [20_000, 200_000], ids=["refused-up-front", "refused-at-a-frame-write"])
def test_file_size_limit_keeps_the_previous_run(finished, limit):
    """20 kB: below the estimated trajectory, refused before anything is written; 200 kB: above
    the up-front estimate but below the real particles.h5 (~350 kB): the trajectory writer's
    room check (mdsph.safeio.ensure_room) stops it before HDF5 would hit EFBIG."""
    cfg, out = finished
    before = _tree(out)
    r = subprocess.run([str(MDSPH), "simulate", str(cfg), "--out", str(out), "--quiet", "--force",
                        "--set", "time.dt_fraction=0.25"], capture_output=True, text=True, cwd=ROOT,
                       preexec_fn=_limit_fsize(limit), timeout=300)
    text = r.stdout + r.stderr
    assert r.returncode == 4, text
    assert "file-size limit" in text and "Traceback" not in text and text.count("error:") == 1
    after = _tree(out)
    after.pop(".mdsph.lock", None), before.pop(".mdsph.lock", None)
    assert after == before, "the finished run was changed"
    assert not [p for p in out.rglob("*") if p.name.endswith(".tmp") or p.name.startswith(".mdsph-staging")]
    r = run_mdsph("simulate", cfg, "--out", out, "--quiet", "--force", cwd=ROOT)   # and it recovers
    assert r.returncode == 0, r.stderr


@pytest.mark.parametrize("limit", [20_000, 200_000], ids=["refused-up-front", "refused-at-a-frame-write"])
def test_file_size_limit_on_a_fresh_run_is_a_message(tmp_path, limit):
    cfg = _plate(tmp_path)
    out = tmp_path / "fresh"
    r = subprocess.run([str(MDSPH), "simulate", str(cfg), "--out", str(out), "--quiet"], capture_output=True,
                       text=True, cwd=ROOT, preexec_fn=_limit_fsize(limit), timeout=300)
    text = r.stdout + r.stderr
    assert r.returncode == 4 and "file-size limit" in text and "Traceback" not in text, text
    assert not (out / "summary.json").exists()


def test_stale_temporary_files_are_removed(finished, tmp_path):
    cfg, out = finished
    stale = [out / ".summary.json.ab12cd34.tmp", out / "vtu" / ".plate2d_heat_0001.vtu.zz99yy88.tmp",
             out / ".checkpoint.h5.q1w2e3r4.tmp"]
    for p in stale:
        p.write_text("left by a killed run")
    keep = out / "notes.tmp"            # a user's file that merely ends in .tmp
    keep.write_text("mine")
    r = run_mdsph("simulate", cfg, "--out", out, "--quiet", "--force", cwd=ROOT)
    assert r.returncode == 0, r.stderr
    assert not [p for p in stale if p.exists()]
    assert keep.read_text() == "mine"
    assert not [p.name for p in out.rglob("*") if p.name.startswith(".") and p.name.endswith(".tmp")]


def test_runaway_temperature_with_a_heat_source_is_unstable(tmp_path):
    """dt 1.01x the stability limit with a heat source: |T| grows without bound; the band
    (initial/held range widened by the source's heating rate) stops it, exit 3."""
    sc = load_yaml(CONFIGS / "sph" / "plate2d_heat.yaml")
    sc["resolution"] = {"dx": 0.05, "h_over_dx": 1.8}
    sc["time"] = {**sc["time"], "end": 4000.0, "outputs": [1000.0]}
    sc["output_vtu"] = False
    sc["heat_sources"] = [{"name": "s", "position": [1.0, 0.25], "power": 1000.0}]
    cfg = write_yaml(tmp_path / "src.yaml", sc)
    ok = tmp_path / "ok"
    r = run_mdsph("simulate", cfg, "--out", ok, "--quiet", "--set", "time.end=20", "--set", "time.outputs=[]",
                  cwd=ROOT)
    assert r.returncode == 0, r.stderr
    limit = read_summary(ok)["results"]["stability_limit_s"]
    bad = tmp_path / "bad"
    r = run_mdsph("simulate", cfg, "--out", bad, "--quiet", "--set", f"time.dt={limit * 1.01!r}",
                  "--set", "time.force_dt=true", cwd=ROOT)
    text = r.stdout + r.stderr
    assert r.returncode == 3, text
    assert "unstable at step" in text and "left the physical range" in text
    s = read_summary(bad)
    assert s["status"] == "unstable"


def test_md_thermo_check():
    from mdprops.thermo_check import check_temperature
    from mdsph.errors import InstabilityError

    assert check_temperature([290.0, 305.0, 300.0, 298.0], 300.0, "x") == pytest.approx(299.0)
    with pytest.raises(InstabilityError, match="off the requested"):
        check_temperature([300.0, 3e4, 5e4, 6e4], 300.0, "run.log")
    with pytest.raises(InstabilityError, match="nan"):
        check_temperature([300.0, float("nan")], 300.0, "run.log")
    assert check_temperature([287.0] * 6, 500.0, "smoke", smoke=True) == 287.0     # a 100-step smoke run
    with pytest.raises(InstabilityError, match="off the requested"):
        check_temperature([1e9] * 6, 500.0, "smoke", smoke=True)
    with pytest.raises(InstabilityError, match="no thermo"):
        check_temperature([], 300.0, "run.log")
    # a ramp 600 -> 300 K followed with a thermostat lag of ~10 K: compared with the ramp over the
    # same rows (the end point, 300 K, would wrongly fail it: measured on the ReaxFF cooling segment)
    import numpy as np

    ramp = np.linspace(600.0, 300.0, 100)
    assert check_temperature(ramp + 10.0, ramp, "cool") == pytest.approx(ramp[-50:].mean() + 10.0)
    with pytest.raises(InstabilityError):
        check_temperature(ramp + 10.0, 300.0, "cool")
    with pytest.raises(InstabilityError):      # a ramp that never cooled
        check_temperature(np.full(100, 600.0), ramp, "cool")


def test_identical_configs_give_identical_stability_limits():
    from mdsph.config import load_config
    from sphsolver.particles import build_particles
    from sphsolver.scene import Scene
    from sphsolver.thermal import build_thermal_operator

    path = CONFIGS / "sph" / "plate2d_heat.yaml"
    scene, _ = load_config(path, Scene, ["resolution={dx: 0.05, h_over_dx: 1.8}"])
    limits = set()
    for _ in range(3):
        ps = build_particles(scene, str(path))
        limits.add(build_thermal_operator(ps, [], "corrected").stability_limit())
    assert len(limits) == 1 and next(iter(limits))[1] == "eigenvalue"


FAKE_DISK = '''
import os
_free = os.environ.get("MDSPH_FAKE_FREE_BYTES")
if _free:
    _real = os.statvfs

    class _R:
        def __init__(self, r):
            self._r = r
            self.f_frsize = 1
            self.f_bavail = int(_free)

        def __getattr__(self, k):
            return getattr(self._r, k)

    os.statvfs = lambda p: _R(_real(p))
'''


def test_full_disk_keeps_the_previous_run(finished, tmp_path):
    """A disk with 100 kB free (os.statvfs faked by a sitecustomize): refused with one message,
    exit 4, before anything is written; the finished run is unchanged."""
    cfg, out = finished
    inject = tmp_path / "inject"
    inject.mkdir()
    (inject / "sitecustomize.py").write_text(FAKE_DISK)
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(inject), os.environ.get("PYTHONPATH", "")]),
           "MDSPH_FAKE_FREE_BYTES": "100000"}
    before = _tree(out)
    r = subprocess.run([str(MDSPH), "simulate", str(cfg), "--out", str(out), "--quiet", "--force"],
                       capture_output=True, text=True, cwd=ROOT, env=env, timeout=300)
    text = r.stdout + r.stderr
    assert r.returncode == 4, text
    assert "free on the disk" in text and "Traceback" not in text and text.count("error:") == 1
    after = _tree(out)
    after.pop(".mdsph.lock", None), before.pop(".mdsph.lock", None)
    assert after == before


def test_a_forked_child_does_not_keep_the_output_lock(tmp_path):
    """A process forked during a run (the plot worker, a process pool) must not hold the output
    directory's lock once the run is gone: found as 'another mdsph run is writing' right after a
    killed run, while its plot worker was still importing matplotlib."""
    import os
    import time

    from mdsph.errors import LockedError
    from mdsph.safeio import OutDirLock

    lock = OutDirLock(tmp_path).acquire()
    r, w = os.pipe()
    pid = os.fork()
    if pid == 0:                      # the child outlives the lock holder for a while
        os.close(r)
        os.write(w, b"x")
        time.sleep(3)
        os._exit(0)
    os.close(w)
    os.read(r, 1)
    os.close(r)
    try:
        with pytest.raises(LockedError):          # still held by this process
            OutDirLock(tmp_path).acquire()
        os.close(lock.fd)                          # the run dies (SIGKILL: no unlock, fds closed) ...
        lock.fd = None
        OutDirLock(tmp_path).acquire().release()   # ... and the child's copy does not hold it
    finally:
        os.waitpid(pid, 0)
