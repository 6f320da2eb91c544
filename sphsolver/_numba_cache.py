"""Where numba keeps the compiled kernels: one cache directory per version of the kernel sources.

numba's ``cache=True`` keys a function's cached machine code on the modification time of the
file that defines it, not on the files it calls into: ``kernels/solid_step.py`` inlines
``kernels/solid.py``'s helpers, so after an edit of solid.py alone (a ``git pull``, a branch
switch) the cached step would keep running the old physics, silently. So the cache goes to
``__pycache__/numba-<hash>`` next to this package, the hash (SHA-256, 16 hex digits) over the
bytes of every module of ``sphsolver`` that compiles with numba: any change to any kernel
source gives a fresh directory, and the old code is never loaded. (A user's own
``NUMBA_CACHE_DIR`` is kept as the parent: ``$NUMBA_CACHE_DIR/mdsph-<hash>``.) Where the package
directory is read-only (a system install), the user cache ``~/.cache/mdsph/numba-<hash>`` is
used, as numba itself would fall back to a user-wide directory.
"""
from __future__ import annotations

import hashlib
import os
import sys
from pathlib import Path

PACKAGE = Path(__file__).resolve().parent
#: the directory chosen by ``configure`` (None until it ran)
CACHE_DIR: str | None = None


def kernel_source_hash(root: Path = PACKAGE) -> str:
    """SHA-256 (16 hex digits) over the relative paths and bytes of the ``.py`` files under
    ``root`` that mention ``njit`` (the modules numba compiles), in sorted order."""
    h = hashlib.sha256()
    for p in sorted(root.rglob("*.py")):
        if "__pycache__" in p.parts:
            continue
        data = p.read_bytes()
        if b"njit" in data:
            h.update(str(p.relative_to(root)).encode() + b"\0" + data + b"\0")
    return h.hexdigest()[:16]


def _writable(d: Path) -> bool:
    try:
        d.mkdir(parents=True, exist_ok=True)
        probe = d / f".probe-{os.getpid()}"
        probe.write_bytes(b"")
        probe.unlink()
        return True
    except OSError:
        return False


def configure() -> str:
    """Point numba's cache at the directory of the current kernel sources (before any kernel is
    compiled; also when numba is already imported) and return it."""
    global CACHE_DIR
    if CACHE_DIR is not None:
        return CACHE_DIR
    key = kernel_source_hash()
    user = os.environ.get("NUMBA_CACHE_DIR")
    # a directory of this key as it is: the user's own, or the one a parent mdsph process chose
    # and passed down (before 2026-12-23 a child nested it, numba-<key>/mdsph-<key>, so every
    # subprocess of a run or a test used other cache entries than its parent)
    if user and Path(user.rstrip("/")).name not in (f"mdsph-{key}", f"numba-{key}"):
        d = Path(user) / f"mdsph-{key}"
    elif user:
        d = Path(user)
    else:
        d = PACKAGE / "__pycache__" / f"numba-{key}"
        if not _writable(d):
            d = Path(os.environ.get("XDG_CACHE_HOME", Path.home() / ".cache")) / "mdsph" / f"numba-{key}"
    CACHE_DIR = str(d)
    os.environ["NUMBA_CACHE_DIR"] = CACHE_DIR          # child processes and a later numba import
    if "numba" in sys.modules:                         # already imported: its config is read at compile time
        sys.modules["numba"].config.CACHE_DIR = CACHE_DIR
    return CACHE_DIR
