"""``equilibrate`` stage: structure -> CG minimisation -> list of NVT/NPT segments.

Resumable: every segment ends with a restart file and a done marker; a segment interrupted in
the middle resumes from its latest checkpoint restart (``run N upto`` keeps ramps exact).
"""
from __future__ import annotations

import json
import shutil
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Literal, Optional, Union

import numpy as np
from pydantic import Field, model_validator

from mdsph.artefacts import atomic_write_json, input_record
from mdsph.config import StrictModel
from mdsph.errors import ConfigError, InstabilityError, MdsphError
from mdsph.progress import info, progress_bar

from .. import analysis, scripts
from ..chain import TIMER_MARK, budget_s, mark_verified, resume_point
from ..cluster import is_batch, task_settings
from ..engine import complete_step_range, last_thermo, run_input, thermo_or_none
from ..executor import map_tasks
from ..forcefield import MEMORY_KEYS, ForceField, ReaxFF
from ..settings import RunSettings, choose_threads
from ..structure import Structure, build_structure, replicate_of
from ..units import ANGSTROM, ATM, FS, G_PER_CM3, GRAM_PER_MOL
from .common import check_trajectory_every, chemistry_check, figure, info_complete, read_info, reset_work, save_figure, structure_check, write_h5

Pair = Union[float, list[float]]


class MinimizeSettings(StrictModel):
    enabled: bool = True
    etol: float = Field(1e-6, ge=0, description="relative energy tolerance")
    ftol_N: float = Field(6.95e-12, ge=0, description="force tolerance (6.95e-12 N = 0.1 kcal/mol/A)")
    maxiter: int = Field(1000, ge=1)
    maxeval: int = Field(10000, ge=1)
    box_relax_pressure_Pa: Optional[float] = Field(None, description="also relax the box isotropically to this pressure (crystals)")


class Segment(StrictModel):
    name: str
    ensemble: Literal["nvt", "npt", "nve"]
    steps: int = Field(..., ge=1)
    timestep_s: float = Field(1e-16, gt=0, description="paper: 0.1 fs")
    temperature_K: Pair = Field(..., description="target temperature, or [start, stop] for a ramp")
    pressure_Pa: Optional[Pair] = Field(None, description="NPT target pressure, or [start, stop] (1 atm = 101325 Pa)")
    tdamp_s: Optional[float] = Field(None, gt=0, description="thermostat damping time (default 100 time steps)")
    pdamp_s: Optional[float] = Field(None, gt=0, description="barostat damping time (default 1000 time steps)")
    couple: Literal["iso", "aniso"] = "iso"

    @model_validator(mode="after")
    def _check(self):
        for name in ("temperature_K", "pressure_Pa"):
            v = getattr(self, name)
            if isinstance(v, list) and len(v) != 2:
                raise ValueError(f"{name} must be a number or [start, stop]")
        if self.ensemble == "npt" and self.pressure_Pa is None:
            raise ValueError("an npt segment needs pressure_Pa")
        from mdprops.thermo_check import MAX_TEMPERATURE_K

        for t in self.temps():
            if not 0 < t <= MAX_TEMPERATURE_K:
                raise ValueError(f"temperature_K {t:g} K is outside (0, {MAX_TEMPERATURE_K:g}] K")
        return self

    def temps(self) -> tuple[float, float]:
        v = self.temperature_K
        return (float(v[0]), float(v[1])) if isinstance(v, list) else (float(v), float(v))

    def pressures_atm(self) -> tuple[Optional[float], Optional[float]]:
        v = self.pressure_Pa
        if v is None:
            return None, None
        a, b = (v[0], v[1]) if isinstance(v, list) else (v, v)
        return a / ATM, b / ATM


class EquilibrateConfig(StrictModel):
    name: str = Field(..., description="run name")
    smoke: bool = Field(False, description="reduced smoke config (results not physical)")
    structure: Structure = Field(..., description="initial structure (polyimide unit / LJ fcc / LJ gas / data file)")
    force_field: ForceField = Field(default_factory=ReaxFF, description="ReaxFF (paper) or Lennard-Jones (tests)")
    velocity_seed: int = Field(4928459, description="seed of the initial Gaussian velocities")
    minimize: MinimizeSettings = Field(default_factory=MinimizeSettings)
    segments: list[Segment] = Field(..., min_length=1, description="NVT/NPT segments in order (paper: NVT 500 K; NPT 500 K 1500 atm; ramp to 300 K 1 atm; NPT 300 K 1 atm)")
    thermo_every: int = Field(100, ge=1, description="trace sampling interval (steps)")
    trajectory_every: Optional[int] = Field(
        None, ge=0, description="steps between trajectory frames (trajectory.h5md, atom positions); a multiple of "
                                "thermo_every; null: about 50 frames per segment on the thermo grid; 0: no trajectory")
    tail_fraction: float = Field(0.2, gt=0, le=1, description="final density = mean +- std over this last fraction of the last segment")
    run: RunSettings = Field(default_factory=RunSettings)

    @model_validator(mode="after")
    def _trajectory_on_thermo_grid(self):
        check_trajectory_every(self.trajectory_every, self.thermo_every)
        return self


