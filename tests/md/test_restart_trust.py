"""A SIGKILL at any instant of an MD stage (issue: Trust; found by an audit of the writers,
2026-12-23): LAMMPS writes its restart files, logs, info and profile files in place, so a kill
can leave a truncated file with the name of a good one. These cases build the files a kill
leaves (no LAMMPS needed) and check that the resume takes only what is whole:

- a checkpoint counts only when something written after it proves it whole
  (:func:`mdprops.chain.resume_point`); a suspect one is deleted and the run goes back one
  checkpoint, never to the start when a good one exists;
- a part killed before its first thermo row (or before its log existed) contributes nothing,
  and a running total (``f_mp``) still continues;
- a thermo row cut mid-number is not a row; a cut ``fix ave/chunk`` block is not a block;
  an info file cut by a kill is not a marker;
- a LAMMPS child dies with an mdsph killed by SIGKILL (PR_SET_PDEATHSIG).
"""
from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from mdprops.chain import VERIFIED, chained_thermo, resume_point
from mdprops.engine import complete_step_range, read_thermo, unterminated_run


def _log(path: Path, rows, loop=True, cut: str | None = None):
    """A minimal LAMMPS log: one run with Step, Temp, f_mp columns; ``cut``: a last row cut."""
    text = "LAMMPS (22 Jul 2025)\n   Step          Temp          f_mp     \n"
    text += "".join(f"  {s:8d}   {t:12.6f}   {m:12.6f}\n" for s, t, m in rows)
    if cut is not None:
        text += cut
    elif loop:
        text += "Loop time of 1.0 on 1 procs for 10 steps with 10 atoms\n"
    path.write_text(text)


def _ckpts(d: Path, steps, name="run"):
    (d / "ckpt").mkdir(exist_ok=True)
    out = []
    for s in steps:
        p = d / "ckpt" / f"{name}.{s}.restart"
        p.write_bytes(b"LammpS RestartT" + bytes(64))
        out.append((s, p))
    return out


def _verified(d: Path) -> list[str]:
    p = d / "ckpt" / VERIFIED
    return json.loads(p.read_text()) if p.exists() else []


def test_a_checkpoint_cut_while_written_is_not_resumed_from(tmp_path):
    """Killed while LAMMPS wrote the periodic restart at 3000 (it writes a step's restart
    before that step's thermo row, so the log ends at 2900): 3000 is deleted, the resume
    goes from 2000, and 1000/2000 are recorded as whole."""
    found = _ckpts(tmp_path, [1000, 2000, 3000])
    _log(tmp_path / "run.p0.log", [(s, 1.0, 0.0) for s in range(0, 3000, 100)], loop=False)
    got = resume_point(tmp_path / "ckpt", found, last_log=tmp_path / "run.p0.log", last_start=0)
    assert got == found[1]
    assert not found[2][1].exists() and found[1][1].exists()
    assert _verified(tmp_path) == ["run.1000.restart", "run.2000.restart"]


def test_the_row_after_a_checkpoint_proves_it(tmp_path):
    found = _ckpts(tmp_path, [1000, 2000, 3000])
    _log(tmp_path / "run.p0.log", [(s, 1.0, 0.0) for s in range(0, 3200, 100)], loop=False)
    assert resume_point(tmp_path / "ckpt", found, last_log=tmp_path / "run.p0.log", last_start=0) == found[2]


def test_the_final_restart_of_a_budget_stop(tmp_path):
    """A part stopped by its wall budget at 3500 prints its last row, then writes the restart,
    then the step record: with the record the restart is whole; without it (killed while
    writing) it is not, and the resume goes back to the periodic 3000."""
    found = _ckpts(tmp_path, [3000, 3500])
    _log(tmp_path / "run.p0.log", [(s, 1.0, 0.0) for s in range(0, 3600, 100)])
    (tmp_path / "run.step").write_text("step 3500\n")
    assert resume_point(tmp_path / "ckpt", list(found), last_log=tmp_path / "run.p0.log", last_start=0,
                        step_record=tmp_path / "run.step") == found[1]
    (tmp_path / "ckpt" / VERIFIED).unlink()
    (tmp_path / "run.step").write_text("step 35")            # cut: not a record
    assert resume_point(tmp_path / "ckpt", found, last_log=tmp_path / "run.p0.log", last_start=0,
                        step_record=tmp_path / "run.step") == found[0]
    assert not found[1][1].exists()


