"""``expansion`` stage: NPT at T0, then NPT at each target temperature -> box length vs T.

Reading of the paper ("10 K to 100 K in 10 K steps", T0 = 300 K): the target temperatures are
T0 + 10, ..., T0 + 100 K (the paper's L(T) fit with alpha(T) secant from T0 reproduces its
4.72e-5 /K only for targets above T0); ``temperatures_K`` is a free list. Each target run starts
from the T0 state, ramps T0 -> T over ``ramp_steps`` and holds T for ``hold_steps``; its length
is the mean over the last ``average_fraction`` of the hold. The T0 point itself is the tail
of the reference run and is the first entry of the series -- or, with ``reference_in_series:
false``, a target at T0 like the others (same ramp + hold history from the reference's end),
which cancels a structural drift common to all points.

Each point's standard error is that of a correlated mean, from the statistical inefficiency of
the volume rows in its averaging window (``analysis.mean_with_error``; the barostat makes the
volume oscillate, so neighbouring rows are far from independent), propagated to L = V^(1/3);
the window's drift (a least-squares trend over five blocks) is recorded beside it, since a
point whose volume still moves is a transient, not an equilibrium length.
"""
from __future__ import annotations

from typing import Annotated

import time
from pathlib import Path
from typing import Literal, Optional

import numpy as np
from pydantic import Field, model_validator

from .. import analysis, scripts
from ..chain import ChainSequence, ChainedRun, chained_thermo, checkpoint_interval, run_sequence
from ..cluster import is_batch, task_settings
from ..executor import map_tasks
from ..settings import choose_threads, choose_workers
from ..units import ANGSTROM, ATM, FS
from ..trajectory import chain_pieces, interval
from .common import EquilibratedState, StageBase, figure, reset_work, save_figure, write_h5, write_trajectories


class ExpansionConfig(StageBase):
    reference_temperature_K: float = Field(300.0, gt=0, le=1e5, description="T0 (paper: 300 K)")
    pressure_Pa: float = Field(101325.0, description="NPT pressure (paper: 1 atm)")
    temperatures_K: list[Annotated[float, Field(gt=0, le=1e5)]] = Field([310, 320, 330, 340, 350, 360, 370, 380, 390, 400], min_length=1,
                                        description="target temperatures (reading: T0 + 10 ... T0 + 100 K)")
    reference_steps: int = Field(100000, ge=1, description="NPT steps at T0 before the series")
    ramp_steps: int = Field(20000, ge=0, description="T0 -> T ramp steps of each target run")
    hold_steps: int = Field(80000, ge=1, description="steps at T of each target run (paper total 100,000)")
    average_fraction: float = Field(0.5, gt=0, le=1, description="length = mean over this last fraction of the hold")
    tdamp_s: float = Field(1e-14, gt=0)
    pdamp_s: float = Field(1e-13, gt=0)
    couple: Literal["iso", "aniso"] = "iso"
    seed: int = Field(2024, description="velocity seed of the reference run")
    reference_in_series: bool = Field(
        True, description="the T0 point of the series is the tail of the reference run (true, the paper's "
                          "reading) or comes from the targets only (false: list T0 itself among "
                          "temperatures_K, so every point has the same history -- ramp + hold from the "
                          "reference's end -- and a structural drift common to all points cancels in "
                          "L(T) - L(T0)); the reference tail is then reported beside the series")

    @model_validator(mode="after")
    def _check(self):
        if not self.reference_in_series and not any(abs(t - self.reference_temperature_K) < 1e-9
                                                    for t in self.temperatures_K):
            raise ValueError(f"[key temperatures_K] reference_in_series is false, so temperatures_K must list the reference "
                             f"temperature {self.reference_temperature_K:g} K itself (the T0 point of the series)")
        return self


def _run(task: ChainSequence):
    return run_sequence(task)


