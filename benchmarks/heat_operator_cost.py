"""Benchmark: cost and accuracy of the conduction schemes (conservative, corrected, paper).

For each scene (the paper's rod and plate, and the insulated plate thermal-only) and scheme:
operator build time (cells + weights + coefficients; median of --repeats), explicit step rate
(particle-steps/s over --steps steps), the stability limit, and for the rod and plate the
max error against the analytical series at the scene's output times.

    .venv/bin/python benchmarks/heat_operator_cost.py --repeats 3 --json runs/benchmarks/heat_cost.json
"""
from __future__ import annotations

import argparse
import json
import platform
import statistics
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from mdsph.config import load_config  # noqa: E402
from sphsolver.analytical import slab_series  # noqa: E402
from sphsolver.kernels.heat import explicit_heat_steps  # noqa: E402
from sphsolver.particles import build_particles  # noqa: E402
from sphsolver.scene import Scene  # noqa: E402
from sphsolver.thermal import build_thermal_operator  # noqa: E402

SCENES = {"rod": ROOT / "configs/sph/rod1d_heat.yaml", "plate": ROOT / "configs/sph/plate2d_heat.yaml",
          "insulated_thermal": ROOT / "configs/sph/aluminium_polyimide_plate.yaml"}
SCHEMES = ("conservative", "corrected", "paper")


def scene_of(name: str) -> Scene:
    sc, _ = load_config(SCENES[name], Scene)
    if name == "insulated_thermal":
        data = sc.model_dump(mode="json")
        data["physics"] = ["thermal"]
        data["bodies"][0]["physics"] = None
        sc = Scene.model_validate(data)
    return sc


def errors(sc: Scene, ps, op, lim) -> list[float] | None:
    ref = sc.analysis.reference
    if ref is None:
        return None
    mat = ps.materials[list(sc.materials).index(ref.material)]
    T = ps.T_init.copy()
    work = np.empty_like(T)
    t, out = 0.0, []
    for t_out in sc.time.outputs:
        n = int(np.ceil((t_out - t) / (0.5 * lim)))
        explicit_heat_steps(T, work, op.nbr, op.cnt, op.a, op.src, (t_out - t) / n, n)
        t = t_out
        Tr = slab_series(ps.x[:, 0] - ref.origin, t, ref.length, ref.initial_temperature, ref.boundary_temperature,
                         mat.diffusivity)
        out.append(float(np.abs(T - Tr).max()))
    return out


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--steps", type=int, default=2000)
    ap.add_argument("--json", type=Path)
    args = ap.parse_args()
    rows = []
    for name in SCENES:
        sc = scene_of(name)
        ps = build_particles(sc, SCENES[name])
        for scheme in SCHEMES:
            build_particles(sc, SCENES[name])
            build_thermal_operator(ps, sc.heat_sources, scheme)      # compile / warm caches
            tb = []
            for _ in range(args.repeats):
                t0 = time.perf_counter()
                op = build_thermal_operator(ps, sc.heat_sources, scheme)
                tb.append(time.perf_counter() - t0)
            lim, _ = op.stability_limit()
            T = ps.T_init.copy()
            work = np.empty_like(T)
            explicit_heat_steps(T, work, op.nbr, op.cnt, op.a, op.src, 0.5 * lim, 10)
            t0 = time.perf_counter()
            explicit_heat_steps(T, work, op.nbr, op.cnt, op.a, op.src, 0.5 * lim, args.steps)
            rate = ps.n * args.steps / (time.perf_counter() - t0)
            row = {"scene": name, "scheme": scheme, "particles": ps.n, "build_s_median": statistics.median(tb),
                   "particle_steps_per_s": rate, "stability_limit_s": lim,
                   "max_error_vs_series_K": errors(sc, ps, op, lim)}
            rows.append(row)
            print(json.dumps(row))
    if args.json:
        args.json.parent.mkdir(parents=True, exist_ok=True)
        args.json.write_text(json.dumps({"machine": platform.platform(), "date": time.strftime("%Y-%m-%d %H:%M"),
                                         "rows": rows}, indent=1))


if __name__ == "__main__":
    main()
