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

import h5py
import numpy as np

from mdsph.errors import ArtefactError, StabilityLimitError, as_interrupt
from mdsph import signals
from mdsph.progress import info, progress_bar
from mdsph.safeio import ensure_subdir

from . import checkpoint as ckpt
from .cost import check_size, check_steps, estimate_particles
from . import _threads
from ._threads import set_threads
from .analytical import slab_series
from .kernels.heat import explicit_heat_steps_ledger
from .output import H5MDWriter, ResumeMismatch, VTUSeries
from .particles import ParticleSet, build_particles
from .scene import Scene
from .thermal import check_state, output_schedule, run_implicit


def derived_fields(ps: ParticleSet, T: np.ndarray) -> dict[str, np.ndarray]:
    """Fields written at every output time of a thermal-only scene."""
    out = {"temperature": T.copy()}
    has_mech = np.isfinite(ps.bulk_modulus) & np.isfinite(ps.alpha)
    if has_mech.any():
        dT = T - ps.T_ref
        out["thermal_strain"] = np.where(np.isfinite(ps.alpha), ps.alpha * dT, 0.0)
        out["thermal_stress"] = np.where(has_mech, -3.0 * ps.bulk_modulus * ps.alpha * dT, 0.0)
    return out


def reference_solution(scene: Scene, ps: ParticleSet, idx: np.ndarray, t: float) -> dict | None:
    ref = scene.analysis.reference
    if ref is None:
        return None
    axis = "xyz".index(ref.axis)
    mat = ps.materials[list(scene.materials).index(ref.material)]
    xs = ps.x[idx, axis] - ref.origin
    T = slab_series(xs, t, ref.length, ref.initial_temperature, ref.boundary_temperature, mat.diffusivity)
    out = {"temperature": T}
    K, alpha = mat.bulk_modulus, mat.get("thermal_expansion")
    if K is not None and alpha is not None:
        out["thermal_stress"] = -3.0 * K * alpha * (T - ps.T_ref[idx])
        out["thermal_strain"] = alpha * (T - ps.T_ref[idx])
    return out


def material_inputs(ps: ParticleSet) -> list[dict]:
    """Provenance of every material card the scene read (path as resolved, sha256)."""
    return [{"path": m.source, "sha256": m.card_sha256, "schema": "mdsph.material_card", "schema_version": 1}
            for m in ps.materials if m.card_sha256 is not None]


def _seconds_since_process_start() -> float | None:
    """Seconds since this process was created (interpreter start, imports, numba loading)."""
    try:
        import psutil

        return round(_time.time() - psutil.Process().create_time(), 3)
    except Exception:  # pragma: no cover - psutil missing or unsupported platform
        return None


class SceneRun:
    """Output and checkpoint bookkeeping shared by the thermal and the coupled drivers."""

    def __init__(self, scene: Scene, ps: ParticleSet, out_dir: Path, parameters: dict, *,
                 resume: bool, quiet: bool):
        self.scene, self.ps, self.out_dir, self.quiet = scene, ps, Path(out_dir), quiet
        self.digest = ckpt.scene_digest(scene)
        self.state = ckpt.load(self.out_dir, self.digest) if resume else None
        if not resume:
            ckpt.remove(self.out_dir)
        frames = self.state[0]["frames_written"] if self.state else None
        times = self.state[0]["frame_times"] if self.state else None
        lo, hi = ps.x.min(axis=0), ps.x.max(axis=0)
        try:
            self.h5 = H5MDWriter(self.out_dir / "particles.h5", ps.dim, ps.n, lo, hi, parameters,
                                 resume_frames=frames)
        except ResumeMismatch as exc:
            # the trajectory does not hold what the checkpoint promises (e.g. killed mid-write):
            # start over; the integrators are deterministic, so the result is the same
            info(f"[yellow]cannot resume[/] ({exc}); starting {scene.name} over", quiet)
            self.state, frames, times = None, None, None
            ckpt.remove(self.out_dir)
            self.h5 = H5MDWriter(self.out_dir / "particles.h5", ps.dim, ps.n, lo, hi, parameters)
        self.vtu = VTUSeries(self.out_dir, scene.name, resume_times=times) if scene.output_vtu else None
        self.frame_times: list[float] = list(times or [])
        self.clock = ckpt.Clock(scene.checkpoint_interval_s)
        if self.state is not None:
            info(f"[yellow]resuming[/] {scene.name} from t = {self.state[0]['t']:.6g} s "
                 f"({frames} output frames kept)", quiet)

    @property
    def resumed(self) -> dict | None:
        return self.state[0] if self.state else None

    @property
    def resumed_arrays(self) -> dict | None:
        return self.state[1] if self.state else None

    def write_output(self, k: int, t: float, position: np.ndarray, fields: dict, static: dict,
                     observables: dict | None = None):
        self.h5.write_frame(k, t, {"position": position, **static, **fields})
        for name, (idx, s) in self.ps.probes.items():
            self.h5.write_probe(name, idx, s, k, t, fields)
        for path, val in (observables or {}).items():
            self.h5.write_series(f"observables/{path}", k, t, val)
        if self.vtu is not None:
            self.vtu.write(k, t, position, {**{a: b for a, b in static.items() if a != "position"}, **fields})
        self.h5.flush()
        self.frame_times.append(t)

    def checkpoint(self, meta: dict, arrays: dict, force: bool = False):
        if self.scene.checkpoint_interval_s is None:
            return
        if force or self.clock.due():
            self.h5.flush()
            ckpt.save(self.out_dir, {**meta, "scene_sha256": self.digest,
                                     "frames_written": len(self.frame_times),
                                     "frame_times": self.frame_times}, arrays)

    def close(self, ok: bool, interrupted: bool = False):
        """``ok``: publish particles.h5 (the checkpoint goes only after the summary is written:
        :meth:`finish`). Interrupted with a checkpoint: keep the partial trajectory for the
        resume. Unstable: publish what was written (the last good outputs)."""
        resumable = interrupted and (self.out_dir / ckpt.NAME).exists()
        self.h5.close(keep=True, publish=not resumable)

    def finish(self):
        ckpt.remove(self.out_dir)

    def verify(self, times: list[float]):
        """Before a run says complete: every output frame is in particles.h5 (and in the VTU
        series), with the scheduled times."""
        path = self.out_dir / "particles.h5"
        problems = []
        with h5py.File(path, "r") as f:
            def visit(name, obj):
                if isinstance(obj, h5py.Group) and {"step", "time", "value"} <= set(obj.keys()):
                    t = obj["time"][...]
                    if obj["value"].shape[0] != len(times) or obj["step"].shape[0] != len(times) \
                            or len(t) != len(times) or not np.array_equal(t, np.asarray(times, dtype=float)):
                        problems.append(f"{name}: {len(t)} frames at {t.tolist()[:8]}")
            f["particles/all"].visititems(visit)
        if self.vtu is not None:
            missing = [e for _, e in self.vtu.entries if not (self.out_dir / e).is_file()]
            if len(self.vtu.entries) != len(times) or missing:
                problems.append(f"vtu: {len(self.vtu.entries)} entries, missing {missing[:3]}")
        if problems:
            raise ArtefactError(f"{path}: the finished run's outputs are incomplete ({'; '.join(problems[:3])}, "
                                f"expected {len(times)} frames at {times[:8]}); not marked complete -- "
                                f"rerun with --force")