def _tail(th: dict, fraction: float, dt_row_s: float) -> dict[str, float]:
    """Means and standard errors (``<key>_error``) over the last ``fraction`` of a run's rows,
    the cube length ``L`` = V^(1/3) [A] with ``L_error`` = L sigma_V / (3 V), the volume's
    statistical inefficiency ``g`` (rows), the number of rows and the relative volume drift
    across the window (``volume_drift``, with its standard error)."""
    out = {}
    n = max(1, int(round(len(th["Volume"]) * fraction)))
    for k in ("Temp", "Lx", "Ly", "Lz", "Volume"):
        m, se, g, _ = analysis.mean_with_error(np.asarray(th[k], float)[-n:])
        out[k], out[f"{k}_error"] = m, se
        if k == "Volume":
            out["g"] = g
    out["L"] = out["Volume"] ** (1 / 3)
    out["L_error"] = out["L"] * out["Volume_error"] / (3.0 * out["Volume"])
    out["rows"] = n
    v = np.asarray(th["Volume"], float)[-n:]
    nb = 5
    if v.size >= 3 * nb:
        blocks = np.array_split(v, nb)
        times = np.cumsum([0] + [len(b) for b in blocks[:-1]]) * dt_row_s     # block start times [s]
        tr = analysis.block_trend([b.mean() for b in blocks], times)
        span = float(times[-1] - times[0])
        out["volume_drift"] = tr["slope_per_s"] * span / out["Volume"]
        out["volume_drift_error"] = tr["slope_se_per_s"] * span / out["Volume"]
    else:
        out["volume_drift"] = out["volume_drift_error"] = float("nan")
    return out


def build_runs(cfg: ExpansionConfig, state, work: Path, threads1: int, threads: int
               ) -> tuple[ChainedRun, list[ChainSequence]]:
    """The chained runs of the stage (nothing is run): the reference run at T0, and per target
    temperature a sequence (ramp from the reference state, then hold)."""
    ff = state.force_field
    rs = task_settings(cfg.run).model_dump()
    ref_dir = work / "reference"
    common = dict(timestep_fs=cfg.timestep_s / FS, p_atm=cfg.pressure_Pa / ATM, tdamp_fs=cfg.tdamp_s / FS,
                  pdamp_fs=cfg.pdamp_s / FS, couple=cfg.couple, thermo_every=cfg.thermo_every,
                  restart_every=checkpoint_interval(cfg.run.restart_every, cfg.thermo_every))

    def every(steps: int) -> int:
        return interval(cfg.trajectory_every, cfg.thermo_every, steps)

    fresh, resume = scripts.chained_npt_scripts(
        ff, start_data=str(Path(state.data).resolve()), t0=cfg.reference_temperature_K,
        t1=cfg.reference_temperature_K, fix_id="hold", begin=0, steps=cfg.reference_steps, seed=cfg.seed,
        final=["write_data reference.data nocoeff"], dump_every=every(cfg.reference_steps), **common)
    ref = ChainedRun(str(ref_dir), "run", state.header() + fresh, state.header() + resume, 0, cfg.reference_steps,
                     cfg.thermo_every, rs, threads1, {"reference": cfg.reference_temperature_K})
    ref_data = str((ref_dir / "reference.data").resolve())
    t_every = every(cfg.ramp_steps + cfg.hold_steps)     # one trajectory per temperature: ramp, then hold
    tasks = []
    for T in cfg.temperatures_K:
        wd = work / f"T_{T:g}"
        runs = []
        if cfg.ramp_steps > 0:
            fr, rr = scripts.chained_npt_scripts(
                ff, start_data=ref_data, t0=cfg.reference_temperature_K, t1=float(T), fix_id="ramp", begin=0,
                steps=cfg.ramp_steps, final=["write_restart final.restart"], dump_every=t_every, **common)
            runs.append(ChainedRun(str(wd / "ramp"), "run", state.header() + fr, state.header() + rr, 0,
                                   cfg.ramp_steps, cfg.thermo_every, rs, threads, {"T": T, "phase": "ramp"}))
        start = dict(start_restart=str((wd / "ramp" / "final.restart").resolve())) if cfg.ramp_steps > 0 \
            else dict(start_data=ref_data)
        fh, rh = scripts.chained_npt_scripts(
            ff, **start, t0=float(T), t1=float(T), fix_id="hold", begin=cfg.ramp_steps, steps=cfg.hold_steps,
            dump_every=t_every, **common)
        runs.append(ChainedRun(str(wd / "hold"), "run", state.header() + fh, state.header() + rh, cfg.ramp_steps,
                               cfg.ramp_steps + cfg.hold_steps, cfg.thermo_every, rs, threads, {"T": T, "phase": "hold"}))
        tasks.append(ChainSequence(runs))
    return ref, tasks


