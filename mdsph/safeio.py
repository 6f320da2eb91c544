"""Hardened input reading and output-directory safety (issue 13).

Reading (every config and every artefact/card goes through :func:`read_input_text`):

- only regular files (a FIFO, a device such as ``/dev/zero``, a directory are refused
  without blocking: the file is opened ``O_NONBLOCK`` and checked with ``fstat``);
- at most :data:`MAX_INPUT_BYTES` bytes;
- UTF-8 only (the message names the byte offset of the first bad byte).

YAML (:func:`load_yaml_text`): duplicate keys are errors, and the *expanded* size of the
document (aliases counted every time they are used) and its nesting depth are bounded, so an
alias bomb is refused in milliseconds. JSON (:func:`load_json_text`): duplicate keys are errors.

Writing (:func:`safe_subpath`, :func:`ensure_subdir`, :func:`exclusive_create`,
:class:`OutDirLock`): every path a stage writes is resolved inside its output directory, no
component below the output directory may be a symlink, fixed-name temporary files are created
``O_EXCL | O_NOFOLLOW`` (a planted link makes the create fail instead of being followed), and an
advisory ``flock`` on ``OUT/.mdsph.lock`` keeps two runs out of one directory (independent of
HDF5's own file locking, which clusters often disable with ``HDF5_USE_FILE_LOCKING=FALSE``).
"""
from __future__ import annotations

import json
import os
import re
import stat
from pathlib import Path
from typing import Any

import yaml

from .errors import ArtefactError, ConfigError, LockedError, OutputDirError

#: largest config or artefact file read (bytes)
MAX_INPUT_BYTES = 16 * 1024 * 1024
#: largest expanded YAML/JSON document (nodes, aliases counted at every use)
MAX_NODES = 1_000_000
#: deepest nesting of a YAML/JSON document
MAX_DEPTH = 64

LOCK_NAME = ".mdsph.lock"

#: names that end up in file or HDF5 group names (scene, probe, study names)
SAFE_NAME_RE = re.compile(r"^[A-Za-z0-9][A-Za-z0-9_.+-]{0,99}$")
SAFE_NAME_HELP = ("1-100 characters from A-Z a-z 0-9 _ . + -, starting with a letter or digit "
                  "(no '/', '..', spaces or control characters: it becomes part of file names)")


def check_safe_name(value: str) -> str:
    if not isinstance(value, str) or not SAFE_NAME_RE.match(value) or ".." in value:
        raise ValueError(f"not a usable name; use {SAFE_NAME_HELP}")
    return value


# ------------------------------------------------------------------------------ reading
def read_input_bytes(path: Path | str, error=ConfigError, what: str = "file",
                     max_bytes: int = MAX_INPUT_BYTES) -> bytes:
    """Bytes of a regular file, refusing FIFOs, devices, directories and oversized files
    without blocking. Raises ``error`` naming the path."""
    path = Path(path)
    try:
        fd = os.open(path, os.O_RDONLY | os.O_NONBLOCK | getattr(os, "O_CLOEXEC", 0))
    except FileNotFoundError:
        raise error(f"{path}: {what} not found") from None
    except IsADirectoryError:
        raise error(f"{path}: is a directory, expected a {what}") from None
    except OSError as exc:
        raise error(f"{path}: cannot read ({exc.strerror})") from None
    try:
        st = os.fstat(fd)
        if stat.S_ISDIR(st.st_mode):
            raise error(f"{path}: is a directory, expected a {what}")
        if not stat.S_ISREG(st.st_mode):
            kind = "a FIFO" if stat.S_ISFIFO(st.st_mode) else (
                "a device" if stat.S_ISCHR(st.st_mode) or stat.S_ISBLK(st.st_mode) else "not a regular file")
            raise error(f"{path}: is {kind}; a {what} must be a regular file")
        if st.st_size > max_bytes:
            raise error(f"{path}: {st.st_size} bytes is larger than the {max_bytes} bytes a {what} may have")
        chunks, total = [], 0
        while True:
            chunk = os.read(fd, 1 << 20)
            if not chunk:
                break
            total += len(chunk)
            if total > max_bytes:
                raise error(f"{path}: larger than the {max_bytes} bytes a {what} may have")
            chunks.append(chunk)
        return b"".join(chunks)
    except OSError as exc:
        raise error(f"{path}: cannot read ({exc.strerror})") from None
    finally:
        os.close(fd)


def read_input_text(path: Path | str, error=ConfigError, what: str = "file",
                    max_bytes: int = MAX_INPUT_BYTES) -> str:
    data = read_input_bytes(path, error, what, max_bytes)
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise error(f"{path}: not UTF-8 text (byte 0x{data[exc.start]:02x} at offset {exc.start}); "
                    f"save the {what} as UTF-8") from None


