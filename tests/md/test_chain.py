"""Restart chaining of the tensile/bulk seeds (issue 18) on a small LJ crystal (2,048 atoms).

A wall-time budget of 1 s per submission (``run.chain.wall_s``) makes LAMMPS stop each part at
a thermo step (``timer timeout``), write a restart, and the executor resubmit the seed until it
is done. The near-0 K crystal is not chaotic and the restart carries positions, velocities, the
box and fix deform's start box exactly, so the stitched curves equal the uninterrupted run's:
the strain (box) grid bit for bit, the stress to 1e-7 of its peak. (Measured: most chained runs
bit-identical; in one a single row differed by 5e-9 relative -- after a restart LAMMPS rebuilds
the neighbour lists in another order, which changes the virial sum at round-off.)
"""
from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import h5py
import numpy as np
import pytest

from .conftest import CONFIGS, run_stage

LJ = CONFIGS / "lj"
SETS = ["seeds=[1, 2]", "steps=5000", "strain_rate_per_s=1.0e8", "thermo_every=100", "run.restart_every=1000"]


@pytest.fixture(scope="module")
def crystal(tmp_path_factory):
    root = tmp_path_factory.mktemp("chain")
    run_stage("equilibrate", LJ / "fcc_equilibrate.yaml", root / "eq", "structure.cells=[8, 8, 8]")
    ref = run_stage("tensile", LJ / "fcc_tensile.yaml", root / "ref", f"input={root / 'eq'}", *SETS,
                    "run.executor.kind=serial")
    return root, ref


def _curves(out: Path, seeds=(1, 2)):
    with h5py.File(out / "data.h5") as h5:
        return {s: (h5[f"/seeds/seed_{s}/strain"][:], h5[f"/seeds/seed_{s}/stress_xx"][:]) for s in seeds}


def _assert_same(a: Path, b: Path, seeds=(1, 2)):
    ca, cb = _curves(a, seeds), _curves(b, seeds)
    for s in seeds:
        assert len(ca[s][0]) == 51
        assert np.array_equal(ca[s][0], cb[s][0]), f"seed {s}: strain grid differs"
        scale = np.max(np.abs(ca[s][1]))
        assert np.max(np.abs(ca[s][1] - cb[s][1])) <= 1e-7 * scale, f"seed {s}: stress differs"


def test_wall_time_limit_forces_resubmission_with_identical_results(crystal):
    root, ref = crystal
    assert ref["results"]["chain_parts"] == {"1": 1, "2": 1}
    out = root / "chained"
    s = run_stage("tensile", LJ / "fcc_tensile.yaml", out, f"input={root / 'eq'}", *SETS,
                  "run.executor.kind=serial", "run.chain.wall_s=1")
    parts = s["results"]["chain_parts"]
    assert all(n >= 2 for n in parts.values()), parts            # the budget forced resubmissions
    work = out / "work" / "seed_1"
    chain = json.loads((work / "chain.json").read_text())
    assert chain[0]["start"] == 0 and all(0 < c["start"] < 5000 and c["start"] % 100 == 0 for c in chain[1:])
    # each later part reads the restart written where the previous one stopped, and continues the ramp
    p1 = (work / f"run.p{chain[1]['part']}.in").read_text()
    assert f"read_restart ckpt/run.{chain[1]['start']}.restart" in p1
    assert "run 5000 upto start 0 stop 5000" in p1 and "velocity" not in p1
    assert "timer timeout 1 every 100" in p1
    assert "Timeout" not in (work / "run.in").read_text() and "timer" not in (work / "run.in").read_text()
    _assert_same(root / "ref", out)
    assert s["results"]["max_strain"] == ref["results"]["max_strain"]


def test_multi_seed_chained_run_on_local_dask_equals_serial(crystal):
    """Seeds as independent tasks on a dask LocalCluster (2 workers), each resubmitted by the
    dask path of the executor: same curves as the serial uninterrupted run."""
    root, ref = crystal
    out = root / "dask"
    s = run_stage("tensile", LJ / "fcc_tensile.yaml", out, f"input={root / 'eq'}", *SETS,
                  "run.executor.kind=dask", "run.executor.workers=2", "run.chain.wall_s=1")
    assert all(n >= 2 for n in s["results"]["chain_parts"].values())
    _assert_same(root / "ref", out)


