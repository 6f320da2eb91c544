"""Shared infrastructure of the mdsph pipeline: configs, artefacts, progress, errors.

Physics lives in :mod:`sphsolver` (continuum) and :mod:`mdprops` (molecular dynamics);
the command line in :mod:`cli`.
"""
from importlib.metadata import PackageNotFoundError, version as _version

from . import cpu as _cpu  # noqa: F401  (its first CPU sample: the thread policy measures the start-up)

try:
    __version__ = _version("mdsph")
except PackageNotFoundError:  # running from a source tree that is not installed
    __version__ = "0.0.0+unknown"


def code_version() -> str:
    """Package version plus the git commit of the source tree when available."""
    import subprocess
    from pathlib import Path

    root = Path(__file__).resolve().parent.parent
    try:
        rev = subprocess.run(
            ["git", "-C", str(root), "rev-parse", "--short", "HEAD"],
            capture_output=True, text=True, timeout=5, check=True,
        ).stdout.strip()
        dirty = subprocess.run(
            ["git", "-C", str(root), "status", "--porcelain", "--untracked-files=no"],
            capture_output=True, text=True, timeout=5, check=True,
        ).stdout.strip()
        return f"{__version__}+g{rev}{'.dirty' if dirty else ''}"
    except Exception:
        return __version__
