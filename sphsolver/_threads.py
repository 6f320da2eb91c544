"""Threading defaults for numba kernels on small shared machines.

numba's OpenMP pool either spins between parallel regions (fast hand-over, but a spinning
thread steals the core from whatever else runs there) or sleeps (each region then pays a
wake-up). Measured on the 2-core machine (docs/benchmarks.md, coupled step, 2 threads):

* idle machine: sleeping threads cost ~1.3 ms of wake-ups per coupled step (2.8 ms vs
  1.5 ms with spinning): two threads were no faster than one;
* the other core busy (an MD run): spinning made the step 1.7-3x slower (5.7-9.6 ms vs
  3.0-3.4 ms sleeping); the notes record a 25x collapse with unbounded spinning.

So the policy is chosen when the package is imported, before numba starts its pool:
``MDSPH_WAIT_POLICY`` = ``auto`` (default) samples the other processes' CPU use (over the
start-up since mdsph was imported, at least 50 ms: no sleep when the CLI runs) and
spins (bounded: ``GOMP_SPINCOUNT`` = 1e6, a few ms, then the threads sleep) only when the
cores are free, otherwise sleeps (``OMP_WAIT_POLICY=passive``); ``spin`` and ``passive``
force one. A user's own ``OMP_WAIT_POLICY`` / ``GOMP_SPINCOUNT`` always wins.
``MDSPH_THREADS`` (``mdsph --threads N``) sets the thread count, over ``numerics.threads``;
NUMBA_NUM_THREADS caps it.
"""
import os

from mdsph.cpu import SPIN_COUNT
from mdsph.cpu import cpu_sample as _cpu_sample
from mdsph.cpu import others_busy as _others_busy
from mdsph.cpu import others_cores as _others_cores

WAIT_POLICY = "user"     # what was chosen: spin / passive / user (set by the environment)
#: other processes' CPU use [cores] sampled at import (None: not sampled); the adaptive thread
#: count starts from it, so the start-up (operator build, stability estimate) does not run a
#: thread on a core that a competitor holds before the governor's first decision
OTHERS_AT_START: float | None = None


def _choose_wait_policy() -> str:
    global OTHERS_AT_START
    OTHERS_AT_START = _others_cores(since_import=True)   # over the start-up: no sleep in the CLI
    if "OMP_WAIT_POLICY" in os.environ or "GOMP_SPINCOUNT" in os.environ:
        return "user"
    mode = os.environ.get("MDSPH_WAIT_POLICY", "auto").lower()
    try:
        threads = int(os.environ.get("NUMBA_NUM_THREADS", "") or os.cpu_count() or 1)
    except ValueError:
        threads = os.cpu_count() or 1       # numba reports a bad NUMBA_NUM_THREADS itself
    if mode not in ("auto", "spin", "passive"):
        mode = "auto"
    if mode == "passive" or threads <= 1 or (mode == "auto" and _others_busy(threads, OTHERS_AT_START)):
        os.environ["OMP_WAIT_POLICY"] = "passive"
        os.environ.setdefault("KMP_BLOCKTIME", "0")
        return "passive"
    os.environ["GOMP_SPINCOUNT"] = SPIN_COUNT
    return "spin"


def env_threads() -> int | None:
    """The thread count of ``MDSPH_THREADS`` (``mdsph --threads N``); None when unset or empty.
    Anything else than a positive integer is refused with one message (it used to reach numba
    as NUMBA_NUM_THREADS and fail there as an internal error)."""
    raw = os.environ.get("MDSPH_THREADS", "").strip()
    if not raw:
        return None
    if raw.isdigit() and int(raw) > 0:
        return int(raw)
    from mdsph.errors import ConfigError

    raise ConfigError(f"environment variable MDSPH_THREADS={raw!r}: must be a positive integer "
                      f"(the thread count), or unset")


if env_threads() is not None and "NUMBA_NUM_THREADS" not in os.environ:
    os.environ["NUMBA_NUM_THREADS"] = str(env_threads())