def probe_history(h5path: Path) -> dict[str, list[tuple[float, dict]]]:
    """Probe values per output time, read back from particles.h5."""
    out: dict[str, list] = {}
    with h5py.File(h5path, "r") as f:
        if "observables/probes" not in f:
            return out
        for name, grp in f["observables/probes"].items():
            fields = [k for k in grp.keys() if isinstance(grp[k], h5py.Group)]
            times = grp[fields[0]]["time"][...] if fields else []
            out[name] = [(float(t), {fl: grp[fl]["value"][i] for fl in fields}) for i, t in enumerate(times)]
    return out


def reference_errors(scene: Scene, ps: ParticleSet, hist: dict) -> dict:
    errors: dict[str, list] = {}
    if scene.analysis.reference is None:
        return errors
    for name, entries in hist.items():
        idx, _ = ps.probes[name]
        for t, fields in entries:
            if t <= 0:
                continue
            ref = reference_solution(scene, ps, idx, t)
            err = float(np.max(np.abs(fields["temperature"] - ref["temperature"])))
            errors.setdefault(name, []).append({"time": t, "max_abs_temperature_error_K": err})
    return errors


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
    op, limit, limit_method = thermal_operator_with_limit(ps, scene.heat_sources, scene.numerics.laplacian)
    t_build = _time.perf_counter() - t_build0
    times = output_schedule(scene.time.end, scene.time.outputs)

    # --- time step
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

    from . import plot_worker
    plot_worker.start()     # matplotlib loads in a forked worker while the run goes (before any file is open)
    run = SceneRun(scene, ps, out_dir, {"scene": scene.name, "dx": ps.dx, "h": ps.h, "dimension": ps.dim,
                                        "laplacian": scene.numerics.laplacian, "integrator": tc.integrator},
                   resume=resume and tc.integrator == "explicit", quiet=quiet)
    static = {"material_id": ps.material_id, "body_id": ps.body_id,
              "fixed_temperature": ps.fixed.astype(np.int8),
              "thermal_volume": op.volume, "thermal_mass": ps.rho * op.volume}
    ledger = {"boundary_J": 0.0}
    e0 = op.thermal_energy(ps.T_init)

    def on_output(k: int, t: float, T: np.ndarray):
        bal = energy_balance(op, T, e0, ledger["boundary_J"], t)
        run.write_output(k, t, ps.x, derived_fields(ps, T), static,
                         observables={f"energy/{key}": val for key, val in bal.items() if key != "time_s"})

    t_int0 = _time.perf_counter()
    startup = _seconds_since_process_start()
    ok = interrupted = False
    try:
        with signals.deferred(), \
                progress_bar(f"simulate {scene.name}", total=float(scene.time.end), quiet=quiet) as bar:
            if tc.integrator == "explicit":
                stats = _explicit_with_checkpoints(op, ps, times, dt_max, run, on_output, (bounds, src_rate),
                                                   scene.numerics.chunk_steps, bar, ledger)
                T = stats.pop("T")
            else:
                stats = run_implicit(op, ps.T_init.copy(), times, scheme=tc.implicit_scheme, dt=dt_max,
                                     steps_per_output=tc.implicit_steps_per_output, on_output=on_output,
                                     x=ps.x, bounds=None if scene.heat_sources else bounds,
                                     on_progress=lambda t: (bar.update(completed=t), signals.check()),
                                     ledger=ledger)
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

    hist = probe_history(out_dir / "particles.h5")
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
        "energy_balance": _balance_summary(out_dir / "particles.h5", energy_final),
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
    """The run's energy ledger at time ``t`` [J; J/m in 2D, J/m^2 in 1D]: thermal energy of the
    free particles, energy that entered through held particles and from sources since t = 0, and
    the balance residual E(t) - E(0) - boundary - sources."""
    e = op.thermal_energy(T)
    src = op.source_power * t
    resid = e - e0 - boundary_J - src
    scale = max(abs(boundary_J) + abs(src), 1e-12 * abs(e0), 1e-300)
    return {"time_s": t, "thermal_energy_J": e, "boundary_energy_J": boundary_J, "source_energy_J": src,
            "residual_J": resid, "relative_residual": resid / scale}