def test_bulk_chained_equals_uninterrupted(crystal):
    root, _ = crystal
    sets = ["seeds=[1]", "steps=3000", "strain_rate_per_s=1.0e8", "thermo_every=100", "run.restart_every=1000",
            "run.executor.kind=serial", f"input={root / 'eq'}"]
    run_stage("bulk", LJ / "fcc_bulk.yaml", root / "bulk_ref", *sets)
    s = run_stage("bulk", LJ / "fcc_bulk.yaml", root / "bulk_chained", *sets, "run.chain.wall_s=1")
    assert s["results"]["chain_parts"]["1"] >= 2
    with h5py.File(root / "bulk_ref" / "data.h5") as a, h5py.File(root / "bulk_chained" / "data.h5") as b:
        for k in ("volumetric_strain", "pressure"):
            x, y = a[f"/seeds/seed_1/{k}"][:], b[f"/seeds/seed_1/{k}"][:]
            assert len(x) == len(y) == 31
            if k == "volumetric_strain":
                assert np.array_equal(x, y)
            assert np.max(np.abs(x - y)) <= 1e-7 * np.max(np.abs(x)), k


def _tensile_killed_once(root, out, ready):
    """Start the one-seed tensile run into ``out`` in its own process group and SIGKILL the
    group (CLI + LAMMPS) once ``ready(ckpt dir)`` holds; returns (command, environment)."""
    cmd = [str(Path(sys.executable).parent / "mdsph"), "tensile", str(LJ / "fcc_tensile.yaml"), "--out", str(out),
           "--quiet", "--set", f"input={root / 'eq'}", "--set", "seeds=[1]", "--set", "run.executor.kind=serial",
           *[x for s in SETS[1:] for x in ("--set", s)]]
    env = dict(os.environ, OMP_NUM_THREADS="1", OMP_WAIT_POLICY="passive")
    proc = subprocess.Popen(cmd, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, start_new_session=True)
    ck = out / "work" / "seed_1" / "ckpt"
    try:
        t0 = time.time()
        while not (ck.exists() and ready(ck)):
            assert proc.poll() is None, proc.stderr.read().decode()[-800:]
            assert time.time() - t0 < 120, "the checkpoint did not appear"
            time.sleep(0.02)
        time.sleep(0.2)
        os.killpg(proc.pid, signal.SIGKILL)
        proc.wait()
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait()
    return cmd, env


def test_killed_tensile_resumes_from_its_newest_checkpoint(crystal, tmp_path):
    """SIGKILL the whole stage (CLI + LAMMPS) after the first checkpoint, run the same command
    again: the seed continues from the checkpoint, the curve equals the uninterrupted one."""
    root, _ = crystal
    out = tmp_path / "killed"
    cmd, env = _tensile_killed_once(root, out, lambda ck: list(ck.glob("run.*.restart")))
    assert not (out / "summary.json").exists()
    subprocess.run(cmd, env=env, check=True, capture_output=True)
    chain = json.loads((out / "work" / "seed_1" / "chain.json").read_text())
    assert len(chain) == 2 and chain[1]["start"] % 1000 == 0 and 0 < chain[1]["start"] < 5000
    _assert_same(root / "ref", out, seeds=(1,))


EQ_CHAIN = """\
name: lj_fcc_chain
smoke: true
structure: {kind: fcc, cells: [8, 8, 8], reduced_density: 1.05}
force_field: {kind: lj, cutoff_sigma: 2.5}
minimize: {etol: 0.0, ftol_N: 1.0e-16, maxiter: 2000, maxeval: 20000, box_relax_pressure_Pa: 0.0}
segments:
  - {name: nvt_ramp, ensemble: nvt, steps: 3000, timestep_s: 1.0e-14, temperature_K: [0.01, 1.0], tdamp_s: 1.0e-12}
  - {name: npt_hold, ensemble: npt, steps: 3000, timestep_s: 1.0e-14, temperature_K: 1.0, pressure_Pa: 0.0, tdamp_s: 1.0e-12, pdamp_s: 1.0e-11}
thermo_every: 100
tail_fraction: 1.0
run: {threads: 1, restart_every: 1000}
"""


