"""1 vs 2 numba threads for a whole ``mdsph simulate`` process, with and without a CPU-bound
competitor (a busy Python loop pinned to no core, started before the run and stopped after).

    .venv/bin/python benchmarks/threads_contention.py --repeats 3 \
        --config configs/sph/aluminium_plate.yaml --set time.end=10 --set "time.outputs=[5.0]"

Rows: threads 1 (numerics.threads=1), threads 2 fixed (numerics.threads=2: no re-decision),
threads auto (default: up to all cores, the thread governor re-deciding during the run);
each alone and with the competitor. Median of --repeats whole-process wall times.
"""
from __future__ import annotations

import argparse
import json
import statistics
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
BUSY = "import time\nt = time.time()\nwhile time.time() - t < 3600: pass\n"


def run(config, sets, out):
    cmd = [str(ROOT / ".venv/bin/mdsph"), "simulate", config, "-o", str(out), "-q", "--force",
           "--set", "output_vtu=false", "--set", "analysis.field_snapshots=false"]
    for s in sets:
        cmd += ["--set", s]
    t0 = time.perf_counter()
    subprocess.run(cmd, check=True, cwd=ROOT)
    wall = time.perf_counter() - t0
    res = json.loads((out / "summary.json").read_text())["results"]
    return wall, res.get("thread_governor"), res.get("thread_wait_policy")


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--config", default="configs/sph/aluminium_plate.yaml")
    ap.add_argument("--set", dest="sets", action="append", default=[])
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--out", default="runs/bench/threads")
    a = ap.parse_args()
    out = Path(a.out)
    variants = {"threads 1": ["numerics.threads=1"], "threads 2 fixed": ["numerics.threads=2"],
                "threads auto (governor)": []}
    run(a.config, a.sets, out / "warm")            # numba + operator caches
    rows = []
    for competitor in (False, True):
        busy = subprocess.Popen([sys.executable, "-c", BUSY]) if competitor else None
        try:
            time.sleep(0.5 if competitor else 0.0)
            for name, sets in variants.items():
                walls, gov, pol = [], None, None
                for k in range(a.repeats):
                    w, gov, pol = run(a.config, a.sets + sets, out / name.replace(" ", "_"))
                    walls.append(w)
                rows.append((name, competitor, statistics.median(walls), walls, gov, pol))
                print(f"{name:26s} competitor {'yes' if competitor else 'no ':3s} median {statistics.median(walls):7.2f} s "
                      f"all {' '.join(f'{w:.2f}' for w in walls)} policy {pol} governor {gov}", flush=True)
        finally:
            if busy is not None:
                busy.kill()
                busy.wait()
    print("| threads | competitor | median wall | runs | wait policy | governor (last run) |")
    print("|---|---|---|---|---|---|")
    for name, comp, med, walls, gov, pol in rows:
        g = "-" if not gov or not gov.get("adaptive") else (f"{gov['changes']} changes, s at count "
                                                          f"{gov['seconds_at_thread_count']}")
        print(f"| {name} | {'yes' if comp else 'no'} | {med:.2f} s | {', '.join(f'{w:.2f}' for w in walls)} | "
              f"{pol} | {g} |")


if __name__ == "__main__":
    main()
