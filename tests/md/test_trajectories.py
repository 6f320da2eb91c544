"""Every MD stage writes H5MD trajectories that MDAnalysis reads (issue 17): on the LJ configs,
each file passes the H5MD 1.1 check, its ``step`` is the integration step, its frames fall on
the thermo grid (every ``trajectory_every`` steps, each step once over chained parts and
consecutive runs) and its box equals the thermo output's Lx, Ly, Lz at the same steps.

Output-only commands (the dump) are not part of a chained run's identity: a run started
without a trajectory resumes (not restarts) with one, and its trajectory starts at the resume
step (the production runs of configs/md/*_dense.yaml were started before trajectories existed).
"""
from __future__ import annotations

import json
import warnings
from pathlib import Path

import numpy as np
import pytest

from .conftest import CONFIGS, run_stage

LJ = CONFIGS / "lj"


def _frames(topology: Path, path: Path):
    import MDAnalysis as mda

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        u = mda.Universe(str(topology), str(path), topology_format="DATA", atom_style="id type charge x y z")
        rows = [(int(ts.data["step"]), float(ts.time), ts.dimensions.copy()) for ts in u.trajectory]
    return u, rows


def _thermo(workdirs):
    """Step, Lx, Ly, Lz of consecutive chained runs (each step once)."""
    from mdprops.chain import chained_thermo

    out = {}
    for wd in workdirs:
        th = chained_thermo(Path(wd))
        for i, s in enumerate(th["Step"]):
            out.setdefault(int(s), (th["Lx"][i], th["Ly"][i], th["Lz"][i]))
    return out


def check_trajectory(out: Path, name: str, workdirs, topology: Path, dt_s: float, *, first: int, last: int,
                     every: int, n_atoms: int) -> None:
    from mdsph.h5md import check_h5md

    summary = json.loads((out / "summary.json").read_text())
    rec = summary["results"]["trajectories"][name]
    path = out / rec["file"]
    assert check_h5md(path) == []
    assert rec["file"] in {f["path"] for f in summary["files"]}
    u, rows = _frames(topology, path)
    steps = [r[0] for r in rows]
    assert steps == list(range(first, last + 1, every)), steps
    assert (rec["frames"], rec["first_step"], rec["last_step"], rec["every"]) == (len(steps), first, last, every)
    assert u.atoms.n_atoms == n_atoms
    np.testing.assert_allclose([r[1] for r in rows], np.array(steps) * dt_s * 1e12, rtol=1e-5, atol=1e-9)   # ps
    th = _thermo(workdirs)
    box = np.array([th[s] for s in steps])
    np.testing.assert_allclose(np.array([r[2][:3] for r in rows]), box, rtol=2e-6)


@pytest.fixture(scope="module")
def fcc(tmp_path_factory):
    root = tmp_path_factory.mktemp("traj_fcc")
    run_stage("equilibrate", LJ / "fcc_equilibrate.yaml", root / "eq")
    return root


def test_tensile_writes_one_trajectory_per_seed(fcc):
    """fcc_tensile: 400 steps, thermo every 20, default interval (about 50 frames per run on the
    thermo grid: every 20 steps here), two seeds; the box grows along x as the thermo says."""
    out = fcc / "tensile"
    run_stage("tensile", LJ / "fcc_tensile.yaml", out, f"input={fcc / 'eq'}")
    for seed in (1, 2):
        check_trajectory(out, f"seed_{seed}", [out / "work" / f"seed_{seed}"], fcc / "eq" / "final.data", 1e-14,
                         first=0, last=400, every=20, n_atoms=256)
    text = (out / "work" / "seed_1" / "run.p0.in").read_text()
    assert "dump traj all custom 20 traj.0.dump id type x y z # mdsph: output only" in text
    assert "dump" not in (out / "work" / "seed_1" / "run.in").read_text()       # not part of the identity


