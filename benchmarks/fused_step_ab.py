"""In-process A/B of the fused mechanical step: the flat-argument ``leapfrog_step`` of commit
82e9ceb (before issue 19 grouped its arguments) against the grouped one of this checkout, on
the scene of benchmarks/coupled_step.py (29,241 particles), 1 and 2 numba threads. Both run in
one process on two copies of the same state, in alternating blocks of steps, so the machine's
drift and the per-process variance (array placement, the thread wait policy chosen at import)
cancel; per-step medians over the blocks, and a check that both states stay bit-identical.

    mkdir -p /tmp/basek && git archive 82e9ceb sphsolver/kernels | tar -x -C /tmp/basek \\
        && mv /tmp/basek/sphsolver/kernels /tmp/basek/basekernels
    .venv/bin/python benchmarks/fused_step_ab.py --base /tmp/basek [--blocks 60 --steps 20]

(The old kernels are a copy under another package name: kernels import only kernels.)
"""
from __future__ import annotations

import argparse
import importlib
import statistics
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

import numpy as np  # noqa: E402

from mdsph.config import load_config  # noqa: E402
from sphsolver import _threads  # noqa: E402
from sphsolver._threads import set_threads  # noqa: E402
from sphsolver.coupled import CoupledSystem, initial_state  # noqa: E402
from sphsolver.particles import build_particles  # noqa: E402
from sphsolver.scene import Scene  # noqa: E402
from sphsolver.thermal import build_thermal_operator  # noqa: E402

SCENE = ROOT / "configs" / "sph" / "plate2d_thermal_deformation.yaml"


def flat_step(old, r, st, dt):
    """The step as commit 82e9ceb's CoupledRunner.step called it (heat excluded, as in
    benchmarks/coupled_step.py, where the heat limit is never reached)."""
    ps, nm = r.ps, r.numerics
    r.last_dt = dt
    old.leapfrog_step(st.x, st.v, st.rho, st.S, st.strain, st.T, st.plastic, st.eps_p, r.mass, r.rho0,
                      r.K, r.alpha, r.T0, r.E, ps.nu, ps.shear, ps.c, ps.yield_stress, ps.model,
                      ps.nl_a, ps.nl_b, ps.mech, r.nbr, ps.h, ps.dim, nm.gradient_correction,
                      nm.beta1, nm.beta2, nm.artificial_pressure, r.nbar, r.w_dp, r.gravity,
                      nm.damping, nm.inertia_scaling, r.v_fixed_mask, r.v_fixed, r.any_fixed_v,
                      r.te_coef, dt, r.P, r.Q, r.acc, r.drho, r.L, r.te_sum, r.gnorm)
    st.t += dt
    st.step += 1


def grouped_step(r, st, dt):
    r.step(st, dt, heat_dt_max=1e9, force_heat=False)


def ab(old, threads: int, blocks: int, steps: int) -> dict:
    set_threads(threads)
    sc, _ = load_config(SCENE, Scene)
    ps = build_particles(sc, SCENE)
    op = build_thermal_operator(ps, [], sc.numerics.laplacian)
    systems = [CoupledSystem(ps, sc.numerics, op.src, "corrected", 0.5, 1.0) for _ in range(2)]
    states = [initial_state(ps) for _ in range(2)]
    for s, st in zip(systems, states):
        s.rebuild(st)
    runs = {"flat (82e9ceb)": (lambda r, st, dt: flat_step(old, r, st, dt), systems[0], states[0]),
            "grouped": (grouped_step, systems[1], states[1])}
    dt = 1e-3
    for f, r, st in runs.values():           # warm-up
        for _ in range(5):
            f(r, st, dt)
    ms = {k: [] for k in runs}
    for b in range(blocks):
        for name in (list(runs) if b % 2 == 0 else list(runs)[::-1]):
            f, r, st = runs[name]
            t0 = time.perf_counter()
            for _ in range(steps):
                f(r, st, dt)
            ms[name].append((time.perf_counter() - t0) / steps * 1e3)
    same = all(np.array_equal(a, b) for a, b in zip(states[0].arrays().values(), states[1].arrays().values()))
    return {name: {"median_ms_per_step": statistics.median(v), "min_ms_per_step": min(v),
                   "particle_steps_per_s": ps.n / (statistics.median(v) * 1e-3)} for name, v in ms.items()} | {
        "bit_identical": same, "steps_each": 5 + blocks * steps}


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--base", type=Path, required=True, help="directory holding the old kernels as package basekernels")
    ap.add_argument("--blocks", type=int, default=60)
    ap.add_argument("--steps", type=int, default=20)
    args = ap.parse_args()
    sys.path.insert(0, str(args.base))
    old = importlib.import_module("basekernels.solid_step")
    print(f"{time.strftime('%Y-%m-%d %H:%M')}, thread wait policy {_threads.WAIT_POLICY}", flush=True)
    for th in (1, 2):
        res = ab(old, th, args.blocks, args.steps)
        for name in ("flat (82e9ceb)", "grouped"):
            r = res[name]
            print(f"{th} thread(s) {name}: median {r['median_ms_per_step']:.3f} ms/step (min "
                  f"{r['min_ms_per_step']:.3f}), {r['particle_steps_per_s']:.3g} particle-steps/s", flush=True)
        print(f"  bit-identical after {res['steps_each']} steps each: {res['bit_identical']}", flush=True)


if __name__ == "__main__":
    main()
