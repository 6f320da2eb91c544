"""Fault injection (issue 13): SIGINT, SIGTERM and SIGKILL at several points of a `simulate`
run -- mid-integration (polled on the checkpoint) and in the final writing phase (fired from a
``sitecustomize`` at the rename of ``particles.h5`` or ``summary.json``) -- then the same
command again: every final output must be *bitwise* identical to an uninterrupted run's, and
nothing temporary may be left behind.
"""
from __future__ import annotations

import hashlib
import json
import os
import signal
import subprocess
import time
from pathlib import Path

import h5py
import pytest

from conftest import CONFIGS, MDSPH, ROOT, load_yaml, read_summary, write_yaml

#: files of the machinery / with wall times and dates, compared separately
VOLATILE = {"summary.json", ".mdsph-manifest.json", ".mdsph.lock"}

KILLER = '''
import os, signal
_target = os.environ.get("MDSPH_KILL_ON_REPLACE")
if _target:
    _when = os.environ.get("MDSPH_KILL_WHEN", "before")
    _sig = getattr(signal, os.environ.get("MDSPH_KILL_SIGNAL", "SIGKILL"))
    _real = os.replace

    _parent = os.environ.get("MDSPH_KILL_PARENT_PREFIX", "")

    def _replace(src, dst, *a, **k):
        hit = os.path.basename(os.fspath(dst)) == _target and \
            os.path.basename(os.path.dirname(os.path.abspath(os.fspath(dst)))).startswith(_parent)
        if hit and _when == "before":
            os.kill(os.getpid(), _sig)
        out = _real(src, dst, *a, **k)
        if hit and _when == "after":
            os.kill(os.getpid(), _sig)
        return out

    os.replace = _replace

_in_file = os.environ.get("MDSPH_KILL_IN_FILE")
if _in_file:                    # SIGKILL at the K-th member written to a zip archive whose name starts so
    import zipfile
    _left = [int(os.environ["MDSPH_KILL_MEMBER"])]
    _open = zipfile.ZipFile.open

    def _zip_open(self, name, mode="r", *a, **k):
        if mode == "w" and os.path.basename(str(self.filename)).startswith(_in_file):
            _left[0] -= 1
            if _left[0] == 0:
                os.kill(os.getpid(), signal.SIGKILL)
        return _open(self, name, mode, *a, **k)

    zipfile.ZipFile.open = _zip_open
'''


def _scene() -> dict:
    sc = load_yaml(CONFIGS / "sph" / "plate2d_heat.yaml")
    sc["resolution"] = {"dx": 0.05, "h_over_dx": 1.8}
    sc["time"] = {**sc["time"], "end": 150.0, "outputs": [10.0, 100.0]}
    sc["checkpoint_interval_s"] = 0.0
    sc["numerics"] = {"chunk_steps": 10}
    sc["output_vtu"] = True
    return sc


def _tree(d: Path) -> dict:
    return {str(p.relative_to(d)): hashlib.sha256(p.read_bytes()).hexdigest()
            for p in sorted(d.rglob("*")) if p.is_file() and p.name not in VOLATILE}


def _stable_summary(d: Path) -> dict:
    s = read_summary(d)
    res = {k: v for k, v in s["results"].items()
           if not k.endswith("_s") or k in ("dt_s", "stability_limit_s", "paper_thermal_dt_formula_s")}
    res.pop("particle_steps_per_s", None)
    res.pop("resumed_from_s", None)
    return {"status": s["status"], "config": s["config"], "files": s["files"], "results": res}


def _cmd(cfg, out):
    return [str(MDSPH), "simulate", str(cfg), "--out", str(out), "--quiet"]


@pytest.fixture(scope="module")
def reference(tmp_path_factory):
    root = tmp_path_factory.mktemp("interrupts")
    cfg = write_yaml(root / "scene.yaml", _scene())
    ref = root / "ref"
    r = subprocess.run(_cmd(cfg, ref), capture_output=True, text=True, cwd=ROOT)
    assert r.returncode == 0, r.stderr
    return cfg, ref


