"""Common machinery of every stage command: load + override + validate the config, prepare
the output directory, run, write the summary, turn user errors into one clear message.

Guarantees (docs/reliability.md):

- one advisory lock per output directory (``OUT/.mdsph.lock``, ``flock``): a second run into
  the same directory is refused at once (exit 6), whatever HDF5's own locking does;
- a manifest (``OUT/.mdsph-manifest.json``) lists the files the stage wrote and the files that
  were there before it (``foreign``); ``--force`` replaces only the former, never a user's file;
- overwriting a finished run (``--force``) stages the new run in ``OUT/.mdsph-staging-<pid>``
  (inside ``--out``) and swaps it in only when it completed, so a crash or a write failure
  part-way leaves the old run whole;
- SIGINT (exit 130) and SIGTERM (exit 143) unwind like an error: the resumable state
  (checkpoint, partial trajectory) is kept and the same command resumes; SIGXFSZ is ignored so
  a file-size limit becomes an EFBIG error (exit 4) instead of a crash;
- stale temporary files of an earlier, killed run are removed (under the lock) before a run.
"""
from __future__ import annotations

import errno
import json
import os
import re
import shutil
import signal
import time
from pathlib import Path
from typing import Callable

import typer

from mdsph.artefacts import SUMMARY_NAME, atomic_write_json, check_writable, prepare_out_dir, write_summary
from mdsph.config import load_config
from mdsph.errors import InstabilityError, MdsphError, OutputDirError, OutputWriteError, as_interrupt
from mdsph.progress import console
from mdsph.safeio import LOCK_NAME, OutDirLock, check_out_arg, safe_subpath
from mdsph.signals import Terminated
from mdsph import signals as _signals

MANIFEST_NAME = ".mdsph-manifest.json"
STAGING_PREFIX = ".mdsph-staging-"
TRASH_PREFIX = ".mdsph-old-"
FAILED_NAME = ".mdsph-failed"
#: the record of a ``--force`` swap in progress (finished by the next run if this one is killed)
SWAP_NAME = ".mdsph-swap.json"
#: names the machinery keeps in an output directory (never in a manifest, never foreign)
INTERNAL = (LOCK_NAME, MANIFEST_NAME, SWAP_NAME)
#: temporary files of mdsph.artefacts.atomic_path (tempfile.mkstemp: ".<name>.<8 chars>.tmp")
_TMP_RE = re.compile(r"^\..+\.[A-Za-z0-9_]{8}\.tmp$")
_IO_ERRNOS = {errno.ENOSPC, errno.EFBIG, errno.EDQUOT, errno.EIO, errno.EROFS}
_IO_TEXT = ("No space left", "File too large", "errno = 28", "errno = 27", "Disk quota", "write failed",
            "File write failed", "Can't write data", "file write failed")


#: set by ``mdsph --print-config``: print the resolved config and exit before any work
PRINT_CONFIG = False


def _print_config(resolved: dict) -> None:
    import yaml

    typer.echo(yaml.safe_dump(json.loads(json.dumps(resolved, default=str)), sort_keys=False).rstrip())
    raise typer.Exit(0)


def default_out(stage: str, config: Path) -> Path:
    return Path("runs") / stage / Path(config).stem


def fail(msg: str, code: int = 2):
    console.print(f"[bold red]error:[/] {msg}", markup=True, highlight=False, soft_wrap=True)
    raise typer.Exit(code)




# ---------------------------------------------------------------------------- manifest
def _is_internal(rel: str) -> bool:
    first = rel.split("/", 1)[0]
    return first in INTERNAL or first.startswith((STAGING_PREFIX, TRASH_PREFIX, FAILED_NAME))


