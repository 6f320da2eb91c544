"""``simulate`` stage: run a scene and write its artefacts.

Writes into the output directory: ``particles.h5`` (H5MD), ``vtu/*.vtu`` + ``<scene>.pvd``,
``plots/*.png``, ``checkpoint.h5`` while running (removed at the end) and, by the caller,
``summary.json``. Probe histories, errors against the reference and plots are computed
from ``particles.h5`` after the run, so a resumed run reports exactly what an uninterrupted
one would.
"""
from __future__ import annotations

import time as _time
from pathlib import Path

import numpy as np

from mdsph.errors import StabilityLimitError, as_interrupt
from mdsph import signals
from mdsph.progress import info, progress_bar

from .cost import check_size, check_steps, estimate_particles
from . import _threads
from ._threads import set_threads
from .boundary_conditions import build_boundary_conditions, run_implicit_bc
from .heat_tiles import heat_tiles_for
from .kernels.heat import explicit_heat_steps_ledger, explicit_heat_steps_tiled
from .energy_ledger import ENERGY_TOLERANCE, balance, balance_summary
from .output import read_probe_history
from .particles import ParticleSet, build_particles
from .run_record import (SceneRun, make_plots, material_inputs, reference_errors,
                         seconds_since_process_start)
from .scene import Scene
from .thermal import check_state, output_schedule, run_implicit


def derived_fields(ps: ParticleSet, T: np.ndarray) -> dict[str, np.ndarray]:
    """Fields written at every output time of a thermal-only scene."""
    out = {"temperature": T.copy()}
    has_mech = np.isfinite(ps.bulk_modulus) & np.isfinite(ps.alpha)
    if has_mech.any():
        dT = T - ps.T_ref
        out["thermal_strain"] = np.where(np.isfinite(ps.alpha), ps.alpha * dT, 0.0)
        out["constrained_thermal_stress"] = np.where(has_mech, -3.0 * ps.bulk_modulus * ps.alpha * dT, 0.0)
    return out


