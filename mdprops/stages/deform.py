"""``tensile`` and ``bulk`` stages: constant-engineering-strain-rate deformation, NVE, N seeds.

tensile: x only (``fix deform x erate``, lateral box fixed, atoms remapped) -> sigma_xx(eps).
bulk:    x, y and z at the same rate up to a volume increase (paper: 2.5%) -> P(dV/V).
Each seed is an independent chained run (:mod:`mdprops.chain`) distributed by the executor:
checkpoint restarts every ``run.restart_every`` steps, a submission that reaches its wall-time
budget writes a restart and is resubmitted; finished seeds are kept on a re-run, unfinished
ones continue from their newest checkpoint.
"""
from __future__ import annotations

import math
import time
from pathlib import Path
from typing import Optional

import numpy as np
from pydantic import Field

from mdsph.errors import ConfigError

from .. import analysis, scripts
from ..chain import ChainedRun, chained_thermo, checkpoint_interval, parts_of, run_part
from ..cluster import is_batch, task_settings
from ..executor import map_tasks
from ..settings import choose_threads, choose_workers
from ..units import ATM, FS
from .common import EquilibratedState, StageBase, figure, reset_work, save_figure, write_h5


class DeformBase(StageBase):
    seeds: list[int] = Field([101, 202, 303, 404, 505, 606, 707, 808], min_length=1, description="velocity seeds, one independent run each (paper: 8)")
    temperature_K: float = Field(300.0, gt=0, le=1e5, description="temperature of the Gaussian initial velocities")
    strain_rate_per_s: float = Field(5e9, gt=0, description="engineering strain rate (paper: 5e-6 /fs = 5e9 /s)")
    pre_equilibration_steps: int = Field(0, ge=0, description="optional NVT steps at temperature_K before deforming (paper: 0)")


class TensileConfig(DeformBase):
    steps: int = Field(100000, ge=1, description="deformation steps (paper: 100,000 -> 5% strain at 0.1 fs)")


class BulkConfig(DeformBase):
    max_volumetric_strain: float = Field(0.025, gt=0, description="final (V - V0)/V0 (paper: 2.5%)")
    steps: Optional[int] = Field(None, ge=1, description="deformation steps; default: enough to reach max_volumetric_strain")

    def n_steps(self) -> int:
        if self.steps is not None:
            return self.steps
        t = ((1 + self.max_volumetric_strain) ** (1 / 3) - 1) / self.strain_rate_per_s
        # +1: the stress printed at step n belongs to the box of step n-1 (see force_evaluation_lengths)
        return int(math.ceil(t / self.timestep_s)) + 1


def _run_task(task: ChainedRun):
    return run_part(task)


def build_seed_runs(cfg: DeformBase, state: EquilibratedState, work: Path, axes: str, steps: int,
                    threads: int, config_path=None) -> list[ChainedRun]:
    """One chained run per seed (the inputs; nothing is run)."""
    run_settings = task_settings(cfg.run)
    dt_fs = cfg.timestep_s / FS
    erate_fs = cfg.strain_rate_per_s * FS
    runs = []
    for seed in cfg.seeds:
        wd = work / f"seed_{seed}"
        fresh, resume = scripts.deform_chain_scripts(
            state.force_field, data=str(state.data.resolve()), timestep_fs=dt_fs, temperature=cfg.temperature_K,
            seed=seed, axes=axes, erate_per_fs=erate_fs, steps=steps, thermo_every=cfg.thermo_every,
            restart_every=checkpoint_interval(cfg.run.restart_every, cfg.thermo_every),
            pre_steps=cfg.pre_equilibration_steps)
        runs.append(ChainedRun(workdir=str(wd), name="run", script=state.header() + fresh,
                               resume=state.header() + resume, begin=0, end=steps, thermo_every=cfg.thermo_every,
                               settings=run_settings.model_dump(), threads=threads, info={"seed": seed}))
    return runs