def _checkpoint_time(out: Path):
    try:
        with h5py.File(out / "checkpoint.h5", "r") as f:
            return json.loads(f.attrs["meta"])["t"]
    except Exception:
        return None


def _interrupt_mid_run(cfg, out, sig, t_kill, timeout=120):
    proc = subprocess.Popen(_cmd(cfg, out), stdout=subprocess.PIPE, stderr=subprocess.PIPE, cwd=ROOT)
    t0 = time.time()
    try:
        while time.time() - t0 < timeout:
            if proc.poll() is not None:
                pytest.fail("run finished before it could be interrupted")
            t = _checkpoint_time(out)
            if t is not None and t >= t_kill:
                os.kill(proc.pid, sig)
                _, err = proc.communicate(timeout=60)
                return proc.returncode, err.decode()
            time.sleep(0.02)
        pytest.fail("no checkpoint appeared in time")
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()


def _run_with_killer(tmp_path, cfg, out, target, when, sig, **extra):
    inject = tmp_path / "inject"
    inject.mkdir(exist_ok=True)
    (inject / "sitecustomize.py").write_text(KILLER)
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(inject), os.environ.get("PYTHONPATH", "")]),
           "MDSPH_KILL_ON_REPLACE": target, "MDSPH_KILL_WHEN": when, "MDSPH_KILL_SIGNAL": sig, **extra}
    return subprocess.run(_cmd(cfg, out), capture_output=True, text=True, env=env, cwd=ROOT, timeout=300)


EXPECTED_RC = {"SIGINT": 130, "SIGTERM": 143, "SIGKILL": -signal.SIGKILL}


def _no_leftovers(out: Path):
    left = [p.name for p in out.rglob("*") if p.name.endswith((".tmp", ".partial")) or
            p.name in ("checkpoint.h5",) or p.name.startswith(".mdsph-staging")]
    assert left == [], left


@pytest.mark.parametrize("sig", ["SIGINT", "SIGTERM", "SIGKILL"])
def test_interrupt_mid_integration_then_same_command(reference, tmp_path, sig):
    cfg, ref = reference
    out = tmp_path / "run"
    rc, err = _interrupt_mid_run(cfg, out, getattr(signal, sig), t_kill=40.0)
    assert rc == EXPECTED_RC[sig], err
    assert "Traceback" not in err
    assert not (out / "summary.json").exists()
    assert (out / "checkpoint.h5").exists()
    r = subprocess.run(_cmd(cfg, out), capture_output=True, text=True, cwd=ROOT)
    assert r.returncode == 0, r.stderr
    assert read_summary(out)["results"]["resumed_from_s"] >= 40.0
    with h5py.File(out / "particles.h5") as f:   # every frame, not only those after the resume
        assert f["particles/all/temperature/time"][...].tolist() == [0.0, 10.0, 100.0, 150.0]
    assert _tree(out) == _tree(ref)
    assert _stable_summary(out) == _stable_summary(ref)
    _no_leftovers(out)


@pytest.mark.parametrize("target,when,sig", [
    ("particles.h5", "before", "SIGKILL"),     # trajectory complete, not yet published
    ("particles.h5", "after", "SIGTERM"),      # published, plots not written
    ("summary.json", "before", "SIGINT"),      # everything but the summary
    ("summary.json", "after", "SIGKILL"),      # summary written, checkpoint not yet removed
])
def test_interrupt_in_the_final_writing_phase(reference, tmp_path, target, when, sig):
    cfg, ref = reference
    out = tmp_path / "run"
    r = _run_with_killer(tmp_path, cfg, out, target, when, sig)
    assert r.returncode == EXPECTED_RC[sig], r.stderr
    assert "Traceback" not in r.stderr
    r = subprocess.run(_cmd(cfg, out), capture_output=True, text=True, cwd=ROOT)
    if target == "summary.json" and when == "after":
        # the run had completed: the same command refuses to overwrite it
        assert r.returncode == 2 and "holds a finished run" in r.stdout + r.stderr
    else:
        assert r.returncode == 0, r.stderr
    assert _tree(out) == _tree(ref)
    assert _stable_summary(out) == _stable_summary(ref)
    _no_leftovers(out)


