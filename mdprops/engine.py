"""Run LAMMPS inputs (Python module in a child process, or the ``lmp`` executable, optionally
under an MPI launcher) and read their thermo output with ``lammps.formats``."""
from __future__ import annotations

import os
import re
import subprocess
import sys
import time
from pathlib import Path
from typing import Callable, Optional

import numpy as np

from mdsph.errors import InstabilityError, MdsphError

from .lammps_env import lmp_executable, load_libmpi, mpiexec_executable, subprocess_env
from .settings import RunSettings, choose_wait_policy


class LammpsError(MdsphError):
    """A LAMMPS run failed (message carries LAMMPS' own error line)."""


class NoThermoOutput(LammpsError):
    """A log holds no complete thermo row."""


_UNSTABLE = ("Lost atoms", "Out of range atoms", "Non-numeric", "Bond atoms missing", "QEq convergence failed",
             "Neighbor list overflow", "Too many neighbor bins")
_STEP = re.compile(r"^\s*(\d+)\s+[-+0-9.eE]")


def command_line(infile: Path, log: Path, settings: RunSettings, threads: int) -> list[str]:
    launcher = list(settings.launcher)
    if launcher and launcher[0] == "mpiexec":
        launcher[0] = mpiexec_executable()
    if settings.engine == "lmp":
        cmd = [str(lmp_executable()), "-in", str(infile), "-log", str(log), "-screen", "none", "-nocite"]
        if settings.omp_styles:
            cmd += ["-sf", "omp", "-pk", "omp", str(threads)]
    else:
        cmd = [sys.executable, "-m", "mdprops.lammps_run", str(infile), str(log), str(threads),
               "1" if settings.omp_styles else "0"]
    return launcher + cmd


def _tail_lines(log: Path, nbytes: int) -> Optional[list[str]]:
    """The complete lines in the last ``nbytes`` of ``log`` (the last line may still be being
    written: dropped); None when it cannot be read."""
    try:
        with open(log, "rb") as fh:
            fh.seek(0, os.SEEK_END)
            fh.seek(max(0, fh.tell() - nbytes))
            lines = fh.read().decode(errors="replace").splitlines()
    except OSError:
        return None
    return lines[:-1] if lines else []


def last_step(log: Path) -> Optional[int]:
    """Last thermo step printed in ``log`` (cheap tail read; for progress)."""
    tail = _tail_lines(log, 4096)
    if tail is None:
        return None
    for line in reversed(tail):
        m = _STEP.match(line)
        if m:
            return int(m.group(1))
    return None


def last_thermo(log: Path) -> Optional[dict[str, float]]:
    """The last complete thermo row of ``log`` by column name (``Step``, ``Temp``, ``Press``,
    ``Density``...; LAMMPS units of the input), or None before the first row (for progress)."""
    lines = _tail_lines(log, 65536)
    if lines is None:
        return None
    heads = [i for i, ln in enumerate(lines) if ln.split()[:1] == ["Step"]]
    if not heads:
        return None
    keys = lines[heads[-1]].split()
    for ln in reversed(lines[heads[-1] + 1:]):
        w = ln.split()
        if len(w) == len(keys):
            try:
                return dict(zip(keys, map(float, w)))
            except ValueError:
                continue
    return None


def run_input(script: str, workdir: Path, name: str, settings: RunSettings, threads: int,
              on_step: Optional[Callable[[int], None]] = None) -> Path:
    """Write ``workdir/name.in``, run it, return the log path. Raises LammpsError/InstabilityError."""
    workdir = Path(workdir)
    workdir.mkdir(parents=True, exist_ok=True)
    infile, log = workdir / f"{name}.in", workdir / f"{name}.log"
    infile.write_text(script)
    if log.exists():
        log.unlink()
    load_libmpi()
    cmd = command_line(infile.resolve(), log.resolve(), settings, threads)
    errpath = workdir / f"{name}.stderr"
    t0 = time.monotonic()
    with open(errpath, "w") as err:
        proc = subprocess.Popen(cmd, cwd=workdir, env=subprocess_env(threads, *choose_wait_policy(settings, threads)),
                                stdout=subprocess.DEVNULL, stderr=err,
                                preexec_fn=_die_with_parent_hook())
        try:
            while proc.poll() is None:
                try:
                    proc.wait(timeout=0.25)     # returns as soon as LAMMPS exits
                except subprocess.TimeoutExpired:
                    pass
                if on_step is not None:
                    s = last_step(log)
                    if s is not None:
                        on_step(s)
                if settings.timeout_s and time.monotonic() - t0 > settings.timeout_s:
                    proc.kill()
                    proc.wait()
                    raise LammpsError(f"{infile}: LAMMPS run exceeded run.timeout_s = {settings.timeout_s:g} s")
        except BaseException:
            if proc.poll() is None:
                proc.kill()
                proc.wait()
            raise
    if proc.returncode != 0:
        msg = _error_message(log, errpath)
        if any(key in msg for key in _UNSTABLE):
            raise InstabilityError(f"{infile}: the MD run went unstable: {msg} (log: {log})")
        raise LammpsError(f"{infile}: LAMMPS failed (exit {proc.returncode}): {msg} (log: {log})")
    return log


