"""Progress reporting for long runs, on stderr; silent with ``quiet``.

On a terminal: a live line (rich) with the bar, the simulated time (or steps), the step rate,
the elapsed time and an ETA, redrawn 4 times a second. Not on a terminal (CI logs, batch
jobs, ``2> file``): one plain line every ``MDSPH_PROGRESS_INTERVAL`` seconds (default 10)
and one at the end, e.g.::

    simulate plate (TMC-SPH): 42.0%  t = 21 s of 50 s  1.23e+03 steps/s  elapsed 0:00:12  ETA 0:00:16

``MDSPH_PROGRESS=plain`` forces the plain lines on a terminal too. A ``poll`` callable (returning
``{"completed": ..., "step": ...}``) is sampled every 0.5 s by a background thread, so the
line stays current while the caller only reports between long compiled chunks. The rate and
the ETA come from the last ~30 s of samples (a sliding window), not from the run's start.
"""
from __future__ import annotations

import contextlib
import os
import sys
import threading
import time
from collections import deque
from typing import Callable, Iterator

from rich.console import Console
from rich.progress import BarColumn, Progress, TextColumn

console = Console(stderr=True, highlight=False)

#: seconds between plain progress lines when stderr is not a terminal
DEFAULT_INTERVAL_S = 10.0
_POLL_S = 0.5
_WINDOW_S = 30.0


class _Null:
    def update(self, *a, **k):
        pass

    def advance(self, *a, **k):
        pass


def _hms(seconds: float | None) -> str:
    if seconds is None or seconds != seconds or seconds == float("inf"):
        return "-:--:--"
    s = int(round(max(0.0, seconds)))
    return f"{s // 3600}:{s % 3600 // 60:02d}:{s % 60:02d}"


def _interval() -> float:
    try:
        return max(0.05, float(os.environ.get("MDSPH_PROGRESS_INTERVAL", DEFAULT_INTERVAL_S)))
    except ValueError:
        return DEFAULT_INTERVAL_S


class Reporter:
    """The state behind one progress line; ``update``/``advance`` are what callers use."""

    def __init__(self, description: str, total: float, unit: str, poll: Callable[[], dict] | None = None):
        self.description, self.total, self.unit, self.poll = description, float(total), unit, poll
        self.completed = 0.0
        self.step: int | None = None
        self.fields: dict[str, str] = {}
        self.t0 = time.monotonic()
        self._samples: deque = deque()
        self._lock = threading.Lock()

    # --------------------------------------------------------------- caller side
    def update(self, completed: float | None = None, description: str | None = None, step: int | None = None,
               **fields):
        with self._lock:
            if completed is not None:
                self.completed = float(completed)
            if description is not None:
                self.description = description
            if step is not None:
                self.step = int(step)
            for k, v in fields.items():
                self.fields[k] = str(v)
            self._sample()

    def advance(self, amount: float = 1.0):
        self.update(completed=self.completed + amount)

    # --------------------------------------------------------------- derived numbers
    def _sample(self):
        now = time.monotonic()
        self._samples.append((now, self.completed, self.step))
        while len(self._samples) > 2 and now - self._samples[0][0] > _WINDOW_S:
            self._samples.popleft()

    def rates(self) -> tuple[float | None, float | None]:
        """(completed units per s, steps per s) over the sliding window."""
        if len(self._samples) < 2:
            t_a, c_a = self.t0, 0.0
        else:
            t_a, c_a, _ = self._samples[0]
        t_b, c_b, _ = self._samples[-1] if self._samples else (time.monotonic(), 0.0, None)
        rate = (c_b - c_a) / (t_b - t_a) if t_b > t_a else None
        with_steps = [(t, s) for t, _, s in self._samples if s is not None]
        srate = None
        if len(with_steps) >= 2 and with_steps[-1][0] > with_steps[0][0]:
            srate = (with_steps[-1][1] - with_steps[0][1]) / (with_steps[-1][0] - with_steps[0][0])
        # no progress inside the window yet (a compiled chunk still running, or the first
        # samples of a fast run were taken before any step): the average since the start
        elapsed = (self._samples[-1][0] if self._samples else time.monotonic()) - self.t0
        if (not rate or rate <= 0) and self.completed > 0 and elapsed > 0:
            rate = self.completed / elapsed
        if (not srate or srate <= 0) and self.step and elapsed > 0:
            srate = self.step / elapsed
        return rate, srate

    def eta_s(self) -> float | None:
        rate, _ = self.rates()
        if self.completed >= self.total:
            return 0.0
        if not rate or rate <= 0:
            return None
        return (self.total - self.completed) / rate

    def text(self) -> str:
        """The plain line (without the bar)."""
        return f"{self.description}: {self.detail()}"

    def detail(self) -> str:
        """Everything after the description: percentage, where, fields, rate, times."""
        with self._lock:
            frac = self.completed / self.total if self.total > 0 else 1.0
            if self.unit == "s":
                where = f"t = {self.completed:.4g} s of {self.total:.4g} s"
            else:
                where = f"{self.completed:.0f}/{self.total:.0f} {self.unit}"
            parts = [f"{100 * frac:5.1f}%", where]
            parts += [f"{k} {v}" for k, v in self.fields.items()]
            rate, srate = self.rates()
            if srate is not None:
                parts.append(f"{srate:.3g} steps/s")
            elif self.step is not None:
                parts.append("- steps/s")
            elif rate is not None and self.unit != "s":
                parts.append(f"{rate:.3g} {self.unit}/s")
            elif rate is not None:
                parts.append(f"{rate:.3g} s simulated/s")
            parts.append(f"elapsed {_hms(time.monotonic() - self.t0)}")
            parts.append(f"ETA {_hms(self.eta_s())}")
            return "  ".join(parts)

    def poll_now(self):
        if self.poll is not None:
            try:
                self.update(**self.poll())
            except Exception:   # a poll must never break the run it reports on
                pass