def test_two_identical_runs_are_bitwise_identical(reference, tmp_path):
    cfg, ref = reference
    out = tmp_path / "again"
    r = subprocess.run(_cmd(cfg, out), capture_output=True, text=True, cwd=ROOT)
    assert r.returncode == 0, r.stderr
    assert _tree(out) == _tree(ref)
    assert read_summary(out)["results"]["stability_limit_s"] == read_summary(ref)["results"]["stability_limit_s"]


def test_tampered_checkpoint_is_detected(reference, tmp_path):
    cfg, _ = reference
    out = tmp_path / "run"
    rc, _ = _interrupt_mid_run(cfg, out, signal.SIGKILL, t_kill=40.0)
    with h5py.File(out / "checkpoint.h5", "a") as f:
        f["T"][0] = f["T"][0] + 1.0
    r = subprocess.run(_cmd(cfg, out), capture_output=True, text=True, cwd=ROOT)
    text = r.stdout + r.stderr
    assert r.returncode == 2 and "checkpoint.h5" in text and "modified" in text and "Traceback" not in text


def test_sigterm_mid_run_of_a_coupled_scene(tmp_path):
    """The coupled (TMC-SPH) driver shares the resume and publish path: SIGTERM, then the same
    command, gives the uninterrupted run's bytes."""
    sc = load_yaml(CONFIGS / "sph" / "plate2d_thermal_deformation.yaml")
    sc["resolution"] = {"dx": 0.02, "h_over_dx": 1.8}
    sc["time"] = {**sc["time"], "end": 1.0, "outputs": [0.25, 0.5]}
    sc["checkpoint_interval_s"] = 0.0
    sc["numerics"] = {**sc.get("numerics", {}), "chunk_steps": 5}
    sc["output_vtu"] = False
    sc["analysis"] = {**sc.get("analysis", {}), "field_snapshots": False}
    cfg = write_yaml(tmp_path / "coupled.yaml", sc)
    ref = tmp_path / "ref"
    r = subprocess.run(_cmd(cfg, ref), capture_output=True, text=True, cwd=ROOT)
    assert r.returncode == 0, r.stderr
    out = tmp_path / "run"
    rc, err = _interrupt_mid_run(cfg, out, signal.SIGTERM, t_kill=0.4)
    assert rc == 143, err
    r = subprocess.run(_cmd(cfg, out), capture_output=True, text=True, cwd=ROOT)
    assert r.returncode == 0, r.stderr
    assert read_summary(out)["results"]["resumed_from_s"] >= 0.4
    assert _tree(out) == _tree(ref)
    _no_leftovers(out)


@pytest.mark.parametrize("member,target,when", [
    (1, "none", "before"), (9, "none", "before"), (21, "none", "before"),   # inside the archive's write
    (0, "frame-000002.npz", "before"),   # written and fsynced, not renamed
    (0, "frame-000002.npz", "after"),    # in the journal, not yet counted by a checkpoint
])
def test_sigkill_while_a_frame_is_written_then_same_command(reference, tmp_path, member, target, when):
    """SIGKILL while the 100 s output frame goes into the journal (at the 1st, 9th or last of its 21
    arrays, or around its rename), with a checkpoint of two frames on disk: the resume
    neither trusts nor trips on the half-written frame (CI, 2026-12-22: the earlier
    in-place-appended trajectory gave "filter returned failure during read" here), and the
    outputs are the uninterrupted run's bytes."""
    cfg, ref = reference
    out = tmp_path / "run"
    r = _run_with_killer(tmp_path, cfg, out, target, when, "SIGKILL",
                         MDSPH_KILL_IN_FILE=".frame-000002.npz." if member else "", MDSPH_KILL_MEMBER=str(member))
    assert r.returncode == -signal.SIGKILL, r.stderr
    journal = out / ".particles.h5.partial"
    frames = sorted(p.name for p in journal.glob("frame-*.npz"))
    assert frames == ["frame-000000.npz", "frame-000001.npz"] + (["frame-000002.npz"] if when == "after" else [])
    assert any(p.name.endswith(".tmp") for p in journal.iterdir()) == (when == "before")
    with h5py.File(out / "checkpoint.h5", "r") as f:
        assert json.loads(f.attrs["meta"])["frames_written"] == 2
    r = subprocess.run(_cmd(cfg, out), capture_output=True, text=True, cwd=ROOT)
    assert r.returncode == 0, r.stderr
    assert read_summary(out)["results"]["resumed_from_s"] >= 10.0
    assert _tree(out) == _tree(ref)
    assert _stable_summary(out) == _stable_summary(ref)
    _no_leftovers(out)


