"""Batch-cluster execution: one LAMMPS task = one batch job, MPI over exactly the job's cores.

Pure functions (no Slurm needed): the job size (ranks, memory per node, wall time) from the
measured per-atom memory footprint and the projected step rate (``run.cost``), the
dask-jobqueue keyword arguments (one single-threaded dask worker per job, ``processes=1``,
so a job runs one task at a time) and the launcher a task uses inside its job
(``srun -n RANKS`` / ``mpiexec -n RANKS``, one rank per core, one OpenMP thread per rank).

A job script exports ``MDSPH_JOB_DEADLINE`` (epoch seconds at which the job's wall time ends);
a chained task stops its LAMMPS run ``run.chain.margin_s`` before it, writes a restart and is
resubmitted (:mod:`mdprops.chain`).
"""
from __future__ import annotations

import math
import sys
from dataclasses import dataclass
from typing import Optional

from mdsph.errors import ConfigError

from .settings import RunSettings, format_hms, parse_bytes, parse_hms

DEADLINE_ENV = "MDSPH_JOB_DEADLINE"
#: a job's start-up before the first step (scheduler connection, imports, LAMMPS setup) [s]
STARTUP_S = 300


@dataclass(frozen=True)
class JobPlan:
    """Size of the batch job that runs one task of ``atoms`` atoms for ``steps`` steps."""
    atoms: int
    steps: int
    nodes: int
    cores_per_node: int
    ranks: int
    katom_steps_per_s: float       # projected rate of the whole job
    task_s: float                  # projected LAMMPS time of the whole task
    walltime_s: int                # requested per job
    memory_per_node: int           # bytes (Slurm --mem)
    jobs_per_task: int             # chained submissions needed (1: fits one job)

    @property
    def atom_steps(self) -> float:
        return float(self.atoms) * self.steps

    @property
    def core_hours(self) -> float:
        return self.task_s * self.ranks / 3600.0

    @property
    def walltime(self) -> str:
        return format_hms(self.walltime_s)


def ranks_of(settings: RunSettings) -> int:
    d = settings.executor.dask
    return d.nodes * d.cores


def is_batch(settings: RunSettings) -> bool:
    ex = settings.executor
    return ex.kind == "dask" and ex.dask.cluster in ("slurm", "pbs") and not ex.dask.scheduler_address


