"""Batch-cluster mapping (issue 18): one LAMMPS task = one Slurm job, MPI over exactly the job's
cores, one single-threaded dask worker per job; memory and wall time from run.cost. The job
scripts are rendered by dask-jobqueue itself (no Slurm, no scheduler) and checked as text."""
from __future__ import annotations

import re

import pytest

from mdprops.cluster import jobqueue_kwargs, job_script, plan_job, task_settings
from mdprops.settings import RunSettings, parse_bytes, parse_hms
from mdsph.config import validate
from mdsph.errors import ConfigError

from .conftest import CONFIGS, mdsph

pytest.importorskip("dask_jobqueue")

ATOMS = 202752


def slurm(**dask) -> RunSettings:
    base = {"cluster": "slurm", "nodes": 4, "cores": 128, "account": "proj42", "queue": "cpu",
            "max_walltime": "48:00:00", "modules": ["gcc/12", "openmpi"],
            "env": ["source /shared/mdsph/.venv/bin/activate"]}
    base.update(dask)
    return validate(RunSettings, {"executor": {"kind": "dask", "dask": base}, "threads": "auto"}, "test")


def test_slurm_job_script_4_nodes_x_128_cores():
    rs = slurm()
    plan = plan_job(rs, ATOMS, 100000)
    # rate = 6.03 katom-step/s/core x 512 cores x 0.8; tensile seed = 2.0275e10 atom-steps
    assert plan.ranks == 512 and plan.nodes == 4 and plan.cores_per_node == 128
    assert plan.katom_steps_per_s == pytest.approx(6.03 * 512 * 0.8)
    assert plan.task_s == pytest.approx(ATOMS * 1e5 / (6.03e3 * 512 * 0.8))          # 8,209 s
    # wall time: 1.5 x task + 300 s start-up + 300 s margin, rounded up to 5 min
    assert plan.walltime_s == 13200 and plan.walltime == "03:40:00" and plan.jobs_per_task == 1
    # memory per node: 2 x 63.3 kB x 50,688 atoms + 128 ranks x 120 MB = 21.8e9 B -> 21 GiB
    assert plan.memory_per_node == 21 * 1024 ** 3
    text = job_script(rs, plan, name="tensile")
    lines = text.splitlines()
    sbatch = [ln for ln in lines if ln.startswith("#SBATCH")]
    assert "#SBATCH --nodes=4" in sbatch and "#SBATCH --ntasks-per-node=128" in sbatch
    assert "#SBATCH --cpus-per-task=1" in sbatch and "#SBATCH --exclusive" in sbatch
    assert "#SBATCH -n 1" not in sbatch                     # dask-jobqueue's default single task is gone
    assert sum(ln.startswith("#SBATCH --cpus-per-task") for ln in sbatch) == 1
    assert "#SBATCH --mem=21G" in sbatch and "#SBATCH -t 03:40:00" in sbatch
    assert "#SBATCH -A proj42" in sbatch and "#SBATCH -p cpu" in sbatch
    assert "module load gcc/12" in lines and "module load openmpi" in lines
    assert "source /shared/mdsph/.venv/bin/activate" in lines
    assert "export MDSPH_JOB_DEADLINE=$(( $(date +%s) + 13200 ))" in lines
    assert "export OMP_NUM_THREADS=1" in lines
    (worker,) = [ln for ln in lines if "distributed.cli.dask_worker" in ln]
    assert "--nthreads 1" in worker and "--nworkers" not in worker      # one worker, one thread: one task per job
    assert re.search(r"--lifetime (\d+)s", worker) and int(re.search(r"--lifetime (\d+)s", worker).group(1)) < 13200
    # the prologue (modules, environment) comes before the worker starts
    assert lines.index("module load gcc/12") < lines.index(worker)
    # the task launches exactly the job's cores, one rank per core, one thread per rank
    ts = task_settings(rs)
    assert ts.launcher[:3] == ["srun", "-n", "512"] and "--cpus-per-task=1" in ts.launcher
    assert ts.threads == 1 and ts.mpi_ranks() == 512


