"""Distribute independent MD runs (seeds, temperatures): serial, local process pool (default)
or Dask (dask.distributed; dask-jobqueue for Slurm/PBS, imported lazily: ``pip install .[cluster]``).

A task may return :class:`Unfinished` (a chained run that stopped at its wall-time budget and
wrote a restart, :mod:`mdprops.chain`): it is resubmitted until it returns a result; a task
resubmitted ``run.chain.max_stalled`` times in a row without progress stops the stage.
"""
from __future__ import annotations

from concurrent.futures import ProcessPoolExecutor, as_completed
from dataclasses import dataclass
import multiprocessing as mp
import time
from typing import Any, Callable, Optional, Sequence

from mdsph.errors import MdsphError
from mdsph.progress import progress_bar

from .settings import RunSettings, choose_workers


@dataclass
class Unfinished:
    """A chained task stopped before its end step (restart written); resubmit it."""
    workdir: str
    step: int
    end: int
    progressed: bool = True


class _Resubmit:
    """Per-task bookkeeping: resubmission count and stall guard."""

    def __init__(self, settings: RunSettings, n: int):
        self.max_stalled = settings.chain.max_stalled
        self.stalled = [0] * n
        self.submissions = [0] * n

    def check(self, i: int, r: Any) -> bool:
        """True when task ``i`` must be resubmitted."""
        self.submissions[i] += 1
        if not isinstance(r, Unfinished):
            return False
        self.stalled[i] = 0 if r.progressed else self.stalled[i] + 1
        if self.stalled[i] >= self.max_stalled:
            raise MdsphError(f"{r.workdir}: resubmitted {self.stalled[i]} times without progress (step {r.step} of "
                             f"{r.end}); the wall-time budget (run.chain.wall_s / the job's wall time minus "
                             f"run.chain.margin_s) is too short to reach the next checkpoint (a thermo interval; conductivity: an averaging block)")
        return True


def _dask_client(settings: RunSettings, workers: int, n_tasks: int, work: Optional[tuple[int, int]], label: str):
    try:
        from dask.distributed import Client, LocalCluster
    except ImportError as exc:
        raise MdsphError(f"run.executor.kind: dask needs the 'distributed' package ({exc}); pip install .[cluster]") from None
    d = settings.executor.dask
    if d.scheduler_address:
        return Client(d.scheduler_address), None
    if d.cluster == "local":
        cluster = LocalCluster(n_workers=workers, threads_per_worker=1, processes=True, dashboard_address=None)
    else:
        from .cluster import make_cluster, plan_job

        if work is None:
            raise MdsphError(f"{label}: no job size known for a batch cluster")
        cluster = make_cluster(settings, plan_job(settings, *work), n_tasks, name=label.split()[0])
    return Client(cluster), cluster


def map_tasks(fn: Callable[[Any], Any], tasks: Sequence[Any], settings: RunSettings, *, label: str,
              quiet: bool = False, work: Optional[tuple[int, int]] = None,
              submissions: Optional[list[int]] = None) -> list[Any]:
    """Run ``fn(task)`` for every task; results in task order. ``fn`` must be a module-level
    function (picklable); each call typically launches one LAMMPS child process. A call that
    returns :class:`Unfinished` is resubmitted. ``work = (atoms, steps)`` of the largest task
    sizes batch jobs; ``submissions`` (a list) receives the number of submissions per task."""
    tasks = list(tasks)
    if not tasks:
        return []
    workers = choose_workers(settings, len(tasks))
    kind = settings.executor.kind
    results: list[Any] = [None] * len(tasks)
    book = _Resubmit(settings, len(tasks))
    with progress_bar(label, total=len(tasks), quiet=quiet, unit="tasks") as bar:
        if kind == "serial" or (kind == "process" and workers == 1):
            for i, t in enumerate(tasks):
                r = fn(t)
                while book.check(i, r):
                    r = fn(t)
                results[i] = r
                bar.advance()
        elif kind == "process":
            with ProcessPoolExecutor(max_workers=workers, mp_context=mp.get_context("spawn")) as pool:
                pending = {pool.submit(fn, t): i for i, t in enumerate(tasks)}
                while pending:
                    f = next(as_completed(pending))
                    i = pending.pop(f)
                    r = f.result()
                    if book.check(i, r):
                        pending[pool.submit(fn, tasks[i])] = i
                    else:
                        results[i] = r
                        bar.advance()
        else:
            from dask.distributed import as_completed as das_completed

            client, cluster = _dask_client(settings, workers, len(tasks), work, label)
            try:
                futs = client.map(fn, tasks, pure=False)
                index = {f.key: i for i, f in enumerate(futs)}
                ac = das_completed(futs)
                for f in ac:
                    i = index.pop(f.key)
                    r = f.result()
                    if book.check(i, r):
                        if not r.progressed:
                            time.sleep(min(30.0, 0.5 * book.stalled[i]))   # a job near its end: let it retire
                        g = client.submit(fn, tasks[i], pure=False)
                        index[g.key] = i
                        ac.add(g)
                    else:
                        results[i] = r
                        bar.advance()
            finally:
                client.close()
                if cluster is not None:
                    cluster.close()
    if submissions is not None:
        submissions[:] = book.submissions
    return results
