"""Where and how a result was made: host, CPU, OS, Python and the versions of the numerical
packages, and the command line. One helper, recorded by every stage's summary
(``summary.json`` key ``provenance``, written by :func:`mdsph.artefacts.write_summary`).

Versions come from the installed distributions' metadata (no heavy imports: LAMMPS and
numba are not loaded just to be named).
"""
from __future__ import annotations

import functools
import os
import platform
import sys
from importlib import metadata

#: distributions whose versions a summary records
PACKAGES = ("numpy", "numba", "scipy", "h5py", "lammps", "mpich", "MDAnalysis", "meshio", "pydantic", "typer")


def _cpu_model() -> str | None:
    try:
        with open("/proc/cpuinfo") as fh:
            for line in fh:
                if line.lower().startswith("model name"):
                    return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or None


@functools.lru_cache(maxsize=1)
def _static() -> dict:
    versions = {}
    for name in PACKAGES:
        try:
            versions[name] = metadata.version(name)
        except metadata.PackageNotFoundError:
            versions[name] = None
    libc, libc_version = platform.libc_ver()
    return {
        "host": platform.node(),
        "cpu": _cpu_model(),
        "cpu_count": os.cpu_count(),
        "machine": platform.machine(),
        "os": platform.platform(),
        "libc": f"{libc} {libc_version}".strip() or None,
        "python": platform.python_version(),
        "python_implementation": platform.python_implementation(),
        "packages": versions,
    }


def provenance() -> dict:
    """The record: the static part above plus the command line and working directory."""
    return {**_static(), "command_line": [os.path.basename(sys.argv[0]) if sys.argv else "", *sys.argv[1:]],
            "working_directory": os.getcwd()}