def run_expansion(cfg: ExpansionConfig, out_dir: Path, *, quiet: bool = False, force: bool = False,
                  config_path: Optional[str] = None) -> dict:
    state = EquilibratedState(cfg.input)
    work = reset_work(out_dir, force)
    ff = state.force_field
    t0w = time.perf_counter()
    ref_dir = work / "reference"
    batch = is_batch(cfg.run)
    threads1 = 1 if batch else choose_threads(cfg.run, 1)
    workers = choose_workers(cfg.run, len(cfg.temperatures_K))
    threads = 1 if batch else choose_threads(cfg.run, workers)
    ref, tasks = build_runs(cfg, state, work, threads1, threads)
    map_tasks(_run, [ChainSequence([ref])], cfg.run, label=f"expansion {cfg.name}: T0 run", quiet=quiet,
              work=(state.n_atoms, cfg.reference_steps))
    map_tasks(_run, tasks, cfg.run, label=f"expansion {cfg.name}", quiet=quiet,
              work=(state.n_atoms, cfg.ramp_steps + cfg.hold_steps))
    wall = time.perf_counter() - t0w
    dt = cfg.timestep_s
    traj, traj_files = write_trajectories(out_dir, state.data, {
        "reference": (chain_pieces(ref_dir, dt), interval(cfg.trajectory_every, cfg.thermo_every, cfg.reference_steps)),
        **{f"T_{T:g}": ([p for r in seq.runs for p in chain_pieces(Path(r.workdir), dt)],
                        interval(cfg.trajectory_every, cfg.thermo_every, cfg.ramp_steps + cfg.hold_steps))
           for T, seq in zip(cfg.temperatures_K, tasks)}})
    dt_row = cfg.thermo_every * cfg.timestep_s
    ref_row = (cfg.reference_temperature_K, _tail(chained_thermo(ref_dir), cfg.average_fraction, dt_row))
    rows = [ref_row] if cfg.reference_in_series else []
    for T in cfg.temperatures_K:
        rows.append((float(T), _tail(chained_thermo(work / f"T_{T:g}" / "hold"), cfg.average_fraction, dt_row)))
    target = np.array([r[0] for r in rows])
    temp = np.array([r[1]["Temp"] for r in rows])
    from mdprops.thermo_check import check_temperature

    for tgt, got in zip(target, temp):
        check_temperature([got], float(tgt), f"{config_path}: expansion run at {tgt:g} K (averaged thermo)",
                          smoke=cfg.smoke or state.smoke)
    length = np.array([r[1]["L"] for r in rows]) * ANGSTROM
    length_err = np.array([r[1]["L_error"] for r in rows]) * ANGSTROM
    lx, ly, lz = (np.array([r[1][k] for r in rows]) * ANGSTROM for k in ("Lx", "Ly", "Lz"))
    lxe, lye, lze = (np.array([r[1][f"{k}_error"] for r in rows]) * ANGSTROM for k in ("Lx", "Ly", "Lz"))
    temp_err = np.array([r[1]["Temp_error"] for r in rows])
    g_rows = np.array([r[1]["g"] for r in rows])
    n_rows = np.array([r[1]["rows"] for r in rows], dtype=np.int64)
    drift = np.array([r[1]["volume_drift"] for r in rows])
    drift_err = np.array([r[1]["volume_drift_error"] for r in rows])
    write_h5(Path(out_dir) / "data.h5", {
        "/series/target_temperature": (target, "K"), "/series/temperature": (temp, "K"),
        "/series/temperature_error": (temp_err, "K"),
        "/series/length": (length, "m"), "/series/length_x": (lx, "m"), "/series/length_y": (ly, "m"),
        "/series/length_z": (lz, "m"), "/series/length_error": (length_err, "m"),
        "/series/length_x_error": (lxe, "m"), "/series/length_y_error": (lye, "m"),
        "/series/length_z_error": (lze, "m"), "/series/volume_statistical_inefficiency": (g_rows, "rows"),
        "/series/rows_averaged": (n_rows, "1"), "/series/volume_drift": (drift, "1"),
        "/series/volume_drift_error": (drift_err, "1")},
        attrs={"/series": {"reference_temperature": cfg.reference_temperature_K, "pressure": cfg.pressure_Pa,
                           "reference_in_series": cfg.reference_in_series,
                           "error_method": "standard error of the mean from the statistical inefficiency "
                                           "of the volume rows (Sokal window), propagated to V^(1/3)",
                           "drift_method": "least-squares trend of five block means across the averaging "
                                           "window, relative to the mean volume"}})
    alpha_lin = alpha_lin_err = float("nan")
    if len(rows) >= 3 and np.ptp(temp) > 0 and np.all(length_err > 0):
        from ..fit.fitting import polyfit

        lf = polyfit(temp, length, 1, sigma=length_err, what="L(T) linear")
        L0 = float(lf(cfg.reference_temperature_K))
        alpha_lin, alpha_lin_err = float(lf.coef[0] / L0), float(lf.stderr[0] / L0)
    elif len(rows) >= 2 and np.ptp(temp) > 0:
        c = np.polyfit(temp, length, 1)
        alpha_lin = float(c[0] / np.polyval(c, cfg.reference_temperature_K))
    fig, ax = figure()
    ax.errorbar(temp, length * 1e10, yerr=length_err * 1e10, xerr=temp_err, fmt="o", capsize=3)
    ax.set_xlabel("temperature (K)")
    ax.set_ylabel("box length (A)")
    ax.set_title(f"{cfg.name}: linear alpha ~ {alpha_lin:.3g} /K")
    plot = save_figure(fig, Path(out_dir) / "plots" / "length_temperature.png")
    n = state.n_atoms
    steps = cfg.reference_steps + len(cfg.temperatures_K) * (cfg.ramp_steps + cfg.hold_steps)
    results = {"n_atoms": n, "timestep_s": cfg.timestep_s, "smoke": cfg.smoke or state.smoke,
               "force_field": ff.describe(), "reference_temperature_K": cfg.reference_temperature_K,
               "n_points": len(rows), "pressure_Pa": cfg.pressure_Pa,
               "reference_in_series": cfg.reference_in_series,
               "reference_tail": {"temperature_K": float(ref_row[1]["Temp"]),
                                  "length_m": float(ref_row[1]["L"] * ANGSTROM),
                                  "length_error_m": float(ref_row[1]["L_error"] * ANGSTROM),
                                  "volume_drift": float(ref_row[1]["volume_drift"]),
                                  "volume_drift_error": float(ref_row[1]["volume_drift_error"])},
               "alpha_linear_per_K": alpha_lin, "alpha_linear_error_per_K": alpha_lin_err,
               "points": [{"target_temperature_K": float(a), "temperature_K": float(b), "temperature_error_K": float(c),
                           "length_m": float(d), "length_error_m": float(e), "volume_statistical_inefficiency_rows": float(f),
                           "rows_averaged": int(g), "volume_drift": float(h), "volume_drift_error": float(i)}
                          for a, b, c, d, e, f, g, h, i in zip(target, temp, temp_err, length, length_err, g_rows,
                                                               n_rows, drift, drift_err)],
               "threads": threads, "workers": workers, "trajectories": traj,
               "katom_steps_per_s": n * steps / wall / 1e3 if wall > 1e-3 else None}
    return {"results": results, "files": [Path(out_dir) / "data.h5", plot, *traj_files], "inputs": state.inputs()}
