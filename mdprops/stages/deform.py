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
from typing import Literal, Optional

import numpy as np
from pydantic import Field

from mdsph.config import StrictModel
from mdsph.errors import ConfigError

from .. import analysis, scripts
from ..chain import ChainedRun, chained_thermo, checkpoint_interval, parts_of, run_part
from ..cluster import is_batch, task_settings
from ..executor import map_tasks
from ..settings import choose_threads, choose_workers
from ..units import ATM, FS
from ..trajectory import chain_pieces, interval
from .common import EquilibratedState, StageBase, figure, reset_work, save_figure, write_h5, write_trajectories


class DeformBase(StageBase):
    seeds: list[int] = Field([101, 202, 303, 404, 505, 606, 707, 808], min_length=1, description="velocity seeds, one independent run each (paper: 8)")
    temperature_K: float = Field(300.0, gt=0, le=1e5, description="temperature of the Gaussian initial velocities")
    strain_rate_per_s: float = Field(5e9, gt=0, description="engineering strain rate (paper: 5e-6 /fs = 5e9 /s)")
    pre_equilibration_steps: int = Field(0, ge=0, description="optional steps at temperature_K before deforming (paper: 0)")
    pre_equilibration_ensemble: Literal["nvt", "npt"] = Field(
        "nvt", description="nvt: thermostat only (box fixed); npt: thermostat and an anisotropic barostat (aniso) at "
                           "pre_equilibration_pressure_Pa, which relaxes the box shape (a deviatoric pre-stress) before "
                           "a barostatted uniaxial-stress run")
    pre_equilibration_pressure_Pa: float = Field(101325.0, description="target pressure of the npt pre-equilibration (1 atm)")


class LateralBarostat(StrictModel):
    """How y and z are held at ``pressure_Pa`` in uniaxial-stress tension (``mode: uniaxial_stress``)."""
    kind: Literal["nose_hoover", "berendsen"] = Field(
        "nose_hoover", description="nose_hoover: fix nph (or npt with thermostat) on y and z, couple none; berendsen: "
                                   "fix nve + fix press/berendsen on y and z (use it near T = 0, where the Nose-Hoover "
                                   "barostat mass vanishes)")
    pressure_Pa: float = Field(101325.0, description="lateral target pressure (1 atm)")
    pdamp_s: Optional[float] = Field(None, gt=0, description="barostat damping time (default 1000 time steps)")
    thermostat: bool = Field(False, description="nose_hoover only: also thermostat at temperature_K (fix npt); "
                                                "default fix nph, i.e. no thermostat as in the paper's NVE tension")
    tdamp_s: Optional[float] = Field(None, gt=0, description="thermostat damping time with thermostat (default 100 time steps)")
    modulus_Pa: float = Field(5e9, gt=0, description="berendsen only: the bulk modulus that scales the box response "
                                                      "(LAMMPS 'modulus')")


class TensileConfig(DeformBase):
    steps: int = Field(100000, ge=1, description="deformation steps (paper: 100,000 -> 5% strain at 0.1 fs)")
    mode: Literal["uniaxial_strain", "uniaxial_stress"] = Field(
        "uniaxial_strain", description="uniaxial_strain: the paper's protocol, x deformed with y and z held (NVE): "
                                       "the slope of sigma_xx(eps_xx) is the constrained modulus C11, not E; "
                                       "uniaxial_stress: x deformed, y and z barostatted at lateral.pressure_Pa: "
                                       "slope E, lateral contraction gives nu directly")
    lateral: LateralBarostat = Field(default_factory=LateralBarostat,
                                     description="the y/z barostat of mode uniaxial_stress (ignored otherwise)")
    small_strain_max: float = Field(0.02, gt=0, description="strain window 0..small_strain_max of the convenience "
                                                             "slopes in results (E or C11, nu); fitting is fit's job")

    def ensemble(self) -> Optional[list[str]]:
        """The integration fixes of the production run (None: NVE, the paper's protocol)."""
        if self.mode == "uniaxial_strain":
            return None
        b = self.lateral
        return scripts.lateral_barostat_fix(
            b.kind, p_atm=b.pressure_Pa / ATM, pdamp_fs=(b.pdamp_s or 1000 * self.timestep_s) / FS,
            temperature=self.temperature_K, tdamp_fs=(b.tdamp_s or 100 * self.timestep_s) / FS,
            thermostat=b.thermostat, modulus_atm=b.modulus_Pa / ATM)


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
            pre_steps=cfg.pre_equilibration_steps, pre_ensemble=cfg.pre_equilibration_ensemble,
            pre_p_atm=cfg.pre_equilibration_pressure_Pa / ATM, pre_pdamp_fs=1000 * dt_fs,
            ensemble=cfg.ensemble() if isinstance(cfg, TensileConfig) else None,
            dump_every=interval(cfg.trajectory_every, cfg.thermo_every, steps))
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
    every = interval(cfg.trajectory_every, cfg.thermo_every, steps)
    traj = write_trajectories(work.parent, state.data, {
        f"seed_{seed}": (chain_pieces(Path(t.workdir), cfg.timestep_s), every) for seed, t in zip(cfg.seeds, tasks)})
    return out, wall, threads, workers, parts, traj