def _listing(root: Path) -> list[str]:
    out = []
    if not root.is_dir():
        return out
    for dirpath, dirnames, filenames in os.walk(root):
        rel_dir = os.path.relpath(dirpath, root)
        if rel_dir != "." and _is_internal(rel_dir.replace(os.sep, "/")):
            dirnames[:] = []
            continue
        for name in filenames:
            rel = name if rel_dir == "." else f"{rel_dir}/{name}".replace(os.sep, "/")
            if not _is_internal(rel):
                out.append(rel)
    return sorted(out)


def read_manifest(out: Path) -> dict | None:
    p = out / MANIFEST_NAME
    if not p.is_file() or p.is_symlink():
        return None
    try:
        doc = json.loads(p.read_text())
    except (OSError, ValueError):
        return None
    return doc if isinstance(doc, dict) and doc.get("schema") == "mdsph.manifest" else None


def _legacy_written(out: Path) -> list[str]:
    """A finished run from before manifests: the summary and the files it lists."""
    try:
        doc = json.loads((out / SUMMARY_NAME).read_text())
        files = [f["path"] for f in doc.get("files", []) if isinstance(f, dict) and "path" in f]
    except (OSError, ValueError, TypeError):
        files = []
    return [SUMMARY_NAME] + [f for f in files if not Path(f).is_absolute() and ".." not in Path(f).parts]


def _write_manifest(out: Path, stage: str, foreign: list[str], written: list[str] | None) -> None:
    atomic_write_json(out / MANIFEST_NAME, {"schema": "mdsph.manifest", "stage": stage,
                                            "foreign": foreign, "written": written})


def _refuse_links(out: Path) -> None:
    """No symbolic link anywhere below --out: a planted link would make a write land outside."""
    for dirpath, dirnames, filenames in os.walk(out):
        for name in dirnames + filenames:
            p = Path(dirpath) / name
            if p.is_symlink():
                raise OutputDirError(f"{p}: is a symbolic link inside the output directory (to "
                                     f"{os.readlink(p)}); mdsph never writes through links -- remove it or "
                                     f"choose another --out")


def _clean_stale(out: Path) -> None:
    """Remove temporary files and staging dirs of earlier killed runs (we hold the lock), and
    the checkpoint a run killed between its summary and its clean-up left in a finished dir."""
    _finish_swap(out)
    try:
        done = json.loads((out / SUMMARY_NAME).read_text()).get("status") == "complete"
    except (OSError, ValueError, AttributeError):
        done = False
    if done:
        for name in ("checkpoint.h5", ".particles.h5.partial"):
            p = out / name
            if p.is_symlink():
                continue
            if p.is_file():
                p.unlink()
            elif p.is_dir():              # the trajectory journal
                shutil.rmtree(p, ignore_errors=True)
    for entry in out.iterdir():
        if entry.name.startswith((STAGING_PREFIX, TRASH_PREFIX)) and entry.is_dir() and not entry.is_symlink():
            shutil.rmtree(entry, ignore_errors=True)
    for dirpath, dirnames, filenames in os.walk(out):
        dirnames[:] = [d for d in dirnames if not d.startswith((STAGING_PREFIX, TRASH_PREFIX))]
        for name in filenames:
            if _TMP_RE.match(name):
                try:
                    os.unlink(os.path.join(dirpath, name))
                except OSError:
                    pass


def _swap_in(staging: Path, out_dir: Path, old_written: list[str], new_written: list[str], stage: str,
             foreign: list[str]) -> None:
    """Replace the old run's files (and only those) with the staged run's; summary last. The
    swap is a sequence of renames, so it is recorded first (``.mdsph-swap.json``): a run killed
    in the middle of it is finished by the next run under the lock (:func:`_finish_swap`), so
    the directory ends with the new finished run, never with neither."""
    rec = {"staging": staging.name, "trash": f"{TRASH_PREFIX}{os.getpid()}", "old_written": old_written,
           "new_written": new_written, "stage": stage, "foreign": foreign}
    atomic_write_json(out_dir / SWAP_NAME, rec)
    _complete_swap(out_dir, rec)


