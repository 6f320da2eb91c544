"""Where a whole ``mdsph simulate`` process spends its time beside the integration: the wait
for the figure worker at the end (``plot_worker.finish``) and the summary's own timers
(process start to first step, operator build, integration), for --repeats runs of one scene.

    .venv/bin/python benchmarks/startup_timeline.py configs/sph/plate2d_heat.yaml --repeats 3 \
        [--set time.integrator=implicit]

Runs the CLI in this process (as the console script does) with ``plot_worker.finish`` timed.
"""
from __future__ import annotations

import argparse
import json
import statistics
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("config")
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--set", dest="sets", action="append", default=[])
    ap.add_argument("--out", default="runs/bench/startup_timeline")
    a = ap.parse_args()
    import subprocess

    code = f"""
import sys, time, json
sys.path.insert(0, {str(ROOT)!r})
from sphsolver import plot_worker
_finish = plot_worker.finish
wait = []
def finish():
    t = time.perf_counter(); _finish(); wait.append(time.perf_counter() - t)
plot_worker.finish = finish
from cli.main import app
sys.argv = ["mdsph"] + sys.argv[1:]
try:
    app()
except SystemExit:
    pass
print(json.dumps({{"finish_wait_s": sum(wait)}}))
"""
    rows = []
    for k in range(a.repeats + 1):            # the first run warms the caches and is not counted
        cmd = [sys.executable, "-c", code, "simulate", a.config, "-o", a.out, "-q", "--force"]
        for s in a.sets:
            cmd += ["--set", s]
        t0 = time.perf_counter()
        r = subprocess.run(cmd, check=True, capture_output=True, text=True, cwd=ROOT)
        wall = time.perf_counter() - t0
        wait = json.loads(r.stdout.strip().splitlines()[-1])["finish_wait_s"]
        res = json.loads((Path(ROOT / a.out) / "summary.json").read_text())["results"]
        row = {"wall_s": wall, "finish_wait_s": wait,
               "start_to_first_step_s": res.get("process_start_to_first_step_s"),
               "operator_build_s": res.get("operator_build_s"), "integration_s": res.get("integration_s")}
        if k:
            rows.append(row)
        print(json.dumps({key: round(v, 3) if isinstance(v, float) else v for key, v in row.items()}))
    med = {key: statistics.median(r[key] for r in rows if r[key] is not None) for key in rows[0]}
    print("median", json.dumps({key: round(v, 3) for key, v in med.items()}))


if __name__ == "__main__":
    main()