def test_long_task_is_chained_over_jobs_at_the_partition_limit():
    rs = slurm(nodes=1, max_walltime="12:00:00")
    plan = plan_job(rs, ATOMS, 500000)          # the 500k-step NPT segment on one node: ~46 h
    assert plan.walltime == "12:00:00"
    usable = 12 * 3600 - 600
    assert plan.jobs_per_task == -(-int(plan.task_s) // usable) and plan.jobs_per_task >= 4
    kw = jobqueue_kwargs(rs, plan)
    assert kw["processes"] == 1 and kw["cores"] == 1


def test_explicit_memory_and_walltime_are_used():
    rs = slurm(memory="64GB", walltime="02:00:00", exclusive=False, qos="long", extra_directives=["--constraint=cpu"])
    plan = plan_job(rs, ATOMS, 16531)
    assert plan.memory_per_node == 64 * 1024 ** 3 and plan.walltime == "02:00:00"
    text = job_script(rs, plan)
    assert "#SBATCH --mem=64G" in text and "#SBATCH -t 02:00:00" in text and "--exclusive" not in text
    assert "#SBATCH --qos=long" in text and "#SBATCH --constraint=cpu" in text


def test_mpiexec_launcher_and_yaml_sexagesimal_walltime():
    rs = validate(RunSettings, {"executor": {"kind": "dask", "dask": {"cluster": "slurm", "nodes": 2, "cores": 64,
                                                                      "launcher": "mpiexec", "max_walltime": 172800}}},
                  "test")
    assert rs.executor.dask.max_walltime == "48:00:00"           # YAML 1.1 reads 48:00:00 as seconds
    assert task_settings(rs).launcher == ["mpiexec", "-n", "128"]


def test_bad_cluster_settings_name_the_key():
    for key, value in (("walltime", "soon"), ("memory", "lots"), ("nodez", "2")):
        msg = mdsph("plan", "tensile", CONFIGS / "tensile_full.yaml", "--atoms", "1000",
                    "--set", f"run.executor.dask.{key}={value}", expect=2)
        assert f"run.executor.dask.{key}" in msg and "tensile_full.yaml" in msg and "Traceback" not in msg
    with pytest.raises(ConfigError, match="leaves no time"):
        plan_job(slurm(walltime="00:05:00"), ATOMS, 1000)
    assert parse_hms("1-00:00:00") == 86400 and parse_bytes("512MB") == 512 * 1024 ** 2


def test_local_runs_are_not_changed():
    rs = validate(RunSettings, {"launcher": ["mpiexec", "-np", "2"]}, "test")
    assert task_settings(rs) is rs


def test_plan_command_prints_inputs_job_script_and_cost(tmp_path):
    out = mdsph("plan", "tensile", CONFIGS / "tensile_full.yaml", "--atoms", str(ATOMS),
                "--set", "run.executor.kind=dask", "--set", "run.executor.dask.cluster=slurm",
                "--set", "run.executor.dask.nodes=4", "--set", "run.executor.dask.cores=128")
    assert "## LAMMPS input: seed_101 (first submission)" in out and "## LAMMPS input: seed_808 (resubmission)" in out
    assert "fix def all deform 1 x erate 5e-06 remap x" in out and "run 100000 upto start 0 stop 100000" in out
    assert "read_restart {RESTART}" in out and "restart 10000 ckpt/run.*.restart" in out
    assert "checkpoints every run.restart_every = 10000 steps" in out and "00:13:41 of projected wall time" in out
    assert "#SBATCH --nodes=4" in out and "srun -n 512" in out
    assert "| seed 101 | 202,752 | 100,000 | 2.03e+10 | 512 | 2470 | 02:16:49 | 1167 | 1 | 03:40:00 | 21 GB |" in out
    assert "total: 1.62e+11 atom-steps" in out
    assert not (tmp_path / "runs").exists()
    # equilibrate: atoms from the structure, segments in sequence
    eq = mdsph("plan", "equilibrate", CONFIGS / "equilibrate_full.yaml", "--no-inputs")
    assert "| segment 3 npt_300K_1atm | 202,752 | 500,000 | 1.01e+11 |" in eq and "the tasks in sequence" in eq
    # a downstream stage without its input and without --atoms: one message naming the option
    msg = mdsph("plan", "bulk", CONFIGS / "bulk_full.yaml", expect=2)
    assert "--atoms" in msg and "Traceback" not in msg
    msg = mdsph("plan", "simulate", CONFIGS / "bulk_full.yaml", expect=2)
    assert "allowed: equilibrate, tensile, bulk, conductivity, expansion" in msg
