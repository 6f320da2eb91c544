"""The insulation plates (paper Sec. 5) to 50 s as whole ``mdsph simulate`` processes with their
default settings: median of --repeats wall times, after one warm-up run that fills the numba
and operator caches (a fresh checkout's first run compiles the kernels, ~20-40 s).

    .venv/bin/python benchmarks/plates_whole_process.py --repeats 3 [--set key=value ...]
"""
from __future__ import annotations

import argparse
import json
import statistics
import subprocess
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
SCENES = {"bare": "configs/sph/aluminium_plate.yaml", "insulated": "configs/sph/aluminium_polyimide_plate.yaml"}


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--scenes", nargs="+", default=list(SCENES))
    ap.add_argument("--set", dest="sets", action="append", default=[])
    ap.add_argument("--out", default="runs/bench/plates")
    ap.add_argument("--no-warm", action="store_true")
    a = ap.parse_args()
    rows = {}
    for name in a.scenes:
        out = Path(a.out) / name
        cmd = [str(ROOT / ".venv/bin/mdsph"), "simulate", SCENES[name], "-o", str(out), "-q", "--force"]
        for s in a.sets:
            cmd += ["--set", s]
        if not a.no_warm:
            subprocess.run(cmd, check=True, cwd=ROOT)
        walls = []
        for _ in range(a.repeats):
            t0 = time.perf_counter()
            subprocess.run(cmd, check=True, cwd=ROOT)
            walls.append(time.perf_counter() - t0)
        r = json.loads((out / "summary.json").read_text())["results"]
        q = r.get("quasi_static") or {}
        rows[name] = {"wall_s": statistics.median(walls), "wall_s_all": walls, "particles": r["particles"],
                      "mechanical_particles": r.get("mechanical_particles"), "mechanics": r.get("mechanics"),
                      "mechanical_steps": r["steps"], "heat_substeps": r["heat_substeps"],
                      "macro_steps": q.get("macro_steps"), "max_residual": q.get("max_residual"),
                      "integration_s": r["integration_s"],
                      "process_start_to_first_step_s": r.get("process_start_to_first_step_s"),
                      "thread_governor": r.get("thread_governor"), "thread_wait_policy": r.get("thread_wait_policy")}
        print(name, json.dumps(rows[name]), flush=True)
    print("| scene | mechanics | particles (mechanical) | mechanical / relaxation steps | macro-steps | heat sub-steps "
          "| start-up | integration | whole process (median) | runs |")
    print("|---|---|---|---|---|---|---|---|---|---|")
    for name, r in rows.items():
        print(f"| {name} | {r['mechanics']} | {r['particles']:,} ({r['mechanical_particles']:,}) | "
              f"{r['mechanical_steps']:,} | {r['macro_steps'] or '-'} | {r['heat_substeps']:,} | "
              f"{r['process_start_to_first_step_s']:.2f} s | {r['integration_s']:.1f} s | **{r['wall_s']:.1f} s** | "
              f"{', '.join(f'{w:.1f}' for w in r['wall_s_all'])} |")
    path = Path(a.out) / "plates_whole_process.json"
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps({"date": time.strftime("%Y-%m-%d %H:%M"), "results": rows}, indent=2))


if __name__ == "__main__":
    main()