def _check_seeds(cfg: DeformBase, config_path):
    if len(set(cfg.seeds)) != len(cfg.seeds):
        raise ConfigError(f"{config_path}: key 'seeds': got {cfg.seeds}: seeds must be distinct")


def _slope_window(x, y, upper):
    """Least-squares slope of y(x) over 0 <= x <= upper (the whole range when shorter); NaN with < 3 points."""
    x, y = np.asarray(x, float), np.asarray(y, float)
    sel = x <= min(upper, float(x.max()))
    return float(analysis.linear_slope(x[sel], y[sel])[0]) if sel.sum() >= 3 else float("nan")


def _isotropic_fit(strain, stress, row_dt_s: float) -> Optional[dict]:
    """lambda, mu, K, E, nu of the whole run (``mdprops.fit.fitting.isotropic_elastic_fit``), by
    OLS and by instrumental variables (strains ``fitting.INSTRUMENT_LAG_S`` earlier); None where
    the run is too short for its 10 jackknife blocks."""
    from ..fit.fitting import FitInputError, instrument_lag_rows, isotropic_elastic_fit
    lag = instrument_lag_rows(row_dt_s)
    try:
        return {"ols": isotropic_elastic_fit(strain, stress, n_blocks=10),
                "instrumental": isotropic_elastic_fit(strain, stress, n_blocks=10, lag=lag)}
    except FitInputError:
        return None


def _spread(values):
    v = [x for x in values if np.isfinite(x)]
    return float(np.std(v, ddof=1)) if len(v) > 1 else None


