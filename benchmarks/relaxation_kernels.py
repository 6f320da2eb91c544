"""Where a quasi-static relaxation step's time goes: run a scene until its N-th relaxation call,
capture that call's kernel arguments (kernels.quasi_static.relax_kinetic_damping), then time
each kernel of the leapfrog step alone on them (best of 5 x 200 calls), the stress pack with
each return integration (exact: substeps 0, N pieces, no deferred return), and whole
relaxation steps (docs/speed-accuracy.md, "The insulated plate's sigma_xx within 1 %").

    .venv/bin/python benchmarks/relaxation_kernels.py [--config configs/sph/aluminium_polyimide_plate.yaml]
        [--call 800] [--set KEY=VALUE ...]
"""
from __future__ import annotations

import argparse
import copy
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

import sphsolver.quasi_static as qsm  # noqa: E402
from mdsph.config import load_config  # noqa: E402
from sphsolver.kernels import solid_step as ss  # noqa: E402
from sphsolver.kernels.quasi_static import kinetic_energy, relax_kinetic_damping  # noqa: E402
from sphsolver.kernels.solid_args import (FusedScratch, Neighbours, ReturnMapping, SchemeParams,  # noqa: E402
                                          SolidMaterial, SolidState, VelocityBC)
from sphsolver.scene import Scene  # noqa: E402
from sphsolver.simulate import run_scene  # noqa: E402


class _Captured(Exception):
    pass


def capture(config: str, call: int, sets: list[str]) -> tuple:
    got = {}
    orig = qsm.relax_kinetic_damping

    def wrap(*a):
        r = orig(*a)
        wrap.calls += 1
        if wrap.calls >= call:
            got["args"] = copy.deepcopy(a)
            raise _Captured()
        return r
    wrap.calls = 0
    qsm.relax_kinetic_damping = wrap
    scene = load_config(config, Scene, ["output_vtu=false", "analysis.field_snapshots=false",
                                        "checkpoint_interval_s=null"] + sets)[0]
    try:
        with tempfile.TemporaryDirectory() as d:
            run_scene(scene, Path(d), scene_path=config, quiet=True)
    except _Captured:
        pass
    finally:
        qsm.relax_kinetic_damping = orig
    if "args" not in got:
        raise SystemExit(f"the run made fewer than {call} relaxation calls")
    return got["args"]


def best_us(f, reps: int = 200) -> float:
    f()
    best = np.inf
    for _ in range(5):
        t0 = time.perf_counter()
        for _ in range(reps):
            f()
        best = min(best, (time.perf_counter() - t0) / reps)
    return best * 1e6


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--config", default="configs/sph/aluminium_polyimide_plate.yaml")
    ap.add_argument("--call", type=int, default=800)
    ap.add_argument("--set", dest="sets", action="append", default=[])
    a = ap.parse_args()
    args = capture(a.config, a.call, a.sets)
    state, material, neighbours, scheme, bc, dt, scratch, ret = args[:8]
    st, mat, sp = SolidState(*state), SolidMaterial(*material), SchemeParams(*scheme)
    nbr, b, w, rm = Neighbours(*neighbours).nbr, VelocityBC(*bc), FusedScratch(*scratch), ReturnMapping(*ret)
    seq = np.sqrt(1.5 * np.einsum("nij,nij->n", st.S, st.S))
    print(f"{st.x.shape[0]} particles, {nbr.shape[1]} neighbour slots, trial outside the yield surface: "
          f"{np.mean(seq > mat.yield_stress):.1%}, config substeps {rm.substeps}")

    def pack(deferred, substeps):
        return lambda: ss.pack_stress_state(
            st.x, st.v, st.rho, mat.mass, st.S, st.T, mat.rho0, mat.K, mat.alpha, mat.T0, mat.E, mat.c_v, mat.mech,
            sp.s_m, sp.dim == 3, w.P, nbr, sp.h, sp.dim, sp.particle, sp.gnorm, b.fixed_mask, mat.yield_stress,
            mat.model, deferred, rm.S_base, substeps, rm.frozen_B, rm.B)
    kick = ss.momentum_and_kick_3d if sp.dim == 3 else ss.momentum_and_kick_2d
    S_copy = st.S.copy()
    rows = {
        "stress pack, exact return": pack(rm.deferred, 0),
        "stress pack, 8 pieces": pack(rm.deferred, 8),
        "stress pack, 1 piece": pack(rm.deferred, 1),
        "stress pack, no deferred return": pack(False, 1),
        "momentum pass + kick": lambda: kick(w.P, nbr, mat.mech, sp.h, sp.dim, sp.beta1, sp.beta2, sp.gamma, sp.nbar,
                                             sp.w_dp, sp.gravity, sp.damping, sp.s_m, st.v, b.fixed_mask, b.fixed_v,
                                             b.any_fixed, 0.0, w.acc, w.Q, sp.gnorm),
        "continuity pass": lambda: ss.density_rate_and_velocity_gradient_packed(
            w.Q, st.rho, nbr, mat.mech, sp.h, sp.dim, sp.correct, w.L, w.drho, w.te_sum),
        "particle update (dt 0)": lambda: ss.advance_particles(
            w.L, w.drho, w.te_sum, 0.0, mat.mech, st.x, st.v, st.rho, S_copy, st.strain, st.T, st.plastic, st.eps_p,
            mat.mu, mat.nu, mat.yield_stress, mat.model, mat.nl_a, mat.nl_b, mat.te_coef, rm.deferred),
        "kinetic energy": lambda: kinetic_energy(st.v, mat.mass),
    }
    for name, f in rows.items():
        print(f"| {name} | {best_us(f):.1f} us |")
    for sub in (rm.substeps, 0, 8):
        r = copy.deepcopy(args)
        ret2 = tuple(ReturnMapping(*r[7])._replace(substeps=sub))
        call = lambda: relax_kinetic_damping(*r[:7], ret2, 20, 0.0)  # noqa: E731
        print(f"| relaxation step, substeps {sub} | {best_us(call, 10) / 20:.1f} us |")


if __name__ == "__main__":
    main()