@dataclass
class SegmentTask:
    workdir: str
    name: str
    script: str
    settings: dict
    threads: int
    thermo_every: int


def run_segment_part(task: SegmentTask, on_step=None) -> None:
    """One submission of a segment: with a wall-time budget (``run.chain``) LAMMPS stops at a
    thermo step and writes a checkpoint there instead of the segment's outputs."""
    settings = RunSettings.model_validate(task.settings)
    budget = budget_s(settings)
    timer = "" if budget is None else f"timer timeout {max(1, int(budget))} every {task.thermo_every}\n"
    run_input(task.script.replace(TIMER_MARK + "\n", timer), Path(task.workdir), task.name, settings, task.threads,
              on_step=on_step)


def trajectory_interval(cfg: EquilibrateConfig, k: int) -> int:
    """Steps between trajectory frames of segment ``k`` (0: none)."""
    from ..trajectory import interval

    return interval(cfg.trajectory_every, cfg.thermo_every, cfg.segments[k].steps)


def segment_input(cfg: EquilibrateConfig, k: int, begin: int, start: str, resume: bool,
                  dump_file: Optional[str] = None) -> str:
    """LAMMPS input of segment ``k`` (steps ``begin`` ... ``begin + steps``) from restart ``start``."""
    seg = cfg.segments[k]
    dt_fs = seg.timestep_s / FS
    t_a, t_b = seg.temps()
    p_a, p_b = seg.pressures_atm()
    tdamp = (seg.tdamp_s / FS) if seg.tdamp_s else 100 * dt_fs
    pdamp = (seg.pdamp_s / FS) if seg.pdamp_s else 1000 * dt_fs
    return scripts.segment_script(
        cfg.force_field, restart=start, timestep_fs=dt_fs,
        ensemble_cmd=scripts.ensemble_fix(seg.ensemble, t_a, t_b, tdamp, p_a, p_b, pdamp, seg.couple),
        steps_total=seg.steps, step_begin=begin, step_end=begin + seg.steps, resume=resume,
        velocity=scripts.velocity_command(t_a, cfg.velocity_seed) if k == 0 else None,
        thermo_every=cfg.thermo_every, restart_every=cfg.run.restart_every,
        ckpt_pattern=f"ckpt/seg{k}.*.restart", out_restart=f"seg{k}.restart",
        out_data=f"seg{k}.data", info=f"seg{k}.info",
        dump_every=trajectory_interval(cfg, k) if dump_file else 0, dump_file=dump_file)


def minimize_input(cfg: EquilibrateConfig) -> str:
    m = cfg.minimize
    script = scripts.minimize_script(
        cfg.force_field, "structure.data", replicate_of(cfg.structure), m.etol if m.enabled else 0.0,
        m.ftol_N / (4184.0 / 6.02214076e23 / ANGSTROM) if m.enabled else 0.0,
        m.maxiter if m.enabled else 0, m.maxeval if m.enabled else 0,
        None if m.box_relax_pressure_Pa is None else m.box_relax_pressure_Pa / ATM,
        "min.restart", "min.data", "min.info", cfg.thermo_every)
    if not m.enabled:
        script = script.replace("minimize 0 0 0 0\n", "run 0\n")
    return script