def test_bulk_trajectory_and_interval_zero_is_off(fcc):
    out = fcc / "bulk"
    s = run_stage("bulk", LJ / "fcc_bulk.yaml", out, f"input={fcc / 'eq'}", "seeds=[1]", "trajectory_every=40")
    steps = s["results"]["steps"]
    check_trajectory(out, "seed_1", [out / "work" / "seed_1"], fcc / "eq" / "final.data", 1e-14,
                     first=0, last=steps // 40 * 40, every=40, n_atoms=256)
    off = run_stage("bulk", LJ / "fcc_bulk.yaml", fcc / "bulk_off", f"input={fcc / 'eq'}", "seeds=[1]",
                    "trajectory_every=0")
    assert off["results"]["trajectories"] == {}
    assert not (fcc / "bulk_off" / "trajectories").exists()
    assert not list((fcc / "bulk_off" / "work" / "seed_1").glob("traj.*.dump"))


def test_trajectory_every_must_be_on_the_thermo_grid(fcc):
    from .conftest import mdsph

    msg = mdsph("tensile", LJ / "fcc_tensile.yaml", "--out", fcc / "bad", "--set", f"input={fcc / 'eq'}",
                "--set", "trajectory_every=30", expect=2)
    assert "trajectory_every" in msg and "multiple of thermo_every" in msg


def test_expansion_trajectory_per_temperature_spans_ramp_and_hold(tmp_path):
    """The reference run, and per target temperature the ramp (steps 0 ... R) then the hold
    (R ... R + H) stitched into one trajectory (the shared step R once)."""
    run_stage("equilibrate", LJ / "gas_equilibrate.yaml", tmp_path / "eq", "segments.0.steps=200")
    out = tmp_path / "x"
    s = run_stage("expansion", LJ / "gas_expansion.yaml", out, f"input={tmp_path / 'eq'}", "temperatures_K=[299.5]",
                  "reference_steps=400", "ramp_steps=200", "hold_steps=400", "thermo_every=20",
                  "trajectory_every=40")
    dt = s["config"]["timestep_s"]
    topo = tmp_path / "eq" / "final.data"
    n = s["results"]["n_atoms"]
    check_trajectory(out, "reference", [out / "work" / "reference"], topo, dt, first=0, last=400, every=40, n_atoms=n)
    check_trajectory(out, "T_299.5", [out / "work" / "T_299.5" / "ramp", out / "work" / "T_299.5" / "hold"], topo, dt,
                     first=0, last=600, every=40, n_atoms=n)


def test_conductivity_trajectory_per_phase(tmp_path):
    run_stage("equilibrate", LJ / "liquid_equilibrate.yaml", tmp_path / "eq")
    out = tmp_path / "c"
    s = run_stage("conductivity", LJ / "liquid_conductivity.yaml", out, f"input={tmp_path / 'eq'}",
                  "npt.enabled=true", "npt.steps=400", "equilibration_steps=400", "production_steps=2000",
                  "block_steps=500", "thermo_every=100", "exchange_every=10", "sample_every=10", "discard_fraction=0",
                  "trajectory_every=200")
    dt = s["config"]["timestep_s"]
    topo = tmp_path / "eq" / "final.data"
    n = s["results"]["n_atoms"]
    for phase, steps in (("npt", 400), ("equil", 400), ("production", 2000)):
        check_trajectory(out, phase, [out / "work" / phase], topo, dt, first=0, last=steps, every=200, n_atoms=n)


def test_output_only_commands_are_not_part_of_the_identity():
    from mdprops import scripts
    from mdprops.chain import ChainedRun, identity, strip_output_only
    from mdprops.forcefield import LennardJones

    kw = dict(data="x.data", timestep_fs=1.0, temperature=300.0, seed=1, axes="x", erate_per_fs=1e-6, steps=1000,
              thermo_every=100, restart_every=500)
    ff = LennardJones()
    plain = scripts.deform_chain_scripts(ff, **kw)
    dumped = scripts.deform_chain_scripts(ff, **kw, dump_every=200)
    assert plain != dumped and "dump traj all custom 200 traj.{PART}.dump" in dumped[0]
    assert [strip_output_only(x) for x in dumped] == list(plain)
    run = lambda s: ChainedRun("wd", "run", s[0], s[1], 0, 1000, 100, {}, 1, {})   # noqa: E731
    assert identity(run(plain)) == identity(run(dumped))
    for a, b in ((scripts.chained_npt_scripts(ff, start_data="x.data", timestep_fs=1.0, t0=300, t1=310, p_atm=1.0,
                                              tdamp_fs=100, pdamp_fs=1000, couple="iso", fix_id="ramp", begin=0,
                                              steps=1000, thermo_every=100, restart_every=500, dump_every=d)
                  for d in (0, 100)),):
        assert [strip_output_only(x) for x in b] == list(a)
    c0 = scripts.conductivity_chain_scripts(ff, data="x.data", timestep_fs=1.0, temperature=300, seed=1, equil_steps=100,
                                            tdamp_fs=100, exchange_every=10, nbins=10, swaps=1, production_steps=1000,
                                            sample_every=10, block_steps=500, thermo_every=100, restart_every=500,
                                            kb=0.001987, npt_steps=100, npt_restart="npt.restart")
    c1 = scripts.conductivity_chain_scripts(ff, data="x.data", timestep_fs=1.0, temperature=300, seed=1, equil_steps=100,
                                            tdamp_fs=100, exchange_every=10, nbins=10, swaps=1, production_steps=1000,
                                            sample_every=10, block_steps=500, thermo_every=100, restart_every=500,
                                            kb=0.001987, npt_steps=100, npt_restart="npt.restart",
                                            dump_every={"npt": 20, "equil": 20, "production": 100})
    for k in ("npt", "equil", "production"):
        assert c0[k] != c1[k] and [strip_output_only(x) for x in c1[k]] == list(c0[k])


CHAIN_SETS = ["seeds=[1]", "steps=5000", "strain_rate_per_s=1.0e8", "thermo_every=100", "run.restart_every=1000",
              "run.executor.kind=serial"]


def test_a_run_started_without_a_trajectory_resumes_with_one(tmp_path):
    """Part 0 runs with trajectory_every = 0 and stops at a 1 s wall-time budget (a restart at
    the step reached); the stage, run again with the default trajectory, resumes from that
    restart (part 1; nothing superseded, run.in unchanged) and its trajectory starts at the
    first frame step at or after the resume step."""
    from mdsph.config import load_config
    from mdprops.chain import run_part
    from mdprops.executor import Unfinished
    from mdprops.stages.common import EquilibratedState
    from mdprops.stages.deform import TensileConfig, build_seed_runs

    run_stage("equilibrate", LJ / "fcc_equilibrate.yaml", tmp_path / "eq", "structure.cells=[8, 8, 8]")
    out = tmp_path / "t"
    sets = [f"input={tmp_path / 'eq'}", *CHAIN_SETS]
    cfg, _ = load_config(LJ / "fcc_tensile.yaml", TensileConfig, [*sets, "trajectory_every=0", "run.chain.wall_s=1"])
    state = EquilibratedState(cfg.input)
    (run,) = build_seed_runs(cfg, state, out / "work", "x", cfg.steps, 1)
    assert "dump" not in run.script
    got = run_part(run)
    assert isinstance(got, Unfinished), "part 0 finished inside its 1 s budget; the test needs an unfinished run"
    wd = out / "work" / "seed_1"
    before = (wd / "run.in").read_text()
    s = run_stage("tensile", LJ / "fcc_tensile.yaml", out, *sets)
    chain = json.loads((wd / "chain.json").read_text())
    assert [c["part"] for c in chain] == [0, 1] and chain[1]["start"] > 0, chain     # resumed, not restarted
    assert not (wd / "superseded").exists() and (wd / "run.in").read_text() == before
    assert "dump traj" in (wd / "run.p1.in").read_text() and not (wd / "traj.0.dump").exists()
    every = 100                                                                        # 5000 steps / 50 frames
    first = -(-chain[1]["start"] // every) * every
    rec = s["results"]["trajectories"]["seed_1"]
    assert (rec["first_step"], rec["last_step"]) == (first, 5000)
    check_trajectory(out, "seed_1", [wd], tmp_path / "eq" / "final.data", cfg.timestep_s, first=first, last=5000,
                     every=every, n_atoms=2048)


def test_stitched_parts_keep_each_step_once(tmp_path):
    """Chained parts overlap at the restart steps (and a killed part ran past its successor's
    start): each step comes from the part whose window holds it, once."""
    from mdprops.trajectory import Piece, write_h5md

    data = tmp_path / "top.data"
    data.write_text("LAMMPS data\n\n2 atoms\n1 atom types\n\n0 10 xlo xhi\n0 10 ylo yhi\n0 10 zlo zhi\n\nMasses\n\n"
                    "1 1.0\n\nAtoms # charge\n\n1 1 0.0 1.0 1.0 1.0\n2 1 0.0 2.0 2.0 2.0\n")

    def dump(path, steps, shift):
        with open(path, "w") as fh:
            for s in steps:
                fh.write(f"ITEM: TIMESTEP\n{s}\nITEM: NUMBER OF ATOMS\n2\nITEM: BOX BOUNDS pp pp pp\n"
                         f"0 {10 + s / 100}\n0 10\n0 10\nITEM: ATOMS id type x y z\n"
                         f"2 1 {2 + shift} 2 2\n1 1 {1 + shift} 1 1\n")
    dump(tmp_path / "a.dump", [0, 100, 200, 300], 0.0)          # killed after 300; part 1 resumes at 200
    dump(tmp_path / "b.dump", [200, 300, 400], 0.5)
    with open(tmp_path / "b.dump", "a") as fh:
        fh.write("ITEM: TIMESTEP\n500\nITEM: NUMBER OF ATOMS\n2\n")    # cut off by a kill
    rec = write_h5md(data, [Piece(tmp_path / "a.dump", 0, 200, 0, 0.0, 1e-15),
                            Piece(tmp_path / "b.dump", 200, None, 0, 0.0, 1e-15)], tmp_path / "t.h5md", every=100)
    assert (rec["frames"], rec["first_step"], rec["last_step"]) == (5, 0, 400)
    u, rows = _frames(data, tmp_path / "t.h5md")
    assert [r[0] for r in rows] == [0, 100, 200, 300, 400]
    xs = []
    for ts in u.trajectory:
        xs.append(float(u.atoms.positions[0, 0]))
    assert xs == pytest.approx([1.0, 1.0, 1.0, 1.5, 1.5])      # 200 from part 0, 300 from part 1
    assert [r[2][0] for r in rows] == pytest.approx([10, 11, 12, 13, 14])