class _UniqueKeyLoader(yaml.SafeLoader):
    """SafeLoader that rejects duplicate mapping keys."""

    def construct_mapping(self, node, deep=False):
        if isinstance(node, yaml.MappingNode):
            self.flatten_mapping(node)
            seen: dict = {}
            for key_node, _ in node.value:
                key = self.construct_object(key_node, deep=deep)
                try:
                    hash(key)
                except TypeError:
                    raise yaml.constructor.ConstructorError(
                        None, None, f"unhashable key {key!r}", key_node.start_mark) from None
                if key in seen:
                    first = seen[key]
                    raise yaml.constructor.ConstructorError(
                        None, None, f"duplicate key {key!r} (first at line {first.line + 1})",
                        key_node.start_mark)
                seen[key] = key_node.start_mark
        return super().construct_mapping(node, deep=deep)


def _bounded_compose(loader: yaml.SafeLoader, path) -> Any:
    """Compose the node graph, then bound its expanded size and depth before constructing."""
    node = loader.get_single_node()
    if node is None:
        return None
    sizes: dict[int, int] = {}
    depths: dict[int, int] = {}

    def measure(n, depth):
        key = id(n)
        if key in sizes:
            # shared (alias) node: its expansion counts again, depth from here
            if depth + depths[key] > MAX_DEPTH:
                raise ConfigError(f"{path}: YAML nested deeper than {MAX_DEPTH} levels")
            return sizes[key], depths[key]
        if depth > MAX_DEPTH:
            raise ConfigError(f"{path}: YAML nested deeper than {MAX_DEPTH} levels")
        if isinstance(n, yaml.MappingNode):
            children = [c for kv in n.value for c in kv]
        elif isinstance(n, yaml.SequenceNode):
            children = list(n.value)
        else:
            children = []
        size, sub = 1, 0
        for c in children:
            s, d = measure(c, depth + 1)
            size += s
            sub = max(sub, d + 1)
            if size > MAX_NODES:
                raise ConfigError(f"{path}: YAML expands to more than {MAX_NODES} values "
                                  f"(an alias bomb?); refused")
        sizes[key], depths[key] = size, sub
        return size, sub

    measure(node, 0)
    return loader.construct_document(node)


def load_yaml_text(text: str, path: Path | str) -> Any:
    loader = _UniqueKeyLoader(text)
    try:
        return _bounded_compose(loader, path)
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        where = f" at line {mark.line + 1}, column {mark.column + 1}" if mark else ""
        problem = getattr(exc, "problem", None) or str(exc).splitlines()[0]
        raise ConfigError(f"{path}: malformed YAML{where}: {problem}") from None
    except RecursionError:
        raise ConfigError(f"{path}: YAML nested too deeply") from None
    finally:
        loader.dispose()


def load_json_text(text: str, path: Path | str, error=ArtefactError) -> Any:
    def pairs(items):
        out = {}
        for k, v in items:
            if k in out:
                raise error(f"{path}: duplicate key {k!r} in JSON")
            out[k] = v
        return out

    try:
        return json.loads(text, object_pairs_hook=pairs)
    except RecursionError:
        raise error(f"{path}: JSON nested too deeply") from None


# ------------------------------------------------------------------------------ writing
def check_out_arg(out: Path | str | None) -> None:
    if out is not None and str(out).strip() == "":
        raise OutputDirError("--out '': an empty output directory name is not allowed "
                             "(give a directory, or '.' for the working directory)")


def _inside(root: Path, p: Path) -> bool:
    try:
        p.relative_to(root)
        return True
    except ValueError:
        return False


def safe_subpath(out: Path | str, rel: str | Path) -> Path:
    """``out / rel`` after checking it stays inside ``out`` and follows no symlink below it."""
    out = Path(out)
    rel = Path(rel)
    if rel.is_absolute() or any(part in ("..", "") for part in rel.parts):
        raise OutputDirError(f"{out}: refusing to write '{rel}' (absolute or '..' path)")
    root = out.resolve()
    cur = out
    for part in rel.parts:
        cur = cur / part
        if cur.is_symlink():
            raise OutputDirError(f"{cur}: is a symbolic link; refusing to write through it "
                                 f"(remove it, or choose another --out)")
    target = out / rel
    if not _inside(root, target.resolve()):
        raise OutputDirError(f"{target}: resolves outside the output directory {out}; refused")
    return target


