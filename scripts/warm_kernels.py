"""Compile the numba kernels once, in this process, before any real run (``make setup``).

A process that compiles a kernel executes other machine code than a process that loads the
same kernel from numba's cache (fastmath code of a callee compiled inside its caller's
compilation differs from the callee's own cache entry: docs/reliability.md), so the first run
after a kernel change differed in round-off from every later run, and bitwise resume failed
when one of its runs compiled. Run here, the compile happens in a process whose results
nobody keeps; every real run then loads the cached kernels and all runs agree.

Each shipped scene kind runs once, tiny (coarse lattice, a few steps), through the
``mdsph simulate`` console script, into a temporary directory: the kernels are compiled for
the signatures the CLI uses. A marker in the cache directory of the current kernel sources
(``warm.ok``) makes a second call return at once; ``--force`` warms again.

    .venv/bin/python scripts/warm_kernels.py [--force] [--quiet]
"""
from __future__ import annotations

import argparse
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
CONFIGS = ROOT / "configs" / "sph"
MARKER = "warm.ok"

#: (config, --set overrides): every integrator and mechanics path of the shipped scenes
SCENES = [
    ("rod1d_heat.yaml", ["time.end=2.0", "time.outputs=[1.0]"]),
    ("plate2d_heat.yaml", ["resolution={dx: 0.05, h_over_dx: 1.8}", "time.end=20.0", "time.outputs=[10.0]"]),
    ("plate2d_heat.yaml", ["resolution={dx: 0.05, h_over_dx: 1.8}", "time.end=20.0", "time.outputs=[10.0]",
                           "time.integrator=implicit"]),
    ("plate2d_thermal_deformation.yaml", ["resolution={dx: 0.02, h_over_dx: 1.8}", "time.end=0.1",
                                          "time.outputs=[0.05]"]),
    ("aluminium_plate.yaml", ["resolution={dx: 0.0125, h_over_dx: 1.8}", "time.end=1.0", "time.outputs=[0.5]"]),
    ("aluminium_plate.yaml", ["resolution={dx: 0.0125, h_over_dx: 1.8}", "time.end=0.05", "time.outputs=[0.025]",
                              "time.mechanics=dynamic"]),
    ("bracket_insulated.yaml", ["time.end=0.5", "time.outputs=[0.25]"]),
]


def cache_dir() -> Path:
    sys.path.insert(0, str(ROOT))
    from sphsolver import _numba_cache

    return Path(_numba_cache.configure())


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--force", action="store_true")
    ap.add_argument("--quiet", action="store_true")
    a = ap.parse_args()
    d = cache_dir()
    if (d / MARKER).exists() and not a.force:
        return 0
    mdsph = Path(sys.executable).parent / "mdsph"
    t0 = time.perf_counter()
    if not a.quiet:
        print(f"[warm-kernels] compiling the numba kernels once, in {len(SCENES)} tiny runs (2-3 min the first "
              f"time after a kernel change; then nothing)", flush=True)
    with tempfile.TemporaryDirectory(prefix="mdsph-warm-") as tmp:
        for k, (cfg, sets) in enumerate(SCENES):
            cmd = [str(mdsph), "simulate", str(CONFIGS / cfg), "--out", str(Path(tmp) / str(k)), "--quiet"]
            for s in sets:
                cmd += ["--set", s]
            r = subprocess.run(cmd, capture_output=True, text=True)    # configure() passed the directory down
            if r.returncode != 0:
                print(f"[warm-kernels] {cfg} {' '.join(sets)}: exit {r.returncode}\n{r.stdout[-1500:]}{r.stderr[-1500:]}",
                      file=sys.stderr)
                return 1
    d.mkdir(parents=True, exist_ok=True)
    (d / MARKER).write_text(f"{time.strftime('%Y-%m-%dT%H:%M:%SZ', time.gmtime())}\n")
    if not a.quiet:
        print(f"[warm-kernels] numba kernels compiled in {time.perf_counter() - t0:.0f} s ({d})")
    return 0


if __name__ == "__main__":
    sys.exit(main())