def _finish_swap(out: Path) -> None:
    """Finish the ``--force`` swap a killed run left (its new run was complete before it began)."""
    j = out / SWAP_NAME
    if not j.is_file() or j.is_symlink():
        return
    try:
        rec = json.loads(j.read_text())
        ok = (str(rec["staging"]).startswith(STAGING_PREFIX) and str(rec["trash"]).startswith(TRASH_PREFIX)
              and all("/" not in rec[k] and ".." not in rec[k] for k in ("staging", "trash")))
        for rel in [*rec["old_written"], *rec["new_written"]]:
            safe_subpath(out, rel)                      # never a move outside --out
        staging = out / rec["staging"]
    except (OSError, ValueError, KeyError, TypeError, MdsphError):
        ok = False
    if not ok:
        j.unlink()
        return
    if staging.is_dir() and not staging.is_symlink():
        _complete_swap(out, rec)
    else:
        j.unlink()


def _complete_swap(out_dir: Path, rec: dict) -> None:
    """The renames of a swap, each done only if still needed (so a second pass finishes the
    first): the old run's files to the trash (the old summary first: the directory is then
    "unfinished"), the staged files in (the summary last), the manifest, then the clean-up."""
    staging, trash = out_dir / rec["staging"], out_dir / rec["trash"]
    old_written, new_written = rec["old_written"], rec["new_written"]
    trash.mkdir(exist_ok=True)
    new = set(new_written)
    for rel in [SUMMARY_NAME] + [f for f in old_written if f != SUMMARY_NAME]:
        src = out_dir / rel
        if (src.is_file() or src.is_symlink()) and (rel not in new or (staging / rel).exists()):
            dst = trash / rel
            dst.parent.mkdir(parents=True, exist_ok=True)
            os.replace(src, dst)
    for rel in [f for f in new_written if f != SUMMARY_NAME] + [SUMMARY_NAME]:
        if not (staging / rel).exists():
            continue                                   # moved in by the pass a kill interrupted
        dst = out_dir / rel
        dst.parent.mkdir(parents=True, exist_ok=True)
        if dst.is_symlink():
            dst.unlink()
        os.replace(staging / rel, dst)
    # directories the old run created and left empty
    for rel in sorted({str(Path(f).parent) for f in old_written if "/" in f}, key=len, reverse=True):
        d = out_dir / rel
        try:
            d.rmdir()
        except OSError:
            pass
    _write_manifest(out_dir, rec["stage"], rec["foreign"], new_written)
    shutil.rmtree(trash, ignore_errors=True)
    shutil.rmtree(staging, ignore_errors=True)
    (out_dir / SWAP_NAME).unlink(missing_ok=True)


# ---------------------------------------------------------------------------- errors
def _io_error(exc: BaseException) -> bool:
    if isinstance(exc, OSError) and exc.errno in _IO_ERRNOS:
        return True
    return isinstance(exc, OSError) and any(t in str(exc) for t in _IO_TEXT)


def _io_message(exc: BaseException, out_dir: Path) -> str:
    what = {errno.ENOSPC: "the disk is full", errno.EFBIG: "a file-size limit was reached",
            errno.EDQUOT: "the disk quota is exhausted", errno.EROFS: "the file system is read-only"}.get(
        getattr(exc, "errno", None), "an I/O error")
    if getattr(exc, "errno", None) is None:
        text = str(exc)
        what = ("the disk is full" if "No space" in text or "errno = 28" in text else
                "a file-size limit was reached" if "too large" in text or "errno = 27" in text else what)
    return (f"{out_dir}: writing the outputs failed: {what} ({exc}); nothing was marked complete and the "
            f"previous state is kept (a resumable run resumes when the same command is re-run)")


def _quiet_hdf5_teardown() -> None:
    """After a failed write h5py reports 'Exception ignored in ObjectID.__dealloc__' for every
    object it frees; those are consequences of the I/O error the stage reports in one message."""
    import sys

    default = sys.unraisablehook
    if getattr(default, "_mdsph", False):        # installed already (in-process callers)
        return

    def hook(u):
        if isinstance(u.exc_value, (RuntimeError, OSError)) and any(t in str(u.exc_value) for t in _IO_TEXT):
            return
        default(u)

    hook._mdsph = True
    sys.unraisablehook = hook


