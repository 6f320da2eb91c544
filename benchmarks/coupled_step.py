"""Benchmark: throughput of the coupled TMC-SPH mechanical step (two pair passes: continuity +
velocity gradient, momentum; stress update; thermoelastic term) on the paper's 171 x 171
thermal-deformation scene, 1 and 2 numba threads, heat conduction excluded (it is
sub-cycled separately and measured by benchmarks/thermal_plate.py). Also times the whole
2 s scene end to end through the CLI. The threads' wait policy (sphsolver/_threads.py) is chosen
at import from the machine's load and recorded in the JSON: benchmark on an idle machine.

    .venv/bin/python benchmarks/coupled_step.py --repeats 5 [--scene-run]
"""
from __future__ import annotations

import argparse
import json
import platform
import statistics
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from mdsph.config import load_config  # noqa: E402
from sphsolver import _threads  # noqa: E402
from sphsolver._threads import set_threads  # noqa: E402
from sphsolver.coupled import CoupledSystem, initial_state  # noqa: E402
from sphsolver.particles import build_particles  # noqa: E402
from sphsolver.scene import Scene  # noqa: E402
from sphsolver.thermal import build_thermal_operator  # noqa: E402

SCENE = ROOT / "configs" / "sph" / "plate2d_thermal_deformation.yaml"


def throughput(threads: int, steps: int = 300, momentum_correction: str | None = None) -> dict:
    set_threads(threads)
    sc, _ = load_config(SCENE, Scene)
    if momentum_correction is not None:
        sc = sc.model_copy(update={"numerics": sc.numerics.model_copy(update={"momentum_correction": momentum_correction})})
    ps = build_particles(sc, SCENE)
    op = build_thermal_operator(ps, [], sc.numerics.laplacian)
    system = CoupledSystem(ps, sc.numerics, op.src, "corrected", 0.5, 1.0)
    st = initial_state(ps)
    system.rebuild(st)
    dt = 1e-3
    for _ in range(5):  # warm-up (compilation is cached, first calls still page in)
        system.step(st, dt, heat_dt_max=1e9, force_heat=False)
    t0 = time.perf_counter()
    for _ in range(steps):
        system.step(st, dt, heat_dt_max=1e9, force_heat=False)
    el = time.perf_counter() - t0
    return {"threads": threads, "particles": ps.n, "steps": steps, "wall_s": el,
            "particle_steps_per_s": steps * ps.n / el, "neighbour_width": int(system.nbr.shape[1])}


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--scene-run", action="store_true", help="also run the whole 2 s scene once per repeat")
    ap.add_argument("--json", type=Path, default=ROOT / "runs" / "benchmarks" / "coupled_step.json")
    ap.add_argument("--threads", type=int, nargs="+", default=[1, 2])
    ap.add_argument("--momentum-correction", nargs="+", default=[None], choices=["lattice", "particle", "none"],
                    help="numerics.momentum_correction variants, measured in turn (default: the scene's)")
    args = ap.parse_args()
    out = {"meta": {"date": time.strftime("%Y-%m-%d %H:%M"), "machine": platform.machine(),
                    "cpus": __import__("os").cpu_count(), "repeats": args.repeats,
                    "thread_wait_policy": _threads.WAIT_POLICY}, "results": {}}
    for mc in args.momentum_correction:
        for th in args.threads:
            runs = [throughput(th, momentum_correction=mc) for _ in range(args.repeats)]
            med = statistics.median(r["particle_steps_per_s"] for r in runs)
            key = f"{th} thread(s)" + (f", momentum_correction {mc}" if mc else "")
            out["results"][key] = {**runs[0], "particle_steps_per_s": med,
                                   "all": [r["particle_steps_per_s"] for r in runs]}
            print(f"coupled step, {key}: {med:.3g} particle-steps/s (N = {runs[0]['particles']}, "
                  f"neighbour slots {runs[0]['neighbour_width']})", flush=True)
    if args.scene_run:
        walls = []
        for _ in range(args.repeats):
            t0 = time.perf_counter()
            subprocess.run([str(Path(sys.executable).parent / "mdsph"), "simulate", str(SCENE), "--out",
                            str(ROOT / "runs" / "benchmarks" / "thermal_deformation"), "--force", "--quiet",
                            "--set", "output_vtu=false"], check=True)
            walls.append(time.perf_counter() - t0)
        out["results"]["scene 2 s wall"] = {"median_s": statistics.median(walls), "all_s": walls}
        print(f"thermal-deformation scene to 2 s: median {statistics.median(walls):.1f} s wall", flush=True)
    args.json.parent.mkdir(parents=True, exist_ok=True)
    args.json.write_text(json.dumps(out, indent=2))


if __name__ == "__main__":
    main()
