"""Every run loads the numba kernels from the cache that ``make setup`` warmed
(scripts/warm_kernels.py), and none compiles one in its own process: a compiling process
executes other fastmath machine code (round-off apart from every later run: bitwise resume
then fails, docs/reliability.md). Checked on the coupled scene of the resume tests and on the
heat scene of the interrupt tests, each in a fresh process: zero cache misses over all
kernels of ``sphsolver``; a miss names the kernel the warm-up does not reach."""
from __future__ import annotations

import json
import subprocess
import sys

import pytest

from conftest import CONFIGS, ROOT, load_yaml, write_yaml

PROBE = r"""
import json, shutil, sys, gc
from pathlib import Path
from typer.testing import CliRunner
from cli.main import app
res = CliRunner().invoke(app, ["simulate", sys.argv[1], "--out", sys.argv[2], "--quiet"])
from numba.core.registry import CPUDispatcher
hits, misses = 0, {}
for o in gc.get_objects():
    if isinstance(o, CPUDispatcher) and o.py_func.__module__.startswith("sphsolver"):
        hits += sum(o.stats.cache_hits.values())
        m = sum(o.stats.cache_misses.values())
        if m:
            misses[o.py_func.__module__ + "." + o.py_func.__name__] = m
print(json.dumps({"rc": res.exit_code, "hits": hits, "misses": misses}))
"""


def _warm() -> bool:
    sys.path.insert(0, str(ROOT))
    from sphsolver import _numba_cache

    from pathlib import Path
    return (Path(_numba_cache.configure()) / "warm.ok").exists()


def _coupled(tmp_path):
    sc = load_yaml(CONFIGS / "sph" / "plate2d_thermal_deformation.yaml")
    sc["resolution"] = {"dx": 0.02, "h_over_dx": 1.8}
    sc["time"] = {**sc["time"], "end": 0.3, "outputs": [0.1]}
    sc["output_vtu"] = False
    sc["analysis"] = {**sc.get("analysis", {}), "field_snapshots": False}
    return write_yaml(tmp_path / "coupled.yaml", sc)


def _heat(tmp_path):
    sc = load_yaml(CONFIGS / "sph" / "plate2d_heat.yaml")
    sc["resolution"] = {"dx": 0.05, "h_over_dx": 1.8}
    sc["time"] = {**sc["time"], "end": 20.0, "outputs": [10.0]}
    return write_yaml(tmp_path / "heat.yaml", sc)


@pytest.mark.skipif(not _warm(), reason="the kernel cache was not warmed (run `make setup`)")
@pytest.mark.parametrize("scene", [_coupled, _heat], ids=["coupled", "heat"])
def test_a_fresh_run_compiles_no_kernel(tmp_path, scene):
    cfg = scene(tmp_path)
    r = subprocess.run([sys.executable, "-c", PROBE, str(cfg), str(tmp_path / "out")], capture_output=True,
                       text=True, cwd=ROOT, timeout=300)
    assert r.returncode == 0, r.stderr[-2000:]
    doc = json.loads(r.stdout.strip().splitlines()[-1])
    assert doc["rc"] == 0
    assert doc["hits"] > 5                       # the kernels were looked up in the cache at all
    assert doc["misses"] == {}, f"compiled in the run's own process: {doc['misses']}"