def _run_seeds(cfg: DeformBase, state: EquilibratedState, work: Path, axes: str, steps: int, quiet: bool, label: str,
               config_path=None):
    workers = choose_workers(cfg.run, len(cfg.seeds))
    threads = 1 if is_batch(cfg.run) else choose_threads(cfg.run, workers)
    tasks = build_seed_runs(cfg, state, work, axes, steps, threads, config_path)
    t0 = time.perf_counter()
    subs: list[int] = []
    map_tasks(_run_task, tasks, cfg.run, label=label, quiet=quiet, work=(state.n_atoms, steps), submissions=subs)
    wall = time.perf_counter() - t0
    # the production run, stitched over its chained parts
    out = [chained_thermo(Path(t.workdir)) for t in tasks]
    parts = {str(seed): parts_of(Path(t.workdir)) for seed, t in zip(cfg.seeds, tasks)}
    return out, wall, threads, workers, parts


def _check_seeds(cfg: DeformBase, config_path):
    if len(set(cfg.seeds)) != len(cfg.seeds):
        raise ConfigError(f"{config_path}: key 'seeds': got {cfg.seeds}: seeds must be distinct")


def run_tensile(cfg: TensileConfig, out_dir: Path, *, quiet: bool = False, force: bool = False,
                config_path: Optional[str] = None) -> dict:
    _check_seeds(cfg, config_path)
    state = EquilibratedState(cfg.input)
    work = reset_work(out_dir, force)
    runs, wall, threads, workers, parts = _run_seeds(cfg, state, work, "x", cfg.steps, quiet, f"tensile {cfg.name}",
                                                     config_path)
    ds, strains, stresses = {}, [], []
    for seed, th in zip(cfg.seeds, runs):
        lx = analysis.force_evaluation_lengths(th["Lx"], cfg.strain_rate_per_s * cfg.timestep_s)
        eps = analysis.engineering_strain(lx)
        sig = -th["Pxx"] * ATM
        t = (th["Step"] - th["Step"][0]) * cfg.timestep_s
        g = f"/seeds/seed_{seed}"
        ds[f"{g}/strain"], ds[f"{g}/stress_xx"], ds[f"{g}/time"] = (eps, "1"), (sig, "Pa"), (t, "s")
        strains.append(eps)
        stresses.append(sig)
    grid, mean, std = analysis.average_curves(strains, stresses)
    ds["/average/strain"], ds["/average/stress_xx"], ds["/average/stress_xx_std"] = (grid, "1"), (mean, "Pa"), (std, "Pa")
    attrs = {f"/seeds/seed_{s}": {"seed": s} for s in cfg.seeds}
    write_h5(Path(out_dir) / "data.h5", ds, attrs)
    # small-strain slope (first 2% or the whole range) as a convenience number; fitting is the fit stage's job
    lim = grid <= min(0.02, grid.max())
    slope = analysis.linear_slope(grid[lim], mean[lim])[0] if lim.sum() >= 3 else float("nan")
    seed_slopes = []
    for e, sg in zip(strains, stresses):   # the same fit per seed: the spread across seeds
        sel = e <= min(0.02, grid.max())
        seed_slopes.append(float(analysis.linear_slope(e[sel], sg[sel])[0]) if sel.sum() >= 3 else float("nan"))
    fig, ax = figure()
    for seed, e, s in zip(cfg.seeds, strains, stresses):
        ax.plot(e, s / 1e9, lw=0.6, alpha=0.6, label=f"seed {seed}")
    ax.plot(grid, mean / 1e9, "k", lw=2, label="average")
    ax.set_xlabel(r"strain $\varepsilon_{xx}$")
    ax.set_ylabel(r"virial stress $\sigma_{xx}$ (GPa)")
    ax.set_title(f"{cfg.name}: uniaxial x, {cfg.strain_rate_per_s:g} /s")
    ax.legend(fontsize=7, ncol=2)
    plot = save_figure(fig, Path(out_dir) / "plots" / "stress_strain.png")
    n = state.n_atoms
    results = {"n_atoms": n, "timestep_s": cfg.timestep_s, "smoke": cfg.smoke or state.smoke,
               "force_field": state.force_field.describe(), "n_seeds": len(cfg.seeds),
               "strain_rate_per_s": cfg.strain_rate_per_s, "max_strain": float(grid.max()),
               "small_strain_slope_Pa": slope, "small_strain_slope_seeds_Pa": seed_slopes,
               "small_strain_slope_seed_std_Pa": float(np.std(seed_slopes, ddof=1)) if len(seed_slopes) > 1 else None,
               "threads": threads, "workers": workers, "chain_parts": parts,
               "katom_steps_per_s": n * cfg.steps * len(cfg.seeds) / wall / 1e3 if wall > 0 else None}
    return {"results": results, "files": [Path(out_dir) / "data.h5", plot], "inputs": state.inputs()}


