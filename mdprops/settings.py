"""Execution settings shared by every MD stage: threads, MPI launcher, executor."""
from __future__ import annotations

import os
from typing import Literal, Optional, Union

from pydantic import Field

from mdsph.config import StrictModel
from mdsph.cpu import SPIN_COUNT, others_busy


class DaskSettings(StrictModel):
    cluster: Literal["local", "slurm", "pbs"] = Field("local", description="dask cluster: local (dask.distributed LocalCluster) or a dask-jobqueue batch cluster")
    scheduler_address: Optional[str] = Field(None, description="connect to a running scheduler (tcp://host:port) instead of creating a cluster")
    jobs: int = Field(1, ge=1, description="jobqueue: number of batch jobs to request")
    cores: int = Field(1, ge=1, description="jobqueue: cores per job")
    memory: str = Field("4GB", description="jobqueue: memory per job")
    queue: Optional[str] = Field(None, description="jobqueue: queue/partition")
    walltime: str = Field("01:00:00", description="jobqueue: wall time per job")
    account: Optional[str] = Field(None, description="jobqueue: account/project")


class ExecutorSettings(StrictModel):
    kind: Literal["process", "dask", "serial"] = Field("process", description="how independent runs (seeds, temperatures) are distributed")
    workers: Union[int, Literal["auto"]] = Field("auto", description="concurrent runs; auto = cores // (threads x MPI ranks), at least 1")
    dask: DaskSettings = Field(default_factory=DaskSettings)


class RunSettings(StrictModel):
    engine: Literal["python", "lmp"] = Field("python", description="python: LAMMPS Python module in a child process; lmp: the wheel's lmp executable")
    threads: Union[int, Literal["auto"]] = Field("auto", description="OpenMP threads per LAMMPS run (auto: 1 on a loaded/shared machine, else cores per run)")
    wait_policy: Literal["auto", "passive", "active"] = Field("auto", description="OpenMP threads between parallel regions: auto = bounded spin (GOMP_SPINCOUNT 1e6) when a run has several threads and the cores are free, else sleep (passive); passive / active force one (active spins without bound)")
    omp_styles: bool = Field(True, description="use the OPENMP styles (-sf omp)")
    launcher: list[str] = Field(default_factory=list, description="MPI launcher prefix, e.g. [mpiexec, -np, '2'] (mpiexec from the mpich wheel is found automatically)")
    executor: ExecutorSettings = Field(default_factory=ExecutorSettings)
    restart_every: int = Field(2000, ge=0, description="write a checkpoint restart every N steps (0: only at the end of each run)")
    timeout_s: Optional[float] = Field(None, gt=0, description="kill a single LAMMPS run after this wall time")

    def mpi_ranks(self) -> int:
        for flag in ("-np", "-n"):
            if flag in self.launcher:
                try:
                    return int(self.launcher[self.launcher.index(flag) + 1])
                except (ValueError, IndexError):
                    return 1
        return 1


def choose_threads(settings: RunSettings, concurrent_runs: int = 1) -> int:
    """Threads per run. ``auto``: cores // (runs x ranks); 1 when the machine is already busy
    (load average above half the cores), because spinning OpenMP threads on shared cores
    collapse throughput (measured 25-28 -> 3-8 katom-step/s on this 2-core machine)."""
    if settings.threads != "auto":
        return int(settings.threads)
    cores = os.cpu_count() or 1
    per = max(1, cores // max(1, concurrent_runs * settings.mpi_ranks()))
    try:
        load = os.getloadavg()[0]
    except OSError:
        load = 0.0
    if load > 0.5 * cores:
        return 1
    return per


def choose_wait_policy(settings: RunSettings, threads: int) -> tuple[str, Optional[str]]:
    """(OMP_WAIT_POLICY, GOMP_SPINCOUNT or None) for one LAMMPS run with ``threads`` threads.

    ``auto``: one thread has nothing to hand over (passive); several threads on free cores spin
    for a bounded while (ReaxFF/QEq has many short parallel regions per step: on this 2-core
    machine, quiet, 2 sleeping threads ran the 396-atom tensile input at 10.4 katom-step/s,
    slower than 1 thread's 13.8, and 2 spinning threads at 24.3; 3,168 atoms 8.1 / 11.2 /
    12.9, docs/benchmarks.md); on busy cores they sleep, because spinning there collapses
    throughput."""
    if settings.wait_policy != "auto":
        return settings.wait_policy, None
    if threads <= 1 or others_busy(threads):
        return "passive", None
    return "active", SPIN_COUNT


def choose_workers(settings: RunSettings, n_tasks: int) -> int:
    ex = settings.executor
    if ex.kind == "serial":
        return 1
    if ex.workers != "auto":
        return max(1, min(int(ex.workers), n_tasks))
    cores = os.cpu_count() or 1
    threads = 1 if settings.threads == "auto" else int(settings.threads)
    return max(1, min(n_tasks, cores // max(1, threads * settings.mpi_ranks())))