def test_equilibrate_segments_chain_under_a_wall_time_budget(tmp_path):
    """An NVT temperature ramp and an NPT hold, each stopped at a 1 s budget and continued from
    the restart written there (``run N upto start B stop N``: the ramp continues exactly): the
    trace equals the uninterrupted run's (measured: bit-identical; tolerance 1e-7 as above)."""
    cfg = tmp_path / "eq.yaml"
    cfg.write_text(EQ_CHAIN)
    run_stage("equilibrate", cfg, tmp_path / "ref")
    run_stage("equilibrate", cfg, tmp_path / "chained", "run.chain.wall_s=1")
    work = tmp_path / "chained" / "work"
    for k, (begin, end) in enumerate([(0, 3000), (3000, 6000)]):
        parts = sorted(work.glob(f"seg{k}.p*.in"))
        assert len(parts) >= 2, f"segment {k} was not resubmitted"
        later = parts[1].read_text()
        assert f"run {end} upto start {begin} stop {end}" in later and "timer timeout 1 every 100" in later
        assert "velocity" not in later
        # a part that stopped early wrote a checkpoint, not the segment's outputs
        assert 'if "$(step) < %d" then "write_restart ckpt/seg%d.*.restart" "jump SELF unfinished"' % (end, k) in later
    with h5py.File(tmp_path / "ref" / "data.h5") as a, h5py.File(tmp_path / "chained" / "data.h5") as b:
        assert a["/trace/step"][:].tolist() == b["/trace/step"][:].tolist() == list(range(0, 6001, 100))
        for key in ("temperature", "pressure", "density", "lx"):
            x, y = a[f"/trace/{key}"][:], b[f"/trace/{key}"][:]
            assert np.max(np.abs(x - y)) <= 1e-7 * np.max(np.abs(x)), key


def test_expansion_reference_ramp_and_hold_chain(crystal):
    """expansion: the T0 reference run and each target's ramp and hold are chained runs (NPT;
    the Nose-Hoover/barostat state travels in the restart); on the cold crystal a 1 s budget per
    submission gives the uninterrupted series."""
    root, _ = crystal
    sets = [f"input={root / 'eq'}", "reference_temperature_K=0.5", "temperatures_K=[1.0, 2.0]",
            "pressure_Pa=0.0", "reference_steps=3000", "ramp_steps=1000", "hold_steps=2000",
            "average_fraction=0.5", "timestep_s=1.0e-14", "thermo_every=100", "tdamp_s=1.0e-12",
            "pdamp_s=1.0e-11", "run.restart_every=500", "run.executor.kind=serial"]
    run_stage("expansion", LJ / "gas_expansion.yaml", root / "x_ref", *sets)
    run_stage("expansion", LJ / "gas_expansion.yaml", root / "x_chained", *sets, "run.chain.wall_s=1")
    work = root / "x_chained" / "work"
    assert len(json.loads((work / "reference" / "chain.json").read_text())) >= 2
    hold = json.loads((work / "T_1" / "hold" / "chain.json").read_text())
    assert hold[0]["start"] == 1000            # the hold continues the ramp's steps
    with h5py.File(root / "x_ref" / "data.h5") as a, h5py.File(root / "x_chained" / "data.h5") as b:
        # A restart re-neighbours and reorders the force sums, and NPT amplifies the round-off:
        # where the wall budget really splits the run (a loaded machine) the chained series
        # differ from the uninterrupted one by 2.5-4.9e-4 (mean T) and 8e-7 (lengths), relative
        # (measured); a thermostat/barostat state lost at a restart shows at the level of the
        # Nose-Hoover oscillation (percent). Where the machine is quiet the budget may not split.
        for k, tol in (("temperature", 2e-3), ("length", 1e-5), ("length_x", 1e-5)):
            x, y = a[f"/series/{k}"][:], b[f"/series/{k}"][:]
            assert len(x) == 3
            assert np.max(np.abs(x - y)) <= tol * np.max(np.abs(x)), k


