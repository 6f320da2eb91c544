"""SIGINT / SIGTERM for the stage commands (issue 13).

Raising from a signal handler is unsafe when the signal lands inside compiled (numba) code or
a garbage-collector callback: the exception then surfaces as a ``SystemError`` or is
"ignored" and lost. Inside a :func:`deferred` region (the time-marching loops of
``simulate``) the handler only records the signal, and the loop calls :func:`check` at every
chunk boundary, where the interrupt is raised cleanly; a second signal while one is pending
raises at once. Outside such a region the handler raises immediately (SIGINT:
KeyboardInterrupt, SIGTERM: :class:`Terminated`).
"""
from __future__ import annotations

import contextlib
import signal


class Terminated(KeyboardInterrupt):
    """SIGTERM, raised in the main thread so a run unwinds like Ctrl-C (exit 143)."""


_pending: int | None = None
_defer = 0


def _raise(signum: int):
    if signum == signal.SIGTERM:
        raise Terminated()
    raise KeyboardInterrupt()


def _handler(signum, frame):
    global _pending
    if _defer and _pending is None:
        _pending = signum
        return
    _pending = None
    _raise(signum)


def install() -> dict:
    """Install the handlers (main thread only); returns the previous ones for :func:`restore`."""
    old = {}
    for sig in (signal.SIGINT, signal.SIGTERM):
        try:
            old[sig] = signal.signal(sig, _handler)
        except ValueError:  # pragma: no cover - not the main thread
            pass
    return old


def restore(old: dict) -> None:
    for sig, h in old.items():
        try:
            signal.signal(sig, h)
        except (ValueError, TypeError):  # pragma: no cover
            pass


def check() -> None:
    """Raise the interrupt recorded inside a deferred region (call at safe points)."""
    global _pending
    if _pending is not None:
        s, _pending = _pending, None
        _raise(s)


@contextlib.contextmanager
def deferred():
    global _defer
    _defer += 1
    try:
        yield
    finally:
        _defer -= 1
    check()
