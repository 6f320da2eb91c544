"""Figures off the critical path: a forked worker process imports matplotlib while the solver
runs (the import and the first figure cost more than the paper plate's whole integration)
and draws the figures it is sent; ``finish()`` waits until every figure is on disk, so a
run's files are complete when it returns, as before.

``start()`` at the beginning of a run; ``draw(name, *args)`` calls ``sphsolver.plots.<name>``
in the worker (or here when no worker runs: ``MDSPH_PLOT_WORKER=off``, no fork on the
platform, or the worker died); ``finish()`` re-raises the first error a figure raised.
"""
from __future__ import annotations

import os
import sys

_worker = None   # [process, connection, jobs sent]


def _serve(conn, parent_end, parent_pid):  # pragma: no cover - runs in the child
    import signal

    parent_end.close()          # else our copy keeps the pipe open when the parent dies (no EOF)

    signal.signal(signal.SIGTERM, signal.SIG_DFL)   # the parent's handlers raise; here: just stop
    signal.signal(signal.SIGINT, signal.SIG_IGN)    # Ctrl-C goes to the parent, which stops us
    try:
        from . import plots
    except Exception as exc:  # matplotlib missing or broken: report at the first job
        plots, err = None, exc
    else:
        err = None
    errors = []

    def draw_all(jobs):
        for name, args, kwargs in jobs:
            try:
                if plots is None:
                    raise err
                getattr(plots, name)(*args, **kwargs)
            except Exception as exc:
                errors.append(f"{name}: {type(exc).__name__}: {exc}")

    while True:
        try:
            while not conn.poll(1.0):
                if os.getppid() != parent_pid:      # the parent died (SIGKILL): stop
                    os._exit(0)
            jobs, done = [], False
            # the jobs sent together (a run's figures come in a burst at its end): one batch
            while True:
                job = conn.recv()
                if job is None:
                    done = True
                    break
                jobs.append(job)
                if not conn.poll(GATHER_S):
                    break
        except (EOFError, OSError):
            break
        _draw_batch(jobs, draw_all, errors)
        if done:
            conn.send(errors)
            break
    conn.close()
    os._exit(0)


#: how long the worker waits for the next figure of a burst before it draws what it has [s]
GATHER_S = 0.05


def _draw_batch(jobs, draw_all, errors) -> None:  # pragma: no cover - runs in the child
    """Draw a batch of figures; two or more are split with a forked helper (matplotlib is
    already imported here, so the fork costs ~ms) when a second core is there: the main
    process only waits at the end of a run, so the figures then have both cores."""
    if len(jobs) < 2 or (os.cpu_count() or 1) < 2:
        draw_all(jobs)
        return
    half = len(jobs) // 2
    mine, theirs = jobs[:half], jobs[half:]
    try:
        r, w = os.pipe()
        pid = os.fork()
    except OSError:
        draw_all(jobs)
        return
    if pid == 0:                         # helper: draw its half, report the errors, exit
        os.close(r)
        errors.clear()
        draw_all(theirs)
        with os.fdopen(w, "w") as f:
            f.write("\0".join(errors))
        os._exit(0)
    os.close(w)
    draw_all(mine)
    with os.fdopen(r) as f:
        reported = f.read()
    _, status = os.waitpid(pid, 0)
    if status != 0:                      # the helper died: draw its half here
        draw_all(theirs)
    elif reported:
        errors.extend(reported.split("\0"))


def start() -> bool:
    """Fork the worker (once per run), before the run opens any file (an HDF5 file open across
    the fork would keep its lock in the child). Returns whether one runs."""
    global _worker
    if _worker is not None and not _worker[2] and _worker[0].is_alive():
        return True                     # started earlier for this run (pipeline.runners) and still idle
    _stop()                             # a worker left by a run that failed after its integration
    if os.environ.get("MDSPH_PLOT_WORKER", "on").lower() in ("off", "0", "no") or not hasattr(os, "fork"):
        return False
    if "matplotlib" in sys.modules:     # already paid in this process: draw here
        return False
    import multiprocessing as mp

    try:
        ctx = mp.get_context("fork")
        parent, child = ctx.Pipe()
        proc = ctx.Process(target=_serve, args=(child, parent, os.getpid()), daemon=True, name="mdsph-plots")
        proc.start()
        child.close()
    except (OSError, ValueError):
        return False
    _worker = [proc, parent, []]
    return True


def draw(name: str, *args, **kwargs) -> None:
    if _worker is not None:
        try:
            _worker[1].send((name, args, kwargs))
            _worker[2].append((name, args, kwargs))
            return
        except (OSError, EOFError, BrokenPipeError):
            _stop()
    from . import plots

    getattr(plots, name)(*args, **kwargs)


def _stop():
    global _worker
    if _worker is not None:
        proc, conn, _ = _worker
        _worker = None
        try:
            conn.close()
        finally:
            if proc.is_alive():
                proc.terminate()
            proc.join(5)


def finish() -> None:
    """Wait for every figure sent; raise if one failed."""
    global _worker
    if _worker is None:
        return
    proc, conn, jobs = _worker
    _worker = None
    errors = None
    try:
        conn.send(None)
        errors = conn.recv()
    except (OSError, EOFError):
        pass
    finally:
        conn.close()
        proc.join(30)
        if proc.is_alive():
            proc.terminate()
    if errors is None:                  # the worker died: draw everything here
        from . import plots

        for name, args, kwargs in jobs:
            getattr(plots, name)(*args, **kwargs)
        return
    if errors:
        raise RuntimeError("figures failed: " + "; ".join(errors))


def abandon() -> None:
    """Stop the worker without waiting (a run that failed or was interrupted)."""
    _stop()
