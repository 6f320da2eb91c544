"""``conductivity`` stage: Muller-Plathe reverse NEMD (``fix thermal/conductivity``) along z.

Phases (each a chained run): NPT at temperature_K / ``npt.pressure_Pa`` (the paper's
"equilibrated at 300 K and 1 atm"; on by default except in smoke configs), NVT at the NPT's
final box, then NVE with the exchange. Kinetic energy is swapped between the bottom (cold) slab and the middle (hot) slab every
``exchange_every`` steps; the z temperature profile is averaged in blocks. For each block
kappa = [dQ / (2 A dt)] / |dT/dz| (paper Eq. TC, factor 2 for the two periodic paths); the
gradient is fitted on both halves between the slabs. kappa, kappa_std, kappa_sem: mean,
standard deviation and standard error over the blocks after discarding the first
``discard_fraction``.
"""
from __future__ import annotations

import os
import tempfile
import time
from pathlib import Path
from typing import Optional

import numpy as np
from pydantic import Field, model_validator

from mdsph.config import StrictModel
from mdsph.errors import ConfigError

from .. import analysis, scripts
from ..chain import ChainSequence, ChainedRun, chain_windows, chained_thermo, checkpoint_interval, run_sequence
from ..cluster import is_batch, task_settings
from ..engine import read_chunks
from ..executor import map_tasks
from ..settings import choose_threads
from ..units import ANGSTROM, ATM, FS, KB_REAL, KB_SI, KCAL_PER_MOL
from ..trajectory import chain_pieces, interval
from .common import EquilibratedState, StageBase, data_box, figure, reset_work, save_figure, write_h5, write_trajectories


class NptEquilibration(StrictModel):
    """The paper's "equilibrated at 300 K and 1 atm": NPT at temperature_K before the NVT/NVE phases."""
    enabled: Optional[bool] = Field(None, description="run the NPT segment; default (null): on unless the config is a smoke config")
    steps: int = Field(10000, ge=1, description="NPT steps (the exchange starts from the final NPT box)")
    pressure_Pa: float = Field(101325.0, description="target pressure (paper: 1 atm)")
    tdamp_s: Optional[float] = Field(None, gt=0, description="thermostat damping (default: the stage's tdamp_s)")
    pdamp_s: Optional[float] = Field(None, gt=0, description="barostat damping (default 1000 time steps)")

    def active(self, smoke: bool) -> bool:
        return (not smoke) if self.enabled is None else self.enabled


class ConductivityConfig(StageBase):
    temperature_K: float = Field(300.0, gt=0, description="mean temperature (paper: 300 K)")
    seed: int = Field(12345, description="velocity seed")
    npt: NptEquilibration = Field(default_factory=NptEquilibration,
                                  description="NPT equilibration at temperature_K / pressure_Pa before the exchange")
    equilibration_steps: int = Field(10000, ge=0, description="NVT steps before the exchange starts")
    tdamp_s: float = Field(1e-14, gt=0, description="NVT damping time of the equilibration")
    exchange_every: int = Field(100, ge=1, description="steps between kinetic-energy swaps")
    swaps: int = Field(1, ge=1, description="atom pairs swapped per exchange")
    slab_width_m: Optional[float] = Field(4e-10, gt=0, description="width of the chunks (paper: 4 A slabs); ignored when n_slabs is set")
    n_slabs: Optional[int] = Field(None, ge=4, description="number of z chunks (even); default from slab_width_m")
    production_steps: int = Field(200000, ge=1, description="NVE steps with exchange")
    sample_every: int = Field(10, ge=1, description="profile sampling interval (steps)")
    block_steps: int = Field(20000, ge=1, description="averaging block (steps); one profile and one kappa per block")
    discard_fraction: float = Field(0.25, ge=0, lt=1, description="first fraction of blocks discarded (steady state not yet reached)")
    exclude_bins: int = Field(1, ge=0, description="bins next to each exchange slab excluded from the gradient fit")

    @model_validator(mode="after")
    def _check(self):
        if self.block_steps % self.sample_every:
            raise ValueError("block_steps must be a multiple of sample_every")
        if self.block_steps % self.thermo_every:
            raise ValueError("block_steps must be a multiple of thermo_every")
        if self.thermo_every % self.exchange_every:
            raise ValueError("thermo_every must be a multiple of exchange_every (LAMMPS computes f_mp only on exchange steps)")
        if self.production_steps % self.block_steps:
            raise ValueError("production_steps must be a multiple of block_steps")
        if self.n_slabs is not None and self.n_slabs % 2:
            raise ValueError("n_slabs must be even")
        return self


