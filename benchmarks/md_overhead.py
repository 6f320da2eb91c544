"""MD benchmark: katom-step/s of the stage engine vs raw ``lmp`` on the same input, and 1 vs 2
OpenMP threads. Usage: python benchmarks/md_overhead.py EQUILIBRATE_OUT_DIR [--steps N] [--repeat R]

For each stage input (made from the equilibrated state with mdprops.scripts' helpers, as one
LAMMPS run: the stages chain theirs) it runs
(a) the wheel's ``lmp -in`` directly (subprocess, same env/threads) and (b) the stage engine
(``mdprops.engine.run_input``: Python-module child + log polling), and reports wall-clock
katom-step/s of both (startup included) plus LAMMPS' own loop time: medians over --repeat
interleaved pairs; the overhead is the median of the paired wall ratios. Prints a markdown table.
"""
from __future__ import annotations

import argparse
import json
import re
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Optional

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from mdprops import scripts  # noqa: E402
from mdprops.engine import run_input  # noqa: E402
from mdprops.lammps_env import lmp_executable, subprocess_env  # noqa: E402
from mdprops.settings import RunSettings, choose_wait_policy  # noqa: E402
from mdprops.stages.common import EquilibratedState  # noqa: E402
from mdprops.units import KB_REAL  # noqa: E402


# One-piece inputs of the production runs (the stages chain them; here one LAMMPS run each).
def deform_script(ff, *, data: str, timestep_fs: float, temperature: float, seed: int, axes: str,
                  erate_per_fs: float, steps: int, thermo_every: int, pre_steps: int = 0,
                  pre_tdamp_fs: float = 100.0) -> str:
    """The tensile (axes='x') and bulk (axes='xyz') production run in one piece: NVE, Gaussian
    velocities from ``seed``, box deformed at a constant engineering strain rate, atoms remapped
    (the stages run it chained: mdprops.scripts.deform_chain_scripts)."""
    cmds = scripts.start_commands(ff, data=data)
    cmds += [f"timestep {timestep_fs:g}", scripts.velocity_command(temperature, seed)]
    if pre_steps > 0:
        cmds += scripts.thermo_commands(thermo_every)
        cmds += [f"fix pre all nvt temp {temperature:g} {temperature:g} {pre_tdamp_fs:g}", f"run {int(pre_steps)}",
                 "unfix pre", "reset_timestep 0"]
    cmds += scripts.thermo_commands(thermo_every)
    cmds.append("fix ens all nve")
    spec = " ".join(f"{a} erate {erate_per_fs:.10g}" for a in axes)
    cmds += [f"fix def all deform 1 {spec} remap x", f"run {int(steps)}"]
    return "\n".join(cmds) + "\n"


def conductivity_script(ff, *, data: str, timestep_fs: float, temperature: float, seed: int,
                        equil_steps: int, tdamp_fs: float, exchange_every: int, nbins: int, swaps: int,
                        production_steps: int, sample_every: int, block_steps: int, thermo_every: int,
                        profile_file: str, kb: float) -> str:
    """Muller-Plathe rNEMD along z: NVT equilibration, then NVE with kinetic-energy swaps between
    the bottom (cold) and middle (hot) slab, temperature profile averaged in ``nbins`` z-chunks, in
    one piece (the stage runs it chained: mdprops.scripts.conductivity_chain_scripts)."""
    cmds = scripts.start_commands(ff, data=data)
    cmds += [f"timestep {timestep_fs:g}", scripts.velocity_command(temperature, seed)]
    cmds += scripts.thermo_commands(thermo_every)
    if equil_steps > 0:
        cmds += [f"fix eq all nvt temp {temperature:g} {temperature:g} {tdamp_fs:g}", f"run {int(equil_steps)}",
                 "unfix eq"]
    cmds += ["reset_timestep 0", "fix ens all nve",
             f"fix mp all thermal/conductivity {int(exchange_every)} z {int(nbins)} swap {int(swaps)}",
             "compute ke all ke/atom", f"variable tatom atom c_ke/(1.5*{kb:.10g})",
             f"compute layers all chunk/atom bin/1d z lower {1.0 / nbins:.12g} units reduced",
             f"fix prof all ave/chunk {int(sample_every)} {int(block_steps // sample_every)} {int(block_steps)} "
             f"layers v_tatom file {profile_file}"]
    cmds += scripts.thermo_commands(thermo_every, extra="f_mp")
    cmds += [f"run {int(production_steps)}"]
    return "\n".join(cmds) + "\n"


