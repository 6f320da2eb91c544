"""Benchmark: the paper's 2D plate (201 x 51, dx 0.01, h 0.018) to t = 500 s.

Side by side in one process, on the same particles and the same time step:
  * mdsph explicit (corrected and paper Laplacian), 1 and 2 numba threads
  * mdsph implicit Crank-Nicolson (operator build + factorisations + solves)
  * LAMMPS `pair_style sph/heatconduction` + `fix sph/stationary` (1 MPI rank, the lammps wheel)
Reports wall time, particle-steps/s and the midline max error vs the analytical series at
10, 100, 300, 500 s. Median of --repeats runs.

--whole-process: the same plate as whole processes instead, median of --repeats each:
  * ``mdsph simulate configs/sph/plate2d_heat.yaml`` with its default settings (auto dt =
    half the limit, VTU, plots), and with ``--set time.integrator=implicit`` (Crank-Nicolson,
    20 steps per output); one warm-up run each first (numba cache, page cache);
  * the LAMMPS executable (``lmp`` of the wheel, 1 rank) on the same plate at its largest
    stable step 1/14 s (stability limit 0.0737 s), writing the temperatures at 10/100/300/500 s
    (``write_dump``), its start-up included;
  * the floor of an mdsph process: ``python -c "import cli.main, sphsolver.simulate"``.

    .venv/bin/python benchmarks/thermal_plate.py --repeats 5 --json runs/benchmarks/thermal_plate.json
    .venv/bin/python benchmarks/thermal_plate.py --whole-process --repeats 3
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
from sphsolver._threads import set_threads  # noqa: E402
from sphsolver.analytical import slab_series  # noqa: E402
from sphsolver.kernels.heat import explicit_heat_steps  # noqa: E402
from sphsolver.particles import build_particles  # noqa: E402
from sphsolver.scene import Scene  # noqa: E402
from sphsolver.thermal import build_thermal_operator, check_state, run_implicit  # noqa: E402

TIMES = [0.0, 10.0, 100.0, 300.0, 500.0]
SCENE = ROOT / "configs" / "sph" / "plate2d_heat.yaml"


def run_explicit(op, T: np.ndarray, times: list[float], dt_max: float, on_output, *, x: np.ndarray,
                 bounds: tuple[float, float] | None, chunk: int = 200) -> dict:
    """Forward Euler through ``times`` (each hit exactly): the explicit kernel in chunks with
    the state check, without the production driver's checkpoints and energy ledger
    (sphsolver.simulate). Returns stats."""
    work = np.empty_like(T)
    step = 0
    t = 0.0
    for k, t_out in enumerate(times):
        if t_out < t - 1e-12:
            continue
        if t_out > t:
            span = t_out - t
            nsteps = max(1, int(np.ceil(span / dt_max * (1 - 1e-12))))
            dt = span / nsteps
            done = 0
            while done < nsteps:
                m = min(chunk, nsteps - done)
                explicit_heat_steps(T, work, op.nbr, op.cnt, op.a, op.src, dt, m)
                done += m
                step += m
                check_state(T, step, t + done * dt, x, bounds)
            t = t_out
        on_output(k, t_out, T)
    return {"steps": step}


def midline_errors(ps, T_by_time):
    idx = ps.probes["midline"][0]
    D = ps.materials[0].diffusivity
    return [float(np.max(np.abs(T_by_time[t][idx] - slab_series(ps.x[idx, 0], t, 2.0, 375.0, 273.0, D))))
            for t in TIMES[1:]]


def bench_explicit(ps, laplacian, dt, threads):
    set_threads(threads)
    op = build_thermal_operator(ps, [], laplacian)
    T = ps.T_init.copy()
    snaps = {}
    run_explicit(op, T, [0.0, 1.0], dt, lambda k, t, T_: None, x=ps.x, bounds=None)  # warm-up
    T = ps.T_init.copy()
    t0 = time.perf_counter()
    stats = run_explicit(op, T, TIMES, dt, lambda k, t, T_: snaps.__setitem__(t, T_.copy()),
                         x=ps.x, bounds=None, chunk=100000)
    el = time.perf_counter() - t0
    return {"wall_s": el, "steps": stats["steps"], "particle_steps_per_s": stats["steps"] * ps.n / el,
            "errors_K": midline_errors(ps, snaps)}


def bench_implicit(ps, steps_per_output):
    set_threads(None)
    t0 = time.perf_counter()
    op = build_thermal_operator(ps, [], "corrected")
    t_build = time.perf_counter() - t0
    snaps = {}
    t1 = time.perf_counter()
    stats = run_implicit(op, ps.T_init.copy(), TIMES, scheme="crank_nicolson", dt=None,
                         steps_per_output=steps_per_output,
                         on_output=lambda k, t, T_: snaps.__setitem__(t, T_.copy()), x=ps.x, bounds=None)
    t_solve = time.perf_counter() - t1
    return {"wall_s": t_build + t_solve, "operator_build_s": t_build, "factor_and_solve_s": t_solve,
            "steps": stats["steps"], "errors_K": midline_errors(ps, snaps)}


def bench_lammps(ps, dt):
    from sphsolver.reference_lammps import lammps_plate_heat

    t0 = time.perf_counter()
    x_l, snaps = lammps_plate_heat(201, 51, 0.01, 0.018, 2000.0, 106.0, 100.0, 375.0, 273.0, dt, TIMES[1:])
    el = time.perf_counter() - t0
    assert np.allclose(x_l, ps.x)
    steps = int(round(TIMES[-1] / dt))
    return {"wall_s": el, "steps": steps, "particle_steps_per_s": steps * ps.n / el,
            "errors_K": midline_errors(ps, snaps)}


LAMMPS_DECK = """units si
dimension 2
atom_style sph
boundary f f p
newton on
lattice sq {dx}
region box block -0.5 {nxm} -0.5 {nym} -0.5 0.5
create_box 2 box
create_atoms 1 box
region lo block INF 0.5 INF INF INF INF units lattice
region hi block {nxh} INF INF INF INF INF units lattice
group g_lo region lo
group g_hi region hi
group fixedT union g_lo g_hi
group free subtract all fixedT
set group fixedT type 2
mass * {mass}
set group all sph/rho {rho}
set group all sph/e 375.0
set group fixedT sph/e 273.0
pair_style sph/heatconduction
pair_coeff * * {D} {h}
neighbor {skin} bin
neigh_modify every 1000000 delay 0 check no
fix integ free sph/stationary
compute e all sph/e/atom
timestep {dt}
thermo 100000000
{runs}
"""


def whole_process(repeats: int, out: Path) -> dict:
    """Whole-process wall times [s] of mdsph simulate (the scene's defaults, and the implicit
    Crank-Nicolson integrator at its default 20 steps per output) and of the LAMMPS executable,
    interleaved; each mdsph row also gives its midline error vs the analytical series."""
    import os
    import subprocess

    out.mkdir(parents=True, exist_ok=True)

    def mdsph_cmd(sub: str, *sets: str) -> list[str]:
        cmd = [str(ROOT / ".venv" / "bin" / "mdsph"), "simulate", str(SCENE), "-o", str(out / sub), "-q", "--force"]
        for s_ in sets:
            cmd += ["--set", s_]
        return cmd

    dt = 1.0 / 14.0
    runs, t_prev = [], 0.0
    for k, t in enumerate(TIMES[1:]):
        runs.append(f"run {int(round((t - t_prev) / dt))}")
        runs.append(f"write_dump all custom {out / f'lammps_{k}.dump'} id x y c_e modify sort id")
        t_prev = t
    deck = out / "plate.lmp"
    deck.write_text(LAMMPS_DECK.format(dx=0.01, nxm=200.5, nym=50.5, nxh=199.5, mass=2000.0 * 1e-4, rho=2000.0,
                                       D=100.0 / (2000.0 * 106.0), h=0.018, skin=1e-4, dt=dt, runs="\n".join(runs)))
    import lammps

    lmp = Path(lammps.__file__).parent / "lmp"
    env = dict(os.environ, LD_LIBRARY_PATH=str(ROOT / ".venv" / "lib"), OMP_NUM_THREADS="1")
    lammps_cmd = [str(lmp), "-in", str(deck), "-log", "none", "-screen", "none", "-nocite"]
    rows = {"mdsph simulate (whole process, the scene's settings: explicit, dt 0.9 x limit)":
            (mdsph_cmd("mdsph"), {"cwd": ROOT}, "mdsph"),
            "mdsph simulate (whole process, time.dt_fraction=0.5: the solver's default)":
            (mdsph_cmd("mdsph_half", "time.dt_fraction=0.5"), {"cwd": ROOT}, "mdsph_half"),
            "mdsph simulate (whole process, time.integrator=implicit: Crank-Nicolson, 20 steps per output)":
            (mdsph_cmd("mdsph_implicit", "time.integrator=implicit"), {"cwd": ROOT}, "mdsph_implicit"),
            "LAMMPS lmp (whole process, dt 1/14 s)": (lammps_cmd, {"cwd": out, "env": env}, None),
            # the floor of any mdsph simulate process: the interpreter and the modules the command
            # and the heat driver import (numpy, numba, h5py, meshio, pydantic, typer; numba's first dispatch adds scipy.linalg)
            "floor: python -c 'import cli.main, sphsolver.simulate' (no run)":
            ([str(ROOT / ".venv" / "bin" / "python"), "-c", "import cli.main, sphsolver.simulate"], {"cwd": ROOT}, None)}
    for cmd, kw, _ in rows.values():          # warm: numba cache, page cache
        subprocess.run(cmd, check=True, **kw)
    res = {name: [] for name in rows}
    for _ in range(repeats):
        for name, (cmd, kw, _) in rows.items():
            t0 = time.perf_counter()
            subprocess.run(cmd, check=True, **kw)
            res[name].append(time.perf_counter() - t0)
    table = {}
    for name, v in res.items():
        table[name] = {"wall_s": statistics.median(v), "wall_s_all": v}
        sub = rows[name][2]
        if sub is not None:
            summary = json.loads((out / sub / "summary.json").read_text())["results"]
            table[name].update({
                "process_start_to_first_step_s": summary.get("process_start_to_first_step_s"),
                "stability_limit_method": summary.get("stability_limit_method"), "steps": summary.get("steps"),
                "midline_max_error_K": [e["max_abs_temperature_error_K"]
                                        for e in summary["errors_vs_reference"]["midline"]]})
    return table


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--json", type=Path, default=ROOT / "runs" / "benchmarks" / "thermal_plate.json")
    ap.add_argument("--whole-process", action="store_true", help="whole processes: mdsph simulate vs lmp")
    args = ap.parse_args()
    if args.whole_process:
        res = whole_process(args.repeats, ROOT / "runs" / "benchmarks" / "thermal_plate_whole")
        for name, r in res.items():
            print(f"{name}\n    median {r['wall_s']:.3f} s  all " + " ".join(f"{w:.3f}" for w in r["wall_s_all"])
                  + (f"  midline error {r['midline_max_error_K']} K" if "midline_max_error_K" in r else ""))
        meta = {"date": time.strftime("%Y-%m-%d %H:%M"), "cpus": __import__("os").cpu_count(),
                "repeats": args.repeats}
        path = args.json.with_name(args.json.stem + "_whole_process.json")
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(json.dumps({"meta": meta, "results": res}, indent=2))
        return
    cfg, _ = load_config(SCENE, Scene)
    ps = build_particles(cfg, SCENE)
    op = build_thermal_operator(ps, [], "corrected")
    limit, _ = op.stability_limit()
    op_p = build_thermal_operator(ps, [], "paper")
    limit_p, _ = op_p.stability_limit()
    # one dt for every explicit solver: half of the most restrictive limit, dividing 10 s evenly
    dt = 10.0 / int(np.ceil(10.0 / (0.5 * min(limit, limit_p))))
    cases = {
        "mdsph explicit corrected, 1 thread": lambda: bench_explicit(ps, "corrected", dt, 1),
        "mdsph explicit corrected, 2 threads": lambda: bench_explicit(ps, "corrected", dt, 2),
        "mdsph explicit paper, 1 thread": lambda: bench_explicit(ps, "paper", dt, 1),
        "mdsph implicit CN, 20 steps/output": lambda: bench_implicit(ps, 20),
        "mdsph implicit CN, 10 steps/output": lambda: bench_implicit(ps, 10),
        "LAMMPS sph/heatconduction, 1 rank": lambda: bench_lammps(ps, dt),
    }
    results = {}
    for name, fn in cases.items():
        runs = [fn() for _ in range(args.repeats)]
        med = {k: statistics.median(r[k] for r in runs) for k in runs[0] if k != "errors_K"}
        med["errors_K"] = runs[0]["errors_K"]
        med["wall_s_all"] = [r["wall_s"] for r in runs]
        results[name] = med
        rate = med.get("particle_steps_per_s")
        print(f"{name:40s} wall {med['wall_s']:.3f} s  steps {int(med['steps']):6d}  "
              f"{'' if rate is None else f'{rate:.3g} p-steps/s'}  err "
              + " ".join(f"{e:.3f}" for e in med["errors_K"]), flush=True)
    meta = {"date": time.strftime("%Y-%m-%d %H:%M"), "machine": platform.processor() or platform.machine(),
            "cpus": __import__("os").cpu_count(), "particles": ps.n, "dt_s": dt,
            "stability_limit_corrected_s": limit, "stability_limit_paper_s": limit_p,
            "repeats": args.repeats}
    args.json.parent.mkdir(parents=True, exist_ok=True)
    args.json.write_text(json.dumps({"meta": meta, "results": results}, indent=2))
    print(json.dumps(meta))


if __name__ == "__main__":
    main()
