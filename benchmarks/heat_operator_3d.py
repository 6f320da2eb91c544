"""Issue 12: build time and consistency of the conservative heat operator on the thin 3D box
(benchmarks/scenes/box3d_thin.yaml, 20 x 20 x 6 mm, held bottom face) at dx 2 mm and 1 mm.

    .venv/bin/python benchmarks/heat_operator_3d.py [--repeats 3]

Prints, per dx: particles, the weight solve's wall time (median of the repeats; the neighbour
search and cells excluded), CG iterations, clipped weights and the relative moment residual.
Numba compilation is excluded (one warm-up build first).
"""
from __future__ import annotations

import argparse
import statistics
import time
from pathlib import Path

import numpy as np

from mdsph.config import load_config
from sphsolver.heat_operator import consistent_weights
from sphsolver.neighbours import build_neighbour_slots
from sphsolver.particles import build_particles
from sphsolver.scene import Scene

SCENE = Path(__file__).parent / "scenes" / "box3d_thin.yaml"


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--repeats", type=int, default=3)
    args = ap.parse_args()
    for dx in (0.002, 0.001):
        scene = load_config(SCENE, Scene, [f"resolution.dx={dx}"])
        scene = scene[0] if isinstance(scene, tuple) else scene
        ps = build_particles(scene, SCENE)
        x = np.ascontiguousarray(ps.x[:, :ps.dim])
        nbr, cnt = build_neighbour_slots(x, ps.h_p)
        if dx == 0.002:   # warm-up (numba compile)
            consistent_weights(x, nbr, cnt, ps.cell_vol, ps.cell_ext, ps.h_p, ps.fixed, ps.dim)
        times = []
        for _ in range(args.repeats):
            t0 = time.perf_counter()
            _, resid, iters, clipped = consistent_weights(x, nbr, cnt, ps.cell_vol, ps.cell_ext, ps.h_p,
                                                          ps.fixed, ps.dim)
            times.append(time.perf_counter() - t0)
        print(f"dx {dx * 1e3:g} mm: {ps.n} particles, build median {statistics.median(times):.2f} s "
              f"(runs {', '.join(f'{t:.2f}' for t in times)}), CG iterations {iters}, clipped {clipped}, "
              f"residual {resid:.2e}", flush=True)


if __name__ == "__main__":
    main()