def ensure_subdir(out: Path | str, rel: str) -> Path:
    d = safe_subpath(out, rel)
    d.mkdir(parents=True, exist_ok=True)
    if d.is_symlink() or not d.is_dir():
        raise OutputDirError(f"{d}: is not a plain directory; refusing to write into it")
    return d


def exclusive_create(path: Path | str) -> Path:
    """Create ``path`` empty with ``O_EXCL | O_NOFOLLOW`` after removing what is there
    (a stale file or a planted link: the link itself is removed, never its target)."""
    path = Path(path)
    if path.is_symlink() or path.exists():
        if path.is_dir() and not path.is_symlink():
            raise OutputDirError(f"{path}: is a directory; refusing to replace it")
        path.unlink()
    fd = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_EXCL | getattr(os, "O_NOFOLLOW", 0), 0o666)
    os.close(fd)
    return path


#: lock fds this process holds; a forked child closes its copies at once (register_at_fork), so
#: a helper process (the plot worker, a process pool) that outlives a killed run never keeps
#: its output directory locked (a flock lasts while any copy of the descriptor is open)
_HELD_LOCK_FDS: set[int] = set()


def _close_lock_fds_in_child() -> None:  # pragma: no cover - runs in forked children
    for fd in list(_HELD_LOCK_FDS):
        try:
            os.close(fd)
        except OSError:
            pass
    _HELD_LOCK_FDS.clear()


if hasattr(os, "register_at_fork"):
    os.register_at_fork(after_in_child=_close_lock_fds_in_child)


class OutDirLock:
    """Advisory exclusive lock on ``OUT/.mdsph.lock`` (``fcntl.flock``) for the length of a run."""

    def __init__(self, out: Path | str):
        self.out = Path(out)
        self.path = self.out / LOCK_NAME
        self.fd: int | None = None

    def acquire(self) -> "OutDirLock":
        import fcntl

        if self.path.is_symlink():
            raise OutputDirError(f"{self.path}: is a symbolic link; refusing to use it as a lock file")
        try:
            fd = os.open(self.path, os.O_RDWR | os.O_CREAT | getattr(os, "O_NOFOLLOW", 0) |
                         getattr(os, "O_CLOEXEC", 0), 0o666)
        except OSError as exc:
            raise OutputDirError(f"{self.out}: output directory is not writable ({exc.strerror})") from None
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            holder = ""
            try:
                holder = os.pread(fd, 64, 0).decode(errors="replace").strip()
            except OSError:
                pass
            os.close(fd)
            raise LockedError(f"{self.out}: another mdsph run{f' (pid {holder})' if holder else ''} is writing "
                              f"into this output directory; wait for it or choose another --out") from None
        os.ftruncate(fd, 0)
        os.pwrite(fd, f"{os.getpid()}\n".encode(), 0)
        self.fd = fd
        _HELD_LOCK_FDS.add(fd)
        return self

    def release(self) -> None:
        if self.fd is not None:
            import fcntl

            try:
                os.ftruncate(self.fd, 0)
                fcntl.flock(self.fd, fcntl.LOCK_UN)
            finally:
                _HELD_LOCK_FDS.discard(self.fd)
                os.close(self.fd)
                self.fd = None

    def __enter__(self):
        return self.acquire()

    def __exit__(self, *exc):
        self.release()


#: room kept free beyond a write's own size (HDF5 metadata, chunk index, a temporary copy)
ROOM_MARGIN_BYTES = 256 * 1024


def ensure_room(path: Path | str, need_bytes: float, file_size: float = 0.0) -> None:
    """Raise OutputWriteError (exit 4) *before* a write that would hit the file-size limit
    (``ulimit -f``) or fill the disk: HDF5 cannot recover cleanly from a failed write, so the
    trajectory and checkpoint writers ask first. ``file_size``: the file's current size."""
    import resource

    from .errors import OutputWriteError

    path = Path(path)
    need = float(need_bytes) + ROOM_MARGIN_BYTES
    soft, _ = resource.getrlimit(resource.RLIMIT_FSIZE)
    if soft != resource.RLIM_INFINITY and file_size + need > soft:
        raise OutputWriteError(f"{path}: writing about {need_bytes:.3g} more bytes (file now {file_size:.3g} bytes) "
                               f"would pass the file-size limit of {soft} bytes (ulimit -f)")
    try:
        st = os.statvfs(path.parent if not path.is_dir() else path)
    except OSError:
        return
    free = st.f_bavail * st.f_frsize
    if need * 2 > free:
        raise OutputWriteError(f"{path}: the disk is full or nearly so ({free} bytes free, about {need:.3g} "
                               f"needed for the next write)")