def run_scene(scene: Scene, out_dir: Path, *, scene_path: str | None = None, quiet: bool = False,
              resume: bool = False) -> dict:
    """Run ``scene`` and write its data files. Returns ``{"results": ..., "files": [...]}``."""
    if "mechanical" in scene.physics:
        from .simulate_coupled import run_coupled_scene

        return run_coupled_scene(scene, out_dir, scene_path=scene_path, quiet=quiet, resume=resume)
    t_wall0 = _time.perf_counter()
    out_dir = Path(out_dir)
    threads = set_threads(scene.numerics.threads)
    check_size(scene, scene_path, out_dir)
    if scene.time.dt != "auto":
        check_steps(scene, float(scene.time.dt), estimate_particles(scene), "the given", scene_path)
    ps = build_particles(scene, scene_path)
    t_build0 = _time.perf_counter()
    from .operator_cache import thermal_operator_with_limit   # built once per particle set, then cached
    op, limit, limit_method = thermal_operator_with_limit(ps, scene.heat_sources, scene.numerics.laplacian,
                                                          need_limit=scene.time.integrator == "explicit")
    bcs = build_boundary_conditions(scene, ps, str(scene_path or "<scene>"))  # None: no surface heat/tables
    t_build = _time.perf_counter() - t_build0
    times = output_schedule(scene.time.end, scene.time.outputs)

    # --- time step
    if limit is not None and bcs is not None and bcs.max_loss_rate(op.heat_capacity) > 0:
        limit, limit_method = bcs.stability_limit(limit, op.heat_capacity), limit_method + "+surface_losses"
    paper_limit = float(np.min(1.5 * ps.rho * ps.c * ps.h ** 2 / ps.k))  # paper Eq. (Thermal_time_integration) as printed
    tc = scene.time
    if tc.integrator == "explicit":
        if tc.dt == "auto":
            dt_max = tc.dt_fraction * limit
        else:
            dt_max = float(tc.dt)
            if dt_max > limit and not tc.force_dt:
                raise StabilityLimitError(
                    f"{scene_path}: key 'time.dt': got {dt_max:g} s, above the explicit stability limit "
                    f"{limit:.6g} s of this scene ({limit_method}); use dt <= {limit:.6g}, 'auto', or set "
                    f"time.force_dt: true to run it anyway")
    else:
        dt_max = None if tc.dt == "auto" else float(tc.dt)
    if dt_max is not None:
        check_steps(scene, dt_max, ps.n, "the explicit" if tc.dt == "auto" else "the given", scene_path)

    vals = np.concatenate([ps.T_init, ps.T_fixed[ps.fixed]])
    bounds = (float(vals.min()), float(vals.max()))
    # with sources the maximum principle still bounds a stable step: each step moves max(T) up
    # by at most dt max(src) and min(T) down by dt max(-src) -> a runaway (|T| ~ 1e42 from a dt
    # just above the limit) is caught at the first chunk that leaves the widening band
    src_rate = (float(max(op.src.max(), 0.0)), float(max(-op.src.min(), 0.0))) if scene.heat_sources else (0.0, 0.0)
    if bcs is not None:   # ambient and held-table temperatures bound the range too; fluxes widen it
        bounds = (min(bounds[0], bcs.temperature_range[0]), max(bounds[1], bcs.temperature_range[1]))
        up, down = bcs.heating_rates(op.heat_capacity)
        src_rate = (src_rate[0] + up, src_rate[1] + down)

    from . import plot_worker
    plot_worker.start()     # matplotlib loads in a forked worker while the run goes (before any file is open)
    run = SceneRun(scene, ps, out_dir, {"scene": scene.name, "dx": ps.dx, "h": ps.h, "dimension": ps.dim,
                                        "laplacian": scene.numerics.laplacian, "integrator": tc.integrator},
                   resume=resume and tc.integrator == "explicit", quiet=quiet,
                   static={"initial_position": ps.x, "material_id": ps.material_id, "body_id": ps.body_id,
                           "fixed_temperature": ps.fixed.astype(np.int8),
                           "thermal_volume": op.volume, "thermal_mass": ps.rho * op.volume})
    ledger = {"boundary_J": 0.0, "surface_J": 0.0}   # boundary_J: held particles + surface heat
    e0 = op.thermal_energy(ps.T_init)

    def on_output(k: int, t: float, T: np.ndarray, step: int = 0):
        bal = energy_balance(op, T, e0, ledger["boundary_J"], t)
        obs = {f"energy/{key}": val for key, val in bal.items() if key != "time_s"}
        if bcs is not None:
            obs["energy/surface_heat_energy_J"] = ledger["surface_J"]
        run.write_output(k, step, t, ps.x, derived_fields(ps, T), observables=obs)

    t_int0 = _time.perf_counter()
    startup = seconds_since_process_start()
    ok = interrupted = False
    try:
        with signals.deferred(), \
                progress_bar(f"simulate {scene.name}", total=float(scene.time.end), quiet=quiet, unit="s") as bar:
            if tc.integrator == "explicit":
                stats = _explicit_with_checkpoints(op, ps, times, dt_max, run, on_output, (bounds, src_rate),
                                                   scene.numerics.chunk_steps, bar, ledger, bcs=bcs)
                T = stats.pop("T")
            elif bcs is not None:
                done_bc = [0]         # run_implicit_bc reports once per step: count them for `step`

                def on_step_bc(t):
                    done_bc[0] += 1
                    bar.update(completed=t, step=done_bc[0])
                    signals.check()

                stats = run_implicit_bc(op, bcs, ps.T_init.copy(), times, scheme=tc.implicit_scheme, dt=dt_max,
                                        steps_per_output=tc.implicit_steps_per_output,
                                        on_output=lambda k, t, T_: on_output(k, t, T_, step=done_bc[0]),
                                        check=lambda T_, s_, t_: check_state(T_, s_, t_, ps.x, _band((bounds, src_rate), t_)),
                                        on_progress=on_step_bc, ledger=ledger)
                T = stats.pop("T")
            else:
                done = [0]            # run_implicit reports once per step: count them for `step`

                def on_step(t):
                    done[0] += 1
                    bar.update(completed=t, step=done[0])
                    signals.check()

                stats = run_implicit(op, ps.T_init.copy(), times, scheme=tc.implicit_scheme, dt=dt_max,
                                     steps_per_output=tc.implicit_steps_per_output,
                                     on_output=lambda k, t, T_: on_output(k, t, T_, step=done[0]),
                                     x=ps.x, bounds=None if scene.heat_sources else bounds,
                                     on_progress=on_step, ledger=ledger)
                T = stats.pop("T")
        ok = True
    except (KeyboardInterrupt, SystemError) as exc:
        ki = as_interrupt(exc)
        if ki is None:
            raise
        interrupted = True
        raise ki from None
    finally:
        # keep what was written (last good outputs) even when the run went unstable
        if not ok:
            plot_worker.abandon()
        run.close(ok, interrupted)
    t_int = _time.perf_counter() - t_int0
    run.verify(times)
    energy_final = energy_balance(op, T, e0, ledger["boundary_J"], float(times[-1]))

    hist = read_probe_history(out_dir / "particles.h5")
    errors = reference_errors(scene, ps, hist)
    files = [out_dir / "particles.h5"]
    if run.vtu is not None:
        files.append(run.vtu.pvd)
    files += make_plots(scene, ps, hist, out_dir)
    plot_worker.finish()
    steps = stats["steps"]
    results = {
        "particles": ps.n,
        "free_particles": int(np.count_nonzero(~ps.fixed)),
        "threads": threads,
        "thread_wait_policy": _threads.WAIT_POLICY,
        "integrator": tc.integrator,
        "laplacian": scene.numerics.laplacian,
        "dt_s": stats.get("dt_s", dt_max),
        "stability_limit_s": limit,
        "stability_limit_method": limit_method,
        "paper_thermal_dt_formula_s": paper_limit,
        "steps": steps,
        "operator_build_s": round(t_build, 4),
        "integration_s": round(t_int, 4),
        "particle_steps_per_s": (stats.get("steps_this_process", steps) * ps.n / t_int)
        if t_int > 0 and tc.integrator == "explicit" else None,
        "correction_fallbacks": op.correction_fallbacks,
        "heat_consistency_residual": op.consistency_residual,
        "heat_consistency_ok": (bool(op.consistency_residual <= CONSISTENCY_TOLERANCE)
                                if scene.numerics.laplacian == "conservative" else None),
        "energy_balance": balance_summary(out_dir / "particles.h5", energy_final),
        "output_times_s": times,
        "final_temperature_range_K": [float(np.min(T)), float(np.max(T))],
        "errors_vs_reference": errors,
        "resumed_from_s": run.resumed["t"] if run.resumed else None,
        "wall_s": round(_time.perf_counter() - t_wall0, 4),
        "process_start_to_first_step_s": startup,
    }
    if "factorisations" in stats:
        results["factorisations"] = stats["factorisations"]
    if not quiet:
        info(f"[green]simulate {scene.name}[/]: {ps.n} particles, {steps} steps, "
             f"{t_int:.2f} s integration", quiet)
        eb = results["energy_balance"]
        if not eb["ok"]:
            info(f"[yellow]energy balance[/]: residual {eb['final']['relative_residual']:.3g} (relative) exceeds "
                 f"{ENERGY_TOLERANCE:g}" + (" (the 'corrected' scheme is not conservative at free faces)"
                                            if scene.numerics.laplacian == "corrected" else ""), quiet)
        if results["heat_consistency_ok"] is False:
            info(f"[yellow]heat operator[/]: the conservative weights meet the consistency conditions only to "
                 f"{op.consistency_residual:.3g} (relative; tolerance {CONSISTENCY_TOLERANCE:g}) with "
                 f"{op.correction_fallbacks} weights clipped: energy is still conserved, but the Laplacian is less "
                 f"accurate near faces and edges (known in 3D: docs/thermal-solver.md)", quiet)
        for name, errs in errors.items():
            txt = ", ".join(f"{e['time']:g} s: {e['max_abs_temperature_error_K']:.3g} K" for e in errs)
            info(f"  max |T - analytical| along '{name}': {txt}", quiet)
    return {"results": results, "files": files, "inputs": material_inputs(ps), "after_summary": [run.finish]}