def test_conductivity_equilibration_and_production_chain(crystal):
    """conductivity: the NVT equilibration and the Muller-Plathe production are chained runs; the
    production resumes only from block boundaries (fix ave/chunk would drop a straddled block),
    writes one profile file per submission and restarts f_mp at 0, so the stitched exchange
    energy adds the running total. Result: the same block profiles (exactly) and the same kappa
    per block to 1e-6 (f_mp is printed with 8 significant digits, so the sum of two printed
    totals differs from one at ~1e-8)."""
    root, _ = crystal
    sets = [f"input={root / 'eq'}", "temperature_K=0.5", "equilibration_steps=2000", "exchange_every=20",
            "n_slabs=10", "production_steps=5000", "sample_every=20", "block_steps=500", "thermo_every=100",
            "discard_fraction=0.0", "run.restart_every=500"]
    a = run_stage("conductivity", LJ / "liquid_conductivity.yaml", root / "k_ref", *sets)
    b = run_stage("conductivity", LJ / "liquid_conductivity.yaml", root / "k_chained", *sets, "run.chain.wall_s=1")
    prod = json.loads((root / "k_chained" / "work" / "production" / "chain.json").read_text())
    assert len(prod) >= 2 and all(p["start"] % 500 == 0 for p in prod)
    # the 2000-step equilibration may fit in one 1 s part on a fast machine (wall-time budget):
    # its chaining is what the equilibrate/tensile tests above force; here it must at least be recorded
    assert len(json.loads((root / "k_chained" / "work" / "equil" / "chain.json").read_text())) >= 1
    with h5py.File(root / "k_ref" / "data.h5") as x, h5py.File(root / "k_chained" / "data.h5") as y:
        assert np.array_equal(x["/profile/block_step"][:], y["/profile/block_step"][:])
        assert len(x["/profile/block_step"][:]) == 10
        assert np.array_equal(x["/profile/block_temperature"][:], y["/profile/block_temperature"][:])
        e1, e2 = x["/exchange/cumulative_energy"][:], y["/exchange/cumulative_energy"][:]
        assert len(e1) == len(e2) == 51 and np.max(np.abs(e1 - e2)) <= 1e-7 * np.max(np.abs(e1))
    ka, kb = np.array(a["results"]["kappa_blocks_W_mK"]), np.array(b["results"]["kappa_blocks_W_mK"])
    assert np.max(np.abs(ka - kb)) <= 1e-6 * np.max(np.abs(ka))


def _log(path, rows):
    """A minimal LAMMPS log: one run with Step, Temp, f_mp columns."""
    text = "LAMMPS (22 Jul 2025)\n   Step          Temp          f_mp     \n"
    text += "".join(f"  {s:8d}   {t:12.6f}   {m:12.6f}\n" for s, t, m in rows)
    text += "Loop time of 1.0 on 1 procs for 10 steps with 10 atoms\n"
    path.write_text(text)


def test_chained_thermo_skips_a_part_that_printed_nothing_new(tmp_path):
    """A part stopped by its wall budget right after it started (it printed only its start row)
    is followed by a part from the same checkpoint: the running total f_mp still continues
    from the last part that printed the start step (found under load: 'part 8 starts at step
    3500, which the previous part did not print')."""
    from mdprops.chain import chained_thermo

    _log(tmp_path / "run.p0.log", [(s, 1.0, 0.1 * s) for s in range(0, 3600, 100)])      # 0..3500
    _log(tmp_path / "run.p1.log", [(3500, 1.0, 0.0)])                                     # no progress
    _log(tmp_path / "run.p2.log", [(s, 2.0, 0.1 * (s - 3500)) for s in range(3500, 5100, 100)])
    (tmp_path / "chain.json").write_text(json.dumps([{"part": 0, "start": 0}, {"part": 1, "start": 3500},
                                                     {"part": 2, "start": 3500}]))
    th = chained_thermo(tmp_path, "run", cumulative=("f_mp",))
    assert np.array_equal(th["Step"], np.arange(0, 5100, 100))        # every step once
    assert np.allclose(th["f_mp"], 0.1 * th["Step"])                  # the running total continues
    assert np.all(th["Temp"][th["Step"] > 3500] == 2.0)


