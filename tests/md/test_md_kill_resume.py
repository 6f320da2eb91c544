"""Kill a running MD stage with SIGKILL (the CLI process and its LAMMPS worker), re-run the
same command, and compare with an uninterrupted run (issue: Trust).

The bar (issue text): the resumed run continues from the restart step with the same thermo
at that step. LAMMPS restart files hold positions, velocities, the box and the Nose-Hoover
thermostat state in binary, so the thermo row printed at the restart step is recomputed from
the same state: temperature, pressure, energies and volume must agree with the
uninterrupted run's row to the printed digits (relative 1e-7; LAMMPS prints 8 significant
digits). Later steps are not compared: the restart re-bins the neighbour lists, which changes
the order of force sums at round-off, and MD is chaotic.
"""
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import h5py
import numpy as np
import pytest

from mdprops.engine import read_thermo

from .conftest import CONFIGS

MDSPH = Path(sys.executable).parent / "mdsph"
CFG = CONFIGS / "lj" / "liquid_equilibrate.yaml"
SETS = ["--set", "run.restart_every=400", "--set", "segments.0.steps=4000"]


def _cmd(out):
    return [str(MDSPH), "equilibrate", str(CFG), "--out", str(out), "--quiet", *SETS]


def _env():
    env = dict(os.environ, OMP_NUM_THREADS="1", OMP_WAIT_POLICY="passive")
    return env


def _kill_after_checkpoint(out, timeout=300):
    """Start the stage in its own process group; SIGKILL the group once a checkpoint exists."""
    proc = subprocess.Popen(_cmd(out), stdout=subprocess.PIPE, stderr=subprocess.PIPE, env=_env(),
                            start_new_session=True)
    t0 = time.time()
    try:
        while time.time() - t0 < timeout:
            if proc.poll() is not None:
                pytest.fail(f"stage finished before it could be killed: {proc.stderr.read().decode()[-800:]}")
            ck = list((out / "work" / "ckpt").glob("seg0.*.restart")) if (out / "work" / "ckpt").exists() else []
            if ck:
                time.sleep(0.3)          # let LAMMPS finish writing it and run on a little
                os.killpg(proc.pid, signal.SIGKILL)
                proc.wait()
                return
            time.sleep(0.02)
        pytest.fail("no checkpoint appeared in time")
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait()


def test_md_stage_killed_with_sigkill_resumes_from_its_restart(tmp_path):
    ref, killed = tmp_path / "ref", tmp_path / "killed"
    subprocess.run(_cmd(ref), check=True, env=_env(), capture_output=True)

    _kill_after_checkpoint(killed)
    assert not (killed / "summary.json").exists()           # no finished artefact after the kill
    assert not (killed / "work" / "seg0.info").exists()     # the segment was not done
    subprocess.run(_cmd(killed), check=True, env=_env(), capture_output=True)

    work = killed / "work"
    resumed_log = work / "seg0.p1.log"
    text = resumed_log.read_text()
    start = [ln.split()[1] for ln in text.splitlines() if ln.startswith("read_restart")]
    assert len(start) == 1 and start[0].startswith("ckpt/seg0.")
    s_restart = int(start[0].split(".")[1])
    assert 0 < s_restart < 4000

    first = read_thermo(resumed_log)
    assert int(first["Step"][0]) == s_restart                # continues from the restart step
    full = read_thermo(ref / "work" / "seg0.p0.log")
    k = int(np.flatnonzero(full["Step"] == s_restart)[0])
    compared = [c for c in ("Temp", "Press", "PotEng", "E_pair", "TotEng", "Volume", "Density")
                if c in first and c in full]
    assert {"Temp", "Press", "Volume"} <= set(compared)
    for c in compared:
        a, b = float(first[c][0]), float(full[c][k])
        assert a == pytest.approx(b, rel=1e-7, abs=1e-9), (c, a, b)

    # the finished artefact: the trace has every thermo step once, like the uninterrupted run's
    with h5py.File(killed / "data.h5") as fk, h5py.File(ref / "data.h5") as fr:
        assert fk["/trace/step"][:].tolist() == fr["/trace/step"][:].tolist() == list(range(0, 4001, 100))
        # up to the restart step the two traces are the same run
        sel = fr["/trace/step"][:] <= s_restart
        np.testing.assert_allclose(fk["/trace/temperature"][:][sel], fr["/trace/temperature"][:][sel], rtol=1e-7)