def phase_steps(cfg: ConductivityConfig) -> dict[str, int]:
    """Steps of each phase that runs (npt, equil, production), in run order."""
    out = {"npt": cfg.npt.steps if cfg.npt.active(cfg.smoke) else 0, "equil": cfg.equilibration_steps,
           "production": cfg.production_steps}
    return {k: v for k, v in out.items() if v > 0}


def build_runs(cfg: ConductivityConfig, state, work: Path, nbins: int, threads: int) -> list[ChainedRun]:
    """The chained runs (equilibration, production) of the stage; nothing is run."""
    rs = task_settings(cfg.run).model_dump()
    equil_dir = work / "equil"
    npt_dir = work / "npt"
    npt_steps = cfg.npt.steps if cfg.npt.active(cfg.smoke) else 0
    dump_every = {k: interval(cfg.trajectory_every, cfg.thermo_every, n) for k, n in phase_steps(cfg).items()}
    sc = scripts.conductivity_chain_scripts(
        state.force_field, data=str(Path(state.data).resolve()), timestep_fs=cfg.timestep_s / FS,
        temperature=cfg.temperature_K, seed=cfg.seed, equil_steps=cfg.equilibration_steps, tdamp_fs=cfg.tdamp_s / FS,
        exchange_every=cfg.exchange_every, nbins=nbins, swaps=cfg.swaps, production_steps=cfg.production_steps,
        sample_every=cfg.sample_every, block_steps=cfg.block_steps, thermo_every=cfg.thermo_every,
        restart_every=checkpoint_interval(cfg.run.restart_every, cfg.thermo_every), kb=KB_REAL,
        equil_restart=str((equil_dir / "final.restart").resolve()), npt_steps=npt_steps,
        p_atm=cfg.npt.pressure_Pa / ATM, pdamp_fs=(cfg.npt.pdamp_s or 1000 * cfg.timestep_s) / FS,
        npt_tdamp_fs=(cfg.npt.tdamp_s / FS) if cfg.npt.tdamp_s else None,
        npt_restart=str((npt_dir / "final.restart").resolve()), dump_every=dump_every)
    runs = []
    if "npt" in sc:
        f, r = sc["npt"]
        runs.append(ChainedRun(str(npt_dir), "run", state.header() + f, state.header() + r, 0,
                               npt_steps, cfg.thermo_every, rs, threads, {"phase": "npt"}))
    if "equil" in sc:
        f, r = sc["equil"]
        runs.append(ChainedRun(str(equil_dir), "run", state.header() + f, state.header() + r, 0,
                               cfg.equilibration_steps, cfg.thermo_every, rs, threads, {"phase": "equil"}))
    f, r = sc["production"]
    runs.append(ChainedRun(str(work / "production"), "run", state.header() + f, state.header() + r, 0,
                           cfg.production_steps, cfg.thermo_every, rs, threads, {"phase": "production", "nbins": nbins},
                           grid=cfg.block_steps))
    return runs


def complete_blocks(text: str) -> str:
    """The ``fix ave/chunk`` output ``text`` up to its last complete block. LAMMPS writes the
    file in place, so a kill can cut the last block (fewer chunk rows than its header says, or
    a row cut mid-number); that block lies after the part's last checkpoint and is run again."""
    lines = text.splitlines(keepends=True)
    out, i = [], 0
    while i < len(lines):
        ln = lines[i]
        if ln.startswith("#") or not ln.strip():
            if ln.endswith("\n"):
                out.append(ln)
            i += 1
            continue
        try:
            nchunk = int(ln.split()[1])
        except (IndexError, ValueError):
            break
        rows = lines[i + 1:i + 1 + nchunk]
        ncol = len(rows[0].split()) if rows else 0
        if len(rows) < nchunk or not ln.endswith("\n") or any(not r.endswith("\n") or len(r.split()) != ncol
                                                           for r in rows):
            break
        out += [ln, *rows]
        i += 1 + nchunk
    return "".join(out)


def _read_complete_chunks(path: Path):
    """``read_chunks`` of the complete blocks of ``path`` (None if it holds none)."""
    text = path.read_text()
    whole = complete_blocks(text)
    if not any(ln.strip() and not ln.startswith("#") for ln in whole.splitlines()):
        return None
    if whole == text:
        return read_chunks(path)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    try:
        with os.fdopen(fd, "w") as fh:
            fh.write(whole)
        return read_chunks(Path(tmp))
    finally:
        os.unlink(tmp)


