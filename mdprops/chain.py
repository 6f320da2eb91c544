"""Chained LAMMPS runs: checkpoints, resume after a kill, and wall-time-limited submissions.

One independent run (a tensile/bulk seed ...) lives in its own work directory. Its LAMMPS
input writes a checkpoint restart every ``run.restart_every`` steps and, when the submission
has a wall-time budget (``run.chain.wall_s``, or the job's remaining time from
``MDSPH_JOB_DEADLINE`` minus ``run.chain.margin_s``), LAMMPS' ``timer timeout`` stops the run at
the next thermo step past the budget; the input then writes a restart at that step and the
task returns :class:`~mdprops.executor.Unfinished`, which the executor resubmits (on a batch
cluster: to whichever job has time). The next submission reads the newest restart and
continues with ``run END upto start BEGIN stop END`` (so ``fix deform`` and ramps continue
exactly as in one run). Files of a chained run ``NAME``:

* ``NAME.in``: the input of an uninterrupted run without its output-only commands (identity: a
  finished run is reused, an unfinished one resumed, only when this input is unchanged);
  ``traj.K.dump``: the atom positions part K dumped (when a trajectory is asked for); ``NAME.pK.in/.log``: the submissions; ``chain.json``: their start
  steps; ``ckpt/NAME.<step>.restart``: checkpoints (the newest kept); ``done.json`` when done.

The thermo rows of the parts are stitched by :func:`chained_thermo`: each part's rows up to the
step the next part starts from, so every thermo step appears once and the row at a restart
step is the one computed inside the uninterrupted time loop (a resumed run's first row is
recomputed at setup; for ``fix deform`` that row belongs to the next box, see
``analysis.force_evaluation_lengths``).
"""
from __future__ import annotations

import json
import os
import shutil
import sys
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Callable, Optional, Sequence

import numpy as np

from mdsph.artefacts import atomic_write_json, atomic_write_text
from mdsph.errors import ConfigError

from .cluster import DEADLINE_ENV
from .engine import complete_step_range, read_thermo, run_input, thermo_or_none
from .executor import Unfinished
from .settings import RunSettings

TIMER_MARK = "# mdsph: wall-time budget"
RESTART_MARK = "{RESTART}"
PART_MARK = "{PART}"
#: end of a command that only writes output (dump, dump_modify): not part of the run's identity,
#: so a run started before a trajectory was asked for resumes with one (and the other way round)
OUTPUT_MARK = "# mdsph: output only"


def budget_s(settings: RunSettings) -> Optional[int]:
    """Wall-time budget of this submission [s]: ``run.chain.wall_s`` and/or the job's remaining
    time minus the margin; None: unlimited."""
    lim = settings.chain.wall_s
    dl = os.environ.get(DEADLINE_ENV)
    if dl:
        try:
            rem = int(float(dl) - time.time() - settings.chain.margin_s)
        except ValueError:
            rem = None
        if rem is not None:
            lim = rem if lim is None else min(lim, rem)
    return lim


def checkpoint_commands(name: str, restart_every: int) -> list[str]:
    return [f"restart {int(restart_every)} ckpt/{name}.*.restart"] if restart_every > 0 else []


def finish_commands(name: str, end: int, final: Sequence[str] = ()) -> list[str]:
    """After the (possibly timed-out) run: a restart when it stopped early, else the ``final``
    commands (outputs of a finished run); then the step reached."""
    if not final:
        return [f'if "$(step) < {int(end)}" then "write_restart ckpt/{name}.*.restart"',
                f'print "step $(step)" file {name}.step screen no']
    return [f'if "$(step) < {int(end)}" then "write_restart ckpt/{name}.*.restart" "jump SELF unfinished"',
            *final, "label unfinished", f'print "step $(step)" file {name}.step screen no']


