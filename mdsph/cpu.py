"""Is the machine free for our threads? Shared by the SPH solver's numba pool
(sphsolver/_threads.py) and the LAMMPS runs' OpenMP wait policy (mdprops/settings.py).

Spinning OpenMP threads hand work over fast on free cores but steal a busy core from whatever
runs there; sleeping threads pay a wake-up per parallel region (docs/benchmarks.md measures
both for the SPH step and for ReaxFF).
"""
from __future__ import annotations

import os

SPIN_COUNT = "1000000"   # GOMP_SPINCOUNT for a bounded spin: a few ms, then the threads sleep


def others_cores(interval_s: float = 0.05) -> float | None:
    """Cores' worth of CPU used by other processes, sampled over ``interval_s`` while this one
    sleeps (so its own use is not counted); None without psutil."""
    try:
        import psutil
    except ImportError:  # pragma: no cover - psutil is a dependency
        return None
    return psutil.cpu_percent(interval=interval_s) / 100.0 * (os.cpu_count() or 1)


def others_busy(threads: int, used: float | None = None) -> bool:
    """True if other processes use more than half a core of the ones ``threads`` threads need
    (CPU use sampled for 50 ms, or ``used`` cores already measured)."""
    used = others_cores() if used is None else used
    if used is None:
        return True
    ncpu = os.cpu_count() or 1
    return used > max(0.5, ncpu - threads + 0.5)