def chained_profile(prod_dir: Path):
    """(block end steps, block profiles (blocks x nbins), reduced bin centres) over all parts:
    each part's blocks after its start step up to the next part's start."""
    steps, profs, zc = [], [], None
    for part, start, nxt in chain_windows(prod_dir):
        path = prod_dir / f"profile.{part}.txt"
        ch = _read_complete_chunks(path) if path.exists() else None
        if ch is None:
            continue
        ts = np.asarray(ch.timesteps)
        pr = np.array([c["v_tatom"] for c in ch.chunks]).T          # (blocks, nbins)
        zc = np.array([c["coord"][0][0] for c in ch.chunks])
        sel = (ts > start) & ((ts <= nxt) if nxt is not None else True)
        steps.append(ts[sel])
        profs.append(pr[sel])
    if zc is None:
        raise ConfigError(f"{prod_dir}: no complete averaging block in the profile output")
    return np.concatenate(steps), np.concatenate(profs), zc


def run_conductivity(cfg: ConductivityConfig, out_dir: Path, *, quiet: bool = False, force: bool = False,
                     config_path: Optional[str] = None) -> dict:
    state = EquilibratedState(cfg.input)
    work = reset_work(out_dir, force)
    lx, ly, lz = data_box(state.data)
    if cfg.n_slabs is not None:
        nbins = cfg.n_slabs
    else:
        nbins = max(4, int(round(lz * ANGSTROM / cfg.slab_width_m / 2)) * 2)
    if nbins < 4:
        raise ConfigError(f"{config_path}: key 'slab_width_m': box lz = {lz:.2f} A gives fewer than 4 slabs")
    batch = is_batch(cfg.run)
    threads = 1 if batch else choose_threads(cfg.run, 1)
    runs = build_runs(cfg, state, work, nbins, threads)
    t0 = time.perf_counter()
    npt_steps = cfg.npt.steps if cfg.npt.active(cfg.smoke) else 0
    total = npt_steps + cfg.equilibration_steps + cfg.production_steps
    map_tasks(run_sequence, [ChainSequence(runs)], cfg.run, label=f"conductivity {cfg.name}", quiet=quiet,
              work=(state.n_atoms, total))
    wall = time.perf_counter() - t0
    traj, traj_files = write_trajectories(out_dir, state.data, {
        r.info["phase"]: (chain_pieces(Path(r.workdir), cfg.timestep_s),
                          interval(cfg.trajectory_every, cfg.thermo_every, r.end - r.begin)) for r in runs})
    npt = npt_report(work / "npt", cfg, npt_steps, state) if npt_steps else {"enabled": False}
    prod_dir = work / "production"
    th = chained_thermo(prod_dir, cumulative=["f_mp"])
    has = "f_mp" in th
    if not has:
        raise ConfigError(f"{prod_dir}: no f_mp column in the production thermo output")
    sel = ~np.isnan(th["f_mp"])
    step, emp, lxs, lys = th["Step"][sel], th["f_mp"][sel], th["Lx"][sel], th["Ly"][sel]
    energy = emp * KCAL_PER_MOL          # J, cumulative (sign: LAMMPS convention)
    area = float(np.mean(lxs * lys)) * ANGSTROM ** 2
    lz = float(np.mean(th["Lz"])) if "Lz" in th else lz        # the production box (after NPT)
    tsteps, prof, zc = chained_profile(prod_dir)
    zc = zc * lz * ANGSTROM
    nblk = len(tsteps)
    first = int(np.floor(cfg.discard_fraction * nblk))
    kap, grads, fluxes, dts, t_hot, t_cold = [], [], [], [], [], []
    for b in range(first, nblk):
        s1 = tsteps[b]
        s0 = s1 - cfg.block_steps
        e1 = np.interp(s1, step, energy)
        e0 = np.interp(s0, step, energy)
        g, _ = analysis.mp_gradient(zc, prof[b], lz * ANGSTROM, cfg.exclude_bins)
        dur = cfg.block_steps * cfg.timestep_s
        kap.append(analysis.mp_conductivity(e1 - e0, area, dur, g))
        grads.append(g)
        fluxes.append(abs(e1 - e0) / (2 * area * dur))
        dts.append(analysis.slab_delta_t(prof[b]))
        t_hot.append(float(prof[b][nbins // 2]))
        t_cold.append(float(prof[b][0]))
    if not kap:
        raise ConfigError(f"{config_path}: key 'discard_fraction': no averaging block left "
                          f"({nblk} blocks, discard_fraction {cfg.discard_fraction})")
    kap = np.array(kap)
    mean_prof = prof[first:].mean(axis=0)
    g_mean = float(np.mean(grads))
    flux = float(np.mean(fluxes))
    d_t = float(np.mean(dts))
    kappa_slab = flux / (abs(d_t) / (lz * ANGSTROM / 2)) if d_t else float("nan")
    k_mean, k_std, k_sem, k_n = analysis.block_mean_error(kap)
    # is the profile in steady state? (the lowest mode of the periodic profile relaxes in
    # (Lz/2pi)^2/D, a few ps for a 3.4 nm polymer box): a kappa still falling block by block
    # means the gradient is still building and the mean is an upper bound
    t_blocks = (tsteps[first:] - tsteps[0] + cfg.block_steps) * cfg.timestep_s
    trend = analysis.block_trend(kap, t_blocks)
    # self-consistency of the run length: the profile's slowest mode relaxes in
    # tau = (Lz / 2 pi)^2 / D, D = kappa / (rho c) with the classical heat capacity of the MD
    # itself (3 kB per atom, Dulong-Petit); the blocks used should start well after tau
    volume = area * lz * ANGSTROM
    rho_c = 3.0 * state.n_atoms * KB_SI / volume
    tau = (lz * ANGSTROM / (2.0 * np.pi)) ** 2 * rho_c / k_mean if k_mean > 0 else float("nan")
    t_first = float(t_blocks[0] - cfg.block_steps * cfg.timestep_s) if len(t_blocks) else float("nan")
    dt_mean, dt_std, dt_sem, _ = analysis.block_mean_error(dts)
    # the same Eq. from the time-averaged profile and the whole exchanged energy (ratio of means)
    g_all, g_half_diff = analysis.mp_gradient(zc, mean_prof, lz * ANGSTROM, cfg.exclude_bins)
    e_used = np.interp(tsteps[-1], step, energy) - np.interp(tsteps[first] - cfg.block_steps, step, energy)
    kappa_profile = analysis.mp_conductivity(e_used, area, k_n * cfg.block_steps * cfg.timestep_s, g_all)
    b1, b2 = analysis.mp_fit_bins(nbins, cfg.exclude_bins)
    fit_region = {
        "exclude_bins": cfg.exclude_bins, "cold_slab_bin": 0, "hot_slab_bin": nbins // 2,
        "bins_first_half": [int(b1[0]), int(b1[-1])], "bins_second_half": [int(b2[0]), int(b2[-1])],
        "z_first_half_m": [float(zc[b1[0]]), float(zc[b1[-1]])],
        "z_second_half_m": [float(zc[b2[0]]), float(zc[b2[-1]])],
        "r2_first_half": analysis.linear_r2(zc[b1], mean_prof[b1]),
        "r2_second_half": analysis.linear_r2(zc[b2], mean_prof[b2]),
        "gradient_half_difference_K_per_m": g_half_diff}
    write_h5(Path(out_dir) / "data.h5", {
        "/profile/z": (zc, "m"), "/profile/temperature": (mean_prof, "K"),
        "/profile/block_temperature": (prof, "K"), "/profile/block_step": (tsteps.astype(np.int64), "1"),
        "/blocks/kappa": (kap, "W/(m K)"), "/blocks/slab_temperature_difference": (np.array(dts), "K"),
        "/blocks/temperature_gradient": (np.array(grads), "K/m"), "/blocks/heat_flux": (np.array(fluxes), "W/m^2"),
        "/exchange/time": ((step - step[0]) * cfg.timestep_s, "s"), "/exchange/cumulative_energy": (energy, "J")},
        attrs={"/profile": {"area": area, "lz": lz * ANGSTROM, "nbins": nbins, "blocks_used": len(kap),
                            "blocks_discarded": first}})
    fig, ax = figure()
    ax.plot(zc * 1e9, mean_prof, "o-")
    for b, c in ((b1, "C1"), (b2, "C2")):
        ax.plot(zc[b] * 1e9, mean_prof[b], "o", color=c, label="fit region" if c == "C1" else None)
    ax.set_xlabel("z (nm)")
    ax.set_ylabel("temperature (K)")
    ax.set_title(f"{cfg.name}: kappa = {k_mean:.3g} +- {k_sem:.2g} W/mK ({k_n} blocks, standard error)")
    ax.legend(fontsize=8)
    plot = save_figure(fig, Path(out_dir) / "plots" / "profile.png")
    n = state.n_atoms
    results = {"n_atoms": n, "timestep_s": cfg.timestep_s, "smoke": cfg.smoke or state.smoke,
               "force_field": state.force_field.describe(),
               "kappa_W_mK": k_mean, "kappa_std_W_mK": k_std, "kappa_sem_W_mK": k_sem, "kappa_blocks_used": k_n,
               "kappa_blocks_discarded": first, "kappa_block_time_s": cfg.block_steps * cfg.timestep_s,
               "kappa_uncertainty_method": "standard error of the per-block kappa (std/sqrt(n) over the blocks "
                                           "after discard_fraction); kappa_std_W_mK is their spread",
               "kappa_blocks_W_mK": kap.tolist(), "kappa_mean_profile_W_mK": kappa_profile,
               "kappa_block_trend": {"slope_W_mK_per_s": trend["slope_per_s"],
                                     "slope_se_W_mK_per_s": trend["slope_se_per_s"],
                                     "drift_W_mK": trend["drift"], "significant": trend["significant"],
                                     "meaning": "least-squares trend of the per-block kappa against time; "
                                                "significant (> 2 standard errors): the blocks are not yet "
                                                "samples of a steady state and the mean is an upper bound of "
                                                "kappa; not significant is weak evidence with few blocks"},
               "profile_relaxation": {"tau_s": tau, "classical_heat_capacity_J_m3K": rho_c,
                                      "blocks_start_s": t_first, "blocks_start_over_tau": t_first / tau if tau else None,
                                      "exchange_time_s": cfg.production_steps * cfg.timestep_s,
                                      "meaning": "tau = (Lz/2pi)^2 rho c / kappa: relaxation time of the profile's "
                                                 "slowest mode with the measured kappa and the MD's classical heat "
                                                 "capacity (3 kB per atom); the blocks used start at blocks_start_s "
                                                 "after the exchange began"},
               "heat_flux_W_m2": flux, "temperature_gradient_K_per_m": g_mean,
               "slab_temperature_difference_K": dt_mean, "slab_temperature_difference_sem_K": dt_sem,
               "slab_temperature_difference_std_K": dt_std,
               "hot_slab_temperature_K": float(np.mean(t_hot)), "cold_slab_temperature_K": float(np.mean(t_cold)),
               "kappa_slab_formula_W_mK": kappa_slab, "fit_region": fit_region, "npt": npt,
               "n_slabs": nbins, "area_m2": area, "lz_m": lz * ANGSTROM, "threads": threads, "trajectories": traj,
               "katom_steps_per_s": n * total / wall / 1e3 if wall > 1e-3 and total else None}
    return {"results": results, "files": [Path(out_dir) / "data.h5", plot, *traj_files], "inputs": state.inputs()}


def npt_report(npt_dir: Path, cfg: ConductivityConfig, steps: int, state) -> dict:
    """What the NPT segment did: volume at its start and end, mean pressure and volume over its
    second half (standard error from 5 blocks), how far the final box (where the exchange
    starts) is from the mean volume."""
    th = chained_thermo(npt_dir)
    vol = th["Volume"] * ANGSTROM ** 3
    p = th["Press"] * ATM
    half = slice(len(vol) // 2, None)
    blocks_p = [float(np.mean(c)) for c in np.array_split(p[half], 5) if len(c)]
    p_mean, _, p_sem, _ = analysis.block_mean_error(blocks_p)
    v_mean = float(np.mean(vol[half]))
    return {"enabled": True, "steps": steps, "pressure_target_Pa": cfg.npt.pressure_Pa,
            "temperature_mean_K": float(np.mean(th["Temp"][half])),
            "pressure_mean_Pa": p_mean, "pressure_sem_Pa": p_sem, "pressure_std_Pa": float(np.std(p[half])),
            "volume_initial_m3": float(vol[0]), "volume_final_m3": float(vol[-1]), "volume_mean_m3": v_mean,
            "volume_change_fraction": float(vol[-1] / vol[0] - 1.0),
            "final_volume_vs_mean": float(vol[-1] / v_mean - 1.0),
            "density_mean_kg_m3": state.mass_kg / v_mean if np.isfinite(state.mass_kg) else None}