def run_tensile(cfg: TensileConfig, out_dir: Path, *, quiet: bool = False, force: bool = False,
                config_path: Optional[str] = None) -> dict:
    _check_seeds(cfg, config_path)
    state = EquilibratedState(cfg.input)
    work = reset_work(out_dir, force)
    runs, wall, threads, workers, parts, (traj, traj_files) = _run_seeds(
        cfg, state, work, "x", cfg.steps, quiet, f"tensile {cfg.name}", config_path)
    stress_mode = cfg.mode == "uniaxial_stress"
    ds, strains, stresses, lats, normal = {}, [], [], [], {}
    for seed, th in zip(cfg.seeds, runs):
        lx = analysis.force_evaluation_lengths(th["Lx"], cfg.strain_rate_per_s * cfg.timestep_s)
        eps = analysis.engineering_strain(lx)
        sig = -th["Pxx"] * ATM
        t = (th["Step"] - th["Step"][0]) * cfg.timestep_s
        g = f"/seeds/seed_{seed}"
        ds[f"{g}/strain"], ds[f"{g}/stress_xx"], ds[f"{g}/time"] = (eps, "1"), (sig, "Pa"), (t, "s")
        # lateral box strains and stresses: zero / constant-box values in uniaxial strain, the
        # barostat's response in uniaxial stress (y, z of the thermo row; their box is not moved
        # by fix deform, so no force-evaluation shift)
        eyy, ezz = analysis.engineering_strain(th["Ly"]), analysis.engineering_strain(th["Lz"])
        ds[f"{g}/strain_yy"], ds[f"{g}/strain_zz"] = (eyy, "1"), (ezz, "1")
        ds[f"{g}/stress_yy"], ds[f"{g}/stress_zz"] = (-th["Pyy"] * ATM, "Pa"), (-th["Pzz"] * ATM, "Pa")
        strains.append(eps)
        stresses.append(sig)
        lats.append(0.5 * (eyy + ezz))
        normal[seed] = (np.column_stack([eps, eyy, ezz]),
                        np.column_stack([sig, -th["Pyy"] * ATM, -th["Pzz"] * ATM]))
    grid, mean, std = analysis.average_curves(strains, stresses)
    ds["/average/strain"], ds["/average/stress_xx"], ds["/average/stress_xx_std"] = (grid, "1"), (mean, "Pa"), (std, "Pa")
    _, lat_mean, lat_std = analysis.average_curves(strains, lats)
    ds["/average/strain_lateral"], ds["/average/strain_lateral_std"] = (lat_mean, "1"), (lat_std, "1")
    attrs = {f"/seeds/seed_{s}": {"seed": s} for s in cfg.seeds}
    attrs["/average"] = {"mode": cfg.mode}
    attrs["/"] = {"mode": cfg.mode}
    write_h5(Path(out_dir) / "data.h5", ds, attrs)
    # small-strain slopes as convenience numbers; fitting is the fit stage's job
    slope = _slope_window(grid, mean, cfg.small_strain_max) if len(grid) >= 3 else float("nan")
    seed_slopes = [_slope_window(e, sg, cfg.small_strain_max) for e, sg in zip(strains, stresses)]
    fig, ax = figure()
    for seed, e, s in zip(cfg.seeds, strains, stresses):
        ax.plot(e, s / 1e9, lw=0.6, alpha=0.6, label=f"seed {seed}")
    ax.plot(grid, mean / 1e9, "k", lw=2, label="average")
    ax.set_xlabel(r"strain $\varepsilon_{xx}$")
    ax.set_ylabel(r"virial stress $\sigma_{xx}$ (GPa)")
    what = "uniaxial stress (y, z barostatted)" if stress_mode else "uniaxial strain (y, z held)"
    ax.set_title(f"{cfg.name}: {what}, {cfg.strain_rate_per_s:g} /s")
    ax.legend(fontsize=7, ncol=2)
    plot = save_figure(fig, Path(out_dir) / "plots" / "stress_strain.png")
    files = [Path(out_dir) / "data.h5", plot, *traj_files]
    n = state.n_atoms
    results = {"n_atoms": n, "timestep_s": cfg.timestep_s, "smoke": cfg.smoke or state.smoke,
               "force_field": state.force_field.describe(), "n_seeds": len(cfg.seeds), "mode": cfg.mode,
               "strain_rate_per_s": cfg.strain_rate_per_s, "max_strain": float(grid.max()),
               "small_strain_max": cfg.small_strain_max,
               "small_strain_slope_Pa": slope, "small_strain_slope_seeds_Pa": seed_slopes,
               "small_strain_slope_seed_std_Pa": _spread(seed_slopes),
               "small_strain_slope_is": "E (Young's modulus)" if stress_mode else "C11 (constrained modulus, not E)",
               "threads": threads, "workers": workers, "chain_parts": parts, "trajectories": traj,
               "katom_steps_per_s": n * cfg.steps * len(cfg.seeds) / wall / 1e3 if wall > 0 else None}
    if stress_mode:
        nu = -_slope_window(grid, lat_mean, cfg.small_strain_max) if len(grid) >= 3 else float("nan")
        nu_seeds = [-_slope_window(e, lt, cfg.small_strain_max) for e, lt in zip(strains, lats)]
        lat_p = np.concatenate([0.5 * (th["Pyy"] + th["Pzz"]) * ATM for th in runs])
        results.update({
            "youngs_modulus_Pa": slope, "youngs_modulus_seeds_Pa": seed_slopes,
            "youngs_modulus_seed_std_Pa": _spread(seed_slopes),
            "poisson_ratio": nu, "poisson_ratio_seeds": nu_seeds, "poisson_ratio_seed_std": _spread(nu_seeds),
            "lateral_pressure_target_Pa": cfg.lateral.pressure_Pa,
            "lateral_pressure_mean_Pa": float(np.mean(lat_p)), "lateral_pressure_std_Pa": float(np.std(lat_p)),
            "lateral_barostat": cfg.lateral.kind,
            "final_lateral_strain": float(lat_mean[-1]),
            "isotropic_fit_seeds": {f"seed_{sd}": _isotropic_fit(*normal[sd], cfg.thermo_every * cfg.timestep_s)
                                    for sd in cfg.seeds},
            "isotropic_fit_is": "isotropic Hooke's law over sigma_xx, sigma_yy, sigma_zz and the three box strains of the "
                                "whole run (the barostatted lateral box's motion is signal); errors: block jackknife"})
        fig, ax = figure()
        for seed, e, lt in zip(cfg.seeds, strains, lats):
            ax.plot(e, lt, lw=0.6, alpha=0.6, label=f"seed {seed}")
        ax.plot(grid, lat_mean, "k", lw=2, label="average")
        ax.set_xlabel(r"strain $\varepsilon_{xx}$")
        ax.set_ylabel(r"lateral strain $(\varepsilon_{yy} + \varepsilon_{zz})/2$")
        ax.set_title(f"{cfg.name}: nu ~ {nu:.3g} (slope over 0..{cfg.small_strain_max:g})")
        ax.legend(fontsize=7, ncol=2)
        files.append(save_figure(fig, Path(out_dir) / "plots" / "lateral_strain.png"))
    return {"results": results, "files": files, "inputs": state.inputs()}


def run_bulk(cfg: BulkConfig, out_dir: Path, *, quiet: bool = False, force: bool = False,
             config_path: Optional[str] = None) -> dict:
    _check_seeds(cfg, config_path)
    state = EquilibratedState(cfg.input)
    work = reset_work(out_dir, force)
    steps = cfg.n_steps()
    runs, wall, threads, workers, parts, (traj, traj_files) = _run_seeds(
        cfg, state, work, "xyz", steps, quiet, f"bulk {cfg.name}", config_path)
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
               "threads": threads, "workers": workers, "chain_parts": parts, "trajectories": traj,
               "katom_steps_per_s": n * steps * len(cfg.seeds) / wall / 1e3 if wall > 0 else None}
    return {"results": results, "files": [Path(out_dir) / "data.h5", plot, *traj_files], "inputs": state.inputs()}