def run_equilibrate(cfg: EquilibrateConfig, out_dir: Path, *, quiet: bool = False, force: bool = False,
                    config_path: Optional[str] = None) -> dict:
    out_dir = Path(out_dir)
    work = reset_work(out_dir, force)
    ff = cfg.force_field
    threads = choose_threads(cfg.run, 1)
    replicate = replicate_of(cfg.structure)

    # --- structure (kept across resumes)
    sjson = work / "structure.json"
    if sjson.exists() and (work / "structure.data").exists():
        sinfo = json.loads(sjson.read_text())
    else:
        info("building the initial structure", quiet)
        sinfo = build_structure(cfg.structure, ff, work / "structure.data")
        atomic_write_json(sjson, sinfo)
        if "closest_image_contact_m" in sinfo:
            info(f"closest image contact {sinfo['closest_image_contact_m'] / ANGSTROM:.2f} A at "
                 f"{sinfo['initial_density_kg_m3']:.0f} kg/m^3", quiet)

    # --- minimisation
    if not info_complete(work / "min.info"):      # absent, or cut by a kill: minimise (again)
        (work / "min.info").unlink(missing_ok=True)
        script = minimize_input(cfg)
        with progress_bar("equilibrate: minimise", total=1, quiet=quiet, unit="runs") as bar:
            if is_batch(cfg.run):
                from ..structure import structure_atoms

                task = SegmentTask(str(work), "min", script, task_settings(cfg.run).model_dump(), 1, cfg.thermo_every)
                map_tasks(run_segment_part, [task], cfg.run, label="equilibrate min", quiet=True,
                          work=(structure_atoms(cfg.structure) if cfg.structure.kind != "data" else 1,
                                max(1, cfg.minimize.maxiter)))
            else:
                run_input(script, work, "min", cfg.run, threads)
            bar.update(completed=1)
    minfo = read_info(work / "min.info")
    n_atoms = int(minfo["natoms"])

    # --- segments
    total = sum(s.steps for s in cfg.segments)
    begin = 0
    prev = "min.restart"
    trace_parts = []
    t_seg0 = 0.0
    md_wall = 0.0
    steps_run = 0
    with progress_bar(f"equilibrate {cfg.name}", total=total, quiet=quiet) as bar:
        for k, seg in enumerate(cfg.segments):
            end = begin + seg.steps
            done = work / f"seg{k}.info"
            if done.exists() and not info_complete(done):
                done.unlink()        # cut by a kill while LAMMPS printed it: the last part runs again
            logs = sorted(work.glob(f"seg{k}.p*.log"), key=lambda p: int(p.name.split(".p")[1].split(".")[0]))
            spec_path = work / f"seg{k}.spec.json"
            spec = {"segment": seg.model_dump(mode="json"), "begin": begin,
                    "start": "min" if k == 0 else f"seg{k - 1}", "force_field": ff.model_dump(mode="json", exclude=MEMORY_KEYS)}
            started = done.exists() or any((work / "ckpt").glob(f"seg{k}.*.restart"))
            if started and spec_path.exists() and json.loads(spec_path.read_text()) != spec:
                raise ConfigError(
                    f"{config_path}: key 'segments.{k}': {out_dir / 'work'} holds segment {k} ({seg.name}) made "
                    f"with other settings; use the config that made it, another --out, or --force to start over")
            if not done.exists():
                atomic_write_json(spec_path, spec)   # before its first part: a kill never loses the guard
            stalled = 0
            while not done.exists():
                ckpts = sorted(((int(p.name.split(".")[1]), p) for p in (work / "ckpt").glob(f"seg{k}.*.restart")),
                               key=lambda x: x[0])
                ckpts = [c for c in ckpts if begin < c[0] < end]
                span = complete_step_range(logs[-1:])    # the last part: its first row is its start
                newest = resume_point(work / "ckpt", ckpts, last_log=logs[-1] if logs else None,
                                      last_start=span[0] if span else None)
                ckpts = [newest] if newest is not None else []
                resume = bool(ckpts)
                start = f"ckpt/{ckpts[-1][1].name}" if resume else prev
                from_step = ckpts[-1][0] if resume else begin
                part = len(logs)
                script = segment_input(cfg, k, begin, start, resume, dump_file=f"seg{k}.p{part}.dump")
                (work / "ckpt").mkdir(exist_ok=True)
                if resume:
                    info(f"segment {seg.name}: resuming from step {ckpts[-1][0]}", quiet)
                tw = time.perf_counter()
                task = SegmentTask(str(work), f"seg{k}.p{part}", script, task_settings(cfg.run).model_dump(),
                                   1 if is_batch(cfg.run) else threads, cfg.thermo_every)
                if is_batch(cfg.run):      # one job per part (wall time and memory sized for the segment)
                    map_tasks(run_segment_part, [task], cfg.run, label=f"equilibrate seg{k}", quiet=True,
                              work=(n_atoms, end - from_step))
                else:
                    log_k = work / f"seg{k}.p{part}.log"
                    desc = f"equilibrate {cfg.name} [segment {k + 1}/{len(cfg.segments)} {seg.name}]"

                    def on_step(s, log_k=log_k, desc=desc):
                        row = last_thermo(log_k) or {}
                        shown = {}
                        if "Temp" in row:
                            shown["T"] = f"{row['Temp']:.1f} K"
                        if "Press" in row:
                            shown["P"] = f"{row['Press'] * ATM / 1e6:.4g} MPa"
                        if "Density" in row:
                            shown["density"] = f"{row['Density'] * G_PER_CM3:.4g} kg/m3"
                        bar.update(completed=s, description=desc, step=s, **shown)

                    run_segment_part(task, on_step=on_step)
                md_wall += time.perf_counter() - tw
                # LAMMPS exited normally: this segment's checkpoints are whole
                mark_verified(work / "ckpt", [p.name for p in (work / "ckpt").glob(f"seg{k}.*.restart")])
                logs.append(work / f"seg{k}.p{part}.log")
                newest = max([int(p.name.split(".")[1]) for p in (work / "ckpt").glob(f"seg{k}.*.restart")] + [from_step])
                reached = end if done.exists() else min(newest, end)
                steps_run += reached - from_step
                stalled = 0 if reached > from_step else stalled + 1
                if stalled >= cfg.run.chain.max_stalled:
                    raise MdsphError(f"{work}: segment {k} resubmitted {stalled} times without progress; the wall-time "
                                     f"budget (run.chain.wall_s / job wall time minus run.chain.margin_s) is too short")
                if done.exists():
                    atomic_write_json(spec_path, spec)
                    # keep only the newest checkpoint of a finished segment (disk)
                    old = sorted((work / "ckpt").glob(f"seg{k}.*.restart"), key=lambda p: int(p.name.split(".")[1]))
                    for c in old[:-1]:
                        c.unlink()
            bar.update(completed=end)
            th = [t for t in (thermo_or_none(p) for p in logs) if t is not None]   # a part killed before its first row: nothing
            cols = {key: np.concatenate([t[key] for t in th]) for key in ("Step", "Temp", "Press", "Density", "Volume", "Lx", "Ly", "Lz")}
            step, *rest = analysis.dedupe_steps(cols["Step"], *(cols[k2] for k2 in ("Temp", "Press", "Density", "Volume", "Lx", "Ly", "Lz")))
            sel = (step >= begin) & (step <= end)
            if k > 0:
                sel &= step > begin  # first row repeats the previous segment's last
            if seg.ensemble in ("nvt", "npt"):
                from mdprops.thermo_check import check_temperature

                t_a, t_b = seg.temps()
                ramp = t_a + (t_b - t_a) * (step[sel] - begin) / seg.steps     # target of each row
                check_temperature(rest[0][sel], ramp, f"{config_path}: segment '{seg.name}' "
                                  f"(segments.{k}, log {logs[-1].name if logs else '?'})", smoke=cfg.smoke)
            time_s = t_seg0 + (step[sel] - begin) * seg.timestep_s
            trace_parts.append((step[sel], time_s, *(r[sel] for r in rest), np.full(int(sel.sum()), k)))
            t_seg0 += seg.steps * seg.timestep_s
            prev = f"seg{k}.restart"
            begin = end

    last = len(cfg.segments) - 1
    shutil.copyfile(work / f"seg{last}.restart", out_dir / "final.restart")
    shutil.copyfile(work / f"seg{last}.data", out_dir / "final.data")

    step, tsec, temp, press, dens, vol, lx, ly, lz, segid = (np.concatenate(c) for c in zip(*trace_parts))
    dens_si = dens * G_PER_CM3
    last_sel = segid == last
    d_mean, d_std, n_tail = analysis.tail_stats(dens_si[last_sel], cfg.tail_fraction)
    t_mean, _, _ = analysis.tail_stats(temp[last_sel], cfg.tail_fraction)
    p_mean, p_std, _ = analysis.tail_stats(press[last_sel] * ATM, cfg.tail_fraction)
    mass_kg = minfo["mass"] * GRAM_PER_MOL
    write_h5(out_dir / "data.h5", {
        "/trace/step": (step.astype(np.int64), "1"), "/trace/time": (tsec, "s"),
        "/trace/temperature": (temp, "K"), "/trace/pressure": (press * ATM, "Pa"),
        "/trace/density": (dens_si, "kg/m^3"), "/trace/volume": (vol * ANGSTROM ** 3, "m^3"),
        "/trace/lx": (lx * ANGSTROM, "m"), "/trace/ly": (ly * ANGSTROM, "m"), "/trace/lz": (lz * ANGSTROM, "m"),
        "/trace/segment": (segid.astype(np.int32), "1")},
        attrs={"/trace": {"segment_names": json.dumps([s.name for s in cfg.segments]), "mass_kg": mass_kg}})
    plot = plot_density_trace(tsec, dens_si, segid, [seg.name for seg in cfg.segments],
                              f"{cfg.name}: density {d_mean / 1000:.3f} $\\pm$ {d_std / 1000:.3f} g/cm$^3$",
                              out_dir / "plots" / "density.png", paper_line=cfg.structure.kind == "polyimide")

    chem = None
    if cfg.structure.kind in ("polyimide", "data") and isinstance(ff, ReaxFF):
        units = (int(np.prod(replicate)) if replicate else 1) if cfg.structure.kind == "polyimide" else None
        chem = chemistry_check(work / "min.data", out_dir / "final.data", units)
        units = chem.get("units")
        if chem["ok"] is False and not cfg.smoke:
            raise InstabilityError(
                f"equilibrate {cfg.name}: chemistry check failed: {chem['bonds_broken']} bonds broken, "
                f"{chem['bonds_formed']} formed, {chem['fragments_final']} fragments for {units} units "
                f"(e.g. broken {chem['examples_broken']}, formed {chem['examples_formed']}; atom ids of "
                f"{out_dir / 'final.data'}); the run's files are kept; lower the anneal temperature/pressure")
    inputs = []
    if isinstance(ff, ReaxFF):
        inputs.append(input_record(ff.path()))
    if cfg.structure.kind == "data":
        inputs.append(input_record(cfg.structure.path))
    results = {
        "n_atoms": n_atoms, "mass_kg": mass_kg,
        "timestep_s": cfg.segments[-1].timestep_s, "smoke": cfg.smoke, "force_field": ff.describe(),
        "density_mean_kg_m3": d_mean, "density_std_kg_m3": d_std, "density_tail_samples": n_tail,
        "temperature_mean_K": t_mean, "pressure_mean_Pa": p_mean, "pressure_std_Pa": p_std,
        "final_box_m": [float(lx[-1] * ANGSTROM), float(ly[-1] * ANGSTROM), float(lz[-1] * ANGSTROM)],
        "total_steps": int(total), "simulated_time_s": float(t_seg0),
        "structure": sinfo, "threads": threads,
        "final_structure_check": structure_check(out_dir / "final.data"),
        "chemistry_check": chem,
        "force_field_file": ff.record() if isinstance(ff, ReaxFF) else None,
        "md_katom_steps_per_s": (n_atoms * steps_run / md_wall / 1e3) if md_wall > 0 else None,
    }
    files = [out_dir / "data.h5", out_dir / "final.data", out_dir / "final.restart", plot]
    # the atom trajectory of every segment (LAMMPS dumps read by MDAnalysis) as H5MD
    from ..trajectory import dumps_to_h5md

    parts, t0_s, b0 = [], 0.0, 0
    for k, seg in enumerate(cfg.segments):
        dumps = sorted(work.glob(f"seg{k}.p*.dump"), key=lambda p: int(p.name.split(".p")[1].split(".")[0]))
        starts = [(complete_step_range([d.with_suffix(".log")]) or (None,))[0] for d in dumps]
        for i, d in enumerate(dumps):
            # part i's frames up to the step the next part (that printed a row) resumed from
            nxt = next((s for s in starts[i + 1:] if s is not None), None)
            parts.append((d, b0, t0_s, seg.timestep_s, None, nxt))
        t0_s += seg.steps * seg.timestep_s
        b0 += seg.steps
    traj = dumps_to_h5md(work / "min.data", parts, out_dir / "trajectory.h5md", name=cfg.name)
    results["trajectory_frames"] = traj["frames"]
    if traj["frames"]:
        files.append(out_dir / "trajectory.h5md")
    return {"results": results, "files": files, "inputs": inputs}


def plot_density_trace(time_s: np.ndarray, density_kg_m3: np.ndarray, segment: np.ndarray, names: list[str],
                       title: str, path: Path, paper_line: bool = True) -> Path:
    """The density convergence plot: density (g/cm^3) vs time (ps), one colour per segment,
    the paper's 1.36 g/cm^3 as a dotted line (polyimide only)."""
    import matplotlib

    fig, ax = figure()
    # one distinct colour per segment (the default cycle repeats after 10)
    cmap = matplotlib.colormaps["tab10" if len(names) <= 10 else "tab20"]
    for k, name in enumerate(names):
        s = segment == k
        ax.plot(time_s[s] * 1e12, density_kg_m3[s] / 1000, color=cmap(k % cmap.N), label=name)
    if paper_line:
        ax.axhline(1.36, color="k", ls=":", lw=0.8, label="paper 1.36 g/cm$^3$")
    ax.set_xlabel("time (ps)")
    ax.set_ylabel("density (g/cm$^3$)")
    ax.set_title(title)
    if len(names) > 5:   # outside the axes, so it never hides the curve
        ax.legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.02, 1.0), frameon=False)
    else:
        ax.legend(fontsize=8)
    return save_figure(fig, path)