def expansion_script(ff, *, start_data: Optional[str], start_restart: Optional[str], timestep_fs: float,
                     t0: float, t1: float, p_atm: float, tdamp_fs: float, pdamp_fs: float, ramp_steps: int,
                     hold_steps: int, thermo_every: int, seed: Optional[int], out_data: Optional[str],
                     couple: str = "iso") -> str:
    """NPT run: temperature ramped t0 -> t1 over ``ramp_steps``, then held at t1 for ``hold_steps``, in
    one piece (the stage runs ramp and hold chained: mdprops.scripts.chained_npt_scripts)."""
    cmds = scripts.start_commands(ff, data=start_data, restart=start_restart)
    cmds += [f"timestep {timestep_fs:g}"]
    if seed is not None:
        cmds.append(scripts.velocity_command(t0, seed))
    cmds += scripts.thermo_commands(thermo_every)
    if ramp_steps > 0:
        cmds += [scripts.ensemble_fix("npt", t0, t1, tdamp_fs, p_atm, p_atm, pdamp_fs, couple, "ramp"),
                 f"run {int(ramp_steps)}", "unfix ramp"]
    cmds += [scripts.ensemble_fix("npt", t1, t1, tdamp_fs, p_atm, p_atm, pdamp_fs, couple, "hold"), f"run {int(hold_steps)}"]
    if out_data:
        cmds += [f"write_data {out_data} nocoeff"]
    return "\n".join(cmds) + "\n"


LOOP = re.compile(r"Loop time of ([0-9.eE+-]+) on \d+ procs for (\d+) steps with (\d+) atoms")


