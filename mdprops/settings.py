"""Execution settings shared by every MD stage: threads, MPI launcher, executor."""
from __future__ import annotations

import os
from typing import Literal, Optional, Union

from pydantic import Field, field_validator

from mdsph.config import StrictModel
from mdsph.cpu import SPIN_COUNT, others_busy


def parse_hms(text: str) -> int:
    """Seconds of ``[[D-]HH:]MM:SS`` (Slurm wall-time syntax without the minute-only forms)."""
    t = str(text).strip()
    days = 0
    if "-" in t:
        d, t = t.split("-", 1)
        days = int(d)
    try:
        parts = [int(x) for x in t.split(":")]
    except ValueError:
        raise ValueError(f"'{text}' is not a wall time HH:MM:SS") from None
    if not 1 <= len(parts) <= 3 or any(p < 0 for p in parts):
        raise ValueError(f"'{text}' is not a wall time HH:MM:SS")
    while len(parts) < 3:
        parts.insert(0, 0)
    return ((days * 24 + parts[0]) * 60 + parts[1]) * 60 + parts[2]


def format_hms(seconds: float) -> str:
    s = int(round(seconds))
    return f"{s // 3600:02d}:{s % 3600 // 60:02d}:{s % 60:02d}"


_UNITS = {"": 1, "B": 1, "K": 1024, "KB": 1024, "KIB": 1024, "M": 1024 ** 2, "MB": 1024 ** 2, "MIB": 1024 ** 2,
          "G": 1024 ** 3, "GB": 1024 ** 3, "GIB": 1024 ** 3, "T": 1024 ** 4, "TB": 1024 ** 4, "TIB": 1024 ** 4}


def parse_bytes(text: str) -> int:
    """Bytes of a memory size such as 64GB / 512M (binary units, as Slurm reads them)."""
    import re

    m = re.fullmatch(r"\s*([0-9]*\.?[0-9]+)\s*([A-Za-z]*)\s*", str(text))
    if not m or m.group(2).upper() not in _UNITS:
        raise ValueError(f"'{text}' is not a memory size like 64GB or 512MB")
    return int(float(m.group(1)) * _UNITS[m.group(2).upper()])


class DaskSettings(StrictModel):
    cluster: Literal["local", "slurm", "pbs"] = Field("local", description="dask cluster: local (dask.distributed LocalCluster) or a dask-jobqueue batch cluster (pip install .[cluster])")
    scheduler_address: Optional[str] = Field(None, description="connect to a running scheduler (tcp://host:port) instead of creating a cluster")
    jobs: Union[int, Literal["auto"]] = Field("auto", description="jobqueue: most batch jobs at a time (auto: one per independent run); each job runs one LAMMPS task at a time")
    nodes: int = Field(1, ge=1, description="jobqueue: nodes per job")
    cores: int = Field(1, ge=1, description="jobqueue: cores per node; the task runs one MPI rank per core over all nodes x cores of its job")
    launcher: Literal["srun", "mpiexec"] = Field("srun", description="jobqueue: how a task starts its MPI ranks inside its job (srun over the allocation, or the mpich wheel's mpiexec)")
    srun_args: list[str] = Field(default_factory=lambda: ["--mpi=pmi2", "--cpu-bind=cores"], description="jobqueue: extra srun arguments (the PMI flavour is cluster-specific)")
    memory: str = Field("auto", description="jobqueue: memory per node (Slurm --mem), e.g. 64GB; auto: from run.cost (per-atom footprint)")
    walltime: str = Field("auto", description="jobqueue: wall time per job HH:MM:SS; auto: projected task time from run.cost, capped at max_walltime")
    max_walltime: str = Field("24:00:00", description="jobqueue: the partition's wall-time limit; a task longer than that is chained over several jobs (restart files)")
    queue: Optional[str] = Field(None, description="jobqueue: queue/partition")
    account: Optional[str] = Field(None, description="jobqueue: account/project")
    qos: Optional[str] = Field(None, description="jobqueue: Slurm QOS")
    exclusive: bool = Field(True, description="jobqueue: request whole nodes (Slurm --exclusive)")
    modules: list[str] = Field(default_factory=list, description="jobqueue: environment modules loaded in each job script (module load ...)")
    env: list[str] = Field(default_factory=list, description="jobqueue: further shell lines at the top of each job script (export X=..., source venv/bin/activate)")
    extra_directives: list[str] = Field(default_factory=list, description="jobqueue: further batch directives, e.g. ['--constraint=cpu']")
    python: Optional[str] = Field(None, description="jobqueue: python on the compute nodes (default: this interpreter; the venv must be on a shared file system)")
    log_directory: Optional[str] = Field(None, description="jobqueue: where the job scripts' stdout/stderr go")

    @field_validator("walltime", "max_walltime", mode="before")
    @classmethod
    def _hms(cls, v):
        if isinstance(v, int) and not isinstance(v, bool):   # YAML 1.1 reads 48:00:00 as 172800 (seconds)
            return format_hms(v)
        if v == "auto":
            return v
        parse_hms(v)
        return v

    @field_validator("memory")
    @classmethod
    def _mem(cls, v):
        if v == "auto":
            return v
        parse_bytes(v)
        return v


class ChainSettings(StrictModel):
    wall_s: Optional[int] = Field(None, ge=1, description="wall-time budget of one LAMMPS task submission [s]: the run stops at a thermo step, writes a restart and the task is resubmitted until done (None: no limit; on a jobqueue cluster the job's remaining wall time minus margin_s applies)")
    margin_s: int = Field(300, ge=0, description="time kept free before a job's end for the final restart and the next start-up [s]")
    max_stalled: int = Field(20, ge=1, description="stop when a task was resubmitted this many times in a row without progress")


class CostSettings(StrictModel):
    """Projection inputs (measured on this project's 2-core VM, docs/benchmarks.md)."""
    katom_steps_per_core_s: float = Field(6.03, gt=0, description="ReaxFF rate per core [katom-step/s]: dense 3,168-atom polyimide, 12.06 on 2 cores (docs/results/md/density_2x2x2_annealed); assumed per cluster core")
    parallel_efficiency: float = Field(0.8, gt=0, le=1, description="assumed MPI efficiency over a job's cores (not measured here)")
    memory_per_atom_kB: float = Field(63.3, gt=0, description="LAMMPS memory per atom [kB]: 200.5 MB for 3,168 ReaxFF atoms on one rank (measured)")
    memory_safety: float = Field(2.0, ge=1, description="factor on the per-atom memory (ghost shells of small subdomains, list growth)")
    rank_overhead_MB: float = Field(120.0, ge=0, description="memory of one rank's process without atoms (Python + LAMMPS library) [MB]")
    walltime_safety: float = Field(1.5, ge=1, description="factor on the projected task time for the requested wall time")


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
    restart_every: int = Field(2000, ge=0, description="write a checkpoint restart every N steps (0: only at the end of each run and when a chained run stops at its wall-time budget)")
    chain: ChainSettings = Field(default_factory=ChainSettings)
    cost: CostSettings = Field(default_factory=CostSettings)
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
    if os.environ.get("MDSPH_THREADS", "").isdigit() and int(os.environ["MDSPH_THREADS"]) > 0:
        return int(os.environ["MDSPH_THREADS"])          # mdsph --threads N overrides run.threads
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