# ---------------------------------------------------------------------------- the stage
def run_stage(stage: str, config: Path, model, runner: Callable, *, out: Path | None,
              overrides: list[str], quiet: bool, force: bool, resume: bool = False) -> dict:
    """``runner(cfg, resolved, out_dir, config_path, quiet)`` returns
    ``{"results": ..., "files": [...], "inputs": [...], "after_summary": [callables]}``."""
    t0 = time.perf_counter()
    try:
        check_out_arg(out)
    except MdsphError as exc:
        fail(str(exc), exc.exit_code)
    out_dir = Path(out) if out is not None else default_out(stage, config)
    created = not out_dir.exists()
    lock = None
    old_handlers = {}
    _quiet_hdf5_teardown()
    sig_handlers = _signals.install()
    try:
        if hasattr(signal, "SIGXFSZ"):
            old_handlers[signal.SIGXFSZ] = signal.signal(signal.SIGXFSZ, signal.SIG_IGN)
    except ValueError:  # pragma: no cover - not the main thread (in-process callers)
        pass
    try:
        try:
            cfg, resolved = load_config(config, model, overrides)
            if PRINT_CONFIG:
                _print_config(resolved)
            check_writable(out_dir)
            if out_dir.is_symlink() and not out_dir.is_dir():
                raise OutputDirError(f"{out_dir}: is a dangling symbolic link; choose another --out")
            if out_dir.exists() and not out_dir.is_dir():
                raise OutputDirError(f"{out_dir}: exists and is not a directory; choose another --out")
            try:
                out_dir.mkdir(parents=True, exist_ok=True)
            except OSError as exc:
                raise OutputDirError(f"{out_dir}: output directory cannot be created ({exc.strerror})") from None
            if not out_dir.is_dir():
                raise OutputDirError(f"{out_dir}: exists and is not a directory; choose another --out")
            lock = OutDirLock(out_dir).acquire()
            _refuse_links(out_dir)
            _clean_stale(out_dir)
            prepare_out_dir(out_dir, force=force, resume=resume)
        except MdsphError as exc:
            if lock is None:
                fail(str(exc), exc.exit_code)
            raise
        return _run_locked(stage, config, runner, cfg, resolved, out_dir, created, quiet, force, resume, t0)
    except MdsphError as exc:
        _cleanup(None, created, out_dir)
        fail(str(exc), exc.exit_code)
    except KeyboardInterrupt as exc:         # before the run started (loading, locking)
        raise typer.Exit(143 if isinstance(exc, Terminated) else 130)
    finally:
        if lock is not None:
            lock.release()
            if created and out_dir.is_dir() and not _listing(out_dir) and not (out_dir / SUMMARY_NAME).exists():
                shutil.rmtree(out_dir, ignore_errors=True)
        _signals.restore(sig_handlers)
        for sig, h in old_handlers.items():
            try:
                signal.signal(sig, h)
            except (ValueError, TypeError):  # pragma: no cover
                pass