def _error_message(log: Path, errpath: Path) -> str:
    lines: list[str] = []
    for p in (log, errpath):
        try:
            lines += [ln.strip() for ln in p.read_text(errors="replace").splitlines() if "ERROR" in ln]
        except OSError:
            pass
    return lines[-1] if lines else "no error message (see the log and .stderr next to the input)"


def read_thermo_runs(log: Path) -> list[dict[str, np.ndarray]]:
    """Thermo rows of every ``run``/``minimize`` in a log, parsed by ``lammps.formats.LogFile``."""
    load_libmpi()
    from lammps.formats import LogFile

    lf = LogFile(str(log))
    runs = []
    for run in lf.runs:
        n = min((len(v) for v in run.values()), default=0)
        if n:
            runs.append({k: np.asarray(list(v)[:n], dtype=float) for k, v in run.items()})
    tail = unterminated_run(log)
    if tail is not None:
        runs.append(tail)
    if not runs:
        raise NoThermoOutput(f"{log}: no thermo output found")
    return runs


def unterminated_run(log: Path) -> Optional[dict[str, np.ndarray]]:
    """Thermo rows of a run that never finished (killed/interrupted: no 'Loop time' line), which
    ``LogFile`` drops; those rows are still valid trajectory samples for a resumed segment."""
    lines = _complete_lines(log)
    heads = [i for i, ln in enumerate(lines) if ln.split()[:1] == ["Step"]]
    loops = [i for i, ln in enumerate(lines) if ln.startswith("Loop time of")]
    if not heads or (loops and loops[-1] > heads[-1]):
        return None
    keys = lines[heads[-1]].split()
    rows = []
    for ln in lines[heads[-1] + 1:]:
        w = ln.split()
        if len(w) != len(keys):
            break
        try:
            rows.append([float(x) for x in w])
        except ValueError:
            break
    if not rows:
        return None
    arr = np.asarray(rows)
    return {k: arr[:, i] for i, k in enumerate(keys)}


def thermo_or_none(log: Path, last_only: bool = False) -> Optional[dict[str, np.ndarray]]:
    """:func:`read_thermo`, or None for a log that is missing or holds no complete thermo row
    (a part killed before its first row: it contributes nothing)."""
    try:
        return read_thermo(log, last_only=last_only)
    except (FileNotFoundError, NoThermoOutput):
        return None


def _complete_lines(log: Path) -> list[str]:
    """The lines of ``log`` without a last one cut by a kill (no newline: "1234.5678" -> "12"
    would parse as a row)."""
    text = Path(log).read_text(errors="replace")
    lines = text.splitlines()
    return lines[:-1] if lines and not text.endswith("\n") else lines


def complete_step_range(logs) -> Optional[tuple[int, int]]:
    """(smallest, largest) ``Step`` of the complete thermo rows (newline-terminated, every
    column a number) in ``logs`` (missing ones skipped); None if there is none. LAMMPS writes a
    step's restart file before its thermo row (``Output::write``: dumps, restart, thermo), so a
    row at a step after a checkpoint's proves that the checkpoint was written whole."""
    lo = best = None
    for log in logs:
        try:
            lines = _complete_lines(log)
        except OSError:
            continue
        ncol = None
        for ln in lines:
            w = ln.split()
            if w[:1] == ["Step"]:
                ncol = len(w)
                continue
            if ncol is None or len(w) != ncol:
                continue
            try:
                vals = [float(x) for x in w]
            except ValueError:
                continue
            step = int(vals[0])
            best = step if best is None else max(best, step)
            lo = step if lo is None else min(lo, step)
    return None if best is None else (lo, best)


def _die_with_parent_hook() -> Optional[Callable[[], None]]:
    """Linux: a ``preexec_fn`` that makes the child get SIGKILL when the thread that started it
    dies (``prctl(PR_SET_PDEATHSIG)``), so a LAMMPS run never outlives an mdsph killed with
    SIGKILL and goes on writing into a work directory whose lock is free (a resume would start
    a second LAMMPS there). libc is loaded here, in the parent: the child only calls it."""
    if not sys.platform.startswith("linux"):
        return None
    try:
        import ctypes
        import signal

        prctl = ctypes.CDLL(None, use_errno=True).prctl
    except Exception:  # pragma: no cover - no libc symbol
        return None
    sig = int(signal.SIGKILL)
    return lambda: prctl(1, sig, 0, 0, 0)      # PR_SET_PDEATHSIG = 1


def read_thermo(log: Path, last_only: bool = False) -> dict[str, np.ndarray]:
    """Thermo columns of a log: all runs concatenated (columns common to all runs), or only the last run."""
    runs = read_thermo_runs(log)
    if last_only:
        return runs[-1]
    keys = [k for k in runs[0] if all(k in r for r in runs)]
    return {k: np.concatenate([r[k] for r in runs]) for k in keys}


def read_chunks(path: Path):
    """Chunk-averaged output (``fix ave/chunk``) via ``lammps.formats.AvgChunkFile``."""
    load_libmpi()
    from lammps.formats import AvgChunkFile

    return AvgChunkFile(str(path))
