"""Threading defaults for numba kernels on small shared machines.

numba's OpenMP pool either spins between parallel regions (fast hand-over, but a spinning
thread steals the core from whatever else runs there) or sleeps (each region then pays a
wake-up). Measured on the 2-core machine (docs/benchmarks.md, coupled step, 2 threads):

* idle machine: sleeping threads cost ~1.3 ms of wake-ups per coupled step (2.8 ms vs
  1.5 ms with spinning): two threads were no faster than one;
* the other core busy (an MD run): spinning made the step 1.7-3x slower (5.7-9.6 ms vs
  3.0-3.4 ms sleeping); the notes record a 25x collapse with unbounded spinning.

So the policy is chosen when the package is imported, before numba starts its pool:
``MDSPH_WAIT_POLICY`` = ``auto`` (default) samples the machine's CPU use for 50 ms and
spins (bounded: ``GOMP_SPINCOUNT`` = 1e6, a few ms, then the threads sleep) only when the
cores are free, otherwise sleeps (``OMP_WAIT_POLICY=passive``); ``spin`` and ``passive``
force one. A user's own ``OMP_WAIT_POLICY`` / ``GOMP_SPINCOUNT`` always wins.
``MDSPH_THREADS`` (``mdsph --threads N``) sets the thread count, over ``numerics.threads``;
NUMBA_NUM_THREADS caps it.
"""
import os

from mdsph.cpu import SPIN_COUNT
from mdsph.cpu import others_busy as _others_busy

WAIT_POLICY = "user"     # what was chosen: spin / passive / user (set by the environment)


def _choose_wait_policy() -> str:
    if "OMP_WAIT_POLICY" in os.environ or "GOMP_SPINCOUNT" in os.environ:
        return "user"
    mode = os.environ.get("MDSPH_WAIT_POLICY", "auto").lower()
    threads = int(os.environ.get("NUMBA_NUM_THREADS", os.cpu_count() or 1))
    if mode not in ("auto", "spin", "passive"):
        mode = "auto"
    if mode == "passive" or threads <= 1 or (mode == "auto" and _others_busy(threads)):
        os.environ["OMP_WAIT_POLICY"] = "passive"
        os.environ.setdefault("KMP_BLOCKTIME", "0")
        return "passive"
    os.environ["GOMP_SPINCOUNT"] = SPIN_COUNT
    return "spin"


if "MDSPH_THREADS" in os.environ and "NUMBA_NUM_THREADS" not in os.environ:
    os.environ["NUMBA_NUM_THREADS"] = os.environ["MDSPH_THREADS"]
WAIT_POLICY = _choose_wait_policy()


def set_threads(n: int | None) -> int:
    """Set the numba thread count (None: all cores numba sees). Returns the count in use."""
    import numba

    if os.environ.get("MDSPH_THREADS", "").isdigit() and int(os.environ["MDSPH_THREADS"]) > 0:
        n = int(os.environ["MDSPH_THREADS"])            # mdsph --threads N overrides numerics.threads
    if n is None:
        n = numba.config.NUMBA_NUM_THREADS
    n = max(1, min(int(n), numba.config.NUMBA_NUM_THREADS))
    numba.set_num_threads(n)
    return n