@contextlib.contextmanager
def _ticking(loop: Callable[[], None], stop: threading.Event, rep: Reporter, final: Callable[[], None]):
    """Run ``loop`` in a daemon thread for the body; then stop it, poll once more and draw the
    final line with ``final``."""
    th = threading.Thread(target=loop, name="mdsph-progress", daemon=True)
    th.start()
    try:
        yield
    finally:
        stop.set()
        th.join(timeout=2.0)
        rep.poll_now()
        final()


@contextlib.contextmanager
def progress_bar(description: str, total: float, quiet: bool = False, *, unit: str | None = None,
                 poll: Callable[[], dict] | None = None) -> Iterator[Reporter | _Null]:
    """A progress line on stderr (see the module doc); a no-op when ``quiet``.

    ``unit``: "s" (simulated seconds), "steps", "tasks", ...; default "s" for a non-integer
    total, else "steps"."""
    if quiet:
        yield _Null()
        return
    if unit is None:
        unit = "steps" if float(total).is_integer() else "s"
    rep = Reporter(description, total, unit, poll)
    plain = os.environ.get("MDSPH_PROGRESS", "").lower() == "plain" or not console.is_terminal
    stop = threading.Event()

    if plain:
        interval = _interval()

        def loop():
            last = time.monotonic()
            while not stop.wait(min(_POLL_S, interval)):
                rep.poll_now()
                if time.monotonic() - last >= interval:
                    last = time.monotonic()
                    _plain(rep.text())

        with _ticking(loop, stop, rep, lambda: _plain(rep.text())):
            yield rep
        return

    columns = [TextColumn("[bold]{task.description}"), BarColumn(), TextColumn("{task.fields[line]}")]
    with Progress(*columns, console=console, transient=False, refresh_per_second=4) as p:
        tid = p.add_task(description, total=rep.total, line="")

        def push():
            p.update(tid, completed=rep.completed, description=rep.description, line=rep.detail())

        def loop():
            while not stop.wait(_POLL_S):
                rep.poll_now()
                push()

        with _ticking(loop, stop, rep, push):
            yield rep


def _plain(line: str) -> None:
    try:
        sys.stderr.write(line + "\n")
        sys.stderr.flush()
    except (OSError, ValueError):   # a closed or full stderr never fails the run
        pass


def info(msg: str, quiet: bool = False) -> None:
    if not quiet:
        console.print(msg)