def plan_job(settings: RunSettings, atoms: int, steps: int, ranks: Optional[int] = None) -> JobPlan:
    """Job size from ``run.cost``: rate = efficiency x ranks x per-core rate; wall time = the
    projected task time x ``walltime_safety`` + start-up + the chain margin, rounded up to
    5 minutes and capped at ``max_walltime`` (a longer task is chained over several jobs);
    memory per node = ``memory_safety`` x per-atom footprint x atoms per node + per-rank overhead."""
    d, c = settings.executor.dask, settings.cost
    if ranks is None:
        ranks = ranks_of(settings) if is_batch(settings) else max(1, settings.mpi_ranks())
    nodes = d.nodes if is_batch(settings) else 1
    per_node = max(1, ranks // nodes)
    eff = c.parallel_efficiency if ranks > 1 else 1.0
    rate = c.katom_steps_per_core_s * ranks * eff
    task_s = atoms * steps / (rate * 1e3)
    max_wall = parse_hms(d.max_walltime)
    margin = settings.chain.margin_s
    if d.walltime == "auto":
        want = task_s * c.walltime_safety + STARTUP_S + margin
        wall = min(max_wall, int(math.ceil(want / 300.0)) * 300)
    else:
        wall = parse_hms(d.walltime)
    usable = wall - STARTUP_S - margin
    if usable <= 0:
        raise ConfigError(f"run.executor.dask.walltime: {format_hms(wall)} leaves no time for the run after the "
                          f"start-up ({STARTUP_S} s) and run.chain.margin_s ({margin} s)")
    jobs = max(1, int(math.ceil(task_s / usable)))      # projected submissions of one chained task
    if d.memory == "auto":
        mem = (c.memory_safety * c.memory_per_atom_kB * 1e3 * atoms / nodes + c.rank_overhead_MB * 1e6 * per_node)
        memory = int(math.ceil(mem / 1024 ** 3)) * 1024 ** 3
    else:
        memory = parse_bytes(d.memory)
    return JobPlan(atoms=int(atoms), steps=int(steps), nodes=nodes, cores_per_node=per_node, ranks=ranks,
                   katom_steps_per_s=rate, task_s=task_s, walltime_s=int(wall), memory_per_node=int(memory),
                   jobs_per_task=jobs)


def task_settings(settings: RunSettings) -> RunSettings:
    """The run settings a task uses inside its job: on a batch cluster the launcher spans exactly
    the job's cores (one rank per core) and each rank runs one OpenMP thread."""
    if not is_batch(settings):
        return settings
    d = settings.executor.dask
    n = str(ranks_of(settings))
    if d.launcher == "srun" and d.cluster == "slurm":
        launcher = ["srun", "-n", n, "--cpus-per-task=1", *d.srun_args]
    else:
        launcher = ["mpiexec", "-n", n]
    return settings.model_copy(update={"launcher": launcher, "threads": 1})


def _gib(n: int) -> int:
    return int(math.ceil(n / 1024 ** 3))


def jobqueue_kwargs(settings: RunSettings, plan: JobPlan, name: str = "mdsph") -> dict:
    """Keyword arguments of ``dask_jobqueue.SLURMCluster`` / ``SLURMJob`` (or PBS) for one job size."""
    d = settings.executor.dask
    prologue = [f"module load {m}" for m in d.modules] + list(d.env) + [
        f"export {DEADLINE_ENV}=$(( $(date +%s) + {plan.walltime_s} ))",
        "export OMP_NUM_THREADS=1",
    ]
    # the worker retires just before the job's end (the task stopped margin_s before it)
    lifetime = max(60, plan.walltime_s - max(30, settings.chain.margin_s // 2))
    kw = {
        "name": name, "job_name": f"mdsph-{name}",
        "cores": 1, "processes": 1,            # one single-threaded worker: one task at a time per job
        "memory": f"{_gib(plan.memory_per_node)}GiB",
        "walltime": plan.walltime,
        "job_script_prologue": prologue,
        "worker_extra_args": ["--lifetime", f"{lifetime}s", "--lifetime-stagger", "0s"],
        "python": d.python or sys.executable,
    }
    if d.queue:
        kw["queue"] = d.queue
    if d.account:
        kw["account"] = d.account
    if d.log_directory:
        kw["log_directory"] = d.log_directory
    if d.cluster == "slurm":
        extra = [f"--nodes={plan.nodes}", f"--ntasks-per-node={plan.cores_per_node}", "--cpus-per-task=1"]
        if d.exclusive:
            extra.append("--exclusive")
        if d.qos:
            extra.append(f"--qos={d.qos}")
        kw["job_mem"] = f"{_gib(plan.memory_per_node)}G"
        kw["job_directives_skip"] = ["-n 1", "--cpus-per-task"]
        kw["job_extra_directives"] = extra + list(d.extra_directives)
    else:  # pbs
        kw["resource_spec"] = (f"select={plan.nodes}:ncpus={plan.cores_per_node}:mpiprocs={plan.cores_per_node}"
                               f":mem={_gib(plan.memory_per_node)}gb")
        kw["job_extra_directives"] = list(d.extra_directives)
    return kw


def job_script(settings: RunSettings, plan: JobPlan, name: str = "mdsph",
               scheduler: str = "tcp://SCHEDULER:8786") -> str:
    """The batch script dask-jobqueue submits for one job (rendered without a scheduler or Slurm)."""
    try:
        import dask_jobqueue
    except ImportError:
        raise ConfigError("run.executor.dask.cluster: job scripts need the 'dask-jobqueue' package "
                          "(pip install .[cluster])") from None
    cls = dask_jobqueue.slurm.SLURMJob if settings.executor.dask.cluster == "slurm" else dask_jobqueue.pbs.PBSJob
    return cls(scheduler=scheduler, **jobqueue_kwargs(settings, plan, name)).job_script()


def make_cluster(settings: RunSettings, plan: JobPlan, n_tasks: int, name: str = "mdsph"):
    """A dask-jobqueue cluster that keeps up to ``jobs`` jobs alive (adaptive: replaces jobs that
    reach their wall time while tasks remain)."""
    try:
        import dask_jobqueue
    except ImportError:
        raise ConfigError(f"run.executor.dask.cluster: '{settings.executor.dask.cluster}' needs the "
                          f"'dask-jobqueue' package, which is not installed (pip install .[cluster])") from None
    d = settings.executor.dask
    cls = dask_jobqueue.SLURMCluster if d.cluster == "slurm" else dask_jobqueue.PBSCluster
    cluster = cls(**jobqueue_kwargs(settings, plan, name))
    jobs = n_tasks if d.jobs == "auto" else min(int(d.jobs), n_tasks)
    cluster.adapt(minimum_jobs=0, maximum_jobs=max(1, jobs))
    return cluster
