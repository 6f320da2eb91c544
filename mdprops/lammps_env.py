"""Make the ``lammps`` wheel importable and runnable without any user ``export``.

``liblammps.so`` needs ``libmpi.so.12`` which the mpich wheel installs in ``<venv>/lib``; it is
not on the loader path, so we preload it globally before ``import lammps`` and put it on
``LD_LIBRARY_PATH`` of every ``lmp``/``mpiexec`` subprocess.
"""
from __future__ import annotations

import ctypes
import os
import sys
from pathlib import Path

from mdsph.errors import MdsphError

VENV_LIB = Path(sys.prefix) / "lib"
_LOADED = False


class LammpsUnavailable(MdsphError):
    """The LAMMPS wheel (or its MPI library) cannot be loaded."""


def load_libmpi() -> None:
    global _LOADED
    if _LOADED:
        return
    lib = VENV_LIB / "libmpi.so.12"
    if lib.exists():
        try:
            ctypes.CDLL(str(lib), mode=ctypes.RTLD_GLOBAL)
        except OSError as exc:  # pragma: no cover - broken install
            raise LammpsUnavailable(f"{lib}: cannot be loaded ({exc}); reinstall the mpich wheel") from None
    _LOADED = True


def import_lammps():
    """Return the ``lammps`` Python package, with libmpi preloaded."""
    load_libmpi()
    try:
        import lammps  # noqa: PLC0415
    except (ImportError, OSError) as exc:
        raise LammpsUnavailable(f"the LAMMPS Python module cannot be imported ({exc}); "
                                f"install the 'lammps' and 'mpich' wheels (make install)") from None
    return lammps


def lammps_package_dir() -> Path:
    import importlib.util

    spec = importlib.util.find_spec("lammps")
    if spec is None or not spec.submodule_search_locations:
        raise LammpsUnavailable("the 'lammps' wheel is not installed")
    return Path(list(spec.submodule_search_locations)[0])


def lmp_executable() -> Path:
    return lammps_package_dir() / "lmp"


def potentials_dir() -> Path:
    return lammps_package_dir() / "share" / "lammps" / "potentials"


def mpiexec_executable() -> str:
    cand = Path(sys.prefix) / "bin" / "mpiexec"
    return str(cand) if cand.exists() else "mpiexec"


def subprocess_env(threads: int, wait_policy: str = "passive", spin_count: str | None = None) -> dict[str, str]:
    """Environment of a LAMMPS subprocess: libmpi on the loader path, OpenMP threads and their
    wait policy set (``spin_count``: GOMP_SPINCOUNT of a bounded spin, None for none)."""
    env = os.environ.copy()
    old = env.get("LD_LIBRARY_PATH", "")
    env["LD_LIBRARY_PATH"] = str(VENV_LIB) + (os.pathsep + old if old else "")
    env["OMP_NUM_THREADS"] = str(int(threads))
    env["OMP_WAIT_POLICY"] = wait_policy.upper()
    # the SPH solver's bounded spin (sphsolver/_threads.py) would override the MD run's policy
    env.pop("GOMP_SPINCOUNT", None)
    if spin_count is not None:
        env["GOMP_SPINCOUNT"] = str(spin_count)
    env.setdefault("PYTHONUNBUFFERED", "1")
    return env
