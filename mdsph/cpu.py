"""Is the machine free for our threads? Shared by the SPH solver's numba pool
(sphsolver/_threads.py) and the LAMMPS runs' OpenMP wait policy (mdprops/settings.py).

Spinning OpenMP threads hand work over fast on free cores but steal a busy core from whatever
runs there; sleeping threads pay a wake-up per parallel region (docs/benchmarks.md measures
both for the SPH step and for ReaxFF).
"""
from __future__ import annotations

import os
import time

SPIN_COUNT = "1000000"   # GOMP_SPINCOUNT for a bounded spin: a few ms, then the threads sleep


def cpu_sample() -> tuple[float, float, float] | None:
    """(wall clock [s], the machine's busy CPU time [s], this process's CPU time [s]); None
    without psutil. Two samples give the other processes' use: :func:`others_between`."""
    try:
        import psutil
    except ImportError:  # pragma: no cover - psutil is a dependency
        return None
    ct = psutil.cpu_times()
    busy = sum(getattr(ct, k, 0.0) for k in ("user", "nice", "system", "irq", "softirq", "steal"))
    own = psutil.Process().cpu_times()
    return time.perf_counter(), busy, own.user + own.system


def others_between(a, b) -> float | None:
    """Cores' worth of CPU the other processes used between two :func:`cpu_sample` s."""
    if a is None or b is None or b[0] <= a[0]:
        return None
    return max(0.0, ((b[1] - a[1]) - (b[2] - a[2])) / (b[0] - a[0]))


#: taken when mdsph is first imported (the console script imports it first): the thread policy
#: measures the other processes over the start-up instead of sleeping for its sample
FIRST_SAMPLE = cpu_sample()


def others_cores(interval_s: float = 0.05, since_import: bool = False) -> float | None:
    """Cores' worth of CPU used by other processes over at least ``interval_s`` (the machine's
    busy time minus this process's); ``since_import``: over the time since mdsph was imported,
    sleeping only for what is missing of ``interval_s``. None without psutil."""
    start = FIRST_SAMPLE if since_import and FIRST_SAMPLE is not None else cpu_sample()
    if start is None:
        return None
    wait = interval_s - (time.perf_counter() - start[0])
    if wait > 0:
        time.sleep(wait)
    return others_between(start, cpu_sample())


def others_busy(threads: int, used: float | None = None) -> bool:
    """True if other processes use more than half a core of the ones ``threads`` threads need
    (CPU use sampled for 50 ms, or ``used`` cores already measured)."""
    used = others_cores() if used is None else used
    if used is None:
        return True
    ncpu = os.cpu_count() or 1
    return used > max(0.5, ncpu - threads + 0.5)
