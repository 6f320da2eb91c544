"""Speed levers for the insulation scenes, each measured against a faithful reference.

Reference: the paper's scheme (mass scaling x100, no inertia scaling, no damping, the CFL
time step ~1e-5 s at this resolution, heat multi-rate at half its limit) on a coarse grid
(dx = 10 mm) over a window that fits (default 2 s). Each lever runs the same grid and
window; we report its wall time, its deviation from the reference at the window end
(temperature, thermal stress, von Mises stress, displacement), its quasi-static indicator
(max kinetic/strain energy) and its projected wall time for 50 s at the scenes' resolution.

    .venv/bin/python benchmarks/insulation_levers.py [--window 2.0] [--json runs/benchmarks/insulation_levers.json]
"""
from __future__ import annotations

import argparse
import json
import sys
import tempfile
import time
from pathlib import Path

import h5py
import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from mdsph.config import load_config  # noqa: E402
from sphsolver.scene import Scene  # noqa: E402
from sphsolver.simulate import run_scene  # noqa: E402

SCENE = ROOT / "configs" / "sph" / "aluminium_plate.yaml"
LEVERS = {
    "reference (paper scheme: mass x100, CFL dt)": {"numerics.inertia_scaling": 1.0, "numerics.damping": 0.0},
    "mass scaling x1e4 (rho, k), no damping": {"numerics.mass_scaling": 1e4, "numerics.inertia_scaling": 1.0,
                                               "numerics.damping": 0.0},
    "inertia x1e2, no damping": {"numerics.inertia_scaling": 1e2, "numerics.damping": 0.0},
    "inertia x1e3, no damping": {"numerics.inertia_scaling": 1e3, "numerics.damping": 0.0},
    "inertia x1e4, no damping": {"numerics.inertia_scaling": 1e4, "numerics.damping": 0.0},
    "inertia x1e4 + damping 60/s": {"numerics.inertia_scaling": 1e4, "numerics.damping": 60.0},
    "inertia x1e5 + damping 20/s (default)": {"numerics.inertia_scaling": 1e5, "numerics.damping": 20.0},
    "inertia x1e6 + damping 6/s": {"numerics.inertia_scaling": 1e6, "numerics.damping": 6.0},
}


def run(overrides: dict, window: float, dx: float, out: Path) -> dict:
    sets = [f"resolution.dx={dx}", f"time.end={window}", f"time.outputs=[{window / 2}]", "output_vtu=false",
            "checkpoint_interval_s=null", "probes.0.tolerance=" + str(0.51 * dx)]
    sets += [f"{k}={v}" for k, v in overrides.items()]
    sc, _ = load_config(SCENE, Scene, sets)
    t0 = time.perf_counter()
    res = run_scene(sc, out, scene_path=str(SCENE), quiet=True)["results"]
    wall = time.perf_counter() - t0
    with h5py.File(out / "particles.h5") as f:
        part = f["particles/all"]
        fields = {k: part[f"{k}/value"][-1] for k in ("temperature", "constrained_thermal_stress", "von_mises_stress",
                                                       "displacement")}
    return {"wall_s": wall, "steps": res["steps"], "rate": res["particle_steps_per_s"],
            "ke_over_strain": res["max_kinetic_to_strain_energy"], "fields": fields, "n": res["particles"]}


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--window", type=float, default=2.0)
    ap.add_argument("--dx", type=float, default=0.01)
    ap.add_argument("--target-dx", type=float, default=0.005, help="resolution of the 50 s projection")
    ap.add_argument("--json", type=Path, default=ROOT / "runs" / "benchmarks" / "insulation_levers.json")
    args = ap.parse_args()
    rows = {}
    ref = None
    for name, ov in LEVERS.items():
        with tempfile.TemporaryDirectory() as tmp:
            r = run(ov, args.window, args.dx, Path(tmp))
        if ref is None:
            ref = r
        dev = {k: float(np.max(np.abs(np.asarray(r["fields"][k]) - np.asarray(ref["fields"][k]))))
               for k in r["fields"]}
        scale = {k: float(np.max(np.abs(ref["fields"][k]))) for k in ref["fields"]}
        # 50 s at the target resolution: steps scale with (50/window) (dx/target)^1 (CFL), particles (dx/target)^2
        f = args.dx / args.target_dx
        proj = r["wall_s"] * (50.0 / args.window) * f ** 3
        rows[name] = {"wall_s": r["wall_s"], "steps": r["steps"], "ke_over_strain": r["ke_over_strain"],
                      "deviation": dev, "reference_scale": scale, "projected_50s_wall_s": proj}
        print(f"{name:45s} wall {r['wall_s']:7.2f} s  steps {r['steps']:7d}  dT {dev['temperature']:.2e} K  "
              f"d sigma_th {dev['constrained_thermal_stress']:.3g} Pa  d vM {dev['von_mises_stress']:.3g} Pa  "
              f"du {dev['displacement']:.2e} m  KE/U {r['ke_over_strain']:.2g}  50 s @ {args.target_dx} m: "
              f"{proj / 60:.1f} min", flush=True)
    args.json.parent.mkdir(parents=True, exist_ok=True)
    args.json.write_text(json.dumps({"window_s": args.window, "dx": args.dx, "rows": rows}, indent=2))


if __name__ == "__main__":
    main()
