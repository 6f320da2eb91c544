"""numba's cache follows the kernel sources: an edit of any module that compiles with numba
(not only of the file that defines a function) gives a new cache directory, so cached machine
code of an older kernel (e.g. an inlined helper in another file) is never loaded."""
import os
import shutil
import subprocess
import sys
from pathlib import Path

from sphsolver import _numba_cache

ROOT = Path(__file__).resolve().parents[2]


def test_the_hash_follows_every_kernel_source_and_only_those(tmp_path):
    pkg = tmp_path / "sphsolver"
    shutil.copytree(ROOT / "sphsolver", pkg, ignore=shutil.ignore_patterns("__pycache__"))
    h0 = _numba_cache.kernel_source_hash(pkg)
    assert h0 == _numba_cache.kernel_source_hash(ROOT / "sphsolver")
    solid = pkg / "kernels" / "solid.py"          # inlined into kernels/solid_step.py's cached step
    solid.write_text(solid.read_text() + "\n# an edit\n")
    h1 = _numba_cache.kernel_source_hash(pkg)
    assert h1 != h0
    plots = pkg / "plots.py"                      # no numba in it: no recompilation
    assert b"njit" not in plots.read_bytes()
    plots.write_text(plots.read_text() + "\n# an edit\n")
    assert _numba_cache.kernel_source_hash(pkg) == h1


def _cache_dir_of_a_new_process(env):
    out = subprocess.run([sys.executable, "-c", "import sphsolver, numba, os; "
                          "print(os.environ['NUMBA_CACHE_DIR']); print(numba.config.CACHE_DIR)"],
                         cwd=ROOT, env=env, capture_output=True, text=True, check=True).stdout.split()
    assert out[0] == out[1]
    return Path(out[0])


def test_importing_the_solver_points_numba_at_the_directory_of_the_current_sources(tmp_path):
    key = _numba_cache.kernel_source_hash()
    env = {k: v for k, v in os.environ.items() if k != "NUMBA_CACHE_DIR"}
    d = _cache_dir_of_a_new_process(env)
    assert d.name == f"numba-{key}"
    env["NUMBA_CACHE_DIR"] = str(tmp_path)        # a user's own directory stays the parent
    assert _cache_dir_of_a_new_process(env) == tmp_path / f"mdsph-{key}"