def _band(bounds, t: float) -> tuple[float, float]:
    """Physical temperature range at time t: the initial/held range widened by the largest
    source (sink) heating rate times t, plus 5% slack of the source part (corrected Laplacian)."""
    (lo, hi), (up, down) = bounds
    return lo - 1.05 * down * t, hi + 1.05 * up * t


def energy_balance(op, T: np.ndarray, e0: float, boundary_J: float, t: float) -> dict:
    """The run's energy ledger at time ``t`` (:func:`sphsolver.energy_ledger.balance`): thermal
    energy of the free particles, energy that entered through held particles and from sources
    since t = 0, and the balance residual E(t) - E(0) - boundary - sources."""
    return balance(op.thermal_energy(T), e0, boundary_J, op.source_power * t, t)


#: largest relative moment residual of the conservative weights called consistent: the 1D rod reaches
#: 2e-14, the paper's 2D plate 7.4e-4 (its midline error vs the series stays <= 0.25 K); 3D boxes
#: stop at 3-4e-2 and the meshed bracket at 0.47 (docs/thermal-solver.md, known limits)
CONSISTENCY_TOLERANCE = 1e-2


def _explicit_with_checkpoints(op, ps, times, dt_max, run: SceneRun, on_output, bounds, chunk, bar,
                               ledger: dict, bcs=None) -> dict:
    """Forward Euler through ``times`` with checkpoints at chunk boundaries; resumable.

    The step count of each output interval is fixed from the interval's span, so a resumed
    run takes exactly the steps an uninterrupted one would (bitwise identical results).
    """
    T = ps.T_init.copy()
    work = np.empty_like(T)
    tiles = heat_tiles_for(ps.x, op) if bcs is None else None
    k0, done0, step = 0, 0, 0
    if run.resumed is not None:
        meta, arr = run.resumed, run.resumed_arrays
        T[:] = arr["T"]
        k0, done0, step = meta["interval"], meta["done"], meta["step"]
        ledger["boundary_J"] = float(meta.get("boundary_J", 0.0))
        ledger["surface_J"] = float(meta.get("surface_J", 0.0))
    steps_here = 0
    for k in range(k0, len(times)):
        t_out = times[k]
        t_prev = times[k - 1] if k > 0 else 0.0
        if k > 0:
            span = t_out - t_prev
            nsteps = max(1, int(np.ceil(span / dt_max * (1 - 1e-12))))  # dt_max may be inf (no conduction)
            dt = span / nsteps
            done = done0 if k == k0 else 0
            while done < nsteps:
                m = min(chunk, nsteps - done)
                if tiles is not None:   # mid-size scenes: both cores, bitwise the whole-array step
                    ledger["boundary_J"] += explicit_heat_steps_tiled(T, work, tiles.arrays(), dt, m)
                elif bcs is None:
                    ledger["boundary_J"] += explicit_heat_steps_ledger(T, work, op.nbr, op.cnt, op.a, op.src, dt, m,
                                                                       op.heat_capacity, op.held_rows)
                else:   # surface heat and held-temperature tables (sphsolver.boundary_conditions)
                    e_held, e_surf = bcs.explicit_steps(T, work, op, dt, m, t_prev + done * dt)
                    ledger["boundary_J"] += e_held + e_surf
                    ledger["surface_J"] += e_surf
                done += m
                step += m
                steps_here += m
                check_state(T, step, t_prev + done * dt, ps.x, _band(bounds, t_prev + done * dt))
                bar.update(completed=t_prev + done * dt, step=step)
                signals.check()              # a SIGINT/SIGTERM is raised here, between chunks
                if done < nsteps:
                    run.checkpoint({"t": t_prev + done * dt, "interval": k, "done": done, "step": step,
                                    "boundary_J": ledger["boundary_J"], "surface_J": ledger["surface_J"]}, {"T": T})
        if k < len(run.frame_times):
            continue
        on_output(k, t_out, T, step=step)
        run.checkpoint({"t": t_out, "interval": k + 1, "done": 0, "step": step,
                        "boundary_J": ledger["boundary_J"], "surface_J": ledger["surface_J"]}, {"T": T}, force=True)
    return {"steps": step, "steps_this_process": steps_here, "T": T}