def _run_locked(stage, config, runner, cfg, resolved, out_dir: Path, created, quiet, force, resume, t0):
    old_manifest = read_manifest(out_dir)
    finished = (out_dir / SUMMARY_NAME).exists()
    if old_manifest is not None:
        old_written = old_manifest.get("written") or []
        known = set(old_written)
        if old_manifest.get("written") is None:       # an unfinished run: its files are its own
            known = set()
        foreign = sorted({f for f in old_manifest.get("foreign", []) if (out_dir / f).exists()} |
                         ({f for f in _listing(out_dir) if f not in known} if old_manifest.get("written") is not None
                          else set()))
    else:
        old_written = _legacy_written(out_dir) if finished else []
        foreign = [f for f in _listing(out_dir) if f not in old_written]
    if old_manifest is None or old_manifest.get("written") is None or not finished:
        _write_manifest(out_dir, stage, foreign, old_manifest.get("written") if old_manifest else None)
    staging = None
    run_dir = out_dir
    if force and not resume and finished:
        # (a stage that resumes in place, like `study`, passes resume=True and is not staged)
        staging = out_dir / f"{STAGING_PREFIX}{os.getpid()}"
        shutil.rmtree(staging, ignore_errors=True)
        staging.mkdir()
        run_dir = staging
    try:
        payload = runner(cfg, resolved, run_dir, str(config), quiet)
        path = write_summary(run_dir, schema=f"mdsph.{stage}", config=resolved, config_path=str(config),
                             inputs=payload.get("inputs", []), results=payload["results"],
                             wall_time_s=time.perf_counter() - t0, files=payload.get("files", []))
        for fn in payload.pop("after_summary", []) or []:
            fn()
        new_written = [f for f in _listing(run_dir) if staging is not None or f not in foreign]
        if staging is not None:
            _swap_in(staging, out_dir, old_written, new_written, stage, foreign)   # writes the manifest
            path = out_dir / SUMMARY_NAME
        else:
            _write_manifest(out_dir, stage, foreign, new_written)
    except InstabilityError as exc:
        write_summary(run_dir, schema=f"mdsph.{stage}", config=resolved, config_path=str(config),
                      inputs=[], results={"diagnostic": str(exc)}, wall_time_s=time.perf_counter() - t0,
                      status="unstable")
        where = run_dir
        if staging is not None:   # keep the finished run; the failed attempt goes beside it, inside --out
            where = out_dir / FAILED_NAME
            shutil.rmtree(where, ignore_errors=True)
            os.replace(staging, where)
        else:
            _write_manifest(out_dir, stage, foreign, [f for f in _listing(out_dir) if f not in foreign])
        fail(f"{exc}\n(diagnostic and last good outputs kept in {where})", exc.exit_code)
    except MdsphError:
        _cleanup(staging, created, out_dir)
        raise
    except KeyboardInterrupt as exc:
        _cleanup(staging, False, out_dir)
        term = isinstance(exc, Terminated)
        console.print(f"[yellow]{'terminated' if term else 'interrupted'}[/]: re-run the same command to resume")
        raise typer.Exit(143 if term else 130)
    except typer.Exit:
        raise
    except Exception as exc:
        _cleanup(staging, False, out_dir)
        ki = as_interrupt(exc)
        if ki is not None:                  # a signal that landed inside compiled code
            term = isinstance(ki, Terminated)
            console.print(f"[yellow]{'terminated' if term else 'interrupted'}[/]: re-run the same command to resume")
            raise typer.Exit(143 if term else 130)
        if _io_error(exc):
            err = OutputWriteError(_io_message(exc, out_dir))
            console.print(f"[bold red]error:[/] {err}", markup=True, highlight=False, soft_wrap=True)
            # HDF5 cannot be torn down cleanly after a failed write (it may crash at exit while
            # flushing): leave now; the kernel releases the lock, the staging dir is gone already
            import sys

            sys.stdout.flush()
            sys.stderr.flush()
            os._exit(err.exit_code)
        if os.environ.get("MDSPH_DEBUG"):
            raise
        fail(f"internal error in stage '{stage}' ({type(exc).__name__}: {exc}); this is a bug, please report "
             f"it (MDSPH_DEBUG=1 shows the traceback)", 1)
    if not quiet:
        console.print(f"[green]{stage} done[/]: {path}")
    return payload


def _cleanup(staging: Path | None, created: bool, out_dir: Path) -> None:
    if staging is not None:
        shutil.rmtree(staging, ignore_errors=True)
    if created and out_dir.is_dir() and not _listing(out_dir):
        for name in (MANIFEST_NAME,):
            (out_dir / name).unlink(missing_ok=True)