WAIT_POLICY = _choose_wait_policy()


def initial_threads(max_threads: int, others: float | None) -> int:
    """The adaptive start: all ``max_threads`` unless other processes hold more than half a core
    of them, then the cores left free (at least 1), as :class:`ThreadGovernor` would decide."""
    ncpu = os.cpu_count() or 1
    if others is None or max_threads <= 1 or others <= 0.5 + (ncpu - max_threads):
        return max_threads
    return max(1, min(max_threads, int(ncpu - others + 0.5)))


def set_threads(n: int | None) -> int:
    """Set the numba thread count (None: adaptive, all cores numba sees unless others are busy
    at the start: :func:`initial_threads`). Returns the count in use."""
    import numba

    if env_threads() is not None:
        n = env_threads()                               # mdsph --threads N overrides numerics.threads
    if n is None:
        n = initial_threads(numba.config.NUMBA_NUM_THREADS, OTHERS_AT_START)
    n = max(1, min(int(n), numba.config.NUMBA_NUM_THREADS))
    numba.set_num_threads(n)
    return n


class ThreadGovernor:
    """Re-decides the numba thread count during a run, so it never spins against other work.

    ``update()`` (called from the drivers' progress callbacks; it does nothing within
    ``interval_s`` of the last decision) compares the machine's CPU time with this process's
    over the last interval: other processes' use = busy CPU time of the machine - ours. With
    more than ``drop_at`` cores' worth of other work among the cores our threads need, the
    count drops to the cores left free (at least 1): a thread that must share a core with a
    CPU-bound process makes every parallel region wait for it (and a spinning one steals
    that core). It rises again when the others use less than ``rise_at`` cores. Changes are
    counted and the thread-seconds recorded for the summary (``stats()``)."""

    def __init__(self, max_threads: int, interval_s: float = 0.5, drop_at: float = 0.5, rise_at: float = 0.3,
                 enabled: bool = True, current: int | None = None):
        import time

        self.max = max(1, int(max_threads))
        self.interval = interval_s
        self.drop_at, self.rise_at = drop_at, rise_at
        self.enabled = enabled and self.max > 1
        self.current = self.max if current is None else max(1, min(self.max, int(current)))
        self.changes = 0
        self.thread_seconds = {}
        self._clock = time.perf_counter
        self._t_last = self._clock()
        self._sample = self._read()

    @staticmethod
    def _read():
        sample = _cpu_sample()
        return None if sample is None else sample[1:]

    def others_cores(self, now_sample, dt: float) -> float | None:
        if self._sample is None or now_sample is None or dt <= 0:
            return None
        busy = now_sample[0] - self._sample[0]
        own = now_sample[1] - self._sample[1]
        return max(0.0, (busy - own) / dt)

    def update(self) -> int:
        now = self._clock()
        dt = now - self._t_last
        if not self.enabled or dt < self.interval:
            return self.current
        sample = self._read()
        others = self.others_cores(sample, dt)
        self.thread_seconds[self.current] = self.thread_seconds.get(self.current, 0.0) + dt
        self._t_last, self._sample = now, sample
        if others is None:
            return self.current
        ncpu = os.cpu_count() or 1
        free = ncpu - others
        want = self.current
        if others > self.drop_at + (ncpu - self.max) and self.current > 1:
            want = max(1, min(self.max, int(free + 0.5)))
        elif self.current < self.max and others < self.rise_at + (ncpu - self.max):
            want = min(self.max, max(1, int(free + 0.5)))
        if want != self.current:
            import numba

            numba.set_num_threads(want)
            self.current = want
            self.changes += 1
        return self.current

    def stats(self) -> dict:
        now = self._clock()
        secs = dict(self.thread_seconds)
        secs[self.current] = secs.get(self.current, 0.0) + (now - self._t_last)
        return {"adaptive": self.enabled, "max_threads": self.max, "changes": self.changes,
                "final_threads": self.current,
                "seconds_at_thread_count": {str(k): round(v, 3) for k, v in sorted(secs.items())}}