def test_an_unreadable_committed_frame_starts_the_run_over(reference, tmp_path):
    """A committed frame the disk lost (power cut before the page cache reached it: here, cut
    to half its bytes) is found at the resume, which starts over with a message instead of
    crashing or trusting it; the result is still the uninterrupted run's."""
    cfg, ref = reference
    out = tmp_path / "run"
    rc, err = _interrupt_mid_run(cfg, out, signal.SIGKILL, t_kill=40.0)
    assert rc == -signal.SIGKILL, err
    frame = out / ".particles.h5.partial" / "frame-000001.npz"
    frame.write_bytes(frame.read_bytes()[: frame.stat().st_size // 2])
    r = subprocess.run([*_cmd(cfg, out)[:-1]], capture_output=True, text=True, cwd=ROOT)
    assert r.returncode == 0, r.stderr
    assert "cannot resume" in r.stdout + r.stderr and "frame-000001.npz" in r.stdout + r.stderr
    assert read_summary(out)["results"]["resumed_from_s"] is None
    assert _tree(out) == _tree(ref)
    _no_leftovers(out)


def test_sigkill_in_the_middle_of_a_force_swap_is_finished_by_the_next_run(reference, tmp_path):
    """`--force` over a finished run stages the new run, then swaps it in by renames. SIGKILL
    after the old summary and before the new files went in (at the move of the old
    particles.h5 to the trash) left neither run (the audit, 2026-12-23: the next run deleted
    both the trash and the staged run). Now the swap is recorded first and the next command
    finishes it: the directory holds the new finished run, bytes equal to a fresh run with the
    same settings, and the same command without --force says so."""
    import shutil

    cfg, ref = reference
    out = tmp_path / "run"
    shutil.copytree(ref, out)
    new = ["--set", "time.dt_fraction=0.45"]
    inject = tmp_path / "inject"
    inject.mkdir()
    (inject / "sitecustomize.py").write_text(KILLER)
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(inject), os.environ.get("PYTHONPATH", "")]),
           "MDSPH_KILL_ON_REPLACE": "particles.h5", "MDSPH_KILL_WHEN": "before", "MDSPH_KILL_SIGNAL": "SIGKILL",
           "MDSPH_KILL_PARENT_PREFIX": ".mdsph-old-"}
    r = subprocess.run([*_cmd(cfg, out), "--force", *new], capture_output=True, text=True, env=env, cwd=ROOT,
                       timeout=300)
    assert r.returncode == -signal.SIGKILL, r.stderr
    assert (out / ".mdsph-swap.json").exists() and not (out / "summary.json").exists()
    fresh = tmp_path / "fresh"
    r = subprocess.run([*_cmd(cfg, fresh), *new], capture_output=True, text=True, cwd=ROOT)
    assert r.returncode == 0, r.stderr
    r = subprocess.run([*_cmd(cfg, out), *new], capture_output=True, text=True, cwd=ROOT)
    assert r.returncode == 2 and "holds a finished run" in r.stdout + r.stderr, r.stdout + r.stderr
    assert _tree(out) == _tree(fresh)
    assert _stable_summary(out) == _stable_summary(fresh)
    assert not [p.name for p in out.iterdir() if p.name.startswith((".mdsph-old-", ".mdsph-staging", ".mdsph-swap"))]
    _no_leftovers(out)