#: a run whose energy balance misses by more than this (relative) says so
ENERGY_TOLERANCE = 1e-9


def _explicit_with_checkpoints(op, ps, times, dt_max, run: SceneRun, on_output, bounds, chunk, bar,
                               ledger: dict) -> dict:
    """Forward Euler through ``times`` with checkpoints at chunk boundaries; resumable.

    The step count of each output interval is fixed from the interval's span, so a resumed
    run takes exactly the steps an uninterrupted one would (bitwise identical results).
    """
    T = ps.T_init.copy()
    work = np.empty_like(T)
    k0, done0, step = 0, 0, 0
    if run.resumed is not None:
        meta, arr = run.resumed, run.resumed_arrays
        T[:] = arr["T"]
        k0, done0, step = meta["interval"], meta["done"], meta["step"]
        ledger["boundary_J"] = float(meta.get("boundary_J", 0.0))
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
                ledger["boundary_J"] += explicit_heat_steps_ledger(T, work, op.nbr, op.cnt, op.a, op.src, dt, m,
                                                                   op.heat_capacity, op.held_rows)
                done += m
                step += m
                steps_here += m
                check_state(T, step, t_prev + done * dt, ps.x, _band(bounds, t_prev + done * dt))
                bar.update(completed=t_prev + done * dt)
                signals.check()              # a SIGINT/SIGTERM is raised here, between chunks
                if done < nsteps:
                    run.checkpoint({"t": t_prev + done * dt, "interval": k, "done": done, "step": step,
                                    "boundary_J": ledger["boundary_J"]}, {"T": T})
        if k < len(run.frame_times):
            continue
        on_output(k, t_out, T)
        run.checkpoint({"t": t_out, "interval": k + 1, "done": 0, "step": step,
                        "boundary_J": ledger["boundary_J"]}, {"T": T}, force=True)
    return {"steps": step, "steps_this_process": steps_here, "T": T}


def _balance_summary(h5path: Path, final: dict) -> dict:
    """The ledger's summary from the series in particles.h5 (every output, resumed or not)."""
    with h5py.File(h5path, "r") as f:
        key = "observables/energy/relative_residual/value"
        series = f[key][...] if key in f else np.zeros(0)
    worst = max(float(np.max(np.abs(series))) if series.size else 0.0, abs(final["relative_residual"]))
    return {"final": final, "max_relative_residual": worst, "tolerance": ENERGY_TOLERANCE,
            "ok": bool(worst <= ENERGY_TOLERANCE)}


def make_plots(scene: Scene, ps: ParticleSet, probe_hist: dict, out_dir: Path) -> list[Path]:
    files = []
    pdir = ensure_subdir(out_dir, "plots")
    names = scene.analysis.plot_probes or list(ps.probes)
    for name in names:
        hist = [(t, f) for t, f in probe_hist.get(name, []) if t > 0]
        if not hist:
            continue
        idx, s = ps.probes[name]
        times = [t for t, _ in hist]
        for field in scene.analysis.plot_fields:
            if field not in hist[0][1]:
                continue
            vals = [f[field] for _, f in hist]
            ref = None
            if scene.analysis.reference is not None:
                refs = [reference_solution(scene, ps, idx, t) for t in times]
                if all(field in r for r in refs):
                    ref = [r[field] for r in refs]
            path = pdir / f"{name}_{field}.png"
            from . import plot_worker  # matplotlib only when plotting, in the worker if one runs

            plot_worker.draw("probe_profiles", path, f"{scene.name}: {field} along '{name}'",
                                 f"distance along {name} [m]", s, times, vals, ref, field)
            files.append(path)
    return files