def test_a_part_killed_before_its_first_row_keeps_its_start(tmp_path):
    """The part resumed from 3500 (verified when the part before it exited) was killed while
    LAMMPS read the restart: its log has no row (or does not exist). 3500 stays the resume
    point: never back to step 0 (the audit's F2 window: seconds per part)."""
    found = _ckpts(tmp_path, [3500])
    (tmp_path / "ckpt" / VERIFIED).write_text(json.dumps(["run.3500.restart"]))
    for log in (None, "header"):
        if log:
            (tmp_path / "run.p1.log").write_text("LAMMPS (22 Jul 2025)\n")
        assert resume_point(tmp_path / "ckpt", found, last_log=tmp_path / "run.p1.log", last_start=3500) == found[0]


def test_a_checkpoint_read_by_the_last_part_is_whole_without_a_record(tmp_path):
    """A work directory from before ckpt/verified.json: the last part started from 3500 and
    printed its setup row there, so LAMMPS read that restart whole."""
    found = _ckpts(tmp_path, [3500])
    _log(tmp_path / "run.p1.log", [(3500, 1.0, 0.0)], loop=False)
    assert resume_point(tmp_path / "ckpt", found, last_log=tmp_path / "run.p1.log", last_start=3500) == found[0]


def test_no_checkpoint_after_the_resume_point_survives(tmp_path):
    """After the resume point is chosen, every later checkpoint is gone (and none is recorded
    as whole), so the resumed part may overwrite no file an older log vouches for. With a grid,
    the off-grid 3000 goes too."""
    found = _ckpts(tmp_path, [1000, 2000, 3000])
    (tmp_path / "ckpt" / VERIFIED).write_text(json.dumps([p.name for _, p in found]))
    got = resume_point(tmp_path / "ckpt", found, usable=lambda s: s % 2000 == 0)
    assert got == found[1]
    assert sorted(p.name for p in (tmp_path / "ckpt").glob("*.restart")) == ["run.1000.restart", "run.2000.restart"]
    assert _verified(tmp_path) == ["run.1000.restart", "run.2000.restart"]


def test_running_total_continues_over_a_part_with_no_log_and_one_with_only_a_header(tmp_path):
    """chain.json lists a part before its log exists; a part killed in that window, then one
    killed after its header, then a part that runs on: every step once, f_mp continuous (the
    audit: FileNotFoundError / 'no thermo output found' on every later analysis)."""
    _log(tmp_path / "run.p0.log", [(s, 1.0, 0.1 * s) for s in range(0, 3600, 100)], loop=False)
    (tmp_path / "run.p2.log").write_text("LAMMPS (22 Jul 2025)\n  Step Temp f_mp\n")
    _log(tmp_path / "run.p3.log", [(s, 2.0, 0.1 * (s - 3500)) for s in range(3500, 5100, 100)])
    (tmp_path / "chain.json").write_text(json.dumps([{"part": i, "start": s} for i, s in
                                                     [(0, 0), (1, 3500), (2, 3500), (3, 3500)]]))
    th = chained_thermo(tmp_path, "run", cumulative=("f_mp",))
    assert np.array_equal(th["Step"], np.arange(0, 5100, 100))
    assert np.allclose(th["f_mp"], 0.1 * th["Step"])