def run_bulk(cfg: BulkConfig, out_dir: Path, *, quiet: bool = False, force: bool = False,
             config_path: Optional[str] = None) -> dict:
    _check_seeds(cfg, config_path)
    state = EquilibratedState(cfg.input)
    work = reset_work(out_dir, force)
    steps = cfg.n_steps()
    runs, wall, threads, workers, parts = _run_seeds(cfg, state, work, "xyz", steps, quiet, f"bulk {cfg.name}",
                                                     config_path)
    ds, strains, press = {}, [], []
    for seed, th in zip(cfg.seeds, runs):
        rdt = cfg.strain_rate_per_s * cfg.timestep_s
        lx, ly, lz = (analysis.force_evaluation_lengths(th[k], rdt) for k in ("Lx", "Ly", "Lz"))
        ev = analysis.volumetric_strain(lx * ly * lz)
        p = th["Press"] * ATM
        t = (th["Step"] - th["Step"][0]) * cfg.timestep_s
        g = f"/seeds/seed_{seed}"
        ds[f"{g}/volumetric_strain"], ds[f"{g}/pressure"], ds[f"{g}/time"] = (ev, "1"), (p, "Pa"), (t, "s")
        strains.append(ev)
        press.append(p)
    grid, mean, std = analysis.average_curves(strains, press)
    ds["/average/volumetric_strain"], ds["/average/pressure"], ds["/average/pressure_std"] = (grid, "1"), (mean, "Pa"), (std, "Pa")
    write_h5(Path(out_dir) / "data.h5", ds, {f"/seeds/seed_{s}": {"seed": s} for s in cfg.seeds})
    k_est = analysis.bulk_modulus_from_pressure(grid, mean) if len(grid) >= 3 else float("nan")
    k_seeds = [float(analysis.bulk_modulus_from_pressure(e, p)) if len(e) >= 3 else float("nan")
               for e, p in zip(strains, press)]
    fig, ax = figure()
    for seed, e, p in zip(cfg.seeds, strains, press):
        ax.plot(e, p / 1e9, lw=0.6, alpha=0.6, label=f"seed {seed}")
    ax.plot(grid, mean / 1e9, "k", lw=2, label="average")
    ax.set_xlabel(r"volumetric strain $\Delta V/V_0$")
    ax.set_ylabel("hydrostatic pressure (GPa)")
    ax.set_title(f"{cfg.name}: K ~ {k_est / 1e9:.3g} GPa (linear, -dP/d(dV/V))")
    ax.legend(fontsize=7, ncol=2)
    plot = save_figure(fig, Path(out_dir) / "plots" / "pressure_volume.png")
    n = state.n_atoms
    results = {"n_atoms": n, "timestep_s": cfg.timestep_s, "smoke": cfg.smoke or state.smoke,
               "force_field": state.force_field.describe(), "n_seeds": len(cfg.seeds),
               "strain_rate_per_s": cfg.strain_rate_per_s, "steps": steps,
               "max_volumetric_strain": float(grid.max()), "bulk_modulus_linear_Pa": k_est,
               "bulk_modulus_seeds_Pa": k_seeds,
               "bulk_modulus_seed_std_Pa": float(np.std(k_seeds, ddof=1)) if len(k_seeds) > 1 else None,
               "threads": threads, "workers": workers, "chain_parts": parts,
               "katom_steps_per_s": n * steps * len(cfg.seeds) / wall / 1e3 if wall > 0 else None}
    return {"results": results, "files": [Path(out_dir) / "data.h5", plot], "inputs": state.inputs()}