def checkpoint_interval(restart_every: int, thermo_every: int) -> int:
    """``run.restart_every`` rounded up to a multiple of ``thermo_every``: a resumed run continues
    on the thermo grid only from a checkpoint on it (0 stays 0: no periodic checkpoints)."""
    if restart_every <= 0:
        return 0
    return -(-int(restart_every) // int(thermo_every)) * int(thermo_every)


def _checkpoints(wd: Path, name: str, begin: int, end: int) -> list[tuple[int, Path]]:
    out = []
    for p in (wd / "ckpt").glob(f"{name}.*.restart"):
        try:
            s = int(p.name[len(name) + 1:].split(".")[0])
        except ValueError:
            continue
        if begin < s < end:
            out.append((s, p))
    return sorted(out)


#: checkpoints known to be whole (``ckpt/verified.json``: file names)
VERIFIED = "verified.json"


def _read_verified(ckpt_dir: Path) -> set[str]:
    try:
        return set(json.loads((ckpt_dir / VERIFIED).read_text()))
    except (OSError, ValueError, TypeError):
        return set()


def mark_verified(ckpt_dir: Path, names) -> None:
    """Record checkpoint files as whole (kept with the earlier records of files that still exist)."""
    keep = {n for n in _read_verified(ckpt_dir) | set(names) if (ckpt_dir / n).is_file()}
    if keep or (ckpt_dir / VERIFIED).exists():
        atomic_write_json(ckpt_dir / VERIFIED, sorted(keep))


def _step_record(path: Optional[Path]) -> Optional[int]:
    try:
        text = path.read_text() if path is not None else ""
        return int(text.split()[1]) if text.endswith("\n") else None
    except (OSError, ValueError, IndexError):
        return None


def resume_point(ckpt_dir: Path, found: list[tuple[int, Path]], last_log: Optional[Path] = None,
                 last_start: Optional[int] = None, step_record: Optional[Path] = None,
                 usable: Callable[[int], bool] = lambda s: True) -> Optional[tuple[int, Path]]:
    """The newest checkpoint of ``found`` that is known to be whole and ``usable``; every
    checkpoint after it is deleted (it may have been cut by a kill, and the resumed run writes
    it again), and those kept are recorded in ``ckpt/verified.json``.

    LAMMPS writes restart files in place, so a kill while it writes one leaves a truncated
    file with the name of a good one. A checkpoint counts as whole when it is recorded as
    verified (its part exited normally, or an earlier resume proved it), when the last part's
    step record (printed after its final ``write_restart``) reaches it, when the last part
    (started at ``last_start``, log ``last_log``) printed a complete thermo row after it
    (LAMMPS writes a step's restart before its thermo row), or when it is the last part's
    start and that part printed a row (it was read whole). Only the last part's log counts for
    checkpoints after its start: each part deletes the checkpoints after its own start before
    it runs, so no older log can vouch for a file it may have overwritten."""
    verified = _read_verified(ckpt_dir)
    span = complete_step_range([last_log]) if last_log is not None else None
    top = span[1] if span else None
    recorded = _step_record(step_record)

    def whole(step: int, path: Path) -> bool:
        if path.name in verified or (recorded is not None and step <= recorded):
            return True
        if top is None or last_start is None:
            return False
        return top > step if step > last_start else (step == last_start and top >= step)

    trusted = [(st, p) for st, p in found if whole(st, p)]
    start = next((c for c in reversed(trusted) if usable(c[0])), None)
    s0 = start[0] if start is not None else -1
    for st, p in found:
        if st > s0:
            p.unlink(missing_ok=True)
    mark_verified(ckpt_dir, [p.name for st, p in trusted if st <= s0])
    return start


def _load_chain(wd: Path) -> list[dict]:
    try:
        return json.loads((wd / "chain.json").read_text())
    except (OSError, ValueError):
        return []


@dataclass
class ChainedRun:
    """Everything one chained run needs (plain data: it travels to pool/dask workers)."""
    workdir: str
    name: str
    script: str          # fresh start; contains TIMER_MARK before the run
    resume: str          # from a restart: contains RESTART_MARK and TIMER_MARK
    begin: int
    end: int
    thermo_every: int
    settings: dict
    threads: int
    info: dict
    grid: int = 0        # resume only from checkpoints at begin + multiples of grid (0: any)


@dataclass
class ChainSequence:
    """Chained runs done one after another in one task (e.g. a ramp, then a hold)."""
    runs: list


def _wipe(wd: Path, name: str) -> None:
    for p in list(wd.glob(f"{name}.p*.*")) + list(wd.glob("traj.*.dump")) + [wd / "chain.json", wd / "done.json",
                                                                              wd / f"{name}.step"]:
        if p.exists():
            p.unlink()
    shutil.rmtree(wd / "ckpt", ignore_errors=True)


def supersede_stale_run(wd: Path, name: str, new_input: str) -> Optional[str]:
    """Before a fresh start whose input differs from the one in ``wd``: move the old run's input,
    parts, chain record and checkpoints to ``wd/superseded/<UTC time>/`` (never delete them
    silently: a changed path spelling or an edited config must not cost hours of MD unseen) and
    return a warning naming the first line that differs; None when nothing was there."""
    inp = wd / f"{name}.in"
    if not inp.exists():
        return None
    old = inp.read_text()
    if old == new_input:
        return None
    # the input last: until it has moved, the directory still names the old run, so a kill in
    # the middle of the move is finished by the next run (never _wipe'd as a fresh start)
    moved = [p for p in list(wd.glob(f"{name}.p*.*")) + list(wd.glob("traj.*.dump")) + [wd / "chain.json", wd / "done.json",
                                                          wd / f"{name}.step", wd / "ckpt", inp] if p.exists()]
    dest = wd / "superseded" / time.strftime("%Y%m%dT%H%M%SZ", time.gmtime())
    dest.mkdir(parents=True, exist_ok=True)
    for p in moved:
        shutil.move(str(p), str(dest / p.name))
    ckpts = sorted((dest / "ckpt").glob("*.restart")) if (dest / "ckpt").is_dir() else []
    a, b = old.splitlines(), new_input.splitlines()
    line = next((i for i, (x, y) in enumerate(zip(a, b)) if x != y), min(len(a), len(b)))
    was = a[line] if line < len(a) else "<end of input>"
    now = b[line] if line < len(b) else "<end of input>"
    return (f"{wd}: the LAMMPS input differs from the one the earlier run there used (line {line + 1}: "
            f"was {was!r}, now {now!r}); starting afresh. The earlier run ({len(ckpts)} checkpoint(s)) "
            f"is kept in {dest}")


def strip_output_only(script: str) -> str:
    """``script`` without its output-only commands (lines ending in :data:`OUTPUT_MARK`)."""
    return "".join(ln for ln in script.splitlines(keepends=True) if not ln.rstrip().endswith(OUTPUT_MARK))


def identity(run: ChainedRun) -> str:
    """The input that identifies a run (``NAME.in``): the fresh script without the wall-time
    budget marker and without output-only commands (a trajectory dump does not change the
    dynamics, so adding or dropping one never voids a run's checkpoints)."""
    return strip_output_only(run.script.replace(TIMER_MARK + "\n", ""))


def run_part(run: ChainedRun, on_step: Optional[Callable[[int], None]] = None, deadline: Optional[float] = None):
    """One submission of a chained run: returns the work dir when the run is done, else
    :class:`Unfinished` (the executor resubmits it). ``deadline``: time.monotonic() by which this
    submission must stop (default: from :func:`budget_s`)."""
    from .done_markers import mark_done, task_done

    wd = Path(run.workdir)
    wd.mkdir(parents=True, exist_ok=True)
    base = identity(run)
    if task_done(wd, base, name=run.name):
        return str(wd)
    inp = wd / f"{run.name}.in"
    if not inp.exists() or inp.read_text() != base:
        note = supersede_stale_run(wd, run.name, base)
        if note:
            print(f"mdsph: warning: {note}", file=sys.stderr, flush=True)
        _wipe(wd, run.name)
        atomic_write_text(inp, base)
    settings = RunSettings.model_validate(run.settings)
    chain = _load_chain(wd)
    last = chain[-1] if chain else None
    stepfile = wd / f"{run.name}.step"
    newest = resume_point(wd / "ckpt", _checkpoints(wd, run.name, run.begin, run.end),
                          last_log=wd / f"{run.name}.p{last['part']}.log" if last else None,
                          last_start=last["start"] if last else None, step_record=stepfile,
                          usable=lambda st: not run.grid or (st - run.begin) % run.grid == 0)
    ck = [newest] if newest is not None else []
    start = ck[-1][0] if ck else run.begin
    if deadline is None:
        budget = budget_s(settings)
    else:
        budget = int(round(deadline - time.monotonic()))
    if budget is not None and budget < 1:
        return Unfinished(run.workdir, start, run.end, progressed=False)
    timer = f"timer timeout {int(budget)} every {int(run.thermo_every)}\n" if budget is not None else ""
    if ck:
        script = run.resume.replace(RESTART_MARK, f"ckpt/{ck[-1][1].name}")
    else:
        script = run.script
        chain = []            # nothing to continue from: a fresh run (earlier parts are void)
    part = max([e["part"] for e in _load_chain(wd)] + [-1]) + 1
    script = script.replace(TIMER_MARK + "\n", timer).replace(PART_MARK, str(part))
    chain.append({"part": part, "start": start})
    atomic_write_json(wd / "chain.json", chain)
    (wd / "ckpt").mkdir(exist_ok=True)
    if stepfile.exists():
        stepfile.unlink()
    run_input(script, wd, f"{run.name}.p{part}", settings, run.threads, on_step=on_step)
    # LAMMPS exited normally: every checkpoint there is whole (those after this part's start
    # are its own; the others were verified before it ran)
    mark_verified(wd / "ckpt", [p.name for _, p in _checkpoints(wd, run.name, run.begin, run.end + 1)])
    try:
        reached = int(stepfile.read_text().split()[1])
    except (OSError, ValueError, IndexError):
        raise ConfigError(f"{stepfile}: the run wrote no step record (see {wd / f'{run.name}.p{part}.log'})") from None
    cks = _checkpoints(wd, run.name, run.begin, run.end + 1)
    on_grid = [c for c in cks if not run.grid or (c[0] - run.begin) % run.grid == 0]
    keep = {p for _, p in cks[-1:] + on_grid[-1:]}
    for _, p in cks:
        if p not in keep:
            p.unlink()             # keep the newest checkpoint (and the newest on the grid) only: disk
    mark_verified(wd / "ckpt", [])
    if reached >= run.end:
        mark_done(wd, {**run.info, "parts": len(chain)})
        return str(wd)
    progressed = reached > start and (not run.grid or any(c[0] > start for c in on_grid))
    return Unfinished(run.workdir, reached, run.end, progressed=progressed)


def run_sequence(seq: ChainSequence):
    """One submission of a sequence: continues the first unfinished run and goes on to the next
    ones while the submission's budget lasts."""
    settings = RunSettings.model_validate(seq.runs[0].settings)
    b = budget_s(settings)
    deadline = None if b is None else time.monotonic() + b
    out = None
    for run in seq.runs:
        out = run_part(run, deadline=deadline)
        if isinstance(out, Unfinished):
            return out
    return out


def chained_thermo(workdir: Path, name: str = "run", cumulative: Sequence[str] = ()) -> dict[str, np.ndarray]:
    """The production run's thermo columns over all parts (each step once). ``cumulative``
    columns (a fix's running total that restarts at 0 in each part, e.g. ``f_mp``) get the
    previous parts' total at the restart step added."""
    wd = Path(workdir)
    chain = _load_chain(wd)
    if not chain:
        return read_thermo(wd / f"{name}.log", last_only=True)
    pieces: list[dict[str, np.ndarray]] = []
    for i, e in enumerate(chain):
        th = thermo_or_none(wd / f"{name}.p{e['part']}.log", last_only=True)
        if th is None:
            continue           # a part killed before its first row (or before its log existed)
        s = th["Step"]
        # the last part that printed anything (a part stopped by its budget before its first
        # new thermo row contributes nothing: the next part restarts from the same checkpoint)
        last = next((p for p in reversed(pieces) if len(p["Step"])), None)
        have = last is not None and last["Step"][-1] >= e["start"]
        sel = s > e["start"] if (i > 0 and have) else s >= e["start"]
        if i + 1 < len(chain):
            sel &= s <= chain[i + 1]["start"]
        piece = {k: v[sel] for k, v in th.items()}
        if i > 0 and cumulative:
            at = np.flatnonzero(last["Step"] == e["start"]) if last is not None else []
            if not len(at):
                raise ConfigError(f"{wd}: part {e['part']} starts at step {e['start']}, which no earlier part "
                                  f"printed; cannot continue the running totals {list(cumulative)}")
            for k in cumulative:
                piece[k] = piece[k] + last[k][at[-1]]
        pieces.append(piece)
    if not pieces:
        raise ConfigError(f"{wd}: no part of the run printed a thermo row")
    keys = [k for k in pieces[0] if all(k in p for p in pieces)]
    return {k: np.concatenate([p[k] for p in pieces]) for k in keys}


def chain_windows(workdir: Path) -> list[tuple[int, int, Optional[int]]]:
    """(part, start step, next part's start or None) of every part, in order."""
    chain = _load_chain(Path(workdir))
    return [(e["part"], e["start"], chain[i + 1]["start"] if i + 1 < len(chain) else None)
            for i, e in enumerate(chain)]


def parts_of(workdir: Path) -> int:
    return len(_load_chain(Path(workdir))) or 1
