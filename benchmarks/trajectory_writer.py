"""Cost of the trajectory writer (sphsolver.output.H5MDWriter): one output frame and the final
publish, on synthetic fields of a given size (the paper's heat plate: 10,201 particles, 2D; the
fields and probes a heat run writes).

    .venv/bin/python benchmarks/trajectory_writer.py [--n 10201] [--frames 5] [--repeats 5]

Prints the median over repeats of: the mean time of one frame (write + commit/flush), the
publish (close), and the whole sequence, in ms. Each repeat writes into a fresh temp directory.
"""
from __future__ import annotations

import argparse
import statistics
import tempfile
import time
from pathlib import Path

import numpy as np

from sphsolver.output import H5MDWriter


def one(n: int, frames: int, d: Path) -> tuple[float, float, float]:
    rng = np.random.default_rng(0)
    x = rng.random((n, 2))
    probes = {"midline": (np.arange(0, n, 101), np.linspace(0, 2, len(range(0, n, 101)))),
              "bottom_edge": (np.arange(0, 101), np.linspace(0, 2, 101))}
    t0 = time.perf_counter()
    w = H5MDWriter(d / "particles.h5", 2, n, x.min(0), x.max(0), {"scene": "bench", "dx": 0.02})
    w.write_static({"initial_position": x, "material_id": np.zeros(n, np.int32), "body_id": np.zeros(n, np.int32),
                    "fixed_temperature": np.zeros(n, np.int8), "thermal_volume": np.full(n, 4e-4),
                    "thermal_mass": np.full(n, 1.0)})
    t_frames = []
    for k in range(frames):
        fields = {"temperature": 300 + rng.random(n), "thermal_strain": rng.random(n) * 1e-5,
                  "constrained_thermal_stress": rng.random(n) * 1e6}
        tf = time.perf_counter()
        w.write_frame(k, float(k), {"position": x, **fields})
        for name, (idx, s) in probes.items():
            w.write_probe(name, idx, s, k, float(k), fields)
        for term in ("thermal_energy_J", "boundary_energy_J", "residual_J", "relative_residual"):
            w.write_series(f"observables/energy/{term}", k, float(k), rng.random())
        w.flush()
        t_frames.append(time.perf_counter() - tf)
    tp = time.perf_counter()
    w.close()
    t1 = time.perf_counter()
    return statistics.mean(t_frames) * 1e3, (t1 - tp) * 1e3, (t1 - t0) * 1e3


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--n", type=int, default=10201)
    ap.add_argument("--frames", type=int, default=5)
    ap.add_argument("--repeats", type=int, default=5)
    a = ap.parse_args()
    rows = []
    for _ in range(a.repeats):
        with tempfile.TemporaryDirectory(dir=Path.cwd()) as d:
            rows.append(one(a.n, a.frames, Path(d)))
    med = [statistics.median(r[i] for r in rows) for i in range(3)]
    print(f"n={a.n} frames={a.frames} repeats={a.repeats}: frame {med[0]:.1f} ms, publish {med[1]:.1f} ms, "
          f"whole {med[2]:.1f} ms (runs: {', '.join(f'{r[2]:.0f}' for r in rows)})")


if __name__ == "__main__":
    main()