def test_conductivity_npt_phase_chains_and_hands_over(tmp_path):
    """The NPT phase of conductivity is a chained run like the others: under a 1 s budget per
    submission it stops at a thermo step, writes a restart and continues with ``run N upto``
    (the Nose-Hoover barostat state travels in the restart); the NVT phase starts from its
    ``final.restart`` at step 0, without new velocities. LJ liquid (512 atoms: the production,
    which may only stop on block boundaries, must reach one within the budget)."""
    run_stage("equilibrate", LJ / "liquid_equilibrate.yaml", tmp_path / "eq", "segments.0.steps=500",
              "structure.cells=[4, 4, 8]")
    sets = [f"input={tmp_path / 'eq'}", "npt.enabled=true", "npt.steps=10000", "npt.pressure_Pa=3.7e7",
            "npt.pdamp_s=2e-12", "equilibration_steps=240", "production_steps=1200", "block_steps=600",
            "discard_fraction=0.0", "run.restart_every=600", "run.chain.wall_s=1"]
    s = run_stage("conductivity", LJ / "liquid_conductivity.yaml", tmp_path / "k", *sets)
    work = tmp_path / "k" / "work"
    chain = json.loads((work / "npt" / "chain.json").read_text())
    assert chain[0]["start"] == 0 and len(chain) >= 2           # 5e6 atom-steps (~4 s at 1.3 Matom-step/s): several 1 s parts
    for c in chain[1:]:              # every later part continues the NPT run from its restart
        text = (work / "npt" / f"run.p{c['part']}.in").read_text()
        assert f"read_restart ckpt/run.{c['start']}.restart" in text and "run 10000 upto start 0 stop 10000" in text
        assert "velocity" not in text and "fix npt all npt" in text
    eq_in = (work / "equil" / "run.p0.in").read_text()
    assert f"read_restart {(work / 'npt' / 'final.restart').resolve()}" in eq_in
    assert "reset_timestep 0" in eq_in and "velocity" not in eq_in
    npt = s["results"]["npt"]
    assert npt["enabled"] and npt["steps"] == 10000 and s["results"]["kappa_blocks_used"] == 2


def test_a_changed_input_keeps_the_earlier_run_and_says_why(tmp_path):
    """A fresh start over a work dir whose input differs (an edited config, a path spelled
    another way) must not delete the earlier checkpoints unseen: they move to superseded/ and
    the warning names the first differing line. (Found when a path-spelling change wiped a
    2,000-step tensile run without a word.)"""
    from mdprops.chain import supersede_stale_run

    wd = tmp_path / "seed_1"
    (wd / "ckpt").mkdir(parents=True)
    (wd / "run.in").write_text("# from a/../b.data\nrun 100\n")
    (wd / "run.p0.log").write_text("log")
    (wd / "chain.json").write_text("[]")
    (wd / "ckpt" / "run.1000.restart").write_bytes(b"x")
    assert supersede_stale_run(wd, "run", "# from a/../b.data\nrun 100\n") is None   # same input: resume
    assert (wd / "ckpt" / "run.1000.restart").exists()
    note = supersede_stale_run(wd, "run", "# from b.data\nrun 100\n")
    assert note is not None and "line 1" in note and "1 checkpoint" in note
    kept = list((wd / "superseded").glob("*/ckpt/run.1000.restart"))
    assert len(kept) == 1 and kept[0].read_bytes() == b"x"
    assert not (wd / "run.in").exists() and not (wd / "ckpt").exists()
    assert supersede_stale_run(wd, "run", "anything") is None                       # nothing left to keep


def test_a_checkpoint_cut_by_the_kill_is_not_resumed_from(crystal, tmp_path):
    """SIGKILL while LAMMPS writes a periodic restart (made exact: after the kill the newest
    checkpoint is cut to half its bytes and the log to the rows before its step, as a kill
    inside that write leaves them; LAMMPS writes a step's restart before its thermo row): the
    same command resumes from the checkpoint before it and the curve equals the uninterrupted
    one (before: read_restart of the cut file failed on every resume)."""
    root, _ = crystal
    out = tmp_path / "cut"
    wd = out / "work" / "seed_1"
    cmd, env = _tensile_killed_once(root, out, lambda ck: (ck / "run.2000.restart").exists())
    cut = wd / "ckpt" / "run.2000.restart"
    cut.write_bytes(cut.read_bytes()[: cut.stat().st_size // 2])
    for p in (wd / "ckpt").glob("run.*.restart"):
        if int(p.name.split(".")[1]) > 2000:
            p.unlink()
    log = wd / "run.p0.log"
    kept, in_rows = [], False
    for ln in log.read_text().splitlines(keepends=True):
        w = ln.split()
        if w[:1] == ["Step"]:
            in_rows = True
        elif in_rows and w and w[0].isdigit() and int(w[0]) >= 2000:
            break
        kept.append(ln)
    log.write_text("".join(kept))
    r = subprocess.run(cmd, env=env, capture_output=True, text=True)
    assert r.returncode == 0, r.stderr[-2000:]
    chain = json.loads((wd / "chain.json").read_text())
    assert [e["start"] for e in chain] == [0, 1000]
    _assert_same(root / "ref", out, seeds=(1,))