def inputs(state: EquilibratedState, steps: int) -> dict[str, str]:
    ff, data = state.force_field, str(state.data.resolve())
    return {
        "equilibrate (NPT)": "\n".join(scripts.start_commands(ff, data=data) + ["timestep 0.25"] + scripts.thermo_commands(50)
                                       + [scripts.velocity_command(300, 1), scripts.ensemble_fix("npt", 300, 300, 25, 1, 1, 250),
                                          f"run {steps}"]) + "\n",
        "tensile (NVE + deform x)": deform_script(ff, data=data, timestep_fs=0.25, temperature=300, seed=1, axes="x",
                                                          erate_per_fs=5e-6, steps=steps, thermo_every=50),
        "bulk (NVE + deform xyz)": deform_script(ff, data=data, timestep_fs=0.25, temperature=300, seed=1, axes="xyz",
                                                         erate_per_fs=5e-6, steps=steps, thermo_every=50),
        "conductivity (NVE + MP)": conductivity_script(
            ff, data=data, timestep_fs=0.25, temperature=300, seed=1, equil_steps=0, tdamp_fs=25, exchange_every=10,
            nbins=6, swaps=1, production_steps=steps, sample_every=10, block_steps=steps, thermo_every=50,
            profile_file="profile.txt", kb=KB_REAL),
        "expansion (NPT ramp)": expansion_script(
            ff, start_data=data, start_restart=None, timestep_fs=0.25, t0=300, t1=350, p_atm=1, tdamp_fs=25, pdamp_fs=250,
            ramp_steps=steps // 2, hold_steps=steps // 2, thermo_every=50, seed=1, out_data=None),
    }


def loop_time(log: Path) -> tuple[float, int, int]:
    t = n = atoms = 0
    for m in LOOP.finditer(log.read_text()):
        t += float(m.group(1))
        n += int(m.group(2))
        atoms = int(m.group(3))
    return t, n, atoms


def raw_lmp(script: str, wd: Path, threads: int) -> tuple[float, Path]:
    wd.mkdir(parents=True, exist_ok=True)
    (wd / "in.lammps").write_text(script)
    cmd = [str(lmp_executable()), "-in", "in.lammps", "-log", "log.lammps", "-screen", "none", "-nocite",
           "-sf", "omp", "-pk", "omp", str(threads)]
    t0 = time.perf_counter()
    # the same wait policy as the engine chooses for this run
    env = subprocess_env(threads, *choose_wait_policy(RunSettings(threads=threads), threads))
    subprocess.run(cmd, cwd=wd, env=env, check=True)
    return time.perf_counter() - t0, wd / "log.lammps"


def engine(script: str, wd: Path, threads: int) -> tuple[float, Path]:
    t0 = time.perf_counter()
    log = run_input(script, wd, "run", RunSettings(threads=threads), threads)
    return time.perf_counter() - t0, log


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("equilibrate_dir")
    ap.add_argument("--steps", type=int, default=1000)
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--threads", type=int, nargs="+", default=[1])
    ap.add_argument("--json", type=Path)
    ap.add_argument("--only", default="", help="run only stages whose name contains this")
    a = ap.parse_args()
    state = EquilibratedState(a.equilibrate_dir)
    rows = []
    tmp = Path(tempfile.mkdtemp(prefix="mdbench_"))
    for th in a.threads:
        for name, script in inputs(state, a.steps).items():
            if a.only not in name:
                continue
            walls = {"lmp": [], "engine": []}
            loops = {"lmp": [], "engine": []}
            for r in range(a.repeat):   # interleaved, so slow drifts of the machine hit both alike
                for kind, fn in (("lmp", raw_lmp), ("engine", engine)):
                    wall, log = fn(script, tmp / f"{kind}_{th}_{r}_{name.split()[0]}", th)
                    walls[kind].append(wall)
                    loops[kind].append(loop_time(log))
            med = {k: statistics.median(v) for k, v in walls.items()}
            lt = statistics.median(x[0] for x in loops["engine"])
            lt_raw = statistics.median(x[0] for x in loops["lmp"])
            _, n, atoms = loops["engine"][0]
            # paired ratios (run r of lmp next to run r of the engine), median over the repeats
            ratios = [e / l for e, l in zip(walls["engine"], walls["lmp"])]
            # fixed cost = wall - LAMMPS loop time of each run (startup, input, setup, teardown)
            fixed = {k: statistics.median(w - x[0] for w, x in zip(walls[k], loops[k])) for k in walls}
            row = {"stage": name, "threads": th, "atoms": atoms, "steps": n, "repeats": a.repeat,
                   "lmp_wall_s": med["lmp"], "engine_wall_s": med["engine"],
                   "lmp_walls_s": walls["lmp"], "engine_walls_s": walls["engine"],
                   "lmp_loop_s": lt_raw, "engine_loop_s": lt,
                   "lmp_katom_step_s": atoms * n / med["lmp"] / 1e3,
                   "engine_katom_step_s": atoms * n / med["engine"] / 1e3,
                   "lmp_loop_katom_step_s": atoms * n / lt_raw / 1e3 if lt_raw else None,
                   "engine_loop_katom_step_s": atoms * n / lt / 1e3 if lt else None,
                   "lmp_fixed_s": fixed["lmp"], "engine_fixed_s": fixed["engine"],
                   "lmp_loops_s": [x[0] for x in loops["lmp"]], "engine_loops_s": [x[0] for x in loops["engine"]],
                   "overhead_pct": 100 * (statistics.median(ratios) - 1),
                   "overhead_pct_range": [100 * (min(ratios) - 1), 100 * (max(ratios) - 1)],
                   # The per-step work is the same liblammps.so in both paths, so the part of the
                   # overhead that belongs to the engine is its extra fixed cost, relative to the
                   # raw run's wall; the wall ratio above also carries the machine's run-to-run
                   # noise of the loop itself.
                   "overhead_fixed_pct": 100 * (fixed["engine"] - fixed["lmp"]) / med["lmp"]}
            rows.append(row)
            print(json.dumps(row), flush=True)
    print("\n| stage | threads | atoms | steps | lmp wall katom-step/s | engine wall katom-step/s | lmp loop | engine loop "
          "| lmp fixed s | engine fixed s | wall overhead (median) | overhead range | fixed-cost overhead |")
    print("|---|---|---|---|---|---|---|---|---|---|---|---|---|")
    for r in rows:
        print(f"| {r['stage']} | {r['threads']} | {r['atoms']} | {r['steps']} | {r['lmp_katom_step_s']:.1f} | "
              f"{r['engine_katom_step_s']:.1f} | {r['lmp_loop_katom_step_s']:.1f} | {r['engine_loop_katom_step_s']:.1f} | "
              f"{r['lmp_fixed_s']:.2f} | {r['engine_fixed_s']:.2f} | {r['overhead_pct']:+.1f}% | "
              f"{r['overhead_pct_range'][0]:+.1f} to {r['overhead_pct_range'][1]:+.1f}% | {r['overhead_fixed_pct']:+.2f}% |")
    if a.json:
        a.json.write_text(json.dumps(rows, indent=2))


if __name__ == "__main__":
    main()