def test_a_row_cut_mid_number_is_dropped(tmp_path):
    """'  3100   1.000000   310.000000' cut to '  3100   1.000000   31': the same column count,
    a wrong running total if taken."""
    _log(tmp_path / "a.log", [(s, 1.0, 0.1 * s) for s in range(0, 3100, 100)], cut="  3100   1.000000   31")
    rows = unterminated_run(tmp_path / "a.log")
    assert rows["Step"][-1] == 3000 and np.allclose(rows["f_mp"], 0.1 * rows["Step"])
    assert read_thermo(tmp_path / "a.log")["Step"][-1] == 3000
    assert complete_step_range([tmp_path / "a.log"]) == (0, 3000)


def test_a_cut_profile_block_is_left_out(tmp_path):
    """fix ave/chunk output cut inside its last block: the complete blocks are read, the cut
    one (after the part's last checkpoint, so run again) is not (the audit: ragged chunks,
    numpy ValueError)."""
    from mdprops.stages.conductivity import chained_profile, complete_blocks

    head = "# Chunk-averaged data for fix 2 and group all\n# Timestep Number-of-chunks Total-count\n" \
           "# Chunk Coord1 Ncount v_tatom\n"
    blocks = [f"{s} 4 40\n" + "".join(f"  {c + 1} {0.125 + 0.25 * c} 10 {300 + c + s / 1000}\n" for c in range(4))
              for s in (1000, 2000, 3000)]
    whole = head + "".join(blocks)
    assert complete_blocks(whole) == whole
    for cut in (len(blocks[2]) // 2, len(blocks[2]) - 3, 6):
        text = head + blocks[0] + blocks[1] + blocks[2][:cut]
        assert complete_blocks(text) == head + blocks[0] + blocks[1]
        (tmp_path / "profile.0.txt").write_text(text)
        (tmp_path / "chain.json").write_text(json.dumps([{"part": 0, "start": 0}]))
        steps, prof, zc = chained_profile(tmp_path)
        assert steps.tolist() == [1000, 2000] and prof.shape == (2, 4)
        assert np.allclose(prof[1], [302, 303, 304, 305]) and np.allclose(zc, [0.125, 0.375, 0.625, 0.875])
        assert sorted(p.name for p in tmp_path.iterdir()) == ["chain.json", "profile.0.txt"]   # no temp left


def test_an_info_file_cut_by_a_kill_is_not_a_marker(tmp_path):
    from mdprops.stages.common import info_complete

    p = tmp_path / "min.info"
    assert not info_complete(p)
    p.write_text("")
    assert not info_complete(p)
    p.write_text("natoms 2048 mass 1 vol 10 lx 1 ly 1 lz 1 step 0")
    assert not info_complete(p)
    p.write_text("natoms 2048 mass 1 vol 10 lx 1 ly 1 lz 1 step 0\n")
    assert info_complete(p)


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="PR_SET_PDEATHSIG is Linux only")
def test_the_md_child_dies_with_a_sigkilled_parent(tmp_path):
    """The parent starts a child the way run_input starts LAMMPS (the same preexec hook) and is
    SIGKILLed: the child must not live on (the audit: LAMMPS kept writing into work/ while the
    directory lock was free)."""
    pidfile = tmp_path / "child.pid"
    parent = subprocess.Popen([sys.executable, "-c", f"""
import subprocess, sys, time
from mdprops.engine import _die_with_parent_hook
p = subprocess.Popen([sys.executable, "-c", "import time; time.sleep(60)"], preexec_fn=_die_with_parent_hook())
open({str(pidfile)!r}, "w").write(str(p.pid))
time.sleep(60)
"""])
    t0 = time.time()
    while not (pidfile.exists() and pidfile.read_text()):
        assert time.time() - t0 < 30 and parent.poll() is None
        time.sleep(0.05)
    child = int(pidfile.read_text())
    os.kill(parent.pid, signal.SIGKILL)
    parent.wait()
    t0 = time.time()
    while time.time() - t0 < 10:
        try:
            with open(f"/proc/{child}/stat") as fh:
                if fh.read().split()[2] == "Z":     # dead, waiting for init to reap it
                    break
        except FileNotFoundError:
            break
        time.sleep(0.05)
    else:
        os.kill(child, signal.SIGKILL)
        pytest.fail("the child outlived its SIGKILLed parent")
